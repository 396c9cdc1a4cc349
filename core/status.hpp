// Status and Result<T>: how lanecast reports failures that the outside world causes (files,
// configuration, wire data). Programmer errors are asserts, not Statuses.
#pragma once

#include <cassert>
#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace lanecast::core {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,     // a value the caller gave is out of range or malformed
  kNotFound,            // a file or entry does not exist
  kIoError,             // reading or writing failed
  kParseError,          // a file does not follow its format
  kFailedPrecondition,  // the data cannot serve the request (e.g. no lane changes)
  kCancelled,           // the caller asked for the work to stop before it was done
};

// The result of an operation that can fail. Cheap to copy when ok.
class [[nodiscard]] Status {
 public:
  Status() = default;
  static Status ok() { return Status(); }
  static Status invalid_argument(std::string message) {
    return Status(StatusCode::kInvalidArgument, std::move(message));
  }
  static Status not_found(std::string message) {
    return Status(StatusCode::kNotFound, std::move(message));
  }
  static Status io_error(std::string message) {
    return Status(StatusCode::kIoError, std::move(message));
  }
  static Status parse_error(std::string message) {
    return Status(StatusCode::kParseError, std::move(message));
  }
  static Status failed_precondition(std::string message) {
    return Status(StatusCode::kFailedPrecondition, std::move(message));
  }
  static Status cancelled(std::string message) {
    return Status(StatusCode::kCancelled, std::move(message));
  }

  bool is_ok() const { return code_ == StatusCode::kOk; }
  explicit operator bool() const { return is_ok(); }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }

  // Returns this status with `context` prepended ("context: message"), for errors that travel up.
  Status with_context(const std::string& context) const {
    if (is_ok()) return *this;
    return Status(code_, context + ": " + message_);
  }

 private:
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

// Either a value or a non-ok Status.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}         // NOLINT(google-explicit-constructor)
  Result(Status status) : status_(std::move(status)) {  // NOLINT(google-explicit-constructor)
    assert(!status_.is_ok() && "a Result built from a Status must carry an error");
  }

  bool is_ok() const { return value_.has_value(); }
  explicit operator bool() const { return is_ok(); }
  const Status& status() const { return status_; }

  T& value() & {
    assert(is_ok());
    return *value_;
  }
  const T& value() const& {
    assert(is_ok());
    return *value_;
  }
  T&& value() && {
    assert(is_ok());
    return std::move(*value_);
  }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  std::optional<T> value_;
  Status status_;
};

}  // namespace lanecast::core

// Returns early from the enclosing function when `expr` yields a non-ok Status.
#define LANECAST_RETURN_IF_ERROR(expr)                      \
  do {                                                      \
    ::lanecast::core::Status _lanecast_status = (expr);     \
    if (!_lanecast_status.is_ok()) return _lanecast_status; \
  } while (false)
