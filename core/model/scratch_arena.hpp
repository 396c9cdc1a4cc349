// Memory for what a model load reads and throws away whole: the file's bytes and their JSON tree
// (~3x the file's size). It comes from blocks mapped for the arena alone, which go back to the
// kernel when the arena ends, so a load leaves nothing behind in the heap. Through malloc, a load
// of several MiB would leave its high-water mark resident for good (glibc keeps memory freed in
// the middle of its heaps), and trimming the heap afterwards walks every thread's arena.
#pragma once

#include <cstddef>
#include <filesystem>
#include <map>
#include <new>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/status.hpp"

namespace lanecast::core {

// Bump allocation from mapped blocks. Constructing one makes it the calling thread's current
// arena, the one ScratchAllocator draws from, until it is destroyed; arenas nest.
class ScratchArena {
 public:
  // The first block holds `expected_bytes` (at least 64 KiB); each next one doubles.
  explicit ScratchArena(std::size_t expected_bytes = 0);
  ~ScratchArena();
  ScratchArena(const ScratchArena&) = delete;
  ScratchArena& operator=(const ScratchArena&) = delete;

  // `bytes`, aligned for any type; throws std::bad_alloc when the kernel maps no more.
  void* allocate(std::size_t bytes);

  // Constructs a T in the arena. It is never destroyed: its memory, and all it allocated through
  // ScratchAllocator, goes with the arena (a tree's destructor would only walk it).
  template <typename T, typename... Args>
  T& make(Args&&... args) {
    return *new (allocate(sizeof(T))) T(std::forward<Args>(args)...);
  }

  std::size_t bytes_mapped() const { return mapped_; }
  bool owns(const void* p) const;

  static ScratchArena* current();  // this thread's, or null

 private:
  struct Block {
    std::byte* data;
    std::size_t size;
  };
  std::vector<Block> blocks_;
  std::byte* next_ = nullptr;
  std::byte* end_ = nullptr;
  std::size_t mapped_ = 0;
  std::size_t first_block_;
  ScratchArena* previous_;
};

// A stateless allocator over the thread's current ScratchArena. Deallocation does nothing: the
// arena takes its memory back whole. Allocating with no current arena is a bug, and throws.
template <typename T>
struct ScratchAllocator {
  using value_type = T;
  ScratchAllocator() = default;
  template <typename U>
  ScratchAllocator(const ScratchAllocator<U>&) {}  // NOLINT(google-explicit-constructor)
  T* allocate(std::size_t n) {
    static_assert(alignof(T) <= alignof(std::max_align_t));
    ScratchArena* arena = ScratchArena::current();
    if (arena == nullptr)
      throw std::logic_error("ScratchAllocator: no ScratchArena on this thread");
    if (n > (std::size_t{1} << 40) / sizeof(T)) throw std::bad_alloc();
    return static_cast<T*>(arena->allocate(n * sizeof(T)));
  }
  void deallocate(T*, std::size_t) {}
  friend bool operator==(const ScratchAllocator&, const ScratchAllocator&) { return true; }
};

using ScratchString = std::basic_string<char, std::char_traits<char>, ScratchAllocator<char>>;

// nlohmann's JSON with every allocation in the current ScratchArena.
using ScratchJson = nlohmann::basic_json<std::map, std::vector, ScratchString, bool, std::int64_t,
                                         std::uint64_t, double, ScratchAllocator>;

// The whole of a file, read into `arena` (valid while it lives). Not found, unreadable, or
// changed size while read: an error that names the file.
Result<std::string_view> read_file_into(ScratchArena& arena, const std::filesystem::path& path);

}  // namespace lanecast::core
