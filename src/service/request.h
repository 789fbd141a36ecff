// Parsing and validation of the service's request bodies and path parameters (private).
// Pure functions of their input: no I/O, no state, safe to call from any thread; the fuzz
// test drives them directly and through HTTP.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "forceverify/service.h"
#include "forceverify/status.h"
#include "forceverify/trace.h"
#include "forceverify/verifier.h"

namespace forceverify::service {

// Largest JSON nesting accepted in any body (the submit body needs 3).
inline constexpr int kMaxJsonDepth = 8;
inline constexpr size_t kMaxChannels = 32;

// POST /v1/tasks/{task}/trials body:
//   {"samples": {"fz": [..], "fx": [..], ...} | [..fz..],
//    "sample_rate_hz": 500, "start_time_s": 1765620000.0, "trace_id": "FERA2025_..."}
// samples: channel name -> equally long arrays of finite numbers with |x| <= max_abs_sample;
// channel names are fx fy fz mx my mz or lower-case [a-z0-9_]{1,32}; the task's feature axis
// is required. sample_rate_hz must equal the task's (relative tolerance 1e-9) and the length
// `expected_samples` when > 0. start_time_s and trace_id (<= 128 printable chars) optional.
// Unknown keys are refused. InvalidArgument naming the field and value otherwise.
Result<Trace> ParseSubmitBody(std::string_view body, const TaskConfig& task,
                              int64_t expected_samples);

// The checks ParseSubmitBody applies, for a Trace from an in-process source (capture):
// the task's rate, `expected_samples` when > 0, the feature axis present, every sample
// finite with |x| <= max_abs_sample. InvalidArgument naming the channel and index.
Status ValidateTrace(const Trace& trace, const TaskConfig& task, int64_t expected_samples);

// POST /v1/trials/{id}/label body: {"label": "positive"|"negative"|true|false|1|0,
//   "source": "height_check"|"operator"|"import"|"simulator" (default height_check),
//   "note": "<= 256 chars"}.
struct LabelRequest {
  Label label = Label::kNegative;
  LabelSource source = LabelSource::kHeightCheck;
  std::string note;
};
Result<LabelRequest> ParseLabelBody(std::string_view body);

// A trial id from a path or query: decimal, 1..2^63-1. InvalidArgument naming `what`.
Result<int64_t> ParsePositiveId(std::string_view text, std::string_view what);
// A non-negative integer query parameter no larger than `max`.
Result<int64_t> ParseQueryInt(std::string_view text, std::string_view what, int64_t max);

// Task names: 1..64 of [A-Za-z0-9_.-].
bool ValidTaskName(std::string_view name);

// The HTTP status for an error code: InvalidArgument 400, NotFound 404, Conflict 409,
// Unavailable 503, everything else 500.
int HttpStatusFor(ErrorCode code);
// {"error": {"code": "InvalidArgument", "message": "..."}}
std::string ErrorBody(const Error& error);
std::string ErrorBody(std::string_view code, std::string_view message);

}  // namespace forceverify::service
