#pragma once
// What every binding file shares: how arrays cross into the core.

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "hybridreg/enum_names.hpp"
#include "hybridreg/interrupt.hpp"
#include "hybridreg/validate.hpp"

namespace hybridreg::bindings {

namespace py = pybind11;

// Any float64 array; forcecast + c_style make a C-contiguous float64 copy
// only when the input is not one already. The core checks the shape.
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// A view that stays valid while `array` lives (the GIL may be released).
inline ArrayView View(const Array& array) {
  ArrayView view;
  view.data = array.data();
  view.shape.assign(array.shape(), array.shape() + array.ndim());
  return view;
}

// The lock labels as text, one character per measurement ('A', 'B', 'C' or
// ' '), as the bindings return them.
inline std::string LockText(const std::vector<Lock>& locks) {
  std::string text(locks.size(), ' ');
  for (std::size_t i = 0; i < locks.size(); ++i) text[i] = static_cast<char>(locks[i]);
  return text;
}

// The Python enum `name` of Enum, with the names of the core's table
// (Names(Enum), enum_names.hpp), so that each name is written once.
template <typename Enum>
void BindEnum(py::module_& m, const char* name) {
  py::enum_<Enum> bound(m, name);
  for (const EnumName<Enum>& entry : Names(Enum{})) bound.value(entry.name, entry.value);
}

// While alive, SIGINT also requests the core's interrupt (interrupt_bindings.cpp).
class SigintForwarder {
 public:
  SigintForwarder();
  ~SigintForwarder();
  SigintForwarder(const SigintForwarder&) = delete;
  SigintForwarder& operator=(const SigintForwarder&) = delete;
};

// Raises Python's pending signal (KeyboardInterrupt by default); never returns.
[[noreturn]] void RaiseKeyboardInterrupt();

// Runs solve() with the GIL released and Ctrl-C forwarded to the core; an
// interrupted solve becomes KeyboardInterrupt. A Ctrl-C that Python received
// but had not yet handled when the call began is raised before the solve
// starts: it would otherwise wait for the whole solve.
template <typename Solve>
auto Interruptible(Solve&& solve) -> decltype(solve()) {
  const SigintForwarder forward;
  if (PyErr_CheckSignals() != 0) throw py::error_already_set();
  try {
    py::gil_scoped_release release;
    return solve();
  } catch (const Interrupted&) {
    RaiseKeyboardInterrupt();
  }
}

void RegisterAxYbAndDk(py::module_& m);
void RegisterHandEye(py::module_& m);
void RegisterPn(py::module_& m);
void RegisterAnalysis(py::module_& m);
void RegisterMl(py::module_& m);
void RegisterConvert(py::module_& m);
void RegisterTesting(py::module_& m);

}  // namespace hybridreg::bindings
