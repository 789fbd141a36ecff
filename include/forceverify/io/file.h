// Durable file writes shared by every writer (datasets, feature and result CSVs).
#pragma once

#include <filesystem>
#include <string_view>

#include "forceverify/status.h"

namespace forceverify::io {

// Writes `contents` to a temporary file beside `file` ("<file>.tmp.<pid>.<n>"), fsyncs it
// and renames it over `file`, so readers see the old file or the whole new one, never half.
// IOError naming the path and the OS reason on failure (the temporary file is removed).
// Thread-safe (temporary names are unique per process and call).
Status WriteFileAtomically(const std::filesystem::path& file, std::string_view contents);

}  // namespace forceverify::io
