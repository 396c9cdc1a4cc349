#include "service/inference/model_watcher.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <sys/inotify.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "service/ops/scheduling.hpp"
#include "service/ops/thread_name.hpp"

namespace lanecast::service {

namespace fs = std::filesystem;

ModelWatcher::~ModelWatcher() { stop(); }

core::Status ModelWatcher::start(const fs::path& path, bool watch,
                                 std::chrono::milliseconds debounce,
                                 std::function<void()> on_change) {
  debounce_ = debounce;
  on_change_ = std::move(on_change);
  wake_fd_ = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake_fd_ < 0) return core::Status::io_error(std::string("eventfd: ") + std::strerror(errno));
  if (watch) {
    inotify_fd_ = inotify_init1(IN_CLOEXEC | IN_NONBLOCK);
    if (inotify_fd_ < 0) {
      return core::Status::io_error(std::string("inotify_init1: ") + std::strerror(errno));
    }
    std::error_code ec;
    // A directory is watched itself; a file through its directory, so renames over it and
    // symlink swaps are seen as well as writes.
    const fs::path dir = fs::is_directory(path, ec) ? path : path.parent_path();
    const fs::path watched = dir.empty() ? fs::path(".") : dir;
    const std::uint32_t mask = IN_CLOSE_WRITE | IN_MOVED_TO | IN_MOVED_FROM | IN_CREATE |
                               IN_DELETE | IN_ATTRIB | IN_DELETE_SELF | IN_MOVE_SELF;
    if (inotify_add_watch(inotify_fd_, watched.c_str(), mask) < 0) {
      return core::Status::io_error("inotify_add_watch " + watched.string() + ": " +
                                    std::strerror(errno));
    }
  }
  thread_ = std::thread([this] {
    name_this_thread("lc-model-watch");
    // Loads are CPU-heavy: they run in the time the serving threads leave.
    make_this_a_background_thread();
    run();
  });
  return core::Status::ok();
}

void ModelWatcher::reload() {
  reload_requested_.store(true);
  if (wake_fd_ >= 0) {
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
  }
}

void ModelWatcher::stop() {
  if (thread_.joinable()) {
    stopping_.store(true);
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
    thread_.join();
  }
  if (inotify_fd_ >= 0) ::close(inotify_fd_);
  if (wake_fd_ >= 0) ::close(wake_fd_);
  inotify_fd_ = -1;
  wake_fd_ = -1;
}

void ModelWatcher::run() {
  bool pending = false;  // a change seen, waiting for the debounce to pass
  char buffer[4096];
  while (!stopping_.load()) {
    pollfd fds[2] = {{wake_fd_, POLLIN, 0}, {inotify_fd_, POLLIN, 0}};
    const int nfds = inotify_fd_ >= 0 ? 2 : 1;
    const int timeout_ms = pending ? static_cast<int>(debounce_.count()) : -1;
    const int ready = ::poll(fds, static_cast<nfds_t>(nfds), timeout_ms);
    if (stopping_.load()) break;
    if (ready < 0) {
      if (errno == EINTR) continue;
      break;
    }
    if (ready == 0) {  // quiet for a debounce period after a change
      pending = false;
      on_change_();
      continue;
    }
    if ((fds[0].revents & POLLIN) != 0) {
      std::uint64_t count = 0;
      [[maybe_unused]] const ssize_t n = ::read(wake_fd_, &count, sizeof count);
      if (reload_requested_.exchange(false)) {
        pending = false;
        on_change_();
      }
    }
    if (nfds == 2 && (fds[1].revents & POLLIN) != 0) {
      while (::read(inotify_fd_, buffer, sizeof buffer) > 0) {
      }
      pending = true;
    }
  }
}

}  // namespace lanecast::service
