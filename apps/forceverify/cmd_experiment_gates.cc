// forceverify experiment gates: the gate comparison (docs/GATES.md) on the simulated cell at
// several difficulties and, with --data, on a real dataset, from one command.
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>

#include "cli_util.h"
#include "commands.h"
#include "forceverify/experiment.h"
#include "forceverify/gate_compare.h"
#include "forceverify/io/dataset.h"
#include "forceverify/sim.h"

namespace forceverify::cli {
namespace {

struct GatesCli {
  std::string data;  // a real dataset, compared after the simulated settings
  DataOptions data_options;
  std::string difficulties = "0.3,0.5,0.7";  // simulated settings; "none" to skip
  int sim_trials = 704;
  int sim_positives = 297;
  uint64_t sim_seed = 1;
  std::string rules;  // comma-separated specs instead of the default sweep
  int k = 11;
  std::string metric = "cosine";
  int runs = 10;
  uint64_t seed = 1;
  int bootstrap = 20;
  int refit_every = 20;
  double verification_time = 5.0;
  std::string report;
  bool no_figures = false;
  int threads = 0;
  bool quiet = false;
};

Result<std::vector<double>> ParseList(const std::string& text, const char* option) {
  std::vector<double> out;
  if (text == "none") return out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    size_t used = 0;
    double v = 0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !std::isfinite(v)) {
      return InvalidArgument(fmt::format("{}: not a number: '{}' (in '{}')", option, item, text));
    }
    out.push_back(v);
  }
  return out;
}

Status Run(const GatesCli& o) {
  auto params = MakeFeatureParams(o.data_options);
  if (!params) return std::unexpected(params.error());
  GateCompareOptions options;
  options.verifier.features = *params;
  options.verifier.k = o.k;
  auto metric = Metric::Parse(o.metric);
  if (!metric) return InvalidArgument("--metric: " + metric.error().message);
  options.verifier.metric = *metric;
  options.verifier.bootstrap_min_total = o.bootstrap;
  options.verifier.refit_every = o.refit_every;
  options.verifier.verification_time_s = o.verification_time;
  if (auto st = options.verifier.Validate(); !st) return st;
  options.runs = o.runs;
  options.seed = o.seed;
  options.threads = o.threads;
  if (!o.rules.empty()) {
    std::stringstream ss(o.rules);
    std::string spec;
    while (std::getline(ss, spec, ',')) {
      auto rule = ParseDecisionRule(spec);
      if (!rule) return InvalidArgument("--rules: " + rule.error().message);
      options.candidates.push_back({spec.substr(0, spec.find(':')), spec, 0});
    }
  }
  auto difficulties = ParseList(o.difficulties, "--difficulties");
  if (!difficulties) return std::unexpected(difficulties.error());
  if (difficulties->empty() && o.data.empty()) {
    return InvalidArgument("--difficulties none needs --data (nothing to compare)");
  }

  std::vector<GateComparison> settings;
  auto compare = [&](const std::vector<Trial>& trials, const std::string& setting) -> Status {
    auto features = ComputeFeatures(trials, *params, setting);
    if (!features) return std::unexpected(features.error());
    auto result = RunGateComparison(*features, setting, options);
    if (!result) return std::unexpected(result.error());
    if (!o.quiet) std::printf("%s", GateComparisonMarkdown(*result).c_str());
    std::fflush(stdout);
    settings.push_back(std::move(*result));
    return {};
  };
  for (double difficulty : *difficulties) {
    SimOptions sim;
    sim.trials = o.sim_trials;
    sim.positives = o.sim_positives;
    sim.seed = o.sim_seed;
    sim.difficulty = difficulty;
    auto ds = SimulateDataset(sim);
    if (!ds) return std::unexpected(ds.error());
    if (auto st = compare(ds->trials, fmt::format("simulated cell, difficulty {}", difficulty));
        !st) {
      return st;
    }
  }
  if (!o.data.empty()) {
    auto load = MakeLoadOptions(o.data_options, /*allow_unlabelled=*/false);
    if (!load) return std::unexpected(load.error());
    auto ds = io::LoadDataset(o.data, *load);
    if (!ds) return std::unexpected(ds.error());
    if (auto st = compare(ds->trials, o.data); !st) return st;
  }
  if (!o.report.empty()) {
    if (auto st = WriteGateReport(o.report, settings, !o.no_figures); !st) return st;
    if (!o.quiet) std::printf("Report written to %s/\n", o.report.c_str());
  }
  return {};
}

}  // namespace

void AddExperimentGatesCommand(CLI::App* experiment, int* exit_code) {
  auto o = std::make_shared<GatesCli>();
  auto* cmd = experiment->add_subcommand(
      "gates",
      "Gate comparison: every gate over a parameter sweep and the l-Value rule, online protocol, "
      "simulated cell at several difficulties and --data (docs/GATES.md)");
  cmd->add_option("--data", o->data,
                  "A real dataset to compare on as well (e.g. /work/shared/data/fera)");
  AddDataOptions(cmd, &o->data_options);
  cmd->add_option("--difficulties", o->difficulties,
                  "Simulated-cell difficulties, comma separated, or none")
      ->capture_default_str();
  cmd->add_option("--sim-trials", o->sim_trials, "Simulated cell: trials")->capture_default_str();
  cmd->add_option("--sim-positives", o->sim_positives, "Simulated cell: positives")
      ->capture_default_str();
  cmd->add_option("--sim-seed", o->sim_seed, "Simulated cell: seed")->capture_default_str();
  cmd->add_option("--rules", o->rules, "Comma-separated rule specs instead of the default sweep");
  cmd->add_option("--k", o->k, "Neighbours")->capture_default_str();
  cmd->add_option("--metric", o->metric, "cosine, euclidean, manhattan, minkowski:P")
      ->capture_default_str();
  cmd->add_option("--runs", o->runs, "Seeded shuffled runs per rule")->capture_default_str();
  cmd->add_option("--seed", o->seed, "Base seed: run r shuffles with seed + r")
      ->capture_default_str();
  cmd->add_option("--bootstrap", o->bootstrap, "Bootstrap: minimum base size")
      ->capture_default_str();
  cmd->add_option("--refit-every", o->refit_every, "Processed instances between refits")
      ->capture_default_str();
  cmd->add_option("--verification-time", o->verification_time,
                  "Seconds a skipped verification saves")
      ->capture_default_str();
  cmd->add_option("--report", o->report, "Write gates.md/csv/json and the figure into this folder");
  cmd->add_flag("--no-figures", o->no_figures, "Write the .gp script but do not run gnuplot");
  cmd->add_option("--threads", o->threads, "Worker threads (0: all cores)")->capture_default_str();
  cmd->add_flag("--quiet", o->quiet, "Do not print the tables");
  cmd->callback([o, exit_code] {
    if (auto st = Run(*o); !st) *exit_code = ReportError(st.error());
  });
}

}  // namespace forceverify::cli
