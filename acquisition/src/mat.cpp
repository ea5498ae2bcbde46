// MAT files through libmatio: the library opened at run time, the file as a
// list of variables read as numbers or text, and the choice of layout
// (mat_labchart.cpp, mat_plain.cpp).
#include <matio.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "mat_internal.hpp"
#include "readers.hpp"
#include "runtime_library.hpp"

namespace bcg::acquisition::detail::matfile {
namespace {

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

std::string dims_text(const matvar_t& var) {
  std::string text;
  for (auto d : dims_of(var)) {
    if (!text.empty()) text += 'x';
    text += std::to_string(d);
  }
  return text.empty() ? "0x0" : text;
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

}  // namespace

void CloseMat::operator()(mat_t* mat) const { matio().close(mat); }
void FreeVar::operator()(matvar_t* var) const { matio().free(var); }

// ---- describing variables ----------------------------------------------------

std::vector<std::size_t> dims_of(const matvar_t& var) {
  std::vector<std::size_t> dims;
  if (var.dims && var.rank > 0) dims.assign(var.dims, var.dims + var.rank);
  return dims;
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

MatReader::MatReader(const fs::path& path) : path_(path), layout_(inspect_layout(path)) {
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

const matvar_t* MatReader::info(const std::string& name) const {
  for (const auto& v : infos_)
    if (name == v->name) return v.get();
  return nullptr;
}

MatVar MatReader::read(const std::string& name) const {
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

std::vector<double> MatReader::numbers(const std::string& name) const {
  const auto var = read(name);
  if (!is_real_numeric(*var) && !var->isLogical)
    fail_data(var_where(path_, name), describe(*var), "a real numeric array");
  return numeric_values(*var, path_, name);
}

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
                  double rate_hz, const fs::path& path, const std::string& name, std::size_t first_index,
                  const std::string& context) {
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

Recording read_mat_here(const fs::path& path, const ReadOptions& options) {
  const MatReader mat(path);
  const bool labchart = mat.info("data") && mat.info("datastart") && mat.info("dataend");
  Recording rec = labchart ? read_labchart(mat, options) : read_plain(mat, options);
  rec.source = path;
  rec.metadata.other["mat_version"] = version_text(mat.version());
  return rec;
}

}  // namespace bcg::acquisition::detail::matfile

namespace bcg::acquisition::detail {

Recording read_mat(const std::filesystem::path& path, const ReadOptions& options) {
  if (const matfile::Layout layout = matfile::inspect_layout(path); layout.version == matfile::MatVersion::v73)
    matfile::ensure_hdf5_survives(path, options, layout.file_bytes);
  return matfile::read_mat_here(path, options);
}

}  // namespace bcg::acquisition::detail
