#include "core/data/recording.hpp"

#include <algorithm>
#include <cassert>

namespace lanecast::core {

void Recording::build_indexes() {
  track_row_begin.assign(tracks.size() + 1, 0);
  int max_frame = 0;
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    assert(tracks[i].num_frames == tracks[i].final_frame - tracks[i].initial_frame + 1);
    track_row_begin[i + 1] = track_row_begin[i] + static_cast<std::size_t>(tracks[i].num_frames);
    max_frame = std::max(max_frame, tracks[i].final_frame);
  }
  assert(track_row_begin.back() == rows.size());

  // Counting sort of the rows by frame.
  frame_begin.assign(static_cast<std::size_t>(max_frame) + 1, 0);
  for (const TrackRow& r : rows) ++frame_begin[static_cast<std::size_t>(r.frame)];
  for (std::size_t f = 1; f < frame_begin.size(); ++f) frame_begin[f] += frame_begin[f - 1];
  // frame_begin[f] now counts the rows with frame <= f, so frame f's rows go to
  // [frame_begin[f-1], frame_begin[f]).
  frame_rows.assign(rows.size(), 0);
  std::vector<std::size_t> cursor(frame_begin.begin(), frame_begin.end() - 1);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto f = static_cast<std::size_t>(rows[i].frame);
    frame_rows[cursor[f - 1]++] = static_cast<std::uint32_t>(i);
  }
}

}  // namespace lanecast::core
