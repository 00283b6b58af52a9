#include "scene/io/npy.h"

#include <bit>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "common/fs.h"
#include "common/status.h"

namespace ibr {
namespace fs = std::filesystem;

static_assert(std::endian::native == std::endian::little,
              "the .npy reader and writer assume a little-endian host");

namespace {

constexpr char kMagic[] = "\x93NUMPY";
constexpr size_t kMagicSize = 6;

// The header is a Python dict literal, e.g.
//   {'descr': '<f8', 'fortran_order': False, 'shape': (20, 17), }
// Keys and string values are quoted, the rest are Python literals; this parses
// just that: key -> value text (quotes removed from strings).
absl::StatusOr<std::map<std::string, std::string>> ParseHeaderDict(absl::string_view text) {
  text = absl::StripAsciiWhitespace(text);
  if (!absl::ConsumePrefix(&text, "{") || !absl::ConsumeSuffix(&text, "}")) {
    return absl::InvalidArgumentError("header is not a dict literal");
  }
  std::map<std::string, std::string> dict;
  size_t i = 0;
  auto skip_space = [&] {
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
  };
  auto quoted = [&]() -> absl::StatusOr<std::string> {
    const char quote = text[i];
    const size_t end = text.find(quote, i + 1);
    if (end == absl::string_view::npos) return absl::InvalidArgumentError("unterminated string");
    std::string value(text.substr(i + 1, end - i - 1));
    i = end + 1;
    return value;
  };
  while (true) {
    skip_space();
    if (i >= text.size()) break;
    if (text[i] != '\'' && text[i] != '"') {
      return absl::InvalidArgumentError(
          absl::StrCat("header: expected a quoted key at '", text.substr(i, 16), "'"));
    }
    IBR_ASSIGN_OR_RETURN(std::string key, quoted());
    skip_space();
    if (i >= text.size() || text[i] != ':') {
      return absl::InvalidArgumentError(absl::StrCat("header: expected ':' after '", key, "'"));
    }
    ++i;
    skip_space();
    std::string value;
    if (i < text.size() && (text[i] == '\'' || text[i] == '"')) {
      IBR_ASSIGN_OR_RETURN(value, quoted());
    } else if (i < text.size() && text[i] == '(') {
      const size_t end = text.find(')', i);
      if (end == absl::string_view::npos) {
        return absl::InvalidArgumentError(
            absl::StrCat("header field '", key, "': unterminated tuple"));
      }
      value = std::string(text.substr(i, end - i + 1));
      i = end + 1;
    } else {
      const size_t end = text.find(',', i);
      value = std::string(absl::StripAsciiWhitespace(text.substr(i, end - i)));
      i = end == absl::string_view::npos ? text.size() : end;
    }
    dict[key] = value;
    skip_space();
    if (i < text.size() && text[i] == ',') ++i;
  }
  return dict;
}

}  // namespace

absl::StatusOr<NpyMatrix> ReadNpyMatrix(const fs::path& path, size_t cols) {
  IBR_ASSIGN_OR_RETURN(std::string data, ReadFile(path));
  auto error = [&](absl::string_view message) {
    return absl::InvalidArgumentError(absl::StrCat(path.string(), ": ", message));
  };
  if (data.size() < kMagicSize + 2 || data.compare(0, kMagicSize, kMagic) != 0) {
    return error("not a .npy file (no \\x93NUMPY magic)");
  }
  const int major = static_cast<unsigned char>(data[6]);
  size_t header_len = 0;
  size_t header_start = 0;
  if (major == 1) {
    if (data.size() < 10) return error("header length: file ends");
    uint16_t len;
    std::memcpy(&len, data.data() + 8, 2);
    header_len = len;
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (data.size() < 12) return error("header length: file ends");
    uint32_t len;
    std::memcpy(&len, data.data() + 8, 4);
    header_len = len;
    header_start = 12;
  } else {
    return error(absl::StrFormat("format version %d.%d is not supported (1.0, 2.0, 3.0 are)", major,
                                 static_cast<unsigned char>(data[7])));
  }
  if (header_len > data.size() - header_start) {
    return error(absl::StrFormat("header length %d is more than the %d bytes left", header_len,
                                 data.size() - header_start));
  }
  absl::StatusOr<std::map<std::string, std::string>> dict =
      ParseHeaderDict(absl::string_view(data).substr(header_start, header_len));
  if (!dict.ok()) return Annotate(dict.status(), path.string());
  for (const char* key : {"descr", "fortran_order", "shape"}) {
    if (!dict->contains(key)) return error(absl::StrCat("header has no '", key, "'"));
  }
  const std::string& descr = dict->at("descr");
  if (descr != "<f8") {
    return error(absl::StrCat("header field 'descr' is '", descr,
                              "', expected '<f8' (float64, little-endian)"));
  }
  const std::string& fortran_order = dict->at("fortran_order");
  if (fortran_order != "False") {
    return error(absl::StrCat("header field 'fortran_order' is ", fortran_order,
                              ", expected False (C order)"));
  }
  const std::string& shape = dict->at("shape");
  std::vector<std::string> dims = absl::StrSplit(
      absl::StripSuffix(absl::StripPrefix(shape, "("), ")"), ',', absl::SkipWhitespace());
  NpyMatrix matrix;
  if (dims.size() != 2 || !absl::SimpleAtoi(dims[0], &matrix.rows) ||
      !absl::SimpleAtoi(dims[1], &matrix.cols) || matrix.cols != cols || matrix.rows == 0) {
    return error(
        absl::StrFormat("header field 'shape' is %s, expected (N, %d) with N >= 1", shape, cols));
  }
  const size_t left = data.size() - header_start - header_len;
  const size_t row_bytes = 8 * cols;
  if (left % row_bytes != 0 || left / row_bytes != matrix.rows) {
    return error(absl::StrFormat(
        "header field 'shape' says %d rows, but the data is %d bytes (%d bytes a row)", matrix.rows,
        left, row_bytes));
  }
  matrix.values.resize(matrix.rows * cols);
  std::memcpy(matrix.values.data(), data.data() + header_start + header_len, left);
  return matrix;
}

absl::Status WriteNpyMatrix(const fs::path& path, const NpyMatrix& matrix) {
  std::string header = absl::StrFormat(
      "{'descr': '<f8', 'fortran_order': False, 'shape': (%d, %d), }", matrix.rows, matrix.cols);
  // Pad with spaces so that the data starts at a multiple of 64, ending in '\n'.
  const size_t unpadded = kMagicSize + 4 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header.push_back('\n');
  std::string out(kMagic, kMagicSize);
  out.push_back('\x01');
  out.push_back('\x00');
  const uint16_t len = static_cast<uint16_t>(header.size());
  out.append(reinterpret_cast<const char*>(&len), 2);
  out += header;
  out.append(reinterpret_cast<const char*>(matrix.values.data()), matrix.values.size() * 8);
  return WriteFileAtomic(path, out);
}

}  // namespace ibr
