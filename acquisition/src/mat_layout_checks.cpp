// The MAT file's layout checked before libmatio reads it: the v4 matrix
// headers, the v5 variable tags and the sizes they claim, against the bytes
// the file holds.
#include <matio.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <optional>
#include <string>

#include "mat_internal.hpp"
#include "readers.hpp"

namespace bcg::acquisition::detail::matfile {
namespace {

std::uint32_t load_u32(const unsigned char* p, bool swap) {
  std::uint32_t v = swap ? (std::uint32_t(p[0]) << 24 | std::uint32_t(p[1]) << 16 |
                            std::uint32_t(p[2]) << 8 | std::uint32_t(p[3]))
                         : (std::uint32_t(p[3]) << 24 | std::uint32_t(p[2]) << 16 |
                            std::uint32_t(p[1]) << 8 | std::uint32_t(p[0]));
  return v;
}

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

}  // namespace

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

}  // namespace bcg::acquisition::detail::matfile
