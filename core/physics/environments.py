"""What the slave meets. Forces are load forces, positive against +x (eq. 9 sign).

- ``free``: nothing.
- ``wall``: unilateral spring-damper, f = max(0, k (x - x_w) + d v) for x > x_w
  (experiment 1: steel, 1e5 N/m at 0.03 m).
- ``spring``: pure spring, f = k (x - x_e) for x > x_e (eq. 11, no damping): the
  environment the controller's derivation assumes.
- ``nail``: the hammer face meets the nail head at x_h = x_n + depth through a contact
  spring-damper. The nail is massless and rigid-plastic: while the contact force
  exceeds the wood's resistance R0 + R1 depth it advances so that the two are equal,
  it never springs back, and once driven home (depth = nail length) the head is flush
  with the wood and the face meets a hard wall of the wood's stiffness.
- ``hunt_crossley``: Hunt and Crossley's (1975) contact at x_c, penetration d = x - x_c,
  f = max(0, k d^n (1 + lambda v)) for d > 0: the damping is proportional to the
  penetration, so the force is continuous at contact (no jump of d v at impact, no
  pull before release) and the restitution falls with the impact speed,
  e ~ 1 - (2/3) lambda v_in.
"""

from __future__ import annotations

from numba import njit

# appended only: the codes are in the PARAMS record and the golden traces
ENVIRONMENTS = ("free", "wall", "spring", "nail", "hunt_crossley")
FREE, WALL, SPRING, NAIL, HUNT_CROSSLEY = range(len(ENVIRONMENTS))
PLUGIN_ENVIRONMENT = 1000  # the code of every contact plugin (core.plugins), clear of appended ones
# the deepest Hunt-Crossley penetration the sub-step rule resolves (core.params)
HC_MAX_PENETRATION_M = 2e-3  # 190 N with the defaults; 5 mm would refuse substeps=1


@njit(cache=True, inline="always")
def contact(pen, v, k, d):
    """Unilateral spring-damper of penetration ``pen``: never pulls."""
    if pen <= 0.0:
        return 0.0
    f = k * pen + d * v
    return f if f > 0.0 else 0.0


@njit(cache=True, inline="always")
def hunt_crossley(pen, v, k, n, lam):
    """Hunt-Crossley force k pen^n (1 + lam v) of penetration ``pen``: never pulls."""
    if pen <= 0.0:
        return 0.0
    f = k * pen ** n * (1.0 + lam * v)
    return f if f > 0.0 else 0.0


@njit(cache=True, inline="always")
def nail_contact(x, v, depth, x_nail, k, d, r0, r1, length, k_wood):
    """Contact force on the hammer face at x and the new nail depth (never smaller).

    x_nail: where the head starts; k, d: the face-head contact; r0 + r1 depth: the
    wood's resistance; length: the nail; k_wood: the wood once the nail is home."""
    if depth >= length:
        return contact(x - x_nail - length, v, k_wood, d), length
    f = contact(x - x_nail - depth, v, k, d)
    if f > r0 + r1 * depth:
        # Advance until contact force = resistance (both linear in the new depth).
        new = (k * (x - x_nail) + d * v - r0) / (k + r1)
        if new > depth:
            if new >= length:
                return contact(x - x_nail - length, v, k_wood, d), length
            return r0 + r1 * new, new
    return f, depth


@njit(cache=True, inline="always")
def environment_force(kind, x, v, depth, pe):
    """(force on the slave against +x, new nail depth) for environment ``kind``;
    ``pe`` is the environment parameter record (core.params.EnvironmentParams)."""
    if kind == WALL:
        return contact(x - pe.wall_m, v, pe.wall_stiffness_Npm, pe.wall_damping_Nspm), depth
    if kind == SPRING:
        return contact(x - pe.spring_m, 0.0, pe.spring_stiffness_Npm, 0.0), depth
    if kind == NAIL:
        return nail_contact(x, v, depth, pe.nail_m, pe.nail_stiffness_Npm, pe.nail_damping_Nspm,
                            pe.nail_r0_N, pe.nail_r1_Npm, pe.nail_length_m, pe.wood_stiffness_Npm)
    if kind == HUNT_CROSSLEY:
        return hunt_crossley(x - pe.hc_m, v, pe.hc_stiffness_Npmn, pe.hc_exponent, pe.hc_damping_spm), depth
    return 0.0, depth
