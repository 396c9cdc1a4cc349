// A fixed-capacity ring of the newest values: pushing onto a full ring drops the oldest. The
// session manager keeps each vehicle's history and window in one, so a sample costs a copy, not
// an allocation (a std::deque allocates a node for every push of a 512-byte Scene).
#pragma once

#include <algorithm>
#include <cassert>
#include <cstddef>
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
  void push_back(const T& value) {
    assert(!slots_.empty());
    if (full()) {
      slots_[first_] = value;
      first_ = wrap(first_ + 1);
    } else {
      slots_[wrap(first_ + size_)] = value;
      ++size_;
    }
  }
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
  // Changes the capacity, keeping the newest values that fit.
  void set_capacity(std::size_t capacity) {
    std::vector<T> slots(capacity);
    const std::size_t keep = size_ < capacity ? size_ : capacity;
    for (std::size_t i = 0; i < keep; ++i) slots[i] = (*this)[size_ - keep + i];
    slots_ = std::move(slots);
    first_ = 0;
    size_ = keep;
  }
  // Copies the values into `out`, oldest first, replacing what it held (its capacity is reused).
  void copy_to(std::vector<T>& out) const {
    out.clear();
    out.reserve(size_);
    const std::size_t tail = std::min(size_, slots_.size() - first_);  // before the wrap
    out.insert(out.end(), slots_.begin() + static_cast<std::ptrdiff_t>(first_),
               slots_.begin() + static_cast<std::ptrdiff_t>(first_ + tail));
    out.insert(out.end(), slots_.begin(),
               slots_.begin() + static_cast<std::ptrdiff_t>(size_ - tail));
  }

 private:
  // An index below 2 * capacity, brought into the slots (cheaper than %).
  std::size_t wrap(std::size_t i) const { return i >= slots_.size() ? i - slots_.size() : i; }

  std::vector<T> slots_;
  std::size_t first_ = 0;  // index of the oldest
  std::size_t size_ = 0;
};

}  // namespace lanecast::service
