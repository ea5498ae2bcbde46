// bcg._bcg: the compiled part of the Python package `bcg` (tools/python/bcg/
// holds the interface users call; its docstrings say what each thing is).
// Every call that reads, processes, simulates or fits releases the GIL.
#include "convert.hpp"
#include "handles.hpp"

PYBIND11_MODULE(_bcg, m) {
  namespace py = pybind11;
  m.doc() = "The compiled core of the bcg package; use the functions of bcg itself.";
  m.attr("version") = BCG_VERSION;
  bcg::python::register_error_translator();
  m.def("set_error_type", &bcg::python::set_error_type, py::arg("type"),
        "The exception class raised for every refusal (bcg.Error).");
  bcg::python::add_recording(m);
  bcg::python::add_process(m);
  bcg::python::add_model(m);
  bcg::python::add_analysis(m);
}
