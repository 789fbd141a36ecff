// The NumPy .npy file format (versions 1.0, 2.0 and 3.0), for the numeric arrays numpy
// users exchange: https://numpy.org/doc/stable/reference/generated/numpy.lib.format.html
// Only little-endian, C-order arrays of the dtypes below are read; anything else is refused
// with an error naming the file and the header field. Thread-compatible.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "forceverify/status.h"

namespace forceverify::io {

// One array as read from disk, widened: floating dtypes ('<f8', '<f4') land in `real`,
// integer and boolean dtypes ('<i8', '<i4', '|u1', '|b1') in `integer`; the other vector
// is empty. shape has one entry per dimension (a 0-d array has shape {}).
struct NpyArray {
  std::string descr;           // as in the header, e.g. "<f8"
  std::vector<size_t> shape;
  std::vector<double> real;    // C order
  std::vector<int64_t> integer;  // C order

  size_t size() const;  // product of shape (1 for a 0-d array)
  bool is_real() const { return descr == "<f8" || descr == "<f4"; }
};

// Reads a whole .npy file. InvalidArgument for an unsupported dtype, fortran_order=True,
// a big-endian dtype or a malformed header; Corruption when the data is shorter or longer
// than the shape says; NotFound / IOError when the file cannot be read.
Result<NpyArray> ReadNpy(const std::filesystem::path& file);

// Writes a float64 ('<f8') or int64 ('<i8') array in format version 1.0, header padded so
// the data starts at a multiple of 64 bytes (as numpy does). values.size() must equal the
// product of shape. Written to a temporary file and renamed.
Status WriteNpyArray(const std::filesystem::path& file, const std::vector<size_t>& shape,
                     const std::vector<double>& values);
Status WriteNpyArray(const std::filesystem::path& file, const std::vector<size_t>& shape,
                     const std::vector<int64_t>& values);

}  // namespace forceverify::io
