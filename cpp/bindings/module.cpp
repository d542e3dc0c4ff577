// hybridreg._core: the private module over the C++ core, one file per area.
// Every solve takes its option struct, releases the GIL and returns one
// struct; std::invalid_argument from the core becomes ValueError.

#include <glog/logging.h>

#include <cstdlib>

#include "common.hpp"
#include "hybridreg/pipeline.hpp"

PYBIND11_MODULE(_core, m) {
  m.doc() = "C++ core of hybridreg (private; use the hybridreg package).";
  // Quiet glog (Ceres' warnings) unless the user asked for its output.
  if (std::getenv("GLOG_minloglevel") == nullptr) FLAGS_minloglevel = 3;
  // A refusal after warnings: warn as the Python API always did, then raise.
  pybind11::register_exception_translator([](std::exception_ptr error) {
    try {
      if (error) std::rethrow_exception(error);
    } catch (const hybridreg::RefusalAfterWarnings& refusal) {
      const pybind11::module_ errors = pybind11::module_::import("hybridreg.errors");
      for (const hybridreg::Warning& warning : refusal.warnings()) {
        const char* name =
            warning.kind == hybridreg::WarningKind::kGauge ? "GaugeWarning" : "HybridregWarning";
        // -1: the warning became an exception (a warnings filter); it propagates.
        if (PyErr_WarnEx(errors.attr(name).ptr(), warning.message.c_str(), 2) < 0) return;
      }
      PyErr_SetString(PyExc_ValueError, refusal.what());
    }
  });
  namespace b = hybridreg::bindings;
  b::RegisterAxYbAndDk(m);
  b::RegisterHandEye(m);  // after AxYb: its outcome holds AxYbReport
  b::RegisterAnalysis(m);
  b::RegisterMl(m);  // before PN, whose pipeline options hold MlOptions
  b::RegisterPn(m);
  b::RegisterConvert(m);
  pybind11::module_ testing = m.def_submodule("_testing", "Test-only hooks into the core's parts.");
  b::RegisterTesting(testing);
}
