// lanecast loadgen's options are checked before it touches DDS: a bad one is an error naming it.
#include "clients/loadgen.hpp"

#include <gtest/gtest.h>

namespace lanecast::clients {
namespace {

TEST(Loadgen, RejectsATakeCoalesceOutsideItsRangeBeforeStarting) {
  for (const int us : {-1, 10001}) {
    LoadgenOptions o;
    o.take_coalesce_us = us;
    const auto report = run_loadgen(o, nullptr);
    ASSERT_FALSE(report.is_ok()) << us;
    EXPECT_NE(report.status().message().find("take coalesce"), std::string::npos)
        << report.status().message();
  }
}

}  // namespace
}  // namespace lanecast::clients
