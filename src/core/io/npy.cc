#include "forceverify/io/npy.h"

#include <bit>
#include <charconv>
#include <cstring>
#include <string_view>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "core/io/text_file.h"

namespace forceverify::io {
namespace {

static_assert(std::endian::native == std::endian::little,
              "the .npy reader assumes a little-endian host");

constexpr std::string_view kMagic = "\x93NUMPY";

// A cursor over the header's Python dict literal, e.g.
// {'descr': '<f8', 'fortran_order': False, 'shape': (30, 1000), }
class HeaderParser {
 public:
  HeaderParser(std::string_view text, std::string file) : text_(text), file_(std::move(file)) {}

  Status Parse(std::string* descr, bool* fortran_order, std::vector<size_t>* shape) {
    bool have_descr = false, have_fortran = false, have_shape = false;
    if (!Consume('{')) return Fail("header does not start with '{'");
    while (true) {
      SkipSpace();
      if (Consume('}')) break;
      auto key = QuotedString();
      if (!key) return std::unexpected(key.error());
      if (!Consume(':')) return Fail("expected ':' after key '" + *key + "'");
      if (*key == "descr") {
        SkipSpace();
        if (Peek() != '\'' && Peek() != '"') {
          return Fail("field descr: structured dtypes are not supported");
        }
        auto value = QuotedString();
        if (!value) return std::unexpected(value.error());
        *descr = *value;
        have_descr = true;
      } else if (*key == "fortran_order") {
        SkipSpace();
        if (text_.substr(pos_, 4) == "True") {
          *fortran_order = true;
          pos_ += 4;
        } else if (text_.substr(pos_, 5) == "False") {
          *fortran_order = false;
          pos_ += 5;
        } else {
          return Fail("field fortran_order: expected True or False");
        }
        have_fortran = true;
      } else if (*key == "shape") {
        auto value = Tuple();
        if (!value) return std::unexpected(value.error());
        *shape = *value;
        have_shape = true;
      } else {
        return Fail("unexpected key '" + *key + "'");
      }
      SkipSpace();
      if (Consume(',')) continue;
      if (Consume('}')) break;
      return Fail("expected ',' or '}' after field '" + *key + "'");
    }
    if (!have_descr) return Fail("missing field descr");
    if (!have_fortran) return Fail("missing field fortran_order");
    if (!have_shape) return Fail("missing field shape");
    return {};
  }

 private:
  std::unexpected<Error> Fail(const std::string& what) const {
    return InvalidArgument(fmt::format("{}: malformed .npy header: {}", file_, what));
  }
  void SkipSpace() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\t')) ++pos_;
  }
  char Peek() const { return pos_ < text_.size() ? text_[pos_] : '\0'; }
  bool Consume(char c) {
    SkipSpace();
    if (Peek() != c) return false;
    ++pos_;
    return true;
  }
  Result<std::string> QuotedString() {
    SkipSpace();
    const char quote = Peek();
    if (quote != '\'' && quote != '"') return Fail("expected a quoted string");
    const size_t end = text_.find(quote, pos_ + 1);
    if (end == std::string_view::npos) return Fail("unterminated string");
    std::string value(text_.substr(pos_ + 1, end - pos_ - 1));
    pos_ = end + 1;
    return value;
  }
  Result<std::vector<size_t>> Tuple() {
    if (!Consume('(')) return Fail("field shape: expected a tuple");
    std::vector<size_t> dims;
    while (true) {
      SkipSpace();
      if (Consume(')')) return dims;
      size_t value = 0;
      const char* first = text_.data() + pos_;
      const char* last = text_.data() + text_.size();
      const auto [ptr, ec] = std::from_chars(first, last, value);
      if (ec != std::errc() || ptr == first) return Fail("field shape: expected an integer");
      pos_ += static_cast<size_t>(ptr - first);
      dims.push_back(value);
      SkipSpace();
      if (Consume(',')) continue;
      if (Consume(')')) return dims;
      return Fail("field shape: expected ',' or ')'");
    }
  }

  std::string_view text_;
  std::string file_;
  size_t pos_ = 0;
};

size_t ItemSize(std::string_view descr) {
  if (descr == "<f8" || descr == "<i8") return 8;
  if (descr == "<f4" || descr == "<i4") return 4;
  if (descr == "|u1" || descr == "|b1") return 1;
  return 0;
}

std::string ShapeText(const std::vector<size_t>& shape) {
  if (shape.size() == 1) return fmt::format("({},)", shape[0]);
  return fmt::format("({})", fmt::join(shape, ", "));
}

template <typename T>
Status WriteArray(const std::filesystem::path& file, const std::vector<size_t>& shape,
                  const std::vector<T>& values, std::string_view descr) {
  size_t count = 1;
  for (size_t d : shape) count *= d;
  if (count != values.size()) {
    return InvalidArgument(fmt::format("{}: shape {} holds {} values, got {}", file.string(),
                                       ShapeText(shape), count, values.size()));
  }
  std::string header = fmt::format("{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}",
                                   descr, ShapeText(shape));
  // magic(6) + version(2) + length(2) + header + '\n' is a multiple of 64.
  const size_t unpadded = kMagic.size() + 2 + 2 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header.push_back('\n');
  std::string bytes(kMagic);
  bytes.push_back('\x01');
  bytes.push_back('\x00');
  const auto length = static_cast<uint16_t>(header.size());
  bytes.push_back(static_cast<char>(length & 0xff));
  bytes.push_back(static_cast<char>(length >> 8));
  bytes += header;
  const size_t data_start = bytes.size();
  bytes.resize(data_start + values.size() * sizeof(T));
  if (!values.empty()) std::memcpy(bytes.data() + data_start, values.data(), values.size() * sizeof(T));
  return internal::WriteFileAtomically(file, bytes);
}

}  // namespace

size_t NpyArray::size() const {
  size_t count = 1;
  for (size_t d : shape) count *= d;
  return count;
}

Result<NpyArray> ReadNpy(const std::filesystem::path& file) {
  auto bytes_or = internal::ReadWholeFile(file);
  if (!bytes_or) return std::unexpected(bytes_or.error());
  const std::string& bytes = *bytes_or;
  const std::string name = file.string();
  if (bytes.size() < 10 || std::string_view(bytes).substr(0, 6) != kMagic) {
    return InvalidArgument(name + ": not a .npy file (no \\x93NUMPY magic)");
  }
  const int major = static_cast<unsigned char>(bytes[6]);
  size_t header_len = 0, header_start = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) return Corruption(name + ": truncated .npy header");
    for (int i = 3; i >= 0; --i) header_len = (header_len << 8) | static_cast<unsigned char>(bytes[8 + i]);
    header_start = 12;
  } else {
    return InvalidArgument(fmt::format("{}: unsupported .npy format version {}.{}", name, major,
                                       static_cast<unsigned char>(bytes[7])));
  }
  if (bytes.size() < header_start + header_len) return Corruption(name + ": truncated .npy header");
  NpyArray array;
  bool fortran_order = false;
  HeaderParser parser(std::string_view(bytes).substr(header_start, header_len), name);
  if (auto s = parser.Parse(&array.descr, &fortran_order, &array.shape); !s) {
    return std::unexpected(s.error());
  }
  if (!array.descr.empty() && array.descr[0] == '>') {
    return InvalidArgument(fmt::format(
        "{}: field descr: big-endian dtype '{}' is not supported (save little-endian, e.g. "
        "a.astype('<{}'))", name, array.descr, array.descr.substr(1)));
  }
  const size_t item_size = ItemSize(array.descr);
  if (item_size == 0) {
    return InvalidArgument(fmt::format(
        "{}: field descr: unsupported dtype '{}' (expected '<f8', '<f4', '<i8', '<i4', '|u1' or "
        "'|b1')", name, array.descr));
  }
  if (fortran_order) {
    return InvalidArgument(name + ": field fortran_order: Fortran-order arrays are not supported "
                                  "(save with np.ascontiguousarray)");
  }
  const size_t count = array.size();
  const size_t data_start = header_start + header_len;
  const size_t data_bytes = bytes.size() - data_start;
  if (data_bytes != count * item_size) {
    return Corruption(fmt::format("{}: data is {} bytes, shape {} of '{}' needs {}", name,
                                  data_bytes, ShapeText(array.shape), array.descr,
                                  count * item_size));
  }
  const char* data = bytes.data() + data_start;
  if (array.descr == "<f8") {
    array.real.resize(count);
    std::memcpy(array.real.data(), data, count * 8);
  } else if (array.descr == "<f4") {
    array.real.resize(count);
    for (size_t i = 0; i < count; ++i) {
      float v;
      std::memcpy(&v, data + 4 * i, 4);
      array.real[i] = v;
    }
  } else if (array.descr == "<i8") {
    array.integer.resize(count);
    std::memcpy(array.integer.data(), data, count * 8);
  } else if (array.descr == "<i4") {
    array.integer.resize(count);
    for (size_t i = 0; i < count; ++i) {
      int32_t v;
      std::memcpy(&v, data + 4 * i, 4);
      array.integer[i] = v;
    }
  } else {  // |u1, |b1
    array.integer.resize(count);
    for (size_t i = 0; i < count; ++i) array.integer[i] = static_cast<unsigned char>(data[i]);
  }
  return array;
}

Status WriteNpyArray(const std::filesystem::path& file, const std::vector<size_t>& shape,
                     const std::vector<double>& values) {
  return WriteArray(file, shape, values, "<f8");
}

Status WriteNpyArray(const std::filesystem::path& file, const std::vector<size_t>& shape,
                     const std::vector<int64_t>& values) {
  return WriteArray(file, shape, values, "<i8");
}

}  // namespace forceverify::io
