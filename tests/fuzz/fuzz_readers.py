"""Deep fuzzing of every file reader and of `hybridreg solve`: mutated valid files and
random bytes.

A reader returns measurements that pass the solvers' checks, or raises ValueError; the
command exits 0, 2 (one line on stderr) or 3 (--strict), and leaves no --json file behind
when it does not exit 0.
"""

from __future__ import annotations

import contextlib
import io as _io
import os
import tempfile

import fuzzing
import hybridreg
import numpy as np
import pytest
from hybridreg.cli.app import main
from hypothesis import given
from hypothesis import strategies as st

TOKENS = [
    b"nan",
    b"inf",
    b"-inf",
    b"1e999",
    b"",
    b"-0",
    b"0x10",
    b"1_0",
    b"\xef\xbc\x91",
    b"1e-320",
    b"1e308",
    b"9" * 400,
    b",",
    b" ",
    b"\t",
    b"\n",
    b"\r",
    b"#",
    b'"',
    b"\x00",
    b"\xff",
    b"A",
    b"e",
    b".",
    b"-",
    b"{",
    b"}",
    b"[",
    b"]",
    b"null",
    b"true",
]


def _simulation():
    return hybridreg.simulate(5, 5, seed=1, noise_percent=0.5)


def _valid(kind: str) -> bytes:
    """A valid combined file (csv, npz, json) of a small simulated problem."""
    sim = _simulation()
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, f"d.{kind}")
        hybridreg.save(path, sim.A, sim.B, sim.C, fixed=sim.fixed)
        with open(path, "rb") as handle:
            return handle.read()


def _stream_lines(kind: str, T: np.ndarray, times: np.ndarray) -> bytes:
    from hybridreg.io.rotations import pose_to_translation_quaternion

    t, q = pose_to_translation_quaternion(T)
    t = t / 1000.0  # TUM and ethz are metres
    rows = []
    if kind == "tum":
        rows = [
            f"{s!r} {a[0]!r} {a[1]!r} {a[2]!r} {b[1]!r} {b[2]!r} {b[3]!r} {b[0]!r}"
            for s, a, b in zip(times, t, q)
        ]
        rows.insert(0, "# timestamp tx ty tz qx qy qz qw")
    elif kind == "ethz":
        rows = ["t, x, y, z, q_x, q_y, q_z, q_w"] + [
            f"{s!r}, {a[0]!r}, {a[1]!r}, {a[2]!r}, {b[1]!r}, {b[2]!r}, {b[3]!r}, {b[0]!r}"
            for s, a, b in zip(times, t, q)
        ]
    else:
        rows = ["time_ns,x,y,z,qw,qx,qy,qz"] + [
            f"{int(s * 1e9)},{a[0]!r},{a[1]!r},{a[2]!r},{b[0]!r},{b[1]!r},{b[2]!r},{b[3]!r}"
            for s, a, b in zip(times, t, q)
        ]
    return ("\n".join(rows) + "\n").encode()


def _valid_streams(kind: str):
    sim = _simulation()
    base = 1.7e9 + 2.0 * np.arange(len(sim.fixed))
    return [_stream_lines(kind, T, base + 0.001 * k) for k, T in enumerate((sim.A, sim.B, sim.C))]


# See fuzzing.guarded: the known open-file leak of a refused NPZ, when it is collected later.
pytestmark = pytest.mark.filterwarnings("ignore::ResourceWarning")

VALID = {kind: _valid(kind) for kind in ("csv", "npz", "json")}
VALID_STREAMS = {kind: _valid_streams(kind) for kind in ("tum", "ethz", "columns")}


@st.composite
def mutated(draw, data: bytes):
    """The bytes with a few edits (flips, tokens, deletions, repeats), or random bytes."""
    if draw(st.integers(0, 9)) == 0:
        return draw(st.binary(max_size=2000))
    data = bytearray(data)
    for _ in range(draw(st.integers(1, 4))):
        at = draw(st.integers(0, len(data)))
        how = draw(st.sampled_from(["flip", "token", "delete", "repeat", "truncate"]))
        if how == "flip" and at < len(data):
            data[at] ^= 1 << draw(st.integers(0, 7))
        elif how == "token":
            end = at + draw(st.integers(0, 8))
            data[at:end] = draw(st.sampled_from(TOKENS))
        elif how == "delete":
            del data[at : at + draw(st.integers(1, 64))]
        elif how == "repeat":
            piece = data[at : at + draw(st.integers(1, 200))]
            data[at:at] = piece
        else:
            del data[at:]
    return bytes(data)


def _check_dataset(data) -> None:
    n = len(data)
    assert n >= 1
    for key in "ABC":
        T = getattr(data, key)
        assert T.shape == (n, 4, 4) and T.dtype == np.float64
        assert all(fuzzing.is_rigid(M) for M in T), key
    if data.fixed is not None:
        assert len(data.fixed) == n and set(data.fixed) <= {"A", "B", "C", ""}


def _write(folder: str, name: str, data: bytes) -> str:
    path = os.path.join(folder, name)
    with open(path, "wb") as handle:
        handle.write(data)
    return path


@given(st.sampled_from(["csv", "npz", "json"]), st.data())
def test_load(kind, data):
    content = data.draw(mutated(VALID[kind]))
    with tempfile.TemporaryDirectory() as folder, fuzzing.guarded():
        path = _write(folder, f"d.{kind}", content)
        with fuzzing.refusal_allowed():
            _check_dataset(hybridreg.load(path))


@given(st.sampled_from(["tum", "ethz", "columns"]), st.integers(0, 2), st.data())
def test_load_streams(kind, which, data):
    contents = list(VALID_STREAMS[kind])
    contents[which] = data.draw(mutated(contents[which]))
    with tempfile.TemporaryDirectory() as folder, fuzzing.guarded():
        paths = [
            _write(folder, f"{name}.txt", c)
            for name, c in zip(("tracker", "serial", "parallel"), contents)
        ]
        with fuzzing.refusal_allowed():
            loaded = hybridreg.load_streams(*paths, format=kind)
            _check_dataset(loaded)
            assert np.all(np.diff(loaded.times) > 0)


def _run(argv):
    out, err = _io.StringIO(), _io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


@given(
    st.sampled_from(["csv", "npz", "json", "tum", "ethz", "columns"]),
    st.sampled_from(["dk", "pn"]),
    st.booleans(),
    st.data(),
)
def test_cli_solve(kind, method, strict, data):
    with tempfile.TemporaryDirectory() as folder, fuzzing.guarded():
        out = os.path.join(folder, "out", "result.json")
        os.mkdir(os.path.dirname(out))
        if kind in VALID:
            argv = ["solve", _write(folder, f"d.{kind}", data.draw(mutated(VALID[kind])))]
        else:
            which = data.draw(st.integers(0, 2))
            contents = list(VALID_STREAMS[kind])
            contents[which] = data.draw(mutated(contents[which]))
            argv = ["solve", "--format", kind]
            for name, c in zip(("tracker", "serial", "parallel"), contents):
                argv += [f"--{name}", _write(folder, f"{name}.txt", c)]
        argv += ["--method", method, "--json", out] + (["--strict"] if strict else [])
        code = None
        with fuzzing.refusal_allowed():
            code, _, err = _run(argv)
        written = os.listdir(os.path.dirname(out))
    if code is None:  # a KNOWN finding escaped main()
        return
    assert code in (0, 2, 3), (code, err)
    if code == 0:
        assert written == ["result.json"]
    else:
        assert written == [], written
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("hybridreg: error: "), err
