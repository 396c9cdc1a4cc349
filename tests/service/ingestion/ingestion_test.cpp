#include "service/ingestion/ingestion.hpp"

#include <gtest/gtest.h>

namespace lanecast::service {
namespace {

// The served model's window shape reaches the ingestion thread packed in one atomic word.
TEST(Ingestion, AWindowShapeSurvivesPacking) {
  for (const WindowShape shape :
       {WindowShape{}, WindowShape{5, 10, true}, WindowShape{1000, 25}, WindowShape{1, 1, true}}) {
    EXPECT_EQ(Ingestion::unpack_window(Ingestion::pack_window(shape)), shape)
        << shape.frames << " " << shape.stride << " " << shape.pad_history;
  }
}

}  // namespace
}  // namespace lanecast::service
