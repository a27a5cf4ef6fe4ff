"""What the slave meets. Forces are load forces, positive against +x (eq. 9 sign).

- free: nothing.
- wall: unilateral spring-damper, f = max(0, k (x - x_w) + d v) for x > x_w
  (experiment 1: steel, 1e5 N/m at 0.03 m).
- spring: pure spring, f = k (x - x_e) for x > x_e (eq. 11, no damping): the
  environment the controller's derivation assumes.
- nail: the hammer face meets the nail head at x_h = x_n + depth through a contact
  spring-damper. The nail is massless and rigid-plastic: while the contact force
  exceeds the wood's resistance R0 + R1 depth it advances so that the two are equal,
  it never springs back, and once driven home (depth = nail length) the head is flush
  with the wood and the face meets a hard wall of the wood's stiffness.
"""

from __future__ import annotations

from numba import njit

FREE, WALL, SPRING, NAIL = 0, 1, 2, 3


@njit(cache=True, inline="always")
def contact(pen, v, k, d):
    """Unilateral spring-damper: never pulls."""
    if pen <= 0.0:
        return 0.0
    f = k * pen + d * v
    return f if f > 0.0 else 0.0


@njit(cache=True, inline="always")
def nail_contact(x, v, depth, x_nail, k, d, r0, r1, length, k_wood):
    """Contact force on the hammer and the new nail depth (never smaller)."""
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
def environment_force(kind, x, v, depth, x_w, k_w, d_w, x_e, k_e,
                      x_n, k_n, d_n, r0, r1, length, k_wood):
    """(force on the slave against +x, new nail depth) for environment ``kind``."""
    if kind == WALL:
        return contact(x - x_w, v, k_w, d_w), depth
    if kind == SPRING:
        return contact(x - x_e, 0.0, k_e, 0.0), depth
    if kind == NAIL:
        return nail_contact(x, v, depth, x_n, k_n, d_n, r0, r1, length, k_wood)
    return 0.0, depth
