// The one error type of bcg: what was found, what was expected, and where.
//
//   throw bcg::Error(bcg::ErrorKind::bad_data, "rec.csv:12",
//                    "'abc' in column 3", "a number");
//
// what() reads "rec.csv:12: found 'abc' in column 3; expected a number".
// The `bcg` command prints it as one line on stderr and exits with
// exit_code(): 1 for bad data, 2 for wrong usage.
#pragma once

#include <stdexcept>
#include <string>

namespace bcg {

enum class ErrorKind {
  bad_data,  ///< the input is wrong or unusable (exit 1)
  usage,     ///< the command line or config is wrong (exit 2)
};

class Error : public std::runtime_error {
 public:
  Error(ErrorKind kind, std::string where, std::string found, std::string expected)
      : std::runtime_error(compose(where, found, expected)),
        kind_(kind),
        where_(std::move(where)),
        found_(std::move(found)),
        expected_(std::move(expected)) {}

  ErrorKind kind() const noexcept { return kind_; }
  const std::string& where() const noexcept { return where_; }
  const std::string& found() const noexcept { return found_; }
  const std::string& expected() const noexcept { return expected_; }
  int exit_code() const noexcept { return kind_ == ErrorKind::usage ? 2 : 1; }

 private:
  static std::string compose(const std::string& where, const std::string& found,
                             const std::string& expected) {
    std::string message = where.empty() ? std::string() : where + ": ";
    message += "found " + found;
    if (!expected.empty()) message += "; expected " + expected;
    return message;
  }

  ErrorKind kind_;
  std::string where_;
  std::string found_;
  std::string expected_;
};

/// Shorthand for the common case of a bad input file.
[[noreturn]] inline void fail_data(std::string where, std::string found, std::string expected) {
  throw Error(ErrorKind::bad_data, std::move(where), std::move(found), std::move(expected));
}

/// Shorthand for a wrong command line, option or config value.
[[noreturn]] inline void fail_usage(std::string where, std::string found, std::string expected) {
  throw Error(ErrorKind::usage, std::move(where), std::move(found), std::move(expected));
}

}  // namespace bcg
