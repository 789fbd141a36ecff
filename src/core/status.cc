#include "forceverify/status.h"

namespace forceverify {

std::string_view ErrorCodeName(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument: return "InvalidArgument";
    case ErrorCode::kNotFound: return "NotFound";
    case ErrorCode::kIOError: return "IOError";
    case ErrorCode::kCorruption: return "Corruption";
    case ErrorCode::kUnavailable: return "Unavailable";
    case ErrorCode::kConflict: return "Conflict";
    case ErrorCode::kInternal: return "Internal";
  }
  return "Internal";
}

std::string Error::ToString() const {
  std::string out(ErrorCodeName(code));
  out += ": ";
  out += message;
  return out;
}

}  // namespace forceverify
