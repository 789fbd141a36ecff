// forceverify classify: k-NN + l-Value verdict for every trial of a query dataset against a
// labelled training dataset; writes id,label,verdict,positive_votes,k and prints precision,
// recall, uncertain share and confusion counts.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "cli_util.h"
#include "commands.h"
#include "forceverify/decision.h"
#include "forceverify/io/features.h"
#include "forceverify/io/file.h"
#include "forceverify/neighbors.h"

namespace forceverify::cli {
namespace {

struct ClassifyArgs {
  std::string train;
  std::string query;
  std::string out;
  int k = 11;
  std::string metric = "cosine";
  double p = 3.0;
  double l = 100.0;
  bool unlabelled = false;
  DataOptions data_options;
};

Result<Metric> MakeMetric(const ClassifyArgs& args) {
  auto metric = Metric::Parse(args.metric);
  if (!metric) return InvalidArgument("--metric: " + metric.error().message);
  if (metric->kind == MetricKind::kMinkowski && args.metric.find(':') == std::string::npos) {
    if (!(args.p >= 1) || !std::isfinite(args.p)) {
      return InvalidArgument(fmt::format("--p: minkowski p must be a finite number >= 1, got {}", args.p));
    }
    metric->p = args.p;
  }
  return *metric;
}

std::string Ratio(size_t num, size_t den) {
  if (den == 0) return fmt::format("n/a (0/0)");
  return fmt::format("{:.6g} ({}/{})", static_cast<double>(num) / static_cast<double>(den), num, den);
}

Status RunClassify(const ClassifyArgs& args) {
  auto metric = MakeMetric(args);
  if (!metric) return std::unexpected(metric.error());
  if (!(args.l >= 0 && args.l <= 100)) {
    return InvalidArgument(fmt::format("--l: must be in [0, 100] percent, got {}", args.l));
  }
  if (args.k < 1) return InvalidArgument(fmt::format("--k: must be >= 1, got {}", args.k));
  auto train = LoadFeatures(args.train, args.data_options, /*allow_unlabelled=*/false);
  if (!train) return std::unexpected(train.error());
  auto query = LoadFeatures(args.query, args.data_options, args.unlabelled);
  if (!query) return std::unexpected(query.error());
  if (query->dim != train->dim) {
    return InvalidArgument(fmt::format("{}: {} features per trial, but the training set {} has {} "
                                       "(traces of different lengths?)",
                                       args.query, query->dim, args.train, train->dim));
  }
  NeighborIndex index(*metric, train->dim);
  for (size_t i = 0; i < train->rows(); ++i) {
    if (auto s = index.Add(static_cast<int64_t>(i), train->row(i), *train->labels[i]); !s) {
      return InvalidArgument(fmt::format("{}: trial '{}': {}", args.train, train->ids[i],
                                         s.error().message));
    }
  }
  if (static_cast<size_t>(args.k) > index.size()) {
    return InvalidArgument(fmt::format("--k {}: the training set {} has only {} trials",
                                       args.k, args.train, index.size()));
  }
  const LValueRule rule(args.l);
  size_t tp = 0, fp = 0, tn = 0, fn = 0, uncertain_pos = 0, uncertain_neg = 0, uncertain = 0;
  fmt::memory_buffer out;
  auto it = std::back_inserter(out);
  fmt::format_to(it, "id,label,verdict,positive_votes,k\n");
  for (size_t i = 0; i < query->rows(); ++i) {
    auto neighbors = index.Search(query->row(i), args.k);
    if (!neighbors) {
      return InvalidArgument(fmt::format("{}: trial '{}': {}", args.query, query->ids[i],
                                         neighbors.error().message));
    }
    const Decision decision = rule.Decide(std::move(*neighbors));
    const auto& label = query->labels[i];
    fmt::format_to(it, "{},{},{},{},{}\n", query->ids[i],
                   !label ? "" : *label == Label::kPositive ? "1" : "0",
                   VerdictName(decision.verdict), decision.positive_votes, decision.k);
    if (decision.verdict == Verdict::kUncertain) {
      ++uncertain;
      if (label) (*label == Label::kPositive ? uncertain_pos : uncertain_neg)++;
      continue;
    }
    if (!label) continue;
    const bool said_positive = decision.verdict == Verdict::kPositive;
    const bool is_positive = *label == Label::kPositive;
    (said_positive ? (is_positive ? tp : fp) : (is_positive ? fn : tn))++;
  }
  if (auto s = io::WriteFileAtomically(args.out, std::string_view(out.data(), out.size())); !s) {
    return s;
  }
  const size_t n = query->rows();
  std::printf("%s", fmt::format("classified {} queries against {} training trials (k={}, metric={}, "
                                "l={}%)\n", n, train->rows(), args.k, metric->ToString(), args.l).c_str());
  std::printf("%s", fmt::format("precision {}\nrecall {}\nuncertain share {}\n", Ratio(tp, tp + fp),
                                Ratio(tp, tp + fn), Ratio(uncertain, n)).c_str());
  std::printf("%s", fmt::format("confusion (decided) TP {} FP {} TN {} FN {}; uncertain: {} "
                                "positive, {} negative\n", tp, fp, tn, fn, uncertain_pos,
                                uncertain_neg).c_str());
  std::printf("wrote %s\n", args.out.c_str());
  return {};
}

}  // namespace

void AddClassifyCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<ClassifyArgs>();
  auto* cmd = app.add_subcommand(
      "classify",
      "Decide every query trial with cosine (or other) k-NN over the labelled training trials "
      "and the l-Value rule: positive, negative or uncertain");
  cmd->add_option("--train", args->train, "labelled training dataset (any format the loaders read)")
      ->required();
  cmd->add_option("--query", args->query, "dataset to classify (any format the loaders read)")
      ->required();
  cmd->add_option("--out", args->out, "output CSV: id,label,verdict,positive_votes,k")->required();
  cmd->add_option("--k", args->k, "neighbours consulted (1 <= k <= training trials)")
      ->capture_default_str();
  cmd->add_option("--metric", args->metric, "cosine, euclidean, manhattan, minkowski or minkowski:P")
      ->capture_default_str();
  cmd->add_option("--p", args->p, "minkowski exponent p >= 1 (for --metric minkowski)")
      ->capture_default_str();
  cmd->add_option("--l", args->l,
                  "l-Value [%]: accept the majority iff its share of the k votes >= l, else "
                  "uncertain (0..100; <= 50 is plain majority)")
      ->capture_default_str();
  cmd->add_flag("--unlabelled", args->unlabelled,
                "accept query trials without a label (not counted in precision/recall)");
  AddDataOptions(cmd, &args->data_options);
  cmd->callback([args, exit_code] {
    if (auto s = RunClassify(*args); !s) *exit_code = ReportError(s.error());
  });
}

}  // namespace forceverify::cli
