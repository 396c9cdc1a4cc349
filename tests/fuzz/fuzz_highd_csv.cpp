// libFuzzer targets: the three highD readers (core/data/highd_io.hpp), one binary each, chosen
// at compile time by LANECAST_FUZZ_READER (1: recordingMeta, 2: tracksMeta, 3: tracks). Any input
// must end in parsed rows or a Status that names the file, never a crash or undefined behaviour.
// What parses must survive a write/read round trip unchanged.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "core/data/highd_io.hpp"

namespace {

namespace core = lanecast::core;

template <typename T>
std::size_t count(const T& parsed) {
  if constexpr (requires { parsed.size(); }) {
    return parsed.size();
  } else {
    return 1;
  }
}

// Parses `text`; an error must name the file, and what parses must parse again, unchanged in
// size, after formatting.
template <typename Parse, typename Format>
void round_trip(std::string_view text, Parse parse, Format format) {
  const auto parsed = parse(text, "fuzz.csv");
  if (!parsed) {
    if (parsed.status().message().find("fuzz.csv") == std::string::npos) std::abort();
    return;
  }
  const auto again = parse(format(parsed.value()), "fuzz.csv");
  if (!again || count(again.value()) != count(parsed.value())) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
#if LANECAST_FUZZ_READER == 1
  round_trip(text, core::parse_recording_meta, core::format_recording_meta);
#elif LANECAST_FUZZ_READER == 2
  round_trip(text, core::parse_tracks_meta, core::format_tracks_meta);
#elif LANECAST_FUZZ_READER == 3
  round_trip(text, core::parse_tracks, core::format_tracks);
#else
#error "LANECAST_FUZZ_READER must be 1, 2 or 3"
#endif
  return 0;
}
