// The rows of a delimited file parsed in place: plain numbers read 16 or 64
// bytes at a time, a large file in parts that two threads take in turn.
#include <algorithm>
#include <atomic>
#include <bit>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "delimited_internal.hpp"
#include "readers.hpp"
#include "text_fields.hpp"

namespace bcg::acquisition::detail::delimited {
namespace {

#if defined(__SSE2__)
// lanes_from[k]: the lanes k to 15 of a 16-byte register set, the others clear.
struct LaneMasks {
  alignas(16) unsigned char masks[17][16];
  constexpr LaneMasks() : masks() {
    for (int k = 0; k <= 16; ++k)
      for (int lane = 0; lane < 16; ++lane) masks[k][lane] = lane >= k ? 0xFF : 0;
  }
};
constexpr LaneMasks lane_masks;
__m128i lanes_from(std::ptrdiff_t k) { return _mm_load_si128(reinterpret_cast<const __m128i*>(lane_masks.masks[k])); }

// A field [first, last) of at most 16 digits and one point after its sign,
// read in one 16-byte register: no scan of its bytes and no branch on its
// digits, where parse_plain_number spends most of its time. False for any
// other field. Reads the 16 bytes before `last`.
bool parse_short_field(const char* first, const char* last, double& value) {
  const bool negative = *first == '-';
  first += negative;
  const std::ptrdiff_t length = last - first;
  if (length <= 0 || length > 16) return false;
  // The field is in the last `length` lanes, its last character in lane 15.
  const __m128i text = _mm_loadu_si128(reinterpret_cast<const __m128i*>(last - 16));
  const __m128i digits = _mm_sub_epi8(text, _mm_set1_epi8('0'));
  const __m128i nine = _mm_set1_epi8(9);
  const auto digit_lanes = unsigned(_mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(digits, nine), nine)));
  const unsigned field_lanes = (0xFFFFu << (16 - length)) & 0xFFFFu;
  const unsigned point = unsigned(_mm_movemask_epi8(_mm_cmpeq_epi8(text, _mm_set1_epi8('.')))) & field_lanes;
  if (((digit_lanes | point) & field_lanes) != field_lanes || (point & (point - 1))) return false;
  __m128i packed = digits;
  std::size_t fraction_digits = 0;
  std::ptrdiff_t digit_count = length;
  if (point) {
    const int at = std::countr_zero(point);
    fraction_digits = std::size_t(15 - at);
    digit_count = length - 1;
    // The lanes up to the point take their left neighbour: the digits close up.
    const __m128i after_point = lanes_from(at + 1);
    packed = _mm_or_si128(_mm_andnot_si128(after_point, _mm_slli_si128(digits, 1)), _mm_and_si128(after_point, digits));
  }
  if (digit_count == 0) return false;
  packed = _mm_and_si128(packed, lanes_from(16 - digit_count));
  // Digits to pairs, pairs to fours, fours to eights: the mantissa's two halves.
  const __m128i zero = _mm_setzero_si128();
  const __m128i tens = _mm_set_epi16(1, 10, 1, 10, 1, 10, 1, 10);
  const __m128i pairs_high = _mm_madd_epi16(_mm_unpacklo_epi8(packed, zero), tens);
  const __m128i pairs_low = _mm_madd_epi16(_mm_unpackhi_epi8(packed, zero), tens);
  const __m128i fours =
      _mm_madd_epi16(_mm_packs_epi32(pairs_high, pairs_low), _mm_set_epi16(1, 100, 1, 100, 1, 100, 1, 100));
  const __m128i eights =
      _mm_madd_epi16(_mm_packs_epi32(fours, fours), _mm_set_epi16(1, 10000, 1, 10000, 1, 10000, 1, 10000));
  const auto high = std::uint64_t(std::uint32_t(_mm_cvtsi128_si32(eights)));
  const auto low = std::uint64_t(std::uint32_t(_mm_cvtsi128_si32(_mm_srli_si128(eights, 4))));
  const std::uint64_t mantissa = high * 100000000 + low;
  // Clinger's fast path, as in parse_plain_number. With a point there are at
  // most 15 digits, below 2^53: both factors are exact, and the quotient is
  // the one rounding. Sixteen digits come without a point: the conversion
  // is the one rounding.
  const double magnitude = double(mantissa) / exact_powers_of_ten[fraction_digits];
  value = negative ? -magnitude : magnitude;
  return true;
}
#endif

// Below this many bytes of rows one thread parses them all: a second would
// cost more to start than it saves.
constexpr std::size_t parallel_from_bytes = std::size_t(1) << 20;
// Above it, the rows are taken in parts of at least this many bytes (about
// half a millisecond of parsing), and at most this many parts.
constexpr std::size_t bytes_per_part = std::size_t(512) << 10;
constexpr std::size_t most_parts = 256;

// Rows parsed in place into rows first_row, first_row + 1, ... of the
// columns (sized beforehand for every line), remembering each row's line.
class RowParser {
 public:
  RowParser(const RowLayout& layout, std::vector<LargeVector<double>>& columns, std::size_t first_row,
            std::size_t lines)
      : layout_(layout), room_(lines) {
    for (auto& column : columns) columns_.push_back(column.data() + first_row);
  }

  // Throws the reader's error, naming line `number`, for a row that does not fit the header.
  void parse(std::string_view line, std::size_t number) {
    const std::size_t column_count = columns_.size();
    split_fields(line, layout_.delimiter, fields_);
    std::size_t count = fields_.size();
    if (layout_.trailing_delimiter && count == column_count + 1 && trim(fields_.back()).empty()) --count;
    if (count != column_count)
      fail_data(where(layout_.path, number),
                "a row of " + std::to_string(count) + " field" + (count == 1 ? "" : "s") + " (" +
                    delimiter_name(layout_.delimiter) + "-separated)",
                std::to_string(column_count) + " fields, as in the header row (line " +
                    std::to_string(layout_.header_line) + ")");
    if (rows_ == room_) throw std::logic_error("more rows than the lines counted");
    for (std::size_t c = 0; c < column_count; ++c)
      columns_[c][rows_] =
          sample_or_fail(fields_[c], layout_.decimal_comma, layout_.path, number, c + 1, layout_.names[c]);
    note_line(number);
  }

  // The rows of `lines` that are plain numbers (parse_plain_number) between
  // delimiters, read straight from the text up to the first that is not;
  // parse() reads that one, with every rule of the format and its errors.
  void parse_plain_rows(TextLines& lines) {
    if (!lines.newline_ends() || layout_.delimiter == whitespace) return;
    const std::string_view text = lines.rest();
    const char* const begin = text.data();
    const char* const end = begin + text.size();
    const char delimiter = layout_.delimiter;
    const std::size_t column_count = columns_.size();
    const std::size_t first_line = lines.number() + 1;
    const char* p = begin;
    std::size_t parsed = 0;
#if defined(__SSE2__)
    if (!layout_.decimal_comma && !layout_.trailing_delimiter) parsed = parse_plain_blocks(p, end, first_line);
#endif
    while (p < end && rows_ < room_) {
      // A row that turns out not to be plain leaves only values parse() overwrites.
      const char* q = p;
      for (std::size_t c = 0; c < column_count && q; ++c) {
        q = parse_plain_number(q, end, layout_.decimal_comma, columns_[c][rows_]);
        if (q && (c + 1 < column_count || layout_.trailing_delimiter)) q = q < end && *q == delimiter ? q + 1 : nullptr;
      }
      if (!q) break;
      if (q < end && *q == '\r') ++q;
      if (q < end && *q++ != '\n') break;
      note_line(first_line + parsed);
      ++parsed;
      p = q;
    }
    lines.skip(std::size_t(p - begin), parsed);
  }

  std::size_t rows() const { return rows_; }
  const RowLines& lines() const { return lines_; }

 private:
#if defined(__SSE2__)
  // The rows from p on, 64 bytes of text at a time: the delimiters and line
  // ends of a block are found at once, and each field between two is read as
  // one number. Stops before the first row that is not plain numbers, with p
  // at its start, and returns the rows read.
  std::size_t parse_plain_blocks(const char*& p, const char* end, std::size_t first_line) {
    const std::size_t column_count = columns_.size(), room = room_;
    double* const* const outputs = columns_.data();
    const char* const readable_from = layout_.readable_from;
    const char delimiter = layout_.delimiter;
    std::size_t row = rows_, column = 0;
    const char* field = p;
    const char* row_start = p;
    // A field too long for one register (a full-precision number) is read by
    // parse_plain_number; where most are, its own row loop is faster.
    constexpr std::size_t rows_judged = 256;
    std::size_t long_fields = 0, judged_from = row;
    [&] {
      for (const char* block = p; end - block >= 64 && row < room; block += 64) {
        for (std::uint64_t stops = field_ends(block, delimiter); stops; stops &= stops - 1) {
          const char* const stop = block + std::countr_zero(stops);
          const bool line_end = *stop == '\n';
          const char* const last = line_end && stop > field && stop[-1] == '\r' ? stop - 1 : stop;
          if (line_end != (column + 1 == column_count)) return;
          double& value = outputs[column][row];
          // The 16 bytes before a field's end are read: from the file's first byte on.
          if (last - readable_from < 16 || !parse_short_field(field, last, value)) {
            if (field == last || parse_plain_number(field, last, false, value) != last) return;
            ++long_fields;
          }
          field = stop + 1;
          if (!line_end) {
            ++column;
            continue;
          }
          column = 0;
          row_start = field;
          if (++row == room) return;
          if (row - judged_from == rows_judged) {
            if (4 * long_fields > 3 * rows_judged * column_count) return;
            long_fields = 0;
            judged_from = row;
          }
        }
      }
    }();
    // The rows read here are consecutive lines.
    const std::size_t parsed = row - rows_;
    lines_.add_consecutive(first_line, parsed);
    rows_ += parsed;
    p = row_start;
    return parsed;
  }

  // Bit i set where block[i] is the delimiter or '\n'.
  static std::uint64_t field_ends(const char* block, char delimiter) {
    const __m128i delimiters = _mm_set1_epi8(delimiter), newlines = _mm_set1_epi8('\n');
    std::uint64_t stops = 0;
    for (int part = 0; part < 4; ++part) {
      const __m128i bytes = _mm_loadu_si128(reinterpret_cast<const __m128i*>(block + 16 * part));
      const __m128i hits = _mm_or_si128(_mm_cmpeq_epi8(bytes, delimiters), _mm_cmpeq_epi8(bytes, newlines));
      stops |= std::uint64_t(unsigned(_mm_movemask_epi8(hits))) << (16 * part);
    }
    return stops;
  }
#endif

  void note_line(std::size_t number) {
    lines_.add(number);
    ++rows_;
  }

  const RowLayout& layout_;
  std::vector<double*> columns_;
  std::size_t room_;  // rows the columns hold from the first one on
  std::vector<std::string_view> fields_;
  std::size_t rows_ = 0;
  RowLines lines_;
};

// The columns cut to the rows parsed; their memory too when the rows are
// less than half the room (a double-spaced file), at the cost of a copy.
void fit_columns(std::vector<LargeVector<double>>& columns, std::size_t rows) {
  for (auto& column : columns) {
    column.resize(rows);
    if (rows < column.capacity() / 2) column.shrink_to_fit();
  }
}

// Parses every row of `lines`. A bad row throws, unless `bad_row` is given:
// then it receives the row and its line, and parsing stops there.
void parse_rows(RowParser& parser, TextLines& lines,
                std::optional<std::pair<std::string_view, std::size_t>>* bad_row = nullptr) {
  for (std::string_view line;;) {
    parser.parse_plain_rows(lines);
    if (!lines.next(line)) return;
    if (is_blank(line) || is_comment(line)) continue;
    if (!bad_row) {
      parser.parse(line, lines.number());
      continue;
    }
    try {
      parser.parse(line, lines.number());
    } catch (const Error&) {
      bad_row->emplace(line, lines.number());
      return;
    }
  }
}

}  // namespace

ParsedRows parse_rows_in_parts(const RowLayout& layout, const TextLines& lines, std::string_view bytes,
                               bool headerless, std::string_view header) {
  const std::filesystem::path& path = layout.path;
  const std::size_t header_line = layout.header_line;
  const std::size_t column_count = layout.names.size();
  const std::size_t row_bytes = bytes.size() - std::min(bytes.size(), lines.offset());
  const bool in_parallel = row_bytes >= parallel_from_bytes && std::thread::hardware_concurrency() >= 2;
  std::vector<TextLines> parts{lines};
  if (in_parallel) {
    const std::size_t part_bytes = std::max(bytes_per_part, row_bytes / most_parts + 1);
    for (;;) {
      TextLines rest = parts.back().split_after(part_bytes);
      if (rest.offset() >= rest.size()) break;
      parts.push_back(rest);
    }
  }
  const std::size_t part_count = parts.size();
  // Each part to its own, in the order they become free.
  const auto for_each_part = [&](auto&& each) {
    std::atomic<std::size_t> next{0};
    const auto take = [&] {
      for (std::size_t p; (p = next.fetch_add(1)) < part_count;) each(p);
    };
    run_in_parallel(in_parallel, take, take);
  };
  // Room for every line, or for as many rows as the bytes can hold if that is
  // fewer (a row of n columns takes at least n bytes: its delimiters and line
  // end), so that a file of blank lines reserves nothing for them.
  std::vector<std::size_t> part_lines(part_count), part_room(part_count);
  std::vector<std::uint8_t> part_nul(part_count);
  for_each_part([&](std::size_t p) {
    bool nul_found = false;
    part_lines[p] = parts[p].count_remaining(nul_found);
    part_nul[p] = nul_found;
    const std::size_t part_size = parts[p].size() - std::min(parts[p].size(), parts[p].offset());
    part_room[p] = std::min(part_lines[p], (part_size + 1) / column_count + 1) + (p == 0 && headerless ? 1 : 0);
  });
  if (std::find(part_nul.begin(), part_nul.end(), 1) != part_nul.end())
    require_text(bytes, path);  // names the first NUL's offset and line
  // Each part's first row in the columns, and the file's line before its first line.
  std::vector<std::size_t> first_row(part_count), line_before(part_count);
  std::size_t room = 0;
  for (std::size_t p = 0, line = lines.number(); p < part_count; line += part_lines[p], ++p) {
    first_row[p] = room;
    line_before[p] = p == 0 ? 0 : line;  // the first part numbers its lines as the file does
    room += part_room[p];
  }
  require_memory(std::uint64_t(room) * column_count * sizeof(double), where(path),
                 std::to_string(room) + " rows of " + std::to_string(column_count) + " columns");
  std::vector<LargeVector<double>> columns(column_count);
  const auto size_columns = [&](std::size_t from) {
    for (std::size_t c = from; c < column_count; c += 2) {
      reserve_large(columns[c], room);
      columns[c].resize(room);
    }
  };
  run_in_parallel(in_parallel, [&] { size_columns(0); }, [&] { size_columns(1); });
  std::vector<RowParser> parsers;
  parsers.reserve(part_count);
  for (std::size_t p = 0; p < part_count; ++p) parsers.emplace_back(layout, columns, first_row[p], part_room[p]);
  if (headerless) parsers[0].parse(header, header_line);
  // Each part stops at its first bad row; the first one in the file is then
  // parsed again, with its line number, for its error.
  std::vector<std::optional<std::pair<std::string_view, std::size_t>>> bad_rows(part_count);
  for_each_part([&](std::size_t p) { parse_rows(parsers[p], parts[p], &bad_rows[p]); });
  for (std::size_t p = 0; p < part_count; ++p)
    if (bad_rows[p]) {
      RowParser(layout, columns, 0, 1).parse(bad_rows[p]->first, line_before[p] + bad_rows[p]->second);
      throw std::logic_error("a row refused in one pass and read in another");
    }
  // Blank and comment lines leave room after a part's rows: the rows close up.
  RowLines row_lines;
  std::size_t rows_read = 0;
  for (std::size_t p = 0; p < part_count; ++p) {
    const std::size_t rows = parsers[p].rows();
    if (rows_read < first_row[p])
      for (auto& column : columns)
        std::copy(column.begin() + std::ptrdiff_t(first_row[p]), column.begin() + std::ptrdiff_t(first_row[p] + rows),
                  column.begin() + std::ptrdiff_t(rows_read));
    row_lines.add(parsers[p].lines(), line_before[p]);
    rows_read += rows;
  }
  fit_columns(columns, rows_read);
  return {std::move(columns), std::move(row_lines), in_parallel};
}

}  // namespace bcg::acquisition::detail::delimited
