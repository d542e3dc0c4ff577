# hybridreg: a static C++ core (Eigen + Ceres), the Python module hybridreg._core and the
# hybridreg-bench binary. Built by scikit-build-core (pyproject.toml); the core and the bench
# also build with plain CMake:
#   cmake -S . -B build/cpp -DHYBRIDREG_PYTHON=OFF && cmake --build build/cpp
cmake_minimum_required(VERSION 3.18)
project(hybridreg VERSION 0.1.0 LANGUAGES CXX)

set(HYBRIDREG_CORE_SOURCES
  cpp/src/se3.cpp
  cpp/src/model.cpp
  cpp/src/residuals.cpp
  cpp/src/ax_yb.cpp
  cpp/src/leading_eigenpair.cpp
  cpp/src/linalg.cpp
  cpp/src/dk.cpp
  cpp/src/consistency.cpp
  cpp/src/hand_eye.cpp
  cpp/src/normal_equations.cpp
  cpp/src/noise.cpp
  cpp/src/pn_solve.cpp
  cpp/src/pn_register.cpp
  cpp/src/pn_cost.cpp
  cpp/src/pn_jacobian.cpp
  cpp/src/batch.cpp
  cpp/src/validate.cpp
  cpp/src/groups.cpp
  cpp/src/convert.cpp
  cpp/src/pipeline_dk.cpp
  cpp/src/pipeline_pn.cpp
  cpp/src/pipeline_analysis.cpp
  cpp/src/simulate.cpp
  cpp/src/uncertainty.cpp
  cpp/src/gauge.cpp
  cpp/src/observability.cpp
  cpp/src/covariance.cpp
  cpp/src/ml.cpp
  cpp/src/ml_cost.cpp
  cpp/src/ml_noise.cpp
  cpp/src/ml_noise_covariance.cpp
  cpp/src/ml_variance.cpp
  cpp/src/ml_whiten.cpp
  cpp/src/ml_problem.cpp
  cpp/src/ml_screen.cpp
  cpp/src/interrupt.cpp
  cpp/src/memory.cpp
)

option(HYBRIDREG_PYTHON "Build the Python module hybridreg._core (needs Python and pybind11)" ON)
option(HYBRIDREG_SANITIZE "Build every target with AddressSanitizer and UBSan" OFF)
option(HYBRIDREG_FUZZ "Build the libFuzzer target hybridreg-fuzz with ASan and UBSan (clang)" OFF)

# Release keeps CMake's -O3: with -O2 the core's D-K pipeline took 19.1-20.0 us at n = 20
# instead of 17.3 us (bench/compare.py), with the same results.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# ccache when installed (tools/bootstrap.sh installs Debian's): recompiling an unchanged file
# (after `make clean`, for `make wheel`, which builds in its own directory, or in another clone:
# the base dir makes the paths inside the source tree relative) is a cache hit.
# -DCMAKE_CXX_COMPILER_LAUNCHER= (empty) turns it off.
find_program(HYBRIDREG_CCACHE ccache)
if(HYBRIDREG_CCACHE AND NOT DEFINED CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER env "CCACHE_BASEDIR=${CMAKE_CURRENT_SOURCE_DIR}"
                                  "${HYBRIDREG_CCACHE}")
endif()

# GCC collects its garbage each time its heap has grown by 30 % or so, and Eigen's templates
# grow it fast. Letting it grow to 4 GB first (our largest unit peaks at 1.2 GB) took the
# compile of ax_yb.cpp from 25.8 to 21.8 s of CPU and pn_bindings.cpp from 26.5 to 24.9 s
# (two compiles each way; peak memory 0.97 -> 1.18 GB and 0.96 -> 1.24 GB).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(--param=ggc-min-expand=1000 --param=ggc-min-heapsize=4000000)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
# No -march=native anywhere: it changes Eigen's alignment against Debian's prebuilt Ceres.

if(HYBRIDREG_SANITIZE)
  # Directory-wide, so the core, the module and the bench all get it. Loading the module into
  # an uninstrumented python needs LD_PRELOAD of libasan (see `make sanitize`).
  # UBSan's null and alignment checks guard every Eigen reference, and full
  # debug info doubles the compile time again: with both, ax_yb.cpp took 320 s
  # to compile against 87 s. -g1 keeps the line tables the reports' stack
  # traces use; ASan still reports a null or misaligned access that faults.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=alignment,null
                      -fno-omit-frame-pointer -g1)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)

if(HYBRIDREG_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "HYBRIDREG_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # Directory-wide, so the core is instrumented (coverage, ASan, UBSan) like the target;
  # UBSan aborts at the first report, which libFuzzer then records as a crash. No
  # comparison tracing (trace-cmp): in Eigen's inner loops it took two thirds of the time.
  # UBSan leaves the system headers (Eigen) out: it made their loops 3x slower than ASan
  # and coverage together; ASan still checks them.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined
                      -fno-sanitize-coverage=trace-cmp
                      -fsanitize-ignorelist=${CMAKE_CURRENT_SOURCE_DIR}/cpp/fuzz/ubsan-ignorelist.txt
                      -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
# Debian's config exports Ceres::ceres as the static libceres.a (glog, SuiteSparse and LAPACK
# stay shared); "Could NOT find METIS" / "no TBB" messages from it are harmless.
find_package(Ceres REQUIRED)
# The batch solvers run on std::thread.
find_package(Threads REQUIRED)

# Warnings for our own code only; Eigen, Ceres and pybind11 come in as imported targets, so
# their headers are system headers and stay quiet.
set(HYBRIDREG_WARNINGS -Wall -Wextra)

# ---- core: everything but Python ------------------------------------------------------------
add_library(hybridreg_core STATIC ${HYBRIDREG_CORE_SOURCES})
# Exported as hybridreg::core; the alias lets a parent project (add_subdirectory) use that name.
add_library(hybridreg::core ALIAS hybridreg_core)
set_target_properties(hybridreg_core PROPERTIES EXPORT_NAME core)
target_include_directories(hybridreg_core PUBLIC
  "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/cpp/include>"
  "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
target_link_libraries(hybridreg_core PUBLIC Ceres::ceres Eigen3::Eigen Threads::Threads)
target_compile_options(hybridreg_core PRIVATE ${HYBRIDREG_WARNINGS})
# Linked into the shared Python module, so it must be PIC.
set_target_properties(hybridreg_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ---- Python module hybridreg._core ---------------------------------------------------------
if(HYBRIDREG_PYTHON)
  # Python first, so pybind11 uses CMake's FindPython (the interpreter scikit-build-core runs).
  find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  # Defined (OFF), so that pybind11_add_module does not add -flto: the module's link then
  # re-optimised the bindings, 22 s of CPU on every rebuild of any core file (the core itself
  # is not LTO-compiled, so it gained nothing there).
  set(CMAKE_INTERPROCEDURAL_OPTIMIZATION OFF)

  # No OPT_SIZE: -Os compiled the bindings in 114 instead of 135 s of CPU
  # (bench/compile_times.py), but made public D-K at n = 20 take 2.6x the core's own time
  # instead of 2.4x (bench/compare.py).
  pybind11_add_module(_core MODULE
    cpp/bindings/module.cpp
    cpp/bindings/dk_bindings.cpp
    cpp/bindings/hand_eye_bindings.cpp
    cpp/bindings/pn_bindings.cpp
    cpp/bindings/analysis_bindings.cpp
    cpp/bindings/convert_bindings.cpp
    cpp/bindings/testing_bindings.cpp
    cpp/bindings/ml_bindings.cpp
    cpp/bindings/interrupt_bindings.cpp)
  target_link_libraries(_core PRIVATE hybridreg_core)
  target_compile_options(_core PRIVATE ${HYBRIDREG_WARNINGS})
  # Keep the symbols of the static libraries (Ceres above all) out of the module's dynamic
  # symbol table; without this it exports ~140 Ceres symbols.
  target_link_options(_core PRIVATE "LINKER:--exclude-libs,ALL")
  install(TARGETS _core DESTINATION hybridreg COMPONENT python)
endif()

# ---- benchmark binary ----------------------------------------------------------------------
add_executable(hybridreg-bench bench/bench.cpp)
target_link_libraries(hybridreg-bench PRIVATE hybridreg_core)
target_compile_options(hybridreg-bench PRIVATE ${HYBRIDREG_WARNINGS})
if(DEFINED SKBUILD_SCRIPTS_DIR)
  # Inside a wheel: next to the console scripts (the venv's bin/).
  set(HYBRIDREG_BENCH_DESTINATION "${SKBUILD_SCRIPTS_DIR}")
else()
  set(HYBRIDREG_BENCH_DESTINATION "${CMAKE_INSTALL_BINDIR}")
endif()
install(TARGETS hybridreg-bench DESTINATION "${HYBRIDREG_BENCH_DESTINATION}" COMPONENT python)

# ---- C++ package: headers, the static core and its CMake config ----------------------------
# For C++ users (examples/cpp/): after `cmake --install`, find_package(hybridreg) gives
# hybridreg::core. Component cpp-package: the Python wheel installs only the component python
# (pyproject.toml), but any build tree, the package's own included, can install the C++
# package with `cmake --install BUILD --component cpp-package --prefix PREFIX`
# (tests/test_cpp_package.py does, from the tree the module was built in).
include(CMakePackageConfigHelpers)
set(HYBRIDREG_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/hybridreg")
install(DIRECTORY cpp/include/hybridreg DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}"
        COMPONENT cpp-package)
install(TARGETS hybridreg_core EXPORT hybridregTargets
        ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT cpp-package)
install(EXPORT hybridregTargets NAMESPACE hybridreg:: DESTINATION "${HYBRIDREG_CMAKE_DIR}"
        COMPONENT cpp-package)
configure_package_config_file(cmake/hybridregConfig.cmake.in
  "${PROJECT_BINARY_DIR}/hybridregConfig.cmake" INSTALL_DESTINATION "${HYBRIDREG_CMAKE_DIR}")
# 0.x: a minor version may break the API.
write_basic_package_version_file("${PROJECT_BINARY_DIR}/hybridregConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/hybridregConfig.cmake"
              "${PROJECT_BINARY_DIR}/hybridregConfigVersion.cmake"
        DESTINATION "${HYBRIDREG_CMAKE_DIR}" COMPONENT cpp-package)

# ---- libFuzzer target (make fuzz) ------------------------------------------------------------
if(HYBRIDREG_FUZZ)
  add_executable(hybridreg-fuzz cpp/fuzz/fuzz_solve.cpp)
  target_link_libraries(hybridreg-fuzz PRIVATE hybridreg_core)
  target_compile_options(hybridreg-fuzz PRIVATE ${HYBRIDREG_WARNINGS})
  target_link_options(hybridreg-fuzz PRIVATE -fsanitize=fuzzer)
endif()
