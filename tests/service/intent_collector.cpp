#include "tests/service/intent_collector.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <set>

#include "wire/conversions.hpp"

namespace lanecast::testing {

StateWriter::StateWriter(int domain_id, const std::string& partition, int depth)
    : topics_(wire::create_topics(domain_id)) {
  wire::Qos pq;
  pq.partitions({partition});
  publisher_ = wire::Entity(dds_create_publisher(topics_.participant.get(), pq.get(), nullptr),
                            "create publisher");
  wire::Qos wq;
  wire::vehicle_state_writer_qos(wq, depth);
  writer_ = wire::Entity(
      dds_create_writer(publisher_.get(), topics_.vehicle_state.get(), wq.get(), nullptr),
      "create VehicleState writer");
}

bool StateWriter::wait_for_reader(double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    dds_publication_matched_status_t st{};
    if (dds_get_publication_matched_status(writer_.get(), &st) >= 0 && st.current_count > 0) {
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

dds_return_t StateWriter::write(const wire::VehicleSample& sample) {
  lanecast_VehicleState w{};
  wire::sample_to_wire(sample, w);
  const dds_return_t rc = dds_write(writer_.get(), &w);
  dds_write_flush(writer_.get());
  return rc;
}

IntentCollector::IntentCollector(int domain_id, const std::string& partition,
                                 std::int64_t requested_deadline_ns, bool exclusive)
    : topics_(wire::create_topics(domain_id)) {
  wire::Qos pq;
  pq.partitions({partition});
  subscriber_ = wire::Entity(dds_create_subscriber(topics_.participant.get(), pq.get(), nullptr),
                             "create subscriber");
  wire::Qos rq;
  wire::intent_reader_qos(rq, 1, requested_deadline_ns, exclusive);
  dds_qset_history(rq.get(), DDS_HISTORY_KEEP_ALL, 0);  // a test keeps every intent
  reader_ =
      wire::Entity(dds_create_reader(subscriber_.get(), topics_.intent.get(), rq.get(), nullptr),
                   "create intent reader");
  wire::Qos sq;
  wire::status_qos(sq);
  dds_qset_history(sq.get(), DDS_HISTORY_KEEP_ALL, 0);
  status_reader_ =
      wire::Entity(dds_create_reader(subscriber_.get(), topics_.status.get(), sq.get(), nullptr),
                   "create status reader");
  thread_ = std::thread([this] { run(); });
}

IntentCollector::~IntentCollector() {
  stop_.store(true);
  thread_.join();
}

void IntentCollector::run() {
  constexpr int kMax = 256;
  void* samples[kMax];
  dds_sample_info_t infos[kMax];
  while (!stop_.load()) {
    bool any = false;
    samples[0] = nullptr;
    int n = dds_take(reader_.get(), samples, infos, kMax, kMax);
    if (n > 0) {
      any = true;
      const std::int64_t now = dds_time();
      // Each lanecastd has an intent writer per worker: the participant tells the processes apart.
      for (int i = 0; i < n; ++i) {
        const dds_instance_handle_t w = infos[i].publication_handle;
        if (!infos[i].valid_data || participant_of_.count(w) > 0) continue;
        dds_builtintopic_endpoint_t* e = dds_get_matched_publication_data(reader_.get(), w);
        participant_of_[w] = e != nullptr ? e->participant_instance_handle : 0;
        if (e != nullptr) dds_builtintopic_free_endpoint(e);
      }
      std::lock_guard lock(mutex_);
      for (int i = 0; i < n; ++i) {
        if (infos[i].valid_data) {
          const dds_instance_handle_t w = infos[i].publication_handle;
          intents_.push_back(
              {*static_cast<lanecast_LaneChangeIntent*>(samples[i]), now, w, participant_of_[w]});
        } else {
          ++unregistered_;
        }
      }
      dds_return_loan(reader_.get(), samples, n);
    }
    samples[0] = nullptr;
    n = dds_take(status_reader_.get(), samples, infos, kMax, kMax);
    if (n > 0) {
      std::lock_guard lock(mutex_);
      for (int i = 0; i < n; ++i) {
        if (infos[i].valid_data)
          statuses_.push_back(*static_cast<lanecast_ServiceStatus*>(samples[i]));
      }
      dds_return_loan(status_reader_.get(), samples, n);
    }
    if (!any) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

bool IntentCollector::wait_for_writer(double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    dds_subscription_matched_status_t st{};
    if (dds_get_subscription_matched_status(reader_.get(), &st) >= 0 && st.current_count > 0) {
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

bool IntentCollector::wait_for_participants(std::size_t n, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    std::array<dds_instance_handle_t, 64> writers{};
    const dds_return_t matched =
        dds_get_matched_publications(reader_.get(), writers.data(), writers.size());
    std::set<dds_instance_handle_t> participants;
    for (dds_return_t i = 0; i < std::min<dds_return_t>(matched, 64); ++i) {
      dds_builtintopic_endpoint_t* e =
          dds_get_matched_publication_data(reader_.get(), writers[static_cast<std::size_t>(i)]);
      if (e == nullptr) continue;
      participants.insert(e->participant_instance_handle);
      dds_builtintopic_free_endpoint(e);
    }
    if (participants.size() >= n) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

bool IntentCollector::wait_until_quiet(double quiet_s, double timeout_s) {
  const auto start = std::chrono::steady_clock::now();
  const auto quiet = std::chrono::duration<double>(quiet_s);
  std::size_t seen = count();
  auto last_change = start;
  while (std::chrono::steady_clock::now() - start < std::chrono::duration<double>(timeout_s)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    const std::size_t now_count = count();
    const auto now = std::chrono::steady_clock::now();
    if (now_count != seen) {
      seen = now_count;
      last_change = now;
    } else if (now - last_change >= quiet) {
      return true;
    }
  }
  return false;
}

std::vector<ReceivedIntent> IntentCollector::intents() {
  std::lock_guard lock(mutex_);
  return intents_;
}
std::size_t IntentCollector::count() {
  std::lock_guard lock(mutex_);
  return intents_.size();
}
std::size_t IntentCollector::unregistered() {
  std::lock_guard lock(mutex_);
  return unregistered_;
}
std::vector<lanecast_ServiceStatus> IntentCollector::statuses() {
  std::lock_guard lock(mutex_);
  return statuses_;
}
bool IntentCollector::wait_for(std::size_t n, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    if (count() >= n) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return count() >= n;
}
std::uint32_t IntentCollector::requested_incompatible() {
  dds_requested_incompatible_qos_status_t st{};
  dds_get_requested_incompatible_qos_status(reader_.get(), &st);
  return st.total_count;
}

}  // namespace lanecast::testing
