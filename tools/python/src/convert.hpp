// Values of the libraries as Python objects: JSON as dicts and lists, series
// as numpy arrays, bcg::Error as the package's bcg.Error.
#pragma once

#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "bcg/error.hpp"
#include "model_options.hpp"

namespace bcg::python {
namespace py = pybind11;

/// A JSON value as Python's json module would read it (ints stay ints).
py::object to_python(const nlohmann::ordered_json& value);
py::object to_python(const nlohmann::json& value);

/// The vector's values as a numpy array that owns them (moved, not copied).
py::array_t<double> owning_array(std::vector<double> values);

/// A read-only numpy array over memory that `owner` keeps alive (no copy).
py::array_t<double> view_array(std::span<const double> values, py::handle owner);

/// {name: array} in the columns' order.
py::dict columns_dict(std::vector<tools::NamedColumn> columns);

/// The exception type raised for a bcg::Error (the package's bcg.Error,
/// given at import); RuntimeError until then.
void set_error_type(py::object type);
/// Translates bcg::Error into it, carrying kind, where, found, expected.
void register_error_translator();

/// A refusal of an argument that only the Python interface has.
[[noreturn]] inline void fail_argument(std::string where, std::string found, std::string expected) {
  fail_usage(std::move(where), std::move(found), std::move(expected));
}

}  // namespace bcg::python
