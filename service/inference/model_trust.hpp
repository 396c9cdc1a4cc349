// Which model files the service may serve, beyond their own checks: with a public key configured,
// only files whose detached signature (`<model file>.sig`, next to it) verifies against the key;
// with pinned digests, only files whose SHA-256 is one of them. Both may be set: then both must
// hold. A file that fails is rejected like a corrupt one, before its JSON is parsed.
//
// Signatures are made with OpenSSL over the file's exact bytes (docs/service.md, "Signed
// models"): Ed25519 (`openssl pkeyutl -sign -rawin`) or ECDSA with SHA-256
// (`openssl dgst -sha256 -sign`).
#pragma once

#include <filesystem>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"

namespace lanecast::service {

class ModelTrust {
 public:
  // Trusts every file that passes its own checks.
  ModelTrust() = default;
  // `public_key_pem`: a PEM public key (Ed25519 or EC) file, or empty; `pinned_sha256`:
  // lower- or upper-case hex digests, or empty. Errors name the key file or the bad digest.
  static core::Result<ModelTrust> create(const std::filesystem::path& public_key_pem,
                                         const std::vector<std::string>& pinned_sha256);

  bool requires_signature() const { return key_ != nullptr; }
  bool pins() const { return !pinned_.empty(); }

  // OK when `bytes` (the contents of `path`, with SHA-256 `sha256_hex`) may be served.
  core::Status check(const std::filesystem::path& path, std::string_view bytes,
                     const std::string& sha256_hex) const;

  // Path of the detached signature of a model file.
  static std::filesystem::path signature_path(const std::filesystem::path& model);

 private:
  struct Key;
  std::shared_ptr<const Key> key_;
  std::set<std::string> pinned_;
};

}  // namespace lanecast::service
