"""The C++ package: `cmake --install` of the core, then examples/cpp/ built against it.

The core comes from the build tree that this interpreter's hybridreg._core was built in (the
Makefile's build/<wheel tag>): it is already compiled, so the test installs its component
cpp-package into a temporary prefix and compiles only the example. Without such a tree (e.g.
hybridreg installed from a wheel) the core is built by plain CMake into build/cpp-package,
kept between runs so that a rerun recompiles only what changed.
"""

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FALLBACK_BUILD = ROOT / "build" / "cpp-package"
JOBS = "2"


def find_tool(name):
    """The venv's copy (the Makefile installs ninja, and cmake if needed, there), else PATH."""
    local = Path(sys.executable).parent / name
    return str(local) if local.is_file() else shutil.which(name)


def run(*command):
    """Runs a build step; on failure the assertion shows its output."""
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    assert done.returncode == 0, (
        f"{' '.join(map(str, command))} exited {done.returncode}\n{done.stdout}\n{done.stderr}"
    )
    return done.stdout


def cache_entries(build):
    entries = {}
    for line in (build / "CMakeCache.txt").read_text().splitlines():
        name, sep, value = line.partition("=")
        if sep and not line.startswith(("#", "//")):
            entries[name.split(":")[0]] = value
    return entries


def module_build_tree():
    """The uninstrumented build tree of this source tree whose Python is this interpreter."""
    for cache in sorted(ROOT.glob("build/*/CMakeCache.txt")):
        entries = cache_entries(cache.parent)
        if (
            Path(entries.get("CMAKE_HOME_DIRECTORY", "")) == ROOT
            and entries.get("Python_EXECUTABLE") == sys.executable
            and entries.get("HYBRIDREG_SANITIZE") == "OFF"
            and entries.get("HYBRIDREG_FUZZ") == "OFF"
        ):
            return cache.parent
    return None


def configure(cmake, source, build, *definitions):
    ninja = find_tool("ninja")
    generator = ["-G", "Ninja", f"-DCMAKE_MAKE_PROGRAM={ninja}"] if ninja else []
    run(cmake, "-S", source, "-B", build, *generator, "-DCMAKE_BUILD_TYPE=Release", *definitions)


def test_installed_core_serves_the_cpp_example(tmp_path):
    cmake = find_tool("cmake")
    assert cmake, "cmake is needed to build the C++ package"
    core_build = module_build_tree()
    if core_build is None:
        core_build = FALLBACK_BUILD
        configure(cmake, ROOT, core_build, "-DHYBRIDREG_PYTHON=OFF")
    # A no-op when the core is current (make test builds it first).
    run(cmake, "--build", core_build, "--target", "hybridreg_core", "--parallel", JOBS)
    prefix = tmp_path / "prefix"
    run(cmake, "--install", core_build, "--component", "cpp-package", "--prefix", prefix)
    assert (prefix / "include" / "hybridreg" / "dk.hpp").is_file()

    example_build = tmp_path / "example"
    configure(cmake, ROOT / "examples" / "cpp", example_build, f"-DCMAKE_PREFIX_PATH={prefix}")
    run(cmake, "--build", example_build, "--parallel", JOBS)
    output = run(example_build / "register_simulated")
    # The example exits 1 when a method misses the simulated truth; both must have reported.
    assert "D-K: rotation error" in output
    assert "PN: rotation error" in output
