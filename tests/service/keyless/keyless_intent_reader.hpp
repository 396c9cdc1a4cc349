// A reader of lanecastd's intent topic whose type has no key, as a plain ROS 2 message or an IDL
// copied without its @key gives: same topic and type name, a NO_KEY reader on the wire.
#pragma once

#include <string>

#include "wire/dds.hpp"

namespace lanecast::testing {

class KeylessIntentReader {
 public:
  KeylessIntentReader(int domain, const std::string& partition);
  // Samples taken so far.
  std::size_t take();

 private:
  wire::Entity participant_;
  wire::Entity topic_;
  wire::Entity subscriber_;
  wire::Entity reader_;
  std::size_t taken_ = 0;
};

}  // namespace lanecast::testing
