#include "service/dds/keyless_readers.hpp"

#include <gtest/gtest.h>

namespace lanecast::wire {
namespace {

// DDS partition matching: names equal, or one side a pattern the other matches; no partitions
// at all is the default partition "". (The DDS side is tested with real readers in
// Service.AKeylessIntentReaderIsCountedAndGetsNothing.)
TEST(KeylessReaders, PartitionsMeetAsDdsMatchesThem) {
  EXPECT_TRUE(partitions_meet({"segment-1"}, {"segment-1"}));
  EXPECT_FALSE(partitions_meet({"segment-1"}, {"segment-2"}));
  EXPECT_TRUE(partitions_meet({"segment-*"}, {"segment-2"}));
  EXPECT_TRUE(partitions_meet({"segment-2"}, {"segment-?"}));
  EXPECT_TRUE(partitions_meet({"a", "segment-2"}, {"b", "segment-2"}));
  EXPECT_TRUE(partitions_meet({}, {}));
  EXPECT_TRUE(partitions_meet({""}, {}));
  EXPECT_FALSE(partitions_meet({}, {"segment-1"}));
  EXPECT_FALSE(partitions_meet({"segment-1"}, {}));
}

}  // namespace
}  // namespace lanecast::wire
