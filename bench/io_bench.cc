// Dataset loading: one 1000-row, 13-column per-trial CSV (the fera shape, synthetic values,
// CRLF) and a folder of 30 of them, plus the NPY pair of the same 30 traces.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <fmt/format.h>

#include "forceverify/io/dataset.h"

namespace {

namespace fs = std::filesystem;
using forceverify::Trial;

// Writes 30 synthetic fera-shaped trials once (trial CSV folder and NPY pair).
const fs::path& BenchDir() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / fmt::format("fv_io_bench_{}", ::getpid());
    fs::remove_all(d);
    fs::create_directories(d / "csv");
    std::vector<Trial> trials;
    for (int t = 0; t < 30; ++t) {
      std::string text =
          "Timestamp,FX_Base,FY_Base,FZ_Base,MuX_Base,MuY_Base,MuZ_Base,TCP_X,TCP_Y,TCP_Z,"
          "TCP_RX,TCP_RY,TCP_RZ\r\n";
      double ts = 0;
      for (int i = 0; i < 1000; ++i) {
        text += fmt::format("{:.17g}", ts);
        for (int c = 0; c < 12; ++c) text += fmt::format(",{:.17g}", std::sin(0.01 * i * (c + 1) + t) * 7.3);
        text += "\r\n";
        ts += 0.002;  // accumulated, as the recorder does
      }
      std::FILE* f = std::fopen((d / "csv" / fmt::format("trial{:02}_{}.csv", t, t % 2 ? "True" : "False")).c_str(), "wb");
      std::fwrite(text.data(), 1, text.size(), f);
      std::fclose(f);
    }
    auto ds = forceverify::io::LoadDataset(d / "csv");
    if (!ds) std::abort();
    if (!forceverify::io::WriteNpy(d / "npy", ds->trials, "fz")) std::abort();
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(fs::temp_directory_path() / fmt::format("fv_io_bench_{}", ::getpid()), ec);
    });
    return d;
  }();
  return dir;
}

void BM_ReadTrialCsv(benchmark::State& state) {
  const fs::path file = BenchDir() / "csv" / "trial00_False.csv";
  for (auto _ : state) {
    auto trace = forceverify::io::ReadTrialCsv(file);
    benchmark::DoNotOptimize(trace);
  }
  state.SetItemsProcessed(state.iterations() * 1000 * 13);  // values parsed
}
BENCHMARK(BM_ReadTrialCsv)->Unit(benchmark::kMicrosecond);

void BM_LoadTrialCsvFolder30(benchmark::State& state) {
  for (auto _ : state) {
    auto ds = forceverify::io::LoadDataset(BenchDir() / "csv");
    benchmark::DoNotOptimize(ds);
  }
}
BENCHMARK(BM_LoadTrialCsvFolder30)->Unit(benchmark::kMillisecond);

void BM_LoadNpy30(benchmark::State& state) {
  for (auto _ : state) {
    auto ds = forceverify::io::LoadDataset(BenchDir() / "npy");
    benchmark::DoNotOptimize(ds);
  }
}
BENCHMARK(BM_LoadNpy30)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
