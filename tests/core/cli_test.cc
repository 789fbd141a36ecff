// End-to-end tests of `forceverify features` and `forceverify classify` (FV_BINARY) on the
// real fera traces, on a wide CSV and on an NPY pair generated with numpy, checked against
// scipy / scikit-learn computed live by FV_PYTHON; exit codes and messages on bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "forceverify/io/dataset.h"
#include "forceverify/io/features.h"
#include "io_test_util.h"

namespace forceverify::io {
namespace {

using io_test::Lines;
using io_test::ReadFile;
using io_test::RunForceverify;
using io_test::RunPython;
using io_test::RunResult;
using io_test::ScratchDir;
using io_test::Split;

std::string FeraDir() { return (std::filesystem::path(FV_SHARED_DIR) / "data" / "fera").string(); }

double ParseDouble(const std::string& text) {
  double v = std::nan("");
  std::from_chars(text.data(), text.data() + text.size(), v);
  return v;
}

struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

Csv ReadCsv(const std::filesystem::path& file) {
  Csv csv;
  const auto lines = Lines(ReadFile(file));
  if (lines.empty()) return csv;
  csv.header = Split(lines[0]);
  for (size_t i = 1; i < lines.size(); ++i) csv.rows.push_back(Split(lines[i]));
  return csv;
}

// sklearn KNeighborsClassifier(algorithm='brute') on two feature CSVs (id,label,x0..):
// prints the positive votes among the k neighbours of every query row.
constexpr char kSklearnVotes[] = R"PY(
import csv, sys
import numpy as np
from sklearn.neighbors import KNeighborsClassifier
def load(path):
    with open(path, newline='') as f:
        rows = list(csv.reader(f))[1:]
    return np.array([[float(v) for v in r[2:]] for r in rows]), np.array([int(r[1]) for r in rows])
Xt, yt = load(sys.argv[1])
Xq, _ = load(sys.argv[2])
k, metric, p = int(sys.argv[3]), sys.argv[4], float(sys.argv[5])
kw = dict(n_neighbors=k, metric=metric, algorithm='brute')
if metric == 'minkowski':
    kw['p'] = p
clf = KNeighborsClassifier(**kw).fit(Xt, yt)
idx = clf.kneighbors(Xq, return_distance=False)
pred = clf.predict(Xq)
for row, pr in zip(idx, pred):
    print(int(yt[row].sum()), int(pr))
)PY";

// Force-shaped wide CSV (40 trials x 200 samples at 100 Hz), a train/query split of it, the
// same data as an NPY pair (float32 X, uint8 y), and scipy's features for
// --window 0:1.5 --savgol 11:3 --reduce 7 of both.
constexpr char kMakeWide[] = R"PY(
import os, sys
import numpy as np
from scipy.signal import savgol_filter
d = sys.argv[1]
rng = np.random.default_rng(3)
n, m, rate = 40, 200, 100.0
t = np.arange(m) / rate
X, y = [], []
for i in range(n):
    lab = i % 2
    peak = 0.8 + 0.3 * rng.random() + (0.2 if lab else 0.0)
    x = -4 + 20 * (1.5 if lab else 1.0) * np.exp(-((t - peak) / 0.05) ** 2) + rng.normal(0, 0.5, m)
    X.append(x); y.append(lab)
X = np.array(X); y = np.array(y)
def write(path, rows):
    with open(path, 'w') as f:
        f.write('id,label,' + ','.join('f%d' % j for j in range(m)) + '\n')
        for i in rows:
            f.write('w%d,%d,' % (i, y[i]) + ','.join(repr(float(v)) for v in X[i]) + '\n')
write(os.path.join(d, 'wide.csv'), range(n))
write(os.path.join(d, 'train.csv'), range(30))
write(os.path.join(d, 'query.csv'), range(30, n))
os.makedirs(os.path.join(d, 'npy'))
np.save(os.path.join(d, 'npy', 'X.npy'), X.astype(np.float32))
np.save(os.path.join(d, 'npy', 'y.npy'), y.astype(np.uint8))
def features(X, path):
    with open(path, 'w') as f:
        for x in X:
            s = x[t < 1.5]
            s = savgol_filter(s, 11, 3)
            f.write(' '.join(float(np.mean(s[i:i + 7])).hex() for i in range(0, len(s), 7)) + '\n')
features(X, os.path.join(d, 'expected64.txt'))
features(X.astype(np.float32).astype(np.float64), os.path.join(d, 'expected32.txt'))
)PY";

const std::vector<std::string> kWideFeatureArgs = {"--row-rate", "100", "--window", "0:1.5",
                                                   "--savgol", "11:3", "--reduce", "7"};

std::vector<std::string> Concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// Checks classify's output file and printed summary against sklearn's votes, for the
// l-Value rule with `l` percent.
void ExpectClassifyMatchesSklearn(const RunResult& run, const std::filesystem::path& out,
                                  const std::string& sklearn_out, int k, double l) {
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const Csv csv = ReadCsv(out);
  EXPECT_THAT(csv.header, ::testing::ElementsAre("id", "label", "verdict", "positive_votes", "k"));
  const auto expected = Lines(sklearn_out);
  ASSERT_EQ(csv.rows.size(), expected.size());
  int tp = 0, fp = 0, tn = 0, fn = 0, uncertain = 0;
  for (size_t i = 0; i < csv.rows.size(); ++i) {
    const auto& row = csv.rows[i];
    ASSERT_EQ(row.size(), 5u);
    const auto e = Split(expected[i], ' ');
    const int votes = std::stoi(e[0]);
    EXPECT_EQ(std::stoi(row[3]), votes) << row[0];
    EXPECT_EQ(std::stoi(row[4]), k);
    const int majority = std::max(votes, k - votes);
    std::string verdict = "uncertain";
    if (100.0 * majority >= l * k * (1 - 1e-12)) verdict = votes > k - votes ? "positive" : "negative";
    EXPECT_EQ(row[2], verdict) << row[0];
    if (l <= 50.0) {  // plain majority = sklearn's predict
      EXPECT_EQ(row[2], e[1] == "1" ? "positive" : "negative") << row[0];
    }
    const bool pos = row[1] == "1";
    if (verdict == "uncertain") {
      ++uncertain;
    } else if (verdict == "positive") {
      (pos ? tp : fp)++;
    } else {
      (pos ? fn : tn)++;
    }
  }
  EXPECT_THAT(run.out, ::testing::HasSubstr(fmt::format(
                           "confusion (decided) TP {} FP {} TN {} FN {};", tp, fp, tn, fn)));
  EXPECT_THAT(run.out, ::testing::HasSubstr(fmt::format("uncertain share {:.6g} ({}/{})",
                                                        double(uncertain) / csv.rows.size(),
                                                        uncertain, csv.rows.size())));
  if (tp + fp > 0) {
    EXPECT_THAT(run.out, ::testing::HasSubstr(fmt::format("precision {:.6g} ({}/{})",
                                                          double(tp) / (tp + fp), tp, tp + fp)));
  } else {
    EXPECT_THAT(run.out, ::testing::HasSubstr("precision n/a (0/0)"));
  }
  if (tp + fn > 0) {
    EXPECT_THAT(run.out, ::testing::HasSubstr(fmt::format("recall {:.6g} ({}/{})",
                                                          double(tp) / (tp + fn), tp, tp + fn)));
  }
}

TEST(CliTest, HelpOnBothCommands) {
  ScratchDir dir;
  auto f = RunForceverify({"features", "--help"}, dir);
  EXPECT_EQ(f.exit_code, 0) << f.err;
  for (const char* opt : {"--data", "--axis", "--window", "--savgol", "--reduce", "--out", "--format"}) {
    EXPECT_THAT(f.out, ::testing::HasSubstr(opt));
  }
  auto c = RunForceverify({"classify", "--help"}, dir);
  EXPECT_EQ(c.exit_code, 0) << c.err;
  for (const char* opt : {"--train", "--query", "--k", "--metric", "--p", "--l", "--out"}) {
    EXPECT_THAT(c.out, ::testing::HasSubstr(opt));
  }
}

TEST(CliTest, FeaturesOnFeraEqualLibrary) {
  ScratchDir dir;
  const auto out = dir / "fera_features.csv";
  auto run = RunForceverify({"features", "--data", FeraDir(), "--out", out.string()}, dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, ::testing::HasSubstr("read 30 trials (14 positive, 16 negative, 0 unlabelled)"));
  EXPECT_THAT(run.out, ::testing::HasSubstr("1000 samples at 500 Hz"));
  const Csv csv = ReadCsv(out);
  ASSERT_EQ(csv.header.size(), 102u);
  EXPECT_EQ(csv.header[0], "id");
  EXPECT_EQ(csv.header[1], "label");
  EXPECT_EQ(csv.header[101], "x99");
  auto expected = LoadFeatures(FeraDir(), LoadOptions{}, FeatureParams{});
  ASSERT_TRUE(expected) << expected.error().ToString();
  ASSERT_EQ(csv.rows.size(), 30u);
  for (size_t i = 0; i < 30; ++i) {
    EXPECT_EQ(csv.rows[i][0], expected->ids[i]);
    EXPECT_EQ(csv.rows[i][1], *expected->labels[i] == Label::kPositive ? "1" : "0");
    for (size_t j = 0; j < 100; ++j) {
      EXPECT_EQ(ParseDouble(csv.rows[i][2 + j]), expected->row(i)[j]);  // %.17g: bit for bit
    }
  }
}

TEST(CliTest, ClassifyFeraMatchesSklearn) {
  ScratchDir dir;
  const auto features = dir / "f.csv";
  ASSERT_EQ(RunForceverify({"features", "--data", FeraDir(), "--out", features.string()}, dir).exit_code, 0);
  auto votes = RunPython(kSklearnVotes, {features.string(), features.string(), "11", "cosine", "2"}, dir);
  ASSERT_EQ(votes.exit_code, 0) << votes.err;
  for (double l : {100.0, 50.0, 100.0 * 9 / 11}) {
    SCOPED_TRACE(l);
    const auto out = dir / "c.csv";
    auto run = RunForceverify({"classify", "--train", FeraDir(), "--query", FeraDir(), "--l",
                               fmt::format("{}", l), "--out", out.string()},
                              dir);
    ExpectClassifyMatchesSklearn(run, out, votes.out, 11, l);
  }
}

class CliWideTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new ScratchDir();
    auto r = RunPython(kMakeWide, {dir_->path().string()}, *dir_);
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string P(const std::string& name) { return (*dir_ / name).string(); }
  static void ExpectFeatures(const std::string& csv_file, const std::string& expected_file) {
    const Csv csv = ReadCsv(csv_file);
    const auto expected = Lines(ReadFile(expected_file));
    ASSERT_EQ(csv.rows.size(), expected.size());
    ASSERT_EQ(csv.header.size(), 2u + 22u);  // ceil(150 / 7) features
    for (size_t i = 0; i < expected.size(); ++i) {
      const auto e = Split(expected[i], ' ');
      ASSERT_EQ(e.size(), 22u);
      EXPECT_EQ(csv.rows[i][1], i % 2 ? "1" : "0");
      for (size_t j = 0; j < e.size(); ++j) {
        EXPECT_NEAR(ParseDouble(csv.rows[i][2 + j]), std::strtod(e[j].c_str(), nullptr), 1e-9)
            << csv.rows[i][0] << " x" << j;
      }
    }
  }
  static ScratchDir* dir_;
};
ScratchDir* CliWideTest::dir_ = nullptr;

TEST_F(CliWideTest, FeaturesOfWideCsvEqualScipy) {
  auto run = RunForceverify(Concat({"features", "--data", P("wide.csv"), "--out", P("wf.csv")},
                                   kWideFeatureArgs), *dir_);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, ::testing::HasSubstr("[wide-csv], 200 samples at 100 Hz"));
  ExpectFeatures(P("wf.csv"), P("expected64.txt"));
  EXPECT_EQ(ReadCsv(P("wf.csv")).rows[3][0], "w3");
}

TEST_F(CliWideTest, FeaturesOfNpyPairEqualScipy) {
  auto run = RunForceverify(Concat({"features", "--data", P("npy"), "--out", P("nf.csv")},
                                   kWideFeatureArgs), *dir_);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, ::testing::HasSubstr("[npy], 200 samples at 100 Hz"));
  ExpectFeatures(P("nf.csv"), P("expected32.txt"));
  EXPECT_EQ(ReadCsv(P("nf.csv")).rows[3][0], "3");
}

TEST_F(CliWideTest, ClassifyWideMinkowskiMatchesSklearn) {
  for (const char* name : {"train", "query"}) {
    auto f = RunForceverify(Concat({"features", "--data", P(std::string(name) + ".csv"), "--out",
                                    P(std::string(name) + "_f.csv")}, kWideFeatureArgs), *dir_);
    ASSERT_EQ(f.exit_code, 0) << f.err;
  }
  auto votes = RunPython(kSklearnVotes, {P("train_f.csv"), P("query_f.csv"), "5", "minkowski", "3"},
                         *dir_);
  ASSERT_EQ(votes.exit_code, 0) << votes.err;
  auto run = RunForceverify(Concat({"classify", "--train", P("train.csv"), "--query",
                                    P("query.csv"), "--k", "5", "--metric", "minkowski", "--p",
                                    "3", "--l", "80", "--out", P("cls.csv")}, kWideFeatureArgs),
                            *dir_);
  EXPECT_THAT(run.out, ::testing::HasSubstr("metric=minkowski:3"));
  ExpectClassifyMatchesSklearn(run, P("cls.csv"), votes.out, 5, 80);
}

TEST_F(CliWideTest, ClassifyAcrossFormats) {
  // Train on the NPY pair, query the wide CSV: same trials (float32 vs float64 samples).
  auto run = RunForceverify(Concat({"classify", "--train", P("npy"), "--query", P("wide.csv"),
                                    "--k", "3", "--metric", "euclidean", "--out", P("x.csv")},
                                   kWideFeatureArgs), *dir_);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(ReadCsv(P("x.csv")).rows.size(), 40u);
}

struct BadCliCase {
  std::string name;
  std::vector<std::string> args;  // "%D" = scratch folder, "%F" = fera
  int exit_code;
  std::string stderr_text;        // exact (after substitution), or a substring if prefixed "~"
};

class CliBadInputTest : public ::testing::TestWithParam<BadCliCase> {};

std::string Substitute(std::string s, const std::string& dir) {
  for (auto [key, value] : {std::pair<std::string, std::string>{"%D", dir}, {"%F", FeraDir()}}) {
    for (size_t pos; (pos = s.find(key)) != std::string::npos;) s.replace(pos, 2, value);
  }
  return s;
}

TEST_P(CliBadInputTest, ExitCodeAndMessage) {
  ScratchDir dir;
  io_test::WriteFile(dir / "bad.csv", "id,label,f0,f1\na,1,0.5,1\nb,0,0.5,oops\n");
  io_test::WriteFile(dir / "short.csv", "id,label,f0,f1,f2,f3,f4,f5,f6,f7,f8,f9,f10,f11,f12,f13,f14\n"
                                        "a,1,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15\n");
  std::vector<std::string> args;
  for (const auto& a : GetParam().args) args.push_back(Substitute(a, dir.path().string()));
  auto run = RunForceverify(args, dir);
  EXPECT_EQ(run.exit_code, GetParam().exit_code) << run.err;
  const std::string expected = Substitute(GetParam().stderr_text, dir.path().string());
  if (expected.starts_with("~")) {
    EXPECT_THAT(run.err, ::testing::HasSubstr(expected.substr(1)));
  } else {
    EXPECT_EQ(run.err, expected + "\n");
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "out.csv"));  // nothing written on error
}

INSTANTIATE_TEST_SUITE_P(
    Cases, CliBadInputTest,
    ::testing::Values(
        BadCliCase{"MissingData", {"features", "--out", "%D/out.csv"}, 106, "~--data is required"},
        BadCliCase{"NoSuchPath", {"features", "--data", "%D/nope", "--out", "%D/out.csv"}, 2,
                   "forceverify: NotFound: %D/nope: no such file or folder"},
        BadCliCase{"BadSavgol", {"features", "--data", "%F", "--savgol", "15", "--out", "%D/out.csv"}, 2,
                   "forceverify: InvalidArgument: --savgol: expected two integers A:B (e.g. 15:2), "
                   "got '15'"},
        BadCliCase{"EvenSavgol", {"features", "--data", "%F", "--savgol", "14:2", "--out", "%D/out.csv"},
                   2, "~savgol window must be odd"},
        BadCliCase{"BadWindow", {"features", "--data", "%F", "--window", "1", "--out", "%D/out.csv"}, 2,
                   "forceverify: InvalidArgument: --window: expected START:END in seconds (e.g. "
                   "0:1.5, 0.5: or 0:inf), got '1'"},
        BadCliCase{"BadAxis", {"features", "--data", "%F", "--axis", "fw", "--out", "%D/out.csv"}, 2,
                   "forceverify: InvalidArgument: --axis: unknown axis 'fw' (expected fx, fy, fz, "
                   "mx, my or mz)"},
        BadCliCase{"BadFormat", {"features", "--data", "%F", "--format", "xls", "--out", "%D/out.csv"}, 2,
                   "forceverify: InvalidArgument: --format: unknown dataset format 'xls' (expected "
                   "auto, trial-csv, ur-rtde, wide-csv or npy)"},
        BadCliCase{"NonNumericField",
                   {"features", "--data", "%D/bad.csv", "--savgol", "off", "--out", "%D/out.csv"}, 2,
                   "forceverify: InvalidArgument: %D/bad.csv:3: field f1: not a number: 'oops'"},
        BadCliCase{"KTooLarge", {"classify", "--train", "%F", "--query", "%F", "--k", "31", "--out",
                                 "%D/out.csv"}, 2,
                   "forceverify: InvalidArgument: --k 31: the training set %F has only 30 trials"},
        BadCliCase{"BadMetric", {"classify", "--train", "%F", "--query", "%F", "--metric", "hamming",
                                 "--out", "%D/out.csv"}, 2,
                   "~--metric: unknown metric 'hamming'"},
        BadCliCase{"BadL", {"classify", "--train", "%F", "--query", "%F", "--l", "120", "--out",
                            "%D/out.csv"}, 2,
                   "forceverify: InvalidArgument: --l: must be in [0, 100] percent, got 120"},
        BadCliCase{"DimensionMismatch",
                   {"classify", "--train", "%F", "--query", "%D/short.csv", "--savgol", "off",
                    "--out", "%D/out.csv"}, 2,
                   "~%D/short.csv: 2 features per trial, but the training set %F has 100"}),
    [](const auto& info) { return info.param.name; });

}  // namespace
}  // namespace forceverify::io
