"""The C++ package: `cmake --install` of the core, then examples/cpp/ built against it.

The core is built by plain CMake (no Python) into build/cpp-package, kept between runs so that a
rerun recompiles only what changed; the install prefix and the example's build are temporary.
"""

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORE_BUILD = ROOT / "build" / "cpp-package"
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


def configure(cmake, source, build, *definitions):
    ninja = find_tool("ninja")
    generator = ["-G", "Ninja", f"-DCMAKE_MAKE_PROGRAM={ninja}"] if ninja else []
    run(cmake, "-S", source, "-B", build, *generator, "-DCMAKE_BUILD_TYPE=Release", *definitions)
    run(cmake, "--build", build, "--parallel", JOBS)


def test_installed_core_serves_the_cpp_example(tmp_path):
    cmake = find_tool("cmake")
    assert cmake, "cmake is needed to build the C++ package"
    prefix = tmp_path / "prefix"
    configure(cmake, ROOT, CORE_BUILD, "-DHYBRIDREG_PYTHON=OFF")
    run(cmake, "--install", CORE_BUILD, "--prefix", prefix)
    assert (prefix / "include" / "hybridreg" / "dk.hpp").is_file()

    example_build = tmp_path / "example"
    configure(cmake, ROOT / "examples" / "cpp", example_build, f"-DCMAKE_PREFIX_PATH={prefix}")
    output = run(example_build / "register_simulated")
    # The example exits 1 when a method misses the simulated truth; both must have reported.
    assert "D-K: rotation error" in output
    assert "PN: rotation error" in output
