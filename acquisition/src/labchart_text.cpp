// LabChart (ADInstruments) text export. Each block opens with tab-separated
// header lines, one value per channel after the key:
//
//   Interval=      0.001 s
//   ExcelDateTime= 4.3749464322749809e+04  10/11/19 11:08:37.485584
//   TimeFormat=    StartOfBlock
//   DateFormat=
//   ChannelTitle=  acc_y   pulse
//   Range=         2.000 V 10.000 V
//   UnitName=      *       mmHg        ('*': the Range's unit)
//   TopValue=      *       250.0       (the range after a units conversion)
//   BottomValue=   *       -50.0
//
// then rows: the time in the block (left out when exported without time),
// one value per channel, and maybe a comment "#* text" (all channels) or
// "#2 text" (channel 2). A later header section starts a new block whose
// times restart; blocks are concatenated per channel.
#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "readers.hpp"
#include "text_fields.hpp"

namespace bcg::acquisition::detail {
namespace {

constexpr std::string_view header_keys[] = {"Interval=",     "ExcelDateTime=", "TimeFormat=",
                                            "DateFormat=",   "ChannelTitle=",  "Range=",
                                            "UnitName=",     "TopValue=",      "BottomValue="};

bool is_header_key(std::string_view line) {
  for (auto key : header_keys)
    if (line.substr(0, key.size()) == key) return true;
  return false;
}

// "Key=" before any tab, the key made of letters: a header line (known or not).
std::optional<std::string_view> header_key_of(std::string_view line) {
  const auto equals = line.find('=');
  if (equals == 0 || equals == std::string_view::npos) return std::nullopt;
  for (std::size_t i = 0; i < equals; ++i)
    if (!std::isalpha(static_cast<unsigned char>(line[i]))) return std::nullopt;
  return line.substr(0, equals);
}

struct BlockHeader {
  std::size_t line = 0;  // of its first header line
  std::string interval_text;
  std::size_t interval_line = 0;
  std::string excel_date_time;
  std::string time_format;
  std::vector<std::string> titles, ranges, units, tops, bottoms;
  std::size_t titles_line = 0;
  bool empty() const { return line == 0; }
};

// The values after "Key=": tab-separated, trimmed, unquoted; empty ones at the end dropped.
std::vector<std::string> header_values(std::string_view line) {
  std::vector<std::string_view> fields;
  split_at(line.substr(line.find('=') + 1), '\t', fields);
  if (!fields.empty() && trim(fields.front()).empty()) fields.erase(fields.begin());
  std::vector<std::string> values;
  for (auto f : fields) values.push_back(header_text(f));
  while (!values.empty() && values.back().empty()) values.pop_back();
  return values;
}

// A number and what follows it: "2.000 V" -> {2, "V"}, "500.0 mV" -> {500, "mV"}.
std::optional<std::pair<double, std::string>> number_and_unit(std::string_view text) {
  text = trim(text);
  double value = 0.0;
  const auto [stop, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || !std::isfinite(value)) return std::nullopt;
  return std::make_pair(value, std::string(trim(text.substr(std::size_t(stop - text.data())))));
}

// Volts in one `unit`, or 0 for any other unit.
double volts_per(std::string_view unit) {
  if (unit == "V") return 1.0;
  if (unit == "mV") return 1e-3;
  if (unit == "uV" || unit == "\xC2\xB5V") return 1e-6;
  if (unit == "kV") return 1e3;
  return 0.0;
}

// Excel's day count (days since 1899-12-30, fraction = time of day) as ISO 8601.
std::optional<std::string> iso_from_excel_days(double days) {
  // 61 is 1900-03-01, the first day after the 1900-02-29 Excel counts but never was.
  if (!(days >= 61 && days < 2958466)) return std::nullopt;
  constexpr long long us_per_day = 86'400'000'000LL;
  const long long us = std::llround(days * double(us_per_day));
  const long long whole_days = us / us_per_day;
  long long rest = us % us_per_day;
  using namespace std::chrono;
  const year_month_day date{sys_days{year{1899} / December / 30} + std::chrono::days{whole_days}};
  const long long hours = rest / 3'600'000'000LL;
  rest %= 3'600'000'000LL;
  const long long minutes = rest / 60'000'000LL;
  rest %= 60'000'000LL;
  char text[48];
  std::snprintf(text, sizeof text, "%04d-%02u-%02uT%02lld:%02lld:%02lld.%06lld", int(date.year()),
                unsigned(date.month()), unsigned(date.day()), hours, minutes, rest / 1'000'000LL,
                rest % 1'000'000LL);
  return std::string(text);
}

struct ChannelSetup {
  std::string title, unit;
  std::optional<double> range_min, range_max;
};

// A channel's unit and range from one block's header lines.
ChannelSetup setup_of(const BlockHeader& h, std::size_t i) {
  ChannelSetup s;
  const auto at = [i](const std::vector<std::string>& v) { return i < v.size() ? v[i] : std::string(); };
  s.title = at(h.titles);
  const auto range = number_and_unit(at(h.ranges));
  s.unit = at(h.units);
  if (s.unit == "*") s.unit.clear();
  if (s.unit.empty() && range) s.unit = range->second;
  const auto top = number_and_unit(at(h.tops)), bottom = number_and_unit(at(h.bottoms));
  if (top && bottom && top->first != bottom->first) {
    // After a units conversion: the input range's limits, converted.
    s.range_min = std::min(top->first, bottom->first);
    s.range_max = std::max(top->first, bottom->first);
  } else if (range && range->first > 0) {
    double scale = 0.0;
    if (range->second == s.unit)
      scale = 1.0;
    else if (volts_per(range->second) > 0 && volts_per(s.unit) > 0)
      scale = volts_per(range->second) / volts_per(s.unit);
    if (scale > 0) s.range_min = -range->first * scale, s.range_max = range->first * scale;
  }
  return s;
}

std::string format_number(const char* format, double value) {
  char text[64];
  std::snprintf(text, sizeof text, format, value);
  return text;
}

class LabChartReader {
 public:
  LabChartReader(const std::filesystem::path& path, const ReadOptions& options)
      : path_(path), options_(options) {}

  Recording read(const LoadedText& text) {
    const std::string_view bytes = text.view();
    require_text(bytes, path_);
    TextLines lines(bytes);
    std::size_t header_lines = 0;
    for (std::string_view line; lines.next(line);) {
      if (is_blank(line)) continue;
      if (header_key_of(line)) {
        if (in_data_) end_block();
        take_header_line(line, lines.number());
        ++header_lines;
        continue;
      }
      if (!in_data_ && trim(line).front() == '#') {
        // A comment before a block's first sample.
        split_at(line, '\t', fields_);
        comment_field_ = 0;
        add_comment(channels_.empty() ? 0 : channels_.front().samples.size());
        continue;
      }
      if (!in_data_) begin_block(line, lines.number(), bytes.size() - lines.offset());
      data_row(line, lines.number());
    }
    if (in_data_) end_block();
    if (blocks_ == 0)
      fail_data(where(path_, lines.number()),
                std::to_string(header_lines) + " header line(s) and no rows of samples",
                "rows of samples after the Interval=, ChannelTitle= ... lines");
    return finish();
  }

 private:
  void take_header_line(std::string_view line, std::size_t number) {
    if (header_.empty()) header_.line = number;
    const auto key = *header_key_of(line);
    const auto values = header_values(line);
    const auto first = values.empty() ? std::string() : values.front();
    if (key == "Interval") header_.interval_text = first, header_.interval_line = number;
    else if (key == "ExcelDateTime") header_.excel_date_time = first;
    else if (key == "TimeFormat") header_.time_format = first;
    else if (key == "ChannelTitle") header_.titles = values, header_.titles_line = number;
    else if (key == "Range") header_.ranges = values;
    else if (key == "UnitName") header_.units = values;
    else if (key == "TopValue") header_.tops = values;
    else if (key == "BottomValue") header_.bottoms = values;
    if (key == "ExcelDateTime" && values.size() > 1 && blocks_ == 0) date_text_ = values[1];
  }

  // The first data row of a block settles its layout.
  void begin_block(std::string_view first_row, std::size_t number, std::size_t bytes_left) {
    split_at(first_row, '\t', fields_);
    const std::size_t numeric = numeric_fields(1);
    std::size_t count = header_.titles.empty() ? (channels_.empty() ? numeric - (numeric > 1 ? 1 : 0)
                                                                    : channels_.size())
                                               : header_.titles.size();
    if (count == 0)
      fail_data(where(path_, number), "a row with no values", "a time and one value per channel");
    if (count > max_channels)
      fail_data(where(path_, header_.titles.empty() ? number : header_.titles_line),
                std::to_string(count) + " channels", "at most " + std::to_string(max_channels) + " channels");
    if (!channels_.empty() && count != channels_.size())
      fail_data(where(path_, header_.titles_line ? header_.titles_line : number),
                std::to_string(count) + " channels in block " + std::to_string(blocks_ + 1),
                std::to_string(channels_.size()) + " channels, as in block 1");
    // LabChart exports the time first unless told not to; a block without
    // titles is laid out as the one before it.
    if (header_.titles.empty())
      has_time_ = channels_.empty() ? numeric > 1 : has_time_;
    else
      has_time_ = numeric == count + 1;
    if (has_time_ && numeric != count + 1)
      fail_data(where(path_, number), "a row of " + std::to_string(numeric) + " values",
                std::to_string(count + 1) + " (the time and " + std::to_string(count) + " channels)");
    if (!has_time_ && numeric != count)
      fail_data(where(path_, number), "a row of " + std::to_string(numeric) + " values",
                std::to_string(count + 1) + " (the time and " + std::to_string(count) +
                    " channels) or " + std::to_string(count) + " (exported without time)");
    block_rate(number);
    block_setup(count);
    if (channels_.empty()) {
      channels_.resize(count);
      const double rows = double(bytes_left) / double(first_row.size() + 1);
      const std::size_t reserve_rows = std::size_t(rows * 1.05) + 16;
      require_memory(std::uint64_t(reserve_rows) * count * sizeof(double), where(path_),
                     "about " + std::to_string(reserve_rows) + " rows of " + std::to_string(count) + " channels");
      for (auto& c : channels_) {
        reserve_large(c.samples, reserve_rows);
      }
    } else {
      for (auto& c : channels_) c.block_starts.push_back(c.samples.size());
    }
    if (blocks_ == 0) first_titles_line_ = header_.titles_line ? header_.titles_line : number;
    block_first_line_ = number;
    block_times_.clear();
    in_data_ = true;
  }

  // Fields before the comment (the first starting with '#'), less empty
  // ones a trailing tab leaves beyond `expected`.
  std::size_t numeric_fields(std::size_t expected) {
    comment_field_ = fields_.size();
    for (std::size_t i = 0; i < fields_.size(); ++i) {
      const auto t = trim(fields_[i]);
      if (!t.empty() && t.front() == '#') {
        comment_field_ = i;
        break;
      }
    }
    std::size_t n = comment_field_;
    while (n > expected && trim(fields_[n - 1]).empty()) --n;
    return n;
  }

  void block_rate(std::size_t number) {
    if (header_.interval_text.empty()) {
      interval_line_ = number;
      return;
    }
    const auto interval = number_and_unit(header_.interval_text);
    const double unit = interval ? seconds_per_time_unit(interval->second.empty() ? "s" : interval->second) : 0.0;
    if (!interval || !(interval->first > 0) || !(unit > 0))
      fail_data(where(path_, header_.interval_line), "Interval= '" + header_.interval_text + "'",
                "a positive sample interval with its unit (s, ms, us, min, hr)");
    const double rate = 1.0 / (interval->first * unit);
    if (rate_ > 0 && std::abs(rate - rate_) > 1e-9 * rate_)
      fail_data(where(path_, header_.interval_line),
                "a sample interval of " + header_.interval_text + " in block " + std::to_string(blocks_ + 1),
                "the interval of block 1 (" + format_number("%.9g", 1.0 / rate_) +
                    " s): a channel has one rate");
    rate_ = rate;
  }

  void block_setup(std::size_t count) {
    setups_.resize(count);
    for (std::size_t i = 0; i < count; ++i) {
      ChannelSetup s = setup_of(header_, i);
      if (s.title.empty()) {
        s.title = !setups_[i].title.empty()                ? setups_[i].title
                  : i < options_.channel_names.size() ? options_.channel_names[i]
                                                      : "Channel " + std::to_string(i + 1);
      }
      if (blocks_ == 0) {
        setups_[i] = s;
        continue;
      }
      auto& kept = setups_[i];
      const auto line = header_.titles_line ? header_.titles_line : header_.line;
      if (!header_.titles.empty() && s.title != kept.title)
        fail_data(where(path_, line),
                  "channel " + std::to_string(i + 1) + " titled '" + s.title + "' in block " +
                      std::to_string(blocks_ + 1),
                  "the same channels in every block ('" + kept.title + "' in block 1)");
      if (!header_.units.empty() || !header_.ranges.empty()) {
        if (s.unit != kept.unit)
          fail_data(where(path_, line),
                    "channel '" + kept.title + "' in " + (s.unit.empty() ? "no unit" : s.unit) + " in block " +
                        std::to_string(blocks_ + 1),
                    "the unit of block 1 (" + (kept.unit.empty() ? "none" : kept.unit) + ")");
        if (s.range_min != kept.range_min || s.range_max != kept.range_max) range_changed_[i] = true;
      }
    }
    range_changed_.resize(count, false);
  }

  void data_row(std::string_view line, std::size_t number) {
    split_at(line, '\t', fields_);
    const std::size_t first_value = has_time_ ? 1 : 0;
    const std::size_t expected = channels_.size() + first_value;
    const std::size_t numeric = numeric_fields(expected);
    const std::size_t position = channels_.front().samples.size();
    if (comment_field_ < fields_.size()) add_comment(position);
    if (numeric < expected && comment_field_ < fields_.size() && numeric <= first_value) return;  // a comment alone
    if (numeric != expected)
      fail_data(where(path_, number), "a row of " + std::to_string(numeric) + " values",
                std::to_string(expected) + (has_time_ ? " (the time and " : " (") +
                    std::to_string(channels_.size()) + " channels), as on line " +
                    std::to_string(block_first_line_));
    if (has_time_) {
      double t = 0.0;
      const auto kind = parse_sample(fields_[0], false, t);
      // TimeFormat=TimeOfDay writes clock times: the rate comes from Interval=.
      const bool clock = trim(fields_[0]).find(':') != std::string_view::npos;
      if (kind != SampleText::number && !clock)
        fail_data(where(path_, number), quoted_for_message(trim(fields_[0])) + " in column 1 (time)",
                  "a time in seconds");
      if (rate_ == 0 && blocks_ == 0) {
        if (clock)
          fail_data(where(path_, number), "clock times and no Interval= line", "an Interval= header line");
        block_times_.push_back(t);
      }
    }
    for (std::size_t c = 0; c < channels_.size(); ++c) {
      const auto field = fields_[c + first_value];
      // LabChart writes '*' where a channel has no value.
      const double v = trim(field) == "*" ? std::nan("")
                                          : sample_or_fail(field, false, path_, number, c + first_value + 1,
                                                           setups_[c].title);
      channels_[c].samples.push_back(v);
    }
  }

  void add_comment(std::size_t position) {
    std::string text = std::string(trim(fields_[comment_field_]));
    for (std::size_t i = comment_field_ + 1; i < fields_.size(); ++i) {
      text += '\t';
      text.append(fields_[i]);
    }
    std::string_view t = trim(text);
    t.remove_prefix(1);  // '#'
    Comment comment;
    if (!t.empty() && t.front() == '*') {
      t.remove_prefix(1);
    } else {
      std::size_t channel = 0;
      const auto [stop, ec] = std::from_chars(t.data(), t.data() + t.size(), channel);
      if (ec == std::errc() && channel >= 1 && channel <= channels_.size()) {
        comment.channel = setups_[channel - 1].title;
        t.remove_prefix(std::size_t(stop - t.data()));
      }
    }
    comment.text = header_text(t);
    comment_samples_.push_back(position);
    comments_.push_back(std::move(comment));
  }

  void end_block() {
    if (blocks_ == 0 && rate_ == 0) {
      if (has_time_ && block_times_.size() >= 2)
        rate_ = rate_from_times(block_times_, path_, block_first_line_);
      else if (options_.fs_hz)
        rate_ = *options_.fs_hz;
      else
        fail_usage(where(path_, interval_line_), "no Interval= line and no time column",
                   "--fs RATE to give the sample rate in Hz");
    }
    const auto days = number_and_unit(header_.excel_date_time);
    const auto start = days ? iso_from_excel_days(days->first) : std::nullopt;
    if (blocks_ == 0)
      start_time_ = start;
    else if (start)
      block_start_times_.emplace_back(blocks_ + 1, *start);
    if (!header_.time_format.empty()) time_format_ = header_.time_format;
    ++blocks_;
    in_data_ = false;
    header_ = BlockHeader{};
  }

  Recording finish() {
    Recording recording;
    recording.source = path_;
    recording.format = "labchart-text";
    std::string changing_range;
    for (std::size_t i = 0; i < channels_.size(); ++i) {
      auto& c = channels_[i];
      name_channel(c, setups_[i].title);
      if (!setups_[i].unit.empty()) c.unit = setups_[i].unit;
      c.rate_hz = rate_;
      if (range_changed_[i])
        changing_range += (changing_range.empty() ? "" : ", ") + c.name;
      else
        c.range_min = setups_[i].range_min, c.range_max = setups_[i].range_max;
      for (std::size_t j = 0; j < i; ++j)
        if (channels_[j].name == c.name)
          fail_data(where(path_, first_titles_line_),
                    "two channels titled '" + c.name + "' (channels " + std::to_string(j + 1) + " and " +
                        std::to_string(i + 1) + ")",
                    "unique channel titles");
    }
    drop_ambiguous_aliases(channels_);
    recording.channels = std::move(channels_);
    auto& meta = recording.metadata;
    meta.start_time = start_time_;
    if (!date_text_.empty()) meta.other["ExcelDateTime text"] = date_text_;
    if (!time_format_.empty()) meta.other["TimeFormat"] = time_format_;
    meta.other["blocks"] = std::to_string(blocks_);
    for (const auto& [block, start] : block_start_times_)
      meta.other["start of block " + std::to_string(block)] = start;
    if (!changing_range.empty())
      meta.other["range"] = "changes between blocks for " + changing_range + ": not used for clipping";
    // Comments sit at the sample where they were typed, in the concatenated blocks.
    for (std::size_t i = 0; i < comments_.size(); ++i) comments_[i].time_s = double(comment_samples_[i]) / rate_;
    meta.comments = std::move(comments_);
    return recording;
  }

  const std::filesystem::path& path_;
  const ReadOptions& options_;
  BlockHeader header_;
  std::vector<std::string_view> fields_;
  std::size_t comment_field_ = 0;
  bool in_data_ = false;
  bool has_time_ = false;
  std::size_t blocks_ = 0;
  std::size_t block_first_line_ = 0;
  std::size_t interval_line_ = 0;
  std::size_t first_titles_line_ = 0;
  double rate_ = 0.0;
  std::vector<double> block_times_;
  std::vector<Channel> channels_;
  std::vector<ChannelSetup> setups_;
  std::vector<bool> range_changed_;
  std::vector<Comment> comments_;
  std::vector<std::size_t> comment_samples_;
  std::optional<std::string> start_time_;
  std::string date_text_, time_format_;
  std::vector<std::pair<std::size_t, std::string>> block_start_times_;
};

}  // namespace

bool looks_like_labchart_text(std::string_view head) {
  TextLines lines(head);
  for (std::string_view line; lines.next(line);) {
    if (is_blank(line)) continue;
    return is_header_key(line);
  }
  return false;
}

Recording read_labchart_text(const std::filesystem::path& path, LoadedText& text, const ReadOptions& options) {
  return LabChartReader(path, options).read(text);
}

}  // namespace bcg::acquisition::detail
