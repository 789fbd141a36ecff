// forceverify simulate: writes a simulated-cell dataset in the per-trial CSV format
// (<out>/sim_0000_True.csv, ...), readable by every command's --data.
#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "commands.h"
#include "forceverify/io/dataset.h"
#include "forceverify/sim.h"

namespace forceverify::cli {
namespace {

struct SimulateArgs {
  std::string out;
  std::string info;
  bool overwrite = false;
  SimOptions sim;
};

Status RunSimulate(const SimulateArgs& args) {
  namespace fs = std::filesystem;
  if (auto s = args.sim.Validate(); !s) return s;
  std::error_code ec;
  if (fs::exists(args.out, ec) && !args.overwrite) {
    for (const auto& entry : fs::directory_iterator(args.out, ec)) {
      if (entry.path().extension() == ".csv") {
        return InvalidArgument(
            fmt::format("--out {}: already holds CSV files (e.g. {}); choose an "
                        "empty folder or pass --overwrite",
                        args.out, entry.path().filename().string()));
      }
    }
  }
  auto dataset = SimulateDataset(args.sim);
  if (!dataset) return std::unexpected(dataset.error());
  if (args.overwrite && fs::exists(args.out, ec)) {
    for (const auto& entry : fs::directory_iterator(args.out, ec)) {
      const std::string name = entry.path().filename().string();
      if (name.starts_with("sim_") && entry.path().extension() == ".csv")
        fs::remove(entry.path(), ec);
    }
  }
  for (const Trial& trial : dataset->trials) {
    if (auto written = io::WriteTrialCsv(args.out, trial); !written) {
      return std::unexpected(written.error());
    }
  }
  if (!args.info.empty()) {
    std::ofstream info(args.info);
    if (!info) return IOError(fmt::format("{}: cannot open for writing", args.info));
    info << "id,label,contact_time_s,peak_n,plateau_n,bias_n,outlier\n";
    for (size_t i = 0; i < dataset->trials.size(); ++i) {
      const SimTrialInfo& t = dataset->info[i];
      info << fmt::format("{},{},{:.6g},{:.6g},{:.6g},{:.6g},{}\n", dataset->trials[i].trace.id,
                          t.label == Label::kPositive ? 1 : 0, t.contact_time_s, t.peak_n,
                          t.plateau_n, t.bias_n, SimOutlierName(t.outlier));
    }
    if (!info) return IOError(fmt::format("{}: write failed", args.info));
  }
  std::printf("%s",
              fmt::format("wrote {} simulated trials ({} positive, {} negative; seed {}, "
                          "difficulty {}) to {}\n",
                          args.sim.trials, args.sim.positives, args.sim.trials - args.sim.positives,
                          args.sim.seed, args.sim.difficulty, args.out)
                  .c_str());
  return {};
}

}  // namespace

void AddSimulateCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<SimulateArgs>();
  SimOptions& s = args->sim;
  auto* cmd = app.add_subcommand(
      "simulate",
      "Write a simulated-cell dataset (Fz insertion traces of the paper's part, 500 Hz, 2 s) in "
      "the per-trial CSV format; see docs/SIMULATOR.md");
  cmd->add_option("--out", args->out, "output folder (created)")->required();
  cmd->add_option("--trials", s.trials, "number of trials")->capture_default_str();
  cmd->add_option("--positives", s.positives, "positives among them (hole up)")
      ->capture_default_str();
  cmd->add_option("--seed", s.seed, "random seed (same seed, same traces)")->capture_default_str();
  cmd->add_option("--difficulty", s.difficulty,
                  "0 = class differences at full size .. 1 = classes identical")
      ->capture_default_str();
  cmd->add_option("--noise", s.noise_sd_n, "white sensor noise sd, N")->capture_default_str();
  cmd->add_option("--drift", s.drift_sd_n_per_s, "sd of the sensor drift, N/s")
      ->capture_default_str();
  cmd->add_option("--jam-rate", s.jam_rate, "share of trials with a stick-slip jam")
      ->capture_default_str();
  cmd->add_option("--double-contact-rate", s.double_contact_rate, "share of trials touching twice")
      ->capture_default_str();
  cmd->add_option("--spike-rate", s.spike_rate, "share of trials with a sensor spike")
      ->capture_default_str();
  cmd->add_option("--miss-rate", s.miss_rate, "share of trials never reaching the bottom")
      ->capture_default_str();
  cmd->add_option("--sample-rate", s.sample_rate_hz, "Hz")->capture_default_str();
  cmd->add_option("--duration", s.duration_s, "seconds per trial")->capture_default_str();
  cmd->add_option("--info", args->info,
                  "also write the hidden per-trial parameters (contact time, peak, outlier) "
                  "to this CSV file (keep it outside --out)");
  cmd->add_flag("--overwrite", args->overwrite, "replace the sim_*.csv files already in --out");
  cmd->callback([args, exit_code] {
    if (auto status = RunSimulate(*args); !status) *exit_code = ReportError(status.error());
  });
}

}  // namespace forceverify::cli
