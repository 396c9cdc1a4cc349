// A thin C++ layer over Cyclone DDS's C API: return codes become exceptions in one place (setup
// only; the hot path checks codes itself), entities and QoS objects are owned by RAII handles.
#pragma once

#include <dds/dds.h>

#include <array>
#include <chrono>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace lanecast::wire {

class DdsError : public std::runtime_error {
 public:
  DdsError(const std::string& what, dds_return_t code);
  dds_return_t code() const { return code_; }

 private:
  dds_return_t code_;
};

// Throws DdsError("<what>: <Cyclone's message>") when `rc` is negative; returns it otherwise.
dds_return_t check(dds_return_t rc, const char* what);
// The message of a negative return code.
std::string error_text(dds_return_t rc);

// Owns an entity handle (participant, topic, reader, writer, waitset, condition...). Deleting a
// participant deletes its children; handles of children whose parent went first are harmless.
class Entity {
 public:
  Entity() = default;
  // Takes `handle` (checked: a negative one throws with `what`).
  Entity(dds_entity_t handle, const char* what) : handle_(check(handle, what)) {}
  ~Entity() { reset(); }
  Entity(Entity&& other) noexcept : handle_(std::exchange(other.handle_, 0)) {}
  Entity& operator=(Entity&& other) noexcept {
    if (this != &other) {
      reset();
      handle_ = std::exchange(other.handle_, 0);
    }
    return *this;
  }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;

  dds_entity_t get() const { return handle_; }
  explicit operator bool() const { return handle_ > 0; }
  void reset();

 private:
  dds_entity_t handle_ = 0;
};

// Owns a dds_qos_t.
class Qos {
 public:
  Qos() : qos_(dds_create_qos()) {}
  ~Qos() { dds_delete_qos(qos_); }
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  dds_qos_t* get() const { return qos_; }

  Qos& reliable(dds_duration_t max_blocking = DDS_MSECS(100));
  Qos& best_effort();
  Qos& keep_last(int depth);
  Qos& keep_all();
  Qos& transient_local();
  Qos& deadline(dds_duration_t period);
  Qos& liveliness_automatic(dds_duration_t lease);
  Qos& lifespan(dds_duration_t duration);
  Qos& exclusive_ownership(int strength);
  Qos& partitions(const std::vector<std::string>& names);

 private:
  dds_qos_t* qos_;
};

// Takes every sample `reader` holds, a loan of up to 16 at a time, and calls
// on_sample(static_cast<const T*>(data), info) for each (invalid samples too: check info).
template <class T, class OnSample>
void take_each(dds_entity_t reader, OnSample&& on_sample) {
  constexpr std::size_t kTake = 16;
  std::array<void*, kTake> samples{};
  std::array<dds_sample_info_t, kTake> infos{};
  for (;;) {
    samples.fill(nullptr);
    const int n = dds_take(reader, samples.data(), infos.data(), kTake, kTake);
    if (n <= 0) return;
    for (std::size_t i = 0; i < static_cast<std::size_t>(n); ++i) {
      on_sample(static_cast<const T*>(samples[i]), infos[i]);
    }
    dds_return_loan(reader, samples.data(), n);
    if (static_cast<std::size_t>(n) < kTake) return;
  }
}

// The entity's GUID as 32 hex digits (logs: which participant a peer sees).
std::string guid_text(dds_entity_t entity);

// Waits until `writer` has matched a reader (woken by its PUBLICATION_MATCHED status, not by
// polling), or `timeout` passed; true when matched.
bool wait_for_reader(dds_entity_t writer, std::chrono::nanoseconds timeout);

}  // namespace lanecast::wire
