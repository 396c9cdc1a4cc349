#include "core/data/file_read.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace lanecast::core {

namespace {

const char* kind_of(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

std::string limit_text(std::uint64_t max_bytes, std::string_view limit_name) {
  std::string s = "the limit of " + std::to_string(max_bytes) + " bytes";
  if (!limit_name.empty()) s += " (" + std::string(limit_name) + ")";
  return s;
}

// Closes the descriptor on every path out.
struct Descriptor {
  int fd = -1;
  ~Descriptor() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

// Asks the kernel to back a large, still untouched buffer with transparent huge pages: filling a
// 60 MB row vector otherwise costs ~15,000 page faults, which took most of a tracks file's read
// time.
void advise_huge_pages(void* data, std::size_t bytes) {
#ifdef __linux__
  constexpr std::uintptr_t kPage = 4096;
  const auto begin = (reinterpret_cast<std::uintptr_t>(data) + kPage - 1) & ~(kPage - 1);
  const auto end = (reinterpret_cast<std::uintptr_t>(data) + bytes) & ~(kPage - 1);
  if (end > begin + (2U << 20)) {
    // NOLINTNEXTLINE(performance-no-int-to-ptr): page-aligning an address is the point here
    madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);  // advice only
  }
#else
  (void)data;
  (void)bytes;
#endif
}

Result<std::string> read_regular_file(const std::filesystem::path& path, std::uint64_t max_bytes,
                                      std::string_view limit_name) {
  const std::string name = path.string();
  Descriptor d;
  d.fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (d.fd < 0) return Status::not_found(name + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(d.fd, &st) != 0) {
    return Status::io_error(name + ": cannot stat: " + std::strerror(errno));
  }
  if (!S_ISREG(st.st_mode)) {
    return Status::invalid_argument(name + ": expected a regular file, got " + kind_of(st.st_mode));
  }
  const auto size = static_cast<std::uint64_t>(st.st_size);
  if (size > max_bytes) {
    return Status::invalid_argument(name + ": " + std::to_string(size) + " bytes, more than " +
                                    limit_text(max_bytes, limit_name));
  }
  std::string text(static_cast<std::size_t>(size), '\0');
  advise_huge_pages(text.data(), text.size());
  std::size_t have = 0;
  for (;;) {
    if (have == text.size()) {
      if (text.size() > max_bytes) break;
      text.resize(std::min<std::size_t>(text.size() + (1 << 16), max_bytes + 1));
    }
    const ssize_t n = ::read(d.fd, text.data() + have, text.size() - have);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return Status::io_error(name + ": read failed: " + std::strerror(errno));
    if (n == 0) break;
    have += static_cast<std::size_t>(n);
  }
  if (have > max_bytes) {
    return Status::invalid_argument(name + ": grew past " + limit_text(max_bytes, limit_name) +
                                    " while read");
  }
  text.resize(have);
  return text;
}

Status check_json_depth(std::string_view text, int max_depth) {
  int depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;  // the escaped character
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth) {
        return Status::parse_error("JSON nested deeper than " + std::to_string(max_depth) +
                                   " levels at byte " + std::to_string(i));
      }
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return Status::ok();
}

}  // namespace lanecast::core
