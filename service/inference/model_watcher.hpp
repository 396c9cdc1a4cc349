// Watches a model path with inotify and asks for a reload when it may have changed: a file
// written in place, a new file renamed over it, a symlink swapped (the way Kubernetes updates a
// mounted ConfigMap: a new "..data" link renamed into place). Events are debounced; reload()
// requests one by hand (SIGHUP). The callback runs on the watcher's own thread, so parsing and
// self-testing a model never delays ingestion or inference.
#pragma once

#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <thread>

#include "core/status.hpp"

namespace lanecast::service {

class ModelWatcher {
 public:
  ModelWatcher() = default;
  ~ModelWatcher();
  ModelWatcher(const ModelWatcher&) = delete;
  ModelWatcher& operator=(const ModelWatcher&) = delete;

  // Starts the thread; `watch` false: only reload() triggers the callback.
  core::Status start(const std::filesystem::path& path, bool watch,
                     std::chrono::milliseconds debounce, std::function<void()> on_change);
  void reload();  // async-signal-safe
  void stop();

 private:
  void run();
  int inotify_fd_ = -1;
  int wake_fd_ = -1;  // eventfd: reload requests and stop
  std::atomic<bool> stopping_{false};
  std::atomic<bool> reload_requested_{false};
  std::chrono::milliseconds debounce_{200};
  std::function<void()> on_change_;
  std::thread thread_;
};

}  // namespace lanecast::service
