"""A test plugin: a PD position law with P force feedback (acceleration sides), the
paper's structure with gains of its own, and a soft contact (a linear spring-damper at
``x_c``). Loaded by tests with ``core.plugins.load`` or ``yanksim serve --plugin``."""

from core.plugins import F, Param, V, X, register_contact, register_controller


def master(own, held, T, par, state):
    kp, kd, kf = par[0], par[1], par[2]
    return -0.5 * (kd * (own[V] - held[V]) + kp * (own[X] - held[X])) - kf * (own[F] + held[F])


def slave(own, held, T, par, state):
    kp, kd, kf = par[0], par[1], par[2]
    return 0.5 * (kd * (held[V] - own[V]) + kp * (held[X] - own[X])) - kf * (own[F] + held[F])


def soft(x, v, dt, par, state):
    pen = x - par[0]
    if pen <= 0.0:
        return 0.0
    f = par[1] * pen + par[2] * v
    return f if f > 0.0 else 0.0


register_controller("pd_law", master, slave, params=[
    Param("kp", 3000.0, "1/s^2", "position stiffness per unit mass", gt=0.0),
    Param("kd", 200.0, "1/s", "position damping per unit mass", ge=0.0),
    Param("kf", 0.25, "1/kg", "force gain (acceleration per newton of force error)", ge=0.0, le=10.0)],
    doc="PD position, P force, gains of its own")
register_contact("soft_contact", soft, params=[
    Param("x_c", 0.03, "m", "where the contact starts"),
    Param("k", 2000.0, "N/m", "stiffness", gt=0.0, le=1e5),
    Param("d", 5.0, "N s/m", "damping", ge=0.0, le=100.0)],
    doc="a soft linear spring-damper contact")
