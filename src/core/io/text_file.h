// Private helpers of the io readers and writers: a line/field splitter for numeric CSV
// files (CRLF or LF, trailing newline and trailing blank lines tolerated, nothing else
// skipped), number parsing with file/line/field errors, and atomic file writes.
#pragma once

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "forceverify/io/file.h"
#include "forceverify/status.h"

namespace forceverify::io::internal {

// A CSV file split into rows of fields (views into `text`, which the struct owns).
// Fields are trimmed of spaces and tabs; no quoting (these files are numeric).
struct CsvFile {
  std::string name;                                 // the path as given, for messages
  std::shared_ptr<const std::string> text;          // the bytes read
  std::vector<std::string_view> header;             // line 1
  std::vector<std::vector<std::string_view>> rows;  // lines 2.. (data rows)
  std::vector<size_t> line_numbers;                 // 1-based line of each row

  // "<name>:<line>: " prefix for a data row.
  std::string Where(size_t row) const;
};

// The bytes of a file. NotFound when missing, InvalidArgument for a folder, IOError else.
Result<std::string> ReadWholeFile(const std::filesystem::path& file);

// Reads the whole file. Errors: NotFound / IOError when unreadable; InvalidArgument for an
// empty file, a blank line before the last data row, or a row whose field count differs
// from the header's ("<file>:<line>: expected N fields as in the header, found M").
Result<CsvFile> ReadCsv(const std::filesystem::path& file);

// The first line of a file (without CR/LF), at most max_bytes long; "" when unreadable.
std::string FirstLine(const std::filesystem::path& file, size_t max_bytes = 4096);

// Parses a finite double with std::from_chars. Errors name `where` (a "<file>:<line>: "
// prefix) and the field: "field FZ_Base: not a number: 'abc'", "field FZ_Base: NaN or Inf
// value: 'nan'", "field FZ_Base: empty value", "field FZ_Base: number out of range: '1e999'".
Result<double> ParseFiniteDouble(std::string_view text, std::string_view where,
                                 std::string_view field);

// Sample rate from timestamps: 1 / median step (numpy.median semantics). Checks that the
// timestamps strictly increase and that every step is within `tolerance` (relative) of the
// median step; errors name the file, line and field. times.size() == lines.size() >= 2.
Result<double> SampleRateFromTimestamps(const std::vector<double>& times,
                                        const std::vector<size_t>& lines, std::string_view file,
                                        std::string_view field, double tolerance);

// Atomic writes live in the public forceverify/io/file.h.
using io::WriteFileAtomically;

// ASCII lower-case copy.
std::string Lower(std::string_view text);

}  // namespace forceverify::io::internal
