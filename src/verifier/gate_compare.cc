// The gate comparison: every candidate rule through the library's Verifier on the same
// seeded shuffles; reports (Markdown, CSV, JSON, gnuplot figure).
#include "forceverify/gate_compare.h"

#include <fmt/format.h>

#include <atomic>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "forceverify/decision.h"
#include "forceverify/gates.h"

namespace forceverify {
namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Shortest(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

// One online run of `spec` over `order` with a perfect oracle (the dataset label).
Result<Counters> RunOnce(const FeatureSet& features, const VerifierOptions& base,
                         const std::string& spec, const std::vector<uint32_t>& order) {
  VerifierOptions options = base;
  options.rule = spec;
  auto verifier = Verifier::Create(options);
  if (!verifier) return std::unexpected(verifier.error());
  for (uint32_t i : order) {
    Outcome outcome;
    outcome.trial_id = i;
    outcome.decision = verifier->DecideFeatures(features.x[i]);
    outcome.truth = features.y[i];
    if (outcome.decision.verdict == Verdict::kUncertain) {
      outcome.features = features.x[i];
      outcome.verified = VerifiedLabel{features.y[i], LabelSource::kSimulator};
    }
    if (auto st = verifier->Record(outcome); !st) return std::unexpected(st.error());
  }
  return verifier->counters();
}

// The alpha of an LTT rule, or of the strictest LTT part of a conjunction; NaN otherwise.
double PromisedFpRate(const DecisionRule& rule) {
  if (const auto* ltt = dynamic_cast<const LearnThenTestRule*>(&rule)) return ltt->options().alpha;
  double best = kNaN;
  if (const auto* all = dynamic_cast<const AllOfRule*>(&rule)) {
    for (const auto& part : all->parts()) {
      const double a = PromisedFpRate(*part);
      if (!std::isnan(a) && !(a >= best)) best = a;
    }
  }
  return best;
}

}  // namespace

std::vector<GateCandidate> DefaultGateSweep(int k) {
  std::vector<GateCandidate> out;
  for (int m = k / 2 + 1; m <= k; ++m) {
    const double l = 100.0 * m / k;
    out.push_back({"lvalue", "lvalue:" + Shortest(l), l});
  }
  for (double t : {0.2, 0.3, 0.4, 0.5, 0.6}) {
    out.push_back({"wilson", "wilson:target=" + Shortest(t) + ":conf=0.95", t});
  }
  for (double t : {0.25, 0.35, 0.45, 0.55, 0.65}) {
    out.push_back({"cp", "cp:target=" + Shortest(t) + ":conf=0.95", t});
  }
  for (double a : {0.01, 0.02, 0.05, 0.1, 0.2}) {
    out.push_back({"ltt", "ltt:alpha=" + Shortest(a) + ":delta=0.1", a, a});
  }
  for (double q : {0.8, 0.9, 0.95, 0.99}) {
    out.push_back({"distance+lvalue100", "distance:q=" + Shortest(q) + "+lvalue:100", q});
  }
  for (int m = std::max(k / 2 + 1, k - 3); m <= k; ++m) {
    const double l = 100.0 * m / k;
    out.push_back({"distance0.9+lvalue", "distance:q=0.9+lvalue:" + Shortest(l), l});
  }
  for (double q : {0.8, 0.9, 0.95, 0.99}) {
    out.push_back(
        {"distance+ltt0.05", "distance:q=" + Shortest(q) + "+ltt:alpha=0.05:delta=0.1", q, 0.05});
  }
  return out;
}

Result<GateComparison> RunGateComparison(const FeatureSet& features, std::string setting,
                                         const GateCompareOptions& options,
                                         const ProgressFn& progress) {
  if (options.runs < 1) {
    return InvalidArgument("gate comparison: runs must be >= 1, got " +
                           std::to_string(options.runs));
  }
  if (features.size() == 0) return InvalidArgument("gate comparison: empty feature set");
  if (auto st = options.verifier.Validate(); !st) return std::unexpected(st.error());
  GateComparison out;
  out.setting = std::move(setting);
  out.samples = features.size();
  out.positives = features.positives();
  out.options = options;
  if (out.options.candidates.empty()) out.options.candidates = DefaultGateSweep(options.verifier.k);
  const auto& candidates = out.options.candidates;
  for (auto& c : out.options.candidates) {
    auto rule = ParseDecisionRule(c.spec);
    if (!rule) return std::unexpected(rule.error());
    if (std::isnan(c.promised_fp_rate)) c.promised_fp_rate = PromisedFpRate(**rule);
  }

  std::vector<std::vector<uint32_t>> orders;
  for (int r = 0; r < options.runs; ++r) {
    orders.push_back(ShuffledOrder(features.size(), options.seed + static_cast<uint64_t>(r)));
  }
  const size_t jobs = candidates.size() * orders.size();
  std::vector<Counters> results(jobs);
  std::atomic<size_t> next{0}, done{0};
  std::mutex mu;
  std::optional<Error> failure;
  int threads = options.threads > 0
                    ? options.threads
                    : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::min<int>(threads, static_cast<int>(jobs));
  auto worker = [&] {
    for (size_t j = next++; j < jobs; j = next++) {
      const auto& c = candidates[j / orders.size()];
      auto counters = RunOnce(features, options.verifier, c.spec, orders[j % orders.size()]);
      std::lock_guard<std::mutex> lock(mu);
      if (!counters) {
        if (!failure) failure = counters.error();
      } else {
        results[j] = *counters;
      }
      ++done;
      if (progress) progress(done, jobs);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (failure) return std::unexpected(*failure);

  for (size_t ci = 0; ci < candidates.size(); ++ci) {
    GateSummary s;
    s.candidate = candidates[ci];
    s.runs = options.runs;
    double tp = 0, fp = 0;
    for (size_t r = 0; r < orders.size(); ++r) {
      const Counters& c = results[ci * orders.size() + r];
      s.verifications += static_cast<double>(c.verifications());
      s.decided += static_cast<double>(c.decided);
      s.tp += static_cast<double>(c.tp);
      s.fp += static_cast<double>(c.fp);
      s.tn += static_cast<double>(c.tn);
      s.fn += static_cast<double>(c.fn);
      s.runs_with_fp += c.fp > 0;
      s.max_fp = std::max(s.max_fp, static_cast<double>(c.fp));
      if (c.tp + c.fp > 0 && static_cast<double>(c.fp) > candidates[ci].promised_fp_rate *
                                                             static_cast<double>(c.tp + c.fp)) {
        ++s.runs_above_promise;  // false when nothing is promised (NaN)
      }
      tp += static_cast<double>(c.tp);
      fp += static_cast<double>(c.fp);
    }
    const double n = static_cast<double>(options.runs);
    s.verifications /= n;
    s.decided /= n;
    s.tp /= n;
    s.fp /= n;
    s.tn /= n;
    s.fn /= n;
    s.precision = tp + fp > 0 ? tp / (tp + fp) : kNaN;
    s.accepted_fp_rate = tp + fp > 0 ? fp / (tp + fp) : kNaN;
    s.seconds_saved = s.decided * options.verifier.verification_time_s;
    out.rows.push_back(s);
  }
  return out;
}

std::string GateComparisonMarkdown(const GateComparison& comparison) {
  std::string md = fmt::format(
      "### {}\n\n{} trials ({} positive), {} runs, k={}, {}, bootstrap {}, refit every {}\n\n"
      "| rule | verifications | FP | runs with FP | max FP | precision | FN | decided | "
      "seconds saved | runs FP rate > promise "
      "|\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
      comparison.setting, comparison.samples, comparison.positives, comparison.options.runs,
      comparison.options.verifier.k, comparison.options.verifier.metric.ToString(),
      comparison.options.verifier.bootstrap_min_total, comparison.options.verifier.refit_every);
  for (const GateSummary& s : comparison.rows) {
    md += fmt::format(
        "| `{}` | {:.1f} | {:.2f} | {}/{} | {:.0f} | {} | {:.2f} | {:.1f} | {:.0f} | {} |\n",
        s.candidate.spec, s.verifications, s.fp, s.runs_with_fp, s.runs, s.max_fp,
        std::isnan(s.precision) ? std::string("n/a") : fmt::format("{:.4f}", s.precision), s.fn,
        s.decided, s.seconds_saved,
        std::isnan(s.candidate.promised_fp_rate)
            ? std::string("-")
            : fmt::format("{}/{} (α={})", s.runs_above_promise, s.runs,
                          s.candidate.promised_fp_rate));
  }
  return md + "\n";
}

namespace {

Status WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return IOError("gate report: cannot open '" + path.string() + "' for writing");
  out << text;
  out.close();
  if (!out) return IOError("gate report: write to '" + path.string() + "' failed");
  return {};
}

std::string Dat(double v) { return std::isnan(v) ? "NaN" : fmt::format("{:.10g}", v); }

}  // namespace

Status WriteGateReport(const std::string& dir, const std::vector<GateComparison>& settings,
                       bool figures, const std::string& gnuplot) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return IOError("gate report: cannot create '" + dir + "': " + ec.message());
  const fs::path d(dir);

  std::string md =
      "# Gate comparison\n\nMeans per run of the online protocol (perfect oracle); "
      "FP = accepted positives that are negative.\n\n";
  std::string csv =
      "setting,family,spec,parameter,runs,verifications,decided,tp,fp,tn,fn,precision,"
      "runs_with_fp,max_fp,seconds_saved,promised_fp_rate,runs_above_promise\n";
  nlohmann::json js = nlohmann::json::array();
  for (const auto& g : settings) {
    md += GateComparisonMarkdown(g);
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& s : g.rows) {
      csv += fmt::format("\"{}\",{},\"{}\",{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", g.setting,
                         s.candidate.family, s.candidate.spec, Dat(s.candidate.parameter), s.runs,
                         Dat(s.verifications), Dat(s.decided), Dat(s.tp), Dat(s.fp), Dat(s.tn),
                         Dat(s.fn), Dat(s.precision), s.runs_with_fp, Dat(s.max_fp),
                         Dat(s.seconds_saved), Dat(s.candidate.promised_fp_rate),
                         s.runs_above_promise);
      rows.push_back({{"family", s.candidate.family},
                      {"spec", s.candidate.spec},
                      {"parameter", s.candidate.parameter},
                      {"verifications", s.verifications},
                      {"decided", s.decided},
                      {"tp", s.tp},
                      {"fp", s.fp},
                      {"tn", s.tn},
                      {"fn", s.fn},
                      {"precision", std::isnan(s.precision) ? nlohmann::json(nullptr)
                                                            : nlohmann::json(s.precision)},
                      {"runs_with_fp", s.runs_with_fp},
                      {"max_fp", s.max_fp},
                      {"seconds_saved", s.seconds_saved},
                      {"promised_fp_rate", std::isnan(s.candidate.promised_fp_rate)
                                               ? nlohmann::json(nullptr)
                                               : nlohmann::json(s.candidate.promised_fp_rate)},
                      {"runs_above_promise", s.runs_above_promise}});
    }
    const auto& v = g.options.verifier;
    js.push_back({{"setting", g.setting},
                  {"samples", g.samples},
                  {"positives", g.positives},
                  {"runs", g.options.runs},
                  {"seed", g.options.seed},
                  {"k", v.k},
                  {"metric", v.metric.ToString()},
                  {"features", v.features.ToString()},
                  {"bootstrap_min_total", v.bootstrap_min_total},
                  {"bootstrap_min_per_class", v.min_per_class()},
                  {"refit_every", v.refit_every},
                  {"refit", v.refit == RefitPolicy::kEveryN ? "every_n" : "immediate"},
                  {"verification_time_s", v.verification_time_s},
                  {"rows", rows}});
  }
  if (auto st = WriteText(d / "gates.md", md); !st) return st;
  if (auto st = WriteText(d / "gates.csv", csv); !st) return st;
  if (auto st = WriteText(d / "gates.json", js.dump(1) + "\n"); !st) return st;

  // Figure data: one .dat per setting, a gnuplot index block per family.
  std::string gp = fmt::format(
      "set terminal pngcairo size {},{} noenhanced font ',9'\nset output "
      "'gates_verifications_vs_fp.png'\nset multiplot layout {},{}\n",
      settings.size() > 1 ? 1200 : 700, settings.size() > 2 ? 900 : 500,
      settings.size() > 2 ? 2 : 1, settings.size() > 1 ? 2 : 1);
  for (size_t si = 0; si < settings.size(); ++si) {
    const auto& g = settings[si];
    std::vector<std::string> families;
    std::map<std::string, std::string> blocks;
    for (const auto& s : g.rows) {
      if (!blocks.count(s.candidate.family)) families.push_back(s.candidate.family);
      blocks[s.candidate.family] +=
          fmt::format("{} {} {}\n", Dat(s.fp), Dat(s.verifications), Dat(s.candidate.parameter));
    }
    std::string dat = "# mean_fp mean_verifications parameter; one block per family\n";
    for (const auto& f : families) dat += "# " + f + "\n" + blocks[f] + "\n\n";
    const std::string dat_name = fmt::format("gates_setting{}.dat", si);
    if (auto st = WriteText(d / dat_name, dat); !st) return st;
    std::string title = g.setting;
    for (char& c : title) {
      if (c == '\'') c = ' ';
    }
    gp += fmt::format(
        "set title '{}'\nset xlabel 'false positives per run (mean)'\nset ylabel 'verifications "
        "per run (mean)'\nset key outside right top\nset grid\nplot ",
        title);
    for (size_t fi = 0; fi < families.size(); ++fi) {
      gp += fmt::format("{}'{}' index {} using 1:2 with linespoints pt {} title '{}'",
                        fi ? ", \\\n     " : "", dat_name, fi, fi + 4, families[fi]);
    }
    gp += "\n";
  }
  gp += "unset multiplot\n";
  if (auto st = WriteText(d / "gates_verifications_vs_fp.gp", gp); !st) return st;
  if (figures) {
    const std::string cmd = "cd '" + d.string() + "' && " + gnuplot +
                            " gates_verifications_vs_fp.gp > gates_gnuplot.log 2>&1";
    const int rc = std::system(cmd.c_str());
    if (rc != 0) {
      return Unavailable(fmt::format("gate report: gnuplot failed on {} (exit {}); see {}",
                                     (d / "gates_verifications_vs_fp.gp").string(), rc,
                                     (d / "gates_gnuplot.log").string()));
    }
    fs::remove(d / "gates_gnuplot.log", ec);
  }
  return {};
}

}  // namespace forceverify
