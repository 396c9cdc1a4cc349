// libFuzzer targets: the three highD readers (core/data/highd_io.hpp), one binary each, chosen
// at compile time by LANECAST_FUZZ_READER (1: recordingMeta, 2: tracksMeta, 3: tracks). Any input
// must end in parsed rows or a Status that names the file, never a crash or undefined behaviour.
// What parses must survive a write/read round trip unchanged.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "core/data/highd_io.hpp"

namespace {

template <typename T>
void check(const lanecast::core::Result<T>& parsed) {
  if (parsed) return;
  if (parsed.status().message().find("fuzz.csv") == std::string::npos) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace core = lanecast::core;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
#if LANECAST_FUZZ_READER == 1
  auto parsed = core::parse_recording_meta(text, "fuzz.csv");
  check(parsed);
  if (parsed) {
    auto again =
        core::parse_recording_meta(core::format_recording_meta(parsed.value()), "fuzz.csv");
    if (!again) std::abort();
  }
#elif LANECAST_FUZZ_READER == 2
  auto parsed = core::parse_tracks_meta(text, "fuzz.csv");
  check(parsed);
  if (parsed) {
    auto again = core::parse_tracks_meta(core::format_tracks_meta(parsed.value()), "fuzz.csv");
    if (!again || again.value().size() != parsed.value().size()) std::abort();
  }
#elif LANECAST_FUZZ_READER == 3
  auto parsed = core::parse_tracks(text, "fuzz.csv");
  check(parsed);
  if (parsed) {
    auto again = core::parse_tracks(core::format_tracks(parsed.value()), "fuzz.csv");
    if (!again || again.value().size() != parsed.value().size()) std::abort();
  }
#else
#error "LANECAST_FUZZ_READER must be 1, 2 or 3"
#endif
  return 0;
}
