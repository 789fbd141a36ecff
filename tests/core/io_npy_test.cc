// The .npy reader and writer against numpy itself (FV_PYTHON, live): every supported dtype
// and format version, the refused layouts, and WriteNpy -> np.load round trips.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <string>
#include <vector>

#include "forceverify/io/dataset.h"
#include "forceverify/io/npy.h"
#include "io_test_util.h"

namespace forceverify::io {
namespace {

using io_test::RunPython;
using io_test::ScratchDir;

// Writes arrays with numpy: argv[1] = folder.
constexpr char kMakeArrays[] = R"PY(
import sys, os
import numpy as np
d = sys.argv[1]
X = np.arange(12, dtype=np.float64).reshape(3, 4) / 7.0 - 0.5
np.save(os.path.join(d, 'f8.npy'), X)
np.save(os.path.join(d, 'f4.npy'), X.astype('<f4'))
np.save(os.path.join(d, 'i8.npy'), np.array([0, 1, -5, 2**40], dtype='<i8'))
np.save(os.path.join(d, 'i4.npy'), np.array([0, 1, -5], dtype='<i4'))
np.save(os.path.join(d, 'u1.npy'), np.array([0, 1, 255], dtype='|u1'))
np.save(os.path.join(d, 'b1.npy'), np.array([True, False, True]))
with open(os.path.join(d, 'v2.npy'), 'wb') as f:
    np.lib.format.write_array(f, X, version=(2, 0))
np.save(os.path.join(d, 'fortran.npy'), np.asfortranarray(X))
np.save(os.path.join(d, 'big.npy'), X.astype('>f8'))
np.save(os.path.join(d, 'c16.npy'), X.astype(np.complex128))
np.save(os.path.join(d, 'scalar.npy'), np.float64(2.5))
)PY";

class NpyReadTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new ScratchDir();
    auto r = RunPython(kMakeArrays, {dir_->path().string()}, *dir_);
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::filesystem::path File(const std::string& name) { return *dir_ / name; }
  static ScratchDir* dir_;
};
ScratchDir* NpyReadTest::dir_ = nullptr;

std::vector<double> Expected3x4() {
  std::vector<double> x;
  for (int i = 0; i < 12; ++i) x.push_back(i / 7.0 - 0.5);
  return x;
}

TEST_F(NpyReadTest, Float64AndVersion2) {
  for (const char* name : {"f8.npy", "v2.npy"}) {
    auto a = ReadNpy(File(name));
    ASSERT_TRUE(a) << a.error().ToString();
    EXPECT_EQ(a->descr, "<f8");
    EXPECT_THAT(a->shape, ::testing::ElementsAre(3u, 4u));
    EXPECT_EQ(a->real, Expected3x4()) << name;  // numpy computes i / 7.0 - 0.5 the same way
    EXPECT_TRUE(a->integer.empty());
  }
}

TEST_F(NpyReadTest, Float32WidensExactly) {
  auto a = ReadNpy(File("f4.npy"));
  ASSERT_TRUE(a) << a.error().ToString();
  EXPECT_EQ(a->descr, "<f4");
  std::vector<double> expected;
  for (double v : Expected3x4()) expected.push_back(static_cast<float>(v));
  EXPECT_EQ(a->real, expected);
}

TEST_F(NpyReadTest, IntegerAndBoolDtypes) {
  EXPECT_THAT(ReadNpy(File("i8.npy"))->integer,
              ::testing::ElementsAre(0, 1, -5, int64_t{1} << 40));
  EXPECT_THAT(ReadNpy(File("i4.npy"))->integer, ::testing::ElementsAre(0, 1, -5));
  EXPECT_THAT(ReadNpy(File("u1.npy"))->integer, ::testing::ElementsAre(0, 1, 255));
  EXPECT_THAT(ReadNpy(File("b1.npy"))->integer, ::testing::ElementsAre(1, 0, 1));
  auto s = ReadNpy(File("scalar.npy"));
  ASSERT_TRUE(s) << s.error().ToString();
  EXPECT_TRUE(s->shape.empty());
  EXPECT_THAT(s->real, ::testing::ElementsAre(2.5));
}

TEST_F(NpyReadTest, RefusedLayouts) {
  auto fortran = ReadNpy(File("fortran.npy"));
  ASSERT_FALSE(fortran);
  EXPECT_EQ(fortran.error().message,
            File("fortran.npy").string() +
                ": field fortran_order: Fortran-order arrays are not supported (save with "
                "np.ascontiguousarray)");
  EXPECT_EQ(ReadNpy(File("big.npy")).error().message,
            File("big.npy").string() +
                ": field descr: big-endian dtype '>f8' is not supported (save little-endian, "
                "e.g. a.astype('<f8'))");
  EXPECT_EQ(ReadNpy(File("c16.npy")).error().message,
            File("c16.npy").string() +
                ": field descr: unsupported dtype '<c16' (expected '<f8', '<f4', '<i8', '<i4', "
                "'|u1' or '|b1')");
}

TEST_F(NpyReadTest, TruncatedAndForeignFiles) {
  ScratchDir dir;
  std::string bytes = io_test::ReadFile(File("f8.npy"));
  io_test::WriteFile(dir / "short.npy", bytes.substr(0, bytes.size() - 8));
  auto r = ReadNpy(dir / "short.npy");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kCorruption);
  EXPECT_EQ(r.error().message,
            (dir / "short.npy").string() + ": data is 88 bytes, shape (3, 4) of '<f8' needs 96");
  io_test::WriteFile(dir / "text.npy", "hello, world");
  EXPECT_EQ(ReadNpy(dir / "text.npy").error().message,
            (dir / "text.npy").string() + ": not a .npy file (no \\x93NUMPY magic)");
  EXPECT_EQ(ReadNpy(dir / "absent.npy").error().code, ErrorCode::kNotFound);
}

// The NPY dataset loader: X.npy + y.npy, by folder or by X.npy path.
constexpr char kMakePairs[] = R"PY(
import sys, os
import numpy as np
d = sys.argv[1]
rng = np.random.default_rng(7)
X = rng.normal(size=(5, 30))
def pair(name, X, y):
    os.makedirs(os.path.join(d, name))
    np.save(os.path.join(d, name, 'X.npy'), X)
    np.save(os.path.join(d, name, 'y.npy'), y)
pair('good', X, np.array([1, 0, 1, 1, 0]))
pair('good32', X.astype(np.float32), np.array([1, 0, 1, 1, 0], dtype=np.int32))
pair('bad_label', X, np.array([1, 0, 2, 1, 0]))
pair('float_labels', X, np.array([1.0, 0, 1, 1, 0]))
pair('short_y', X, np.array([1, 0, 1]))
pair('int_x', np.arange(10).reshape(2, 5), np.array([1, 0]))
pair('one_d', X[0], np.array([1]))
Xn = X.copy(); Xn[3, 4] = np.nan
pair('nan', Xn, np.array([1, 0, 1, 1, 0]))
np.savetxt(os.path.join(d, 'good.txt'), X, fmt='%.17g')
)PY";

TEST(NpyDatasetTest, LoadsPairsAndRefusesBadOnes) {
  ScratchDir dir;
  auto made = RunPython(kMakePairs, {dir.path().string()}, dir);
  ASSERT_EQ(made.exit_code, 0) << made.err;
  auto by_folder = LoadDataset(dir / "good");
  ASSERT_TRUE(by_folder) << by_folder.error().ToString();
  EXPECT_EQ(by_folder->format, DatasetFormat::kNpy);
  ASSERT_EQ(by_folder->trials.size(), 5u);
  EXPECT_EQ(by_folder->trials[2].trace.id, "2");
  EXPECT_EQ(by_folder->trials[1].label, Label::kNegative);
  EXPECT_EQ(by_folder->trials[2].label, Label::kPositive);
  EXPECT_EQ(by_folder->trials[0].trace.sample_rate_hz, 500.0);
  // Values equal numpy's text dump parsed with from_chars (exact).
  const auto lines = io_test::Lines(io_test::ReadFile(dir / "good.txt"));
  ASSERT_EQ(lines.size(), 5u);
  for (size_t i = 0; i < 5; ++i) {
    std::vector<double> expected;
    for (const auto& field : io_test::Split(lines[i], ' ')) {
      double v;
      std::from_chars(field.data(), field.data() + field.size(), v);
      expected.push_back(v);
    }
    EXPECT_EQ(std::vector<double>(by_folder->trials[i].trace.Channel(Axis::kFz)->begin(),
                                  by_folder->trials[i].trace.Channel(Axis::kFz)->end()),
              expected);
  }
  auto by_file = LoadDataset(dir / "good32" / "X.npy");
  ASSERT_TRUE(by_file) << by_file.error().ToString();
  EXPECT_EQ(by_file->trials[4].label, Label::kNegative);
  EXPECT_EQ((*by_file->trials[0].trace.Channel(Axis::kFz))[0],
            static_cast<double>(static_cast<float>((*by_folder->trials[0].trace.Channel(Axis::kFz))[0])));

  auto error = [&](const std::string& name) {
    auto r = LoadDataset(dir / name);
    return r ? std::string("(no error)") : r.error().message;
  };
  const std::string d = dir.path().string();
  EXPECT_EQ(error("bad_label"), d + "/bad_label/y.npy: element 2: unreadable label 2 (expected 0 or 1)");
  EXPECT_EQ(error("float_labels"), d + "/float_labels/y.npy: field descr: dtype '<f8': labels must be "
                                       "integers ('<i8', '<i4', '|u1' or '|b1')");
  EXPECT_EQ(error("short_y"), d + "/short_y/y.npy: field shape: expected (5,) to match X's 5 rows, "
                                  "found 1 dimension(s) of 3 values");
  EXPECT_EQ(error("int_x"), d + "/int_x/X.npy: field descr: dtype '<i8': X must be float64 ('<f8') "
                                "or float32 ('<f4')");
  EXPECT_EQ(error("one_d"), d + "/one_d/X.npy: field shape: X must be 2-D (trials x samples), has 1 "
                                "dimension(s)");
  EXPECT_EQ(error("nan"), d + "/nan/X.npy: row 3, column 4: NaN or Inf value: nan");
  EXPECT_EQ(error("good/y.npy"), d + "/good/y.npy: is the label array; pass X.npy or its folder");
}

// WriteNpy -> numpy.load: dtype, shape, C order and every value bit for bit.
constexpr char kCheckWritten[] = R"PY(
import sys, os
import numpy as np
d = sys.argv[1]
X = np.load(os.path.join(d, 'X.npy'))
y = np.load(os.path.join(d, 'y.npy'))
assert X.dtype == np.dtype('<f8'), X.dtype
assert y.dtype == np.dtype('<i8'), y.dtype
assert X.flags['C_CONTIGUOUS']
with open(os.path.join(d, 'X.npy'), 'rb') as f:
    version = np.lib.format.read_magic(f)
    np.lib.format.read_array_header_1_0(f)
    assert f.tell() % 64 == 0, f.tell()
print(X.shape[0], X.shape[1], y.shape[0])
print(' '.join(str(int(v)) for v in y))
print(' '.join(float(v).hex() for v in X.ravel()))
)PY";

TEST(WriteNpyTest, NumpyReadsWhatWeWrite) {
  ScratchDir dir;
  std::vector<Trial> trials;
  for (int t = 0; t < 4; ++t) {
    Trial trial;
    trial.trace.id = "t" + std::to_string(t);
    std::vector<double> fz;
    for (int i = 0; i < 7; ++i) fz.push_back(std::exp(0.3 * i - t) * (t % 2 ? -1 : 1) / 3.0);
    ASSERT_TRUE(trial.trace.SetChannel("fz", fz));
    ASSERT_TRUE(trial.trace.SetChannel("fx", std::vector<double>(7, 0.0)));
    trial.label = t % 3 == 0 ? Label::kPositive : Label::kNegative;
    trials.push_back(std::move(trial));
  }
  ASSERT_TRUE(WriteNpy(dir / "npy", trials, "fz"));
  auto r = RunPython(kCheckWritten, {(dir / "npy").string()}, dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = io_test::Lines(r.out);
  ASSERT_EQ(lines.size(), 3u) << r.out;
  EXPECT_EQ(lines[0], "4 7 4");
  EXPECT_EQ(lines[1], "1 0 0 1");
  const auto hex = io_test::Split(lines[2], ' ');
  ASSERT_EQ(hex.size(), 28u);
  for (size_t t = 0; t < 4; ++t) {
    for (size_t i = 0; i < 7; ++i) {
      const double expected = (*trials[t].trace.Channel("fz"))[i];
      EXPECT_EQ(std::strtod(hex[t * 7 + i].c_str(), nullptr), expected) << t << "," << i;
    }
  }
  // And our own reader reads it back as the same dataset.
  auto back = LoadDataset(dir / "npy");
  ASSERT_TRUE(back) << back.error().ToString();
  ASSERT_EQ(back->trials.size(), 4u);
  EXPECT_EQ(back->trials[3].label, Label::kPositive);
  EXPECT_EQ(back->trials[1].trace.channels[0], trials[1].trace.channels[0]);

  EXPECT_EQ(WriteNpy(dir / "x", trials, "mz").error().message, "trace 't0' has no channel 'mz'");
  trials[2].label.reset();
  EXPECT_EQ(WriteNpy(dir / "x", trials, "fz").error().message, "trace 't2' has no label for y.npy");
  EXPECT_EQ(WriteNpy(dir / "x", {}, "fz").error().message, "WriteNpy: no trials");
}

// The committed fixtures (tests/reference/make_io_fixtures.py --out; CI re-checks them with
// --check against the installed numpy): no Python needed at test time.
std::filesystem::path Fixture(const std::string& name) {
  return std::filesystem::path(FV_SOURCE_DIR) / "tests" / "reference" / "fixtures" / "io" / name;
}

TEST(NpyFixtureTest, CommittedArraysReadAsNumpyWroteThem) {
  for (const char* name : {"f8_v1.npy", "f8_v2.npy"}) {
    auto a = ReadNpy(Fixture(name));
    ASSERT_TRUE(a) << a.error().ToString();
    EXPECT_THAT(a->shape, ::testing::ElementsAre(3u, 4u));
    EXPECT_EQ(a->real, Expected3x4()) << name;
  }
  auto f4 = ReadNpy(Fixture("f4.npy"));
  ASSERT_TRUE(f4) << f4.error().ToString();
  for (size_t i = 0; i < 12; ++i) EXPECT_EQ(f4->real[i], static_cast<float>(Expected3x4()[i]));
  EXPECT_THAT(ReadNpy(Fixture("i8.npy"))->integer, ::testing::ElementsAre(0, 1, -5, int64_t{1} << 40));
  EXPECT_THAT(ReadNpy(Fixture("i4.npy"))->integer, ::testing::ElementsAre(0, 1, -5));
  EXPECT_THAT(ReadNpy(Fixture("u1.npy"))->integer, ::testing::ElementsAre(0, 1, 255));
  EXPECT_THAT(ReadNpy(Fixture("b1.npy"))->integer, ::testing::ElementsAre(1, 0, 1));
  EXPECT_THAT(ReadNpy(Fixture("fortran.npy")).error().message,
              ::testing::EndsWith("fortran.npy: field fortran_order: Fortran-order arrays are not "
                                  "supported (save with np.ascontiguousarray)"));
  EXPECT_THAT(ReadNpy(Fixture("big_endian.npy")).error().message,
              ::testing::HasSubstr("big-endian dtype '>f8' is not supported"));
}

}  // namespace
}  // namespace forceverify::io
