"""core.physics.passivity's observer and controller against a textbook two-port TDPA written here
from the published equations alone, on the simplest delayed loop: two point masses, a
PD coupling whose signals cross a D-period channel each way, a constant force pushing
the master, a stiff wall under the slave.

Textbook (Hannaford and Ryu 2002, eqs. 11-13; Ryu, Artigas and Preusche 2010, eqs. 8-14):
each side splits its port power -u v into input and output energy, sends its input
energy with its packets, observes W = E_in,other(received) - E_out + E_pc and, while
W < 0, adds a damper alpha = -W / (T v^2) to its force and credits T alpha v^2. The
one addition of the product, gathering a port's energy into runs of at least a quantum
before splitting it, is written here from its docstring.
"""

from collections import deque

import numpy as np
import pytest

from core.physics.passivity import ENERGY_QUANTUM_J, damper, observer, port_energy

T = 1e-4


class TextbookSide:
    """One side's PO/PC, written without core."""

    def __init__(self):
        self.e_in = self.e_out = self.pending = self.e_pc = 0.0

    def count(self, power):
        self.pending += T * power
        if self.pending > ENERGY_QUANTUM_J:
            self.e_in += self.pending
            self.pending = 0.0
        elif self.pending < -ENERGY_QUANTUM_J:
            self.e_out -= self.pending
            self.pending = 0.0

    def control(self, u, v, e_in_other, u_max):
        W = e_in_other - self.e_out + self.pending + self.e_pc
        if W < 0.0 and v != 0.0:
            alpha = -W / (T * v ** 2)
            u_pc = min(max(u - alpha * v, -u_max), u_max)
            dissipated = T * (u - u_pc) * v
            self.e_pc += dissipated
            return u_pc, W + dissipated
        return u, W


class ProductSide:
    """The same side through core.physics.passivity's njit functions."""

    def __init__(self):
        self.e_in = self.e_out = self.pending = self.e_pc = 0.0

    def count(self, power):
        self.e_in, self.e_out, self.pending = port_energy(self.e_in, self.e_out, self.pending, T * power)

    def control(self, u, v, e_in_other, u_max):
        W = observer(e_in_other, self.e_out, self.pending, self.e_pc)
        u_pc, dissipated = damper(u, v, W, T, u_max)
        self.e_pc += dissipated
        return u_pc, W + dissipated


def delayed_loop(D, n, passivity=True, m=0.3, kp=5000.0, kd=20.0, F=5.8, x_wall=0.01,
                 k_wall=2e5, u_max=40.0):
    """The loop, stepped with the product's PO/PC, the textbook's computed beside it from
    the same state every period. Returns per-period arrays (product and textbook u', W)
    and the positions."""
    sides = {"prod": (ProductSide(), ProductSide()), "book": (TextbookSide(), TextbookSide())}
    xm = vm = xs = vs = 0.0
    # packets in flight: (x, v, E_in) as sent, D periods each way
    m2s = deque([(0.0, 0.0, 0.0)] * D)
    s2m = deque([(0.0, 0.0, 0.0)] * D)
    out = {k: np.zeros((n, 4)) for k in sides}
    pos = np.zeros((n, 2))
    for k in range(n):
        # what each side holds of the other: sent D periods ago, with the energy it had counted
        pm = sides["prod"][0]
        ps = sides["prod"][1]
        m2s.append((xm, vm, pm.e_in))
        s2m.append((xs, vs, ps.e_in))
        xm_r, vm_r, em_r = m2s.popleft()
        xs_r, vs_r, es_r = s2m.popleft()
        u_m = min(max(-kp * (xm - xs_r) - kd * (vm - vs_r), -u_max), u_max)
        u_s = min(max(kp * (xm_r - xs) + kd * (vm_r - vs), -u_max), u_max)
        result = {}
        for name, (sm, ss) in sides.items():
            sm.count(-u_m * vm)
            ss.count(-u_s * vs)
            if passivity:
                um2, wm = sm.control(u_m, vm, es_r, u_max)
                us2, ws = ss.control(u_s, vs, em_r, u_max)
            else:
                um2, wm = u_m, es_r - sm.e_out + sm.pending
                us2, ws = u_s, em_r - ss.e_out + ss.pending
            result[name] = (um2, us2, wm, ws)
            out[name][k] = result[name]
        # the product's commands move the loop; the book's E_in would be the same bits
        # (checked below), so one channel serves both
        um2, us2 = result["prod"][:2]
        f_wall = k_wall * (xs - x_wall) if xs > x_wall else 0.0
        vm += T * (um2 + F) / m
        vs += T * (us2 - f_wall) / m
        xm += T * vm
        xs += T * vs
        pos[k] = xm, xs
    return out, pos


@pytest.mark.parametrize("D", [100, 200])
def test_the_products_po_pc_matches_the_textbook_step_for_step(D):
    """10 or 20 ms each way for 3 s: the product's commands and observers equal the
    textbook's in every period (to round-off)."""
    out, _ = delayed_loop(D, 30_000)
    p, b = out["prod"], out["book"]
    scale = np.max(np.abs(b), axis=0)
    assert np.all(np.abs(p - b) <= 1e-9 * scale + 1e-15), np.max(np.abs(p - b), axis=0)


def test_the_textbook_loop_rings_without_tdpa_and_settles_with_it():
    """The same loop is what the tests above are worth: at 20 ms it rings and its
    observers go far below zero without the controller; with it they never read below
    zero (to round-off), the slave rests on the wall and presses with the push (without it
    the masses leave for metres)."""
    D = 200
    plain, pos0 = delayed_loop(D, 30_000, passivity=False)
    tdpa, pos1 = delayed_loop(D, 30_000)
    late = slice(-5000, None)
    assert np.min(plain["prod"][:, 2:]) < -0.01
    assert np.std(pos0[late, 1]) > 10 * np.std(pos1[late, 1])
    assert np.min(tdpa["prod"][:, 2:]) >= -1e-12
    xs = pos1[late, 1]
    wall_force = 2e5 * np.clip(xs - 0.01, 0.0, None)
    assert abs(np.mean(wall_force) - 5.8) < 0.25 * 5.8
    # never held: the master's command is not pinned at a limit
    assert np.mean(np.abs(tdpa["prod"][late, 0]) >= 40.0) < 0.01
