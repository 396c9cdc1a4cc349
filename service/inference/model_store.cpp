#include "service/inference/model_store.hpp"

namespace lanecast::service {

ServedModel ModelStore::current() const {
  std::lock_guard lock(mutex_);
  return current_;
}

void ModelStore::swap(ServedModel next) {
  std::lock_guard lock(mutex_);
  if (current_.model) ++swaps_;
  current_ = std::move(next);
}

std::uint64_t ModelStore::swaps() const {
  std::lock_guard lock(mutex_);
  return swaps_;
}

}  // namespace lanecast::service
