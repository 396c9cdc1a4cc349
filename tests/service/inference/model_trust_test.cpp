// Signed and pinned models: what the loader serves and what it rejects, with keys made here.
#include "service/inference/model_trust.hpp"

#include <gtest/gtest.h>
#include <openssl/ec.h>
#include <openssl/evp.h>
#include <openssl/pem.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>

#include "service/inference/model_loader.hpp"

namespace lanecast::service {
namespace {

namespace fs = std::filesystem;

struct PkeyDeleter {
  void operator()(EVP_PKEY* k) const { EVP_PKEY_free(k); }
};
using Pkey = std::unique_ptr<EVP_PKEY, PkeyDeleter>;

Pkey make_key(const char* type) {
  if (std::string(type) == "EC") return Pkey(EVP_PKEY_Q_keygen(nullptr, nullptr, "EC", "P-256"));
  return Pkey(EVP_PKEY_Q_keygen(nullptr, nullptr, type));
}

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_all(const fs::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary) << bytes;
}

void write_public_key(const fs::path& p, EVP_PKEY* key) {
  BIO* bio = BIO_new_file(p.c_str(), "w");
  ASSERT_NE(bio, nullptr);
  ASSERT_EQ(PEM_write_bio_PUBKEY(bio, key), 1);
  BIO_free(bio);
}

std::string sign(EVP_PKEY* key, const std::string& bytes) {
  const bool ed25519 = EVP_PKEY_get_base_id(key) == EVP_PKEY_ED25519;
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  EXPECT_EQ(EVP_DigestSignInit(ctx, nullptr, ed25519 ? nullptr : EVP_sha256(), nullptr, key), 1);
  std::size_t length = 0;
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  EXPECT_EQ(EVP_DigestSign(ctx, nullptr, &length, data, bytes.size()), 1);
  std::string signature(length, '\0');
  EXPECT_EQ(EVP_DigestSign(ctx, reinterpret_cast<unsigned char*>(signature.data()), &length, data,
                           bytes.size()),
            1);
  signature.resize(length);
  EVP_MD_CTX_free(ctx);
  return signature;
}

class ModelTrustTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("lanecast_trust_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "models");
    model_text_ = read_all(fs::path(LANECAST_MODELS_DIR) / "acc.json");
    ASSERT_FALSE(model_text_.empty());
  }
  void TearDown() override { fs::remove_all(dir_); }

  // The model at dir/models/name, with its signature by `key` unless null.
  fs::path install(const std::string& name, const std::string& text, EVP_PKEY* key) {
    const fs::path p = dir_ / "models" / name;
    write_all(p, text);
    if (key != nullptr) write_all(ModelTrust::signature_path(p), sign(key, text));
    return p;
  }
  ModelTrust trust_with_key(EVP_PKEY* key) {
    write_public_key(dir_ / "public.pem", key);
    core::Result<ModelTrust> trust = ModelTrust::create(dir_ / "public.pem", {});
    EXPECT_TRUE(trust.is_ok()) << trust.status().message();
    return trust.is_ok() ? trust.value() : ModelTrust();
  }
  core::Result<ServedModel> load(const fs::path& p, const ModelTrust& trust,
                                 std::vector<RejectedFile>* rejected = nullptr) {
    return load_served_model(p, ModelRequirements{8, core::kModelFileLimit, trust}, 0, rejected);
  }

  fs::path dir_;
  std::string model_text_;
};

TEST(ModelDigest, IsTheSha256OfTheFileInLowerCaseHex) {
  // FIPS 180-2's test vector for "abc".
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST_F(ModelTrustTest, WithoutTrustSettingsEveryValidModelServes) {
  const fs::path p = install("acc.json", model_text_, nullptr);
  EXPECT_TRUE(load(p, ModelTrust()).is_ok());
}

TEST_F(ModelTrustTest, AnEd25519SignatureThatVerifiesServes) {
  Pkey key = make_key("ED25519");
  const ModelTrust trust = trust_with_key(key.get());
  EXPECT_TRUE(trust.requires_signature());
  const fs::path p = install("acc.json", model_text_, key.get());
  core::Result<ServedModel> served = load(p, trust);
  ASSERT_TRUE(served.is_ok()) << served.status().message();
  EXPECT_EQ(served.value().sha256, sha256_hex(model_text_));
}

TEST_F(ModelTrustTest, AnEcdsaP256SignatureThatVerifiesServes) {
  Pkey key = make_key("EC");
  const ModelTrust trust = trust_with_key(key.get());
  const fs::path p = install("acc.json", model_text_, key.get());
  core::Result<ServedModel> served = load(p, trust);
  EXPECT_TRUE(served.is_ok()) << served.status().message();
}

TEST_F(ModelTrustTest, AMissingSignatureIsRejected) {
  Pkey key = make_key("ED25519");
  const ModelTrust trust = trust_with_key(key.get());
  const fs::path p = install("acc.json", model_text_, nullptr);
  core::Result<ServedModel> served = load(p, trust);
  ASSERT_FALSE(served.is_ok());
  EXPECT_NE(served.status().message().find("no signature (acc.json.sig)"), std::string::npos)
      << served.status().message();
}

TEST_F(ModelTrustTest, AModelChangedAfterSigningIsRejected) {
  Pkey key = make_key("ED25519");
  const ModelTrust trust = trust_with_key(key.get());
  const fs::path p = install("acc.json", model_text_, key.get());
  std::string tampered = model_text_;
  tampered[tampered.size() / 2] = tampered[tampered.size() / 2] == '1' ? '2' : '1';
  write_all(p, tampered);
  core::Result<ServedModel> served = load(p, trust);
  ASSERT_FALSE(served.is_ok());
  EXPECT_NE(served.status().message().find("does not verify"), std::string::npos)
      << served.status().message();
}

TEST_F(ModelTrustTest, ASignatureByAnotherKeyIsRejected) {
  Pkey trusted = make_key("ED25519");
  Pkey other = make_key("ED25519");
  const ModelTrust trust = trust_with_key(trusted.get());
  const fs::path p = install("acc.json", model_text_, other.get());
  EXPECT_FALSE(load(p, trust).is_ok());
}

TEST_F(ModelTrustTest, PinnedDigestsAdmitOnlyTheirFiles) {
  const fs::path p = install("acc.json", model_text_, nullptr);
  std::string upper = sha256_hex(model_text_);
  for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  core::Result<ModelTrust> pinned = ModelTrust::create({}, {upper});
  ASSERT_TRUE(pinned.is_ok());
  EXPECT_TRUE(pinned.value().pins());
  EXPECT_TRUE(load(p, pinned.value()).is_ok());

  core::Result<ModelTrust> other = ModelTrust::create({}, {std::string(64, 'a')});
  ASSERT_TRUE(other.is_ok());
  core::Result<ServedModel> served = load(p, other.value());
  ASSERT_FALSE(served.is_ok());
  EXPECT_NE(served.status().message().find("is not one of trust.pinned_sha256"), std::string::npos);
}

TEST_F(ModelTrustTest, BadTrustSettingsAreClearErrors) {
  core::Result<ModelTrust> short_pin = ModelTrust::create({}, {"abc"});
  ASSERT_FALSE(short_pin.is_ok());
  EXPECT_NE(short_pin.status().message().find("trust.pinned_sha256: \"abc\""), std::string::npos);

  core::Result<ModelTrust> missing = ModelTrust::create(dir_ / "absent.pem", {});
  ASSERT_FALSE(missing.is_ok());
  EXPECT_NE(missing.status().message().find("cannot read"), std::string::npos);

  write_all(dir_ / "garbage.pem", "-----BEGIN PUBLIC KEY-----\nnot base64\n");
  core::Result<ModelTrust> garbage = ModelTrust::create(dir_ / "garbage.pem", {});
  ASSERT_FALSE(garbage.is_ok());
  EXPECT_NE(garbage.status().message().find("holds no PEM public key"), std::string::npos);

  Pkey rsa(EVP_PKEY_Q_keygen(nullptr, nullptr, "RSA", static_cast<size_t>(2048)));
  write_public_key(dir_ / "rsa.pem", rsa.get());
  core::Result<ModelTrust> wrong_type = ModelTrust::create(dir_ / "rsa.pem", {});
  ASSERT_FALSE(wrong_type.is_ok());
  EXPECT_NE(wrong_type.status().message().find("neither an Ed25519 nor an EC"), std::string::npos);
}

TEST_F(ModelTrustTest, ADirectoryServesItsNewestSignedModelAndPassesOverUnsignedOnes) {
  Pkey key = make_key("ED25519");
  const ModelTrust trust = trust_with_key(key.get());
  const fs::path signed_model = install("a-signed.json", model_text_, key.get());
  const fs::path unsigned_model = install("b-unsigned.json", model_text_, nullptr);
  fs::last_write_time(unsigned_model, fs::last_write_time(signed_model) + std::chrono::seconds(5));
  std::vector<RejectedFile> rejected;
  core::Result<ServedModel> served = load(dir_ / "models", trust, &rejected);
  ASSERT_TRUE(served.is_ok()) << served.status().message();
  EXPECT_EQ(served.value().path.filename(), "a-signed.json");
  ASSERT_EQ(rejected.size(), 1U);
  EXPECT_NE(rejected[0].status.message().find("b-unsigned.json"), std::string::npos);
}

// The commands docs/service.md gives for signing work with the loader as they are written.
TEST_F(ModelTrustTest, TheDocumentedOpensslCommandsMakeSignaturesThatVerify) {
  const std::string d = dir_.string();
  const fs::path p = install("acc.json", model_text_, nullptr);
  const std::string commands =
      "cd '" + d +
      "' && openssl genpkey -algorithm ed25519 -out signing.pem 2>/dev/null && "
      "openssl pkey -in signing.pem -pubout -out public.pem && "
      "openssl pkeyutl -sign -rawin -inkey signing.pem -in models/acc.json "
      "-out models/acc.json.sig";
  ASSERT_EQ(std::system(commands.c_str()), 0) << commands;
  core::Result<ModelTrust> ed = ModelTrust::create(dir_ / "public.pem", {});
  ASSERT_TRUE(ed.is_ok()) << ed.status().message();
  EXPECT_TRUE(load(p, ed.value()).is_ok());

  const std::string ecdsa =
      "cd '" + d +
      "' && openssl ecparam -name prime256v1 -genkey -noout -out ec.pem && "
      "openssl ec -in ec.pem -pubout -out ec_public.pem 2>/dev/null && "
      "openssl dgst -sha256 -sign ec.pem -out models/acc.json.sig models/acc.json";
  ASSERT_EQ(std::system(ecdsa.c_str()), 0) << ecdsa;
  core::Result<ModelTrust> ec = ModelTrust::create(dir_ / "ec_public.pem", {});
  ASSERT_TRUE(ec.is_ok()) << ec.status().message();
  EXPECT_TRUE(load(p, ec.value()).is_ok());
  EXPECT_FALSE(load(p, ed.value()).is_ok());  // the Ed25519 key does not verify the ECDSA signature
}

}  // namespace
}  // namespace lanecast::service
