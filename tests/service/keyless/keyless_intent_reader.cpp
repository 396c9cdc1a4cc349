#include "tests/service/keyless/keyless_intent_reader.hpp"

#include <array>

#include "keyless_intent.h"
#include "wire/topics.hpp"

namespace lanecast::testing {
namespace {

// The keyless type under the real type's name, without XTypes information (matched by name, as
// a client without type information would be).
const dds_topic_descriptor_t kKeylessIntent = {
    lanecast_keyless_LaneChangeIntent_desc.m_size,
    lanecast_keyless_LaneChangeIntent_desc.m_align,
    lanecast_keyless_LaneChangeIntent_desc.m_flagset &
        ~static_cast<uint32_t>(DDS_TOPIC_XTYPES_METADATA),
    0,
    "lanecast::LaneChangeIntent",
    nullptr,
    lanecast_keyless_LaneChangeIntent_desc.m_nops,
    lanecast_keyless_LaneChangeIntent_desc.m_ops,
    "",
    {nullptr, 0},
    {nullptr, 0},
    0};

}  // namespace

KeylessIntentReader::KeylessIntentReader(int domain, const std::string& partition) {
  participant_ =
      wire::Entity(dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr),
                   "create participant");
  topic_ = wire::Entity(
      dds_create_topic(participant_.get(), &kKeylessIntent, wire::kIntentTopic, nullptr, nullptr),
      "create keyless intent topic");
  wire::Qos sub;
  sub.partitions({partition});
  subscriber_ = wire::Entity(dds_create_subscriber(participant_.get(), sub.get(), nullptr),
                             "create subscriber");
  wire::Qos q;
  q.reliable().keep_last(16);
  reader_ = wire::Entity(dds_create_reader(subscriber_.get(), topic_.get(), q.get(), nullptr),
                         "create keyless intent reader");
}

std::size_t KeylessIntentReader::take() {
  std::array<void*, 16> samples{};
  std::array<dds_sample_info_t, 16> infos{};
  for (;;) {
    samples.fill(nullptr);
    const int n = dds_take(reader_.get(), samples.data(), infos.data(), samples.size(),
                           static_cast<uint32_t>(samples.size()));
    if (n <= 0) break;
    taken_ += static_cast<std::size_t>(n);
    dds_return_loan(reader_.get(), samples.data(), n);
  }
  return taken_;
}

}  // namespace lanecast::testing
