// CSV, TSV and other delimited text: a header row naming the columns, then
// one row per sample; a time column, when there is one, gives the rate.
#include <algorithm>
#include <atomic>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "readers.hpp"
#include "text_fields.hpp"

namespace bcg::acquisition::detail {
namespace {

constexpr char whitespace = ' ';  // the delimiter "runs of spaces and tabs"

// Raw fields of a line, quotes kept: a delimiter inside quotes does not split.
void split_fields(std::string_view line, char delimiter, std::vector<std::string_view>& fields) {
  fields.clear();
  const char* p = line.data();
  const char* const end = p + line.size();
  if (delimiter == whitespace) {
    for (;;) {
      while (p < end && (*p == ' ' || *p == '\t')) ++p;
      if (p == end) return;
      const char* start = p;
      bool quoted = false;
      for (; p < end && (quoted || (*p != ' ' && *p != '\t')); ++p)
        if (*p == '"') quoted = !quoted;
      fields.emplace_back(start, std::size_t(p - start));
    }
  }
  if (!std::memchr(p, '"', line.size())) return split_at(line, delimiter, fields);
  const char* start = p;
  bool quoted = false;
  for (; p < end; ++p) {
    if (*p == '"') {
      quoted = !quoted;
    } else if (*p == delimiter && !quoted) {
      fields.emplace_back(start, std::size_t(p - start));
      start = p + 1;
    }
  }
  fields.emplace_back(start, std::size_t(end - start));
}

bool is_comment(std::string_view line) {
  const auto t = trim(line);
  return !t.empty() && t.front() == '#';
}

// The delimiter that splits the header and the first rows alike into the
// most fields; ties go to tab, then semicolon, then comma, then whitespace.
char sniff_delimiter(std::string_view header, const std::vector<std::string_view>& rows) {
  std::vector<std::string_view> fields;
  char best = 0;
  std::size_t best_count = 1;
  char widest = 0;
  std::size_t widest_count = 1;
  for (const char candidate : {'\t', ';', ',', whitespace}) {
    split_fields(header, candidate, fields);
    const std::size_t count = fields.size();
    bool consistent = true;
    for (auto row : rows) {
      split_fields(row, candidate, fields);
      if (fields.size() != count) consistent = false;
    }
    if (consistent && count > best_count) best = candidate, best_count = count;
    if (candidate != whitespace && count > widest_count) widest = candidate, widest_count = count;
  }
  if (best) return best;
  // No delimiter agrees with every row: the header's own (rows will be
  // reported as ragged), or a single column.
  return widest ? widest : ',';
}

const char* delimiter_name(char delimiter) {
  switch (delimiter) {
    case '\t': return "tab";
    case ';': return "semicolon";
    case ',': return "comma";
    default: return "whitespace";
  }
}

// The unit of a time column's header (`t`, `time`, `time_ms`, `t [ms]`,
// `Time (s)`, `timestamp`), in seconds: 0 when the header names no unit,
// -1 when it is not a time column.
double time_header_unit(std::string_view header) {
  std::string name(trim(header));
  std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  const bool time_word = name.rfind("time", 0) == 0;
  if (!time_word && name.rfind("t", 0) != 0) return -1;
  std::string_view rest = std::string_view(name).substr(time_word ? 4 : 1);
  const auto unit_of = [](std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '_' || s.front() == '-')) s.remove_prefix(1);
    if (s.size() >= 2 && ((s.front() == '[' && s.back() == ']') || (s.front() == '(' && s.back() == ')')))
      s = s.substr(1, s.size() - 2);
    return seconds_per_time_unit(s);
  };
  if (rest.empty()) return 0;
  if (const double unit = unit_of(rest); unit > 0) return unit;
  if (!time_word) return -1;  // "t_core", "temp": not a time column
  // "timestamp_ms", "time of day (s)": the unit, if any, ends the name.
  const auto cut = rest.find_last_of("_[( ");
  if (cut != std::string_view::npos) {
    if (const double unit = unit_of(rest.substr(cut)); unit > 0) return unit;
  }
  return 0;
}

// Name, alias and unit from a header: `acc [g]` and `acc (g)` answer to
// `acc` in g, `acc_y_V` to `acc_y` in V.
void name_from_header(Channel& channel, const std::string& header) {
  const char close = header.empty() ? '\0' : header.back();
  if (close == ']' || close == ')') {
    const auto open = header.rfind(close == ']' ? '[' : '(');
    if (open != std::string::npos) {
      const auto base = trim(std::string_view(header).substr(0, open));
      const auto unit = trim(std::string_view(header).substr(open + 1, header.size() - open - 2));
      if (!base.empty() && !unit.empty()) {
        channel.name = header;
        channel.unit = std::string(unit);
        channel.aliases = {std::string(base)};
        return;
      }
    }
  }
  name_channel(channel, header);
}

// Linear interpolation of every channel onto t0 + k (tn - t0) / (n - 1),
// k = 0 .. n-1: the same number of samples at the mean rate.
void resample_onto_regular_grid(const std::vector<double>& t, std::vector<std::vector<double>*> channels) {
  const std::size_t n = t.size();
  const double span = t.back() - t.front();
  std::vector<std::size_t> left(n);
  std::vector<double> weight(n);
  std::size_t j = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double tk = k + 1 == n ? t.back() : t.front() + span * double(k) / double(n - 1);
    while (j + 2 < n && t[j + 1] <= tk) ++j;
    left[k] = j;
    weight[k] = std::clamp((tk - t[j]) / (t[j + 1] - t[j]), 0.0, 1.0);
  }
  for (auto* x : channels) {
    std::vector<double> y(n);
    for (std::size_t k = 0; k < n; ++k) {
      const double a = (*x)[left[k]], b = (*x)[left[k] + 1];
      y[k] = weight[k] == 0.0 ? a : weight[k] == 1.0 ? b : a + (b - a) * weight[k];
    }
    *x = std::move(y);
  }
}

std::string format_number(const char* format, double value) {
  char text[64];
  std::snprintf(text, sizeof text, format, value);
  return text;
}

std::string time_unit_name(double seconds) {
  if (seconds == 1.0) return "s";
  if (seconds == 1e-3) return "ms";
  if (seconds == 1e-6) return "us";
  if (seconds == 60.0) return "min";
  if (seconds == 3600.0) return "h";
  return format_number("%g", seconds) + " s";
}

double bare_time_unit(const std::string& time_unit) {
  if (time_unit.empty()) return 1.0;
  const double unit = seconds_per_time_unit(time_unit);
  if (!(unit > 0)) fail_usage("--time-unit", "'" + time_unit + "'", "s or ms");
  return unit;
}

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

// What the header settles for every row.
struct RowLayout {
  const std::filesystem::path& path;
  char delimiter;
  bool decimal_comma;
  bool trailing_delimiter;  // "a,b," : every row ends with the delimiter
  std::size_t header_line;
  const std::vector<std::string>& names;  // one per column
  const char* readable_from;              // the file's first byte: fields are read with the bytes before them
};

// The line of each row, stored only once rows stop being consecutive lines.
class RowLines {
 public:
  void add(std::size_t number) {
    if (count_ == 0) {
      first_ = number;
    } else if (!lines_.empty() || number != first_ + count_) {
      if (lines_.empty())
        for (std::size_t i = 0; i < count_; ++i) lines_.push_back(first_ + i);
      lines_.push_back(number);
    }
    ++count_;
  }
  // The consecutive lines first, first + 1, ..., first + count - 1.
  void add_consecutive(std::size_t first, std::size_t count) {
    if (count == 0) return;
    if (consecutive() && (count_ == 0 || first == first_ + count_)) {
      if (count_ == 0) first_ = first;
      count_ += count;
      return;
    }
    for (std::size_t i = 0; i < count; ++i) add(first + i);
  }
  // The lines of `part`, counted from `line_offset`, after these.
  void add(const RowLines& part, std::size_t line_offset) {
    if (part.consecutive() && consecutive() && (count_ == 0 || line_offset + part.first_ == first_ + count_)) {
      if (count_ == 0) first_ = line_offset + part.first_;
      count_ += part.count_;
      return;
    }
    for (std::size_t i = 0; i < part.count_; ++i) add(line_offset + part.line_of_row(i));
  }
  bool consecutive() const { return lines_.empty(); }
  std::size_t line_of_row(std::size_t i) const { return consecutive() ? first_ + i : lines_[i]; }

 private:
  std::size_t count_ = 0;
  std::size_t first_ = 0;
  std::vector<std::size_t> lines_;
};

// Rows parsed in place into rows first_row, first_row + 1, ... of the
// columns (sized beforehand for every line), remembering each row's line.
class RowParser {
 public:
  RowParser(const RowLayout& layout, std::vector<std::vector<double>>& columns, std::size_t first_row,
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

// Runs `beside` on a helper thread while `here` runs on this one, then
// rethrows what `here` threw, else what `beside` threw; one after the
// other on this thread unless `parallel`.
template <typename Here, typename Beside>
void run_in_parallel(bool parallel, Here&& here, Beside&& beside) {
  if (!parallel) {
    here();
    beside();
    return;
  }
  HelperTask beside_task(beside);  // should `here` throw, destroying it waits for `beside`
  here();
  beside_task.get();
}

// The steps between the times t[from - 1], t[from], ..., t[to - 1].
struct StepRange {
  bool increasing = true, missing = false;
  double shortest = INFINITY, longest = 0.0;
  // Of these steps and then `later`'s (which start where these end).
  StepRange and_then(const StepRange& later) const {
    return {increasing && later.increasing, missing || later.missing, std::min(shortest, later.shortest),
            std::max(longest, later.longest)};
  }
};

StepRange step_range(const std::vector<double>& t, std::size_t from, std::size_t to) {
  StepRange range;
  if (from == 0 && to > 0) range.missing = std::isnan(t[0]);
  for (std::size_t i = std::max<std::size_t>(from, 1); i < to; ++i) {
    const double s = t[i] - t[i - 1];
    range.missing |= std::isnan(t[i]);
    range.increasing &= s > 0;
    range.shortest = std::min(range.shortest, s);
    range.longest = std::max(range.longest, s);
  }
  return range;
}

// The columns cut to the rows parsed; their memory too when the rows are
// less than half the room (a double-spaced file), at the cost of a copy.
void fit_columns(std::vector<std::vector<double>>& columns, std::size_t rows) {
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

Recording read_delimited(const std::filesystem::path& path, LoadedText& text, const ReadOptions& options) {
  const std::string_view bytes = text.view();
  // The head is checked now, the rest of a large file in the pass that counts its lines.
  constexpr std::size_t head_checked_first = std::size_t(1) << 16;
  require_text(bytes.substr(0, head_checked_first), path);
  const double bare_unit = bare_time_unit(options.time_unit);

  TextLines lines(bytes);
  std::string_view header;
  std::size_t header_line = 0;
  for (std::string_view line; lines.next(line);) {
    if (is_blank(line) || is_comment(line)) continue;
    header = line;
    header_line = lines.number();
    break;
  }
  if (!header_line) {
    require_text(bytes, path);
    fail_data(where(path), "only blank or '#' comment lines",
              "a header row naming the columns, then rows of samples");
  }

  std::vector<std::string_view> probe_rows;
  {
    TextLines probe = lines;
    for (std::string_view line; probe_rows.size() < 20 && probe.next(line);) {
      if (is_blank(line) || is_comment(line)) continue;
      probe_rows.push_back(line);
    }
    // All that the header's checks read is checked for NUL before them.
    if (probe.offset() > head_checked_first) require_text(bytes.substr(0, probe.offset()), path);
  }
  const char delimiter = sniff_delimiter(header, probe_rows);
  // European spreadsheets separate with ';' because ',' is their decimal point.
  const bool decimal_comma = delimiter == ';';

  std::vector<std::string_view> fields;
  split_fields(header, delimiter, fields);
  bool headerless = true;
  for (auto f : fields) {
    double v = 0.0;
    if (parse_sample(f, decimal_comma, v) != SampleText::number) headerless = false;
  }
  bool trailing_delimiter = false;
  if (!headerless && fields.size() > 1 && trim(fields.back()).empty()) {
    fields.pop_back();  // "a,b," : every row ends with the delimiter
    trailing_delimiter = true;
  }
  const std::size_t column_count = fields.size();
  if (column_count > max_channels)
    fail_data(where(path, header_line), (headerless ? "a first row of " : "a header of ") + std::to_string(column_count) + " columns",
              "at most " + std::to_string(max_channels) + " columns (channels)");

  std::vector<std::string> names(column_count);
  std::map<std::string_view, std::size_t> column_named;  // name -> 1-based column, for duplicates
  for (std::size_t c = 0; c < column_count; ++c) {
    if (headerless) {
      names[c] = c < options.channel_names.size() ? options.channel_names[c] : "ch" + std::to_string(c + 1);
      continue;
    }
    names[c] = header_text(fields[c]);
    if (names[c].empty())
      fail_data(where(path, header_line), "an empty name for column " + std::to_string(c + 1),
                "a name for every column of the header row");
    if (const auto [earlier, unique] = column_named.emplace(names[c], c + 1); !unique)
      fail_data(where(path, header_line),
                "two columns named '" + names[c] + "' (columns " + std::to_string(earlier->second) + " and " +
                    std::to_string(c + 1) + ")",
                "unique column names");
  }
  if (headerless && !options.channel_names.empty() && options.channel_names.size() != column_count)
    fail_usage("--channels", std::to_string(options.channel_names.size()) + " names",
               std::to_string(column_count) + " names, one per column of " + path.string());

  std::size_t time_column = column_count;
  double time_unit = 0.0;  // seconds per unit; 0 until known
  bool time_unit_from_header = false;
  for (std::size_t c = 0; c < column_count && !headerless; ++c) {
    const double unit = time_header_unit(names[c]);
    if (unit < 0) continue;
    time_column = c;
    time_unit_from_header = unit > 0;
    time_unit = unit > 0 ? unit : bare_unit;
    break;
  }
  const bool has_time = time_column < column_count;
  if (column_count == (has_time ? 1u : 0u))
    fail_data(where(path, header_line), "only a time column '" + names[time_column] + "'",
              "at least one signal column beside it");

  // Every row parsed in place into its column, sized first for every line
  // still to come. A large file in parts, which this thread and a helper
  // take in turn as each is free: two fixed halves were often far apart,
  // one half sharing its core with the checksum, or its thread starting late.
  const RowLayout layout{path, delimiter, decimal_comma, trailing_delimiter, header_line, names, bytes.data()};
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
  std::vector<std::vector<double>> columns(column_count);
  const auto size_columns = [&](std::size_t from) {
    for (std::size_t c = from; c < column_count; c += 2) {
      columns[c].reserve(room);
      prepare_fresh_memory(columns[c]);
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
  // The text is read: released now, its pages go back before the checks and
  // the caller allocate, which then tend to get them again rather than new ones.
  text.release();
  const std::size_t rows = columns.front().size();
  if (rows == 0)
    fail_data(where(path, header_line), "a header row and no rows of samples",
              "at least one row of samples below the header");
  const std::size_t first_data_line = row_lines.line_of_row(0);
  const auto line_of_row = [&](std::size_t i) { return row_lines.line_of_row(i); };

  Recording recording;
  recording.source = path;
  recording.format = "csv";
  auto& other = recording.metadata.other;
  other["delimiter"] = delimiter_name(delimiter);
  if (decimal_comma) other["decimal separator"] = "comma or point";

  double rate = 0.0;
  if (has_time) {
    const std::string& time_name = names[time_column];
    std::vector<double> t = std::move(columns[time_column]);
    if (time_unit != 1.0)
      for (double& v : t) v *= time_unit;
    // One pass with no branch to take (in two halves at once where the rows
    // were parsed in parts): the range of the steps, and whether a time is missing.
    StepRange first_steps, second_steps;
    const std::size_t middle = in_parallel ? t.size() / 2 : t.size();
    run_in_parallel(in_parallel, [&] { first_steps = step_range(t, 0, middle); },
                    [&] { second_steps = step_range(t, middle, t.size()); });
    const auto [increasing, missing, shortest, longest] = first_steps.and_then(second_steps);
    for (std::size_t i = 0; missing && i < t.size(); ++i)
      if (std::isnan(t[i]))
        fail_data(where(path, line_of_row(i)),
                  "no time in column " + std::to_string(time_column + 1) + " ('" + time_name + "')",
                  "a time on every row");
    // Steps within 0.98 % of each other are all within 1 % of their median,
    // which is then needed only to tell a rate below 1 Hz, if the longest
    // step is over 1 s. Sorting for it took most of the time of the checks.
    const bool regular_by_range = t.size() >= 2 && increasing && longest <= shortest * 1.0098;
    double median_step_s = NAN;
    const auto step = [&] {
      if (std::isnan(median_step_s)) median_step_s = median_step(t);
      return median_step_s;
    };
    if (!time_unit_from_header && options.time_unit.empty() && !(regular_by_range && longest <= 1.0) &&
        step() > 0 && 1.0 / step() < 1.0)
      fail_usage(where(path, header_line),
                 "a time column '" + time_name + "' whose median step of " + format_number("%.6g", step()) +
                     " s means " + format_number("%.6g", 1.0 / step()) + " Hz if it is in seconds",
                 "a rate of at least 1 Hz: if '" + time_name +
                     "' is in milliseconds, give --time-unit ms (or name the column '" + time_name + "_ms')");
    bool regular = regular_by_range;
    if (!regular_by_range) {
      regular = true;
      for (std::size_t i = 0; i + 1 < t.size() && regular; ++i)
        if (std::abs((t[i + 1] - t[i]) - step()) > 0.01 * step()) regular = false;
    }
    if (increasing && !regular && options.resample_irregular) {
      rate = rate_of_regular_times(t);
      std::vector<std::vector<double>*> signals;
      for (std::size_t c = 0; c < column_count; ++c)
        if (c != time_column) signals.push_back(&columns[c]);
      resample_onto_regular_grid(t, signals);
      other["resampled"] = "irregular time column '" + time_name + "' (steps " +
                           format_number("%.6g", shortest) + " to " + format_number("%.6g", longest) +
                           " s, median " + format_number("%.6g", step()) +
                           " s) interpolated linearly onto a regular grid at the mean rate " +
                           format_number("%.9g", rate) + " Hz";
    } else if (t.size() >= 2 && increasing && regular) {
      rate = rate_of_regular_times(t);  // the checks rate_from_times makes have passed just above
    } else {
      try {
        rate = rate_from_times(t, path, first_data_line, step());
      } catch (const Error& e) {
        // rate_from_times numbers rows as consecutive lines; name the real one.
        const std::string_view at = e.where();
        std::size_t reported = 0;
        if (const auto colon = at.rfind(':'); colon != std::string_view::npos)
          std::from_chars(at.data() + colon + 1, at.data() + at.size(), reported);
        if (row_lines.consecutive() || reported < first_data_line || reported - first_data_line >= rows) throw;
        throw Error(e.kind(), where(path, line_of_row(reported - first_data_line)), e.found(), e.expected());
      }
    }
    other["time column"] = "'" + time_name + "' in " + time_unit_name(time_unit) +
                           (time_unit_from_header ? " (from its header)" : "");
    if (t.front() != 0.0) other["first sample time_s"] = format_number("%.9g", t.front());
  } else if (options.fs_hz) {
    rate = *options.fs_hz;
  } else {
    std::string listed;
    for (const auto& n : names) listed += (listed.empty() ? "'" : ", '") + n + "'";
    fail_usage(where(path, header_line),
               "no time column (a header 't', 'time' or 'time_ms') among " + listed,
               "--fs RATE to give the sample rate in Hz");
  }

  for (std::size_t c = 0; c < column_count; ++c) {
    if (c == time_column) continue;
    Channel channel;
    name_from_header(channel, names[c]);
    channel.rate_hz = rate;
    channel.samples = std::move(columns[c]);
    recording.channels.push_back(std::move(channel));
  }
  drop_ambiguous_aliases(recording.channels);
  return recording;
}

}  // namespace bcg::acquisition::detail
