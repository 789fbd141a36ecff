// The real UR e-series recordings in FV_SHARED_DIR/data/fera (read in place, never copied):
// the loader against Python's csv module (live), against SOURCE.md's table, and the
// features against scipy.signal.savgol_filter + the authors' mean down-sampling.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "forceverify/io/dataset.h"
#include "forceverify/io/features.h"
#include "io_test_util.h"

namespace forceverify::io {
namespace {

using io_test::Lines;
using io_test::RunPython;
using io_test::ScratchDir;
using io_test::Split;

std::filesystem::path FeraDir() { return std::filesystem::path(FV_SHARED_DIR) / "data" / "fera"; }

double Hex(const std::string& text) { return std::strtod(text.c_str(), nullptr); }

class FeraTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto loaded = LoadDataset(FeraDir());
    ASSERT_TRUE(loaded) << loaded.error().ToString();
    dataset_ = new Dataset(std::move(*loaded));
  }
  static void TearDownTestSuite() {
    delete dataset_;
    dataset_ = nullptr;
  }
  static Dataset* dataset_;
};
Dataset* FeraTest::dataset_ = nullptr;

TEST_F(FeraTest, ThirtyTrialsOfOneSecondAt500Hz) {
  const Dataset& d = *dataset_;
  EXPECT_EQ(d.format, DatasetFormat::kTrialCsvDir);
  ASSERT_EQ(d.trials.size(), 30u);
  int positives = 0;
  for (const Trial& t : d.trials) {
    EXPECT_EQ(t.trace.num_samples(), 1000u) << t.trace.id;
    EXPECT_NEAR(t.trace.sample_rate_hz, 500.0, 500.0 * 1e-9) << t.trace.id;
    EXPECT_EQ(t.trace.start_time_s, 0.0);
    EXPECT_THAT(t.trace.channel_names,
                ::testing::ElementsAre("fx", "fy", "fz", "mx", "my", "mz", "tcp_x", "tcp_y",
                                       "tcp_z", "tcp_rx", "tcp_ry", "tcp_rz"));
    ASSERT_TRUE(t.label.has_value());
    positives += *t.label == Label::kPositive;
  }
  EXPECT_EQ(positives, 14);  // 14 *_True.csv, 16 *_False.csv (counted from the names)
  EXPECT_EQ(d.trials.front().trace.id, "56980be6e3a411efa401503eaa06e25e");
  EXPECT_EQ(d.trials[1].trace.id, "FERA2025_08_29_10_29_14");
}

// Python's csv module and float() (both correctly rounded, like std::from_chars): every
// file's label, row count, Fz min / max / sum and last TCP_Z, as float.hex.
constexpr char kCsvStats[] = R"PY(
import csv, glob, math, os, sys
for path in sorted(glob.glob(os.path.join(sys.argv[1], '*.csv'))):
    with open(path, newline='') as f:
        rows = list(csv.DictReader(f))
    fz = [float(r['FZ_Base']) for r in rows]
    name = os.path.basename(path)
    label = 1 if name.endswith('_True.csv') else 0
    print(name[:-4].rsplit('_', 1)[0], label, len(rows), min(fz).hex(), max(fz).hex(),
          math.fsum(fz).hex(), float(rows[-1]['TCP_Z']).hex(), float(rows[-1]['Timestamp']).hex())
)PY";

TEST_F(FeraTest, ValuesEqualPythonCsvModule) {
  ScratchDir scratch;
  auto r = RunPython(kCsvStats, {FeraDir().string()}, scratch);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = Lines(r.out);
  ASSERT_EQ(lines.size(), dataset_->trials.size());
  for (size_t i = 0; i < lines.size(); ++i) {
    const auto f = Split(lines[i], ' ');
    ASSERT_EQ(f.size(), 8u) << lines[i];
    const Trial& t = dataset_->trials[i];
    SCOPED_TRACE(t.trace.id);
    EXPECT_EQ(t.trace.id, f[0]);
    EXPECT_EQ(*t.label == Label::kPositive, f[1] == "1");
    EXPECT_EQ(t.trace.num_samples(), std::stoul(f[2]));
    const auto fz = *t.trace.Channel(Axis::kFz);
    EXPECT_EQ(*std::min_element(fz.begin(), fz.end()), Hex(f[3]));
    EXPECT_EQ(*std::max_element(fz.begin(), fz.end()), Hex(f[4]));
    double sum = 0;
    for (double v : fz) sum += v;
    EXPECT_NEAR(sum, Hex(f[5]), 1e-9);
    EXPECT_EQ(t.trace.Channel("tcp_z")->back(), Hex(f[6]));
    EXPECT_NEAR(t.trace.start_time_s + 999 / t.trace.sample_rate_hz, Hex(f[7]), 1e-12);
  }
}

// SOURCE.md's table: | file | label | rows | t_end s | Fz min | Fz max | Fz mean | ...
TEST_F(FeraTest, AgreesWithSourceMdTable) {
  std::ifstream in(FeraDir() / "SOURCE.md");
  ASSERT_TRUE(in) << "cannot read SOURCE.md";
  size_t matched = 0;
  for (std::string line; std::getline(in, line);) {
    if (!line.starts_with("| ") || line.find(".csv") == std::string::npos) continue;
    auto cells = Split(line, '|');
    for (auto& c : cells) {
      c.erase(0, c.find_first_not_of(' '));
      c.erase(c.find_last_not_of(' ') + 1);
    }
    // cells[0] is empty (text before the first '|').
    const std::string file = cells[1];
    const auto it = std::find_if(dataset_->trials.begin(), dataset_->trials.end(), [&](const Trial& t) {
      return file == t.trace.id + (*t.label == Label::kPositive ? "_True.csv" : "_False.csv");
    });
    ASSERT_NE(it, dataset_->trials.end()) << file;
    SCOPED_TRACE(file);
    EXPECT_EQ(cells[2], *it->label == Label::kPositive ? "True" : "False");
    EXPECT_EQ(std::stoul(cells[3]), it->trace.num_samples());
    EXPECT_NEAR(std::stod(cells[4]), (it->trace.num_samples() - 1) / it->trace.sample_rate_hz, 5e-4);
    const auto fz = *it->trace.Channel(Axis::kFz);
    double sum = 0;
    for (double v : fz) sum += v;
    // The table rounds to 2 decimals.
    EXPECT_NEAR(std::stod(cells[5]), *std::min_element(fz.begin(), fz.end()), 0.005 + 1e-9);
    EXPECT_NEAR(std::stod(cells[6]), *std::max_element(fz.begin(), fz.end()), 0.005 + 1e-9);
    EXPECT_NEAR(std::stod(cells[7]), sum / fz.size(), 0.005 + 1e-9);
    ++matched;
  }
  EXPECT_EQ(matched, 30u);
}

// scipy.signal.savgol_filter(fz, 15, 2) then [mean(x[i:i+10]) for i in range(0, n, 10)],
// on Fz in [0.2 s, 1.9 s) as numpy selects it: t = arange(n) / rate.
constexpr char kScipyFeatures[] = R"PY(
import csv, glob, os, sys
import numpy as np
from scipy.signal import savgol_filter
for path in sorted(glob.glob(os.path.join(sys.argv[1], '*.csv'))):
    with open(path, newline='') as f:
        rows = list(csv.DictReader(f))
    fz = np.array([float(r['FZ_Base']) for r in rows])
    t = np.array([float(r['Timestamp']) for r in rows])
    rate = 1.0 / np.median(np.diff(t))
    ts = np.arange(len(fz)) / rate
    x = fz[(ts >= 0.2) & (ts < 1.9)]
    y = savgol_filter(x, 15, 2)
    feats = [np.mean(y[i:i + 10]) for i in range(0, len(y), 10)]
    print(' '.join(float(v).hex() for v in feats))
)PY";

TEST_F(FeraTest, FeaturesEqualScipy) {
  ScratchDir scratch;
  auto r = RunPython(kScipyFeatures, {FeraDir().string()}, scratch);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  FeatureParams params;  // fz, savgol 15:2, reduce 10
  params.window_start_s = 0.2;
  params.window_end_s = 1.9;
  auto features = ComputeFeatures(*dataset_, params);
  ASSERT_TRUE(features) << features.error().ToString();
  EXPECT_EQ(features->dim, 85u);  // 850 samples / 10
  const auto lines = Lines(r.out);
  ASSERT_EQ(lines.size(), features->rows());
  for (size_t i = 0; i < lines.size(); ++i) {
    const auto expected = Split(lines[i], ' ');
    ASSERT_EQ(expected.size(), features->dim);
    for (size_t j = 0; j < features->dim; ++j) {
      EXPECT_NEAR(features->row(i)[j], Hex(expected[j]), 1e-9) << features->ids[i] << " x" << j;
    }
  }
}

}  // namespace
}  // namespace forceverify::io
