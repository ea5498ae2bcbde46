#include "convert.hpp"

#include <Python.h>

#include <filesystem>

namespace bcg::python {
namespace {

template <class Json>
py::object json_to_python(const Json& value) {
  switch (value.type()) {
    case nlohmann::json::value_t::null: return py::none();
    case nlohmann::json::value_t::boolean: return py::bool_(value.template get<bool>());
    case nlohmann::json::value_t::number_integer: return py::int_(value.template get<std::int64_t>());
    case nlohmann::json::value_t::number_unsigned: return py::int_(value.template get<std::uint64_t>());
    case nlohmann::json::value_t::number_float: return py::float_(value.template get<double>());
    case nlohmann::json::value_t::string: return py::str(value.template get_ref<const std::string&>());
    case nlohmann::json::value_t::array: {
      py::list list;
      for (const auto& item : value) list.append(json_to_python(item));
      return list;
    }
    case nlohmann::json::value_t::object: {
      py::dict dict;
      for (auto it = value.begin(); it != value.end(); ++it) dict[py::str(it.key())] = json_to_python(it.value());
      return dict;
    }
    default: return py::none();  // binary and discarded values never come from the libraries
  }
}

// Leaked on purpose: a py::object destroyed after the interpreter has gone would crash at exit.
PyObject* error_type = nullptr;

}  // namespace

py::object to_python(const nlohmann::ordered_json& value) { return json_to_python(value); }
py::object to_python(const nlohmann::json& value) { return json_to_python(value); }

py::array_t<double> owning_array(std::vector<double> values) {
  auto* held = new std::vector<double>(std::move(values));
  py::capsule owner(held, [](void* p) { delete static_cast<std::vector<double>*>(p); });
  return py::array_t<double>({static_cast<py::ssize_t>(held->size())}, {static_cast<py::ssize_t>(sizeof(double))},
                             held->data(), owner);
}

py::array_t<double> view_array(std::span<const double> values, py::handle owner) {
  py::array_t<double> array({static_cast<py::ssize_t>(values.size())}, {static_cast<py::ssize_t>(sizeof(double))},
                            values.data(), owner);
  array.attr("flags").attr("writeable") = false;
  return array;
}

py::dict columns_dict(std::vector<tools::NamedColumn> columns) {
  py::dict dict;
  for (auto& column : columns) dict[py::str(column.name)] = owning_array(std::move(column.values));
  return dict;
}

void set_error_type(py::object type) {
  Py_XDECREF(error_type);
  error_type = type.release().ptr();
}

void register_error_translator() {
  py::register_exception_translator([](std::exception_ptr thrown) {
    auto raise = [](const char* message, const char* kind, const std::string& where, const std::string& found,
                    const std::string& expected) {
      PyObject* type = error_type ? error_type : PyExc_RuntimeError;
      py::object instance = error_type ? py::reinterpret_borrow<py::object>(type)(message, kind, where, found, expected)
                                       : py::reinterpret_borrow<py::object>(type)(message);
      PyErr_SetObject(type, instance.ptr());
    };
    try {
      if (thrown) std::rethrow_exception(thrown);
    } catch (const bcg::Error& e) {
      raise(e.what(), e.kind() == ErrorKind::usage ? "usage" : "bad_data", e.where(), e.found(), e.expected());
    } catch (const std::filesystem::filesystem_error& e) {
      // The command prints these as they are and exits 1: bad data.
      raise(e.what(), "bad_data", e.path1().string(), e.code().message(), "");
    }
  });
}

}  // namespace bcg::python
