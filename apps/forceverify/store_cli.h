// `forceverify experiment online --store FILE`: the online loop persisted to a trial store and
// resumed on the next run (implemented in cmd_store.cc, called from cmd_experiment.cc).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "forceverify/status.h"
#include "forceverify/trace.h"
#include "forceverify/verifier.h"

namespace forceverify::cli {

struct OnlineStoreOptions {
  std::string path;             // empty: no store (the in-memory experiment)
  std::string task = "online";  // store task of the replay
  int64_t max_new = -1;         // stop after this many new instances (< 0: to the end)
};

// Registers --store, --store-task, --store-max-new on `cmd`.
void AddOnlineStoreOptions(CLI::App* cmd, OnlineStoreOptions* options);

// One online run over `trials` (dataset order; given_order ? that order : ShuffledOrder(n,
// seed)) with l = l_values[0] (InvalidArgument when more than one l is given), the
// simulator's oracle answering with the trials' labels, every instance persisted to the
// store; a store already holding part of the run resumes it. Prints a summary unless quiet.
Status RunOnlineStored(const OnlineStoreOptions& options, const std::vector<Trial>& trials,
                       VerifierOptions verifier, std::span<const double> l_values,
                       bool given_order, uint64_t seed, bool quiet);

}  // namespace forceverify::cli
