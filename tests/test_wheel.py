"""The release wheel: `make wheel`, installed into a fresh venv, carries every library it needs.

Slow: it builds the wheel (incremental in build/wheel, and with ccache the objects of the
dev build are cache hits) and installs it with numpy into a new venv: 25 s with build/wheel
current, 45 s in a fresh clone right after `make setup` (2 shared cores; without ccache the
first build compiles the whole core, about 7 min of CPU).
"""

import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent
# The libraries a manylinux wheel may take from the system (PEP 600: glibc's, libstdc++,
# libgcc_s); everything else must come from inside the wheel.
SYSTEM_LIBRARIES = re.compile(
    r"^(linux-vdso|ld-linux[-\w]*|libc|libm|libdl|librt|libpthread|libstdc\+\+|libgcc_s)\.so"
)

pytestmark = pytest.mark.slow


def run(*command, **kwargs):
    done = subprocess.run(command, capture_output=True, text=True, check=False, **kwargs)
    assert done.returncode == 0, (
        f"{' '.join(map(str, command))} exited {done.returncode}\n{done.stdout}\n{done.stderr}"
    )
    return done.stdout


@pytest.fixture(scope="module")
def wheel():
    # Called without the Makefile's variables, so that a nested make starts clean.
    env = {k: v for k, v in os.environ.items() if not k.startswith("MAKE")}
    run("make", "-C", ROOT, "wheel", env=env)
    wheels = sorted((ROOT / "dist").glob("hybridreg-*.whl"))
    assert len(wheels) == 1, wheels
    assert sorted((ROOT / "dist").glob("hybridreg-*.tar.gz")), "make wheel made no sdist"
    return wheels[0]


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory):
    """A fresh venv with only the wheel (and numpy) in it."""
    venv = tmp_path_factory.mktemp("wheel-venv") / "venv"
    run(sys.executable, "-m", "venv", venv)
    run(venv / "bin" / "python", "-m", "pip", "install", "-q", wheel)
    return venv


def test_wheel_is_tagged_manylinux(wheel):
    assert re.search(r"-manylinux_\d+_\d+_x86_64", wheel.name), wheel.name
    shown = run(VENV_BIN / "auditwheel", "show", wheel)
    tag = re.search(r'consistent\s+with\s+the\s+following\s+platform\s+tag:\s*"(\w+)"', shown)
    assert tag and tag.group(1).startswith("manylinux_"), shown


def test_wheel_holds_no_cpp_package(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    assert not [n for n in names if n.endswith((".a", ".hpp", ".cmake"))]


def test_installed_module_resolves_its_libraries_from_the_wheel(installed):
    site = next((installed / "lib").glob("python*/site-packages"))
    (module,) = (site / "hybridreg").glob("_core*.so")
    resolved = run("ldd", module)
    bundled = []
    for line in resolved.splitlines():
        name, _, target = line.strip().partition(" => ")
        name = name.split(" ")[0]
        assert "not found" not in target, resolved
        if SYSTEM_LIBRARIES.match(Path(name).name):
            continue
        path = Path(target.split(" (")[0])
        assert site in path.resolve().parents, f"{name} comes from {path}, not the wheel"
        bundled.append(name)
    # Ceres itself is linked statically; glog is one of the shared libraries it needs.
    assert any(name.startswith("libglog") for name in bundled), resolved


def test_installed_wheel_recovers_a_simulated_truth(installed, tmp_path):
    # Run outside the source tree, so that nothing but the installed wheel can be imported.
    script = (
        "import numpy as np, hybridreg\n"
        "sim = hybridreg.simulate(seed=3, noise_deg=0.0, noise_mm=0.0)\n"
        "reg = hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed)\n"
        "print(hybridreg.__file__)\n"
        "print(max(np.abs(reg.X - sim.X).max(), np.abs(reg.Z - sim.Z).max()))\n"
    )
    out = run(installed / "bin" / "python", "-c", script, cwd=tmp_path).split()
    assert Path(out[0]).is_relative_to(installed), out[0]
    assert float(out[1]) < 1e-6
