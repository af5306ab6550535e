// The private extension module pi2kcca._core. The public API is the pi2kcca package.
#include <pybind11/pybind11.h>

#include <cstring>
#include <exception>
#include <stdexcept>

namespace py = pybind11;

namespace pi2kcca::bindings {
void bind_common(py::module_& m);
void bind_dmp(py::module_& m);
void bind_robots(py::module_& m);
void bind_kcca(py::module_& m);
void bind_cost(py::module_& m);
void bind_pi2(py::module_& m);
void bind_cma(py::module_& m);
void bind_tasks(py::module_& m);
void bind_warm_start(py::module_& m);
void bind_refinement(py::module_& m);
}  // namespace pi2kcca::bindings

namespace {

// A C++ message may quote a user's bytes that are not UTF-8 (a CSV cell, say); pybind11 would
// then raise UnicodeDecodeError in place of the error, which no longer names the file or the
// line. Such a message goes on with those bytes escaped (\x95), as the exception pybind11 would
// have raised; every other exception goes on to the translators after this one.
void translate_non_utf8_messages(std::exception_ptr error) {
  try {
    std::rethrow_exception(error);
  } catch (const py::builtin_exception&) {
    throw;
  } catch (const py::error_already_set&) {
    throw;
  } catch (const std::exception& e) {
    const char* what = e.what();
    const auto size = static_cast<Py_ssize_t>(std::strlen(what));
    if (PyObject* valid = PyUnicode_DecodeUTF8(what, size, "strict")) {
      Py_DECREF(valid);
      throw;
    }
    PyErr_Clear();
    PyObject* type = PyExc_RuntimeError;  // pybind11's mapping of the standard exceptions
    if (dynamic_cast<const std::out_of_range*>(&e))
      type = PyExc_IndexError;
    else if (dynamic_cast<const std::overflow_error*>(&e))
      type = PyExc_OverflowError;
    else if (dynamic_cast<const std::invalid_argument*>(&e) ||
             dynamic_cast<const std::domain_error*>(&e) ||
             dynamic_cast<const std::length_error*>(&e) ||
             dynamic_cast<const std::range_error*>(&e))
      type = PyExc_ValueError;
    else if (dynamic_cast<const std::bad_alloc*>(&e))
      type = PyExc_MemoryError;
    const py::object text =
        py::reinterpret_steal<py::object>(PyUnicode_DecodeUTF8(what, size, "backslashreplace"));
    PyErr_SetObject(type, text.ptr());
  }
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "pi2kcca C++ core (private; import pi2kcca instead)";
  m.attr("__version__") = PI2KCCA_VERSION_STRING;
  // Registered first, so tried last: after the translators of pi2kcca's own exceptions.
  py::register_exception_translator(translate_non_utf8_messages);
  pi2kcca::bindings::bind_common(m);
  pi2kcca::bindings::bind_dmp(m);
  pi2kcca::bindings::bind_robots(m);
  pi2kcca::bindings::bind_kcca(m);
  pi2kcca::bindings::bind_cost(m);
  pi2kcca::bindings::bind_pi2(m);
  pi2kcca::bindings::bind_cma(m);
  pi2kcca::bindings::bind_tasks(m);
  pi2kcca::bindings::bind_warm_start(m);
  pi2kcca::bindings::bind_refinement(m);
}
