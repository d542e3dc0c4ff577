#pragma once
// What every binding file shares: how arrays cross into the core.

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <vector>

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

void RegisterAxYbAndDk(py::module_& m);
void RegisterPn(py::module_& m);
void RegisterAnalysis(py::module_& m);
void RegisterConvert(py::module_& m);
void RegisterTesting(py::module_& m);

}  // namespace hybridreg::bindings
