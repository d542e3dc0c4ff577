"""Independent pure-NumPy implementation of the closed-form solvers.

This module never imports ``hybridreg._core``: it is the check the C++ core is
compared against, so it restates every algorithm from the paper directly and
shares no code with the C++ path. Inputs are assumed valid (the public API
validates them); arrays are ``(n, 4, 4)`` float64.

Conventions are the README's: ``vec`` is row-major (the paper's
``Vec(R) = [r1 ... r9]``), so ``vec(M N P) = (M kron P^T) vec(N)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Relative eigenvalue below which a direction of a Jacobi-scaled normal matrix
# counts as undetermined; it is dropped (minimum-norm solution) and reported.
RANK_TOLERANCE = 1e-5
# Li's raw rotation blocks are trusted when their smallest singular value is at
# least this fraction of the largest (1 for a perfect rotation).
LI_MIN_SINGULAR_RATIO = 0.5
# Shah's Kronecker sum determines the rotation when its two leading singular
# values differ by at least this fraction of the largest.
SHAH_MIN_GAP = 1e-4
# Costs closer than COST_TIE_TOLERANCE * (cost + n) tie; the first candidate wins.
COST_TIE_TOLERANCE = 1e-12


@dataclass(frozen=True)
class AxYbSolution:
    X: np.ndarray
    Y: np.ndarray
    method: str  # "li" or "shah"
    li_singular_values: np.ndarray  # raw R_X block (3), raw R_Y block (3)
    shah_gap: float  # (s1 - s2) / s1 of the Kronecker sum
    rank_deficiency: int  # directions dropped from the translation solve
    cost: float  # dimensionless sub-problem cost, see subproblem_cost
    li_reliable: bool
    shah_reliable: bool


def project_to_rotation(M: np.ndarray) -> np.ndarray:
    """Closest rotation (Frobenius norm) with det +1."""
    U, _, Vt = np.linalg.svd(M)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt)) or 1.0])
    return U @ D @ Vt


def make_transform(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def invert(T: np.ndarray) -> np.ndarray:
    R, t = T[..., :3, :3], T[..., :3, 3]
    out = np.zeros_like(T)
    Rt = np.swapaxes(R, -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, t)
    out[..., 3, 3] = 1.0
    return out


def length_scale(*streams: np.ndarray) -> float:
    """RMS translation norm of the given pose streams (1 if all are zero)."""
    sq = np.concatenate([np.sum(s[:, :3, 3] ** 2, axis=1) for s in streams])
    L = float(np.sqrt(np.mean(sq)))
    return L if L > 0.0 else 1.0


def chordal_mean(T: np.ndarray) -> np.ndarray:
    """Mean pose: projected mean rotation, arithmetic mean translation."""
    return make_transform(project_to_rotation(T[:, :3, :3].mean(axis=0)), T[:, :3, 3].mean(axis=0))


def solve_min_norm(N: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, int]:
    """Minimum-norm solution of the normal equations N x = b.

    N is Jacobi scaled first (unit diagonal) so the rank test does not depend
    on units; eigen-directions below RANK_TOLERANCE are dropped.
    """
    d = np.sqrt(np.diag(N))
    d[d == 0.0] = 1.0
    Ns = N / np.outer(d, d)
    w, V = np.linalg.eigh(Ns)
    keep = w > RANK_TOLERANCE * w[-1]
    bs = b / d
    y = V[:, keep] @ ((V[:, keep].T @ bs) / w[keep])
    # One step of iterative refinement: eigh's rounding would otherwise show
    # at the 1e-9 level in millimetre-sized unknowns.
    y += V[:, keep] @ ((V[:, keep].T @ (bs - Ns @ y)) / w[keep])
    return y / d, int(np.count_nonzero(~keep))


def first_minimum(costs, n: int) -> int:
    """Index of the first cost not clearly beaten by a later one; NaN never wins."""
    best = 0
    for k, cost in enumerate(costs):
        if np.isnan(costs[best]) or cost < costs[best] - COST_TIE_TOLERANCE * (costs[best] + n):
            best = k
    return best


def subproblem_cost(A, B, X, Y) -> float:
    """Sum over i of ||R_A R_X - R_Y R_B||_F^2 + ||t-residual||^2 / L^2."""
    E = A @ X - Y @ B
    L = length_scale(A, B)
    return float(np.sum(E[:, :3, :3] ** 2) + np.sum(E[:, :3, 3] ** 2) / L**2)


def _li_rotations(A, B, unit: float = 1.0):
    """Eq. (6): joint least squares on rotations and translations, the
    translation rows in units of ``unit`` (1: the input's, as the paper)."""
    A, B = A.copy(), B.copy()
    A[:, :3, 3] /= unit
    B[:, :3, 3] /= unit
    n = A.shape[0]
    I3 = np.eye(3)
    N = np.zeros((24, 24))
    b = np.zeros(24)
    for i in range(n):
        RA, tA = A[i, :3, :3], A[i, :3, 3]
        RB, tB = B[i, :3, :3], B[i, :3, 3]
        J = np.zeros((12, 24))
        J[:9, :9] = np.kron(RA, I3)
        J[:9, 9:18] = -np.kron(I3, RB.T)
        J[9:, 9:18] = np.kron(I3, tB[None, :])
        J[9:, 18:21] = -RA
        J[9:, 21:24] = I3
        r = np.concatenate([np.zeros(9), tA])
        N += J.T @ J
        b += J.T @ r
    x, deficiency = solve_min_norm(N, b)
    RX_raw, RY_raw = x[:9].reshape(3, 3), x[9:18].reshape(3, 3)
    sv = np.concatenate(
        [np.linalg.svd(RX_raw, compute_uv=False), np.linalg.svd(RY_raw, compute_uv=False)]
    )
    return RX_raw, RY_raw, unit * x[18:21], unit * x[21:24], sv, deficiency


def _shah_rotations(A, B):
    """Kronecker sum K = sum R_A kron R_B; K vec(R_X) = n vec(R_Y)."""
    K = np.einsum("nij,nkl->ikjl", A[:, :3, :3], B[:, :3, :3]).reshape(9, 9)
    U, s, Vt = np.linalg.svd(K)
    vx, vy = Vt[0], U[:, 0]
    if np.linalg.det(vx.reshape(3, 3)) < 0.0:
        vx, vy = -vx, -vy
    gap = (s[0] - s[1]) / s[0] if s[0] > 0.0 else 0.0
    return (
        project_to_rotation(vx.reshape(3, 3)),
        project_to_rotation(vy.reshape(3, 3)),
        float(gap),
    )


def _translations(A, B, RY):
    """R_A t_X - t_Y = R_Y t_B - t_A in least squares (minimum norm)."""
    RA = A[:, :3, :3]
    n = A.shape[0]
    N = np.zeros((6, 6))
    N[:3, :3] = n * np.eye(3)
    N[3:, 3:] = n * np.eye(3)
    N[:3, 3:] = -RA.sum(axis=0).T
    N[3:, :3] = -RA.sum(axis=0)
    rhs = B[:, :3, 3] @ RY.T - A[:, :3, 3]
    b = np.concatenate([np.einsum("nji,nj->i", RA, rhs), -rhs.sum(axis=0)])
    x, deficiency = solve_min_norm(N, b)
    return x[:3], x[3:], deficiency


def solve_ax_yb(A, B, method: str = "auto", translation: str = "resolve") -> AxYbSolution:
    """Solve A_i X = Y B_i for X, Y.

    method: "li" (eq. 6), "shah" (rotation first) or "auto" (the reliable one
    with the smaller sub-problem cost). translation: "resolve" re-solves Li's
    translations after the rotations are projected; "paper" keeps them.
    """
    # For "auto", Li's rows are made dimensionless (translations in units of L) so that its
    # candidate and its reliability do not depend on the length unit; "li" is the paper's.
    unit = length_scale(A, B) if method == "auto" else 1.0
    RXl_raw, RYl_raw, tXl, tYl, li_sv, li_def = _li_rotations(A, B, unit)
    RXs, RYs, gap = _shah_rotations(A, B)
    li_ok = bool(
        li_sv[:3].max() > 0.0
        and li_sv[3:].max() > 0.0
        and li_sv[:3].min() >= LI_MIN_SINGULAR_RATIO * li_sv[:3].max()
        and li_sv[3:].min() >= LI_MIN_SINGULAR_RATIO * li_sv[3:].max()
    )
    shah_ok = bool(gap >= SHAH_MIN_GAP)

    candidates = {}
    if method in ("li", "auto"):
        RX, RY = project_to_rotation(RXl_raw), project_to_rotation(RYl_raw)
        if translation == "paper":
            tX, tY, deficiency = tXl, tYl, li_def
        else:
            tX, tY, deficiency = _translations(A, B, RY)
        candidates["li"] = (make_transform(RX, tX), make_transform(RY, tY), deficiency)
    if method in ("shah", "auto"):
        tX, tY, deficiency = _translations(A, B, RYs)
        candidates["shah"] = (make_transform(RXs, tX), make_transform(RYs, tY), deficiency)
    if method == "auto":
        reliable = {"li": li_ok, "shah": shah_ok}
        usable = [m for m in candidates if reliable[m]]
        if not usable:
            raise ValueError("neither Li's nor Shah's method determines the rotation")
        costs = [subproblem_cost(A, B, *candidates[m][:2]) for m in usable]
        method = usable[first_minimum(costs, A.shape[0])]
    X, Y, deficiency = candidates[method]
    return AxYbSolution(
        X, Y, method, li_sv, gap, deficiency, subproblem_cost(A, B, X, Y), li_ok, shah_ok
    )


# --- D-K --------------------------------------------------------------------


def hybrid_cost(A, B, C, X, Y, Z) -> float:
    """Dimensionless selection cost on all measurements (see README)."""
    E = A @ X - Y @ B @ Z @ C
    L = length_scale(A, B, C)
    return float(np.sum(E[:, :3, :3] ** 2) + np.sum(E[:, :3, 3] ** 2) / L**2)


def _group_problem(kind, A, B, C):
    """The AX=YB problem a lock group reduces to, as (P, Q) with P U = V Q.

    'C' locked: A X_t = Y B with X_t = X C0^-1 Z^-1.
    'B' locked: A X = Y_t C with Y_t = Y B0 Z.
    'A' locked: B^-1 W = Z C with W = Y^-1 A0 X.
    """
    if kind == "C":
        return A, B
    if kind == "B":
        return A, C
    return invert(B), C


def solve_dk(A, B, C, fixed, method: str = "auto", translation: str = "resolve"):
    """Degradation-Kronecker solve; returns (X, Y, Z, info dict).

    fixed: sequence of 'C', 'B', 'A' or '' per measurement. Every pair of
    lock groups present gives candidates; the one with the smallest
    hybrid_cost on all measurements wins.
    """
    fixed = np.asarray(fixed)
    groups = {k: np.flatnonzero(fixed == k) for k in "CBA"}
    subs, means = {}, {}
    for k, idx in groups.items():
        if idx.size:
            P, Q = _group_problem(k, A[idx], B[idx], C[idx])
            subs[k] = solve_ax_yb(P, Q, method, translation)
            means[k] = chordal_mean({"C": C, "B": B, "A": A}[k][idx])
    cands = []
    if "C" in subs and "B" in subs:  # the paper's pairing
        Xt, Y = subs["C"].X, subs["C"].Y
        X, Yt = subs["B"].X, subs["B"].Y
        cands.append(("CB:Z1", X, Y, invert(Xt) @ X @ invert(means["C"])))
        cands.append(("CB:Z2", X, Y, invert(means["B"]) @ invert(Y) @ Yt))
    if "A" in subs and "C" in subs:
        W, Z = subs["A"].X, subs["A"].Y
        Xt, Y = subs["C"].X, subs["C"].Y
        cands.append(("AC:X1", Xt @ Z @ means["C"], Y, Z))
        cands.append(("AC:X2", invert(means["A"]) @ Y @ W, Y, Z))
    if "A" in subs and "B" in subs:
        W, Z = subs["A"].X, subs["A"].Y
        X, Yt = subs["B"].X, subs["B"].Y
        cands.append(("AB:Y1", X, Yt @ invert(Z) @ invert(means["B"]), Z))
        cands.append(("AB:Y2", X, means["A"] @ X @ invert(W), Z))
    if not cands:
        raise ValueError("D-K needs two lock groups of different kinds")
    costs = [hybrid_cost(A, B, C, *c[1:]) for c in cands]
    best = first_minimum(costs, A.shape[0])
    name, X, Y, Z = cands[best]
    return X, Y, Z, {"choice": name, "cost": costs[best], "subproblems": subs}


# --- PN (SciPy) -------------------------------------------------------------
# The PN method (paper Section 4, eqs. 7-10) with scipy.optimize.least_squares
# (MINPACK Levenberg-Marquardt). Each unknown is stored as a unit quaternion
# and a translation; LM moves a rotation vector phi around the current
# estimate, R = R(q) Exp(phi), and the estimate is re-centred after every LM
# run, so that the minimum is that of the quaternion parameterisation of the
# C++ core (same residuals, same weights). Analytic Jacobian. No robust loss
# (MINPACK's LM has none).
#
# Like the C++ core, LM is followed by a Newton polish: with the paper's
# weights the cost is so flat near the minimum that its changes reach the
# rounding floor while the gradient is still clearly non-zero, and MINPACK's
# cost and step tests stop anywhere in that flat region. Newton steps go on to
# the zero-gradient point; the Hessian is differenced from the analytic
# gradient here (the C++ core has it in closed form), because J^T J alone
# (Gauss-Newton) underestimates the curvature along weakly determined
# directions and its steps overshoot there.

# Tolerances of each LM run (scipy refuses values below machine epsilon).
PN_TOLERANCE = 1e-15
# Re-centre until the rotation update of a run is below this (radians).
PN_RECENTER_TOLERANCE = 1e-13
PN_MAX_RECENTERINGS = 10
# Polish: at most this many Newton steps, each taken only when it is small
# (rotation-vector step in radians, translation step relative to the RMS
# translation norm of the data, both at most PN_POLISH_MAX_STEP) and lowers
# the Jacobi-scaled gradient |J^T r / d| (d^2 = diag J^T J) while the cost
# rises by rounding at most (PN_POLISH_COST_SLACK, relative).
PN_POLISH_STEPS = 3
PN_POLISH_MAX_STEP = 1e-3
PN_POLISH_COST_SLACK = 1e-12
# The Hessian comes from central differences of the analytic gradient, with
# this step in the Jacobi-scaled coordinates.
PN_POLISH_DIFFERENCE_STEP = 1e-6
# Eigenvalues of the scaled Hessian below this fraction of the largest are
# undetermined directions (a translational parallel manipulator's gauge);
# the polish does not move along them (the C++ tolerance).
PN_POLISH_RANK_TOLERANCE = 1e-10


def _hat(v: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrices of a (..., 3) stack of vectors."""
    K = np.zeros(v.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    return K - np.swapaxes(K, -1, -2)


def _matvec(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """M v for stacks of matrices and/or vectors (broadcast)."""
    return np.einsum("...ij,...j->...i", M, v)


def _exp_so3(phi: np.ndarray) -> np.ndarray:
    theta = float(np.linalg.norm(phi))
    K = _hat(phi)
    if theta < 1e-8:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + np.sin(theta) / theta * K + (1.0 - np.cos(theta)) / theta**2 * K @ K


def _right_jacobian_so3(phi: np.ndarray) -> np.ndarray:
    """J_r with Exp(phi + d) = Exp(phi) Exp(J_r d) to first order."""
    theta = float(np.linalg.norm(phi))
    K = _hat(phi)
    if theta < 1e-6:
        return np.eye(3) - 0.5 * K + K @ K / 6.0
    return (
        np.eye(3)
        - (1.0 - np.cos(theta)) / theta**2 * K
        + (theta - np.sin(theta)) / theta**3 * K @ K
    )


def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix.

    Shepperd's method: the largest of 4w^2, 4x^2, 4y^2, 4z^2 is taken from the
    diagonal and the rest from off-diagonal sums, so that rotations near pi
    keep their axis signs.
    """
    t = np.trace(R)
    squares = [
        1.0 + t,
        1.0 + R[0, 0] - R[1, 1] - R[2, 2],
        1.0 - R[0, 0] + R[1, 1] - R[2, 2],
        1.0 - R[0, 0] - R[1, 1] + R[2, 2],
    ]
    k = int(np.argmax(squares))
    s = 2.0 * np.sqrt(squares[k])  # 4 times the chosen component
    if k == 0:
        q = [s / 4.0, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif k == 1:
        q = [(R[2, 1] - R[1, 2]) / s, s / 4.0, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif k == 2:
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, s / 4.0, (R[1, 2] + R[2, 1]) / s]
    else:
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4.0]
    q = np.array(q)
    if q[0] < 0.0:
        q = -q
    return q / np.linalg.norm(q)


def quaternion_to_rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion (w, x, y, z), normalised first."""
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def pn_residuals(A, B, C, X, Y, Z, w_rot: float = 1.0, w_trans: float = 1.0) -> np.ndarray:
    """The (n, 12) weighted PN residuals: rows of R_A R_X - R_Y R_B R_Z R_C
    (row-major, times w_rot), then the translation misfit of eq. (7) (times
    w_trans). With unit weights the sum of squares is eq. (10)."""
    E = A @ X - Y @ B @ Z @ C
    n = A.shape[0]
    return np.concatenate([w_rot * E[:, :3, :3].reshape(n, 9), w_trans * E[:, :3, 3]], axis=1)


def solve_pn(
    A,
    B,
    C,
    X0,
    Y0,
    Z0,
    w_rot: float = 1.0,
    w_trans: float = 1.0,
    tolerance: float = PN_TOLERANCE,
    max_nfev: int = 2000,
):
    """PN by SciPy's MINPACK LM from (X0, Y0, Z0); returns (X, Y, Z, info).

    Minimises sum_i ||pn_residuals_i||^2 over X, Y, Z. info holds the cost at
    the start and at the end (same weights), the number of function
    evaluations and LM runs, SciPy's last status message, and the Newton
    polish: steps taken and the Jacobi-scaled gradient norm before and after.
    """
    from scipy.optimize import least_squares

    A, B, C = (np.asarray(M, dtype=float) for M in (A, B, C))
    n = A.shape[0]
    RA, tA = A[:, :3, :3], A[:, :3, 3]
    RB, tB = B[:, :3, :3], B[:, :3, 3]
    RC, tC = C[:, :3, :3], C[:, :3, 3]
    # State: a quaternion per unknown (normalised at every use) and a translation.
    quats = [rotation_to_quaternion(np.asarray(T, float)[:3, :3]) for T in (X0, Y0, Z0)]
    trans = [np.asarray(T, float)[:3, 3].copy() for T in (X0, Y0, Z0)]

    def unpack(x, bases):
        Rs, Jr = [], []
        for k in range(3):
            phi = x[6 * k : 6 * k + 3]
            Rs.append(bases[k] @ _exp_so3(phi))
            Jr.append(_right_jacobian_so3(phi))
        ts = [x[6 * k + 3 : 6 * k + 6] for k in range(3)]
        return Rs, ts, Jr

    def residual(x, bases):
        (RX, RY, RZ), (tX, tY, tZ), _ = unpack(x, bases)
        rot = RA @ RX - RY @ RB @ RZ @ RC
        lever = _matvec(RB, _matvec(RZ, tC) + tZ) + tB  # R_B (R_Z t_C + t_Z) + t_B
        tr = _matvec(RA, tX) + tA - _matvec(RY, lever) - tY
        return np.concatenate([w_rot * rot.reshape(n, 9), w_trans * tr], axis=1).ravel()

    def jacobian(x, bases):
        (RX, RY, RZ), (_, _, tZ), (JX, JY, JZ) = unpack(x, bases)
        J = np.zeros((n, 12, 18))
        RBZC = RB @ RZ @ RC
        lever = _matvec(RB, _matvec(RZ, tC) + tZ) + tB
        for k in range(3):
            hx, hy, hz = _hat(JX[:, k]), _hat(JY[:, k]), _hat(JZ[:, k])
            J[:, :9, k] = w_rot * (RA @ (RX @ hx)).reshape(n, 9)
            J[:, :9, 6 + k] = -w_rot * (RY @ hy @ RBZC).reshape(n, 9)
            J[:, :9, 12 + k] = -w_rot * (RY @ RB @ (RZ @ hz) @ RC).reshape(n, 9)
            J[:, 9:, 6 + k] = -w_trans * _matvec(RY @ hy, lever)
            J[:, 9:, 12 + k] = -w_trans * _matvec(RY @ RB @ (RZ @ hz), tC)
        J[:, 9:, 3:6] = w_trans * RA
        J[:, 9:, 9:12] = -w_trans * np.eye(3)
        J[:, 9:, 15:18] = -w_trans * (RY @ RB)
        return J.reshape(12 * n, 18)

    def state():
        return [quaternion_to_rotation(q) for q in quats]

    x0 = np.concatenate([np.concatenate([np.zeros(3), t]) for t in trans])
    initial_cost = float(np.sum(residual(x0, state()) ** 2))
    nfev, runs, message = 0, 0, ""
    for runs in range(1, PN_MAX_RECENTERINGS + 1):  # noqa: B007 (reported after the loop)
        bases = state()
        x0 = np.concatenate([np.concatenate([np.zeros(3), t]) for t in trans])
        sol = least_squares(
            residual,
            x0,
            jac=jacobian,
            method="lm",
            args=(bases,),
            xtol=tolerance,
            ftol=tolerance,
            gtol=tolerance,
            max_nfev=max_nfev,
        )
        nfev += int(sol.nfev)
        message = sol.message
        Rs, ts, _ = unpack(sol.x, bases)
        quats = [rotation_to_quaternion(R) for R in Rs]
        trans = [np.array(t) for t in ts]
        step = max(float(np.linalg.norm(sol.x[6 * k : 6 * k + 3])) for k in range(3))
        if step < PN_RECENTER_TOLERANCE:
            break
    # Newton polish around the current estimate (x = 0 is the estimate).
    bases = state()
    x = np.concatenate([np.concatenate([np.zeros(3), t]) for t in trans])
    J = jacobian(x, bases)
    scale = np.sqrt(np.sum(J**2, axis=0))
    scale[scale == 0.0] = 1.0

    def gradient_at(point):
        r_point = residual(point, bases)
        return jacobian(point, bases).T @ r_point, float(r_point @ r_point)

    g, cost = gradient_at(x)
    gradient = gradient_before = float(np.linalg.norm(g / scale))
    length = length_scale(A, B, C)
    polish_steps = 0
    for _ in range(PN_POLISH_STEPS):
        # Hessian of the cost/2 in the scaled coordinates x * scale, by
        # central differences of the analytic gradient.
        H = np.empty((18, 18))
        for k in range(18):
            h = np.zeros(18)
            h[k] = PN_POLISH_DIFFERENCE_STEP / scale[k]
            H[:, k] = (
                (gradient_at(x + h)[0] - gradient_at(x - h)[0])
                / scale
                / (2.0 * PN_POLISH_DIFFERENCE_STEP)
            )
        H = 0.5 * (H + H.T)
        values, vectors = np.linalg.eigh(H)
        keep = np.abs(values) > PN_POLISH_RANK_TOLERANCE * np.abs(values).max()
        y = -vectors[:, keep] @ ((vectors[:, keep].T @ (g / scale)) / values[keep])
        step = y / scale
        rotation_step = max(float(np.linalg.norm(step[6 * k : 6 * k + 3])) for k in range(3))
        translation_step = max(float(np.linalg.norm(step[6 * k + 3 : 6 * k + 6])) for k in range(3))
        if not (
            rotation_step <= PN_POLISH_MAX_STEP and translation_step <= PN_POLISH_MAX_STEP * length
        ):
            break
        g_trial, cost_trial = gradient_at(x + step)
        g_norm = float(np.linalg.norm(g_trial / scale))
        if not (g_norm < gradient and cost_trial <= cost * (1.0 + PN_POLISH_COST_SLACK)):
            break
        x, g, cost, gradient = x + step, g_trial, cost_trial, g_norm
        polish_steps += 1
    Rs, ts, _ = unpack(x, bases)
    quats = [rotation_to_quaternion(R) for R in Rs]
    trans = [np.array(t) for t in ts]

    X, Y, Z = (make_transform(quaternion_to_rotation(q), t) for q, t in zip(quats, trans))
    final_cost = float(np.sum(pn_residuals(A, B, C, X, Y, Z, w_rot, w_trans) ** 2))
    info = {
        "initial_cost": initial_cost,
        "cost": final_cost,
        "nfev": nfev,
        "runs": runs,
        "message": message,
        "polish_steps": polish_steps,
        "gradient_before_polish": gradient_before,
        "gradient_after_polish": gradient,
    }
    return X, Y, Z, info
