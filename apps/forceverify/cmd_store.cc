// forceverify store: import, export, stats, check, list and label a durable trial store
// (a SQLite file, see docs/STORE.md).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "commands.h"
#include "forceverify/experiment.h"
#include "forceverify/io/dataset.h"
#include "forceverify/sim.h"
#include "forceverify/store_replay.h"
#include "store_cli.h"
#include "forceverify/signal.h"
#include "forceverify/store.h"

namespace forceverify::cli {
namespace {

struct StoreArgs {
  std::string db = "cell.db";
  std::string task;
  std::string data;
  std::string format = "auto";
  std::string labels;
  double row_rate_hz = 500.0;
  std::string row_channel = "fz";
  bool allow_unlabelled = false;
  std::string features;  // FeatureParams text; empty = defaults
  std::string source = "import";
  std::string label_source = "operator";
  std::string note;
  std::string out;
  std::string channel = "fz";
  int busy_timeout_ms = 5000;
  int64_t offset = 0;
  int64_t limit = 50;
  int64_t trial = 0;
  std::string label;
  bool correct = false;
  bool json = false;
};

Result<TrialStore> OpenStore(const StoreArgs& a, bool read_only, bool create) {
  StoreOpenOptions o;
  o.read_only = read_only;
  o.create_if_missing = create;
  o.busy_timeout_ms = a.busy_timeout_ms;
  return TrialStore::Open(a.db, o);
}

Status Import(const StoreArgs& a) {
  auto format = io::ParseDatasetFormat(a.format);
  if (!format) return std::unexpected(format.error());
  auto source = ParseLabelSource(a.source);
  if (!source) return std::unexpected(source.error());
  FeatureParams features;
  if (!a.features.empty()) {
    auto f = FeatureParams::Parse(a.features);
    if (!f) return std::unexpected(f.error());
    features = *f;
  }
  io::LoadOptions lo;
  lo.format = *format;
  lo.row_sample_rate_hz = a.row_rate_hz;
  lo.row_channel = a.row_channel;
  lo.labels_file = a.labels;
  lo.allow_unlabelled = a.allow_unlabelled;
  // Read everything first: a bad file imports nothing.
  auto dataset = io::LoadDataset(a.data, lo);
  if (!dataset) {
    return MakeError(dataset.error().code,
                     fmt::format("{}; nothing imported", dataset.error().message));
  }
  auto store = OpenStore(a, false, true);
  if (!store) return std::unexpected(store.error());
  auto task = store->EnsureTask(a.task, features);
  if (!task) return std::unexpected(task.error());
  auto ids = store->InsertTrials(*task, dataset->trials, *source,
                                 a.note.empty() ? "import " + dataset->source : a.note);
  if (!ids) return std::unexpected(ids.error());
  std::printf("imported %zu trials (%s) from %s into task '%s' of %s (trial ids %lld..%lld)\n",
              ids->size(), std::string(io::DatasetFormatName(dataset->format)).c_str(),
              dataset->source.c_str(), a.task.c_str(), a.db.c_str(),
              ids->empty() ? 0LL : static_cast<long long>(ids->front()),
              ids->empty() ? 0LL : static_cast<long long>(ids->back()));
  return {};
}

Status Export(const StoreArgs& a) {
  if (a.format != "trial-csv" && a.format != "npy") {
    return InvalidArgument(fmt::format("store export --format: '{}' is not trial-csv or npy",
                                       a.format));
  }
  auto store = OpenStore(a, true, false);
  if (!store) return std::unexpected(store.error());
  auto task = store->GetTask(a.task);
  if (!task) return std::unexpected(task.error());
  std::error_code ec;
  std::filesystem::create_directories(a.out, ec);
  if (ec) return IOError(fmt::format("{}: cannot create: {}", a.out, ec.message()));
  std::vector<Trial> trials;
  auto s = store->ForEachTrial(task->id, [&](const StoredTrial& t) -> Status {
    Trial trial;
    trial.trace = t.trace;
    if (t.label) trial.label = t.label->label;
    trials.push_back(std::move(trial));
    return {};
  });
  if (!s) return s;
  if (a.format == "npy") {
    if (auto w = io::WriteNpy(a.out, trials, a.channel); !w) return w;
  } else {
    for (const Trial& t : trials) {
      auto path = io::WriteTrialCsv(a.out, t);
      if (!path) return std::unexpected(path.error());
    }
  }
  std::printf("exported %zu trials of task '%s' to %s (%s)\n", trials.size(), a.task.c_str(),
              a.out.c_str(), a.format.c_str());
  return {};
}

std::string Counts(const std::map<std::string, int64_t>& m) {
  std::string out;
  for (const auto& [k, v] : m) out += fmt::format("{}{}={}", out.empty() ? "" : " ", k, v);
  return out.empty() ? "-" : out;
}

Status Stats(const StoreArgs& a) {
  auto store = OpenStore(a, true, false);
  if (!store) return std::unexpected(store.error());
  auto stats = store->Stats();
  if (!stats) return std::unexpected(stats.error());
  if (a.json) {
    std::printf("{\"db\":\"%s\",\"schema_version\":%d,\"trials\":%lld,\"labels\":%lld,"
                "\"audit_rows\":%lld,\"tasks\":[",
                a.db.c_str(), stats->schema_version, static_cast<long long>(stats->trials),
                static_cast<long long>(stats->labels), static_cast<long long>(stats->audit_rows));
    auto obj = [](const std::map<std::string, int64_t>& m) {
      std::string out = "{";
      for (const auto& [k, v] : m) out += fmt::format("{}\"{}\":{}", out.size() > 1 ? "," : "", k, v);
      return out + "}";
    };
    for (size_t i = 0; i < stats->tasks.size(); ++i) {
      const TaskStats& t = stats->tasks[i];
      std::printf("%s{\"id\":%lld,\"name\":\"%s\",\"features\":\"%s\",\"trials\":%lld,"
                  "\"labelled\":%lld,\"by_verdict\":%s,\"by_label_source\":%s,\"by_label\":%s}",
                  i ? "," : "", static_cast<long long>(t.task.id), t.task.name.c_str(),
                  t.task.feature_params.c_str(), static_cast<long long>(t.trials),
                  static_cast<long long>(t.labelled), obj(t.by_verdict).c_str(),
                  obj(t.by_label_source).c_str(), obj(t.by_label).c_str());
    }
    std::printf("]}\n");
    return {};
  }
  std::printf("%s: schema v%d, %lld trials, %lld labels, %lld label audit rows, %zu tasks\n",
              a.db.c_str(), stats->schema_version, static_cast<long long>(stats->trials),
              static_cast<long long>(stats->labels), static_cast<long long>(stats->audit_rows),
              stats->tasks.size());
  for (const TaskStats& t : stats->tasks) {
    std::printf("task %lld '%s' (%s): %lld trials, %lld labelled\n  verdict: %s\n"
                "  label source: %s\n  label: %s\n",
                static_cast<long long>(t.task.id), t.task.name.c_str(),
                t.task.feature_params.c_str(), static_cast<long long>(t.trials),
                static_cast<long long>(t.labelled), Counts(t.by_verdict).c_str(),
                Counts(t.by_label_source).c_str(), Counts(t.by_label).c_str());
  }
  return {};
}

Status Check(const StoreArgs& a) {
  auto store = OpenStore(a, true, false);
  if (!store) return std::unexpected(store.error());
  auto report = store->IntegrityCheck();
  if (!report) return std::unexpected(report.error());
  if (*report != "ok") return Corruption(fmt::format("{}: integrity check: {}", a.db, *report));
  std::printf("%s: ok (schema v%d)\n", a.db.c_str(), store->schema_version());
  return {};
}

Status List(const StoreArgs& a) {
  auto store = OpenStore(a, true, false);
  if (!store) return std::unexpected(store.error());
  auto task = store->GetTask(a.task);
  if (!task) return std::unexpected(task.error());
  auto trials = store->ListTrials(task->id, a.offset, a.limit);
  if (!trials) return std::unexpected(trials.error());
  std::printf("id,seq,trace_id,samples,rate_hz,verdict,positive_votes,k,base_size,label,source\n");
  for (const StoredTrialSummary& t : *trials) {
    std::printf("%lld,%lld,%s,%lld,%g,%s,%d,%d,%lld,%s,%s\n", static_cast<long long>(t.id),
                static_cast<long long>(t.seq), t.trace_id.c_str(),
                static_cast<long long>(t.num_samples), t.sample_rate_hz,
                t.decision ? std::string(VerdictName(t.decision->verdict)).c_str() : "",
                t.decision ? t.decision->positive_votes : 0, t.decision ? t.decision->k : 0,
                t.decision ? static_cast<long long>(t.decision->base_size) : 0LL,
                t.label ? std::string(LabelName(t.label->label)).c_str() : "",
                t.label ? std::string(LabelSourceName(t.label->source)).c_str() : "");
  }
  return {};
}

Status SetLabel(const StoreArgs& a) {
  auto label = ParseLabel(a.label);
  if (!label) return std::unexpected(label.error());
  auto source = ParseLabelSource(a.label_source);
  if (!source) return std::unexpected(source.error());
  auto store = OpenStore(a, false, false);
  if (!store) return std::unexpected(store.error());
  Status s = a.correct ? store->CorrectLabel(a.trial, *label, *source, NowUnixMs(), a.note)
                       : store->RecordLabel(a.trial, *label, *source, NowUnixMs(), a.note);
  if (!s) return s;
  std::printf("trial %lld labelled %s (%s)\n", static_cast<long long>(a.trial),
              std::string(LabelName(*label)).c_str(), std::string(LabelSourceName(*source)).c_str());
  return {};
}

void Finish(int* exit_code, const Status& s) {
  *exit_code = s ? 0 : ReportError(s.error());
}

}  // namespace

void AddOnlineStoreOptions(CLI::App* cmd, OnlineStoreOptions* options) {
  cmd->add_option("--store", options->path,
                  "Persist the run to this trial store (SQLite) and resume it if the store "
                  "already holds part of it (one run, one l)");
  cmd->add_option("--store-task", options->task, "Store task of the run")->capture_default_str();
  cmd->add_option("--store-max-new", options->max_new,
                  "With --store: stop after this many new instances (-1: to the end)")
      ->capture_default_str();
}

Status RunOnlineStored(const OnlineStoreOptions& o, const std::vector<Trial>& trials,
                       VerifierOptions verifier, std::span<const double> l_values,
                       bool given_order, uint64_t seed, bool quiet) {
  if (l_values.size() != 1) {
    return InvalidArgument(fmt::format("--store: persists one run with one l, got {} l values "
                                       "(pass --l with a single value)",
                                       l_values.size()));
  }
  verifier.rule = fmt::format("lvalue:{}", l_values[0]);
  if (auto s = verifier.Validate(); !s) return s;
  std::vector<Trial> stream;
  stream.reserve(trials.size());
  if (given_order) {
    stream = trials;
  } else {
    for (uint32_t i : ShuffledOrder(trials.size(), seed)) stream.push_back(trials[i]);
  }
  auto oracle = SimulatedOracle::Create(stream, {});
  if (!oracle) return std::unexpected(oracle.error());
  auto store = TrialStore::Open(o.path);
  if (!store) return std::unexpected(store.error());
  StoredOnlineOptions so;
  so.task = o.task;
  so.verifier = verifier;
  so.max_new = o.max_new;
  auto run = RunOnlineWithStore(*store, stream, *oracle, so);
  if (!run) return std::unexpected(run.error());
  if (!quiet) {
    const Counters& c = run->counters;
    std::printf("store %s task '%s': %s at instance %lld (replayed %lld stored, %lld pending "
                "skipped), processed %lld now, %lld of %zu done\n",
                o.path.c_str(), o.task.c_str(), run->resumed_at > 0 ? "resumed" : "started",
                static_cast<long long>(run->resumed_at),
                static_cast<long long>(run->rebuild.replayed),
                static_cast<long long>(run->rebuild.skipped_pending),
                static_cast<long long>(run->processed_now),
                static_cast<long long>(run->resumed_at + run->processed_now), stream.size());
    std::printf("rule %s, k %d, %s order%s: processed %lld, verifications %lld (bootstrap %lld, "
                "uncertain %lld), decided %lld, base %lld, TP %lld FP %lld TN %lld FN %lld, "
                "precision %.4f, recall %.4f\n",
                verifier.rule.c_str(), verifier.k, given_order ? "given" : "shuffled",
                given_order ? "" : fmt::format(" (seed {})", seed).c_str(),
                static_cast<long long>(c.processed), static_cast<long long>(c.verifications()),
                static_cast<long long>(c.bootstrap_verifications),
                static_cast<long long>(c.uncertain_verifications),
                static_cast<long long>(c.decided), static_cast<long long>(c.base_size),
                static_cast<long long>(c.tp), static_cast<long long>(c.fp),
                static_cast<long long>(c.tn), static_cast<long long>(c.fn), c.precision(),
                c.recall());
  }
  return {};
}

void AddStoreCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<StoreArgs>();
  auto* cmd = app.add_subcommand("store", "Import, export and inspect a durable trial store "
                                          "(SQLite, see docs/STORE.md)");
  cmd->require_subcommand(1);
  auto add_db = [&](CLI::App* sub) {
    sub->add_option("--db", args->db, "Store file")->capture_default_str();
    sub->add_option("--busy-timeout-ms", args->busy_timeout_ms,
                    "Wait this long for a lock held by another process")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
  };

  auto* imp = cmd->add_subcommand("import", "Import a dataset into a task in one transaction "
                                            "(a bad file imports nothing)");
  add_db(imp);
  imp->add_option("--task", args->task, "Task name")->required();
  imp->add_option("--data", args->data, "Dataset path (folder or file)")->required();
  imp->add_option("--format", args->format, "auto, trial-csv, ur-rtde, wide-csv, npy")
      ->capture_default_str();
  imp->add_option("--labels", args->labels, "ur_rtde labels file (default <folder>/labels.csv)");
  imp->add_option("--row-rate", args->row_rate_hz, "Sample rate of wide-CSV / NPY rows, Hz")
      ->capture_default_str();
  imp->add_option("--row-channel", args->row_channel, "Channel name of wide-CSV / NPY rows")
      ->capture_default_str();
  imp->add_flag("--allow-unlabelled", args->allow_unlabelled, "Import trials without label");
  imp->add_option("--features", args->features,
                  "Feature params of a new task, e.g. \"axis=fz window=0:inf savgol=15:2 reduce=10\"");
  imp->add_option("--source", args->source, "Label source recorded for the labels")
      ->capture_default_str();
  imp->add_option("--note", args->note, "Note stored with the labels");
  imp->callback([args, exit_code] { Finish(exit_code, Import(*args)); });

  auto* exp = cmd->add_subcommand("export", "Export a task's trials (current labels)");
  add_db(exp);
  exp->add_option("--task", args->task, "Task name")->required();
  exp->add_option("--out", args->out, "Output folder")->required();
  exp->add_option("--format", args->format, "trial-csv or npy")->required();
  exp->add_option("--channel", args->channel, "Channel written to X.npy")->capture_default_str();
  exp->callback([args, exit_code] { Finish(exit_code, Export(*args)); });

  auto* st = cmd->add_subcommand("stats", "Counts per task, label source and verdict");
  add_db(st);
  st->add_flag("--json", args->json, "Print JSON");
  st->callback([args, exit_code] { Finish(exit_code, Stats(*args)); });

  auto* chk = cmd->add_subcommand("check", "PRAGMA integrity_check of the store");
  add_db(chk);
  chk->callback([args, exit_code] { Finish(exit_code, Check(*args)); });

  auto* ls = cmd->add_subcommand("list", "List a task's trials in processing order (CSV)");
  add_db(ls);
  ls->add_option("--task", args->task, "Task name")->required();
  ls->add_option("--offset", args->offset, "First position")->capture_default_str();
  ls->add_option("--limit", args->limit, "At most this many (-1: all)")->capture_default_str();
  ls->callback([args, exit_code] { Finish(exit_code, List(*args)); });

  auto* lab = cmd->add_subcommand("label", "Record (or, with --correct, correct) a trial's label");
  add_db(lab);
  lab->add_option("--trial", args->trial, "Trial id")->required();
  lab->add_option("--label", args->label, "positive / negative")->required();
  lab->add_option("--source", args->label_source, "height_check, operator, import, simulator")
      ->capture_default_str();
  lab->add_flag("--correct", args->correct, "Replace an existing label (needs --note)");
  lab->add_option("--note", args->note, "Why");
  lab->callback([args, exit_code] { Finish(exit_code, SetLabel(*args)); });
}

}  // namespace forceverify::cli
