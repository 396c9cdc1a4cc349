#include "core/model/scratch_arena.hpp"

#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

namespace lanecast::core {

namespace {

thread_local ScratchArena* current_arena = nullptr;

// Blocks double, so n bytes take O(log n) mappings and leave at most half of the last unused
// (populated all the same: a good first guess saves that).
constexpr std::size_t kSmallestBlock = std::size_t{64} << 10;
constexpr std::size_t kAlign = alignof(std::max_align_t);
constexpr std::size_t kLargest = std::size_t{1} << 40;

}  // namespace

ScratchArena::ScratchArena(std::size_t expected_bytes)
    : first_block_(std::clamp(expected_bytes, kSmallestBlock, kLargest)), previous_(current_arena) {
  current_arena = this;
}

ScratchArena::~ScratchArena() {
  for (const Block& b : blocks_) munmap(b.data, b.size);
  current_arena = previous_;
}

ScratchArena* ScratchArena::current() { return current_arena; }

bool ScratchArena::owns(const void* p) const {
  const auto* byte = static_cast<const std::byte*>(p);
  return std::any_of(blocks_.begin(), blocks_.end(),
                     [byte](const Block& b) { return byte >= b.data && byte < b.data + b.size; });
}

void* ScratchArena::allocate(std::size_t bytes) {
  if (bytes > kLargest) throw std::bad_alloc();
  bytes = (std::max<std::size_t>(bytes, 1) + kAlign - 1) & ~(kAlign - 1);
  if (static_cast<std::size_t>(end_ - next_) < bytes) {
    const std::size_t size = std::max(
        blocks_.empty() ? first_block_ : std::min(blocks_.back().size * 2, kLargest), bytes);
    blocks_.reserve(blocks_.size() + 1);  // before the mapping, which it must not leak
    // Populated at once: one call instead of a fault per page, which costs microseconds on a VM.
    void* data = mmap(nullptr, size, PROT_READ | PROT_WRITE,
                      MAP_PRIVATE | MAP_ANONYMOUS | MAP_POPULATE, -1, 0);
    if (data == MAP_FAILED) throw std::bad_alloc();
    blocks_.push_back({static_cast<std::byte*>(data), size});
    mapped_ += size;
    next_ = blocks_.back().data;
    end_ = next_ + size;
  }
  void* p = next_;
  next_ += bytes;
  return p;
}

Result<std::string_view> read_file_into(ScratchArena& arena, const std::filesystem::path& path) {
  const std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"),
                                                          &std::fclose);
  if (f == nullptr) {
    return Status::not_found(path.string() + ": cannot open: " + std::strerror(errno));
  }
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) return Status::io_error(path.string() + ": cannot read its size: " + ec.message());
  if (size > kLargest) return Status::io_error(path.string() + ": too large to read");
  auto* data = static_cast<char*>(arena.allocate(static_cast<std::size_t>(size)));
  const std::size_t n = std::fread(data, 1, static_cast<std::size_t>(size), f.get());
  if (std::ferror(f.get()) != 0) return Status::io_error(path.string() + ": read failed");
  if (n != size || std::fgetc(f.get()) != EOF) {
    return Status::io_error(path.string() + ": changed size while it was read");
  }
  return std::string_view(data, n);
}

}  // namespace lanecast::core
