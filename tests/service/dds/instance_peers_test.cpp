#include "service/dds/instance_peers.hpp"

#include <gtest/gtest.h>

namespace lanecast::wire {
namespace {

// (Peers over DDS: Service.ASecondServiceUnderTheSameName... and ADuplicateThatStartedUnseen...)
TEST(InstancePeers, OnlyAPrimaryStandbyPairMayShareAName) {
  EXPECT_TRUE(may_share_instance_name(10, 5));
  EXPECT_FALSE(may_share_instance_name(10, 10)) << "equal strengths: readers see both";
  EXPECT_FALSE(may_share_instance_name(-1, 5)) << "a SHARED writer beside an EXCLUSIVE one";
  EXPECT_FALSE(may_share_instance_name(-1, -1));
}

}  // namespace
}  // namespace lanecast::wire
