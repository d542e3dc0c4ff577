"""The HTML reports: self-contained, the picture shows a misfit, and they render in a
real browser (headless Chromium) without script errors."""

from __future__ import annotations

import html
import html.parser
import io as stdio
import os
import shutil
import sys

import hybridreg
import numpy as np
import pytest
from hand_eye_data import hand_eye_data
from hybridreg.cli import app as cli
from hybridreg.diagnosis import invert
from hybridreg.report.figures import chain_figure
from hybridreg.report.page import RESIDUALS_ID, SCENE_ID
from hybridreg.study import demo
from hybridreg.study.plots import PLOT_FILES

sys.path.insert(0, os.path.join(os.path.dirname(__file__), os.pardir, "tools"))
import headless  # noqa: E402  (tools/headless.py)

MAX_BYTES = 8 * 1024 * 1024  # small enough to mail, at n = 200
# The picture of a good solve: the two tool frames of each measurement meet
# within this share of the scene's size; with a stream given inverted they lie
# at least SWAPPED_SHARE apart for most measurements where that stream moves.
GOOD_SHARE = 0.01
SWAPPED_SHARE = 0.05
# A rendered picture: grey-level standard deviation above this (0..1 scale), and at
# least AXIS_PIXELS pixels of each axis colour in the 3D scene.
MIN_PIXEL_STD = 0.05
AXIS_PIXELS = 30
AXIS_RGB = ((0xE8, 0x00, 0x0B), (0x00, 0xA0, 0x50), (0x00, 0x40, 0xFF))
COLOR_TOLERANCE = 60


def _chromium_or_skip():
    if shutil.which("chromium") is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed (tools/bootstrap.sh installs it)")
        pytest.skip("chromium is not installed (tools/bootstrap.sh installs it)")


class _References(html.parser.HTMLParser):
    """Every (tag, value) of an attribute of the markup that loads or links something."""

    def __init__(self):
        super().__init__()
        self.refs = []

    def handle_starttag(self, tag, attrs):
        self.refs += [
            (tag, v) for k, v in attrs if k in ("src", "href", "srcset", "data", "action") and v
        ]


def references(path) -> list:
    parser = _References()
    with open(path, encoding="utf-8") as f:
        parser.feed(f.read())
    return parser.refs


def external_references(path) -> list:
    return [r for _, r in references(path) if not (r.startswith("#") or r.startswith("data:"))]


def _solved(sim, invert_b=False):
    B = np.linalg.inv(sim.B) if invert_b else sim.B
    if not invert_b:
        return hybridreg.solve(sim.A, B, sim.C, fixed=sim.fixed, loss="cauchy"), B
    with pytest.warns(hybridreg.UnusableWarning, match="serial stream .B. fits when inverted"):
        return hybridreg.solve(sim.A, B, sim.C, fixed=sim.fixed, loss="cauchy"), B


@pytest.fixture(scope="module")
def sim():
    return hybridreg.simulate(seed=5, noise_deg=0.05, noise_mm=0.2, outliers=1)


@pytest.fixture(scope="module")
def reports(tmp_path_factory, sim):
    """The report of a good solve, of the same data with B given inverted, and of two devices."""
    folder = tmp_path_factory.mktemp("reports")
    out = {}
    for name, inverted in (("good", False), ("inverted", True)):
        reg, B = _solved(sim, inverted)
        out[name] = folder / f"{name}.html"
        hybridreg.write_report(reg, sim.A, B, sim.C, out[name], length_unit="mm")
    data = hand_eye_data(20, 0.05, 0.2, 5)
    out["hand-eye"] = folder / "hand-eye.html"
    reg = hybridreg.solve_hand_eye(data.A, data.B)
    hybridreg.write_report(reg, data.A, data.B, None, out["hand-eye"], length_unit="mm")
    return out


def _gaps(reg, A, B, C, labels):
    """Lengths of the 3D view's misfit segments, and the scene's size."""
    fig = chain_figure(reg, A, B, C, labels, "mm")
    gap = next(t for t in fig["data"] if t["name"].startswith("tool frame: A_i X"))
    xyz = np.array([gap[c] for c in "xyz"], dtype=float).T.reshape(-1, 3, 3)
    lengths = np.linalg.norm(xyz[:, 1] - xyz[:, 0], axis=1)
    points = np.concatenate(
        [
            np.array([t[c] for c in "xyz"], dtype=float).T
            for t in fig["data"]
            if t["type"] == "scatter3d"
        ]
    )
    size = np.max(np.ptp(points[np.all(np.isfinite(points), axis=1)], axis=0))
    return lengths, size


def test_swapped_stream_pulls_the_two_sides_of_the_chain_apart(sim):
    labels = np.asarray(sim.fixed, dtype=object)
    good, B = _solved(sim)
    gaps, size = _gaps(good, sim.A, B, sim.C, labels)
    # The segments are the registration's translation residuals, drawn (rounded).
    np.testing.assert_allclose(gaps, good.translation_residuals, rtol=0, atol=1e-3 * size)
    inliers = np.setdiff1d(np.arange(len(gaps)), good.outliers)
    assert np.all(gaps[inliers] < GOOD_SHARE * size)
    swapped, B_inv = _solved(sim, invert_b=True)
    gaps, size = _gaps(swapped, sim.A, B_inv, sim.C, labels)
    # Where B is locked its inverse is as constant as B and fits; where the serial robot
    # moves (the parallel manipulator locked), the two sides come apart.
    assert np.median(gaps[labels == "C"]) > SWAPPED_SHARE * size


def test_chain_figure_names_every_frame_and_colours_the_groups(sim):
    from hybridreg.report.figures import AXIS_COLORS, GROUP_COLORS, HYBRID

    labels = np.asarray(sim.fixed, dtype=object)
    reg, B = _solved(sim)
    fig = chain_figure(reg, sim.A, B, sim.C, labels, "mm")
    axes = [t for t in fig["data"] if t["name"] in ("x axis", "y axis", "z axis")]
    assert [t["line"]["color"] for t in axes] == list(AXIS_COLORS)
    # 2 big frames + 5 per measurement, each axis a segment of 3 points (start, end, gap).
    assert all(len(t["x"]) == 3 * (2 + len(HYBRID.frames()) * len(labels)) for t in axes)
    origins = {
        t["legendgroup"]: t
        for t in fig["data"]
        if t.get("mode") == "markers" and "legendgroup" in t
    }
    assert sorted(origins) == ["B", "C"]
    assert {origins[k]["marker"]["color"] for k in origins} == {
        GROUP_COLORS["B"],
        GROUP_COLORS["C"],
    }
    assert not set(AXIS_COLORS) & {GROUP_COLORS[k] for k in origins}
    hover = origins["C"]["hovertext"]
    for frame in HYBRID.frames():
        for i in np.flatnonzero(labels == "C"):
            assert f"{frame} frame, measurement {i}<br>" in "".join(hover)


def _gap_lengths(reg, A, B):
    from hybridreg.report.figures import chain_figure
    from hybridreg.report.models import HAND_EYE

    labels = np.full(len(A), "", dtype=object)
    fig = chain_figure(reg, A, B, None, labels, "mm", model=HAND_EYE)
    gap = next(t for t in fig["data"] if t["name"].startswith("flange frame: A_i X vs Y B_i"))
    xyz = np.array([gap[c] for c in "xyz"], dtype=float).T.reshape(-1, 3, 3)
    points = np.concatenate([np.array([t[c] for c in "xyz"], dtype=float).T for t in fig["data"]])
    size = np.max(np.ptp(points[np.all(np.isfinite(points), axis=1)], axis=0))
    return np.linalg.norm(xyz[:, 1] - xyz[:, 0], axis=1), size


def test_the_3d_view_of_two_devices_joins_the_flange_frames_of_both_sides():
    data = hand_eye_data(20, 0.05, 0.2, 6)
    reg = hybridreg.solve_hand_eye(data.A, data.B)
    gaps, size = _gap_lengths(reg, data.A, data.B)
    # A_i X and Y B_i: the segments are the translation residuals (drawn rounded).
    np.testing.assert_allclose(gaps, reg.translation_residuals, rtol=0, atol=1e-3 * size)
    assert np.all(gaps < GOOD_SHARE * size)
    with pytest.warns(hybridreg.UnusableWarning):
        inverted = hybridreg.solve_hand_eye(data.A, invert(data.B))
    gaps, size = _gap_lengths(inverted, data.A, invert(data.B))
    assert np.median(gaps) > SWAPPED_SHARE * size


def test_write_report_tells_two_devices_from_three(tmp_path):
    pytest.importorskip("plotly")
    data = hand_eye_data(10, 0.05, 0.2, 7)
    reg = hybridreg.solve_hand_eye(data.A, data.B)
    path = tmp_path / "r.html"
    with pytest.raises(ValueError, match="C: a hand-eye registration .* pass C=None"):
        hybridreg.write_report(reg, data.A, data.B, np.tile(np.eye(4), (10, 1, 1)), path)
    with pytest.raises(ValueError, match="fixed: a hand-eye registration .* no lock labels"):
        hybridreg.write_report(reg, data.A, data.B, None, path, fixed=["C"] * 10)
    sim = hybridreg.simulate(seed=1)
    three = hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed)
    with pytest.raises(ValueError, match="C is None, but the registration is of three devices"):
        hybridreg.write_report(three, sim.A, sim.B, None, path)
    assert not path.exists()


def test_report_is_one_file_with_plotly_once(reports):
    for path in reports.values():
        text = path.read_text(encoding="utf-8")
        assert external_references(path) == []
        assert text.count("plotly.js v") == 1  # the library's banner: embedded exactly once
        assert f'id="{SCENE_ID}"' in text and f'id="{RESIDUALS_ID}"' in text


def test_report_at_n_200_is_small_enough_to_mail(tmp_path):
    sim = hybridreg.simulate(100, 100, seed=2, noise_deg=0.05, noise_mm=0.2)
    reg = hybridreg.solve(sim.A, sim.B, sim.C, fixed=sim.fixed)
    path = tmp_path / "n200.html"
    hybridreg.write_report(reg, sim.A, sim.B, sim.C, path)
    assert path.stat().st_size <= MAX_BYTES


def test_report_names_what_it_was_given_wrong(sim, tmp_path):
    reg, _ = _solved(sim)
    with pytest.raises(
        ValueError,
        match=r"expected B to have shape \(20, 4, 4\), the "
        r"registration's 20 measurements, got \(19, 4, 4\)",
    ):
        hybridreg.write_report(reg, sim.A, sim.B[:19], sim.C, tmp_path / "r.html")
    with pytest.raises(ValueError, match=r"fixed\[3\]: lock label must be"):
        hybridreg.write_report(
            reg, sim.A, sim.B, sim.C, tmp_path / "r.html", fixed=["C"] * 3 + ["D"] + ["B"] * 16
        )
    assert not (tmp_path / "r.html").exists()


def test_dk_report_says_what_dk_does_not_estimate(sim, tmp_path):
    reg = hybridreg.solve_dk(sim.A, sim.B, sim.C, fixed=sim.fixed)
    path = tmp_path / "dk.html"
    hybridreg.write_report(reg, sim.A, sim.B, sim.C, path)
    text = path.read_text(encoding="utf-8")
    assert "No error bars: the D-K method does not estimate them" in text
    assert "Observability: not analysed by this method" in text


def test_report_lists_the_warnings_and_what_is_undetermined(tmp_path):
    import warnings

    sim = hybridreg.simulate(seed=2, noise_deg=0.05, noise_mm=0.2, parallel="translational")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        reg = hybridreg.solve(sim.A, sim.B, sim.C, fixed=sim.fixed)
    messages = [f"{w.category.__name__}: {w.message}" for w in caught]
    assert any(m.startswith("GaugeWarning") for m in messages)
    path = tmp_path / "triglide.html"
    hybridreg.write_report(reg, sim.A, sim.B, sim.C, path, warnings=messages)
    text = path.read_text(encoding="utf-8")
    for message in messages:
        assert f"warning: {html.escape(message)}</li>" in text
    assert html.escape(reg.observability.unobservable[0].description) in text


def test_cli_solve_report(tmp_path, capsys):
    data = tmp_path / "data.csv"
    assert cli.main(["simulate", "--out", str(data), "--seed", "4", "--noise", "1%"]) == 0
    out = tmp_path / "r.html"
    assert cli.main(["solve", str(data), "--report", str(out)]) == 0
    assert f"Wrote the report to {out}" in capsys.readouterr().out
    assert external_references(out) == []
    assert [p for p in os.listdir(tmp_path) if p.endswith(".tmp")] == []
    assert cli.main(["solve", str(data), "--report", str(tmp_path / "r.txt")]) == 2
    assert "--report: expected a file name ending in .html" in capsys.readouterr().err


def test_cli_without_plotly_says_how_to_get_it(tmp_path, capsys, monkeypatch):
    data = tmp_path / "data.csv"
    assert cli.main(["simulate", "--out", str(data), "--seed", "4"]) == 0
    capsys.readouterr()
    monkeypatch.setitem(sys.modules, "plotly.io", None)  # import plotly.io -> ImportError
    assert cli.main(["solve", str(data), "--report", str(tmp_path / "r.html")]) == 2
    out, err = capsys.readouterr()
    assert out == ""  # refused before solving
    assert err.strip() == (
        "hybridreg: error: the HTML report needs plotly, which is not "
        "installed: pip install 'hybridreg[report]' (or plotly)"
    )


@pytest.fixture(scope="module")
def study_report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("demo")
    demo.run(trials=2, out_dir=str(folder), html=True, stream=stdio.StringIO())
    return folder / demo.REPORT_FILE


def test_demo_report_embeds_the_figures(study_report):
    text = study_report.read_text(encoding="utf-8")
    assert external_references(study_report) == []
    images = [r for tag, r in references(study_report) if tag == "img"]
    assert len(images) == len(PLOT_FILES)
    assert all(r.startswith("data:image/png;base64,") for r in images)
    assert text.count("plotly.js v") == 1
    assert 'id="fig4"' in text and 'id="fig5"' in text and "Table I" in text


# --- in the browser -------------------------------------------------------------


@pytest.fixture(scope="module")
def browser():
    _chromium_or_skip()
    with headless.Chromium() as chromium:
        yield chromium


def _image(png: bytes) -> np.ndarray:
    import matplotlib.image

    return matplotlib.image.imread(stdio.BytesIO(png), format="png")[..., :3]


def _count_color(rgb: np.ndarray, color) -> int:
    distance = np.abs(rgb * 255.0 - np.array(color, dtype=float)).sum(axis=2)
    return int(np.sum(distance < COLOR_TOLERANCE))


def test_browser_checks_catch_errors_and_outside_references(browser, tmp_path):
    page = tmp_path / "bad.html"
    page.write_text(
        '<div class="js-plotly-plot"></div><script src="https://example.org/x.js">'
        '</script><script>document.querySelector("div")._fullLayout = {};'
        "undefinedFunction();</script>"
    )
    result = browser.open(str(page))
    assert any("undefinedFunction" in e for e in result.errors)
    assert result.requests == ["https://example.org/x.js"]


# Slow: a real browser renders WebGL; 10-21 s each on 2 shared cores (pytest --durations).
@pytest.mark.slow
@pytest.mark.parametrize("name", ["good", "inverted", "hand-eye"])
def test_report_renders_in_chromium(browser, reports, name):
    page = browser.open(str(reports[name]), elements=(f"#{SCENE_ID}",))
    assert page.errors == [] and page.requests == []
    plots = {p["id"]: p for p in page.info["plots"]}
    scene = plots[SCENE_ID]
    assert scene["scenes"] == ["scene"] and "scatter3d" in scene["types"]
    assert not scene["no_webgl"] and scene["gl_canvases"]
    assert all(c["webgl"] and c["width"] > 100 for c in scene["gl_canvases"])
    assert "bar" in plots[RESIDUALS_ID]["types"]
    assert _image(page.screenshot).std() > MIN_PIXEL_STD
    rgb = _image(page.element_shots[f"#{SCENE_ID}"])
    assert rgb.std() > MIN_PIXEL_STD
    for color in AXIS_RGB:  # WebGL drew the frames' axes
        assert _count_color(rgb, color) >= AXIS_PIXELS
    _labels_apart(page, "robot base" if name == "hand-eye" else "serial base")


# Slow: 6-11 s on 2 shared cores (pytest --durations).
@pytest.mark.slow
def test_demo_report_renders_in_chromium(browser, study_report):
    page = browser.open(str(study_report))
    assert page.errors == [] and page.requests == []
    plots = {p["id"]: p for p in page.info["plots"]}
    assert plots["fig4"]["types"] == ["box"] and plots["fig5"]["types"] == ["box"]
    assert _image(page.screenshot).std() > MIN_PIXEL_STD


# --- at scale ---------------------------------------------------------------------

BIG_N = 3000
MAX_BYTES_BIG = 4_000_000  # the report of 3000 measurements
# At most this many frames in the 3D view at any n (5 per drawn measurement, plus the
# tracker and the serial base).
MAX_FRAMES = 350


def _frames_drawn(fig) -> int:
    axis = next(t for t in fig["data"] if t["name"] == "x axis")
    return len(axis["x"]) // 3  # a segment per frame: start, end, gap


@pytest.fixture(scope="module")
def big_logs(tmp_path_factory):
    """Three TUM logs (metres) of 1500 + 1500 lock-protocol measurements, 5 outliers."""
    from stream_data import tum_lines

    sim = hybridreg.simulate(1500, 1500, seed=11, noise_deg=0.05, noise_mm=0.2, outliers=5)
    folder = tmp_path_factory.mktemp("big")
    times = 1_700_000_000.0 + 2.0 * np.arange(len(sim.fixed))
    paths = {}
    for name, T in (("tracker", sim.A), ("serial", sim.B), ("parallel", sim.C)):
        metres = np.array(T)
        metres[:, :3, 3] /= 1000.0
        paths[name] = folder / f"{name}.txt"
        paths[name].write_text("\n".join(tum_lines(times, metres)) + "\n")
    return sim, paths


def test_the_3d_view_draws_a_few_hundred_frames_and_the_worst_ones(big_logs):
    from hybridreg.report.figures import drawn_measurements, misfit_score, residual_figure

    sim, _ = big_logs
    reg = hybridreg.solve(sim.A, sim.B, sim.C)
    labels = np.asarray(reg.fixed, dtype=object)
    fig = chain_figure(reg, sim.A, sim.B, sim.C, labels, "mm")
    assert _frames_drawn(fig) <= MAX_FRAMES
    drawn, what = drawn_measurements(reg, labels)
    assert what.startswith(f"{drawn.size} of the {BIG_N} measurements are drawn")
    assert set(np.argsort(-misfit_score(reg))[:10]) <= set(drawn.tolist())
    assert set(reg.outliers) <= set(drawn.tolist())
    for kind in ("B", "C"):  # every lock group, spread over its measurements
        members = np.flatnonzero(labels == kind)
        shown = np.intersect1d(drawn, members)
        assert shown.size >= 10 and np.ptp(shown) > 0.9 * np.ptp(members)
    residuals = residual_figure(reg, labels, "mm")
    bars = [t for t in residuals["data"] if t["type"] == "bar" and t["yaxis"] == "y"]
    assert sorted(sum((t["x"] for t in bars), [])) == list(range(BIG_N))  # every measurement


def test_the_report_of_3000_streamed_measurements(browser, big_logs, tmp_path, capsys):
    import json
    import re

    _, paths = big_logs
    out, out_json = tmp_path / "big.html", tmp_path / "big.json"
    argv = ["solve", "--tracker", paths["tracker"], "--serial", paths["serial"]]
    argv += ["--parallel", paths["parallel"], "--report", out, "--json", out_json]
    assert cli.main([str(a) for a in argv]) == 0, capsys.readouterr().err
    assert out.stat().st_size <= MAX_BYTES_BIG
    assert external_references(out) == []
    text = out.read_text(encoding="utf-8")
    report = json.loads(out_json.read_text())
    assert report["n"] == BIG_N and report["length_unit"] == "m"
    for stream, (deg, length) in report["noise"].items():  # the estimator's own numbers
        assert f"<li>{stream}: {deg:.3g} deg about each axis, {length:.3g} m per component" in text
    assert "length unit" not in re.sub(r"<script.*?</script>", "", text, flags=re.S)
    assert "<title>hybridreg solve tracker.txt, serial.txt, parallel.txt</title>" in text
    page = browser.open(str(out), elements=(f"#{SCENE_ID}",))
    assert page.errors == [] and page.requests == []
    plots = {p["id"]: p for p in page.info["plots"]}
    assert plots[SCENE_ID]["gl_canvases"] and "bar" in plots[RESIDUALS_ID]["types"]
    rgb = _image(page.element_shots[f"#{SCENE_ID}"])
    for color in AXIS_RGB:
        assert _count_color(rgb, color) >= AXIS_PIXELS
    _labels_apart(page)


def _overlap(a, b) -> bool:
    return not (
        a["x"] + a["width"] <= b["x"]
        or b["x"] + b["width"] <= a["x"]
        or a["y"] + a["height"] <= b["y"]
        or b["y"] + b["height"] <= a["y"]
    )


def _labels_apart(page, base: str = "serial base") -> None:
    """The tracker's and the robot base's names: both shown, apart, inside the scene."""
    labels = [a for a in page.info["annotations"] if a["plot"] == SCENE_ID]
    assert sorted(a["text"] for a in labels) == [f"{base} (Y)", "tracker"]
    assert not _overlap(labels[0]["rect"], labels[1]["rect"])
    scene = next(p for p in page.info["plots"] if p["id"] == SCENE_ID)["rect"]
    for label in labels:
        r = label["rect"]
        assert scene["x"] <= r["x"] and r["x"] + r["width"] <= scene["x"] + scene["width"]
        assert scene["y"] <= r["y"] and r["y"] + r["height"] <= scene["y"] + scene["height"]


def test_the_noise_shown_is_the_one_the_cli_prints(tmp_path, sim):
    """ML: the noise per stream (ml.noise); auto: the residuals' sigmas, as the CLI's text."""
    from hybridreg.report.page import describe_noise

    ml = hybridreg.solve(sim.A, sim.B, sim.C, fixed=sim.fixed)
    # sim's outlier pulls the fit without a robust loss: the verdict says so.
    with pytest.warns(hybridreg.UnusableWarning, match="answer_misfit"):
        auto = hybridreg.solve_pn(sim.A, sim.B, sim.C, fixed=sim.fixed, weighting="auto")
    for name, reg in (("ml", ml), ("auto", auto)):
        path = tmp_path / f"{name}.html"
        hybridreg.write_report(reg, sim.A, sim.B, sim.C, path, length_unit="mm")
        text = path.read_text(encoding="utf-8")
        if reg.ml is not None:
            for line in describe_noise(reg.ml.noise_argument(), "mm"):
                assert f"<li>{html.escape(line)}</li>" in text
        else:
            sigma = reg.pn.residual_noise.sigma_trans
            assert f"{sigma:.3g} mm per translation component" in text
    assert ml.ml is not None and auto.ml is None
