// What the HTML reports share: escaping, numbers, tables and one style sheet.
#pragma once

#include <string>
#include <vector>

namespace bcg::compare {

/// Text made safe inside HTML elements and attributes.
std::string escape(const std::string& text);
/// A number through printf's `format`; a dash for NaN or infinity.
std::string number(double v, const char* format = "%.4g");
/// A table; with an all-empty header, rows of name-value pairs without a header row. `row_classes`, when
/// given, is the class attribute of each row (empty: none), e.g. to mark failed rows.
std::string table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows,
                  const std::vector<std::string>& row_classes = {});

extern const char* const page_style;

}  // namespace bcg::compare
