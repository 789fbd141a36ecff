// The forceverify subcommands. Each Add*Command registers one subcommand (with --help) on the
// app; its callback sets *exit_code. Commands print one clear message and exit non-zero on
// bad input; they never throw across main().
#pragma once

#include <CLI/CLI.hpp>

#include "forceverify/status.h"

namespace forceverify::cli {

void AddFeaturesCommand(CLI::App& app, int* exit_code);
void AddClassifyCommand(CLI::App& app, int* exit_code);
void AddSimulateCommand(CLI::App& app, int* exit_code);
void AddExperimentCommand(CLI::App& app, int* exit_code);
// `experiment gates` (cmd_experiment_gates.cc), registered by AddExperimentCommand.
void AddExperimentGatesCommand(CLI::App* experiment, int* exit_code);
void AddStoreCommand(CLI::App& app, int* exit_code);
void AddServeCommand(CLI::App& app, int* exit_code);
void AddCaptureCommands(CLI::App& app, int* exit_code);  // capture, fake-robot

// Prints "forceverify: <error>" to stderr and returns the exit code for it (1, or 2 for
// invalid arguments).
int ReportError(const Error& error);

}  // namespace forceverify::cli
