#include "core/data/file_read.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "core/model/model.hpp"

namespace lanecast::core {
namespace {

namespace fs = std::filesystem;

class FileRead : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("lanecast_file_read_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name, std::ios::binary) << text;
    return dir_ / name;
  }
  fs::path dir_;
};

TEST_F(FileRead, ReadsARegularFileAndThroughALink) {
  const fs::path f = write("a.json", "{\"x\": 1}");
  EXPECT_EQ(*read_regular_file(f, 100), "{\"x\": 1}");
  fs::create_symlink(f, dir_ / "link.json");
  EXPECT_EQ(*read_regular_file(dir_ / "link.json", 100), "{\"x\": 1}");
  EXPECT_EQ(*read_regular_file(write("empty", ""), 100), "");
}

TEST_F(FileRead, RefusesWhatIsNotARegularFileWithoutBlocking) {
  const fs::path fifo = dir_ / "model.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // Nobody writes the FIFO: a blocking open would never return.
  EXPECT_EQ(read_regular_file(fifo, 100).status().message(),
            fifo.string() + ": expected a regular file, got a FIFO");
  fs::create_symlink("/dev/zero", dir_ / "zero.json");
  EXPECT_EQ(read_regular_file(dir_ / "zero.json", 100).status().message(),
            (dir_ / "zero.json").string() + ": expected a regular file, got a character device");
  EXPECT_EQ(read_regular_file(dir_, 100).status().message(),
            dir_.string() + ": expected a regular file, got a directory");
  fs::create_symlink(dir_ / "nowhere", dir_ / "dangling.json");
  EXPECT_NE(read_regular_file(dir_ / "dangling.json", 100)
                .status()
                .message()
                .find("cannot open: No such file or directory"),
            std::string::npos);
}

TEST_F(FileRead, RefusesAFileOverTheLimitBeforeReadingIt) {
  const fs::path big = write("big.json", std::string(1000, ' '));
  EXPECT_EQ(
      read_regular_file(big, 999, "service.max_model_mib").status().message(),
      big.string() + ": 1000 bytes, more than the limit of 999 bytes (service.max_model_mib)");
  EXPECT_TRUE(read_regular_file(big, 1000));
}

TEST(JsonDepth, CountsNestingOutsideStrings) {
  EXPECT_TRUE(check_json_depth(R"({"a": [[1, 2], {"b": "[[[[[[["}]})", 3).is_ok());
  EXPECT_EQ(check_json_depth("[[[[1]]]]", 3).message(),
            "JSON nested deeper than 3 levels at byte 3");
  EXPECT_TRUE(check_json_depth(R"(["\"[[[[", "\\"])", 1).is_ok());  // escapes in strings
}

// A model whose provenance is a 300,000-deep array (3.4 MB) crashed the loader with a stack
// overflow in the copy of the tree: it is now refused before it is parsed.
TEST(JsonDepth, ADeepModelIsRefusedBeforeParsing) {
  const std::string deep =
      "{\"provenance\": " + std::string(300000, '[') + std::string(300000, ']') + "}";
  EXPECT_EQ(model_from_text(deep).status().message(),
            "JSON nested deeper than 64 levels at byte 78");
}

}  // namespace
}  // namespace lanecast::core
