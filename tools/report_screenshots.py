"""The README's two pictures of the report's 3D view: a good registration and the
same data with the serial robot's poses B_i given inverted.

    .venv/bin/python tools/report_screenshots.py [--out docs]

Writes OUT/report-good.png, OUT/report-inverted.png (the 3D scene as headless
Chromium draws it) and the two HTML reports beside them in a temporary folder.
"""

from __future__ import annotations

import argparse
import io
import os
import sys
import tempfile

import numpy as np

import hybridreg

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import headless  # noqa: E402

PALETTE_COLORS = 128  # the PNGs are stored with a palette: small enough for the repository


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs", help="folder for the PNGs (default docs)")
    args = parser.parse_args()
    from PIL import Image

    sim = hybridreg.simulate(seed=5, noise_deg=0.05, noise_mm=0.2)
    os.makedirs(args.out, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp, headless.Chromium() as browser:
        for name, B in (("good", sim.B), ("inverted", np.linalg.inv(sim.B))):
            reg = hybridreg.solve(sim.A, B, sim.C, fixed=sim.fixed)
            page = os.path.join(tmp, f"{name}.html")
            hybridreg.write_report(reg, sim.A, B, sim.C, page, length_unit="mm",
                                   title=f"hybridreg: {name} data")
            result = browser.open(page, width=1100, elements=("#chain3d",))
            if result.errors or result.requests:
                raise SystemExit(f"{page}: {result.errors + result.requests}")
            image = Image.open(io.BytesIO(result.element_shots["#chain3d"])).convert("RGB")
            path = os.path.join(args.out, f"report-{name}.png")
            image.quantize(PALETTE_COLORS).save(path, optimize=True)
            print(f"{path}: median residual {np.median(reg.translation_residuals):.3g} mm, "
                  f"{np.median(reg.rotation_residuals_deg):.3g} deg")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
