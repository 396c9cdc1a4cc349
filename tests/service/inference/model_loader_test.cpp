// The loader's own behaviour (trust checks have model_trust_test.cpp): which file of a directory
// serves, and a load that is cancelled.
#include "service/inference/model_loader.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <sys/stat.h>
#include <unistd.h>

namespace lanecast::service {
namespace {

namespace fs = std::filesystem;

class ModelLoaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("lanecast_loader_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    std::ifstream in(fs::path(LANECAST_MODELS_DIR) / "acc.json", std::ios::binary);
    model_text_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    ASSERT_FALSE(model_text_.empty());
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path install(const std::string& name, const std::string& text,
                   fs::file_time_type::duration age = {}) {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << text;
    fs::last_write_time(p, fs::last_write_time(p) - age);
    return p;
  }

  fs::path dir_;
  std::string model_text_;
};

TEST_F(ModelLoaderTest, ADirectoryServesItsNewestValidFileAndReportsTheBrokenNewerOnes) {
  install("a.json", model_text_, std::chrono::seconds(20));
  install("b.json", model_text_.substr(0, 1000), std::chrono::seconds(10));
  install("notes.txt", "not a model");
  std::vector<RejectedFile> rejected;
  core::Result<ServedModel> served = load_served_model(dir_, ModelRequirements{}, 7, &rejected);
  ASSERT_TRUE(served) << served.status().message();
  EXPECT_EQ(served.value().path.filename(), "a.json");
  EXPECT_EQ(served.value().loaded_unix_ns, 7);
  EXPECT_EQ(served.value().sha256, sha256_hex(model_text_));
  ASSERT_EQ(rejected.size(), 1U);
  EXPECT_EQ(rejected[0].path.filename(), "b.json");
  EXPECT_NE(rejected[0].status.message().find("b.json"), std::string::npos);
}

// What lanecastd serves by default, its V2V, radar and time-output variants, and the paper's models
// load under the default requirements (a window spanning more frames than the service keeps would
// be refused).
TEST_F(ModelLoaderTest, EveryShippedModelLoadsUnderTheDefaultRequirements) {
  for (const char* name : {"default.json", "default_v2v.json", "default_radar.json",
                           "early_warning_time.json", "cacc.json", "acc.json"}) {
    core::Result<ServedModel> served =
        load_served_model(fs::path(LANECAST_MODELS_DIR) / name, ModelRequirements{}, 1, nullptr);
    EXPECT_TRUE(served) << name << ": " << served.status().message();
  }
}

// A *.json link to nothing, wherever it sorts, is skipped and reported; it neither hides the
// newest good file nor is taken for a directory that cannot be listed.
TEST_F(ModelLoaderTest, ADanglingLinkIsSkippedAndTheNewestGoodFileServes) {
  install("a.json", model_text_, std::chrono::seconds(20));
  fs::create_symlink(dir_ / "gone.json", dir_ / "zz.json");
  fs::create_symlink(dir_ / "gone.json", dir_ / "00.json");
  std::vector<RejectedFile> rejected;
  core::Result<ServedModel> served = load_served_model(dir_, ModelRequirements{}, 0, &rejected);
  ASSERT_TRUE(served) << served.status().message();
  EXPECT_EQ(served.value().path.filename(), "a.json");
  ASSERT_EQ(rejected.size(), 2U);
  for (const RejectedFile& r : rejected) {
    EXPECT_NE(r.status.message().find("cannot be read"), std::string::npos) << r.status.message();
  }
}

TEST_F(ModelLoaderTest, ACancelledLoadServesNothingAndPassesOverNoFile) {
  install("a.json", model_text_, std::chrono::seconds(20));
  install("b.json", model_text_, std::chrono::seconds(10));
  std::atomic<bool> cancel{false};
  ModelRequirements requirements;
  requirements.cancel = &cancel;
  EXPECT_TRUE(load_served_model(dir_, requirements, 0));  // an unset flag changes nothing
  cancel.store(true);
  std::vector<RejectedFile> rejected;
  core::Result<ServedModel> served = load_served_model(dir_, requirements, 0, &rejected);
  ASSERT_FALSE(served);
  EXPECT_EQ(served.status().code(), core::StatusCode::kCancelled);
  EXPECT_NE(served.status().message().find("b.json"), std::string::npos);
  EXPECT_TRUE(rejected.empty()) << "a cancelled load is no verdict on the file";
  EXPECT_EQ(load_served_model(dir_ / "a.json", requirements, 0).status().code(),
            core::StatusCode::kCancelled);
}

// Files that are not what they claim are refused with a message, quickly and without blocking:
// a FIFO (nothing writes it), a link to /dev/zero (it never ends), a file over the size limit.
TEST_F(ModelLoaderTest, AFifoADeviceAndAnOversizedFileAreRefusedUnread) {
  const fs::path fifo = dir_ / "fifo.json";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_EQ(load_served_model(fifo, ModelRequirements{}, 0).status().message(),
            fifo.string() + ": expected a regular file, got a FIFO");
  fs::create_symlink("/dev/zero", dir_ / "zero.json");
  EXPECT_EQ(load_served_model(dir_ / "zero.json", ModelRequirements{}, 0).status().message(),
            (dir_ / "zero.json").string() + ": expected a regular file, got a character device");
  const fs::path big = install("big.json", model_text_);
  ModelRequirements small;
  small.max_model_bytes = 1000;
  EXPECT_NE(load_served_model(big, small, 0)
                .status()
                .message()
                .find("more than the limit of 1000 bytes (service.max_model_mib)"),
            std::string::npos);
  EXPECT_TRUE(load_served_model(big, ModelRequirements{}, 0));
}

}  // namespace
}  // namespace lanecast::service
