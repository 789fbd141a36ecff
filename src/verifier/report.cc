// Reports of the experiments: Markdown tables, JSON and CSV with every number, and figures
// drawn by gnuplot (pngcairo) from generated .gp scripts and .dat files.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "forceverify/experiment.h"

namespace forceverify {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The profile figure draws every 2nd sample of each trace (at 700 px a panel, no visible
// difference; halves gnuplot's time on 704 traces).
constexpr size_t kProfileStride = 2;

std::string Pct(double v) { return std::isnan(v) ? "n/a" : fmt::format("{:.2f}%", 100 * v); }
std::string Num(double v) { return std::isnan(v) ? "n/a" : fmt::format("{:.1f}", v); }
std::string Dat(double v) { return std::isnan(v) ? "NaN" : fmt::format("{:.10g}", v); }
json J(double v) { return std::isnan(v) ? json(nullptr) : json(v); }

Status WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return IOError(fmt::format("report: cannot open '{}' for writing", path.string()));
  out << text;
  out.close();
  if (!out) return IOError(fmt::format("report: write to '{}' failed", path.string()));
  return {};
}

Status MakeDir(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return IOError(fmt::format("report: cannot create '{}': {}", dir.string(), ec.message()));
  return {};
}

std::string Quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

json VerifierJson(const VerifierOptions& v) {
  return json{{"features", v.features.ToString()},
              {"k", v.k},
              {"metric", v.metric.ToString()},
              {"rule", v.rule},
              {"bootstrap_min_total", v.bootstrap_min_total},
              {"bootstrap_min_per_class", v.min_per_class()},
              {"refit", v.refit == RefitPolicy::kEveryN ? "every_n" : "immediate"},
              {"refit_every", v.refit_every},
              {"window", v.window},
              {"cycle_time_s", v.cycle_time_s},
              {"verification_time_s", v.verification_time_s}};
}

json DatasetJson(const FeatureSet& f) {
  return json{{"source", f.source},
              {"trials", f.size()},
              {"positives", f.positives()},
              {"negatives", f.size() - f.positives()},
              {"feature_dim", f.dim()},
              {"feature_params", f.params.ToString()}};
}

json SummaryJson(const OnlineSummary& s) {
  return json{{"l_percent", s.l_percent},
              {"k", s.k},
              {"metric", s.metric.ToString()},
              {"runs", s.runs},
              {"samples", s.samples},
              {"base_size", s.base_size},
              {"height_verifications", s.verifications},
              {"bootstrap_verifications", s.bootstrap_verifications},
              {"uncertain_verifications", s.uncertain_verifications},
              {"decided", s.decided},
              {"precision", J(s.precision)},
              {"precision_runs", s.precision_runs},
              {"recall", J(s.recall)},
              {"recall_runs", s.recall_runs},
              {"tp", s.tp},
              {"fp", s.fp},
              {"tn", s.tn},
              {"fn", s.fn},
              {"verifications_skipped", s.skipped},
              {"seconds_saved", s.seconds_saved},
              {"bootstrap_incomplete_runs", s.bootstrap_incomplete_runs}};
}

json CountersJson(const Counters& c) {
  return json{{"processed", c.processed}, {"bootstrap_verifications", c.bootstrap_verifications},
              {"uncertain_verifications", c.uncertain_verifications}, {"decided", c.decided},
              {"tp", c.tp}, {"fp", c.fp}, {"tn", c.tn}, {"fn", c.fn},
              {"base_size", c.base_size}, {"refits", c.refits},
              {"precision", J(c.tp + c.fp ? double(c.tp) / double(c.tp + c.fp) : NAN)},
              {"recall", J(c.tp + c.fn ? double(c.tp) / double(c.tp + c.fn) : NAN)}};
}

// Figures of the raw data: profiles by class and the Savitzky-Golay denoising of one trace.
Status WriteDataFigures(const fs::path& dir, const FeatureSet& features,
                        const ReportOptions& options, std::vector<std::string>& written) {
  if (options.trials.empty()) return {};
  const auto& params = features.params;
  std::string pos, neg;
  size_t pos_n = 0, neg_n = 0;
  for (const Trial& t : options.trials) {
    auto ch = t.trace.Channel(params.axis);
    if (!ch || !t.label) continue;
    std::string& out = *t.label == Label::kPositive ? pos : neg;
    (*t.label == Label::kPositive ? pos_n : neg_n)++;
    out.reserve(out.size() + ch->size() * 16);
    for (size_t i = 0; i < ch->size(); i += kProfileStride) {
      fmt::format_to(std::back_inserter(out), "{:.4f} {:.3f}\n", i / t.trace.sample_rate_hz,
                     (*ch)[i]);
    }
    out += "\n";
  }
  if (pos.empty()) pos = "NaN NaN\n";
  if (neg.empty()) neg = "NaN NaN\n";
  if (auto st = WriteFile(dir / "profiles_positive.dat", pos); !st) return st;
  if (auto st = WriteFile(dir / "profiles_negative.dat", neg); !st) return st;
  const std::string axis(AxisName(params.axis));
  std::string gp = fmt::format(
      "set terminal pngcairo size 1400,520 font 'Sans,11'\n"
      "set output 'dataset_profiles.png'\n"
      "set multiplot layout 1,2 title 'Force profiles by class ({} trials, sample stride {})'\n"
      "set xlabel 'time [s]'\nset ylabel '{} [N]'\nset grid\nunset key\n"
      "set title 'Positive insertions ({})'\n"
      "plot 'profiles_positive.dat' using 1:2 with lines lc rgb '#1f77b4' lw 0.5\n"
      "set title 'Negative insertions ({})'\n"
      "plot 'profiles_negative.dat' using 1:2 with lines lc rgb '#d62728' lw 0.5\n"
      "unset multiplot\n",
      pos_n + neg_n, kProfileStride, axis, pos_n, neg_n);
  if (auto st = WriteFile(dir / "dataset_profiles.gp", gp); !st) return st;
  written.push_back("dataset_profiles.png");

  // One trace: raw, Savitzky-Golay, and the down-sampled features at window centres.
  const Trial& t = options.trials.front();
  auto ch = t.trace.Channel(params.axis);
  if (ch && params.savgol_window > 0) {
    auto smooth = SavitzkyGolay(*ch, params.savgol_window, params.savgol_order);
    if (smooth) {
      std::string dat;
      for (size_t i = 0; i < ch->size(); ++i) {
        fmt::format_to(std::back_inserter(dat), "{:.5f} {:.6f} {:.6f}\n",
                       i / t.trace.sample_rate_hz, (*ch)[i], (*smooth)[i]);
      }
      std::string red;
      if (auto m = MeanDownsample(*smooth, params.reduce)) {
        for (size_t i = 0; i < m->size(); ++i) {
          const double centre = (i * params.reduce + (params.reduce - 1) / 2.0) / t.trace.sample_rate_hz;
          fmt::format_to(std::back_inserter(red), "{:.5f} {:.6f}\n", centre, (*m)[i]);
        }
      }
      if (auto st = WriteFile(dir / "savgol_trace.dat", dat); !st) return st;
      if (auto st = WriteFile(dir / "savgol_reduced.dat", red.empty() ? "NaN NaN\n" : red); !st)
        return st;
      gp = fmt::format(
          "set terminal pngcairo size 1100,520 font 'Sans,11'\n"
          "set output 'savgol_denoising.png'\n"
          "set title \"Savitzky-Golay denoising of trial '{}' (window {}, order {}), mean "
          "down-sampling x{}\" noenhanced\n"
          "set xlabel 'time [s]'\nset ylabel '{} [N]'\nset grid\nset key top left\n"
          "plot 'savgol_trace.dat' using 1:2 with lines lc rgb '#bbbbbb' lw 1 title 'raw', \\\n"
          "     '' using 1:3 with lines lc rgb '#1f77b4' lw 2 title 'Savitzky-Golay', \\\n"
          "     'savgol_reduced.dat' using 1:2 with points pt 7 ps 0.5 lc rgb '#d62728' title "
          "'features (window means)'\n",
          t.trace.id, params.savgol_window, params.savgol_order, params.reduce, axis);
      if (auto st = WriteFile(dir / "savgol_denoising.gp", gp); !st) return st;
      written.push_back("savgol_denoising.png");
    }
  }
  return {};
}

// Runs gnuplot on every script at once (one process each, in the background) and waits.
Status RunFigures(const fs::path& dir, const std::vector<std::string>& pngs,
                  const ReportOptions& options) {
  if (!options.figures || pngs.empty()) return {};
  std::string cmd = "cd " + Quote(dir.string()) + " && (";
  for (const auto& png : pngs) {
    const std::string gp = fs::path(png).replace_extension(".gp").string();
    cmd += fmt::format("({0} {1} >{1}.log 2>&1; echo $? >{1}.rc) & ", options.gnuplot, Quote(gp));
  }
  cmd += "wait)";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    return Unavailable(fmt::format("report: could not run gnuplot in {} (shell exit {})",
                                   dir.string(), rc));
  }
  for (const auto& png : pngs) {
    const std::string gp = fs::path(png).replace_extension(".gp").string();
    std::ifstream in(dir / (gp + ".rc"));
    int code = -1;
    in >> code;
    std::error_code ec;
    fs::remove(dir / (gp + ".rc"), ec);
    if (code != 0 || !fs::exists(dir / png)) {
      return Unavailable(fmt::format("report: gnuplot ('{}') failed on {} (exit {}); see {}",
                                     options.gnuplot, (dir / gp).string(), code,
                                     (dir / (gp + ".log")).string()));
    }
    fs::remove(dir / (gp + ".log"), ec);
  }
  return {};
}

}  // namespace

std::string OnlineTableMarkdown(const OnlineExperiment& e) {
  std::string out;
  const auto& o = e.options;
  out += fmt::format(
      "Online self-supervised protocol: {} (k = {}, {}, refit {}, bootstrap >= {} and >= {} per "
      "class, means over runs)\n\n",
      o.given_order ? "dataset in stored order, 1 run" : fmt::format("{} seeded shuffles (seed {}..{})", o.runs, o.seed, o.seed + o.runs - 1),
      o.verifier.k, o.verifier.metric.ToString(),
      o.verifier.refit == RefitPolicy::kEveryN ? fmt::format("every {}", o.verifier.refit_every)
                                               : std::string("immediate"),
      o.verifier.bootstrap_min_total, o.verifier.min_per_class());
  out += "| |";
  for (const auto& s : e.summaries) out += fmt::format(" l-Value = {:g}% |", s.l_percent);
  out += "\n|---|";
  for (size_t i = 0; i < e.summaries.size(); ++i) out += "---|";
  out += "\n";
  auto row = [&](const char* name, auto get) {
    out += fmt::format("| {} |", name);
    for (const auto& s : e.summaries) out += fmt::format(" {} |", get(s));
    out += "\n";
  };
  row("Samples", [](const OnlineSummary& s) { return Num(s.samples); });
  row("Growing base dataset size", [](const OnlineSummary& s) { return Num(s.base_size); });
  row("Count height verification", [](const OnlineSummary& s) { return Num(s.verifications); });
  row("  of which bootstrap", [](const OnlineSummary& s) { return Num(s.bootstrap_verifications); });
  row("Precision", [](const OnlineSummary& s) { return Pct(s.precision); });
  row("Recall", [](const OnlineSummary& s) { return Pct(s.recall); });
  row("Count of TP", [](const OnlineSummary& s) { return Num(s.tp); });
  row("Count of FP", [](const OnlineSummary& s) { return Num(s.fp); });
  row("Count of TN", [](const OnlineSummary& s) { return Num(s.tn); });
  row("Count of FN", [](const OnlineSummary& s) { return Num(s.fn); });
  row("Verifications skipped", [](const OnlineSummary& s) { return Num(s.skipped); });
  row("Seconds saved", [&](const OnlineSummary& s) {
    return fmt::format("{:.0f} s ({:.1f} min of {:.0f} min)", s.seconds_saved, s.seconds_saved / 60,
                       s.samples * o.verifier.cycle_time_s / 60);
  });
  for (const auto& n : e.notes) out += fmt::format("\nNote: {}\n", n);
  return out;
}

std::string GridTableMarkdown(const GridExperiment& e) {
  std::string out = fmt::format(
      "Grid search, online protocol, l-Value = {:g}%, {} runs (seed {}..), means over runs\n\n"
      "| K | Metric | Prec. | TP | FP | TN | FN | Unc. |\n|---|---|---|---|---|---|---|---|\n",
      e.options.l_percent, e.options.runs, e.options.seed);
  for (const auto& s : e.rows) {
    out += fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} |\n", s.k, s.metric.ToString(),
                       Pct(s.precision), Num(s.tp), Num(s.fp), Num(s.tn), Num(s.fn),
                       Num(s.verifications));
  }
  for (const auto& n : e.notes) out += fmt::format("\nNote: {}\n", n);
  return out;
}

std::string OfflineTablesMarkdown(const OfflineExperiment& e) {
  const auto& o = e.options;
  std::string out = fmt::format(
      "Offline sweep: k = {}, {}, test {} / validation {} / train {} trials, means over {} seeds "
      "(seed {}..)\n",
      o.k, o.metric.ToString(), e.test_size, e.validation_size, e.train_size, o.seeds, o.seed);
  const char* split_name[2] = {"Validation", "Test"};
  const char* metric_name[3] = {"precision", "recall", "uncertain share"};
  for (int split = 0; split < 2; ++split) {
    for (int m = 0; m < 3; ++m) {
      out += fmt::format("\n{} set, {} (rows: l-Value, columns: train fraction)\n\n| l \\ train |",
                         split_name[split], metric_name[m]);
      for (double f : o.train_fractions) out += fmt::format(" {:.2f} |", f);
      out += "\n|---|";
      for (size_t i = 0; i < o.train_fractions.size(); ++i) out += "---|";
      out += "\n";
      for (size_t li = o.l_values.size(); li-- > 0;) {
        out += fmt::format("| {:.1f}% |", o.l_values[li]);
        for (size_t fi = 0; fi < o.train_fractions.size(); ++fi) {
          const OfflineCell& c = e.cells[fi * o.l_values.size() + li];
          const double v = m == 0 ? c.precision[split] : m == 1 ? c.recall[split] : c.uncertain_share[split];
          out += fmt::format(" {} |", std::isnan(v) ? std::string("n/a") : fmt::format("{:.1f}", 100 * v));
        }
        out += "\n";
      }
    }
  }
  for (const auto& n : e.notes) out += fmt::format("\nNote: {}\n", n);
  return out;
}

Status WriteOnlineReport(const std::string& dir_s, const FeatureSet& features,
                         const OnlineExperiment& e, const ReportOptions& options) {
  const fs::path dir(dir_s);
  if (auto st = MakeDir(dir); !st) return st;
  if (auto st = WriteFile(dir / "online.md", "# Online self-supervised experiment (Table I)\n\n" +
                                                 OnlineTableMarkdown(e));
      !st)
    return st;
  const auto& o = e.options;
  json j;
  j["experiment"] = "online";
  j["dataset"] = DatasetJson(features);
  j["parameters"] = {{"verifier", VerifierJson(o.verifier)},
                     {"l_values", o.l_values},
                     {"runs", o.given_order ? 1 : o.runs},
                     {"seed", o.seed},
                     {"order", o.given_order ? "given" : "shuffled"},
                     {"shuffle", "ShuffledOrder: Fisher-Yates over std::mt19937_64(seed + run), "
                                 "unbiased rejection; orders listed per run"}};
  j["summaries"] = json::array();
  for (const auto& s : e.summaries) j["summaries"].push_back(SummaryJson(s));
  j["notes"] = e.notes;
  j["runs"] = json::array();
  std::string runs_csv =
      "l_percent,run,seed,processed,bootstrap_verifications,uncertain_verifications,decided,tp,fp,"
      "tn,fn,base_size,refits,bootstrap_completed\n";
  std::string trials_csv = "l_percent,run,step,index,id,truth,verdict,verified,bootstrap,positive_votes,k\n";
  for (size_t li = 0; li < e.runs.size(); ++li) {
    for (size_t r = 0; r < e.runs[li].size(); ++r) {
      const OnlineRun& run = e.runs[li][r];
      const Counters& c = run.counters;
      json jr = CountersJson(c);
      jr["l_percent"] = o.l_values[li];
      jr["run"] = r;
      jr["seed"] = run.seed;
      jr["bootstrap_completed"] = run.bootstrap_completed;
      jr["order"] = run.order;
      j["runs"].push_back(std::move(jr));
      runs_csv += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", o.l_values[li], r,
                              run.seed, c.processed, c.bootstrap_verifications,
                              c.uncertain_verifications, c.decided, c.tp, c.fp, c.tn, c.fn,
                              c.base_size, c.refits, run.bootstrap_completed ? 1 : 0);
      for (size_t t = 0; t < run.trials.size(); ++t) {
        const ReplayTrial& rt = run.trials[t];
        fmt::format_to(std::back_inserter(trials_csv), "{},{},{},{},{},{},{},{},{},{},{}\n",
                       o.l_values[li], r, t, rt.index, features.ids[rt.index],
                       static_cast<int>(features.y[rt.index]), VerdictName(rt.verdict),
                       rt.verified ? 1 : 0, rt.bootstrap ? 1 : 0, rt.positive_votes, rt.k);
      }
    }
  }
  if (auto st = WriteFile(dir / "online.json", j.dump(1)); !st) return st;
  if (auto st = WriteFile(dir / "online_runs.csv", runs_csv); !st) return st;
  if (auto st = WriteFile(dir / "online_trials.csv", trials_csv); !st) return st;
  std::string sum_csv =
      "l_percent,k,metric,runs,samples,base_size,height_verifications,bootstrap_verifications,"
      "precision,recall,tp,fp,tn,fn,verifications_skipped,seconds_saved\n";
  for (const auto& s : e.summaries) {
    sum_csv += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", s.l_percent, s.k,
                           s.metric.ToString(), s.runs, s.samples, s.base_size, s.verifications,
                           s.bootstrap_verifications, Dat(s.precision), Dat(s.recall), s.tp, s.fp,
                           s.tn, s.fn, s.skipped, s.seconds_saved);
  }
  if (auto st = WriteFile(dir / "online_summary.csv", sum_csv); !st) return st;

  // Window series: step, then per l precision, uncertain share, cycle time.
  std::string win = "step";
  for (const auto& s : e.summaries) {
    win += fmt::format(",precision_l{0:g},uncertain_l{0:g},cycle_time_s_l{0:g}", s.l_percent);
  }
  win += "\n";
  std::string dat;
  const size_t len = e.summaries.empty() ? 0 : e.summaries.front().window_precision.size();
  for (size_t t = 0; t < len; ++t) {
    win += fmt::format("{}", t + 1);
    dat += fmt::format("{}", t + 1);
    for (const auto& s : e.summaries) {
      win += fmt::format(",{},{},{}", Dat(s.window_precision[t]), Dat(s.window_uncertain[t]),
                         Dat(s.window_cycle_time[t]));
      dat += fmt::format(" {} {} {}", Dat(100 * s.window_precision[t]),
                         Dat(100 * s.window_uncertain[t]), Dat(s.window_cycle_time[t]));
    }
    win += "\n";
    dat += "\n";
  }
  if (auto st = WriteFile(dir / "online_window.csv", win); !st) return st;
  if (auto st = WriteFile(dir / "online_window.dat", dat); !st) return st;

  const char* colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
  std::string plot_p, plot_c;
  for (size_t i = 0; i < e.summaries.size(); ++i) {
    const double l = e.summaries[i].l_percent;
    const char* col = colors[i % 6];
    if (!plot_p.empty()) plot_p += ", \\\n     ";
    plot_p += fmt::format(
        "'online_window.dat' using 1:{} with lines lw 2 lc rgb '{}' title 'precision, l = {:g}%', "
        "'' using 1:{} with lines lw 2 dt 2 lc rgb '{}' title 'uncertain, l = {:g}%'",
        2 + 3 * i, col, l, 3 + 3 * i, col, l);
    if (!plot_c.empty()) plot_c += ", \\\n     ";
    plot_c += fmt::format("'online_window.dat' using 1:{} with lines lw 2 lc rgb '{}' title 'l = {:g}%'",
                          4 + 3 * i, col, l);
  }
  const std::string runs_text = o.given_order ? std::string("stored order") : fmt::format("mean of {} runs", o.runs);
  std::string gp = fmt::format(
      "set terminal pngcairo size 1100,560 font 'Sans,11'\nset output 'window_precision_uncertain.png'\n"
      "set title 'Precision and uncertain share over a sliding window of {} instances ({})'\n"
      "set xlabel 'instance'\nset ylabel '%'\nset yrange [0:105]\nset xrange [1:*]\nset grid\nset key bottom right\n"
      "plot {}\n",
      o.verifier.window, runs_text, plot_p);
  if (auto st = WriteFile(dir / "window_precision_uncertain.gp", gp); !st) return st;
  gp = fmt::format(
      "set terminal pngcairo size 1100,520 font 'Sans,11'\nset output 'window_cycle_time.png'\n"
      "set title 'Mean cycle time over a sliding window of {} instances ({} s cycle, {} s "
      "verification; {})'\n"
      "set xlabel 'instance'\nset ylabel 'mean cycle time [s]'\nset yrange [{}:{}]\nset grid\n"
      "set key top right\nplot {}\n",
      o.verifier.window, o.verifier.cycle_time_s, o.verifier.verification_time_s, runs_text,
      o.verifier.cycle_time_s - o.verifier.verification_time_s * 1.1, o.verifier.cycle_time_s + 0.5,
      plot_c);
  if (auto st = WriteFile(dir / "window_cycle_time.gp", gp); !st) return st;
  std::vector<std::string> pngs = {"window_precision_uncertain.png", "window_cycle_time.png"};
  if (auto st = WriteDataFigures(dir, features, options, pngs); !st) return st;
  return RunFigures(dir, pngs, options);
}

Status WriteGridReport(const std::string& dir_s, const FeatureSet& features,
                       const GridExperiment& e, const ReportOptions& options) {
  const fs::path dir(dir_s);
  if (auto st = MakeDir(dir); !st) return st;
  if (auto st = WriteFile(dir / "grid.md", "# Grid search (Table II)\n\n" + GridTableMarkdown(e)); !st)
    return st;
  json j;
  j["experiment"] = "grid";
  j["dataset"] = DatasetJson(features);
  j["parameters"] = {{"verifier", VerifierJson(e.options.verifier)},
                     {"l_percent", e.options.l_percent},
                     {"runs", e.options.runs},
                     {"seed", e.options.seed},
                     {"orders", "ShuffledOrder(n, seed + run), the same for every config"}};
  j["rows"] = json::array();
  std::string csv =
      "k,metric,runs,precision,recall,tp,fp,tn,fn,uncertain,bootstrap_verifications,"
      "bootstrap_incomplete_runs\n";
  for (const auto& s : e.rows) {
    j["rows"].push_back(SummaryJson(s));
    csv += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{}\n", s.k, s.metric.ToString(), s.runs,
                       Dat(s.precision), Dat(s.recall), s.tp, s.fp, s.tn, s.fn, s.verifications,
                       s.bootstrap_verifications, s.bootstrap_incomplete_runs);
  }
  j["notes"] = e.notes;
  if (auto st = WriteFile(dir / "grid.json", j.dump(1)); !st) return st;
  if (auto st = WriteFile(dir / "grid.csv", csv); !st) return st;
  (void)options;
  return {};
}

Status WriteOfflineReport(const std::string& dir_s, const FeatureSet& features,
                          const OfflineExperiment& e, const ReportOptions& options) {
  const fs::path dir(dir_s);
  if (auto st = MakeDir(dir); !st) return st;
  if (auto st = WriteFile(dir / "offline.md", "# Offline sweep (heatmaps)\n\n" + OfflineTablesMarkdown(e));
      !st)
    return st;
  const auto& o = e.options;
  json j;
  j["experiment"] = "offline";
  j["dataset"] = DatasetJson(features);
  j["parameters"] = {{"k", o.k},
                     {"metric", o.metric.ToString()},
                     {"test_size", e.test_size},
                     {"validation_size", e.validation_size},
                     {"train_size", e.train_size},
                     {"validation_share", o.validation_share},
                     {"train_fractions", o.train_fractions},
                     {"l_values", o.l_values},
                     {"seeds", o.seeds},
                     {"seed", o.seed},
                     {"split", "per seed s: ShuffledOrder(n, seed + s); first test_size = test, "
                               "next validation_size = validation, rest = train; a fraction f "
                               "trains on the first round(f * train_size) train trials"}};
  j["cells"] = json::array();
  std::string csv =
      "train_fraction,train_size,l_percent,split,precision,recall,uncertain_share,tp,fp,tn,fn,"
      "uncertain\n";
  const char* split_name[2] = {"validation", "test"};
  for (const auto& c : e.cells) {
    json jc = {{"train_fraction", c.train_fraction}, {"train_size", c.train_size},
               {"l_percent", c.l_percent}};
    for (int s = 0; s < 2; ++s) {
      jc[split_name[s]] = {{"precision", J(c.precision[s])}, {"recall", J(c.recall[s])},
                           {"uncertain_share", c.uncertain_share[s]}, {"tp", c.tp[s]},
                           {"fp", c.fp[s]}, {"tn", c.tn[s]}, {"fn", c.fn[s]},
                           {"uncertain", c.uncertain[s]}};
      csv += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{}\n", c.train_fraction, c.train_size,
                         c.l_percent, split_name[s], Dat(c.precision[s]), Dat(c.recall[s]),
                         Dat(c.uncertain_share[s]), c.tp[s], c.fp[s], c.tn[s], c.fn[s],
                         c.uncertain[s]);
    }
    j["cells"].push_back(std::move(jc));
  }
  j["notes"] = e.notes;
  if (auto st = WriteFile(dir / "offline.json", j.dump(1)); !st) return st;
  if (auto st = WriteFile(dir / "offline.csv", csv); !st) return st;

  // Heatmaps: one matrix .dat per split and quantity (rows = l, columns = fraction).
  std::vector<std::string> pngs;
  const char* qty[3] = {"precision", "recall", "uncertain"};
  const size_t nf = o.train_fractions.size(), nl = o.l_values.size();
  std::string xtics, ytics;
  for (size_t fi = 0; fi < nf; ++fi) {
    xtics += fmt::format("{}\"{:.2f}\" {}", fi ? ", " : "", o.train_fractions[fi], fi);
  }
  for (size_t li = 0; li < nl; ++li) {
    ytics += fmt::format("{}\"{:.1f}\" {}", li ? ", " : "", o.l_values[li], li);
  }
  for (int s = 0; s < 2; ++s) {
    for (int q = 0; q < 3; ++q) {
      const std::string base = fmt::format("heatmap_{}_{}", split_name[s], qty[q]);
      std::string dat;
      for (size_t li = 0; li < nl; ++li) {
        for (size_t fi = 0; fi < nf; ++fi) {
          const OfflineCell& c = e.cells[fi * nl + li];
          const double v = q == 0 ? c.precision[s] : q == 1 ? c.recall[s] : c.uncertain_share[s];
          dat += fmt::format("{} {} {}\n", fi, li, Dat(100 * v));
        }
        dat += "\n";
      }
      if (auto st = WriteFile(dir / (base + ".dat"), dat); !st) return st;
      std::string gp = fmt::format(
          "set terminal pngcairo size 1100,520 font 'Sans,10'\nset output '{0}.png'\n"
          "set title '{1} set: {2} [%] (k = {3}, {4}, mean of {5} seeds)'\n"
          "set xlabel 'train fraction'\nset ylabel 'l-Value [%]'\n"
          "set xtics ({6})\nset ytics ({7})\nset xrange [-0.5:{8}.5]\nset yrange [-0.5:{9}.5]\n"
          "set autoscale cbfix\nset palette defined (0 '#ffffcc', 0.5 '#78c679', 1 '#238443')\n"
          "unset key\n"
          "plot '{0}.dat' using 1:2:3 with image, '' using 1:2:(stringcolumn(3) eq 'NaN' ? 'n/a' : "
          "sprintf('%.1f', $3)) with labels font 'Sans,8' tc rgb 'black'\n",
          base, s == 0 ? "Validation" : "Test", qty[q], o.k, o.metric.ToString(), o.seeds, xtics,
          ytics, nf - 1, nl - 1);
      if (auto st = WriteFile(dir / (base + ".gp"), gp); !st) return st;
      pngs.push_back(base + ".png");
    }
  }
  return RunFigures(dir, pngs, options);
}

}  // namespace forceverify
