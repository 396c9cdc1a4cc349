// Reading and writing highD recordings (v1.0 CSV) exactly as published: columns found by header
// name, every field kept, numbers written in highD's own formats so that a recording read and
// written again is byte-identical. One column beyond highD's: the tracks' 'indicator' (the turn
// indicator, which lanecast's simulator records), read when present and written only when known.
//
// Every reader returns either a complete, consistent recording or an error naming the file, the
// line, the column and what was expected: nothing half-loaded.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/data/recording.hpp"
#include "core/status.hpp"

namespace lanecast::core {

// The three files of recording `id` in `dir`: NN_recordingMeta.csv, NN_tracksMeta.csv,
// NN_tracks.csv (NN is the id with at least two digits, as highD names them).
struct RecordingFiles {
  std::filesystem::path recording_meta;
  std::filesystem::path tracks_meta;
  std::filesystem::path tracks;
};
RecordingFiles recording_files(const std::filesystem::path& dir, int id);

// Ids of the recordings in `dir` (those with all three files), ascending.
Result<std::vector<int>> list_recordings(const std::filesystem::path& dir);

// Reads recording `id` from `dir` and checks that its three files agree with each other.
Result<Recording> read_recording(const std::filesystem::path& dir, int id);

// Reads the recordings of every folder in `dirs` (all of them, or only the ids in `only`).
// Recording ids must be unique across the folders, since splits and reports name recordings by id.
Result<std::vector<Recording>> read_recordings(const std::vector<std::filesystem::path>& dirs,
                                               const std::vector<int>& only = {});

// Parsers for the text of each file. `file_name` only labels error messages.
Result<RecordingMeta> parse_recording_meta(std::string_view text, std::string_view file_name);
Result<std::vector<TrackMeta>> parse_tracks_meta(std::string_view text, std::string_view file_name);
Result<std::vector<TrackRow>> parse_tracks(std::string_view text, std::string_view file_name);

// Checks that the three parts agree (ids, frames, counts, neighbour ids, lane ids) and builds the
// recording's indexes. `name` labels error messages (e.g. the recording's folder and id).
Result<Recording> assemble_recording(RecordingMeta meta, std::vector<TrackMeta> tracks,
                                     std::vector<TrackRow> rows, std::string_view name);

// The text of each file, in highD's header, column order and number formats.
std::string format_recording_meta(const RecordingMeta& meta);
std::string format_tracks_meta(const std::vector<TrackMeta>& tracks);
std::string format_tracks(const std::vector<TrackRow>& rows);

// Writes the three files of `recording` (named by recording.meta.id) into `dir`, which must exist.
Status write_recording(const Recording& recording, const std::filesystem::path& dir);

// Reads a whole regular file of at most kRecordingFileLimit bytes (read_regular_file).
Result<std::string> read_file(const std::filesystem::path& path);
// Writes `text` to `path` (through a temporary file renamed into place).
Status write_file(const std::filesystem::path& path, std::string_view text);
// Whether write_file(path, ...) could write there now: `path` is no folder and its temporary file
// can be created (it is removed again). For checking an output before the work that fills it.
Status check_writable(const std::filesystem::path& path);

}  // namespace lanecast::core
