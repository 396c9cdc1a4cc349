// A fixed-capacity ring of the newest values: pushing onto a full ring drops the oldest. The
// session manager keeps each vehicle's history and window in one, so a sample costs a copy, not
// an allocation (a std::deque allocates a node for every push of a 512-byte Scene).
#pragma once

#include <algorithm>
#include <cassert>
#include <cstddef>
#include <cstring>
#include <type_traits>
#include <utility>
#include <vector>

namespace lanecast::service {

template <typename T>
class Ring {
 public:
  explicit Ring(std::size_t capacity = 0) : slots_(capacity) {}

  std::size_t capacity() const { return slots_.size(); }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  bool full() const { return size_ == slots_.size(); }

  // Appends `value` as the newest; on a full ring the oldest is overwritten.
  void push_back(const T& value) { new_slot() = value; }
  // Appends a default value as the newest and returns it, to be filled in place.
  T& emplace_back() { return new_slot() = T{}; }
  void clear() {
    first_ = 0;
    size_ = 0;
  }
  // The i-th value, oldest first.
  const T& operator[](std::size_t i) const {
    assert(i < size_);
    return slots_[wrap(first_ + i)];
  }
  const T& back() const { return (*this)[size_ - 1]; }
  T& back() {
    assert(size_ > 0);
    return slots_[wrap(first_ + size_ - 1)];
  }
  // Changes the capacity, keeping the newest values that fit.
  void set_capacity(std::size_t capacity) {
    std::vector<T> slots(capacity);
    const std::size_t keep = size_ < capacity ? size_ : capacity;
    for (std::size_t i = 0; i < keep; ++i) slots[i] = (*this)[size_ - keep + i];
    slots_ = std::move(slots);
    first_ = 0;
    size_ = keep;
  }
  // Copies `count` values `stride` apart, ending with the newest, into `out`, oldest first
  // (size() must be at least (count - 1) * stride + 1).
  void copy_every_to(std::vector<T>& out, std::size_t count, std::size_t stride) const {
    if (stride == 1 && count == size_) return copy_to(out);
    assert(count >= 1 && (count - 1) * stride + 1 <= size_);
    out.resize(count);
    for (std::size_t t = 0; t < count; ++t) out[t] = (*this)[size_ - 1 - (count - 1 - t) * stride];
  }
  // The same where the ring holds fewer values than the span: the oldest value stands in for those
  // before it.
  void copy_every_padded_to(std::vector<T>& out, std::size_t count, std::size_t stride) const {
    assert(count >= 1 && size_ >= 1);
    out.resize(count);
    for (std::size_t t = 0; t < count; ++t) {
      const std::size_t back = (count - 1 - t) * stride;  // values before the newest
      out[t] = (*this)[back < size_ ? size_ - 1 - back : 0];
    }
  }
  // Copies the values into `out`, oldest first, replacing what it held (its capacity is reused,
  // and nothing is constructed when it already has the ring's size).
  void copy_to(std::vector<T>& out) const {
    // Two block copies: element by element, GCC copies a 512-byte Scene with a `rep movsq`
    // whose start-up cost dominated the session manager's time (session_bench).
    static_assert(std::is_trivially_copyable_v<T>);
    out.resize(size_);
    if (size_ == 0) return;
    const std::size_t tail = std::min(size_, slots_.size() - first_);  // before the wrap
    std::memcpy(out.data(), slots_.data() + first_, tail * sizeof(T));
    std::memcpy(out.data() + tail, slots_.data(), (size_ - tail) * sizeof(T));
  }

 private:
  // The slot after the newest value, counted in; on a full ring it is the oldest one's.
  T& new_slot() {
    assert(!slots_.empty());
    if (full()) {
      T& slot = slots_[first_];
      first_ = wrap(first_ + 1);
      return slot;
    }
    ++size_;
    return slots_[wrap(first_ + size_ - 1)];
  }
  // An index below 2 * capacity, brought into the slots (cheaper than %).
  std::size_t wrap(std::size_t i) const { return i >= slots_.size() ? i - slots_.size() : i; }

  std::vector<T> slots_;
  std::size_t first_ = 0;  // index of the oldest
  std::size_t size_ = 0;
};

}  // namespace lanecast::service
