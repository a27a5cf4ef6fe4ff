"""The paper's bilateral law (eqs. 31-33) written as a controller plugin, ``paper_law``.

Its output is bit-identical to the built-in ``acceleration`` architecture (tests): the
same operations in the same order, the sigmas from k_es and k_em as
core.physics.controller.scaled_sigmas makes them (kappa = 1). P force control is
``paper_law.w2 = 0``. Load it with ``core.plugins.load("examples/plugins/paper_law.py")``
or ``yanksim serve --plugin examples/plugins/paper_law.py``.
"""

from core import ControllerParams
from core.plugins import YANK, F, Param, V, X, register_controller

TABLE_I = ControllerParams()


def master(own, held, T, par, state):
    """a_m, eq. (32): e_p = x_m - x_s', e_f = f_m + f_s' in the master's frame."""
    y1, w1, y2, w2, k_es, k_em = par[0], par[1], par[2], par[3], par[4], par[5]
    eta = 1.0 * (k_es / k_em)
    pos = w1 * (own[V] - held[V]) + y1 * (own[X] - held[X])
    frc = (1.0 / (1.0 * k_es + k_em)) * (w2 * (own[YANK] + held[YANK]) + y2 * (own[F] + held[F]))
    return -(eta / (eta + 1.0)) * pos - frc


def slave(own, held, T, par, state):
    """a_s, eq. (33): e_p = x_m' - x_s, e_f = f_m' + f_s in the slave's frame."""
    y1, w1, y2, w2, k_es, k_em = par[0], par[1], par[2], par[3], par[4], par[5]
    eta = 1.0 * (k_es / k_em)
    pos = w1 * (held[V] - own[V]) + y1 * (held[X] - own[X])
    frc = (1.0 / (1.0 * k_es + k_em)) * (w2 * (held[YANK] + own[YANK]) + y2 * (held[F] + own[F]))
    return (1.0 / (eta + 1.0)) * pos - frc


register_controller("paper_law", master, slave, params=[
    Param("y1", TABLE_I.y1, "1/s^2", "position P gain (eq. 27)", gt=0.0),
    Param("w1", TABLE_I.w1, "1/s", "position D gain (eq. 27)", gt=0.0),
    Param("y2", TABLE_I.y2, "1/s^2", "force P gain (eq. 28)", gt=0.0),
    Param("w2", TABLE_I.w2, "1/s", "force D gain (eq. 28); 0 is P force control", ge=0.0),
    Param("k_es", TABLE_I.k_es_n_Npm, "N/m", "design stiffness of the slave's environment", gt=0.0),
    Param("k_em", TABLE_I.k_em_n_Npm, "N/m", "design stiffness of the operator", gt=0.0)],
    doc="the paper's law (eqs. 31-33) as a plugin")
