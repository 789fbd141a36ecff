// Recoverable errors as values: Result<T> = std::expected<T, Error>.
// Exceptions are reserved for programmer errors and never cross the CLI or HTTP boundary.
#pragma once

#include <expected>
#include <string>
#include <string_view>
#include <utility>

namespace forceverify {

enum class ErrorCode {
  kInvalidArgument,  // the caller's input is wrong (bad value, bad file content)
  kNotFound,         // a file, task, trial or column does not exist
  kIOError,          // the operating system refused a read or write
  kCorruption,       // stored data is damaged or foreign
  kUnavailable,      // a peer (robot, database lock) is not reachable now; retrying may help
  kConflict,         // the operation contradicts stored state (e.g. a second label)
  kInternal,         // a bug; reported, never turned into a positive verdict
};

std::string_view ErrorCodeName(ErrorCode code);

// An error with a message that names what is wrong and where (file, line, field, value).
struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;

  // "InvalidArgument: trial.csv:12: field FZ_Base: not a number: 'abc'"
  std::string ToString() const;
};

template <typename T>
using Result = std::expected<T, Error>;
using Status = std::expected<void, Error>;

inline std::unexpected<Error> MakeError(ErrorCode code, std::string message) {
  return std::unexpected<Error>(Error{code, std::move(message)});
}
inline std::unexpected<Error> InvalidArgument(std::string m) {
  return MakeError(ErrorCode::kInvalidArgument, std::move(m));
}
inline std::unexpected<Error> NotFound(std::string m) {
  return MakeError(ErrorCode::kNotFound, std::move(m));
}
inline std::unexpected<Error> IOError(std::string m) {
  return MakeError(ErrorCode::kIOError, std::move(m));
}
inline std::unexpected<Error> Corruption(std::string m) {
  return MakeError(ErrorCode::kCorruption, std::move(m));
}
inline std::unexpected<Error> Unavailable(std::string m) {
  return MakeError(ErrorCode::kUnavailable, std::move(m));
}
inline std::unexpected<Error> Conflict(std::string m) {
  return MakeError(ErrorCode::kConflict, std::move(m));
}
inline std::unexpected<Error> Internal(std::string m) {
  return MakeError(ErrorCode::kInternal, std::move(m));
}

}  // namespace forceverify
