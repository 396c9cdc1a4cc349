#include "service/ingestion/instance_lifecycle.hpp"

#include <gtest/gtest.h>

namespace lanecast::service {
namespace {

dds_sample_info_t info(dds_instance_handle_t instance, bool alive, bool valid = true) {
  dds_sample_info_t i{};
  i.instance_handle = instance;
  i.instance_state = alive ? DDS_IST_ALIVE : DDS_IST_NOT_ALIVE_NO_WRITERS;
  i.valid_data = valid;
  return i;
}

// One sample through the calls the ingestion makes for it, the session manager holding it.
void sample(InstanceLifecycle& l, const dds_sample_info_t& i, std::int32_t vehicle,
            std::vector<std::int32_t>& leaving, bool more_follow = false,
            bool ends_full_take = false) {
  l.on_valid(i, vehicle);
  l.after_ingest(i, vehicle, /*held=*/true, more_follow, ends_full_take, leaving);
}

TEST(InstanceLifecycle, AVehicleLeavesAfterTheLastOfItsQueuedStatesOnce) {
  InstanceLifecycle l;
  std::vector<std::int32_t> leaving;
  l.begin_take(7, leaving);
  sample(l, info(7, true), 70, leaving);
  EXPECT_EQ(l.size(), 1U);
  // A backlog: three states queued after the unregister, all reporting it.
  l.begin_take(7, leaving);
  sample(l, info(7, false), 70, leaving, /*more_follow=*/true);
  sample(l, info(7, false), 70, leaving, /*more_follow=*/true);
  EXPECT_TRUE(leaving.empty());
  sample(l, info(7, false), 70, leaving);
  EXPECT_EQ(leaving, std::vector<std::int32_t>{70});
  EXPECT_EQ(l.size(), 0U);
}

TEST(InstanceLifecycle, AFullTakeCutShortDecidesAtTheNextTake) {
  InstanceLifecycle l;
  std::vector<std::int32_t> leaving;
  l.begin_take(3, leaving);
  sample(l, info(3, false), 30, leaving, false, /*ends_full_take=*/true);
  EXPECT_TRUE(leaving.empty());  // more of its states may wait
  l.begin_take(3, leaving);      // they did: the take starts with them
  EXPECT_TRUE(leaving.empty());
  sample(l, info(3, false), 30, leaving);
  EXPECT_EQ(leaving, std::vector<std::int32_t>{30});

  leaving.clear();
  sample(l, info(4, false), 40, leaving, false, /*ends_full_take=*/true);
  l.begin_take(5, leaving);  // another instance first: its states were all taken
  EXPECT_EQ(leaving, std::vector<std::int32_t>{40});

  leaving.clear();
  sample(l, info(6, false), 60, leaving, false, /*ends_full_take=*/true);
  l.reader_drained(leaving);
  EXPECT_EQ(leaving, std::vector<std::int32_t>{60});
  l.reader_drained(leaving);  // once
  EXPECT_EQ(leaving.size(), 1U);
}

TEST(InstanceLifecycle, AnInvalidSampleOfAKnownInstanceThatIsGoneMakesItsVehicleLeave) {
  InstanceLifecycle l;
  std::vector<std::int32_t> leaving;
  sample(l, info(9, true), 90, leaving);
  l.on_invalid(info(9, true, /*valid=*/false), leaving);  // alive: nothing
  EXPECT_TRUE(leaving.empty());
  l.on_invalid(info(8, false, false), leaving);  // never seen: nothing
  EXPECT_TRUE(leaving.empty());
  l.on_invalid(info(9, false, false), leaving);
  EXPECT_EQ(leaving, std::vector<std::int32_t>{90});
  EXPECT_EQ(l.size(), 0U);
}

TEST(InstanceLifecycle, RefusedIdsAreForgottenAndEvictedOnesPruned) {
  InstanceLifecycle l;
  std::vector<std::int32_t> leaving;
  for (std::int32_t v = 1; v <= 1000; ++v) {
    const dds_sample_info_t i = info(static_cast<dds_instance_handle_t>(v), true);
    l.on_valid(i, v);
    l.after_ingest(i, v, /*held=*/v <= 100, false, false, leaving);  // 900 refused
  }
  EXPECT_EQ(l.size(), 100U);
  EXPECT_TRUE(leaving.empty());
  // Evicted while registered: vehicles 1-50 are no longer held.
  l.prune(50, [](std::int32_t v) { return v > 50; });
  EXPECT_EQ(l.size(), 100U);  // within the slack of 64
  l.prune(20, [](std::int32_t v) { return v > 80; });
  EXPECT_EQ(l.size(), 20U);
}

}  // namespace
}  // namespace lanecast::service
