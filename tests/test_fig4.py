"""Fig. 4's degree axis: exact over the whole plotted range, margins below 0 included."""

from __future__ import annotations

import numpy as np
from hybridreg.study import plots, trials


def test_degree_axis_functions_are_odd_inverse_pairs_below_zero_too():
    r = np.linspace(-2.0, 2.0, 81)
    np.testing.assert_allclose(trials.deg_to_frobenius(trials.frobenius_to_deg(r)), r, atol=1e-12)
    np.testing.assert_allclose(trials.frobenius_to_deg(-r), -trials.frobenius_to_deg(r), atol=1e-12)
    # The reading: a residual of 0.05 is 2.03 deg (not 2.90).
    assert abs(float(trials.frobenius_to_deg(0.05)) - 2.026) < 1e-3


def test_secondary_axis_ticks_sit_where_their_angle_is():
    plt = plots.pyplot()
    fig, ax = plt.subplots()
    ax.boxplot([np.array([0.01, 0.02, 0.05, 0.08])])
    ax.set_ylim(-0.005, 0.1)  # autoscale margins reach below 0
    sec = ax.secondary_yaxis("right", functions=(trials.frobenius_to_deg, trials.deg_to_frobenius))
    fig.canvas.draw()
    to_display = ax.transData.transform
    for tick in sec.get_yticks():
        if not 0.0 <= trials.deg_to_frobenius(tick) <= 0.1:
            continue
        want = to_display([(0.0, float(trials.deg_to_frobenius(tick)))])[0, 1]
        got = sec.transData.transform([(0.0, tick)])[0, 1]
        assert abs(got - want) < 0.5, (tick, got, want)  # half a pixel
    plt.close(fig)
