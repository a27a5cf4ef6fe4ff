"""Linearisation of the sampled closed loop and fits of measured error modes.

The kernel's one control period is a map S[k+1] = F(S[k]) of the state vector (P held).
About an equilibrium S* = F(S*), restricted to the components that carry memory from
one period to the next (positions, velocities, observer and filter states, the last
motor force, the previous encoder reading), its Jacobian J = dF/dS is found by central
differences of ``core.kernel.advance(S, P, out, 0, 1)``. The eigenvalues z of J are the
closed-loop modes of the sampled system; with T the control period,

    s = ln(z) / T,      damping ratio zeta = -Re(s) / |s|,

so eq. (27)'s designed roots r appear as z = exp(r T). The encoder's floor() makes F
piecewise constant in the positions: linearise with a resolution far below the finite
difference step (e.g. encoder_m = 1e-12), which switches quantisation off in effect.

The fits (:func:`fit_real_modes`, :func:`fit_damped_sine`) are variable-projection
least squares: amplitudes solved linearly, the rates by Levenberg-Marquardt from the
best point of a coarse grid.
"""

from __future__ import annotations

import numpy as np

from .filters import EULER_LP
from .kernel import advance
from .operators import HAMMER, HAND, ROBOT
from .records import STATE, flat_index, new_samples

_PLANT_MEMORY = ("x", "v", "x_enc", "v_est", "z_dob", "z_rfob", "u", "q", "qd", "qdd")
_LP_MEMORY = ("lp_prev", "lp1", "lp2", "lp3")
_ROBOT_MEMORY = ("x", "v", "x_enc", "v_est", "z_dob", "z_rfob", "u")
MECHANICAL = tuple(f"{side}.{q}" for side in ("master", "slave") for q in ("x", "v"))


def memory_fields(P) -> list[str]:
    """Dotted names of the state fields that carry state from one period to the next
    and feed back. The Euler + low-pass states are included only when they are the yank
    source, the hand target's lag only when a hand is the operator, the operator
    robot's plant only when it is the operator (otherwise they are decoupled)."""
    p = P[0]
    names = []
    for side in ("master", "slave"):
        names += [f"{side}.{q}" for q in _PLANT_MEMORY]
        if p.filter.yank_source == EULER_LP:
            names += [f"{side}.{q}" for q in _LP_MEMORY]
    op = p.derived.operator
    if op in (HAND, HAMMER, ROBOT):
        names.append("target")
    if op == ROBOT:
        names += [f"robot.{q}" for q in _ROBOT_MEMORY]
    return names


def memory_indices(P) -> np.ndarray:
    """Float64 slots (core.records.flat_index) of :func:`memory_fields`."""
    return np.asarray([flat_index(STATE, n) for n in memory_fields(P)], dtype=np.int64)


def step_map(S, P, idx, x) -> np.ndarray:
    """F restricted to idx: S with S[idx] = x, advanced one period, read back at idx."""
    s = S.copy()
    flat = s.view(np.ndarray).view(np.float64)
    flat[idx] = x
    s[0].fault = 0
    advance(s, P, new_samples(1), 0, 1)
    return flat[idx].copy()


def jacobian(S, P, idx=None, rel_eps: float = 1e-6, abs_eps: float = 1e-8):
    """Central-difference Jacobian of :func:`step_map` at S; returns (J, idx)."""
    idx = memory_indices(P) if idx is None else np.asarray(idx, dtype=np.int64)
    x0 = np.asarray(S).view(np.float64)[idx]
    J = np.empty((len(idx), len(idx)))
    for j in range(len(idx)):
        h = abs_eps + rel_eps * abs(x0[j])
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        J[:, j] = (step_map(S, P, idx, xp) - step_map(S, P, idx, xm)) / (2.0 * h)
    return J, idx


def equilibrium(S, P, idx=None, iters: int = 6, tol: float = 1e-13) -> np.ndarray:
    """Newton's method on F(x) = x from S (e.g. a settled simulation state)."""
    idx = memory_indices(P) if idx is None else np.asarray(idx, dtype=np.int64)
    s = S.copy()
    flat = s.view(np.ndarray).view(np.float64)
    for _ in range(iters):
        x = flat[idx].copy()
        r = step_map(s, P, idx, x) - x
        if np.max(np.abs(r)) < tol:
            break
        J, _ = jacobian(s, P, idx)
        flat[idx] = x - np.linalg.solve(J - np.eye(len(idx)), r)
    return s


def modes(J, T: float, idx=None, z_min: float = 1e-9):
    """Modes of J, least damped first: (z, s = ln(z)/T, zeta, share).

    share is each mode's participation in the mechanical states (MECHANICAL: x, v of master and
    slave; needs idx): sum over those states of |l_i r_i| / sum over all states, with
    r, l the right and left eigenvectors. It is scale-free, so the units of the states
    do not matter; a filter mode that does not feed back has share 0. Modes with
    |z| < z_min (dead-beat: s = -inf) are dropped.
    """
    z, V = np.linalg.eig(J)
    W = np.linalg.inv(V)
    p = np.abs(W * V.T)  # p[k, i] = |l_k,i r_i,k|
    share = np.zeros(len(z))
    if idx is not None:
        mech = np.isin(np.asarray(idx), [flat_index(STATE, n) for n in MECHANICAL])
        share = p[:, mech].sum(axis=1) / p.sum(axis=1)
    z = z.astype(complex)
    keep = np.abs(z) > z_min
    z, share = z[keep], share[keep]
    s = np.log(z) / T
    zeta = -s.real / np.abs(s)
    order = np.argsort(zeta, kind="stable")
    return z[order], s[order], zeta[order], share[order]


def least_damped(S, P, min_share: float = 0.01, settle: bool = True):
    """(s, zeta) of the least-damped mode with at least min_share mechanical participation,
    of the loop linearised about the equilibrium nearest S."""
    S_eq = equilibrium(S, P) if settle else S
    J, idx = jacobian(S_eq, P)
    z, s, zeta, share = modes(J, float(P[0].T_s), idx)
    k = int(np.argmax(share >= min_share))
    return complex(s[k]), float(zeta[k])


def abg_transition(alpha: float, beta: float, gamma: float, T: float) -> np.ndarray:
    """Transition matrix of the alpha-beta-gamma filter's smoothed state (eqs. 34-39):
    x_h[k] = (I - K H) Phi x_h[k-1] + K q_o[k], K = [alpha, beta/T, gamma/(2 T^2)]."""
    Phi = np.array([[1.0, T, 0.5 * T * T], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    K = np.array([alpha, beta / T, gamma / (2.0 * T * T)])
    return (np.eye(3) - np.outer(K, [1.0, 0.0, 0.0])) @ Phi


def abg_poles(alpha: float, beta: float, gamma: float, T: float):
    """(z, s = ln(z)/T) of the filter, exact; Table I gives s = -6921, -4.99 +- 13.24j."""
    z = np.linalg.eigvals(abg_transition(alpha, beta, gamma, T)).astype(complex)
    return z, np.log(z) / T


def abg_rate_gain(alpha: float, beta: float, gamma: float, T: float, s) -> np.ndarray:
    """The filter's rate estimate over the true derivative, qd_h / (s q_o), at z = exp(sT)
    (eqs. 34-39, exact): 1 is a perfect differentiator. s may be complex (j*omega gives
    the frequency response)."""
    A = abg_transition(alpha, beta, gamma, T)
    K = np.array([alpha, beta / T, gamma / (2.0 * T * T)])
    out = []
    for sk in np.atleast_1d(np.asarray(s, complex)):
        z = np.exp(sk * T)
        x = np.linalg.solve(z * np.eye(3) - A, z * K)  # x_h = (zI - A)^-1 z K q_o
        out.append(x[1] / sk)
    return np.asarray(out)


# -- fits ---------------------------------------------------------------------------------
def _varpro(basis, theta0, t, y, iters: int = 100):
    """Minimise |y - X(theta) c|^2 over theta (LM), c by linear least squares."""

    def resid(th):
        X = basis(th, t)
        c, *_ = np.linalg.lstsq(X, y, rcond=None)
        return y - X @ c

    th = np.asarray(theta0, float)
    r = resid(th)
    lam = 1e-3
    for _ in range(iters):
        Jr = np.empty((len(y), len(th)))
        for j in range(len(th)):
            h = 1e-6 * max(1.0, abs(th[j]))
            tp = th.copy()
            tp[j] += h
            Jr[:, j] = (resid(tp) - r) / h
        g = Jr.T @ r
        H = Jr.T @ Jr
        improved = False
        for _ in range(20):
            step = np.linalg.solve(H + lam * np.diag(np.diag(H) + 1e-30), -g)
            rn = resid(th + step)
            if rn @ rn < r @ r:
                th, r, lam, improved = th + step, rn, lam / 3.0, True
                break
            lam *= 10.0
        if not improved or np.max(np.abs(step) / np.maximum(1.0, np.abs(th))) < 1e-10:
            break
    return th


def _grid_start(basis, grid, t, y):
    """The grid point of least squared residual (a start for Levenberg-Marquardt)."""
    best, arg = np.inf, None
    for th in grid:
        X = basis(np.asarray(th, float), t)
        c, *_ = np.linalg.lstsq(X, y, rcond=None)
        r = y - X @ c
        if r @ r < best:
            best, arg = r @ r, th
    return arg


def _exp2(th, t):
    return np.column_stack([np.exp(th[0] * t), np.exp(th[1] * t)])


def _damped(th, t):
    e = np.exp(th[0] * t)
    return np.column_stack([e * np.cos(th[1] * t), e * np.sin(th[1] * t), np.ones_like(t)])


def fit_real_modes(t, y, rate_range=(0.3, 3000.0)):
    """(r1, r2), r1 the slower, of y = A exp(r1 t) + B exp(r2 t) (eq. 27's e_p).

    Rates are searched in -rate_range [1/s] on a log grid, then refined."""
    t = np.asarray(t, float) - float(t[0])
    y = np.asarray(y, float)
    rates = -np.geomspace(*rate_range, 40)
    grid = [(a, b) for a in rates for b in rates if b < a]
    th = _varpro(_exp2, _grid_start(_exp2, grid, t, y), t, y)
    return tuple(float(r) for r in sorted(th, reverse=True))


def fit_damped_sine(t, y, sigma_range=(-30.0, 5.0), omega_range=(1.0, 100.0)):
    """(sigma, omega) of y = exp(sigma t)(a cos wt + b sin wt) + c (eq. 28's e_f)."""
    t = np.asarray(t, float) - float(t[0])
    y = np.asarray(y, float)
    grid = [(a, b) for a in np.linspace(*sigma_range, 36) for b in np.geomspace(*omega_range, 60)]
    sigma, omega = _varpro(_damped, _grid_start(_damped, grid, t, y), t, y)
    return float(sigma), float(abs(omega))
