#include "core/io/text_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>

#include <fmt/format.h>

namespace forceverify::io::internal {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> SplitFields(std::string_view line) {
  std::vector<std::string_view> fields;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      fields.push_back(Trim(line.substr(start)));
      return fields;
    }
    fields.push_back(Trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

}  // namespace

std::string Lower(std::string_view text) {
  std::string out(text);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return out;
}

std::string CsvFile::Where(size_t row) const {
  return fmt::format("{}:{}: ", name, line_numbers[row]);
}

Result<std::string> ReadWholeFile(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) return NotFound(file.string() + ": no such file");
  if (std::filesystem::is_directory(file, ec)) {
    return InvalidArgument(file.string() + ": is a directory, expected a file");
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) return IOError(file.string() + ": cannot open: " + std::strerror(errno));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return IOError(file.string() + ": read failed");
  return std::move(buffer).str();
}

Result<CsvFile> ReadCsv(const std::filesystem::path& file) {
  auto bytes = ReadWholeFile(file);
  if (!bytes) return std::unexpected(bytes.error());
  CsvFile csv;
  csv.name = file.string();
  csv.text = std::make_shared<const std::string>(std::move(*bytes));
  const std::string_view text(*csv.text);
  if (text.empty()) return InvalidArgument(csv.name + ": empty file (expected a header line)");

  // Split into lines; a final '\n' does not start another line.
  std::vector<std::string_view> lines;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    start = end + 1;
  }
  // Trailing blank lines are tolerated (editors and recorders leave them).
  while (!lines.empty() && Trim(lines.back()).empty()) lines.pop_back();
  if (lines.empty()) return InvalidArgument(csv.name + ": empty file (expected a header line)");

  csv.header = SplitFields(lines[0]);
  for (size_t i = 1; i < lines.size(); ++i) {
    const size_t line_number = i + 1;
    if (Trim(lines[i]).empty()) {
      return InvalidArgument(fmt::format("{}:{}: blank line between data rows", csv.name,
                                         line_number));
    }
    auto fields = SplitFields(lines[i]);
    if (fields.size() != csv.header.size()) {
      return InvalidArgument(fmt::format("{}:{}: expected {} fields as in the header, found {}",
                                         csv.name, line_number, csv.header.size(),
                                         fields.size()));
    }
    csv.rows.push_back(std::move(fields));
    csv.line_numbers.push_back(line_number);
  }
  return csv;
}

std::string FirstLine(const std::filesystem::path& file, size_t max_bytes) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return "";
  std::string line(max_bytes, '\0');
  in.read(line.data(), static_cast<std::streamsize>(max_bytes));
  line.resize(static_cast<size_t>(in.gcount()));
  const size_t end = line.find_first_of("\r\n");
  if (end != std::string::npos) line.resize(end);
  return line;
}

Result<double> ParseFiniteDouble(std::string_view text, std::string_view where,
                                 std::string_view field) {
  if (text.empty()) return InvalidArgument(fmt::format("{}field {}: empty value", where, field));
  double value = 0;
  const char* first = text.data();
  const char* last = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(first, last, value);
  if (ec == std::errc::result_out_of_range) {
    return InvalidArgument(fmt::format("{}field {}: number out of range: '{}'", where, field, text));
  }
  if (ec != std::errc() || ptr != last) {
    return InvalidArgument(fmt::format("{}field {}: not a number: '{}'", where, field, text));
  }
  if (!std::isfinite(value)) {
    return InvalidArgument(fmt::format("{}field {}: NaN or Inf value: '{}'", where, field, text));
  }
  return value;
}

Result<double> SampleRateFromTimestamps(const std::vector<double>& times,
                                        const std::vector<size_t>& lines, std::string_view file,
                                        std::string_view field, double tolerance) {
  if (times.size() < 2) {
    return InvalidArgument(fmt::format(
        "{}: field {}: {} sample(s), need at least 2 to measure the sample rate", file, field,
        times.size()));
  }
  std::vector<double> steps(times.size() - 1);
  for (size_t i = 1; i < times.size(); ++i) {
    if (!(times[i] > times[i - 1])) {
      return InvalidArgument(fmt::format("{}:{}: field {}: timestamps not increasing: {} after {}",
                                         file, lines[i], field, times[i], times[i - 1]));
    }
    steps[i - 1] = times[i] - times[i - 1];
  }
  std::vector<double> sorted = steps;
  const size_t mid = sorted.size() / 2;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(mid), sorted.end());
  double median = sorted[mid];
  if (sorted.size() % 2 == 0) {
    const double lower = *std::max_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(mid));
    median = 0.5 * (lower + median);
  }
  for (size_t i = 0; i < steps.size(); ++i) {
    if (std::abs(steps[i] - median) > tolerance * median) {
      return InvalidArgument(fmt::format(
          "{}:{}: field {}: step {} s differs from the median step {} s by more than {}% "
          "(the sample rate must be constant)",
          file, lines[i + 1], field, steps[i], median, tolerance * 100));
    }
  }
  return 1.0 / median;
}

}  // namespace forceverify::io::internal

namespace forceverify::io {

Status WriteFileAtomically(const std::filesystem::path& file, std::string_view contents) {
  static std::atomic<unsigned> counter{0};
  const std::filesystem::path temp =
      file.string() + fmt::format(".tmp.{}.{}", ::getpid(), counter.fetch_add(1));
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    return IOError(fmt::format("{}: cannot create: {}", temp.string(), std::strerror(errno)));
  }
  size_t written = 0;
  while (written < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + written, contents.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string reason = std::strerror(errno);
      ::close(fd);
      ::unlink(temp.c_str());
      return IOError(fmt::format("{}: write failed: {}", temp.string(), reason));
    }
    written += static_cast<size_t>(n);
  }
  const bool synced = ::fsync(fd) == 0;
  const int sync_errno = errno;
  const bool closed = ::close(fd) == 0;
  if (!synced || !closed) {
    const std::string reason = std::strerror(synced ? errno : sync_errno);
    ::unlink(temp.c_str());
    return IOError(fmt::format("{}: flush failed: {}", temp.string(), reason));
  }
  if (std::rename(temp.c_str(), file.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    ::unlink(temp.c_str());
    return IOError(fmt::format("{}: cannot rename into place: {}", file.string(), reason));
  }
  return {};
}

}  // namespace forceverify::io
