"""Where a cold build of the C++ core spends its time: CPU seconds per translation unit.

    .venv/bin/python bench/compile_times.py [--jobs 2] [--top 25] [--baseline REV]

Configures a fresh build directory (build/compile-times, removed first) with ccache off,
builds every target with ninja, and prints each compiler call's CPU time (user + system of
the compiler and its children) with the total and the wall time. CPU time is the figure to
compare on a shared machine; wall time depends on the load.

--baseline REV also builds git revision REV (a temporary worktree) at the same time, one job
each, so that both builds see the same machine, and prints the two side by side with their
ratio: this machine's speed drifts by 15 % between runs minutes apart.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _wrap(log: str, command: list) -> int:
    """The compiler launcher: run the command, append its CPU time and object to the log."""
    rc = subprocess.call(command)
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    target = command[command.index("-o") + 1] if "-o" in command else command[-1]
    with open(log, "a") as f:
        f.write(json.dumps({"cpu_s": usage.ru_utime + usage.ru_stime, "target": target}) + "\n")
    return rc


def _cmake_prefix_args() -> list:
    import pybind11

    return [f"-DPython_EXECUTABLE={sys.executable}", f"-Dpybind11_DIR={pybind11.get_cmake_dir()}"]


def _configure(source: Path, build: Path) -> Path:
    shutil.rmtree(build, ignore_errors=True)
    build.mkdir(parents=True)
    log = build / "compile-times.jsonl"
    launcher = f"{sys.executable};{Path(__file__).resolve()};--wrap;{log}"
    subprocess.run(
        ["cmake", "-S", str(source), "-B", str(build), "-G", "Ninja",
         f"-DCMAKE_CXX_COMPILER_LAUNCHER={launcher}", *_cmake_prefix_args()],
        check=True, stdout=subprocess.DEVNULL,
    )  # fmt: skip
    return log


def _times(log: Path) -> dict:
    """CPU seconds per unit, by the unit's source path."""
    rows = [json.loads(line) for line in log.read_text().splitlines()]
    return {r["target"].split(".dir/", 1)[-1].removesuffix(".o"): r["cpu_s"] for r in rows}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--top", type=int, default=25, help="rows to print (0: all)")
    parser.add_argument("--baseline", metavar="REV", help="build this git revision alongside")
    args = parser.parse_args()

    builds = {"this tree": (ROOT, ROOT / "build" / "compile-times")}
    if args.baseline:
        tree = ROOT / "build" / "compile-times-baseline-src"
        git = ["git", "-C", str(ROOT), "worktree"]
        subprocess.run([*git, "remove", "--force", str(tree)], capture_output=True)
        subprocess.run(
            [*git, "add", "--detach", str(tree), args.baseline], check=True, capture_output=True
        )
        builds[args.baseline] = (tree, ROOT / "build" / "compile-times-baseline")
    jobs = 1 if args.baseline else args.jobs
    logs = {name: _configure(source, build) for name, (source, build) in builds.items()}
    start = time.perf_counter()
    running = [
        subprocess.Popen(["ninja", "-C", str(build), f"-j{jobs}"], stdout=subprocess.DEVNULL)
        for _, build in builds.values()
    ]
    if any(p.wait() != 0 for p in running):
        sys.exit("a build failed")
    wall = time.perf_counter() - start
    if args.baseline:
        subprocess.run([*git, "remove", "--force", str(tree)], check=True)

    times = {name: _times(log) for name, log in logs.items()}
    names = list(times)
    units = sorted(set().union(*times.values()), key=lambda u: -times[names[0]].get(u, 0.0))
    print("  ".join(f"{n[:10]:>10}" for n in names) + "  CPU s per unit")
    for unit in units[: args.top or None]:
        print("  ".join(f"{times[n].get(unit, float('nan')):10.1f}" for n in names) + f"  {unit}")
    totals = [sum(times[n].values()) for n in names]
    print("  ".join(f"{t:10.1f}" for t in totals) + "  total CPU")
    if args.baseline:
        print(f"ratio this tree / {args.baseline}: {totals[0] / totals[1]:.2f}")
    print(
        f"wall {wall:.0f} s ({len(builds)} build(s), -j{jobs} each); "
        f"load now {os.getloadavg()[0]:.1f}"
    )


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "--wrap":
        sys.exit(_wrap(sys.argv[2], sys.argv[3:]))
    main()
