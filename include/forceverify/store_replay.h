// The online self-supervised loop with a durable store: every processed instance is
// persisted (raw samples, decision, verified label, truth) before the next one is decided,
// and a run on a store that already holds part of the stream resumes where it stopped, with
// a verifier rebuilt from the store (TrialStore::RebuildVerifier) that makes exactly the
// decisions an uninterrupted run makes. `forceverify experiment online --store FILE` and the
// store tests use it.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "forceverify/status.h"
#include "forceverify/store.h"
#include "forceverify/trace.h"
#include "forceverify/verifier.h"

namespace forceverify {

struct StoredOnlineOptions {
  std::string task = "default";  // the store task the stream belongs to
  VerifierOptions verifier;      // must match the options of the run being resumed
  // Process at most this many new instances in this call (< 0: to the end of the stream);
  // lets tests and operators stop a replay halfway.
  int64_t max_new = -1;
};

struct StoredOnlineResult {
  int64_t task_id = 0;
  int64_t resumed_at = 0;     // stream position of the first instance processed now
  int64_t processed_now = 0;  // instances processed (and persisted) by this call
  TrialStore::RebuildInfo rebuild;        // what was replayed from the store
  std::vector<Decision> decisions;        // of the instances processed now, in order
  std::vector<int64_t> trial_ids;         // their store ids
  Counters counters;                      // of the verifier after the call (whole stream)
};

// Processes `stream` (in processing order) from the first position the store does not hold
// yet. Position i must be stored as trace id stream[i].trace.id; a store holding another
// stream (different ids at a stored position, or more trials than the stream) is kConflict.
// The oracle is asked with the stream position as trial id (SimulatedOracle::Create(stream)
// fits). stream[i].label, when set, is kept as the truth for the metrics. Durable: an
// instance is committed (trial + decision + label in one transaction) before the next is
// decided; a crash loses at most the instance in flight.
Result<StoredOnlineResult> RunOnlineWithStore(TrialStore& store, std::span<const Trial> stream,
                                              VerificationOracle& oracle,
                                              const StoredOnlineOptions& options);

}  // namespace forceverify
