// Reading what comes from outside: every file lanecast reads (models, configs, keys, highD CSVs)
// goes through read_regular_file, which opens it without blocking, refuses what is not a regular
// file once links are followed (a FIFO would hang the reader, /dev/zero never ends), checks its
// size against a limit before reading and stops a read that runs past it (a file that grows).
// JSON from outside is checked for nesting before it is parsed: the parser is iterative, but a
// copy or merge of a deep tree recurses, and a few hundred thousand levels overflow the stack.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "core/status.hpp"

namespace lanecast::core {

inline constexpr std::uint64_t kMiB = std::uint64_t{1} << 20;
// Defaults; the service's model limit is configurable (service.max_model_mib).
inline constexpr std::uint64_t kModelFileLimit = 64 * kMiB;  // the shipped models are ~4 MB
inline constexpr std::uint64_t kConfigFileLimit = 1 * kMiB;
inline constexpr std::uint64_t kKeyFileLimit = 1 * kMiB;
inline constexpr std::uint64_t kRecordingFileLimit = 8192 * kMiB;  // a highD tracks file: ~50 MB

// The file's bytes; an error that names the file and what was expected when it is not a regular
// file, cannot be opened or read, or holds more than `max_bytes` (`limit_name` says which setting
// sets it, if any).
Result<std::string> read_regular_file(const std::filesystem::path& path, std::uint64_t max_bytes,
                                      std::string_view limit_name = "");

// Asks the kernel to back a large buffer with transparent huge pages (advice only): filling a
// 60 MB buffer otherwise costs ~15,000 page faults.
void advise_huge_pages(void* data, std::size_t bytes);

// Objects and arrays nested at most `max_depth` deep in JSON text (strings and escapes skipped);
// an error naming the byte where it goes deeper. The text need not be valid JSON otherwise.
inline constexpr int kJsonDepthLimit = 64;  // lanecast's files nest 5 deep
Status check_json_depth(std::string_view text, int max_depth = kJsonDepthLimit);

}  // namespace lanecast::core
