// Loaders of per-trial CSV folders, ur_rtde recordings and wide CSVs on good files and on
// each kind of bad file, asserting the exact error; WriteTrialCsv round trip.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "forceverify/io/dataset.h"
#include "io_test_util.h"

namespace forceverify::io {
namespace {

using io_test::ScratchDir;
using io_test::WriteFile;

constexpr char kHeader[] = "Timestamp,FX_Base,FY_Base,FZ_Base,MuX_Base,MuY_Base,MuZ_Base,TCP_Z";

// A per-trial CSV with the given timestamps and Fz values; the other columns are constant.
std::string TrialCsv(const std::vector<std::string>& times, const std::vector<std::string>& fz,
                     const std::string& eol = "\r\n", const std::string& header = kHeader) {
  std::string text = header + eol;
  for (size_t i = 0; i < times.size(); ++i) {
    text += times[i] + ",1.5,-2," + fz[i] + ",0.125,0,-0.5,0.3" + eol;
  }
  return text;
}

const std::vector<std::string> kTimes = {"0", "0.25", "0.5", "0.75"};
const std::vector<std::string> kFz = {"1", "-2.5", "3e-3", "4"};

std::string ErrorOf(const Result<Dataset>& r) {
  return r ? std::string("(no error)") : r.error().message;
}

TEST(TrialCsvTest, ReadsCrlfFileWithAllColumns) {
  ScratchDir dir;
  WriteFile(dir / "a_True.csv", TrialCsv(kTimes, kFz));
  auto trace = ReadTrialCsv(dir / "a_True.csv");
  ASSERT_TRUE(trace) << trace.error().ToString();
  EXPECT_EQ(trace->id, "a");
  EXPECT_THAT(trace->channel_names,
              ::testing::ElementsAre("fx", "fy", "fz", "mx", "my", "mz", "tcp_z"));
  EXPECT_EQ(trace->num_samples(), 4u);
  EXPECT_DOUBLE_EQ(trace->sample_rate_hz, 4.0);
  EXPECT_EQ(trace->start_time_s, 0.0);
  EXPECT_THAT(*trace->Channel(Axis::kFz), ::testing::ElementsAre(1.0, -2.5, 3e-3, 4.0));
  EXPECT_THAT(*trace->Channel(Axis::kMx), ::testing::Each(0.125));
  EXPECT_THAT(*trace->Channel("tcp_z"), ::testing::Each(0.3));
}

TEST(TrialCsvTest, ToleratesLfNoTrailingNewlineAndTrailingBlankLines) {
  ScratchDir dir;
  std::string text = TrialCsv(kTimes, kFz, "\n");
  WriteFile(dir / "lf_False.csv", text.substr(0, text.size() - 1));  // no final newline
  WriteFile(dir / "blank_True.csv", TrialCsv(kTimes, kFz) + "\r\n\r\n");
  for (const char* name : {"lf_False.csv", "blank_True.csv"}) {
    auto trace = ReadTrialCsv(dir / name);
    ASSERT_TRUE(trace) << trace.error().ToString();
    EXPECT_EQ(trace->num_samples(), 4u) << name;
  }
}

TEST(TrialCsvTest, ColumnsInAnyOrderAndStartTime) {
  ScratchDir dir;
  WriteFile(dir / "b_True.csv",
            "MuZ_Base,FZ_Base,Timestamp,FY_Base,FX_Base,MuY_Base,MuX_Base\n"
            "6,3,10.5,2,1,5,4\n6,3.5,10.75,2,1,5,4\n");
  auto trace = ReadTrialCsv(dir / "b_True.csv");
  ASSERT_TRUE(trace) << trace.error().ToString();
  EXPECT_EQ(trace->start_time_s, 10.5);
  EXPECT_THAT(*trace->Channel(Axis::kFz), ::testing::ElementsAre(3.0, 3.5));
  EXPECT_THAT(*trace->Channel(Axis::kMz), ::testing::ElementsAre(6.0, 6.0));
}

struct BadTrialCase {
  std::string name;
  std::string contents;
  std::string error;  // "%F" is replaced by the file path
};

class BadTrialCsvTest : public ::testing::TestWithParam<BadTrialCase> {};

TEST_P(BadTrialCsvTest, ExactError) {
  ScratchDir dir;
  const auto file = dir / "t_True.csv";
  WriteFile(file, GetParam().contents);
  std::string expected = GetParam().error;
  expected.replace(expected.find("%F"), 2, file.string());
  auto trace = ReadTrialCsv(file);
  ASSERT_FALSE(trace);
  EXPECT_EQ(trace.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(trace.error().message, expected);
  // The folder loader reports the same error.
  auto dataset = LoadDataset(dir.path());
  EXPECT_EQ(ErrorOf(dataset), expected);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadTrialCsvTest,
    ::testing::Values(
        BadTrialCase{"MissingColumn",
                     TrialCsv(kTimes, kFz, "\r\n",
                              "Timestamp,FX_Base,FY_Base,FZ,MuX_Base,MuY_Base,MuZ_Base,TCP_Z"),
                     "%F:1: missing column 'FZ_Base'"},
        BadTrialCase{"MissingTimestamp",
                     TrialCsv(kTimes, kFz, "\r\n",
                              "Time,FX_Base,FY_Base,FZ_Base,MuX_Base,MuY_Base,MuZ_Base,TCP_Z"),
                     "%F:1: missing column 'Timestamp'"},
        BadTrialCase{"DuplicateColumn",
                     TrialCsv(kTimes, kFz, "\r\n",
                              "Timestamp,FX_Base,FY_Base,FZ_Base,MuX_Base,MuY_Base,MuZ_Base,FZ_Base"),
                     "%F:1: duplicate column 'FZ_Base'"},
        BadTrialCase{"NonNumeric", TrialCsv(kTimes, {"1", "abc", "3", "4"}),
                     "%F:3: field FZ_Base: not a number: 'abc'"},
        BadTrialCase{"TrailingGarbage", TrialCsv(kTimes, {"1", "2", "3.5x", "4"}),
                     "%F:4: field FZ_Base: not a number: '3.5x'"},
        BadTrialCase{"EmptyValue", TrialCsv(kTimes, {"1", "2", "", "4"}),
                     "%F:4: field FZ_Base: empty value"},
        BadTrialCase{"NaN", TrialCsv(kTimes, {"1", "2", "nan", "4"}),
                     "%F:4: field FZ_Base: NaN or Inf value: 'nan'"},
        BadTrialCase{"Inf", TrialCsv(kTimes, {"-inf", "2", "3", "4"}),
                     "%F:2: field FZ_Base: NaN or Inf value: '-inf'"},
        BadTrialCase{"OutOfRange", TrialCsv(kTimes, {"1", "2", "3", "1e999"}),
                     "%F:5: field FZ_Base: number out of range: '1e999'"},
        BadTrialCase{"NonMonotonic", TrialCsv({"0", "0.5", "0.25", "0.75"}, kFz),
                     "%F:4: field Timestamp: timestamps not increasing: 0.25 after 0.5"},
        BadTrialCase{"RepeatedTimestamp", TrialCsv({"0", "0.25", "0.25", "0.5"}, kFz),
                     "%F:4: field Timestamp: timestamps not increasing: 0.25 after 0.25"},
        BadTrialCase{"RateChangesWithinFile",
                     TrialCsv({"0", "0.25", "0.5", "0.75", "1.25"}, {"1", "2", "3", "4", "5"}),
                     "%F:6: field Timestamp: step 0.5 s differs from the median step 0.25 s by "
                     "more than 1% (the sample rate must be constant)"},
        BadTrialCase{"OneSample", TrialCsv({"0"}, {"1"}),
                     "%F: field Timestamp: 1 sample(s), need at least 2 to measure the sample "
                     "rate"},
        BadTrialCase{"HeaderOnly", std::string(kHeader) + "\r\n",
                     "%F: field Timestamp: 0 sample(s), need at least 2 to measure the sample "
                     "rate"},
        BadTrialCase{"EmptyFile", "", "%F: empty file (expected a header line)"},
        BadTrialCase{"ShortRow",
                     std::string(kHeader) + "\r\n0,1,2,3,4,5,6,7\r\n0.25,1,2,3,4,5,6\r\n",
                     "%F:3: expected 8 fields as in the header, found 7"},
        BadTrialCase{"BlankLineInside",
                     std::string(kHeader) + "\r\n0,1,2,3,4,5,6,7\r\n\r\n0.25,1,2,3,4,5,6,7\r\n",
                     "%F:3: blank line between data rows"}),
    [](const auto& info) { return info.param.name; });

TEST(TrialCsvDirTest, LoadsFolderInNameOrderWithLabels) {
  ScratchDir dir;
  WriteFile(dir / "b_False.csv", TrialCsv(kTimes, kFz));
  WriteFile(dir / "a_True.csv", TrialCsv(kTimes, kFz));
  WriteFile(dir / "README.md", "not a trial");
  auto dataset = LoadDataset(dir.path());
  ASSERT_TRUE(dataset) << dataset.error().ToString();
  EXPECT_EQ(dataset->format, DatasetFormat::kTrialCsvDir);
  EXPECT_EQ(dataset->source, dir.path().string());
  ASSERT_EQ(dataset->trials.size(), 2u);
  EXPECT_EQ(dataset->trials[0].trace.id, "a");
  EXPECT_EQ(dataset->trials[0].label, Label::kPositive);
  EXPECT_EQ(dataset->trials[1].trace.id, "b");
  EXPECT_EQ(dataset->trials[1].label, Label::kNegative);
}

TEST(TrialCsvDirTest, UnreadableLabelUnlessUnlabelledAllowed) {
  ScratchDir dir;
  WriteFile(dir / "a_True.csv", TrialCsv(kTimes, kFz));
  WriteFile(dir / "c_Maybe.csv", TrialCsv(kTimes, kFz));
  EXPECT_EQ(ErrorOf(LoadDataset(dir.path())),
            (dir / "c_Maybe.csv").string() +
                ": unreadable label: the file name must end in _True.csv or _False.csv");
  LoadOptions options;
  options.allow_unlabelled = true;
  auto dataset = LoadDataset(dir.path(), options);
  ASSERT_TRUE(dataset) << dataset.error().ToString();
  EXPECT_EQ(dataset->trials[1].trace.id, "c_Maybe");
  EXPECT_FALSE(dataset->trials[1].label.has_value());
}

TEST(TrialCsvDirTest, RateDiffersAcrossFiles) {
  ScratchDir dir;
  WriteFile(dir / "a_True.csv", TrialCsv(kTimes, kFz));
  WriteFile(dir / "b_True.csv", TrialCsv({"0", "0.5", "1", "1.5"}, kFz));
  EXPECT_EQ(ErrorOf(LoadDataset(dir.path())),
            (dir / "b_True.csv").string() + ": sample rate 2 Hz differs from 4 Hz of " +
                (dir / "a_True.csv").string() + " (all trials of a dataset must share one rate)");
}

TEST(TrialCsvDirTest, LengthDiffersAcrossFiles) {
  ScratchDir dir;
  WriteFile(dir / "a_True.csv", TrialCsv(kTimes, kFz));
  WriteFile(dir / "b_False.csv", TrialCsv({"0", "0.25", "0.5"}, {"1", "2", "3"}));
  EXPECT_EQ(ErrorOf(LoadDataset(dir.path())),
            (dir / "b_False.csv").string() + ": 3 samples, but " + (dir / "a_True.csv").string() +
                " has 4 (all trials of a dataset must have the same length)");
}

TEST(TrialCsvDirTest, DuplicateIdAcrossLabels) {
  ScratchDir dir;
  WriteFile(dir / "a_False.csv", TrialCsv(kTimes, kFz));
  WriteFile(dir / "a_True.csv", TrialCsv(kTimes, kFz));
  EXPECT_EQ(ErrorOf(LoadDataset(dir.path())),
            (dir / "a_True.csv").string() + ": duplicate trial id 'a' (also " +
                (dir / "a_False.csv").string() + ")");
}

TEST(LoadDatasetTest, EmptyFolderAndMissingPath) {
  ScratchDir dir;
  EXPECT_EQ(ErrorOf(LoadDataset(dir.path())),
            dir.path().string() + ": empty dataset: no .csv files and no X.npy/y.npy");
  auto missing = LoadDataset(dir / "nope");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  EXPECT_EQ(missing.error().message, (dir / "nope").string() + ": no such file or folder");
  WriteFile(dir / "data.txt", "x");
  EXPECT_EQ(ErrorOf(LoadDataset(dir / "data.txt")),
            (dir / "data.txt").string() +
                ": cannot tell the dataset format (expected a folder, a .csv or a .npy file; or "
                "give the format)");
}

TEST(LoadDatasetTest, FormatNamesRoundTrip) {
  for (DatasetFormat f : {DatasetFormat::kAuto, DatasetFormat::kTrialCsvDir,
                          DatasetFormat::kUrRtdeCsv, DatasetFormat::kWideCsv, DatasetFormat::kNpy}) {
    EXPECT_EQ(ParseDatasetFormat(DatasetFormatName(f)), f);
  }
  EXPECT_EQ(ParseDatasetFormat("parquet").error().message,
            "unknown dataset format 'parquet' (expected auto, trial-csv, ur-rtde, wide-csv or npy)");
}

// ---- ur_rtde recordings ----

std::string UrRtdeCsv(double t0, int rows, double fz0) {
  std::string text =
      "timestamp,actual_TCP_force_0,actual_TCP_force_1,actual_TCP_force_2,actual_TCP_force_3,"
      "actual_TCP_force_4,actual_TCP_force_5,actual_TCP_pose_2\n";
  for (int i = 0; i < rows; ++i) {
    text += std::to_string(t0 + 0.125 * i) + ",0.5,-0.5," + std::to_string(fz0 + i) +
            ",0.01,0.02,0.03,0.25\n";
  }
  return text;
}

TEST(UrRtdeTest, LoadsRecordingsWithLabelsFile) {
  ScratchDir dir;
  WriteFile(dir / "rec1.csv", UrRtdeCsv(1000.0, 3, 1.0));
  WriteFile(dir / "rec2.csv", UrRtdeCsv(2000.0, 3, -5.0));
  WriteFile(dir / "labels.csv", "file,label\r\nrec1.csv,true\r\nrec2,0\r\n");
  auto dataset = LoadDataset(dir.path());
  ASSERT_TRUE(dataset) << dataset.error().ToString();
  EXPECT_EQ(dataset->format, DatasetFormat::kUrRtdeCsv);
  ASSERT_EQ(dataset->trials.size(), 2u);
  const Trace& t = dataset->trials[0].trace;
  EXPECT_EQ(t.id, "rec1");
  EXPECT_EQ(dataset->trials[0].label, Label::kPositive);
  EXPECT_EQ(dataset->trials[1].label, Label::kNegative);
  EXPECT_THAT(t.channel_names,
              ::testing::ElementsAre("fx", "fy", "fz", "mx", "my", "mz", "actual_tcp_pose_2"));
  EXPECT_DOUBLE_EQ(t.sample_rate_hz, 8.0);
  EXPECT_EQ(t.start_time_s, 1000.0);
  EXPECT_THAT(*t.Channel(Axis::kFz), ::testing::ElementsAre(1.0, 2.0, 3.0));
  EXPECT_THAT(*dataset->trials[1].trace.Channel(Axis::kMz), ::testing::Each(0.03));
}

TEST(UrRtdeTest, LabelsFileElsewhere) {
  ScratchDir dir;
  WriteFile(dir / "recs" / "r.csv", UrRtdeCsv(0.0, 3, 1.0));
  WriteFile(dir / "my_labels.csv", "file,label\nr.csv,false\n");
  LoadOptions options;
  options.labels_file = dir / "my_labels.csv";
  auto dataset = LoadDataset(dir / "recs", options);
  ASSERT_TRUE(dataset) << dataset.error().ToString();
  EXPECT_EQ(dataset->trials[0].label, Label::kNegative);
}

TEST(UrRtdeTest, Errors) {
  ScratchDir dir;
  WriteFile(dir / "rec1.csv", UrRtdeCsv(0.0, 3, 1.0));
  WriteFile(dir / "rec2.csv", UrRtdeCsv(0.0, 3, 1.0));
  const std::string labels = (dir / "labels.csv").string();
  auto error = [&] { return ErrorOf(LoadDataset(dir.path())); };

  EXPECT_EQ(error(), labels + ": labels file not found (ur_rtde recordings need a CSV 'file,label' "
                              "naming each recording's label)");
  WriteFile(dir / "labels.csv", "name,label\nrec1.csv,1\n");
  EXPECT_EQ(error(), labels + ":1: expected the header 'file,label', found 'name,label'");
  WriteFile(dir / "labels.csv", "file,label\nrec1.csv,1\nrec3.csv,0\n");
  EXPECT_EQ(error(), labels + ":3: field file: no recording 'rec3.csv' in " + dir.path().string());
  WriteFile(dir / "labels.csv", "file,label\nrec1.csv,1\nrec2.csv,maybe\n");
  EXPECT_EQ(error(), labels + ":3: field label: unreadable label 'maybe' (expected true/false, 1/0 "
                              "or positive/negative)");
  WriteFile(dir / "labels.csv", "file,label\nrec1.csv,1\nrec1,0\n");
  EXPECT_EQ(error(), labels + ":3: field file: second label for 'rec1.csv' (first on line 2)");
  WriteFile(dir / "labels.csv", "file,label\nrec1.csv,1\n");
  EXPECT_EQ(error(), (dir / "rec2.csv").string() + ": unreadable label: no entry in " + labels);
  WriteFile(dir / "labels.csv", "file,label\nrec1.csv,1\nrec2.csv,0\n");
  WriteFile(dir / "rec2.csv",
            "timestamp,actual_TCP_force_0,actual_TCP_force_1,actual_TCP_force_2\n0,1,2,3\n");
  EXPECT_EQ(error(), (dir / "rec2.csv").string() + ":1: missing column 'actual_TCP_force_3'");
}

// ---- wide CSV ----

TEST(WideCsvTest, ReadsWithAndWithoutId) {
  ScratchDir dir;
  WriteFile(dir / "with_id.csv", "id,label,f0,f1,f2\r\nt1,1,0.5,1.5,2.5\r\nt2,false,-1,0,1e3\r\n");
  WriteFile(dir / "no_id.csv", "label,x0,x1\n0,1,2\n1,3,4\n");
  LoadOptions options;
  options.row_sample_rate_hz = 100.0;
  options.row_channel = "fx";
  auto a = LoadDataset(dir / "with_id.csv", options);
  ASSERT_TRUE(a) << a.error().ToString();
  EXPECT_EQ(a->format, DatasetFormat::kWideCsv);
  ASSERT_EQ(a->trials.size(), 2u);
  EXPECT_EQ(a->trials[0].trace.id, "t1");
  EXPECT_EQ(a->trials[0].label, Label::kPositive);
  EXPECT_EQ(a->trials[1].label, Label::kNegative);
  EXPECT_EQ(a->trials[0].trace.sample_rate_hz, 100.0);
  EXPECT_THAT(a->trials[1].trace.channel_names, ::testing::ElementsAre("fx"));
  EXPECT_THAT(*a->trials[1].trace.Channel(Axis::kFx), ::testing::ElementsAre(-1.0, 0.0, 1000.0));
  auto b = LoadDataset(dir / "no_id.csv");
  ASSERT_TRUE(b) << b.error().ToString();
  EXPECT_EQ(b->trials[0].trace.id, "0");
  EXPECT_EQ(b->trials[1].trace.id, "1");
  EXPECT_THAT(*b->trials[1].trace.Channel(Axis::kFz), ::testing::ElementsAre(3.0, 4.0));
}

TEST(WideCsvTest, Errors) {
  ScratchDir dir;
  const auto file = dir / "w.csv";
  const std::string f = file.string();
  auto error = [&](const std::string& contents) {
    WriteFile(file, contents);
    return ErrorOf(LoadDataset(file));
  };
  EXPECT_EQ(error("id,f0,f1\na,1,2\n"), f + ":1: missing column 'label'");
  EXPECT_EQ(error("label,f0,f2\n1,1,2\n"),
            f + ":1: column 3 'f2': expected 'f1' (a wide CSV is [id,]label,f0,...,fN or "
                "[id,]label,x0,...,xN)");
  EXPECT_EQ(error("label,f0,x1\n1,1,2\n"),
            f + ":1: column 3 'x1': expected 'f1' (a wide CSV is [id,]label,f0,...,fN or "
                "[id,]label,x0,...,xN)");
  EXPECT_EQ(error("label\n1\n"), f + ":1: no feature columns (f0,... or x0,...)");
  EXPECT_EQ(error("label,f0,f1\n1,1,2\n0,1,two\n"), f + ":3: field f1: not a number: 'two'");
  EXPECT_EQ(error("label,f0,f1\n1,1,2\n0,inf,2\n"), f + ":3: field f0: NaN or Inf value: 'inf'");
  EXPECT_EQ(error("label,f0,f1\nyes,1,2\n"),
            f + ":2: field label: unreadable label 'yes' (expected true/false, 1/0 or "
                "positive/negative)");
  EXPECT_EQ(error("label,f0,f1\n,1,2\n"), f + ":2: field label: unreadable label: empty value");
  EXPECT_EQ(error("id,label,f0\na,1,2\na,0,3\n"),
            f + ":3: duplicate trial id 'a' (also " + f + ":2)");
  EXPECT_EQ(error("label,f0,f1\n1,1,2\n0,1\n"), f + ":3: expected 3 fields as in the header, found 2");
  EXPECT_EQ(error("label,f0,f1\n"), f + ": empty dataset (no trials)");
  WriteFile(file, "label,f0\n,1\n");
  LoadOptions options;
  options.allow_unlabelled = true;
  auto unlabelled = LoadDataset(file, options);
  ASSERT_TRUE(unlabelled) << unlabelled.error().ToString();
  EXPECT_FALSE(unlabelled->trials[0].label.has_value());
}

// ---- writer ----

Trial SixAxisTrial(const std::string& id, std::optional<Label> label) {
  Trial trial;
  trial.trace.id = id;
  trial.trace.sample_rate_hz = 500.0;
  trial.trace.start_time_s = 0.0;
  for (int c = 0; c < 6; ++c) {
    std::vector<double> samples;
    for (int i = 0; i < 50; ++i) samples.push_back(std::sin(0.1 * i + c) * 10.0 / 3.0 + 1e-17 * i);
    EXPECT_TRUE(trial.trace.SetChannel(std::string(AxisName(static_cast<Axis>(c))), samples));
  }
  EXPECT_TRUE(trial.trace.SetChannel("tcp_z", std::vector<double>(50, 0.1)));
  trial.label = label;
  return trial;
}

TEST(WriteTrialCsvTest, RoundTripsBitForBit) {
  ScratchDir dir;
  const Trial trial = SixAxisTrial("trial7", Label::kPositive);
  auto path = WriteTrialCsv(dir / "out", trial);
  ASSERT_TRUE(path) << path.error().ToString();
  EXPECT_EQ(*path, dir / "out" / "trial7_True.csv");
  EXPECT_TRUE(io_test::ReadFile(*path).starts_with(
      "Timestamp,FX_Base,FY_Base,FZ_Base,MuX_Base,MuY_Base,MuZ_Base,TCP_Z\n0,"));
  auto dataset = LoadDataset(dir / "out");
  ASSERT_TRUE(dataset) << dataset.error().ToString();
  ASSERT_EQ(dataset->trials.size(), 1u);
  const Trace& back = dataset->trials[0].trace;
  EXPECT_EQ(back.id, "trial7");
  EXPECT_EQ(dataset->trials[0].label, Label::kPositive);
  EXPECT_EQ(back.channel_names, trial.trace.channel_names);
  EXPECT_EQ(back.channels, trial.trace.channels);  // exact: %.17g round-trips
  EXPECT_NEAR(back.sample_rate_hz, 500.0, 1e-9);
  // No temporary files left behind.
  size_t files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir / "out")) ++files;
  EXPECT_EQ(files, 1u);
}

TEST(WriteTrialCsvTest, UnlabelledAndErrors) {
  ScratchDir dir;
  auto path = WriteTrialCsv(dir.path(), SixAxisTrial("u", std::nullopt));
  ASSERT_TRUE(path) << path.error().ToString();
  EXPECT_EQ(path->filename(), "u.csv");
  EXPECT_EQ(WriteTrialCsv(dir.path(), SixAxisTrial("a/b", Label::kNegative)).error().message,
            "trial id 'a/b' cannot be used as a file name");
  EXPECT_EQ(WriteTrialCsv(dir.path(), SixAxisTrial("x_True", std::nullopt)).error().message,
            "trial id 'x_True' of an unlabelled trial ends in _True/_False and would read back as "
            "labelled");
  Trial fz_only;
  fz_only.trace.id = "f";
  ASSERT_TRUE(fz_only.trace.SetChannel("fz", {1, 2, 3}));
  EXPECT_EQ(WriteTrialCsv(dir.path(), fz_only).error().message,
            "trace 'f' has no channel 'fx' (a per-trial CSV needs fx, fy, fz, mx, my and mz)");
}

}  // namespace
}  // namespace forceverify::io
