// The model being served. Workers take the current model once per batch, so a swap takes effect
// at a batch boundary: batches in flight finish on the model they started with (they hold a
// shared_ptr), the next batch uses the new one. Thread-safe.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>

#include "core/model/model.hpp"

namespace lanecast::service {

struct ServedModel {
  std::shared_ptr<const core::Model> model;
  std::filesystem::path path;
  std::int64_t loaded_unix_ns = 0;
  std::string sha256;  // of the file's bytes
};

class ModelStore {
 public:
  // The current model, or an empty ServedModel before the first load.
  ServedModel current() const;
  void swap(ServedModel next);
  std::uint64_t swaps() const;

 private:
  mutable std::mutex mutex_;
  ServedModel current_;
  std::uint64_t swaps_ = 0;
};

}  // namespace lanecast::service
