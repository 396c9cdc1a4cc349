#include "service/inference/model_trust.hpp"

#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <vector>

#include "core/data/file_read.hpp"

namespace lanecast::service {

namespace fs = std::filesystem;

struct ModelTrust::Key {
  EVP_PKEY* pkey = nullptr;
  bool ed25519 = false;
  ~Key() { EVP_PKEY_free(pkey); }
};

namespace {

bool read_file(const fs::path& path, std::string& out) {
  core::Result<std::string> text = core::read_regular_file(path, core::kKeyFileLimit);
  if (!text) return false;
  out = std::move(*text);
  return true;
}

bool is_sha256_hex(const std::string& s) {
  return s.size() == 64 && std::all_of(s.begin(), s.end(), [](char c) {
           return std::isxdigit(static_cast<unsigned char>(c)) != 0;
         });
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](char c) {
    return static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  });
  return s;
}

}  // namespace

core::Result<ModelTrust> ModelTrust::create(const fs::path& public_key_pem,
                                            const std::vector<std::string>& pinned_sha256) {
  ModelTrust trust;
  for (const std::string& digest : pinned_sha256) {
    if (!is_sha256_hex(digest)) {
      return core::Status::invalid_argument("trust.pinned_sha256: \"" + digest +
                                            "\" is not a SHA-256 digest (64 hex digits)");
    }
    trust.pinned_.insert(lower(digest));
  }
  if (public_key_pem.empty()) return trust;

  std::string pem;
  if (!read_file(public_key_pem, pem)) {
    return core::Status::not_found("trust.public_key: cannot read " + public_key_pem.string());
  }
  BIO* bio = BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size()));
  EVP_PKEY* pkey = bio != nullptr ? PEM_read_bio_PUBKEY(bio, nullptr, nullptr, nullptr) : nullptr;
  BIO_free(bio);
  if (pkey == nullptr) {
    return core::Status::invalid_argument("trust.public_key: " + public_key_pem.string() +
                                          " holds no PEM public key");
  }
  auto key = std::make_shared<Key>();
  key->pkey = pkey;
  const int type = EVP_PKEY_get_base_id(pkey);
  if (type == EVP_PKEY_ED25519) {
    key->ed25519 = true;
  } else if (type != EVP_PKEY_EC) {
    return core::Status::invalid_argument("trust.public_key: " + public_key_pem.string() +
                                          " is neither an Ed25519 nor an EC (ECDSA) key");
  }
  trust.key_ = std::move(key);
  return trust;
}

fs::path ModelTrust::signature_path(const fs::path& model) {
  fs::path sig = model;
  sig += ".sig";
  return sig;
}

core::Status ModelTrust::check(const fs::path& path, std::string_view bytes,
                               const std::string& sha256_hex) const {
  if (!pinned_.empty() && pinned_.count(sha256_hex) == 0) {
    return core::Status::failed_precondition(path.string() + ": sha256 " + sha256_hex +
                                             " is not one of trust.pinned_sha256");
  }
  if (!key_) return core::Status::ok();

  const fs::path sig_path = signature_path(path);
  std::string signature;
  if (!read_file(sig_path, signature)) {
    return core::Status::failed_precondition(path.string() + ": no signature (" +
                                             sig_path.filename().string() +
                                             ") and trust.public_key requires one");
  }
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  bool verified = false;
  if (ctx != nullptr && EVP_DigestVerifyInit(ctx, nullptr, key_->ed25519 ? nullptr : EVP_sha256(),
                                             nullptr, key_->pkey) == 1) {
    verified = EVP_DigestVerify(
                   ctx, reinterpret_cast<const unsigned char*>(signature.data()), signature.size(),
                   reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size()) == 1;
  }
  EVP_MD_CTX_free(ctx);
  ERR_clear_error();  // a failed verification leaves its reasons queued; this thread owns none
  if (!verified) {
    return core::Status::failed_precondition(path.string() + ": the signature in " +
                                             sig_path.filename().string() +
                                             " does not verify against trust.public_key");
  }
  return core::Status::ok();
}

}  // namespace lanecast::service
