#include "core/data/highd_io.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <system_error>

#include "core/data/file_read.hpp"
#include "core/data/number_text.hpp"

#ifdef __linux__
#include <sys/mman.h>
#endif

namespace lanecast::core {
namespace {

// ---------------------------------------------------------------------------------------------
// Column tables. Each file is described once, in highD's column order, by a table of columns that
// both the reader and the writer use, so the two cannot disagree.

enum class Format { kFixed2, kScientific6 };

// How the reader stores a cell: plain ints and doubles go straight to a member (the fast path),
// anything else through the column's parse function.
enum class CellKind : std::uint8_t { kInt, kDouble, kOther };

template <typename Row>
struct Column {
  std::string_view name;
  // Parses `cell` into `row`; on failure returns false and leaves what was expected in `expected`.
  bool (*parse)(std::string_view cell, Row& row, const char*& expected);
  void (*format)(const Row& row, std::string& out);
  CellKind kind = CellKind::kOther;
  std::size_t offset = 0;  // of the int or double member in Row
  // An int column not in highD: read when the header has it, written only when some row is not 0.
  bool optional = false;
};

template <auto Member, Format kFormat = Format::kFixed2>
struct Field {
  template <typename Row>
  static bool parse(std::string_view cell, Row& row, const char*& expected) {
    using T = std::remove_reference_t<decltype(row.*Member)>;
    if constexpr (std::is_same_v<T, int>) {
      expected = "an integer";
      return parse_int(cell, row.*Member);
    } else if constexpr (std::is_same_v<T, double>) {
      expected = "a finite number";
      return parse_double(cell, row.*Member);
    } else {
      static_assert(std::is_same_v<T, std::string>);
      expected = "a text without commas";
      row.*Member = std::string(cell);
      return true;
    }
  }
  template <typename Row>
  static void format(const Row& row, std::string& out) {
    using T = std::remove_cvref_t<decltype(row.*Member)>;
    if constexpr (std::is_same_v<T, int>) {
      append_int(out, row.*Member);
    } else if constexpr (std::is_same_v<T, double>) {
      if constexpr (kFormat == Format::kFixed2) {
        append_fixed(out, row.*Member, 2);
      } else {
        append_scientific(out, row.*Member, 6);
      }
    } else {
      out += row.*Member;
    }
  }
};

template <typename Row, auto Member, Format kFormat = Format::kFixed2>
Column<Row> column(std::string_view name, bool optional = false) {
  using T = std::remove_cvref_t<decltype(std::declval<Row&>().*Member)>;
  const Row probe{};
  const auto offset = static_cast<std::size_t>(reinterpret_cast<const char*>(&(probe.*Member)) -
                                               reinterpret_cast<const char*>(&probe));
  const CellKind kind = std::is_same_v<T, int>      ? CellKind::kInt
                        : std::is_same_v<T, double> ? CellKind::kDouble
                                                    : CellKind::kOther;
  return {name,
          &Field<Member, kFormat>::template parse<Row>,
          &Field<Member, kFormat>::template format<Row>,
          kind,
          offset,
          optional};
}

// Scans one cell starting at `p` (up to ',' or `end`) and parses it as a plain decimal
// ("-12.34", "7"): the common case of highD's files, in one pass. Returns false (and leaves `p`)
// when the cell is anything else, for the general parser to decide.
inline bool scan_plain_decimal(const char*& p, const char* end, std::int64_t& mantissa,
                               int& fraction_digits, bool& negative) {
  const char* q = p;
  negative = q != end && *q == '-';
  if (negative) ++q;
  std::uint64_t m = 0;
  int digits = 0;
  int fraction = -1;
  for (; q != end; ++q) {
    const char c = *q;
    if (c >= '0' && c <= '9') {
      m = m * 10 + static_cast<std::uint64_t>(c - '0');
      ++digits;
      if (fraction >= 0) ++fraction;
    } else if (c == '.' && fraction < 0) {
      fraction = 0;
    } else {
      break;
    }
  }
  if (digits == 0 || digits > 15 || (q != end && *q != ',')) return false;
  mantissa = static_cast<std::int64_t>(m);
  fraction_digits = fraction < 0 ? 0 : fraction;
  p = q;
  return true;
}

bool parse_markings(std::string_view cell, std::vector<double>& out) {
  out.clear();
  if (cell.empty()) return false;
  std::size_t start = 0;
  while (start <= cell.size()) {
    std::size_t end = cell.find(';', start);
    if (end == std::string_view::npos) end = cell.size();
    double value = 0.0;
    if (!parse_double(cell.substr(start, end - start), value)) return false;
    if (!out.empty() && value <= out.back()) return false;  // ascending
    out.push_back(value);
    start = end + 1;
  }
  return true;
}

void format_markings(const std::vector<double>& markings, std::string& out) {
  for (std::size_t i = 0; i < markings.size(); ++i) {
    if (i > 0) out += ';';
    append_fixed(out, markings[i], 2);
  }
}

const std::array<Column<RecordingMeta>, 15>& recording_meta_columns() {
  using R = RecordingMeta;
  static const std::array<Column<R>, 15> columns = {{
      column<R, &R::id>("id"),
      column<R, &R::frame_rate>("frameRate"),
      column<R, &R::location_id>("locationId"),
      column<R, &R::speed_limit_mps>("speedLimit"),
      column<R, &R::month>("month"),
      column<R, &R::week_day>("weekDay"),
      column<R, &R::start_time>("startTime"),
      column<R, &R::duration_s, Format::kScientific6>("duration"),
      column<R, &R::total_driven_distance_m>("totalDrivenDistance"),
      column<R, &R::total_driven_time_s>("totalDrivenTime"),
      column<R, &R::num_vehicles>("numVehicles"),
      column<R, &R::num_cars>("numCars"),
      column<R, &R::num_trucks>("numTrucks"),
      {"upperLaneMarkings",
       [](std::string_view cell, R& row, const char*& expected) {
         expected = "ascending numbers separated by ';'";
         return parse_markings(cell, row.upper_lane_markings_m);
       },
       [](const R& row, std::string& out) { format_markings(row.upper_lane_markings_m, out); }},
      {"lowerLaneMarkings",
       [](std::string_view cell, R& row, const char*& expected) {
         expected = "ascending numbers separated by ';'";
         return parse_markings(cell, row.lower_lane_markings_m);
       },
       [](const R& row, std::string& out) { format_markings(row.lower_lane_markings_m, out); }},
  }};
  return columns;
}

const std::array<Column<TrackMeta>, 16>& tracks_meta_columns() {
  using T = TrackMeta;
  static const std::array<Column<T>, 16> columns = {{
      column<T, &T::id>("id"),
      column<T, &T::width_m>("width"),
      column<T, &T::height_m>("height"),
      column<T, &T::initial_frame>("initialFrame"),
      column<T, &T::final_frame>("finalFrame"),
      column<T, &T::num_frames>("numFrames"),
      {"class",
       [](std::string_view cell, T& row, const char*& expected) {
         expected = "'Car' or 'Truck'";
         if (cell == "Car") {
           row.vehicle_class = VehicleClass::kCar;
         } else if (cell == "Truck") {
           row.vehicle_class = VehicleClass::kTruck;
         } else {
           return false;
         }
         return true;
       },
       [](const T& row, std::string& out) {
         out += row.vehicle_class == VehicleClass::kTruck ? "Truck" : "Car";
       }},
      column<T, &T::driving_direction>("drivingDirection"),
      column<T, &T::traveled_distance_m>("traveledDistance"),
      column<T, &T::min_x_velocity_mps>("minXVelocity"),
      column<T, &T::max_x_velocity_mps>("maxXVelocity"),
      column<T, &T::mean_x_velocity_mps>("meanXVelocity"),
      column<T, &T::min_dhw_m>("minDHW"),
      column<T, &T::min_thw_s>("minTHW"),
      column<T, &T::min_ttc_s>("minTTC"),
      column<T, &T::num_lane_changes>("numLaneChanges"),
  }};
  return columns;
}

const std::array<Column<TrackRow>, 26>& tracks_columns() {
  using T = TrackRow;
  static const std::array<Column<T>, 26> columns = {{
      column<T, &T::frame>("frame"),
      column<T, &T::id>("id"),
      column<T, &T::x_m>("x"),
      column<T, &T::y_m>("y"),
      column<T, &T::width_m>("width"),
      column<T, &T::height_m>("height"),
      column<T, &T::x_velocity_mps>("xVelocity"),
      column<T, &T::y_velocity_mps>("yVelocity"),
      column<T, &T::x_acceleration_mps2>("xAcceleration"),
      column<T, &T::y_acceleration_mps2>("yAcceleration"),
      column<T, &T::front_sight_distance_m>("frontSightDistance"),
      column<T, &T::back_sight_distance_m>("backSightDistance"),
      column<T, &T::dhw_m>("dhw"),
      column<T, &T::thw_s>("thw"),
      column<T, &T::ttc_s>("ttc"),
      column<T, &T::preceding_x_velocity_mps>("precedingXVelocity"),
      column<T, &T::preceding_id>("precedingId"),
      column<T, &T::following_id>("followingId"),
      column<T, &T::left_preceding_id>("leftPrecedingId"),
      column<T, &T::left_alongside_id>("leftAlongsideId"),
      column<T, &T::left_following_id>("leftFollowingId"),
      column<T, &T::right_preceding_id>("rightPrecedingId"),
      column<T, &T::right_alongside_id>("rightAlongsideId"),
      column<T, &T::right_following_id>("rightFollowingId"),
      column<T, &T::lane_id>("laneId"),
      column<T, &T::indicator>("indicator", true),
  }};
  return columns;
}

// ---------------------------------------------------------------------------------------------
// A CSV table reader for highD's files: no quoting, '\n' or "\r\n" line ends, a header row.

std::string quote(std::string_view s, std::size_t max = 40) {
  std::string out = "'";
  out += s.substr(0, max);
  if (s.size() > max) out += "...";
  out += "'";
  return out;
}

// The lines of a table's text, numbered from 1 for the errors: '\n' or "\r\n" ends, a leading
// UTF-8 byte-order mark (some spreadsheet tools write one) skipped.
class LineReader {
 public:
  LineReader(std::string_view text, std::string_view file_name)
      : text_(text), file_name_(file_name), pos_(text.substr(0, 3) == "\xEF\xBB\xBF" ? 3 : 0) {}

  bool next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    std::size_t end = text_.find('\n', pos_);
    if (end == std::string_view::npos) end = text_.size();
    line = text_.substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = end + 1;
    ++line_number_;
    return true;
  }
  bool at_end() const { return pos_ >= text_.size(); }
  // "file:line" and, when given, ": column 'name'".
  std::string where(std::string_view column_name = {}) const {
    std::string s = std::string(file_name_) + ":" + std::to_string(line_number_);
    if (!column_name.empty()) s += ": column '" + std::string(column_name) + "'";
    return s;
  }

 private:
  std::string_view text_;
  std::string_view file_name_;
  std::size_t pos_;
  std::size_t line_number_ = 0;
};

constexpr std::size_t kUnknownColumn = std::numeric_limits<std::size_t>::max();

// Maps each cell position of the header to one of `columns` (kUnknownColumn for the columns we
// do not know); every one of `columns` must appear, once.
template <typename Row, std::size_t N>
Status map_header(std::string_view header, const LineReader& lines,
                  const std::array<Column<Row>, N>& columns,
                  std::vector<std::size_t>& column_of_cell) {
  std::array<bool, N> found{};
  for (std::size_t start = 0; start <= header.size();) {
    std::size_t end = header.find(',', start);
    if (end == std::string_view::npos) end = header.size();
    const std::string_view name = header.substr(start, end - start);
    std::size_t index = kUnknownColumn;
    for (std::size_t c = 0; c < N; ++c) {
      if (columns[c].name == name) index = c;
    }
    if (index != kUnknownColumn) {
      if (found[index])
        return Status::parse_error(lines.where() + ": column " + quote(name) + " appears twice");
      found[index] = true;
    }
    column_of_cell.push_back(index);
    start = end + 1;
  }
  for (std::size_t c = 0; c < N; ++c) {
    if (!found[c] && !columns[c].optional) {
      return Status::parse_error(lines.where() + ": missing column '" +
                                 std::string(columns[c].name) + "' in the header");
    }
  }
  return Status::ok();
}

// The fast path for a numeric cell: a plain decimal at `p` stored straight into the row's field,
// `p` moved past it. False (and `p` where it was) for anything else, which the column's own
// parser then reads or reports (e.g. "7.0" in an int column).
template <typename Row>
bool read_plain_number(const char*& p, const char* end, const Column<Row>& column, Row& row) {
  const char* cell_begin = p;
  std::int64_t mantissa = 0;
  int fraction_digits = 0;
  bool negative = false;
  if (!scan_plain_decimal(p, end, mantissa, fraction_digits, negative)) {
    p = cell_begin;
    return false;
  }
  char* field = reinterpret_cast<char*>(&row) + column.offset;
  if (column.kind == CellKind::kDouble) {
    static constexpr std::array<double, 16> kPow10 = {1e0, 1e1, 1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                                      1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15};
    // Exact: both operands are exact doubles, so the division rounds correctly.
    const double v =
        static_cast<double>(mantissa) / kPow10[static_cast<std::size_t>(fraction_digits)];
    const double value = negative ? -v : v;
    std::memcpy(field, &value, sizeof value);
    return true;
  }
  if (fraction_digits == 0 && p - cell_begin - (negative ? 1 : 0) <= 9 &&
      std::find(cell_begin, p, '.') == p) {
    const int value = static_cast<int>(negative ? -mantissa : mantissa);
    std::memcpy(field, &value, sizeof value);
    return true;
  }
  p = cell_begin;
  return false;
}

// One data line into `row`: exactly as many cells as the header has.
template <typename Row, std::size_t N>
Status parse_row(std::string_view line, const LineReader& lines,
                 const std::array<Column<Row>, N>& columns,
                 const std::vector<std::size_t>& column_of_cell, Row& row) {
  const std::size_t num_cells = column_of_cell.size();
  std::size_t cell_index = 0;
  const char* p = line.data();
  const char* const end = p + line.size();
  while (true) {
    if (cell_index >= num_cells) {
      return Status::parse_error(lines.where() + ": more than " + std::to_string(num_cells) +
                                 " cells, expected as many as the header has");
    }
    const std::size_t c = column_of_cell[cell_index];
    const bool numeric = c != kUnknownColumn && columns[c].kind != CellKind::kOther;
    if (!numeric || !read_plain_number(p, end, columns[c], row)) {
      const char* cell_begin = p;
      const char* cell_end =
          static_cast<const char*>(std::memchr(p, ',', static_cast<std::size_t>(end - p)));
      if (cell_end == nullptr) cell_end = end;
      p = cell_end;
      if (c != kUnknownColumn) {
        const std::string_view cell(cell_begin, static_cast<std::size_t>(cell_end - cell_begin));
        const char* expected = "";
        if (!columns[c].parse(cell, row, expected)) {
          return Status::parse_error(lines.where(columns[c].name) + ": expected " + expected +
                                     ", got " + quote(cell));
        }
      }
    }
    ++cell_index;
    if (p == end) break;
    ++p;  // the comma
  }
  if (cell_index != num_cells) {
    return Status::parse_error(lines.where() + ": truncated row, expected " +
                               std::to_string(num_cells) + " cells, got " +
                               std::to_string(cell_index));
  }
  return Status::ok();
}

template <typename Row, std::size_t N>
Status parse_table(std::string_view text, std::string_view file_name,
                   const std::array<Column<Row>, N>& columns, std::vector<Row>& out) {
  out.clear();
  LineReader lines(text, file_name);
  std::string_view header;
  if (!lines.next(header)) {
    return Status::parse_error(std::string(file_name) + ": empty file, expected a header line");
  }
  std::vector<std::size_t> column_of_cell;
  if (Status s = map_header(header, lines, columns, column_of_cell); !s.is_ok()) return s;
  std::string_view line;
  while (lines.next(line)) {
    if (line.empty()) {
      if (lines.at_end()) break;  // a final empty line
      return Status::parse_error(lines.where() + ": empty line, expected " +
                                 std::to_string(column_of_cell.size()) + " cells");
    }
    Row row{};
    if (Status s = parse_row(line, lines, columns, column_of_cell, row); !s.is_ok()) return s;
    out.push_back(std::move(row));
  }
  return Status::ok();
}

// Whether some row holds a value other than 0 in int column `column`.
template <typename Row>
bool any_set(const std::vector<Row>& rows, const Column<Row>& column) {
  return std::any_of(rows.begin(), rows.end(), [&](const Row& row) {
    int value = 0;
    std::memcpy(&value, reinterpret_cast<const char*>(&row) + column.offset, sizeof value);
    return value != 0;
  });
}

template <typename Row, std::size_t N>
std::string format_table(const std::vector<Row>& rows, const std::array<Column<Row>, N>& columns) {
  std::array<bool, N> written{};
  for (std::size_t c = 0; c < N; ++c)
    written[c] = !columns[c].optional || any_set(rows, columns[c]);
  std::string out;
  out.reserve(64 + rows.size() * N * 7);
  std::string_view separator;
  for (std::size_t c = 0; c < N; ++c) {
    if (!written[c]) continue;
    out += separator;
    out += columns[c].name;
    separator = ",";
  }
  out += '\n';
  for (const Row& row : rows) {
    separator = {};
    for (std::size_t c = 0; c < N; ++c) {
      if (!written[c]) continue;
      out += separator;
      columns[c].format(row, out);
      separator = ",";
    }
    out += '\n';
  }
  return out;
}

std::string recording_prefix(int id) {
  char buffer[16];
  std::snprintf(buffer, sizeof buffer, "%02d", id);
  return buffer;
}

}  // namespace

// -----------------------------------------------------------------------------------------------

RecordingFiles recording_files(const std::filesystem::path& dir, int id) {
  const std::string prefix = recording_prefix(id);
  return {dir / (prefix + "_recordingMeta.csv"), dir / (prefix + "_tracksMeta.csv"),
          dir / (prefix + "_tracks.csv")};
}

Result<std::vector<int>> list_recordings(const std::filesystem::path& dir) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) {
    return Status::not_found(dir.string() + ": not a directory");
  }
  std::vector<int> ids;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    constexpr std::string_view kSuffix = "_tracks.csv";
    if (name.size() <= kSuffix.size() || !name.ends_with(kSuffix)) continue;
    const std::string_view digits(name.data(), name.size() - kSuffix.size());
    int id = 0;
    if (!parse_int(digits, id) || id <= 0) continue;
    const RecordingFiles files = recording_files(dir, id);
    if (files.tracks.filename() != entry.path().filename()) continue;  // e.g. "1_" instead of "01_"
    if (std::filesystem::exists(files.recording_meta, ec) &&
        std::filesystem::exists(files.tracks_meta, ec)) {
      ids.push_back(id);
    }
  }
  if (ec) return Status::io_error(dir.string() + ": " + ec.message());
  std::sort(ids.begin(), ids.end());
  return ids;
}

Result<std::string> read_file(const std::filesystem::path& path) {
  return read_regular_file(path, kRecordingFileLimit);
}

namespace {
std::filesystem::path temporary_of(const std::filesystem::path& path) {
  return path.string() + ".tmp";
}
}  // namespace

Status check_writable(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    return Status::invalid_argument(path.string() + ": is a folder, expected a file to write");
  }
  const std::filesystem::path tmp = temporary_of(path);
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) {
    return Status::io_error(path.string() + ": cannot be written: " + std::strerror(errno));
  }
  std::fclose(f);
  std::filesystem::remove(tmp, ec);
  return Status::ok();
}

Status write_file(const std::filesystem::path& path, std::string_view text) {
  const std::filesystem::path tmp = temporary_of(path);
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) {
    return Status::io_error(path.string() + ": cannot create: " + std::strerror(errno));
  }
  const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  const bool closed = std::fclose(f) == 0;
  std::error_code ec;
  if (!written || !closed) {
    std::filesystem::remove(tmp, ec);
    return Status::io_error(path.string() + ": write failed");
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) return Status::io_error(path.string() + ": " + ec.message());
  return Status::ok();
}

Result<RecordingMeta> parse_recording_meta(std::string_view text, std::string_view file_name) {
  std::vector<RecordingMeta> rows;
  LANECAST_RETURN_IF_ERROR(parse_table(text, file_name, recording_meta_columns(), rows));
  if (rows.size() != 1) {
    return Status::parse_error(std::string(file_name) + ": expected exactly one data row, got " +
                               std::to_string(rows.size()));
  }
  RecordingMeta& meta = rows.front();
  if (meta.frame_rate <= 0 || meta.frame_rate > 1000) {
    return Status::parse_error(std::string(file_name) +
                               ":2: column 'frameRate': expected frames per second in 1..1000, "
                               "got " +
                               std::to_string(meta.frame_rate));
  }
  if (meta.upper_lane_markings_m.size() < 2 || meta.lower_lane_markings_m.size() < 2) {
    return Status::parse_error(std::string(file_name) +
                               ":2: expected at least two lane markings per carriageway");
  }
  if (meta.upper_lane_markings_m.back() >= meta.lower_lane_markings_m.front()) {
    return Status::parse_error(std::string(file_name) +
                               ":2: expected the upper carriageway's markings above the lower's");
  }
  return std::move(meta);
}

Result<std::vector<TrackMeta>> parse_tracks_meta(std::string_view text,
                                                 std::string_view file_name) {
  std::vector<TrackMeta> rows;
  LANECAST_RETURN_IF_ERROR(parse_table(text, file_name, tracks_meta_columns(), rows));
  return rows;
}

Result<std::vector<TrackRow>> parse_tracks(std::string_view text, std::string_view file_name) {
  std::vector<TrackRow> rows;
  // A tracks row takes ~100 bytes of text: reserve once instead of growing through a 50 MB file.
  rows.reserve(text.size() / 90 + 16);
  advise_huge_pages(rows.data(), rows.capacity() * sizeof(TrackRow));
  LANECAST_RETURN_IF_ERROR(parse_table(text, file_name, tracks_columns(), rows));
  return rows;
}

namespace {

// The last frame a recording can hold; highD's duration is frames / frameRate. (Computed in
// double: a huge duration must not overflow the int.)
int last_frame_of(const RecordingMeta& meta) {
  const double last_frame = std::ceil(meta.duration_s * meta.frame_rate - 1e-6) + 1.0;
  return meta.duration_s > 0.0 && last_frame < std::numeric_limits<int>::max()
             ? static_cast<int>(last_frame)
             : std::numeric_limits<int>::max();
}

// tracksMeta against itself and recordingMeta: ids 1.. in order, frames within the recording,
// counts of cars and trucks. An error message without the file's name.
std::string check_tracks(const RecordingMeta& meta, const std::vector<TrackMeta>& tracks) {
  const int max_frame = last_frame_of(meta);
  int cars = 0;
  int trucks = 0;
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    const TrackMeta& t = tracks[i];
    const std::string where =
        "tracksMeta line " + std::to_string(i + 2) + " (id " + std::to_string(t.id) + ")";
    if (t.id != static_cast<int>(i) + 1) {
      return where + ": expected id " + std::to_string(i + 1) +
             " (ids are 1-based, contiguous and in order)";
    }
    if (t.initial_frame < 1 || t.final_frame < t.initial_frame || t.final_frame > max_frame) {
      return where + ": frames " + std::to_string(t.initial_frame) + ".." +
             std::to_string(t.final_frame) + " out of range 1.." + std::to_string(max_frame);
    }
    if (t.num_frames != t.final_frame - t.initial_frame + 1) {
      return where + ": numFrames " + std::to_string(t.num_frames) +
             " does not match finalFrame - initialFrame + 1";
    }
    if (t.driving_direction != 1 && t.driving_direction != 2) {
      return where + ": drivingDirection must be 1 or 2, got " +
             std::to_string(t.driving_direction);
    }
    if (!(t.width_m > 0.0) || !(t.height_m > 0.0)) {
      return where + ": width and height must be positive";
    }
    (t.vehicle_class == VehicleClass::kTruck ? trucks : cars)++;
  }
  if (meta.num_vehicles != static_cast<int>(tracks.size()) || meta.num_cars != cars ||
      meta.num_trucks != trucks) {
    return "recordingMeta counts " + std::to_string(meta.num_vehicles) + " vehicles (" +
           std::to_string(meta.num_cars) + " cars, " + std::to_string(meta.num_trucks) +
           " trucks) but tracksMeta has " + std::to_string(tracks.size()) + " (" +
           std::to_string(cars) + ", " + std::to_string(trucks) + ")";
  }
  return "";
}

// tracks against tracksMeta: rows grouped by track in id order, one per frame of the track, lane
// ids among the markings' bands.
std::string check_rows(const RecordingMeta& meta, const std::vector<TrackMeta>& tracks,
                       const std::vector<TrackRow>& rows) {
  const int num_bands =
      static_cast<int>(meta.upper_lane_markings_m.size() + meta.lower_lane_markings_m.size()) + 1;
  std::size_t r = 0;
  for (const TrackMeta& t : tracks) {
    for (int f = t.initial_frame; f <= t.final_frame; ++f, ++r) {
      const std::string where = "tracks line " + std::to_string(r + 2);
      if (r >= rows.size()) {
        return where + ": file ends before track " + std::to_string(t.id) +
               " reaches its finalFrame " + std::to_string(t.final_frame);
      }
      const TrackRow& row = rows[r];
      if (row.id != t.id || row.frame != f) {
        return where + ": expected id " + std::to_string(t.id) + " at frame " + std::to_string(f) +
               " (as tracksMeta says), got id " + std::to_string(row.id) + " at frame " +
               std::to_string(row.frame);
      }
      if (row.lane_id < 1 || row.lane_id > num_bands) {
        return where + ": column 'laneId': expected 1.." + std::to_string(num_bands) +
               " (from the lane markings), got " + std::to_string(row.lane_id);
      }
      if (row.indicator < 0 || row.indicator >= kIndicatorCodes) {
        return where + ": column 'indicator': expected 0 (unknown), 1 (off), 2 (left) or " +
               "3 (right), got " + std::to_string(row.indicator);
      }
    }
  }
  if (r != rows.size()) {
    return "tracks line " + std::to_string(r + 2) + ": row of id " + std::to_string(rows[r].id) +
           " beyond what tracksMeta declares";
  }
  return "";
}

// Neighbour ids must name vehicles present in the same frame.
std::string check_neighbours(const Recording& recording) {
  static constexpr std::array<std::pair<int TrackRow::*, std::string_view>, 8> kNeighbours = {{
      {&TrackRow::preceding_id, "precedingId"},
      {&TrackRow::following_id, "followingId"},
      {&TrackRow::left_preceding_id, "leftPrecedingId"},
      {&TrackRow::left_alongside_id, "leftAlongsideId"},
      {&TrackRow::left_following_id, "leftFollowingId"},
      {&TrackRow::right_preceding_id, "rightPrecedingId"},
      {&TrackRow::right_alongside_id, "rightAlongsideId"},
      {&TrackRow::right_following_id, "rightFollowingId"},
  }};
  const int num_tracks = static_cast<int>(recording.tracks.size());
  for (std::size_t i = 0; i < recording.rows.size(); ++i) {
    const TrackRow& row = recording.rows[i];
    for (const auto& [member, column_name] : kNeighbours) {
      const int other = row.*member;
      if (other == 0) continue;
      if (other < 0 || other > num_tracks || other == row.id ||
          recording.row_at(other, row.frame) == nullptr) {
        return "tracks line " + std::to_string(i + 2) + ": column '" + std::string(column_name) +
               "': id " + std::to_string(other) + " is not another vehicle present in frame " +
               std::to_string(row.frame);
      }
    }
  }
  return "";
}

}  // namespace

Result<Recording> assemble_recording(RecordingMeta meta, std::vector<TrackMeta> tracks,
                                     std::vector<TrackRow> rows, std::string_view name) {
  const auto error = [&](const std::string& message) {
    return Status::parse_error(std::string(name) + ": " + message);
  };
  if (std::string e = check_tracks(meta, tracks); !e.empty()) return error(e);
  if (std::string e = check_rows(meta, tracks, rows); !e.empty()) return error(e);
  Recording recording;
  recording.meta = std::move(meta);
  recording.tracks = std::move(tracks);
  recording.rows = std::move(rows);
  recording.build_indexes();
  if (std::string e = check_neighbours(recording); !e.empty()) return error(e);
  return recording;
}

Result<Recording> read_recording(const std::filesystem::path& dir, int id) {
  const RecordingFiles files = recording_files(dir, id);
  Result<std::string> meta_text = read_file(files.recording_meta);
  if (!meta_text) return meta_text.status();
  Result<std::string> tracks_meta_text = read_file(files.tracks_meta);
  if (!tracks_meta_text) return tracks_meta_text.status();
  Result<std::string> tracks_text = read_file(files.tracks);
  if (!tracks_text) return tracks_text.status();

  Result<RecordingMeta> meta = parse_recording_meta(*meta_text, files.recording_meta.string());
  if (!meta) return meta.status();
  Result<std::vector<TrackMeta>> tracks =
      parse_tracks_meta(*tracks_meta_text, files.tracks_meta.string());
  if (!tracks) return tracks.status();
  Result<std::vector<TrackRow>> rows = parse_tracks(*tracks_text, files.tracks.string());
  if (!rows) return rows.status();
  return assemble_recording(std::move(*meta), std::move(*tracks), std::move(*rows),
                            (dir / recording_prefix(id)).string());
}

Result<std::vector<Recording>> read_recordings(const std::vector<std::filesystem::path>& dirs,
                                               const std::vector<int>& only) {
  std::vector<Recording> out;
  std::map<int, std::string> seen;
  for (const std::filesystem::path& dir : dirs) {
    Result<std::vector<int>> ids = list_recordings(dir);
    if (!ids) return ids.status();
    if (ids->empty()) {
      return Status::not_found(dir.string() +
                               ": no highD recording (NN_tracks.csv, NN_tracksMeta.csv, "
                               "NN_recordingMeta.csv) in this folder");
    }
    for (int id : *ids) {
      if (!only.empty() && std::find(only.begin(), only.end(), id) == only.end()) continue;
      if (const auto it = seen.find(id); it != seen.end()) {
        return Status::invalid_argument("recording " + std::to_string(id) + " is in both " +
                                        it->second + " and " + dir.string());
      }
      seen[id] = dir.string();
      Result<Recording> r = read_recording(dir, id);
      if (!r) return r.status();
      out.push_back(std::move(*r));
    }
  }
  for (int id : only) {
    if (!seen.count(id))
      return Status::not_found("recording " + std::to_string(id) + " is not in the given folders");
  }
  return out;
}

std::string format_recording_meta(const RecordingMeta& meta) {
  return format_table(std::vector<RecordingMeta>{meta}, recording_meta_columns());
}
std::string format_tracks_meta(const std::vector<TrackMeta>& tracks) {
  return format_table(tracks, tracks_meta_columns());
}
std::string format_tracks(const std::vector<TrackRow>& rows) {
  return format_table(rows, tracks_columns());
}

Status write_recording(const Recording& recording, const std::filesystem::path& dir) {
  const RecordingFiles files = recording_files(dir, recording.meta.id);
  LANECAST_RETURN_IF_ERROR(write_file(files.recording_meta, format_recording_meta(recording.meta)));
  LANECAST_RETURN_IF_ERROR(write_file(files.tracks_meta, format_tracks_meta(recording.tracks)));
  return write_file(files.tracks, format_tracks(recording.rows));
}

}  // namespace lanecast::core
