// MAT files through libmatio: LabChart's "Export MATLAB" layout, and plain
// files whose vectors are the channels.
//
// LabChart layout (one file, C channels x B blocks):
//   data              1 x M, every channel and block one after another
//   datastart/dataend C x B, 1-based indices into data; -1 (or start > end)
//                     where a channel has no data in a block
//   samplerate        C x B [Hz];  titles: C char rows, space-padded
//   unittext          char rows;   unittextmap C x B, 1-based row, -1 none
//   rangemin/max      C x B in the channel's unit
//   blocktimes        1 x B MATLAB datenums (days from year 0)
//   firstsampleoffset C x B;  tickrate 1 x B [ticks/s]
//   com               K x 5: channel (-1 all), block, position [ticks],
//                     type, 1-based row of comtext
#include <matio.h>
#include <zlib.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <new>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "readers.hpp"
#include "runtime_library.hpp"
#include "text_fields.hpp"

namespace bcg::acquisition::detail {
namespace {

namespace fs = std::filesystem;

// ---- libmatio plumbing -------------------------------------------------------

// libmatio (and HDF5 beneath it) reports problems through a log function;
// without one it stays silent, but HDF5 prints its error stack. Keep the last
// message to quote in our own error instead.
thread_local std::string last_matio_message;

void keep_matio_message(int level, char* message) {
  if (!(level & (MATIO_LOG_LEVEL_ERROR | MATIO_LOG_LEVEL_CRITICAL | MATIO_LOG_LEVEL_WARNING)))
    return;
  if (!message) return;
  std::string text(message);
  if (const auto eol = text.find('\n'); eol != std::string::npos) text.resize(eol);
  if (last_matio_message.empty()) last_matio_message = text;  // the first is the root cause
}

// libmatio brings HDF5 and, through HDF5's network driver, libcurl and some
// thirty libraries more: linked, they cost every bcg command about 25 ms and
// 590 page faults at start-up. It is opened (by its soname) on the first read
// of a MAT file instead.
struct Matio {
  decltype(&Mat_Open) open = nullptr;
  decltype(&Mat_Close) close = nullptr;
  decltype(&Mat_VarReadNextInfo) read_next_info = nullptr;
  decltype(&Mat_VarRead) read = nullptr;
  decltype(&Mat_VarFree) free = nullptr;
  decltype(&Mat_LogInitFunc) log_init = nullptr;
  std::string failure;  ///< why it could not be opened, empty when it was
};

const Matio& matio() {
  static const Matio library = [] {
    Matio m;
    RuntimeLibrary so(BCG_MATIO_LIBRARY);
    so.find(m.open, "Mat_Open");
    so.find(m.close, "Mat_Close");
    so.find(m.read_next_info, "Mat_VarReadNextInfo");
    so.find(m.read, "Mat_VarRead");
    so.find(m.free, "Mat_VarFree");
    so.find(m.log_init, "Mat_LogInitFunc");
    m.failure = so.failure();
    if (m.failure.empty()) m.log_init("bcg", keep_matio_message);
    return m;
  }();
  return library;
}

// The library for reading `path`, or a refusal saying what is missing.
const Matio& matio_for(const fs::path& path) {
  const Matio& m = matio();
  if (!m.failure.empty())
    fail_data(path.string(), "a MAT file, but libmatio could not be loaded (" + m.failure + ")",
              "libmatio installed (Debian package libmatio11) to read MAT files");
  return m;
}

std::string matio_says() {
  return last_matio_message.empty() ? std::string() : " (libmatio: " + last_matio_message + ")";
}

// Only made once matio() has loaded the library.
struct CloseMat {
  void operator()(mat_t* mat) const { matio().close(mat); }
};
struct FreeVar {
  void operator()(matvar_t* var) const { matio().free(var); }
};
using MatFile = std::unique_ptr<mat_t, CloseMat>;
using MatVar = std::unique_ptr<matvar_t, FreeVar>;

// ---- describing variables ----------------------------------------------------

const char* class_name(const matvar_t& var) {
  if (var.isLogical) return "logical";
  switch (var.class_type) {
    case MAT_C_EMPTY: return "empty";
    case MAT_C_CELL: return "cell";
    case MAT_C_STRUCT: return "struct";
    case MAT_C_OBJECT: return "object";
    case MAT_C_CHAR: return "char";
    case MAT_C_SPARSE: return "sparse";
    case MAT_C_DOUBLE: return "double";
    case MAT_C_SINGLE: return "single";
    case MAT_C_INT8: return "int8";
    case MAT_C_UINT8: return "uint8";
    case MAT_C_INT16: return "int16";
    case MAT_C_UINT16: return "uint16";
    case MAT_C_INT32: return "int32";
    case MAT_C_UINT32: return "uint32";
    case MAT_C_INT64: return "int64";
    case MAT_C_UINT64: return "uint64";
    case MAT_C_FUNCTION: return "function";
    case MAT_C_OPAQUE: return "opaque";
  }
  return "unknown";
}

std::vector<std::size_t> dims_of(const matvar_t& var) {
  std::vector<std::size_t> dims;
  if (var.dims && var.rank > 0) dims.assign(var.dims, var.dims + var.rank);
  return dims;
}

std::string dims_text(const matvar_t& var) {
  std::string text;
  for (auto d : dims_of(var)) {
    if (!text.empty()) text += 'x';
    text += std::to_string(d);
  }
  return text.empty() ? "0x0" : text;
}

std::string describe(const matvar_t& var) {
  std::string text = var.isComplex ? "complex " : "";
  return text + class_name(var) + " " + dims_text(var);
}

// Element count, or nullopt when the product overflows.
std::optional<std::size_t> element_count(const matvar_t& var) {
  std::size_t n = 1;
  for (auto d : dims_of(var)) {
    if (d != 0 && n > std::numeric_limits<std::size_t>::max() / d) return std::nullopt;
    n *= d;
  }
  return dims_of(var).empty() ? 0 : n;
}

bool is_numeric_class(matio_classes c) { return c >= MAT_C_DOUBLE && c <= MAT_C_UINT64; }

bool is_real_numeric(const matvar_t& var) {
  return is_numeric_class(var.class_type) && !var.isComplex && !var.isLogical;
}

// Length of a vector (every dimension but one is 1), else nullopt.
std::optional<std::size_t> vector_length(const matvar_t& var) {
  std::size_t not_one = 0, length = 1;
  for (auto d : dims_of(var))
    if (d != 1) {
      ++not_one;
      length = d;
    }
  if (dims_of(var).empty() || not_one > 1) return std::nullopt;
  return length;
}

std::string var_where(const fs::path& path, const std::string& name) {
  return path.string() + ": variable '" + name + "'";
}

std::string format_number(double v) {
  char text[40];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

// ---- where the variables lie in a v5 file ------------------------------------

// The v5 layout (MathWorks, "MAT-File Format"): a 128-byte header, then one
// tagged element per variable: uint32 type (14 miMATRIX, 15 miCOMPRESSED),
// uint32 byte count. Walking the tags tells a truncated file from a damaged
// one before libmatio reads anything, and gives each variable its byte budget.
struct Element {
  std::uint64_t offset = 0;
  std::uint64_t bytes = 0;
  bool compressed = false;
};

std::uint32_t load_u32(const unsigned char* p, bool swap) {
  std::uint32_t v = swap ? (std::uint32_t(p[0]) << 24 | std::uint32_t(p[1]) << 16 |
                            std::uint32_t(p[2]) << 8 | std::uint32_t(p[3]))
                         : (std::uint32_t(p[3]) << 24 | std::uint32_t(p[2]) << 16 |
                            std::uint32_t(p[1]) << 8 | std::uint32_t(p[0]));
  return v;
}

enum class MatVersion { v4, v5, v73, unknown };

struct Layout {
  MatVersion version = MatVersion::unknown;
  std::uint64_t file_bytes = 0;
  std::vector<Element> elements;  // v5 only
};

// The v4 layout has no file header: each matrix is five int32 (type MOPT,
// rows, columns, imaginary flag, name length) in the writer's byte order,
// the name, then rows x columns values (twice when complex). libmatio sizes
// its allocations from these fields, so each matrix must fit in the file
// before libmatio reads it (a 23-byte file once claimed a 1 GB name).
void check_v4_layout(std::ifstream& in, const fs::path& path, std::uint64_t file_bytes) {
  const auto decode = [](std::uint32_t type) -> std::optional<std::uint64_t> {
    // M (0-4) O (0) P (0 double ... 5 uint8) T (0 full, 1 text, 2 sparse)
    if (type >= 5000 || type / 100 % 10 != 0 || type / 10 % 10 > 5 || type % 10 > 2) return std::nullopt;
    static constexpr std::uint64_t value_bytes[] = {8, 4, 4, 2, 2, 1};
    return value_bytes[type / 10 % 10];
  };
  std::uint64_t offset = 0;
  for (std::size_t matrix = 1; offset < file_bytes; ++matrix) {
    const std::string at = path.string() + " at byte offset " + std::to_string(offset);
    const std::string which = "matrix #" + std::to_string(matrix);
    if (file_bytes - offset < 20)
      fail_data(at, "the end of the file inside the 20-byte header of " + which,
                "a complete MAT v4 file (is it cut short?)");
    std::array<unsigned char, 20> header{};
    in.clear();
    in.seekg(std::streamoff(offset));
    in.read(reinterpret_cast<char*>(header.data()), header.size());
    if (in.gcount() != std::streamsize(header.size()))
      fail_data(at, "a header of " + which + " that cannot be read", "a readable MAT file");
    bool swap = false;
    auto value_bytes = decode(load_u32(header.data(), false));
    if (!value_bytes) {
      swap = true;
      value_bytes = decode(load_u32(header.data(), true));
    }
    if (!value_bytes && matrix == 1)
      fail_data(at, "a file that is not a MAT file (neither a v5/v7.3 header nor a v4 matrix type)",
                "a MAT file (v4, v5, v7 or v7.3) as MATLAB, scipy or LabChart write it");
    if (!value_bytes)
      fail_data(at, which + " without a valid v4 matrix type (MOPT)", "a well-formed MAT v4 file: this one is damaged");
    const std::uint64_t rows = load_u32(header.data() + 4, swap), columns = load_u32(header.data() + 8, swap);
    const bool complex = load_u32(header.data() + 12, swap) != 0;
    const std::uint64_t name_bytes = load_u32(header.data() + 16, swap);
    const std::uint64_t left = file_bytes - offset - 20;
    // rows x columns x 16 can pass 2^64: compare by division.
    const std::uint64_t per_row = columns * *value_bytes * (complex ? 2 : 1);
    const bool data_fits = rows == 0 || per_row == 0 || (rows <= left / per_row && name_bytes <= left - rows * per_row);
    if (name_bytes > left || !data_fits)
      fail_data(at, which + " declaring a " + std::to_string(name_bytes) + "-byte name and " + std::to_string(rows) + "x" +
                        std::to_string(columns) + (complex ? " complex" : "") + " values where the file has " +
                        std::to_string(left) + " bytes left",
                "a size the file can hold: the matrix header is damaged, or the file is cut short");
    offset += 20 + name_bytes + rows * per_row;
  }
}

// deflate cannot expand more than about 1032:1 (zlib technical details).
constexpr std::uint64_t max_inflation = 1032;

// The first bytes of a v5 variable's content: read as they are, or inflated
// (a compressed variable holds one whole miMATRIX element, tag included).
std::string element_head(std::ifstream& in, const Element& e, std::size_t wanted) {
  std::string stored(std::size_t(std::min<std::uint64_t>(e.bytes, e.compressed ? 64 * 1024 : wanted)), '\0');
  in.clear();
  in.seekg(std::streamoff(e.offset + 8));
  in.read(stored.data(), std::streamsize(stored.size()));
  stored.resize(std::size_t(in.gcount()));
  if (!e.compressed) return stored;
  std::string head(wanted, '\0');
  z_stream z{};
  if (inflateInit(&z) != Z_OK) return {};
  z.next_in = reinterpret_cast<Bytef*>(stored.data());
  z.avail_in = uInt(stored.size());
  z.next_out = reinterpret_cast<Bytef*>(head.data());
  z.avail_out = uInt(head.size());
  inflate(&z, Z_SYNC_FLUSH);  // as much as there is: a damaged stream gives less
  head.resize(head.size() - z.avail_out);
  inflateEnd(&z);
  return head;
}

// libmatio allocates a variable's name from the length its header gives,
// before anything else can be checked (a 328-byte file once asked for a
// 3.7 GB name). The sub-elements of a miMATRIX (array flags, dimensions,
// name; each a tag of type and byte count, or a "small" tag of both in one
// word) must fit in the variable's own bytes.
void check_matrix_header(const std::string& head, std::uint64_t matrix_bytes, bool swap, const fs::path& path,
                         const Element& e, std::size_t number) {
  std::uint64_t pos = 0;
  // Char, sparse and numeric arrays go on with their data (real, imaginary;
  // sparse: row and column indices first); cells, structs and objects with
  // variables of their own, checked when libmatio reads them.
  const char* const parts[] = {"array flags", "dimensions", "name", "data", "data", "data", "data"};
  std::size_t checked = 3;
  for (std::size_t k = 0; k < checked; ++k) {
    const char* part = parts[k];
    if (pos + 8 > head.size() || pos >= matrix_bytes) return;  // libmatio will find the end itself
    const auto* tag = reinterpret_cast<const unsigned char*>(head.data() + pos);
    const std::uint32_t first = load_u32(tag, swap);
    std::uint64_t bytes = 0, used = 0, room = 0;
    if (first >> 16) {
      bytes = first >> 16;  // small element: up to 4 bytes of data in the tag's second word
      used = 8;
      room = pos + 8 <= matrix_bytes ? 4 : 0;
    } else {
      bytes = load_u32(tag + 4, swap);
      used = 8 + (bytes + 7) / 8 * 8;
      room = matrix_bytes - std::min(matrix_bytes, pos + 8);
    }
    if (bytes > room)
      fail_data(path.string() + " at byte offset " + std::to_string(e.offset),
                "variable #" + std::to_string(number) + " whose " + part + " claim " + std::to_string(bytes) +
                    " bytes of a variable of " + std::to_string(matrix_bytes) + (e.compressed ? " (inflated)" : ""),
                "a size the variable can hold: the file is damaged");
    if (k == 0 && pos + 12 <= head.size()) {
      const std::uint32_t array_class = load_u32(tag + 8, swap) & 0xFF;  // mxCHAR_CLASS 4 ... mxUINT64_CLASS 15
      if (array_class >= 4 && array_class <= 15) checked = std::size(parts);
    }
    pos += used;
  }
}

void check_v5_headers(std::ifstream& in, const Layout& layout, bool swap, const fs::path& path) {
  for (std::size_t i = 0; i < layout.elements.size(); ++i) {
    const Element& e = layout.elements[i];
    const std::string head = element_head(in, e, 4096);
    if (!e.compressed) {
      check_matrix_header(head, e.bytes, swap, path, e, i + 1);
      continue;
    }
    if (head.size() < 8) continue;  // not inflatable: libmatio says why
    const auto* tag = reinterpret_cast<const unsigned char*>(head.data());
    if (load_u32(tag, swap) != 14) continue;
    const std::uint64_t matrix_bytes = std::min<std::uint64_t>(load_u32(tag + 4, swap), e.bytes * max_inflation);
    check_matrix_header(head.substr(8), matrix_bytes, swap, path, e, i + 1);
  }
}

Layout inspect_layout(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail_data(path.string(), "a file that cannot be opened for reading", "a readable MAT file");
  std::error_code ec;
  Layout layout;
  layout.file_bytes = std::filesystem::file_size(path, ec);
  if (ec) fail_data(path.string(), "a file whose size cannot be read", "a readable MAT file");
  if (layout.file_bytes == 0) fail_data(path.string(), "an empty file", "a MAT file");

  std::array<unsigned char, 128> header{};
  in.read(reinterpret_cast<char*>(header.data()), header.size());
  const auto got = std::size_t(in.gcount());
  const bool says_matlab = got >= 6 && std::memcmp(header.data(), "MATLAB", 6) == 0;
  if (std::memcmp(header.data(), "\x89HDF", 4) == 0)
    fail_data(path.string(), "an HDF5 file without MATLAB's 128-byte v7.3 header",
              "a MAT file (v4, v5, v7 or v7.3 as MATLAB writes it)");
  if (got < header.size()) {
    if (says_matlab)
      fail_data(path.string() + " at byte offset " + std::to_string(got),
                "the end of the file inside its 128-byte header", "a complete MAT file (is it cut short?)");
    layout.version = MatVersion::v4;  // v4 has no file header
    check_v4_layout(in, path, layout.file_bytes);
    return layout;
  }
  // Bytes 126-127 read "IM" in the writer's byte order; 124-125 the version.
  bool swap = false;
  if (header[126] == 'I' && header[127] == 'M') swap = false;
  else if (header[126] == 'M' && header[127] == 'I') swap = true;
  else {
    layout.version = MatVersion::v4;
    check_v4_layout(in, path, layout.file_bytes);
    return layout;
  }
  const unsigned version = swap ? (unsigned(header[124]) << 8 | header[125])
                                : (unsigned(header[125]) << 8 | header[124]);
  if (version == 0x0200) {
    layout.version = MatVersion::v73;
    return layout;
  }
  if (version != 0x0100) {
    layout.version = MatVersion::v4;
    check_v4_layout(in, path, layout.file_bytes);
    return layout;
  }
  layout.version = MatVersion::v5;
  std::uint64_t offset = 128;
  while (offset < layout.file_bytes) {
    const std::uint64_t left = layout.file_bytes - offset;
    std::array<unsigned char, 8> tag{};
    in.seekg(std::streamoff(offset));
    in.read(reinterpret_cast<char*>(tag.data()), std::streamsize(std::min<std::uint64_t>(8, left)));
    if (left < 8) {
      if (std::any_of(tag.begin(), tag.begin() + std::ptrdiff_t(left), [](unsigned char c) { return c != 0; }))
        fail_data(path.string() + " at byte offset " + std::to_string(offset),
                  "the end of the file inside the tag of variable #" + std::to_string(layout.elements.size() + 1),
                  "a complete MAT file (is it cut short?)");
      break;
    }
    const std::uint32_t type = load_u32(tag.data(), swap);
    const std::uint64_t bytes = load_u32(tag.data() + 4, swap);
    if (type == 0 && bytes == 0) break;  // zero padding at the end
    if (type != 14 && type != 15)
      fail_data(path.string() + " at byte offset " + std::to_string(offset),
                "a data element of type " + std::to_string(type) + " where variable #" +
                    std::to_string(layout.elements.size() + 1) + " should start",
                "a variable (type 14, miMATRIX, or 15, miCOMPRESSED): the file is damaged");
    if (bytes > left - 8)
      fail_data(path.string() + " at byte offset " + std::to_string(offset),
                "variable #" + std::to_string(layout.elements.size() + 1) + " declaring " +
                    std::to_string(bytes) + " bytes where the file has " + std::to_string(left - 8) +
                    " left (it ends at " + std::to_string(layout.file_bytes) + " bytes)",
                "a complete MAT file (is it cut short?)");
    layout.elements.push_back({offset, bytes, type == 15});
    offset += 8 + bytes;
    if (type == 14) offset = (offset + 7) / 8 * 8;
  }
  check_v5_headers(in, layout, swap, path);
  return layout;
}

// Refuses a variable (or a cell inside it) claiming more elements than its
// bytes in the file could hold: libmatio would allocate them first.
void check_declared_size(const matvar_t& var, std::uint64_t budget_bytes, bool compressed,
                         const fs::path& path, const std::string& name) {
  const auto count = element_count(var);
  const std::uint64_t limit = compressed ? budget_bytes * max_inflation + 64 : budget_bytes;
  if (!count || *count > limit) {
    fail_data(var_where(path, name),
              describe(var) + " (" + (count ? std::to_string(*count) : std::string("too many")) +
                  " elements) stored in " + std::to_string(budget_bytes) + (compressed ? " compressed" : "") +
                  " bytes",
              "a size the file can hold: the variable's header is damaged");
  }
  if (var.class_type == MAT_C_CELL && var.data) {
    auto** cells = static_cast<matvar_t**>(var.data);
    for (std::size_t i = 0; i < *count; ++i)
      if (cells[i]) check_declared_size(*cells[i], budget_bytes, compressed, path, name + "{" + std::to_string(i + 1) + "}");
  }
}

// ---- reading values ------------------------------------------------------------

template <typename T>
void append_as_double(const void* data, std::size_t n, std::vector<double>& out) {
  const T* p = static_cast<const T*>(data);
  out.assign(p, p + n);
}

// A real numeric variable's values in column-major order, as doubles.
std::vector<double> numeric_values(const matvar_t& var, const fs::path& path, const std::string& name) {
  const auto count = element_count(var).value_or(0);
  std::vector<double> values;
  if (count == 0) return values;
  if (var.isComplex) fail_data(var_where(path, name), describe(var), "real numbers");
  if (!var.data || var.data_size <= 0 || var.nbytes < count * std::size_t(var.data_size))
    fail_data(var_where(path, name), "a " + describe(var) + " whose data cannot be read" + matio_says(),
              "a complete variable: the file is damaged");
  switch (var.data_type) {
    case MAT_T_DOUBLE: append_as_double<double>(var.data, count, values); break;
    case MAT_T_SINGLE: append_as_double<float>(var.data, count, values); break;
    case MAT_T_INT8: append_as_double<std::int8_t>(var.data, count, values); break;
    case MAT_T_UINT8: append_as_double<std::uint8_t>(var.data, count, values); break;
    case MAT_T_INT16: append_as_double<std::int16_t>(var.data, count, values); break;
    case MAT_T_UINT16: append_as_double<std::uint16_t>(var.data, count, values); break;
    case MAT_T_INT32: append_as_double<std::int32_t>(var.data, count, values); break;
    case MAT_T_UINT32: append_as_double<std::uint32_t>(var.data, count, values); break;
    case MAT_T_INT64: append_as_double<std::int64_t>(var.data, count, values); break;
    case MAT_T_UINT64: append_as_double<std::uint64_t>(var.data, count, values); break;
    default:
      fail_data(var_where(path, name), describe(var) + " stored as libmatio type " + std::to_string(var.data_type),
                "numbers");
  }
  return values;
}

void append_utf8(std::uint32_t cp, std::string& out) {
  if (cp < 0x80) {
    out += char(cp);
  } else if (cp < 0x800) {
    out += char(0xC0 | (cp >> 6));
    out += char(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    out += char(0xE0 | (cp >> 12));
    out += char(0x80 | ((cp >> 6) & 0x3F));
    out += char(0x80 | (cp & 0x3F));
  } else if (cp < 0x110000) {
    out += char(0xF0 | (cp >> 18));
    out += char(0x80 | ((cp >> 12) & 0x3F));
    out += char(0x80 | ((cp >> 6) & 0x3F));
    out += char(0x80 | (cp & 0x3F));
  } else {
    out += "\xEF\xBF\xBD";  // U+FFFD
  }
}

std::string trim(std::string s) {
  auto blank = [](char c) { return c == ' ' || c == '\0' || c == '\t' || c == '\r' || c == '\n'; };
  while (!s.empty() && blank(s.back())) s.pop_back();
  std::size_t start = 0;
  while (start < s.size() && blank(s[start])) ++start;
  return s.substr(start);
}

// A char matrix's rows as UTF-8, trimmed (LabChart pads them with spaces).
std::vector<std::string> char_rows(const matvar_t& var, const fs::path& path, const std::string& name) {
  if (var.class_type != MAT_C_CHAR) fail_data(var_where(path, name), describe(var), "a char matrix");
  const auto dims = dims_of(var);
  const std::size_t count = element_count(var).value_or(0);
  if (count == 0) return {};
  const std::size_t rows = dims[0], cols = count / rows;
  if (!var.data) fail_data(var_where(path, name), "text that cannot be read" + matio_says(), "a char matrix");
  const auto* bytes = static_cast<const unsigned char*>(var.data);
  std::vector<std::string> out(rows);
  switch (var.data_type) {
    case MAT_T_UTF8:
    case MAT_T_UINT8:
    case MAT_T_INT8:
      if (rows == 1 && var.nbytes >= count) {
        // UTF-8 may hold more bytes than characters: take them all.
        out[0].assign(reinterpret_cast<const char*>(bytes), var.nbytes);
        out[0] = out[0].c_str();
      } else {
        if (var.nbytes < count) fail_data(var_where(path, name), "truncated text", "a complete char matrix");
        for (std::size_t r = 0; r < rows; ++r)
          for (std::size_t c = 0; c < cols; ++c) out[r] += char(bytes[r + c * rows]);
      }
      break;
    case MAT_T_UTF16:
    case MAT_T_UINT16:
    case MAT_T_INT16: {
      if (var.nbytes < 2 * count) fail_data(var_where(path, name), "truncated text", "a complete char matrix");
      auto unit = [&](std::size_t i) {
        std::uint16_t u;
        std::memcpy(&u, bytes + 2 * i, 2);
        return std::uint32_t(u);
      };
      for (std::size_t r = 0; r < rows; ++r) {
        for (std::size_t c = 0; c < cols; ++c) {
          std::uint32_t cp = unit(r + c * rows);
          if (cp >= 0xD800 && cp < 0xDC00 && c + 1 < cols) {  // a surrogate pair
            const std::uint32_t low = unit(r + (c + 1) * rows);
            if (low >= 0xDC00 && low < 0xE000) {
              cp = 0x10000 + ((cp - 0xD800) << 10) + (low - 0xDC00);
              ++c;
            }
          }
          append_utf8(cp, out[r]);
        }
      }
      break;
    }
    case MAT_T_UTF32:
    case MAT_T_UINT32:
    case MAT_T_INT32:
      if (var.nbytes < 4 * count) fail_data(var_where(path, name), "truncated text", "a complete char matrix");
      for (std::size_t r = 0; r < rows; ++r)
        for (std::size_t c = 0; c < cols; ++c) {
          std::uint32_t cp;
          std::memcpy(&cp, bytes + 4 * (r + c * rows), 4);
          append_utf8(cp, out[r]);
        }
      break;
    default:
      fail_data(var_where(path, name), "text stored as libmatio type " + std::to_string(var.data_type),
                "UTF-8, UTF-16 or UTF-32 characters");
  }
  for (auto& row : out) row = trim(row);
  return out;
}

std::string join(const std::vector<std::string>& parts, const std::string& sep) {
  std::string out;
  for (std::size_t i = 0; i < parts.size(); ++i) out += (i ? sep : "") + parts[i];
  return out;
}

// A char matrix or a cell array of them as text (rows and cells joined by
// "; "); nullopt for anything else.
std::optional<std::vector<std::string>> text_entries(const matvar_t& var, const fs::path& path,
                                                     const std::string& name) {
  if (var.class_type == MAT_C_CHAR) return char_rows(var, path, name);
  if (var.class_type != MAT_C_CELL) return std::nullopt;
  std::vector<std::string> entries;
  const auto count = element_count(var).value_or(0);
  if (count && !var.data) return std::nullopt;
  auto** cells = static_cast<matvar_t**>(var.data);
  for (std::size_t i = 0; i < count; ++i) {
    if (!cells[i]) return std::nullopt;
    if (cells[i]->class_type == MAT_C_EMPTY || element_count(*cells[i]).value_or(0) == 0) {
      entries.emplace_back();
      continue;
    }
    auto inner = text_entries(*cells[i], path, name + "{" + std::to_string(i + 1) + "}");
    if (!inner) return std::nullopt;
    entries.push_back(join(*inner, "; "));
  }
  return entries;
}

// ---- the file as a list of variables --------------------------------------------

class MatReader {
 public:
  explicit MatReader(const fs::path& path) : path_(path), layout_(inspect_layout(path)) {
    const Matio& library = matio_for(path);
    last_matio_message.clear();
    file_.reset(library.open(path.string().c_str(), MAT_ACC_RDONLY));
    if (!file_) {
      if (layout_.version == MatVersion::v73)
        fail_data(path.string(), "a MAT v7.3 (HDF5) file libmatio cannot open" + matio_says(),
                  "a complete, readable v7.3 file (is it cut short?)");
      fail_data(path.string(), "a file that is not a MAT file" + matio_says(),
                "a MAT file (v4, v5, v7 or v7.3) as MATLAB, scipy or LabChart write it");
    }
    for (;;) {
      MatVar info(matio().read_next_info(file_.get()));
      if (!info) break;
      infos_.push_back(std::move(info));
    }
    if (layout_.version == MatVersion::v5 && infos_.size() < layout_.elements.size()) {
      const auto& e = layout_.elements[infos_.size()];
      fail_data(path.string() + " at byte offset " + std::to_string(e.offset),
                "variable #" + std::to_string(infos_.size() + 1) + " that cannot be read" + matio_says(),
                "a well-formed variable: the file is damaged");
    }
    for (std::size_t i = 0; i < infos_.size(); ++i) {
      if (!infos_[i]->name) fail_data(path.string(), "variable #" + std::to_string(i + 1) + " without a name", "named variables");
      std::uint64_t budget = layout_.file_bytes;
      bool compressed = layout_.version == MatVersion::v73;
      if (layout_.version == MatVersion::v5) {
        budget = layout_.elements[i].bytes;
        compressed = layout_.elements[i].compressed;
      }
      check_declared_size(*infos_[i], budget, compressed, path, infos_[i]->name);
    }
  }

  MatVersion version() const { return layout_.version; }
  const std::vector<MatVar>& infos() const { return infos_; }
  const fs::path& path() const { return path_; }
  mat_t* file() const { return file_.get(); }

  const matvar_t* info(const std::string& name) const {
    for (const auto& v : infos_)
      if (name == v->name) return v.get();
    return nullptr;
  }

  // The variable with its data; a damaged one is refused with libmatio's reason.
  MatVar read(const std::string& name) const {
    // libmatio allocates the whole variable (up to 8 bytes an element), and
    // the samples are then copied out as doubles.
    if (const matvar_t* declared = info(name))
      require_memory(element_count(*declared).value_or(0) * std::uint64_t(16), var_where(path_, name),
                     "reading its " + describe(*declared));
    last_matio_message.clear();
    MatVar var(matio().read(file_.get(), name.c_str()));
    if (!var) fail_data(var_where(path_, name), "a variable whose data cannot be read" + matio_says(),
                        "a complete variable: the file is damaged");
    return var;
  }

  std::vector<double> numbers(const std::string& name) const {
    const auto var = read(name);
    if (!is_real_numeric(*var) && !var->isLogical)
      fail_data(var_where(path_, name), describe(*var), "a real numeric array");
    return numeric_values(*var, path_, name);
  }

 private:
  fs::path path_;
  Layout layout_;
  MatFile file_;
  std::vector<MatVar> infos_;
};

std::string version_text(MatVersion v) {
  switch (v) {
    case MatVersion::v4: return "4";
    case MatVersion::v5: return "5";
    case MatVersion::v73: return "7.3";
    case MatVersion::unknown: break;
  }
  return "unknown";
}

// NaN is kept (a gap) and counted; an infinity is no measurement at all.
// `first_index` is where `first` lies in the variable; `context` says which
// channel and block the samples belong to, when the variable holds several.
void check_finite(std::vector<double>::const_iterator first, std::vector<double>::const_iterator last,
                  double rate_hz, const fs::path& path, const std::string& name, std::size_t first_index = 0,
                  const std::string& context = "") {
  for (auto it = first; it != last; ++it) {
    if (std::isinf(*it)) {
      const auto i = std::size_t(it - first);
      char found[200];
      std::snprintf(found, sizeof found, "%sInf at sample %zu (t = %.6g s%s)", *it > 0 ? "+" : "-",
                    first_index + i + 1, double(i) / rate_hz, context.c_str());
      fail_data(var_where(path, name), found, "finite samples (NaN where a value is missing)");
    }
  }
}

void note_nans(Recording& rec, const Channel& channel) {
  if (const auto n = channel.nan_count()) rec.metadata.other[channel.name + ".nan_count"] = std::to_string(n);
}

// ---- LabChart "Export MATLAB" ------------------------------------------------------

// A C x B matrix of the LabChart layout, column-major as MATLAB stores it.
struct Grid {
  std::size_t rows = 0, cols = 0;
  std::vector<double> values;
  double at(std::size_t c, std::size_t b) const { return values[c + b * rows]; }
};

std::string format_iso_datenum(double datenum) {
  // MATLAB's datenum counts days from 0000-01-00; 719529 is 1970-01-01.
  const double ms_total = std::round((datenum - 719529.0) * 86400000.0);
  const auto ms = static_cast<long long>(ms_total);
  long long days = ms / 86400000LL;
  long long ms_of_day = ms % 86400000LL;
  if (ms_of_day < 0) {
    ms_of_day += 86400000LL;
    --days;
  }
  // Civil date from days since 1970-01-01 (H. Hinnant's days_from_civil inverse).
  const long long z = days + 719468;
  const long long era = (z >= 0 ? z : z - 146096) / 146097;
  const long long doe = z - era * 146097;
  const long long yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const long long doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const long long mp = (5 * doy + 2) / 153;
  const long long day = doy - (153 * mp + 2) / 5 + 1;
  const long long month = mp < 10 ? mp + 3 : mp - 9;
  const long long year = yoe + era * 400 + (month <= 2);
  char text[64];
  const long long h = ms_of_day / 3600000, m = ms_of_day / 60000 % 60, s = ms_of_day / 1000 % 60,
                  frac = ms_of_day % 1000;
  if (frac)
    std::snprintf(text, sizeof text, "%04lld-%02lld-%02lldT%02lld:%02lld:%02lld.%03lld", year, month, day, h, m, s, frac);
  else
    std::snprintf(text, sizeof text, "%04lld-%02lld-%02lldT%02lld:%02lld:%02lld", year, month, day, h, m, s);
  return text;
}

class LabChartReader {
 public:
  LabChartReader(const MatReader& mat, const ReadOptions& options) : mat_(mat), options_(options) {}

  Recording read() {
    Recording rec;
    rec.format = "labchart-mat";
    const auto& path = mat_.path();

    const auto data_info = mat_.info("data");
    if (!is_real_numeric(*data_info) || !vector_length(*data_info))
      fail_data(var_where(path, "data"), describe(*data_info),
                "a real numeric row vector holding every channel and block (LabChart layout)");
    const auto data = mat_.numbers("data");

    const Grid start = grid("datastart", true);
    const Grid end = grid("dataend", true);
    require_shape(end, "dataend", start);
    channels_ = start.rows;
    blocks_ = start.cols;
    const Grid rate = grid_like("samplerate", start, true);
    const auto titles = rows_of("titles", channels_);
    const auto units = unit_texts();
    const Grid unit_map = grid_like("unittextmap", start, false);
    const Grid range_min = grid_like("rangemin", start, false);
    const Grid range_max = grid_like("rangemax", start, false);
    const Grid first_offset = grid_like("firstsampleoffset", start, false);
    const auto block_times = block_vector("blocktimes");
    const auto tick_rate = block_vector("tickrate");

    // Block offsets from the start of block 1, by the wall clock.
    std::vector<double> block_offset_s(blocks_, 0.0);
    if (!block_times.empty()) {
      for (std::size_t b = 0; b < blocks_; ++b) {
        // Years 0 to 9999: anything else is damage, and would overflow the
        // millisecond count the start time is formatted from.
        constexpr double datenum_of_year_10000 = 3652426.0;
        if (!(block_times[b] >= 0.0 && block_times[b] < datenum_of_year_10000))
          fail_data(var_where(path, "blocktimes"), "block " + std::to_string(b + 1) + " at " + format_number(block_times[b]),
                    "MATLAB datenums of years 0 to 9999");
        block_offset_s[b] = (block_times[b] - block_times[0]) * 86400.0;
      }
      rec.metadata.start_time = format_iso_datenum(block_times[0]);
      for (std::size_t b = 1; b < blocks_; ++b)
        rec.metadata.other["block_" + std::to_string(b + 1) + ".start_s"] = format_number(block_offset_s[b]);
    }

    std::vector<std::size_t> kept_index(channels_, SIZE_MAX);  // file channel -> recording channel
    for (std::size_t c = 0; c < channels_; ++c) {
      Channel channel;
      std::string title = c < titles.size() ? titles[c] : std::string();
      if (title.empty())
        title = c < options_.channel_names.size() ? options_.channel_names[c] : "Channel " + std::to_string(c + 1);
      std::optional<std::size_t> unit_row;
      std::string without_data;
      std::size_t total = 0;
      for (std::size_t b = 0; b < blocks_; ++b)
        if (start.at(c, b) >= 1 && end.at(c, b) >= start.at(c, b) && end.at(c, b) <= double(data.size()))
          total += std::size_t(end.at(c, b) - start.at(c, b)) + 1;
      channel.samples.reserve(total);
      for (std::size_t b = 0; b < blocks_; ++b) {
        const std::string cell = "channel " + std::to_string(c + 1) + ", block " + std::to_string(b + 1);
        const double s = start.at(c, b), e = end.at(c, b);
        if (s == -1 || e == -1 || s > e) {
          without_data += (without_data.empty() ? "" : " ") + std::to_string(b + 1);
          continue;
        }
        if (s < 1 || e > double(data.size()) || s != std::floor(s) || e != std::floor(e))
          fail_data(var_where(path, "datastart"),
                    "datastart " + format_number(s) + ", dataend " + format_number(e) + " for " + cell,
                    "whole indices within data's 1.." + std::to_string(data.size()));
        const double fs = rate.at(c, b);
        if (!(fs > 0) || !std::isfinite(fs))
          fail_data(var_where(path, "samplerate"), format_number(fs) + " Hz for " + cell, "a positive rate");
        if (channel.rate_hz == 0) {
          channel.rate_hz = fs;
        } else if (std::abs(fs - channel.rate_hz) > 1e-9 * fs) {
          fail_data(var_where(path, "samplerate"), format_number(fs) + " Hz for " + cell + " after " +
                        format_number(channel.rate_hz) + " Hz in an earlier block",
                    "one rate per channel across blocks (blocks are joined)");
        }
        if (!unit_map.values.empty()) {
          const double u = unit_map.at(c, b);
          std::optional<std::size_t> row;
          if (u != -1) {
            if (u < 1 || u > double(units.size()) || u != std::floor(u))
              fail_data(var_where(path, "unittextmap"), format_number(u) + " for " + cell,
                        "-1 or a row of unittext, 1.." + std::to_string(units.size()));
            row = std::size_t(u) - 1;
          }
          if (channel.samples.empty()) {
            unit_row = row;
          } else if (row != unit_row && (row ? units[*row] : "") != (unit_row ? units[*unit_row] : "")) {
            fail_data(var_where(path, "unittextmap"),
                      "unit '" + (row ? units[*row] : "") + "' for " + cell + " after '" +
                          (unit_row ? units[*unit_row] : "") + "' in an earlier block",
                      "one unit per channel across blocks (blocks are joined)");
          }
        }
        if (!range_min.values.empty() && !range_max.values.empty()) {
          const double lo = range_min.at(c, b), hi = range_max.at(c, b);
          if (std::isfinite(lo) && std::isfinite(hi) && lo < hi) {
            if (channel.samples.empty()) {
              channel.range_min = lo;
              channel.range_max = hi;
            } else if (lo != *channel.range_min || hi != *channel.range_max) {
              rec.metadata.other[title + ".range_block_" + std::to_string(b + 1)] =
                  format_number(lo) + " " + format_number(hi);
            }
          }
        }
        if (!first_offset.values.empty() && first_offset.at(c, b) != 0)
          rec.metadata.other[title + ".first_sample_offset_block_" + std::to_string(b + 1)] =
              format_number(first_offset.at(c, b));
        const auto first = data.begin() + std::ptrdiff_t(s - 1), last = data.begin() + std::ptrdiff_t(e);
        check_finite(first, last, fs, path, "data", std::size_t(s) - 1, " into " + cell);
        if (!channel.samples.empty()) channel.block_starts.push_back(channel.samples.size());
        channel.samples.insert(channel.samples.end(), first, last);
      }
      if (channel.samples.empty()) {
        rec.metadata.other[title] = "no data in any block";
        continue;
      }
      if (unit_row) channel.unit = units[*unit_row];
      if (!without_data.empty()) rec.metadata.other[title + ".blocks_without_data"] = without_data;
      name_channel(channel, title);
      kept_index[c] = rec.channels.size();
      rec.channels.push_back(std::move(channel));
      note_nans(rec, rec.channels.back());
    }

    read_comments(rec, rate, block_offset_s, tick_rate, kept_index);
    return rec;
  }

 private:
  // A numeric matrix variable; `required` ones must be there.
  Grid grid(const std::string& name, bool required) const {
    Grid g;
    const auto info = mat_.info(name);
    if (!info) {
      if (required) fail_data(mat_.path().string(), "no variable '" + name + "'", "the LabChart export's '" + name + "'");
      return g;
    }
    const auto dims = dims_of(*info);
    if (!is_real_numeric(*info) || dims.size() != 2)
      fail_data(var_where(mat_.path(), name), describe(*info), "a real numeric channel x block matrix");
    g.rows = dims[0];
    g.cols = dims[1];
    g.values = mat_.numbers(name);
    return g;
  }

  void require_shape(const Grid& g, const std::string& name, const Grid& like) const {
    if (g.rows != like.rows || g.cols != like.cols)
      fail_data(var_where(mat_.path(), name), std::to_string(g.rows) + "x" + std::to_string(g.cols),
                std::to_string(like.rows) + "x" + std::to_string(like.cols) +
                    " (channels x blocks, like datastart)");
  }

  // A C x B matrix; a scalar stands for every channel and block.
  Grid grid_like(const std::string& name, const Grid& like, bool required) const {
    Grid g = grid(name, required);
    if (g.values.size() == 1 && like.values.size() != 1) {
      g.values.assign(like.values.size(), g.values[0]);
      g.rows = like.rows;
      g.cols = like.cols;
    }
    if (!g.values.empty() || required) require_shape(g, name, like);
    return g;
  }

  // One value per block (blocktimes, tickrate), or empty when absent.
  std::vector<double> block_vector(const std::string& name) const {
    const auto info = mat_.info(name);
    if (!info) return {};
    if (!is_real_numeric(*info)) fail_data(var_where(mat_.path(), name), describe(*info), "a real numeric vector, one value per block");
    auto values = mat_.numbers(name);
    if (values.size() != blocks_)
      fail_data(var_where(mat_.path(), name), std::to_string(values.size()) + " values",
                std::to_string(blocks_) + ", one per block (datastart's columns)");
    return values;
  }

  std::vector<std::string> rows_of(const std::string& name, std::size_t expected_rows) const {
    const auto info = mat_.info(name);
    if (!info) return {};
    auto rows = char_rows(*mat_.read(name), mat_.path(), name);
    if (rows.size() != expected_rows)
      fail_data(var_where(mat_.path(), name), std::to_string(rows.size()) + " rows",
                std::to_string(expected_rows) + ", one per channel (datastart's rows)");
    return rows;
  }

  std::vector<std::string> unit_texts() const {
    if (!mat_.info("unittext")) return {};
    return char_rows(*mat_.read("unittext"), mat_.path(), "unittext");
  }

  void read_comments(Recording& rec, const Grid& rate, const std::vector<double>& block_offset_s,
                     const std::vector<double>& tick_rate, const std::vector<std::size_t>& kept_index) const {
    const auto info = mat_.info("com");
    if (!info || element_count(*info).value_or(0) == 0) return;
    const auto& path = mat_.path();
    const Grid com = grid("com", true);
    if (com.cols != 5)
      fail_data(var_where(path, "com"), std::to_string(com.rows) + "x" + std::to_string(com.cols),
                "one row per comment with 5 columns: channel, block, position, type, text index");
    std::vector<std::string> texts;
    if (mat_.info("comtext")) texts = char_rows(*mat_.read("comtext"), path, "comtext");
    for (std::size_t k = 0; k < com.rows; ++k) {
      const std::string row = "comment row " + std::to_string(k + 1);
      const double channel = com.at(k, 0), block = com.at(k, 1), position = com.at(k, 2), text = com.at(k, 4);
      if (!(channel == -1 || (channel >= 1 && channel <= double(channels_) && channel == std::floor(channel))))
        fail_data(var_where(path, "com"), "channel " + format_number(channel) + " in " + row,
                  "-1 (all channels) or 1.." + std::to_string(channels_));
      if (!(block >= 1 && block <= double(blocks_) && block == std::floor(block)))
        fail_data(var_where(path, "com"), "block " + format_number(block) + " in " + row,
                  "1.." + std::to_string(blocks_));
      if (!(text >= 1 && text <= double(texts.size()) && text == std::floor(text)))
        fail_data(var_where(path, "com"), "text index " + format_number(text) + " in " + row,
                  "a row of comtext, 1.." + std::to_string(texts.size()));
      if (!std::isfinite(position) || position < 0)
        fail_data(var_where(path, "com"), "position " + format_number(position) + " in " + row,
                  "a tick count from the block's start");
      const auto b = std::size_t(block) - 1;
      // Positions count ticks; without tickrate, ticks are the block's fastest samples.
      double ticks_per_s = tick_rate.empty() ? 0.0 : tick_rate[b];
      if (tick_rate.empty())
        for (std::size_t c = 0; c < channels_; ++c) ticks_per_s = std::max(ticks_per_s, rate.at(c, b));
      if (!(ticks_per_s > 0) || !std::isfinite(ticks_per_s))
        fail_data(var_where(path, "tickrate"), format_number(ticks_per_s) + " ticks/s for block " + std::to_string(b + 1),
                  "a positive tick rate");
      Comment comment;
      comment.time_s = block_offset_s[b] + position / ticks_per_s;
      if (channel != -1) {
        const auto index = kept_index[std::size_t(channel) - 1];
        comment.channel = index != SIZE_MAX ? rec.channels[index].name : "Channel " + format_number(channel);
      }
      comment.text = texts[std::size_t(text) - 1];
      rec.metadata.comments.push_back(std::move(comment));
    }
  }

  const MatReader& mat_;
  const ReadOptions& options_;
  std::size_t channels_ = 0, blocks_ = 0;
};

// ---- plain MAT files -------------------------------------------------------------

bool is_rate_name(const std::string& n) {
  return n == "Fs" || n == "fs" || n == "samplerate" || n == "SampleRate" || n == "srate";
}
bool is_time_name(const std::string& n) { return n == "time" || n == "t"; }

// Short numeric vectors are facts: their values, when few enough to read.
std::string numeric_fact(const matvar_t& info, const std::vector<double>& values) {
  constexpr std::size_t shown = 64;
  std::string text = describe(info);
  if (values.empty()) return text;
  text += values.size() <= shown ? ":" : " (first " + std::to_string(shown) + "):";
  for (std::size_t i = 0; i < std::min(shown, values.size()); ++i) text += " " + format_number(values[i]);
  return text;
}

Recording read_plain(const MatReader& mat, const ReadOptions& options) {
  Recording rec;
  rec.format = "mat";
  const auto& path = mat.path();

  struct Candidate {
    const matvar_t* info;
    std::size_t length;   // samples per channel
    std::size_t columns;  // channels it holds
    bool by_rows;         // k x N: each row a channel
  };
  std::vector<Candidate> candidates;
  const matvar_t* rate_var = nullptr;
  const matvar_t* time_var = nullptr;
  std::vector<const matvar_t*> unreadable;  // complex or sparse arrays

  for (const auto& owned : mat.infos()) {
    const matvar_t& v = *owned;
    const std::string name = v.name;
    const auto count = element_count(v).value_or(0);
    if ((is_numeric_class(v.class_type) && v.isComplex) || v.class_type == MAT_C_SPARSE) {
      unreadable.push_back(&v);
      continue;
    }
    if (!is_real_numeric(v) || count == 0) continue;
    if (count == 1 && is_rate_name(name) && !rate_var) {
      rate_var = &v;
      continue;
    }
    const auto length = vector_length(v);
    if (length && is_time_name(name) && *length > 1 && !time_var) {
      time_var = &v;
      continue;
    }
    const auto dims = dims_of(v);
    if (length && *length > 1) candidates.push_back({&v, *length, 1, false});
    else if (dims.size() == 2 && dims[0] > 1 && dims[1] > 1)
      candidates.push_back({&v, std::max(dims[0], dims[1]), std::min(dims[0], dims[1]), dims[1] > dims[0]});
  }

  std::size_t longest = 0;
  for (const auto& c : candidates) longest = std::max(longest, c.length);
  for (const auto* v : unreadable) {
    const auto dims = dims_of(*v);
    const std::size_t extent = dims.empty() ? 0 : *std::max_element(dims.begin(), dims.end());
    if (candidates.empty() || extent >= longest)
      fail_data(var_where(path, v->name), describe(*v),
                "real, full (not complex or sparse) numeric vectors as channels");
  }
  if (candidates.empty())
    fail_data(path.string(), "no numeric vector among the variables" +
                                 (mat.infos().empty() ? std::string(" (the file holds none)") : std::string()),
              "real numeric vectors (N x 1 or 1 x N) as channels");

  // Channels are the longest vectors. One alone beside others of comparable
  // length (a tenth or more) is a guess we do not make.
  std::vector<const Candidate*> chosen, comparable;
  for (const auto& c : candidates) {
    if (c.length == longest) chosen.push_back(&c);
    else if (c.length * 10 >= longest) comparable.push_back(&c);
  }
  if (chosen.size() == 1 && !comparable.empty()) {
    std::string list;
    for (const auto& c : candidates)
      list += (list.empty() ? "" : ", ") + std::string(c.info->name) + " (" + std::to_string(c.length) + ")";
    fail_data(path.string(), "vectors of different lengths and no majority: " + list,
              "channels of one length (several vectors of the same number of samples)");
  }

  // The rate: a scalar Fs (or its kin), else a time vector, else --fs.
  double rate_hz = 0;
  if (rate_var) {
    const auto values = mat.numbers(rate_var->name);
    rate_hz = values.at(0);
    if (!(rate_hz > 0) || !std::isfinite(rate_hz))
      fail_data(var_where(path, rate_var->name), format_number(rate_hz), "a positive sample rate in Hz");
    rec.metadata.other["rate_from"] = rate_var->name;
  }
  if (time_var) {
    auto times = mat.numbers(time_var->name);
    if (!rate_var) {
      if (times.size() != longest)
        fail_data(var_where(path, time_var->name), std::to_string(times.size()) + " times",
                  std::to_string(longest) + ", one per sample of the channels");
      // Seconds, unless --time-unit says otherwise.
      const double unit_s = options.time_unit.empty() ? 1.0 : seconds_per_time_unit(options.time_unit);
      if (!(unit_s > 0)) fail_usage("--time-unit", "'" + options.time_unit + "'", "s, ms or us");
      for (auto& t : times) t *= unit_s;
      try {
        rate_hz = rate_from_times(times, path, 1);
      } catch (const Error& e) {
        // rate_from_times counts lines; here they are the vector's elements.
        const auto colon = e.where().rfind(':');
        fail_data(var_where(path, time_var->name) + " element " + e.where().substr(colon + 1), e.found(),
                  e.expected());
      }
      rec.metadata.other["rate_from"] = time_var->name;
    }
    rec.metadata.other[time_var->name] = describe(*time_var) + ": time [s] from " + format_number(times.front()) +
                                         " to " + format_number(times.back());
  }
  if (rate_hz == 0) {
    if (!options.fs_hz)
      fail_usage(path.string(), "no sample rate (no Fs/fs/samplerate/SampleRate/srate scalar, no time/t vector)",
                 "a rate given with --fs");
    rate_hz = *options.fs_hz;
    rec.metadata.other["rate_from"] = "--fs";
  }

  for (const auto* c : chosen) {
    const std::string name = c->info->name;
    const auto values = mat.numbers(name);
    check_finite(values.begin(), values.end(), rate_hz, path, name);
    for (std::size_t k = 0; k < c->columns; ++k) {
      Channel channel;
      channel.rate_hz = rate_hz;
      channel.samples.resize(c->length);
      for (std::size_t i = 0; i < c->length; ++i)  // column-major storage
        channel.samples[i] = c->by_rows ? values[k + i * c->columns] : values[i + k * c->length];
      name_channel(channel, c->columns == 1 ? name : name + "_" + std::to_string(k + 1));
      rec.channels.push_back(std::move(channel));
      note_nans(rec, rec.channels.back());
    }
  }

  // Everything else is recorded as a fact.
  for (const auto& owned : mat.infos()) {
    const matvar_t& v = *owned;
    const std::string name = v.name;
    if (&v == time_var || std::any_of(chosen.begin(), chosen.end(), [&](const Candidate* c) { return c->info == &v; }))
      continue;
    if (is_real_numeric(v) || v.isLogical) {
      const auto count = element_count(v).value_or(0);
      rec.metadata.other[name] = count <= 64 ? numeric_fact(v, mat.numbers(name)) : describe(v);
    } else if (v.class_type == MAT_C_CHAR || v.class_type == MAT_C_CELL) {
      const auto var = mat.read(name);
      const auto text = text_entries(*var, path, name);
      rec.metadata.other[name] = text ? join(*text, "; ") : describe(v);
    } else {
      rec.metadata.other[name] = describe(v);
    }
  }
  return rec;
}

Recording read_mat_here(const fs::path& path, const ReadOptions& options) {
  const MatReader mat(path);
  const bool labchart = mat.info("data") && mat.info("datastart") && mat.info("dataend");
  Recording rec = labchart ? LabChartReader(mat, options).read() : read_plain(mat, options);
  rec.source = path;
  rec.metadata.other["mat_version"] = version_text(mat.version());
  return rec;
}

// Debian's HDF5 (1.10) can crash on a damaged v7.3 file, beyond anything a
// caller can check first, and a damaged datatype makes it allocate (and
// clear) gigabytes for a file of kilobytes. So the file is read once in a
// child process whose address space is bounded by what the file could hold
// (every element inflated 1032-fold, three copies of doubles, plus 512 MiB):
// if the child dies, or its read is refused, the parent refuses the file with
// that reason and never repeats the read without the bound.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool address_space_is_reserved = true;  // the sanitizer's shadow memory: no RLIMIT_AS
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool address_space_is_reserved = true;
#else
constexpr bool address_space_is_reserved = false;
#endif
#else
constexpr bool address_space_is_reserved = false;
#endif

void bound_address_space(std::uint64_t file_bytes) {
  if (address_space_is_reserved) return;
  std::uint64_t used_pages = 0;
  std::ifstream("/proc/self/statm") >> used_pages;
  const std::uint64_t page = std::uint64_t(::sysconf(_SC_PAGESIZE));
  const std::uint64_t inflated = std::min<std::uint64_t>(file_bytes, std::uint64_t(1) << 40) * max_inflation * 3 * 8;
  const std::uint64_t bound = used_pages * page + (std::uint64_t(512) << 20) + inflated;
  rlimit limit{};
  if (::getrlimit(RLIMIT_AS, &limit) != 0) return;
  if (limit.rlim_cur == RLIM_INFINITY || limit.rlim_cur > bound) {
    limit.rlim_cur = bound;
    (void)::setrlimit(RLIMIT_AS, &limit);
  }
}

// The child's refusal, sent whole: kind, then where, found and expected, each ended by '\0'.
std::string encode(const bcg::Error& e) {
  std::string bytes(1, e.kind() == ErrorKind::usage ? 'u' : 'd');
  for (const std::string* part : {&e.where(), &e.found(), &e.expected()}) bytes += *part + '\0';
  return bytes;
}

[[noreturn]] void rethrow_encoded(const std::string& bytes, const fs::path& path) {
  std::vector<std::string> parts;
  for (std::size_t from = 1; from < bytes.size();) {
    const std::size_t end = bytes.find('\0', from);
    if (end == std::string::npos) break;
    parts.push_back(bytes.substr(from, end - from));
    from = end + 1;
  }
  if (bytes.empty() || parts.size() != 3)
    fail_data(path.string(), "a MAT v7.3 (HDF5) file whose trial read failed without a reason", "an undamaged v7.3 file");
  throw bcg::Error(bytes[0] == 'u' ? ErrorKind::usage : ErrorKind::bad_data, parts[0], parts[1], parts[2]);
}

void write_all(int fd, const std::string& bytes) {
  for (std::size_t done = 0; done < bytes.size();) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;
    done += std::size_t(n);
  }
}

void ensure_hdf5_survives(const fs::path& path, const ReadOptions& options, std::uint64_t file_bytes) {
  int channel[2];
  if (::pipe(channel) != 0) return;  // no pipe to spare: read it directly
  const pid_t child = fork();
  if (child < 0) {
    ::close(channel[0]);
    ::close(channel[1]);
    return;
  }
  if (child == 0) {
    ::close(channel[0]);
    // A crash here is the answer, not a bug to report: die by the signal
    // itself, past any handler a sanitizer or debugger installed.
    for (const int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT}) std::signal(sig, SIG_DFL);
    bound_address_space(file_bytes);
    int status = 0;
    try {
      (void)read_mat_here(path, options);
    } catch (const bcg::Error& e) {
      write_all(channel[1], encode(e));
      status = 3;
    } catch (const std::bad_alloc&) {
      write_all(channel[1], encode(bcg::Error(ErrorKind::bad_data, path.string(),
                                              "a MAT v7.3 (HDF5) file that needs more memory than a file of " +
                                                  std::to_string(file_bytes) + " bytes can hold",
                                              "an undamaged v7.3 file")));
      status = 3;
    } catch (...) {
      status = 4;
    }
    ::close(channel[1]);
    _exit(status);
  }
  ::close(channel[1]);
  std::string reason;
  char buffer[4096];
  for (;;) {
    const ssize_t n = ::read(channel[0], buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    reason.append(buffer, std::size_t(n));
  }
  ::close(channel[0]);
  int status = 0;
  while (waitpid(child, &status, 0) < 0)
    if (errno != EINTR) return;
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return;
  if (WIFEXITED(status) && WEXITSTATUS(status) == 3) rethrow_encoded(reason, path);
  const std::string how = WIFSIGNALED(status) ? "signal " + std::to_string(WTERMSIG(status))
                                              : "exit code " + std::to_string(WEXITSTATUS(status));
  fail_data(path.string(), "a MAT v7.3 (HDF5) file the HDF5 library fails on (" + how + ")",
            "an undamaged v7.3 file (is it cut short or corrupted?)");
}

}  // namespace

Recording read_mat(const std::filesystem::path& path, const ReadOptions& options) {
  if (const Layout layout = inspect_layout(path); layout.version == MatVersion::v73)
    ensure_hdf5_survives(path, options, layout.file_bytes);
  return read_mat_here(path, options);
}

}  // namespace bcg::acquisition::detail
