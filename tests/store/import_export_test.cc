// forceverify store import / export / stats through the real executable: every dataset
// format, one transaction per import, and a sample-for-sample round trip of the real fera
// recordings (read in place from FV_SHARED_DIR, never copied).
#include <sys/wait.h>

#include <array>
#include <bit>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "forceverify/io/dataset.h"
#include "forceverify/store.h"
#include "store/store_test_util.h"

namespace forceverify {
namespace {

using ::testing::HasSubstr;
using testing::TempDir;

struct RunResult {
  int exit_code = -1;
  std::string output;  // stdout + stderr
};

RunResult RunCli(const std::string& args) {
  const std::string cmd = fmt::format("'{}' {} 2>&1", FV_BINARY, args);
  RunResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// An independent reader of a per-trial CSV: header and the rows as parsed doubles.
struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> columns;
};

Csv ParseCsv(const std::filesystem::path& file) {
  std::ifstream in(file);
  Csv csv;
  std::string line;
  std::getline(in, line);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  std::stringstream hs(line);
  for (std::string f; std::getline(hs, f, ',');) csv.header.push_back(f);
  csv.columns.resize(csv.header.size());
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::stringstream ls(line);
    size_t c = 0;
    for (std::string f; std::getline(ls, f, ','); ++c) {
      EXPECT_LT(c, csv.columns.size()) << file;
      csv.columns[c].push_back(std::strtod(f.c_str(), nullptr));
    }
  }
  return csv;
}

bool BitEqual(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), 8 * a.size()) == 0;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The channel a trial-CSV column is stored as (FX_Base -> fx, MuX_Base -> mx, TCP_Z -> tcp_z).
std::string ChannelOf(const std::string& column) {
  static const std::map<std::string, std::string> kForce = {
      {"FX_Base", "fx"}, {"FY_Base", "fy"}, {"FZ_Base", "fz"},
      {"MuX_Base", "mx"}, {"MuY_Base", "my"}, {"MuZ_Base", "mz"}};
  auto it = kForce.find(column);
  return it != kForce.end() ? it->second : Lower(column);
}

const std::filesystem::path kFera = std::filesystem::path(FV_SHARED_DIR) / "data" / "fera";

TEST(StoreImportExportTest, FeraRoundTripsSampleForSample) {
  ASSERT_TRUE(std::filesystem::is_directory(kFera)) << kFera;
  TempDir dir;
  const auto db = dir / "cell.db";
  size_t n = 0;  // the recordings (the folder also holds SOURCE.md)
  for (const auto& e : std::filesystem::directory_iterator(kFera)) n += e.path().extension() == ".csv";
  auto imp = RunCli(fmt::format("store import --db '{}' --task fera --data '{}'", db.string(), kFera.string()));
  ASSERT_EQ(imp.exit_code, 0) << imp.output;
  EXPECT_THAT(imp.output, HasSubstr(fmt::format("imported {} trials (trial-csv)", n)));

  // The store holds every column of every original file, bit for bit.
  std::map<std::string, std::filesystem::path> originals;  // trace id -> file
  for (const auto& e : std::filesystem::directory_iterator(kFera)) {
    if (e.path().extension() != ".csv") continue;  // SOURCE.md
    std::string stem = e.path().stem().string();
    const bool pos = stem.ends_with("_True");
    stem = stem.substr(0, stem.size() - (pos ? 5 : 6));
    originals[stem] = e.path();
  }
  ASSERT_EQ(originals.size(), n);
  ASSERT_GE(n, 20u);
  {
    StoreOpenOptions ro;
    ro.read_only = true;
    auto store = TrialStore::Open(db, ro);
    ASSERT_TRUE(store) << store.error().ToString();
    auto task = store->GetTask("fera");
    ASSERT_TRUE(task);
    int seen = 0;
    ASSERT_TRUE(store->ForEachTrial(task->id, [&](const StoredTrial& t) -> Status {
      ++seen;
      EXPECT_TRUE(originals.contains(t.trace.id)) << t.trace.id;
      const Csv csv = ParseCsv(originals[t.trace.id]);
      EXPECT_EQ(t.trace.channels.size(), csv.header.size() - 1);
      for (size_t c = 1; c < csv.header.size(); ++c) {
        auto ch = t.trace.Channel(ChannelOf(csv.header[c]));
        EXPECT_TRUE(ch) << t.trace.id << " " << csv.header[c];
        if (!ch) continue;
        EXPECT_TRUE(BitEqual(std::vector<double>(ch->begin(), ch->end()), csv.columns[c]))
            << t.trace.id << " column " << csv.header[c];
      }
      EXPECT_EQ(t.trace.start_time_s, csv.columns[0].front());
      const bool positive = originals[t.trace.id].stem().string().ends_with("_True");
      EXPECT_TRUE(t.label);
      if (t.label) {
        EXPECT_EQ(t.label->label, positive ? Label::kPositive : Label::kNegative);
        EXPECT_EQ(t.label->source, LabelSource::kImport);
      }
      return {};
    }));
    EXPECT_EQ(seen, static_cast<int>(n));
  }

  // Export to per-trial CSV: the same files, sample for sample (timestamps are regenerated
  // from start + i / rate and compared to the microsecond).
  const auto out = dir / "export";
  auto exp = RunCli(fmt::format("store export --db '{}' --task fera --out '{}' --format trial-csv",
                             db.string(), out.string()));
  ASSERT_EQ(exp.exit_code, 0) << exp.output;
  int files = 0;
  for (const auto& [id, original] : originals) {
    const auto exported = out / original.filename();
    ASSERT_TRUE(std::filesystem::exists(exported)) << exported;
    ++files;
    const Csv a = ParseCsv(original), b = ParseCsv(exported);
    ASSERT_EQ(a.header, b.header) << id;
    for (size_t c = 1; c < a.header.size(); ++c) {
      EXPECT_TRUE(BitEqual(a.columns[c], b.columns[c])) << id << " column " << a.header[c];
    }
    ASSERT_EQ(a.columns[0].size(), b.columns[0].size());
    for (size_t i = 0; i < a.columns[0].size(); ++i) {
      ASSERT_NEAR(a.columns[0][i], b.columns[0][i], 1e-6) << id << " Timestamp row " << i;
    }
  }
  EXPECT_EQ(files, static_cast<int>(n));

  // Export to NPY: X.npy holds fz of every trial, y.npy the labels (read back with numpy).
  const auto npy = dir / "npy";
  auto np = RunCli(fmt::format("store export --db '{}' --task fera --out '{}' --format npy --channel fz",
                            db.string(), npy.string()));
  ASSERT_EQ(np.exit_code, 0) << np.output;
  auto loaded = io::LoadDataset(npy);
  ASSERT_TRUE(loaded) << loaded.error().ToString();
  ASSERT_EQ(loaded->trials.size(), n);
  std::map<bool, int> labels;
  for (const Trial& t : loaded->trials) labels[*t.label == Label::kPositive]++;
  int positives = 0;
  for (const auto& [id, f] : originals) positives += f.stem().string().ends_with("_True");
  EXPECT_EQ(labels[true], positives);
  const std::string py = fmt::format(
      "import numpy as np, glob, sys\n"
      "X = np.load('{}/X.npy'); y = np.load('{}/y.npy')\n"
      "files = sorted(glob.glob('{}/*.csv'))\n"
      "rows = {{tuple(np.loadtxt(f, delimiter=',', skiprows=1, usecols=3).tolist()) for f in files}}\n"
      "assert X.dtype == np.float64 and X.shape[0] == len(files), (X.dtype, X.shape)\n"
      "assert all(tuple(r.tolist()) in rows for r in X), 'a row of X.npy is not the fz column of an original'\n"
      "print('npy ok', X.shape, int(y.sum()))\n",
      npy.string(), npy.string(), kFera.string());
  std::ofstream(dir / "check.py") << py;
  FILE* p = popen(fmt::format("'{}' '{}' 2>&1", FV_PYTHON, (dir / "check.py").string()).c_str(), "r");
  std::string pyout(4096, '\0');
  pyout.resize(fread(pyout.data(), 1, pyout.size(), p));
  EXPECT_EQ(pclose(p), 0) << pyout;
  EXPECT_THAT(pyout, HasSubstr(fmt::format("npy ok ({},", n)));

  auto stats = RunCli(fmt::format("store stats --db '{}'", db.string()));
  ASSERT_EQ(stats.exit_code, 0) << stats.output;
  EXPECT_THAT(stats.output, HasSubstr(fmt::format("{} trials, {} labels", n, n)));
  EXPECT_THAT(stats.output, HasSubstr(fmt::format("label source: import={}", n)));
  EXPECT_THAT(stats.output, HasSubstr(fmt::format("verdict: none={}", n)));
  EXPECT_THAT(stats.output, HasSubstr(fmt::format("label: negative={} positive={}", static_cast<int>(n) - positives, positives)));
}

// Writes a small dataset of `n` synthetic trials in every format the loaders read.
struct Formats {
  std::filesystem::path trial_csv, ur_rtde, wide_csv, npy;
};

Formats WriteFormats(const std::filesystem::path& root, int n) {
  Formats f{root / "trial_csv", root / "ur_rtde", root / "wide.csv", root / "npy"};
  std::filesystem::create_directories(f.trial_csv);
  std::filesystem::create_directories(f.ur_rtde);
  std::vector<Trial> trials;
  for (int i = 0; i < n; ++i) {
    Trial t;
    t.trace = testing::RandomTrace(fmt::format("s{:02d}", i), 50, 7 + i);
    t.trace.start_time_s = 0;
    t.label = i % 2 ? Label::kPositive : Label::kNegative;
    EXPECT_TRUE(io::WriteTrialCsv(f.trial_csv, t));
    trials.push_back(t);
  }
  EXPECT_TRUE(io::WriteNpy(f.npy, trials, "fz"));
  std::ofstream wide(f.wide_csv);
  wide << "id,label";
  for (int j = 0; j < 50; ++j) wide << ",f" << j;
  wide << "\n";
  std::ofstream labels(f.ur_rtde / "labels.csv");
  labels << "file,label\n";
  for (const Trial& t : trials) {
    wide << t.trace.id << "," << (*t.label == Label::kPositive ? 1 : 0);
    for (double x : t.trace.channels[2]) wide << fmt::format(",{:.17g}", x);
    wide << "\n";
    std::ofstream rec(f.ur_rtde / (t.trace.id + ".csv"));
    rec << "timestamp,actual_TCP_force_0,actual_TCP_force_1,actual_TCP_force_2,"
           "actual_TCP_force_3,actual_TCP_force_4,actual_TCP_force_5\n";
    for (size_t i = 0; i < t.trace.num_samples(); ++i) {
      rec << fmt::format("{:.17g}", 100.0 + i * 0.002);
      for (int c = 0; c < 6; ++c) rec << fmt::format(",{:.17g}", t.trace.channels[c][i]);
      rec << "\n";
    }
    labels << t.trace.id << ".csv," << (*t.label == Label::kPositive ? "true" : "false") << "\n";
  }
  return f;
}

TEST(StoreImportExportTest, ImportsEveryDatasetFormat) {
  TempDir dir;
  const Formats f = WriteFormats(dir.path(), 6);
  const auto db = dir / "cell.db";
  const std::vector<std::pair<std::string, std::filesystem::path>> cases = {
      {"trial-csv", f.trial_csv}, {"ur-rtde", f.ur_rtde}, {"wide-csv", f.wide_csv}, {"npy", f.npy}};
  for (const auto& [format, path] : cases) {
    SCOPED_TRACE(format);
    auto r = RunCli(fmt::format("store import --db '{}' --task {} --data '{}' --format {}", db.string(),
                             format, path.string(), format));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_THAT(r.output, HasSubstr(fmt::format("imported 6 trials ({})", format)));
  }
  auto store = TrialStore::Open(db);
  ASSERT_TRUE(store);
  // fz of trial s03 is bit-identical whichever format it came through.
  std::vector<std::vector<double>> fz;
  for (const auto& [format, path] : cases) {
    auto task = store->GetTask(format);
    ASSERT_TRUE(task) << format;
    auto list = store->ListTrials(task->id, 3, 1);
    ASSERT_TRUE(list);
    ASSERT_EQ(list->size(), 1u);
    auto t = store->GetTrial(list->front().id);
    ASSERT_TRUE(t);
    EXPECT_EQ(t->label->label, Label::kPositive) << format;
    fz.emplace_back(t->trace.Channel(Axis::kFz)->begin(), t->trace.Channel(Axis::kFz)->end());
  }
  for (size_t i = 1; i < fz.size(); ++i) EXPECT_TRUE(BitEqual(fz[0], fz[i])) << cases[i].first;
}

TEST(StoreImportExportTest, ABadFileImportsNothingAndIsNamed) {
  TempDir dir;
  const Formats f = WriteFormats(dir.path(), 6);
  const auto db = dir / "cell.db";
  auto ok = RunCli(fmt::format("store import --db '{}' --task peg --data '{}'", db.string(), f.trial_csv.string()));
  ASSERT_EQ(ok.exit_code, 0) << ok.output;
  // Damage one field of the fifth file.
  const auto bad = f.trial_csv / "s04_False.csv";
  std::ifstream in(bad);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  const size_t line3 = text.find('\n', text.find('\n', text.find('\n') + 1) + 1) + 1;
  const size_t comma = text.find(',', line3);
  text.insert(comma + 1, "abc");
  std::ofstream(bad, std::ios::trunc) << text;
  auto r = RunCli(fmt::format("store import --db '{}' --task peg --data '{}'", db.string(), f.trial_csv.string()));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.output, HasSubstr("s04_False.csv:4"));
  EXPECT_THAT(r.output, HasSubstr("nothing imported"));
  auto store = TrialStore::Open(db);
  auto task = store->GetTask("peg");
  EXPECT_EQ(*store->CountTrials(task->id), 6);  // the first import only
}

TEST(StoreImportExportTest, ForeignFileIsRefusedByTheCli) {
  TempDir dir;
  std::ofstream(dir / "notes.db") << "hello\n";
  auto r = RunCli(fmt::format("store stats --db '{}'", (dir / "notes.db").string()));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.output, HasSubstr("Corruption"));
  EXPECT_THAT(r.output, HasSubstr("not a forceverify store"));
  std::ifstream in(dir / "notes.db");
  std::string content((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(content, "hello\n");
  auto missing = RunCli(fmt::format("store stats --db '{}'", (dir / "none.db").string()));
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.output, HasSubstr("no such store"));
}

// Done-when of issue 4: `experiment online --store FILE` persists a replay and a second run
// resumes it, ending where an uninterrupted run ends.
TEST(StoreImportExportTest, ExperimentOnlineWithStoreResumes) {
  TempDir dir;
  const std::string common =
      "experiment online --sim-trials 120 --sim-positives 50 --sim-seed 3 --l 100 --order shuffled "
      "--seed 5";
  auto first = RunCli(fmt::format("{} --store '{}' --store-max-new 50", common, (dir / "a.db").string()));
  ASSERT_EQ(first.exit_code, 0) << first.output;
  EXPECT_THAT(first.output, HasSubstr("started at instance 0"));
  EXPECT_THAT(first.output, HasSubstr("processed 50 now, 50 of 120 done"));
  auto second = RunCli(fmt::format("{} --store '{}'", common, (dir / "a.db").string()));
  ASSERT_EQ(second.exit_code, 0) << second.output;
  EXPECT_THAT(second.output, HasSubstr("resumed at instance 50 (replayed 50 stored"));
  EXPECT_THAT(second.output, HasSubstr("processed 70 now, 120 of 120 done"));
  auto whole = RunCli(fmt::format("{} --store '{}'", common, (dir / "b.db").string()));
  ASSERT_EQ(whole.exit_code, 0) << whole.output;
  auto counters = [](const std::string& out) { return out.substr(out.find("rule lvalue:")); };
  EXPECT_EQ(counters(second.output), counters(whole.output));
  auto again = RunCli(fmt::format("{} --store '{}'", common, (dir / "b.db").string()));
  EXPECT_THAT(again.output, HasSubstr("processed 0 now, 120 of 120 done"));
  auto stats = RunCli(fmt::format("store stats --db '{}'", (dir / "a.db").string()));
  EXPECT_THAT(stats.output, HasSubstr("120 trials"));
}

}  // namespace
}  // namespace forceverify
