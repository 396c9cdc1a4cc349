// Number <-> text conversions for the CSV files (exact, locale-free and fast: no iostreams), bytes
// as hex for digests and ids, and printf-style text for reports.
#pragma once

#include <array>
#include <charconv>
#include <cmath>
#include <cstdarg>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <system_error>

namespace lanecast::core {

// Parses all of `text` as a decimal integer (optional '-').
inline bool parse_int(std::string_view text, int& out) {
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, out);
  return ec == std::errc() && ptr == end;
}

// Parses all of `text` as a finite decimal number, correctly rounded like strtod.
// Plain decimals of up to 15 digits ("-12.34", most of highD) take an exact fast path: both the
// digits and the power of ten are exact doubles, so one IEEE division rounds correctly.
inline bool parse_double(std::string_view text, double& out) {
  static constexpr std::array<double, 16> kPow10 = {1e0, 1e1, 1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                                    1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15};
  const char* p = text.data();
  const char* const end = p + text.size();
  const bool negative = p != end && *p == '-';
  if (negative) ++p;
  std::uint64_t mantissa = 0;
  int digits = 0;
  int fraction_digits = 0;
  bool seen_point = false;
  for (; p != end; ++p) {
    const char c = *p;
    if (c >= '0' && c <= '9') {
      mantissa = mantissa * 10 + static_cast<std::uint64_t>(c - '0');
      ++digits;
      fraction_digits += seen_point ? 1 : 0;
    } else if (c == '.' && !seen_point) {
      seen_point = true;
    } else {
      break;
    }
  }
  if (p == end && digits > 0 && digits <= 15) {
    const double value =
        static_cast<double>(mantissa) / kPow10[static_cast<std::size_t>(fraction_digits)];
    out = negative ? -value : value;
    return true;
  }
  // Exponents, long mantissas and malformed text: the general parser decides.
  const char* const begin = text.data();
  const auto [ptr, ec] = std::from_chars(begin, end, out);
  return ec == std::errc() && ptr == end && std::isfinite(out);
}

inline void append_int(std::string& out, int value) {
  char buffer[16];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
}

// Appends `value` like printf("%.*f", precision, value).
inline void append_fixed(std::string& out, double value, int precision) {
  char buffer[64];
  const auto result =
      std::to_chars(buffer, buffer + sizeof buffer, value, std::chars_format::fixed, precision);
  if (result.ec != std::errc()) {  // only for huge magnitudes
    out += std::to_string(value);
    return;
  }
  out.append(buffer, result.ptr);
}

// Appends `value` like printf("%.*e", precision, value), e.g. 9.015600e+02.
inline void append_scientific(std::string& out, double value, int precision) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value,
                                    std::chars_format::scientific, precision);
  out.append(buffer, result.ptr);
}

// Lower-case hex of `size` bytes (digests, GUIDs).
inline std::string hex_text(const std::uint8_t* bytes, std::size_t size) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  out.reserve(2 * size);
  for (std::size_t i = 0; i < size; ++i) {
    out += kHex[bytes[i] >> 4];
    out += kHex[bytes[i] & 0xF];
  }
  return out;
}

// printf into a string (reports and tables; at most 1,023 characters).
__attribute__((format(printf, 1, 2))) inline std::string format_text(const char* pattern, ...) {
  char buffer[1024];
  va_list args;
  va_start(args, pattern);
  std::vsnprintf(buffer, sizeof buffer, pattern, args);
  va_end(args);
  return buffer;
}

}  // namespace lanecast::core
