"""Linearisation of the sampled closed loop, and fits of measured error modes.

The kernel's one control period is a map x[k+1] = F(x[k], u) of the state (parameters
P held, u a parameter such as the operator's force). About an equilibrium x* = F(x*),
restricted to the components that carry memory from one period to the next (positions,
velocities, observer and filter states, the last motor force, the previous encoder
reading), its Jacobian J = dF/dx is found by central differences of
``core.physics.kernel.advance(S, P, out, 0, 1)``. The eigenvalues z of J are the closed-loop
modes of the sampled system; with T the control period,

    s = ln(z) / T,      damping ratio zeta = -Re(s) / |s|,      decay rate -Re(s),

so eq. (27)'s designed roots r appear as z = exp(r T). The linearised response to a
small step du of the input is dx[k+1] = J dx[k] + b du, y[k] = c dx[k], with
b = dF/du (:func:`input_jacobian`) and c the derivative of an output channel
(:func:`output_jacobian`).

Every method here says whether it worked: :func:`equilibrium` reports its residual,
iterations and conditioning (and raises :class:`EquilibriumError` when asked to be
strict); :func:`modes` reports each eigenvalue's condition number; a quantity that
cannot be computed is NaN, never a fallback value.

The encoder's floor() makes F piecewise constant in the positions: linearise with
:func:`without_quantisation`, whose resolution (1e-20 m) lies below the double
precision of a position, so the encoder reads x to rounding.

The fits (:func:`fit_real_modes`, :func:`fit_damped_sine`) are variable-projection
least squares: amplitudes solved linearly, the rates by Levenberg-Marquardt from the
best point of a coarse grid; they return the rates with the relative rms residual.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..physics.architectures import PLUGIN
from ..physics.environments import PLUGIN_ENVIRONMENT
from ..physics.filters import EULER_LP
from ..physics.kernel import advance
from ..physics.operators import HAMMER, HAND, ROBOT
from ..records import CHANNELS, PARAMS, SAMPLE, STATE, flat_index

_PLANT_MEMORY = ("x", "v", "x_enc", "v_est", "z_dob", "z_rfob", "u", "q", "qd", "qdd")
_LP_MEMORY = ("lp_prev", "lp1", "lp2", "lp3")
_ROBOT_MEMORY = ("x", "v", "x_enc", "v_est", "z_dob", "z_rfob", "u")
MECHANICAL = tuple(f"{side}.{q}" for side in ("master", "slave") for q in ("x", "v"))
# below the spacing of doubles near any position on the rail (ulp(0.15 m) = 2.8e-17 m):
# floor(x / r) * r returns x to rounding, so the encoder is continuous in effect
FINE_ENCODER_M = 1e-20
# an eigenvalue whose condition number (1 / |cos| of its left and right eigenvectors,
# in the balanced loop) exceeds this is numerically defective: rounding of J alone
# (1e-16) moves it by 1e-6 in z, 0.01 1/s in s; its share and residues are not defined
MAX_MODE_COND = 1e10


class EquilibriumError(RuntimeError):
    """The Newton iteration for F(x) = x did not converge (see :class:`Equilibrium`)."""


def without_quantisation(params):
    """``params`` with every encoder at FINE_ENCODER_M: what the linearisation needs."""
    return params.replace(**{f"{side}.encoder_m": FINE_ENCODER_M for side in ("master", "slave", "robot")})


def memory_fields(P) -> list[str]:
    """Dotted names of the state fields that carry state from one period to the next
    and feed back. The Euler + low-pass states are included only when they are the yank
    source, the hand target's lag only when a hand is the operator, the operator
    robot's plant only when it is the operator (otherwise they are decoupled), and the
    state a plugin declares (core.plugin_table)."""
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
    # a plugin's declared state (core.plugin_table): its laws' and its contact model's
    n = p.plugin.n_law_state if p.channel.architecture == PLUGIN else 0
    names += [f"link.law_{side}{i}" for side in ("m", "s") for i in range(n)]
    if p.derived.environment == PLUGIN_ENVIRONMENT:
        names += [f"link.contact{i}" for i in range(p.plugin.n_contact_state)]
    return names


def memory_indices(P) -> np.ndarray:
    """Float64 slots (core.records.flat_index) of :func:`memory_fields`."""
    return np.asarray([flat_index(STATE, n) for n in memory_fields(P)], dtype=np.int64)


def _flat(a) -> np.ndarray:
    return a.view(np.ndarray).view(np.float64)


@njit(cache=True)
def _periods(S, flat, P, out, out_flat, base, idx, X, Y, Z):
    """For each row r of X: the state ``base`` with base[idx] = X[r], advanced one period;
    Y[r] = the new state at idx, Z[r] = its sample (as float64s). S and flat, out and
    out_flat are the same memory seen as records and as float64s."""
    for r in range(X.shape[0]):
        flat[:] = base
        for i in range(idx.shape[0]):
            flat[idx[i]] = X[r, i]
        S[0].fault = 0
        advance(S, P, out, 0, 1)
        for i in range(idx.shape[0]):
            Y[r, i] = flat[idx[i]]
        Z[r, :] = out_flat[0, :]


def evaluate(S, P, idx, X):
    """One control period from S with S[idx] = X[r] for each row r of X (one numba call
    for all rows): returns (the new states at idx, the samples as float64 rows in
    core.records.CHANNELS order)."""
    X = np.atleast_2d(np.asarray(X, float))
    s = np.array(S, copy=True).view(np.ndarray)  # plain records: no recarray overhead
    out = np.zeros(1, SAMPLE)
    base = s.view(np.float64).copy()
    Y = np.empty_like(X)
    Z = np.empty((X.shape[0], len(CHANNELS)))
    _periods(s, s.view(np.float64), np.asarray(P).view(np.ndarray), out,
             out.view(np.float64).reshape(1, -1), base, np.asarray(idx, np.int64), X, Y, Z)
    return Y, Z


def step_map(S, P, idx, x) -> np.ndarray:
    """F restricted to idx: S with S[idx] = x, advanced one period, read back at idx."""
    return evaluate(S, P, idx, x)[0][0]


# Finite-difference step of each kind of state, in its unit (f: a force [N]). The map is
# affine between its kinks (contact onset, a damper that would pull, saturation), so a
# step need not be small, only inside the kinks and visible: the filters add T qd and
# T^2/2 qdd to a force of several newtons, so qd and qdd are stepped by f/T and 2f/T^2,
# each moving the prediction by f; a smaller step would vanish in its rounding.
_STEP_X, _STEP_V, _STEP_F = 1e-8, 1e-6, 1e-6


def perturbation_steps(names, T: float) -> np.ndarray:
    """The absolute finite-difference step of each dotted state field (see _STEP_*)."""
    kind = {"x": _STEP_X, "x_enc": _STEP_X, "target": _STEP_X, "v": _STEP_V, "v_est": _STEP_V,
            "qd": _STEP_F / T, "qdd": 2.0 * _STEP_F / T ** 2, "lp1": _STEP_F / T, "lp2": _STEP_F / T,
            "lp3": _STEP_F / T}
    return np.array([kind.get(n.split(".")[-1], _STEP_F) for n in names])


def _steps(P, idx, x0, scale: float) -> np.ndarray:
    names = [_field_name(i) for i in idx]
    return scale * (perturbation_steps(names, float(P[0].T_s)) + 1e-9 * np.abs(x0))


_FIELD_OF_SLOT = None


def _field_name(slot: int) -> str:
    global _FIELD_OF_SLOT
    if _FIELD_OF_SLOT is None:
        from ..records import leaf_paths

        _FIELD_OF_SLOT = {flat_index(STATE, n): n for n in leaf_paths(STATE)}
    return _FIELD_OF_SLOT[int(slot)]


def jacobian(S, P, idx=None, scale: float = 10.0):
    """Central-difference Jacobian of :func:`step_map` at S; returns (J, idx).

    Steps per kind of state (:func:`perturbation_steps`) times ``scale`` (10: 1e-7 m,
    1e-5 m/s, 1e-5 N): the map is affine between its kinks, so the differences are
    exact there up to rounding, and the steps stay well inside the kinks of a contact
    held by newtons (a 1e6 N/m wall holding 5.8 N is 5.8 um deep)."""
    idx = memory_indices(P) if idx is None else np.asarray(idx, dtype=np.int64)
    x0 = np.asarray(S).view(np.float64)[idx]
    h = _steps(P, idx, x0, scale)
    Y, _ = evaluate(S, P, idx, np.vstack([x0 + np.diag(h), x0 - np.diag(h)]))
    n = len(idx)
    return (Y[:n] - Y[n:]).T / (2.0 * h[None, :]), idx


def input_jacobian(S, P, name: str, idx=None, step: float = 1e-6) -> np.ndarray:
    """b = dF/du: the derivative of one period's state (at idx) with respect to the
    parameter ``name`` (a dotted field of core.records.PARAMS the kernel reads directly,
    e.g. ``"operator.constant_force_N"``), by central differences."""
    idx = memory_indices(P) if idx is None else np.asarray(idx, dtype=np.int64)
    k = flat_index(PARAMS, name)
    x = np.asarray(S).view(np.float64)[idx].copy()
    u0 = float(_flat(P)[k])
    h = step * (1.0 + abs(u0))
    cols = []
    for du in (h, -h):
        Pd = np.array(P, copy=True).view(np.ndarray)
        _flat(Pd)[k] = u0 + du
        cols.append(step_map(S, Pd, idx, x))
    return (cols[0] - cols[1]) / (2.0 * h)


def output_jacobian(S, P, channel: str, idx=None) -> np.ndarray:
    """c = dy/dx: the derivative of the sample's ``channel`` (core.records.CHANNELS; the
    sample of a period is what the state at its start gives) with respect to S[idx]."""
    idx = memory_indices(P) if idx is None else np.asarray(idx, dtype=np.int64)
    if channel not in CHANNELS:
        raise ValueError(f"channel={channel!r}: must be one of {CHANNELS}")
    x0 = np.asarray(S).view(np.float64)[idx]
    h = _steps(P, idx, x0, 10.0)
    _, Z = evaluate(S, P, idx, np.vstack([x0 + np.diag(h), x0 - np.diag(h)]))
    n, k = len(idx), CHANNELS.index(channel)
    return (Z[:n, k] - Z[n:, k]) / (2.0 * h)


@dataclass(frozen=True)
class Equilibrium:
    """Result of :func:`equilibrium`.

    state: the one-record state array at the solution (a copy); converged: whether the
    residual met the tolerance; iterations: Newton steps taken; residual: the largest
    relative residual max_i |F(x)_i - x_i| / ((|J| |x|)_i + |x_i|), i.e. in units of
    the magnitudes the map itself adds up (rounding alone gives ~1e-16); condition: the
    2-norm condition number of J - I after row and column equilibration (large: the
    equilibrium is not isolated, e.g. a free plant's position); jacobian, idx: J at the
    solution and the state slots it is over.
    """

    state: np.ndarray
    converged: bool
    iterations: int
    residual: float
    condition: float
    jacobian: np.ndarray = field(repr=False)
    idx: np.ndarray = field(repr=False)


def _relative_residual(r, J, x) -> float:
    scale = np.abs(J) @ np.abs(x) + np.abs(x)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(r == 0.0, 0.0, np.abs(r) / scale)
    return float(np.max(q)) if q.size else 0.0


def _equilibrated(A):
    """(R A C, R, C): A with rows, then columns, scaled to unit max-norm."""
    R = 1.0 / np.maximum(np.max(np.abs(A), axis=1), 1e-300)
    B = R[:, None] * A
    C = 1.0 / np.maximum(np.max(np.abs(B), axis=0), 1e-300)
    return B * C[None, :], R, C


def equilibrium(S, P, idx=None, max_iter: int = 30, rtol: float = 1e-10, strict: bool = True) -> Equilibrium:
    """Newton's method on F(x) = x from the state S (a settled run, or a guess).

    Each step solves (J - I) dx = -(F(x) - x) on the equilibrated matrix (least squares
    if it is numerically singular) and is halved until the weighted residual falls
    (at most 30 halvings); the iteration stops when the relative residual (see
    :class:`Equilibrium`) is at most ``rtol``, when no step lowers it, or after
    ``max_iter`` steps. With ``strict`` a result that did not converge raises
    :class:`EquilibriumError`; otherwise it is returned with ``converged=False``.
    """
    idx = memory_indices(P) if idx is None else np.asarray(idx, dtype=np.int64)
    s = np.array(S, copy=True).view(np.ndarray)
    flat = _flat(s)
    n = len(idx)
    it = 0
    while True:
        x = flat[idx].copy()
        r = step_map(s, P, idx, x) - x
        J, _ = jacobian(s, P, idx)
        res = _relative_residual(r, J, x)
        A = J - np.eye(n)
        B, R, C = _equilibrated(A)
        cond = float(np.linalg.cond(B))
        if not np.isfinite(res) or res <= rtol or it >= max_iter:
            break
        w = 1.0 / np.maximum(np.abs(J) @ np.abs(x) + np.abs(x), 1e-300)
        if cond < 1e14:
            dx = C * np.linalg.solve(B, -R * r)
        else:
            dx = C * np.linalg.lstsq(B, -R * r, rcond=None)[0]
        t, base, moved = 1.0, np.max(np.abs(r) * w), False
        for _ in range(30):
            xn = x + t * dx
            rn = step_map(s, P, idx, xn) - xn
            if np.all(np.isfinite(rn)) and np.max(np.abs(rn) * w) < base:
                flat[idx] = xn
                moved = True
                break
            t *= 0.5
        it += 1
        if not moved:
            break
    ok = bool(np.isfinite(res) and res <= rtol)
    out = Equilibrium(s.view(np.recarray), ok, it, res, cond, J, idx)
    if strict and not ok:
        raise EquilibriumError(f"equilibrium: relative residual {res:.3g} > rtol = {rtol:g} after "
                               f"{it} Newton steps (condition of J - I: {cond:.3g})")
    return out


@dataclass(frozen=True)
class Modes:
    """The modes of a sampled loop, least damped first (see :func:`modes`).

    z: eigenvalues; s = ln(z)/T [1/s]; zeta = -Re(s)/|s|; share: participation in the
    mechanical states (NaN where the eigenvalue is ill-conditioned); cond: eigenvalue
    condition number 1/|l^H r| (unit left and right eigenvectors; 1 for a normal
    matrix, inf for a defective one); left, right: the eigenvectors as columns.
    """

    z: np.ndarray
    s: np.ndarray
    zeta: np.ndarray
    share: np.ndarray
    cond: np.ndarray
    left: np.ndarray = field(repr=False)
    right: np.ndarray = field(repr=False)

    def __len__(self) -> int:
        return len(self.z)

    def mechanical(self, min_share: float = 0.01) -> np.ndarray:
        """Mask of the trusted modes (cond <= MAX_MODE_COND) with at least min_share."""
        with np.errstate(invalid="ignore"):
            return (self.cond <= MAX_MODE_COND) & (self.share >= min_share)

    def least_damped(self, min_share: float = 0.01) -> tuple[complex, float]:
        """(s, zeta) of the least-damped trusted mode with at least ``min_share``
        mechanical participation; (nan, nan) if there is none."""
        k = np.nonzero(self.mechanical(min_share))[0]
        if len(k) == 0:
            return complex(math.nan, math.nan), math.nan
        return complex(self.s[k[0]]), float(self.zeta[k[0]])

    def slowest(self, min_share: float = 0.01) -> complex:
        """s of the trusted mechanical mode with the smallest decay rate -Re(s); nan if none."""
        k = np.nonzero(self.mechanical(min_share))[0]
        if len(k) == 0:
            return complex(math.nan, math.nan)
        return complex(self.s[k[np.argmax(self.s[k].real)]])

    def step_weights(self, b, c) -> np.ndarray:
        """Each mode's amplitude in the step response of y = c x to the input b, as a
        fraction of the final value: |R_k / (1 - z_k)| / |sum_k R_k / (1 - z_k)|, with
        the residue R_k = (c r_k)(l_k^H b) / (l_k^H r_k) (y[n] = sum_k R_k (1 - z_k^n) /
        (1 - z_k)); NaN for an untrusted mode (cond > MAX_MODE_COND)."""
        L, Rv = self.left, self.right
        R = (np.asarray(c) @ Rv) * (L.conj().T @ np.asarray(b)) / np.sum(L.conj() * Rv, axis=0)
        amp = R / (1.0 - self.z)
        total = abs(np.sum(amp))
        w = np.abs(amp) / total if total > 0 else np.full(len(amp), np.nan)
        return np.where(self.cond <= MAX_MODE_COND, w, np.nan)

    def slowest_in(self, b, c, min_weight: float = 0.01) -> complex:
        """s of the slowest-decaying trusted mode whose step-response amplitude in
        y = c x (:meth:`step_weights`) is at least ``min_weight`` of the final value; nan
        if none."""
        with np.errstate(invalid="ignore"):
            k = np.nonzero(self.step_weights(b, c) >= min_weight)[0]
        if len(k) == 0:
            return complex(math.nan, math.nan)
        return complex(self.s[k[np.argmax(self.s[k].real)]])

    @property
    def spectral_radius(self) -> float:
        """max |z| (below 1: the sampled loop is asymptotically stable)."""
        return float(np.max(np.abs(self.z))) if len(self.z) else 0.0


def balance(J, iters: int = 50):
    """(B, d): B = D^-1 J D with D = diag(d), powers of 2 chosen so that each state's row
    and column have equal norms (Parlett and Reinsch, as LAPACK's gebal). The eigenvalues
    are J's; condition numbers of B are those of the loop itself rather than of the
    units its states happen to be in (metres beside newtons per second squared)."""
    B = np.array(J, dtype=float)
    n = B.shape[0]
    d = np.ones(n)
    for _ in range(iters):
        done = True
        for i in range(n):
            c = math.sqrt(max(0.0, float(B[:, i] @ B[:, i]) - B[i, i] ** 2))  # off-diagonal norms
            r = math.sqrt(max(0.0, float(B[i, :] @ B[i, :]) - B[i, i] ** 2))
            if c == 0.0 or r == 0.0:
                continue
            f = 2.0 ** round(0.5 * math.log2(r / c))
            if f != 1.0 and (c * f) ** 2 + (r / f) ** 2 < 0.95 * (c * c + r * r):
                B[:, i] *= f
                B[i, :] /= f
                d[i] *= f
                done = False
        if done:
            break
    return B, d


def _left_right(J, zk):
    """Unit left and right eigenvectors of J for the eigenvalue zk: the singular vectors
    of J - zk I for its smallest singular value (u^H (J - zk I) = 0, (J - zk I) v = 0).
    Computed together, they pair even when eig would return a near-parallel set."""
    U, _, Vh = np.linalg.svd(J - zk * np.eye(J.shape[0]))
    return U[:, -1], Vh[-1].conj()


def modes(J, T: float, idx=None, z_min: float = 1e-9) -> Modes:
    """Modes of J, least damped first (stable sort on zeta).

    J is first balanced (:func:`balance`). For each eigenvalue z_k, left and right
    eigenvectors l_k, r_k come from the SVD of B - z_k I (no inverse of the eigenvector
    matrix, which is near-singular when dead-beat states form Jordan blocks). The
    participation of state i in mode k is
    p_ki = conj(l_ki) r_ki / (l_k^H r_k); ``share`` is the mechanical part (MECHANICAL:
    x, v of master and slave; needs idx), sum over those states of |p_ki| over the sum
    over all states: scale-free (a diagonal similarity cancels in it), so the units of
    the states do not matter; a filter mode that does not feed back has share 0.
    ``cond`` = ||l|| ||r|| / |l^H r| of the balanced loop; the share of a mode with
    cond > MAX_MODE_COND is NaN. Modes with |z| < z_min
    (dead-beat: s = -inf) are dropped.
    """
    B, d = balance(J)
    z = np.linalg.eigvals(B).astype(complex)
    keep = np.abs(z) > z_min
    z = z[keep]
    n = B.shape[0]
    L = np.empty((n, len(z)), complex)
    Rv = np.empty((n, len(z)), complex)
    for k, zk in enumerate(z):
        L[:, k], Rv[:, k] = _left_right(B, zk)
    dot = np.abs(np.sum(L.conj() * Rv, axis=0))  # the condition of B, the balanced loop
    with np.errstate(divide="ignore"):
        cond = np.where(dot > 0, 1.0 / dot, np.inf)
    share = np.zeros(len(z))
    if idx is not None:
        mech = np.isin(np.asarray(idx), [flat_index(STATE, nm) for nm in MECHANICAL])
        p = np.abs(L.conj() * Rv)  # p[i, k], up to the factor 1/|l^H r| common to mode k
        with np.errstate(invalid="ignore", divide="ignore"):
            share = p[mech].sum(axis=0) / p.sum(axis=0)
    share = np.where(cond <= MAX_MODE_COND, share, np.nan)
    L, Rv = L / d[:, None], Rv * d[:, None]  # back to J's own states: l_J = D^-1 l_B, r_J = D r_B
    s = np.log(z) / T
    zeta = -s.real / np.abs(s)
    order = np.argsort(zeta, kind="stable")
    return Modes(z[order], s[order], zeta[order], share[order], cond[order], L[:, order], Rv[:, order])


@njit(cache=True)
def _iterate(J, b, c, n, out):
    m = J.shape[0]
    x = np.zeros(m)
    y = np.empty(m)
    for k in range(n):
        acc = 0.0
        for i in range(m):
            acc += c[i] * x[i]
        out[k] = acc
        for i in range(m):  # plain loops: numba's matrix product would need scipy's BLAS
            acc = b[i]
            for j in range(m):
                acc += J[i, j] * x[j]
            y[i] = acc
        x, y = y, x


def step_response(J, b, c, n: int) -> np.ndarray:
    """y[k] = c dx[k], k < n, of dx[0] = 0, dx[k+1] = J dx[k] + b: the linearised
    response of an output to a unit step of the input at k = 0."""
    out = np.empty(int(n))
    _iterate(np.ascontiguousarray(J, float), np.ascontiguousarray(b, float),
             np.ascontiguousarray(c, float), int(n), out)
    return out


def dc_gain(J, b, c) -> float:
    """c (I - J)^-1 b: the final value of :func:`step_response` (J stable)."""
    return float(c @ np.linalg.solve(np.eye(J.shape[0]) - J, b))


# -- the alpha-beta-gamma filter in closed form -------------------------------------------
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
@dataclass(frozen=True)
class ModeFit:
    """Result of a mode fit: rates (the fitted parameters, see each fit), rel_rms (rms of
    the residual over rms of the data: near 0 when the model describes the data),
    iterations of Levenberg-Marquardt, and converged (the last step changed the rates
    by less than 1e-10 relative)."""

    rates: tuple[float, float]
    rel_rms: float
    iterations: int
    converged: bool


def _varpro(basis, theta0, t, y, iters: int = 100):
    """Minimise |y - X(theta) c|^2 over theta (LM), c by linear least squares.
    Returns (theta, residual vector, iterations, converged)."""

    def resid(th):
        X = basis(th, t)
        c, *_ = np.linalg.lstsq(X, y, rcond=None)
        return y - X @ c

    th = np.asarray(theta0, float)
    r = resid(th)
    lam = 1e-3
    converged = False
    it = 0
    while it < iters:
        it += 1
        Jr = np.empty((len(y), len(th)))
        for j in range(len(th)):
            h = 1e-6 * max(1.0, abs(th[j]))
            tp = th.copy()
            tp[j] += h
            Jr[:, j] = (resid(tp) - r) / h
        g = Jr.T @ r
        H = Jr.T @ Jr
        improved = False
        step = np.zeros_like(th)
        for _ in range(20):
            step = np.linalg.solve(H + lam * np.diag(np.diag(H) + 1e-30), -g)
            rn = resid(th + step)
            if rn @ rn < r @ r:
                th, r, lam, improved = th + step, rn, lam / 3.0, True
                break
            lam *= 10.0
        if not improved or np.max(np.abs(step) / np.maximum(1.0, np.abs(th))) < 1e-10:
            converged = True  # no step lowers the cost: a minimum to the solver's precision
            break
    return th, r, it, converged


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


def _rel_rms(r, y) -> float:
    ry = float(np.sqrt(np.mean(y * y)))
    return float(np.sqrt(np.mean(r * r))) / ry if ry else math.nan


def fit_real_modes(t, y, rate_range=(0.3, 3000.0)) -> ModeFit:
    """rates = (r1, r2), r1 the slower, of y = A exp(r1 t) + B exp(r2 t) (eq. 27's e_p).

    Rates are searched in -rate_range [1/s] on a log grid, then refined."""
    t = np.asarray(t, float) - float(t[0])
    y = np.asarray(y, float)
    rates = -np.geomspace(*rate_range, 40)
    grid = [(a, b) for a in rates for b in rates if b < a]
    th, r, it, ok = _varpro(_exp2, _grid_start(_exp2, grid, t, y), t, y)
    r1, r2 = sorted((float(v) for v in th), reverse=True)
    return ModeFit((r1, r2), _rel_rms(r, y), it, ok)


def fit_damped_sine(t, y, sigma_range=(-30.0, 5.0), omega_range=(1.0, 100.0)) -> ModeFit:
    """rates = (sigma, omega) of y = exp(sigma t)(a cos wt + b sin wt) + c (eq. 28's e_f)."""
    t = np.asarray(t, float) - float(t[0])
    y = np.asarray(y, float)
    grid = [(a, b) for a in np.linspace(*sigma_range, 36) for b in np.geomspace(*omega_range, 60)]
    th, r, it, ok = _varpro(_damped, _grid_start(_damped, grid, t, y), t, y)
    return ModeFit((float(th[0]), float(abs(th[1]))), _rel_rms(r, y - np.mean(y)), it, ok)
