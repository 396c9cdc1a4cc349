#include "tests/service/keyless/keyless_intent_reader.hpp"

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
  wire::take_each<void>(reader_.get(), [this](const void* /*sample*/,
                                              const dds_sample_info_t& /*info*/) { ++taken_; });
  return taken_;
}

}  // namespace lanecast::testing
