#include "service/inference/model_watcher.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

namespace lanecast::service {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

fs::path fresh_dir(const char* name) {
  const fs::path dir = fs::temp_directory_path() /
                       (std::string("lanecast-watcher-") + name + "-" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void write_text(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

// Polls `done` every 5 ms for up to `seconds`.
bool eventually(const std::function<bool()>& done, double seconds = 5.0) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(milliseconds(5));
  }
  return done();
}

TEST(ModelWatcher, AFileRenamedIntoTheWatchedFolderAsksForAReload) {
  const fs::path dir = fresh_dir("rename");
  std::atomic<int> changes{0};
  ModelWatcher watcher;
  ASSERT_TRUE(watcher.start(dir, true, milliseconds(20), [&] { ++changes; }).is_ok());
  write_text(dir / "next.json.tmp", "{}");
  fs::rename(dir / "next.json.tmp", dir / "next.json");
  EXPECT_TRUE(eventually([&] { return changes.load() >= 1; }));
  watcher.stop();
  fs::remove_all(dir);
}

TEST(ModelWatcher, AWatchedFileWrittenInPlaceOrReplacedByRenameAsksForAReload) {
  const fs::path dir = fresh_dir("file");
  const fs::path model = dir / "model.json";
  write_text(model, "{}");
  std::atomic<int> changes{0};
  ModelWatcher watcher;
  ASSERT_TRUE(watcher.start(model, true, milliseconds(20), [&] { ++changes; }).is_ok());
  write_text(model, "{\"v\": 2}");
  EXPECT_TRUE(eventually([&] { return changes.load() >= 1; }));
  const int after_write = changes.load();
  write_text(dir / "model.json.tmp", "{\"v\": 3}");
  fs::rename(dir / "model.json.tmp", model);
  EXPECT_TRUE(eventually([&] { return changes.load() > after_write; }));
  watcher.stop();
  fs::remove_all(dir);
}

TEST(ModelWatcher, WithoutWatchingOnlyReloadRequestsCallBack) {
  const fs::path dir = fresh_dir("manual");
  std::atomic<int> changes{0};
  ModelWatcher watcher;
  ASSERT_TRUE(watcher.start(dir, false, milliseconds(20), [&] { ++changes; }).is_ok());
  write_text(dir / "ignored.json", "{}");
  watcher.reload();
  EXPECT_TRUE(eventually([&] { return changes.load() >= 1; }));
  watcher.stop();
  EXPECT_EQ(changes.load(), 1) << "the file written unwatched asked for nothing";
  fs::remove_all(dir);
}

TEST(ModelWatcher, StopEndsTheThreadAndAPathThatDoesNotExistIsAnError) {
  std::atomic<int> changes{0};
  ModelWatcher missing;
  EXPECT_FALSE(
      missing.start("/nonexistent/lanecast/models", true, milliseconds(20), [&] { ++changes; })
          .is_ok());
  const fs::path dir = fresh_dir("stop");
  ModelWatcher watcher;
  ASSERT_TRUE(watcher.start(dir, true, milliseconds(20), [&] { ++changes; }).is_ok());
  watcher.stop();
  watcher.stop();  // twice is harmless
  write_text(dir / "late.json", "{}");
  watcher.reload();  // after stop: nothing runs the callback
  EXPECT_EQ(changes.load(), 0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lanecast::service
