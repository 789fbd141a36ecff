// Helpers of the io / fera / CLI tests: scratch folders, writing small files, running
// /usr/bin/python3 (numpy, scipy, sklearn) and the forceverify binary.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace forceverify::io_test {

// A fresh empty folder under the test temp dir, unique per call; removed on destruction.
class ScratchDir {
 public:
  ScratchDir() {
    static std::atomic<int> counter{0};
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "fv";
    for (char& c : name) {
      if (c == '/') c = '_';
    }
    path_ = std::filesystem::path(::testing::TempDir()) /
            ("fv_io_" + std::to_string(::getpid()) + "_" + std::to_string(counter++) + "_" + name);
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

inline void WriteFile(const std::filesystem::path& file, const std::string& contents) {
  std::filesystem::create_directories(file.parent_path());
  std::ofstream out(file, std::ios::binary);
  out << contents;
  ASSERT_TRUE(out.good()) << file;
}

inline std::string ReadFile(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Quotes a string for /bin/sh.
inline std::string ShellQuote(const std::string& s) {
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

struct RunResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs a shell command line, capturing stdout and stderr in files of `scratch`.
inline RunResult RunShell(const std::string& command, const ScratchDir& scratch) {
  static std::atomic<int> counter{0};
  const int n = counter++;
  const auto out_file = scratch / ("run" + std::to_string(n) + ".out");
  const auto err_file = scratch / ("run" + std::to_string(n) + ".err");
  const std::string line = command + " >" + ShellQuote(out_file.string()) + " 2>" +
                           ShellQuote(err_file.string());
  const int status = std::system(line.c_str());
  RunResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.out = ReadFile(out_file);
  result.err = ReadFile(err_file);
  return result;
}

// Runs FV_PYTHON on a script (written to the scratch folder) with the given arguments.
inline RunResult RunPython(const std::string& script, const std::vector<std::string>& args,
                           const ScratchDir& scratch) {
  static std::atomic<int> counter{0};
  const auto file = scratch / ("script" + std::to_string(counter++) + ".py");
  WriteFile(file, script);
  std::string command = ShellQuote(FV_PYTHON) + " " + ShellQuote(file.string());
  for (const auto& a : args) command += " " + ShellQuote(a);
  return RunShell(command, scratch);
}

// Runs the forceverify binary with the given arguments.
inline RunResult RunForceverify(const std::vector<std::string>& args, const ScratchDir& scratch) {
  std::string command = ShellQuote(FV_BINARY);
  for (const auto& a : args) command += " " + ShellQuote(a);
  return RunShell(command, scratch);
}

// Splits text into lines (LF, no CR handling needed for our own outputs).
inline std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

inline std::vector<std::string> Split(const std::string& line, char sep = ',') {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, sep)) fields.push_back(field);
  if (!line.empty() && line.back() == sep) fields.push_back("");
  return fields;
}

}  // namespace forceverify::io_test
