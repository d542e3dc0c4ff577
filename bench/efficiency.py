"""How close to the best possible is each estimator? A known-noise ML oracle.

    .venv/bin/python bench/efficiency.py [--trials 40] [--seed 0]

For three noise settings (absolute 0.1 deg / 0.5 mm on A, B and C; the paper's
relative model at 0.5 % and 1 %, ``hybridreg.simulate(noise_percent=...)``),
10 + 10 measurements of a general parallel manipulator, it prints the median
ground-truth errors of X and Z (rotation deg, translation mm) of D-K, PN paper,
PN auto, the default solve_pn (PN ml) and of the oracle below, with each
method's ratio to the oracle.

The oracle
----------
An independent statement of the maximum-likelihood estimate under the true
noise, written here in NumPy/SciPy and sharing no code with the core or with
``tests/reference.py``:

- Unknowns: X, Y, Z and one pose G per lock group (the locked stream's true
  pose: C0 for 'C', B0 for 'B', A0 for 'A').
- Prior residual per locked reading M_j of group G:
  ``p_j = [log(R_M^T R_G), t_G - t_M]``, whitened by the reading's 6x6
  covariance S_M.
- Chain residual per measurement, with G in place of the locked reading:
  ``r_i = [log(R_R^T R_L), t_L - t_R]``, ``L = A X``, ``R = Y B Z C``,
  whitened by ``S_i = sum_s J_s S_s J_s^T`` over the streams s that moved
  (all three for a measurement labelled '').
- Both covariances from the TRUE sensor noise at the TRUE poses; they stay
  fixed, so "re-linearising" here re-centres the local coordinates of the
  poses at the current estimate: three rounds of
  ``scipy.optimize.least_squares``, started at the truth for X, Y, Z and at
  the chordal means of the locked readings for the G.

Conventions (the project's): a pose T = (R, t) is perturbed as
``T (+) (phi, rho) = (R Exp(phi), t + rho)``; a reading M = M_true (+) m with
m ~ N(0, S_M). Both noise models of ``hybridreg.simulate`` are of this form to
first order:

- absolute: ``S = diag(s_r^2 I3, s_t^2 I3)`` (s_r in rad, s_t in mm);
- relative, fraction p of the nominal values: with the nominal rotation
  ``v = theta k``, the noisy angle ``theta + e``, ``e ~ N(0, p^2 theta^2)``,
  and axis ``k + d`` (``d_j ~ N(0, p^2 k_j^2)``) renormalised, the rotation
  vector moves by ``dv = e k + theta P d`` (``P = I - k k^T``), so
  ``cov(dv) = p^2 theta^2 (k k^T + P diag(k_j^2) P)``. Since
  ``Exp(v + dv) = Exp(v) Exp(J_r(v) dv)`` with the right Jacobian
  ``J_r(v) = I - (1 - cos theta) / theta^2 [v]x + (theta - sin theta) /
  theta^3 [v]x^2``, ``S_phi = J_r cov(dv) J_r^T``; translation
  ``S_rho = diag(p^2 t_j^2)``, independent of the rotation.

First-order propagation into the chain residual at a zero residual (the truth),
writing ``u = R_Z t_C + t_Z``:

| reading | d r_rot | d r_trans |
|---|---|---|
| A (+) (phi, rho) | ``R_X^T phi`` | ``-R_A [t_X]x phi + rho`` |
| B (+) (phi, rho) | ``-(R_Z R_C)^T phi`` | ``R_Y R_B [u]x phi - R_Y rho`` |
| C (+) (phi, rho) | ``-phi`` | ``-R_Y R_B R_Z rho`` |

and for the prior residual ``d p = -m``, so its covariance is S_M.
``tests/test_efficiency_oracle.py`` checks these Jacobians against finite
differences and the propagated covariances against Monte Carlo.
"""

from __future__ import annotations

import argparse
import time
import warnings

import hybridreg
import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

LOCKS = ("C", "B", "A")
STREAMS = ("A", "B", "C")
SETTINGS = (
    ("absolute 0.1 deg / 0.5 mm", {"noise_deg": 0.1, "noise_mm": 0.5, "noise_on": "ABC"}),
    ("relative 0.5 %", {"noise_percent": 0.5}),
    ("relative 1 %", {"noise_percent": 1.0}),
)
COLUMNS = ("X rot [deg]", "Z rot [deg]", "X trans [mm]", "Z trans [mm]")
ROUNDS = 3


# --- SO(3) helpers (own code: nothing from hybridreg) -------------------------


def hat(v: np.ndarray) -> np.ndarray:
    """[v]x for a 3-vector or a stack."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def exp_so3(v: np.ndarray) -> np.ndarray:
    return (
        Rotation.from_rotvec(np.asarray(v, dtype=float).reshape(-1, 3))
        .as_matrix()
        .reshape(np.shape(v)[:-1] + (3, 3))
    )


def log_so3(R: np.ndarray) -> np.ndarray:
    return (
        Rotation.from_matrix(np.asarray(R).reshape(-1, 3, 3))
        .as_rotvec()
        .reshape(np.shape(R)[:-2] + (3,))
    )


def right_jacobian(v: np.ndarray) -> np.ndarray:
    """J_r(v) with Exp(v + dv) = Exp(v) Exp(J_r(v) dv) to first order."""
    theta = np.linalg.norm(v)
    K = hat(v)
    if theta < 1e-8:
        return np.eye(3) - 0.5 * K
    return (
        np.eye(3)
        - (1.0 - np.cos(theta)) / theta**2 * K
        + (theta - np.sin(theta)) / theta**3 * K @ K
    )


def rotation_angle_deg(R: np.ndarray) -> float:
    return float(np.degrees(np.linalg.norm(log_so3(R))))


def chordal_mean(T: np.ndarray) -> np.ndarray:
    """Projected mean rotation (SVD, det +1) and mean translation of a stack."""
    U, _, Vt = np.linalg.svd(T[:, :3, :3].mean(axis=0))
    D = np.diag([1.0, 1.0, np.linalg.det(U @ Vt)])
    out = np.eye(4)
    out[:3, :3] = U @ D @ Vt
    out[:3, 3] = T[:, :3, 3].mean(axis=0)
    return out


def oplus(T: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """T (+) (phi, rho) = (R Exp(phi), t + rho), for one pose or a stack."""
    out = np.array(T, dtype=float, copy=True)
    out[..., :3, :3] = T[..., :3, :3] @ exp_so3(delta[..., :3])
    out[..., :3, 3] = T[..., :3, 3] + delta[..., 3:]
    return out


# --- noise models --------------------------------------------------------------


def absolute_covariance(rot_deg: float, trans: float):
    """S(T) for the absolute model: the same for every pose."""
    S = np.diag([np.radians(rot_deg) ** 2] * 3 + [trans**2] * 3)
    return lambda T: S


def relative_covariance(fraction: float):
    """S(T) for the paper's relative model at the nominal pose T (module docstring)."""

    def covariance(T):
        v = log_so3(T[:3, :3])
        theta = np.linalg.norm(v)
        S = np.zeros((6, 6))
        if theta > 1e-12:
            k = v / theta
            P = np.eye(3) - np.outer(k, k)
            cov_v = fraction**2 * theta**2 * (np.outer(k, k) + P @ np.diag(k**2) @ P)
            Jr = right_jacobian(v)
            S[:3, :3] = Jr @ cov_v @ Jr.T
        S[3:, 3:] = np.diag(fraction**2 * T[:3, 3] ** 2)
        return S

    return covariance


def noise_models(settings: dict) -> dict:
    """Stream -> S(T) from a simulation's settings (noise on all three streams)."""
    noise = settings["noise"]
    if noise.get("on") != "ABC":
        raise ValueError("the oracle needs noise on A, B and C (its priors are whitened by it)")
    if noise["model"] == "relative":
        model = relative_covariance(noise["percent"] / 100.0)
    else:
        model = absolute_covariance(noise["deg"], noise["mm"])
    return {s: model for s in STREAMS}


# --- the chain residual and its propagation -------------------------------------


def chain_residual(A, B, C, X, Y, Z) -> np.ndarray:
    """r = [log(R_R^T R_L), t_L - t_R], L = A X, R = Y B Z C; stacks of A, B, C."""
    L = A @ X
    R = Y @ B @ Z @ C
    rot = log_so3(np.swapaxes(R[..., :3, :3], -1, -2) @ L[..., :3, :3])
    return np.concatenate([rot, L[..., :3, 3] - R[..., :3, 3]], axis=-1)


def reading_jacobians(A, B, C, X, Y, Z) -> dict:
    """d r / d(phi, rho) of each reading at a zero residual (table of the docstring)."""
    RA, RB, RC = A[:3, :3], B[:3, :3], C[:3, :3]
    RX, RY, RZ = X[:3, :3], Y[:3, :3], Z[:3, :3]
    u = RZ @ C[:3, 3] + Z[:3, 3]
    J = {s: np.zeros((6, 6)) for s in STREAMS}
    J["A"][:3, :3] = RX.T
    J["A"][3:, :3] = -RA @ hat(X[:3, 3])
    J["A"][3:, 3:] = np.eye(3)
    J["B"][:3, :3] = -(RZ @ RC).T
    J["B"][3:, :3] = RY @ RB @ hat(u)
    J["B"][3:, 3:] = -RY
    J["C"][:3, :3] = -np.eye(3)
    J["C"][3:, 3:] = -RY @ RB @ RZ
    return J


def chain_covariance(A, B, C, X, Y, Z, lock: str, models: dict) -> np.ndarray:
    """S_i = sum over the moving streams of J_s S_s J_s^T, at the given (true) poses."""
    J = reading_jacobians(A, B, C, X, Y, Z)
    poses = {"A": A, "B": B, "C": C}
    S = np.zeros((6, 6))
    for stream in STREAMS:
        if stream != lock:
            S += J[stream] @ models[stream](poses[stream]) @ J[stream].T
    return S


def whitener(S: np.ndarray) -> np.ndarray:
    """W with W S W^T = I (inverse Cholesky factor)."""
    return np.linalg.inv(np.linalg.cholesky(S))


# --- the oracle ------------------------------------------------------------------


class Oracle:
    """Known-noise ML over X, Y, Z and the group poses (module docstring).

    ``true_A``, ``true_B``, ``true_C`` are the noise-free readings (the locked
    stream of a group holds its true pose), ``models`` maps a stream to S(T).
    """

    def __init__(self, A, B, C, fixed, X, Y, Z, true_A, true_B, true_C, models):
        self.readings = {"A": np.asarray(A), "B": np.asarray(B), "C": np.asarray(C)}
        self.fixed = np.asarray(fixed)
        self.groups = [g for g in LOCKS if np.any(self.fixed == g)]
        true = {"A": true_A, "B": true_B, "C": true_C}
        n = len(self.fixed)
        self.chain_w = np.array(
            [
                whitener(
                    chain_covariance(
                        true_A[i], true_B[i], true_C[i], X, Y, Z, self.fixed[i], models
                    )
                )
                for i in range(n)
            ]
        )
        self.prior_w = {
            g: np.array([whitener(models[g](true[g][i])) for i in np.flatnonzero(self.fixed == g)])
            for g in self.groups
        }
        self.start = [X, Y, Z] + [
            chordal_mean(self.readings[g][self.fixed == g]) for g in self.groups
        ]

    def residuals(self, poses) -> np.ndarray:
        X, Y, Z = poses[:3]
        chain = {s: self.readings[s].copy() for s in STREAMS}
        out = []
        for g, G in zip(self.groups, poses[3:]):
            mask = self.fixed == g
            chain[g][mask] = G
            M = self.readings[g][mask]
            prior = np.concatenate(
                [log_so3(np.swapaxes(M[:, :3, :3], 1, 2) @ G[:3, :3]), G[:3, 3] - M[:, :3, 3]],
                axis=1,
            )
            out.append(np.einsum("nij,nj->ni", self.prior_w[g], prior).ravel())
        r = chain_residual(chain["A"], chain["B"], chain["C"], X, Y, Z)
        out.append(np.einsum("nij,nj->ni", self.chain_w, r).ravel())
        return np.concatenate(out)

    def solve(self, keep_groups: bool = False):
        """X, Y, Z (and the group poses after them when keep_groups)."""
        poses = list(self.start)
        for _ in range(ROUNDS):
            base = list(poses)

            def fun(delta, base=base):
                d = delta.reshape(-1, 6)
                return self.residuals([oplus(T, d[k]) for k, T in enumerate(base)])

            fit = least_squares(fun, np.zeros(6 * len(base)), method="lm", xtol=1e-12, ftol=1e-12)
            d = fit.x.reshape(-1, 6)
            poses = [oplus(T, d[k]) for k, T in enumerate(base)]
        return poses if keep_groups else poses[:3]


def true_readings(sim):
    """The noise-free readings of a simulation (the same seed without noise)."""
    s = sim.settings
    clean = hybridreg.simulate(
        s["n_parallel_locked"],
        s["n_serial_locked"],
        s["n_tracker_locked"],
        parallel=s["parallel"],
        seed=s["seed"],
    )
    return clean.A, clean.B, clean.C


def oracle_solve(sim):
    tA, tB, tC = true_readings(sim)
    oracle = Oracle(
        sim.A, sim.B, sim.C, sim.fixed, sim.X, sim.Y, sim.Z, tA, tB, tC, noise_models(sim.settings)
    )
    return oracle.solve()


# --- the comparison ----------------------------------------------------------------


def errors(X, Z, sim):
    return [
        rotation_angle_deg(X[:3, :3].T @ sim.X[:3, :3]),
        rotation_angle_deg(Z[:3, :3].T @ sim.Z[:3, :3]),
        float(np.linalg.norm(X[:3, 3] - sim.X[:3, 3])),
        float(np.linalg.norm(Z[:3, 3] - sim.Z[:3, 3])),
    ]


def solve_ml(sim, noise_model: str = "absolute"):
    """solve_pn with every default (weighting "ml", noise estimated, loss "auto")."""
    return hybridreg.solve(sim.A, sim.B, sim.C, fixed=sim.fixed, noise_model=noise_model)


def estimators(sim) -> dict:
    args = (sim.A, sim.B, sim.C)
    out = {
        "D-K": hybridreg.solve_dk(*args, fixed=sim.fixed),
        "PN paper": hybridreg.solve_pn(*args, fixed=sim.fixed, weighting="paper"),
        "PN auto": hybridreg.solve_pn(*args, fixed=sim.fixed, weighting="auto"),
    }
    out["PN default (ml)"] = solve_ml(sim)
    if sim.settings["noise"]["model"] == "relative":
        out["PN default, noise_model=relative"] = solve_ml(sim, "relative")
    return {name: (reg.X, reg.Z) for name, reg in out.items()}


def run(label: str, kwargs: dict, trials: int, seed: int) -> None:
    table = {}
    began = time.perf_counter()
    for trial in range(trials):
        sim = hybridreg.simulate(seed=seed + trial, **kwargs)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rows = estimators(sim)
        rows["oracle (known noise)"] = tuple(oracle_solve(sim)[0::2])
        for name, (X, Z) in rows.items():
            table.setdefault(name, []).append(errors(X, Z, sim))
    medians = {name: np.median(rows, axis=0) for name, rows in table.items()}
    best = medians["oracle (known noise)"]
    print(
        f"\n{label}: 10 + 10 measurements, general parallel manipulator, {trials} trials "
        f"(seeds {seed}..{seed + trials - 1}), median ground-truth errors "
        f"(ratio to the oracle), {time.perf_counter() - began:.0f} s"
    )
    print("| estimator | " + " | ".join(COLUMNS) + " |")
    print("|---|" + "---|" * len(COLUMNS))
    for name, med in medians.items():
        cells = [f"{v:.3f} ({v / b:.2f}x)" for v, b in zip(med, best)]
        print(f"| {name} | " + " | ".join(cells) + " |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    for label, kwargs in SETTINGS:
        run(label, kwargs, args.trials, args.seed)


if __name__ == "__main__":
    main()
