"""Typed simulation parameters: one source of truth for the CLI, the GUI and the API.

Every field is SI unless its name says otherwise. Defaults are the paper's Table I
(controller and filter) and plausible values for the rest of the rig (Faulhaber
LM2070 linear motors, 500 nm encoders, 10 kHz loop), each documented where it is set.

Parameters are validated on construction: a bad value raises ``ValueError`` naming
the field, the value and the rule.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, field, fields, replace
from typing import ClassVar

from . import plugin_table  # noqa: I001 (the table of plugins; it imports only core.physics)
from .physics.architectures import ACCEL_DAMPING_NSPM, ARCHITECTURES, TDPA_ARCHITECTURES, WAVE_ARCHITECTURES
from .physics.channel import CAPACITY_STEPS
from .physics.controller import FORCE_CONTROL_MODES, scaled_sigmas
from .physics.environments import HC_MAX_PENETRATION_M
from .physics.filters import YANK_SOURCES, check_alpha_beta_gamma
from .physics.passivity import PASSIVITY_MODES


def _num(obj, name: str) -> float:
    v = getattr(obj, name)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{name}={v!r}: must be a real number")
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"{name}={v!r}: must be finite")
    object.__setattr__(obj, name, v)
    return v


def _positive(obj, *names: str) -> None:
    for n in names:
        if _num(obj, n) <= 0.0:
            raise ValueError(f"{n}={getattr(obj, n)!r}: must be > 0")


def _nonneg(obj, *names: str) -> None:
    for n in names:
        if _num(obj, n) < 0.0:
            raise ValueError(f"{n}={getattr(obj, n)!r}: must be >= 0")


def _below_nyquist(obj, name: str, period_s: float) -> None:
    nyquist = math.pi / period_s
    v = getattr(obj, name)
    if v >= nyquist:
        raise ValueError(
            f"{name}={v!r}: must be below the Nyquist rate pi/T = {nyquist:.0f} rad/s"
        )


CONTROL_PERIOD_S = 1e-4  # T = 100 us: the paper's 10 kHz dSPACE loop


class _Rules:
    """Single-field rules, declared per class and applied on construction; the API reads
    the same declarations (:func:`constraints`) to publish them in its OpenAPI schema.

    RULES maps a rule to field names: "finite" (any real number), "positive" (> 0),
    "nonneg" (>= 0), "nyquist" (> 0 and below pi/T). CHOICES maps a field to its
    allowed strings. Cross-field rules live in each class's ``_check``.
    """

    RULES: ClassVar[dict[str, tuple[str, ...]]] = {}
    CHOICES: ClassVar[dict[str, tuple[str, ...]]] = {}
    # fields whose choices grow with the plugins registered (core.plugin_table): the
    # built-in CHOICES, then these; a plugin packs as the code after the built-ins
    OPEN_CHOICES: ClassVar[dict] = {}

    def __post_init__(self):
        r = self.RULES
        for n in r.get("finite", ()):
            _num(self, n)
        _positive(self, *r.get("positive", ()), *r.get("nyquist", ()))
        _nonneg(self, *r.get("nonneg", ()))
        for n in r.get("nyquist", ()):
            _below_nyquist(self, n, CONTROL_PERIOD_S)
        for n, allowed in self.CHOICES.items():
            if n in self.OPEN_CHOICES:
                allowed = self.OPEN_CHOICES[n]()
            if getattr(self, n) not in allowed:
                raise ValueError(f"{n}={getattr(self, n)!r}: must be one of {allowed}")
        self._check()

    def _check(self) -> None:
        pass


@dataclass(frozen=True)
class PlantParams(_Rules):
    """One linear motor (eqs. 1-6): true values and the nominal ones the observers use.

    mass_kg, force_constant_NpA: true m and k_t (eqs. 3-4); ``*_n`` are the nominal
    m_n, k_n of eq. (5). Their differences are the parameter errors delta-m, delta-k.
    viscous_Nspm / coulomb_N: true friction; ``*_n`` the identified values the RFOB
    subtracts (eq. 9). gravity_mps2: component of g along +x (0: horizontal rail).
    force_limit_N: actuator saturation of k_n * i_ref. encoder_m: encoder resolution.
    velocity_cutoff_radps: pseudo-derivative cut-off g_v of v = g_v s/(s+g_v) x.
    x_min_m, x_max_m: end stops (stiff spring-dampers) at the ends of travel.
    load_N: a constant external load, part of f_e in eq. (6) (against +x, so the RFOB
    sees it as reaction force); 0 by default. core.transparency perturbs it to inject
    the external force of a port.
    """

    mass_kg: float = 0.3
    mass_n_kg: float = 0.3
    force_constant_NpA: float = 10.0
    force_constant_n_NpA: float = 10.0
    viscous_Nspm: float = 1.0
    viscous_n_Nspm: float = 1.0
    coulomb_N: float = 0.0
    coulomb_n_N: float = 0.0
    gravity_mps2: float = 0.0
    force_limit_N: float = 10.0
    encoder_m: float = 500e-9
    velocity_cutoff_radps: float = 2000.0
    x_min_m: float = -0.05
    x_max_m: float = 0.15
    stop_stiffness_Npm: float = 1e5
    stop_damping_Nspm: float = 50.0
    load_N: float = 0.0

    RULES: ClassVar = {
        "positive": ("mass_kg", "mass_n_kg", "force_constant_NpA", "force_constant_n_NpA",
                     "force_limit_N", "encoder_m", "stop_stiffness_Npm"),
        "nonneg": ("viscous_Nspm", "viscous_n_Nspm", "coulomb_N", "coulomb_n_N", "stop_damping_Nspm"),
        "finite": ("gravity_mps2", "x_min_m", "x_max_m", "load_N"),
        "nyquist": ("velocity_cutoff_radps",),
    }

    def _check(self):
        if self.x_min_m >= self.x_max_m:
            raise ValueError(f"x_min_m={self.x_min_m!r}: must be < x_max_m={self.x_max_m!r}")


@dataclass(frozen=True)
class ObserverParams(_Rules):
    """Cut-offs of the disturbance observer (eqs. 5-8) and reaction force observer (eq. 9).

    1000 rad/s (159 Hz) is a usual DOB bandwidth at 10 kHz; the paper does not give it.
    """

    g_dis_radps: float = 1000.0
    g_reac_radps: float = 1000.0

    RULES: ClassVar = {"nyquist": ("g_dis_radps", "g_reac_radps")}


@dataclass(frozen=True)
class FilterParams(_Rules):
    """Yank filter: alpha-beta-gamma (eqs. 34-39, Table I) or the paper's baseline.

    yank_source: "abg" (the paper's proposal) or "euler_lp" (backward Euler followed by
    a 3rd-order low-pass of cut-off lp_cutoff_radps, the baseline of Fig. 2).
    lp_cutoff_radps: the paper's "159 rad/s (~1000 Hz)" cannot be both; we read it as
    1000 rad/s = 159 Hz (the 2*pi slip that links the two numbers), settable.
    """

    alpha: float = 0.5
    beta: float = 0.0005
    gamma: float = 0.000002
    lp_cutoff_radps: float = 1000.0
    yank_source: str = "abg"

    RULES: ClassVar = {"finite": ("alpha", "beta", "gamma"), "nyquist": ("lp_cutoff_radps",)}
    CHOICES: ClassVar = {"yank_source": YANK_SOURCES}
    # outer limits of eqs. (40)-(42) for schemas; the exact bounds depend on alpha, beta
    OUTER: ClassVar = {"alpha": {"gt": 0.0, "lt": 2.0}, "beta": {"gt": 0.0, "lt": 4.0}, "gamma": {"gt": 0.0}}

    def _check(self):
        check_alpha_beta_gamma(self.alpha, self.beta, self.gamma)


@dataclass(frozen=True)
class ControllerParams(_Rules):
    """Bilateral controller, eqs. (31)-(33), Table I gains.

    y1 [1/s^2], w1 [1/s]: position PD (eq. 27); y2 [1/s^2], w2 [1/s]: force PD (eq. 28).
    force_control: "PD" uses w2; "P" is the same controller with w2 = 0.
    k_es_n_Npm, k_em_n_Npm: design stiffnesses of the slave and master environments.
    They give eta = k_es/k_em (Table I: 0.5), sigma1 = eta/(eta+1), sigma2 = 1/(eta+1)
    and sigma3 = 1/(k_es + k_em). With a steel wall's true 1e5 N/m, sigma3 would make the
    force channel ~1000x weaker than the position channel and the slave would barely
    move; 100 N/m and 200 N/m (sigma3 = 1/300 m/N) make Table I's gains a working
    system: the free master then feels a virtual mass 1/(sigma3*y2) = 4 kg.
    """

    y1: float = 3000.0
    w1: float = 200.0
    y2: float = 75.0
    w2: float = 5.0
    k_es_n_Npm: float = 100.0
    k_em_n_Npm: float = 200.0
    force_control: str = "PD"

    RULES: ClassVar = {"positive": ("y1", "w1", "y2", "k_es_n_Npm", "k_em_n_Npm"), "nonneg": ("w2",)}
    CHOICES: ClassVar = {"force_control": FORCE_CONTROL_MODES}

    @property
    def eta(self) -> float:
        """eta = k_es,n / k_em,n, the design stiffness ratio of eqs. (32)-(33) [-]."""
        return self.k_es_n_Npm / self.k_em_n_Npm

    @property
    def sigmas(self) -> tuple[float, float, float]:
        """(sigma1, sigma2, sigma3) of eqs. (32)-(33)."""
        return scaled_sigmas(self.k_es_n_Npm, self.k_em_n_Npm)[:3]

    def with_eta(self, eta: float) -> ControllerParams:
        """Same sigma3 (k_es + k_em kept), the split between the sides set by eta."""
        if isinstance(eta, bool) or not isinstance(eta, (int, float)) or not math.isfinite(eta) or eta <= 0:
            raise ValueError(f"eta={eta!r}: must be a finite number > 0")
        total = self.k_es_n_Npm + self.k_em_n_Npm
        return replace(self, k_es_n_Npm=total * eta / (1.0 + eta), k_em_n_Npm=total / (1.0 + eta))


@dataclass(frozen=True)
class OperatorParams(_Rules):
    """What acts on the master (core.physics.operators).

    constant_force_N: experiment 1's push in +x: the force of the ``constant`` force
    source and the force reference F_ref of the operator ``robot``.
    hand_*: a hand impedance pulling the master toward a target:
    f = clip(K (x_target - x_m) - D v_m, +-hand_force_limit_N), where x_target is the
    commanded target smoothed by a first-order lag of hand_target_tau_s (a mouse sends
    it at ~20 Hz). The default is a firm arm that can hammer: an arm's endpoint
    stiffness is a few hundred to a few thousand N/m and a person briefly pushes 100 N
    without effort; 10 N s/m lets the hammer rebound. (A 200 N/m hand limited to 20 N
    cannot drive experiment 2's nail: its strikes stay below the wood's R0 = 60 N.)
    The analyses of a soft hand pressing a spring name their own hand
    (core.physics.operators.SOFT_HAND).
    hammer_*: experiment 2's scripted hammering hand: K = hammer_stiffness_Npm,
    D = hammer_damping_Nspm, limited to hammer_force_limit_N; its target swings between
    hammer_back_m and hammer_strike_m with period hammer_period_s (raised cosine) for
    hammer_duration_s, then holds at hammer_push_m (keeps pushing the nail).
    robot_*: experiment 1's operator robot (section 5.1), an LM2070-class motor
    (SimParams.robot) with its own DOB and RFOB, coupled to the master by a link of
    robot_link_stiffness_Npm and robot_link_damping_Nspm, with the desired acceleration
    a_r = K_f (F_ref - f_r_hat)/m_n + K_p (x_t - x_r) - K_d v_r, K_f = robot_force_gain,
    K_p = robot_position_gain_ps2, K_d = robot_velocity_gain_ps. The link: a clamp that
    is stiff beside the hand (2e4 N/m, 100x the hand's 200 N/m) yet leaves the robot's
    force loop, sqrt(K_f k_l / m) = 258 rad/s, well inside the RFOB's 1000 rad/s;
    its 50 N s/m damp that loop (zeta = K_f d_l / (2 sqrt(m K_f k_l)) = 0.32).
    """

    constant_force_N: float = 5.8
    hand_stiffness_Npm: float = 1000.0
    hand_damping_Nspm: float = 10.0
    hand_force_limit_N: float = 100.0
    hand_target_tau_s: float = 0.03
    hammer_stiffness_Npm: float = 600.0
    hammer_damping_Nspm: float = 20.0
    hammer_force_limit_N: float = 20.0
    hammer_period_s: float = 0.8
    hammer_back_m: float = 0.0
    hammer_strike_m: float = 0.08
    hammer_duration_s: float = 5.0
    hammer_push_m: float = 0.07
    robot_link_stiffness_Npm: float = 2e4
    robot_link_damping_Nspm: float = 50.0
    robot_force_gain: float = 1.0
    robot_position_gain_ps2: float = 0.0
    robot_velocity_gain_ps: float = 0.0

    RULES: ClassVar = {
        "finite": ("constant_force_N", "hammer_back_m", "hammer_strike_m", "hammer_push_m"),
        "positive": ("hand_stiffness_Npm", "hand_force_limit_N", "hand_target_tau_s",
                     "hammer_stiffness_Npm", "hammer_force_limit_N", "hammer_period_s",
                     "robot_link_stiffness_Npm"),
        "nonneg": ("hand_damping_Nspm", "hammer_damping_Nspm", "hammer_duration_s", "robot_link_damping_Nspm",
                   "robot_force_gain", "robot_position_gain_ps2", "robot_velocity_gain_ps"),
    }


@dataclass(frozen=True)
class EnvironmentParams(_Rules):
    """What the slave meets.

    wall_*: experiment 1's steel block, a unilateral spring-damper at wall_m.
    spring_*: a pure spring (eq. 11) from spring_m on, no damping: the environment the
    derivation assumes, so eq. (12) holds exactly while in contact.
    nail_*: experiment 2's nail in wood at nail_m: the hammer face meets the nail head
    through a contact spring-damper; the nail advances into the wood only while the
    contact force exceeds R0 + R1 * depth, never springs back, and once driven home
    (nail_length_m) the head meets the wood as a hard wall of wood_stiffness_Npm.
    The wood (R0 = 60 N, R1 = 5000 N/m: 100 N at the full 8 mm) takes several strikes at
    the speeds a mouse or gamepad swing reaches (a 70 mm swing in ~0.2 s: 6 strikes; with
    the softer 20 N + 2000 N/m one fast swing drove it home at once).
    hc_*: a Hunt-Crossley contact (1975) at hc_m, f = max(0, k d^n (1 + lambda v)) for a
    penetration d = x - hc_m > 0; k = hc_stiffness_Npmn [N/m^n], n = hc_exponent (1-3;
    1.5 is Hertz's sphere), lambda = hc_damping_spm [s/m] (the damper k lambda d^n grows
    with the penetration, so the force is continuous at contact). Steel on a stiff block:
    k = 2.1e6 N/m^1.5, whose local stiffness n k d^(n-1) is 1e5 N/m (the wall's) at
    1 mm, and lambda = 6.3 s/m: restitution 0.70 at 0.1 m/s (exactly, from
    lambda v_in - ln(1 + lambda v_in) = -lambda v_out - ln(1 - lambda v_out); the
    small-speed e ~ 1 - (2/3) lambda v_in would say 0.58).
    """

    wall_m: float = 0.03
    wall_stiffness_Npm: float = 1e5
    wall_damping_Nspm: float = 20.0
    spring_m: float = 0.03
    spring_stiffness_Npm: float = 1000.0
    nail_m: float = 0.05
    nail_stiffness_Npm: float = 2e5
    nail_damping_Nspm: float = 20.0
    nail_r0_N: float = 60.0
    nail_r1_Npm: float = 5000.0
    nail_length_m: float = 0.008
    wood_stiffness_Npm: float = 5e5
    hc_m: float = 0.03
    hc_stiffness_Npmn: float = 2.1e6
    hc_exponent: float = 1.5
    hc_damping_spm: float = 6.3

    RULES: ClassVar = {
        "finite": ("wall_m", "spring_m", "nail_m", "hc_m", "hc_exponent"),
        "positive": ("wall_stiffness_Npm", "spring_stiffness_Npm", "nail_stiffness_Npm",
                     "nail_length_m", "wood_stiffness_Npm", "hc_stiffness_Npmn"),
        "nonneg": ("wall_damping_Nspm", "nail_damping_Nspm", "nail_r0_N", "nail_r1_Npm",
                   "hc_damping_spm"),
    }
    OUTER: ClassVar = {"hc_exponent": {"ge": 1.0, "le": 3.0}}

    def _check(self):
        if not 1.0 <= self.hc_exponent <= 3.0:
            raise ValueError(f"hc_exponent={self.hc_exponent!r}: must be within [1, 3] "
                             f"(1 a linear spring, 1.5 Hertz's sphere)")


@dataclass(frozen=True)
class ChannelParams(_Rules):
    """The link between master and slave: communication channel (core.physics.channel),
    bilateral architecture (core.physics.architectures), passivity (core.physics.passivity), scaling.

    delay_s: one-way delay, the same each way, in whole control periods
    (round(delay_s / T_s)); 0 is the delay-free loop. jitter_s: the largest random extra
    delay of a packet (uniform in whole periods; packets keep their order). delay_s +
    jitter_s may be at most the ring buffer's 5500 control periods (0.55 s at 10 kHz).
    loss: probability that a packet is lost (the receiver holds the last value), 0-1.
    seed: of the jitter and loss draws, applied at the next reset (runs repeat exactly).
    architecture: "acceleration" (the paper, eqs. 31-33), "position-position",
    "force-position", "four-channel" (Lawrence 1993); see core.physics.architectures.
    passivity: "off", "tdpa" (passivity observer and variable damper at the motors, for
    every architecture but force-position) or "wave" (wave variables, for
    position-position only), see core.physics.passivity; wave_impedance: the wave
    impedance b [N s/m] (20: the hand's damping, between the devices' 1 N s/m and the
    slave servo's 30 N s/m).
    position_scale, force_scale: the slave follows position_scale x_m; the operator feels
    force_scale times the slave's force (core.physics.controller says how eqs. 31-33 change).
    Wave mode needs both scales 1 (a scaled wave channel is not passive).
    accel_cutoff_radps: four-channel only, the cut-off g_a [rad/s] of each side's estimate
    of the other side's acceleration, a first-order lag on the difference of the velocity
    it receives, a' = g_a s/(s + g_a) v' (core.physics.architectures.lag_derivative). 0, the
    default, takes the rule of core.physics.architectures, g_a = 18 N s/m / (m_n,m (1 + kappa))
    (kappa = position_scale force_scale; 30 rad/s for the 0.3 kg devices unscaled): the
    largest that keeps a spring contact Routh-stable for the hand's 20 N s/m. Otherwise
    0 < g_a < pi/T. The estimate's lag is what the operator feels of the devices' mass,
    Z_t = Z_e + m_n (1 + kappa) s^2 / (s + g_a) (delay-free, nominal plants): a higher
    g_a widens the band where Z_t is Z_e, and loses stability on stiff contacts for an
    operator of damping D once g_a > D / (m_n (1 + kappa)) (Lawrence's trade).
    ``SimParams.accel_cutoff_in_use_radps`` is the value the kernel uses.
    """

    delay_s: float = 0.0
    jitter_s: float = 0.0
    loss: float = 0.0
    seed: int = 0
    architecture: str = "acceleration"
    passivity: str = "off"
    wave_impedance: float = 20.0
    position_scale: float = 1.0
    force_scale: float = 1.0
    accel_cutoff_radps: float = 0.0

    RULES: ClassVar = {"nonneg": ("delay_s", "jitter_s", "accel_cutoff_radps"),
                       "positive": ("wave_impedance", "position_scale", "force_scale"),
                       "finite": ("loss",)}
    CHOICES: ClassVar = {"architecture": ARCHITECTURES, "passivity": PASSIVITY_MODES}
    OPEN_CHOICES: ClassVar = {"architecture": plugin_table.architectures}
    OUTER: ClassVar = {"loss": {"ge": 0.0, "le": 1.0}, "seed": {"ge": 0, "lt": 2 ** 63},
                       "accel_cutoff_radps": {"ge": 0.0, "lt": math.pi / CONTROL_PERIOD_S}}

    def _check(self):
        _below_nyquist(self, "accel_cutoff_radps", CONTROL_PERIOD_S)
        if not 0.0 <= self.loss <= 1.0:
            raise ValueError(f"loss={self.loss!r}: must be a probability in [0, 1]")
        sd = self.seed
        if isinstance(sd, bool) or not isinstance(sd, int) or not 0 <= sd < 2 ** 63:
            raise ValueError(f"seed={sd!r}: must be an integer in [0, 2**63)")
        if self.passivity == "tdpa" and self.architecture in ARCHITECTURES \
                and self.architecture not in TDPA_ARCHITECTURES:
            raise ValueError(f"passivity='tdpa' with architecture={self.architecture!r}: its master "
                             f"shows only the slave's force, zero in free motion, so no energy enters "
                             f"at the master's motor and a passive controller could never move the "
                             f"slave; TDPA runs with {TDPA_ARCHITECTURES}")
        if self.passivity == "wave":
            if self.architecture not in WAVE_ARCHITECTURES:
                raise ValueError(f"passivity='wave' with architecture={self.architecture!r}: wave "
                                 f"variables need an architecture that sends velocity and returns "
                                 f"force, one of {WAVE_ARCHITECTURES}")
            if self.position_scale != 1.0 or self.force_scale != 1.0:
                raise ValueError(f"passivity='wave' with position_scale={self.position_scale!r}, "
                                 f"force_scale={self.force_scale!r}: wave mode needs both scales 1")

    def check_capacity(self, T_s: float) -> None:
        """delay_s + jitter_s within the ring buffer at control period T_s."""
        periods = self.delay_s / T_s + self.jitter_s / T_s  # a float first: 1e307 s must not overflow
        if not periods <= CAPACITY_STEPS + 1.0 or round(self.delay_s / T_s) + round(self.jitter_s / T_s) \
                > CAPACITY_STEPS:
            raise ValueError(
                f"delay_s={self.delay_s:g} s with jitter_s={self.jitter_s:g} s: together at most the channel "
                f"buffer's {CAPACITY_STEPS} control periods, {CAPACITY_STEPS * T_s:g} s at T_s = {T_s:g} s")


@dataclass(frozen=True)
class SimParams:
    """Everything a simulation needs. ``SimParams()`` is the paper's set-up.

    T_s: control period (the paper's 10 kHz). substeps: physics sub-steps per control
    period (the motor force is held over them, as a DAC holds it). master, slave: the
    two LM2070-class motors; robot: the operator robot of experiment 1, the same motor.
    channel: the link between the sides (delay, architecture, passivity, scaling).
    """

    T_s: float = CONTROL_PERIOD_S
    substeps: int = 10
    master: PlantParams = field(default_factory=PlantParams)
    slave: PlantParams = field(default_factory=PlantParams)
    robot: PlantParams = field(default_factory=PlantParams)
    observers: ObserverParams = field(default_factory=ObserverParams)
    filter: FilterParams = field(default_factory=FilterParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    operator: OperatorParams = field(default_factory=OperatorParams)
    environment: EnvironmentParams = field(default_factory=EnvironmentParams)
    channel: ChannelParams = field(default_factory=ChannelParams)
    plugin_values: tuple[tuple[str, float], ...] = ()

    def __post_init__(self):
        if _num(self, "T_s") != CONTROL_PERIOD_S:
            # Cut-off checks and the paper's gains assume 10 kHz.
            if not (1e-6 <= self.T_s <= 1e-2):
                raise ValueError(f"T_s={self.T_s!r}: must be within [1e-6, 1e-2] s")
        s = self.substeps
        if isinstance(s, bool) or not isinstance(s, int) or not (1 <= s <= 1000):
            raise ValueError(f"substeps={s!r}: must be an integer in [1, 1000]")
        for name, cls in (("master", PlantParams), ("slave", PlantParams), ("robot", PlantParams),
                          ("observers", ObserverParams), ("filter", FilterParams),
                          ("controller", ControllerParams), ("operator", OperatorParams),
                          ("environment", EnvironmentParams), ("channel", ChannelParams)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"{name}={getattr(self, name)!r}: must be a {cls.__name__}")
        if self.T_s != CONTROL_PERIOD_S:
            for obj, n in ((self.observers, "g_dis_radps"), (self.observers, "g_reac_radps"),
                           (self.filter, "lp_cutoff_radps"), (self.master, "velocity_cutoff_radps"),
                           (self.slave, "velocity_cutoff_radps"), (self.robot, "velocity_cutoff_radps"),
                           (self.channel, "accel_cutoff_radps")):
                _below_nyquist(obj, n, self.T_s)
        self.channel.check_capacity(self.T_s)
        self._check_plugin_values()
        if self.operator.hammer_period_s < 2.0 * self.T_s:
            raise ValueError(f"hammer_period_s={self.operator.hammer_period_s!r}: must be >= 2 T_s = "
                             f"{2.0 * self.T_s:g} s (a swing the control loop can represent)")
        self._check_resolved()

    def _check_resolved(self) -> None:
        """The explicit sub-step must resolve every spring it meets: omega*dt <= 1 and
        c*dt/m <= 1 (half the method's stability limit, the other half for margin); the
        Coulomb friction's regularised slope Fc / v_eps is a damper like any other, and
        the identified friction the RFOB subtracts must be one the plant could have."""
        from .physics.plant import COULOMB_V_EPS

        dt = self.T_s / self.substeps
        e, o = self.environment, self.operator
        m, s = self.master.mass_kg, self.slave.mass_kg
        for side in ("master", "slave", "robot"):
            pp = getattr(self, side)
            for name in ("coulomb_N", "coulomb_n_N"):
                fc = getattr(pp, name)
                if fc / COULOMB_V_EPS * dt / pp.mass_kg > 1.0:
                    raise ValueError(
                        f"{side}.{name}={fc!r}: its regularised slope Fc/{COULOMB_V_EPS:g} m/s on "
                        f"{pp.mass_kg:g} kg needs damping*dt/m <= 1, so Fc <= "
                        f"{COULOMB_V_EPS * pp.mass_kg / dt:.3g} N with substeps={self.substeps}")
        # the link is a spring between two plants: its reduced mass is what it moves
        m_link = 1.0 / (1.0 / m + 1.0 / self.robot.mass_kg)
        for name, k, c, mass in (
                ("wall_stiffness_Npm", e.wall_stiffness_Npm, e.wall_damping_Nspm, s),
                ("nail_stiffness_Npm", e.nail_stiffness_Npm, e.nail_damping_Nspm, s),
                ("wood_stiffness_Npm", e.wood_stiffness_Npm, e.nail_damping_Nspm, s),
                ("spring_stiffness_Npm", e.spring_stiffness_Npm, 0.0, s),
                ("slave.stop_stiffness_Npm", self.slave.stop_stiffness_Npm,
                 self.slave.stop_damping_Nspm, s),
                ("master.stop_stiffness_Npm", self.master.stop_stiffness_Npm,
                 self.master.stop_damping_Nspm, m),
                ("hand_stiffness_Npm", o.hand_stiffness_Npm, o.hand_damping_Nspm, m),
                ("hammer_stiffness_Npm", o.hammer_stiffness_Npm, o.hammer_damping_Nspm, m),
                ("robot_link_stiffness_Npm", o.robot_link_stiffness_Npm, o.robot_link_damping_Nspm,
                 m_link),
                ("robot.stop_stiffness_Npm", self.robot.stop_stiffness_Npm,
                 self.robot.stop_damping_Nspm, self.robot.mass_kg)):
            w_dt = math.sqrt(k / mass) * dt
            if w_dt > 1.0:
                raise ValueError(
                    f"{name}={k!r}: a {mass:g} kg plant on it has omega*dt = {w_dt:.2f} with "
                    f"substeps={self.substeps}; the physics sub-step resolves omega*dt <= 1 and "
                    f"damping*dt/m <= 1: raise substeps or lower the stiffness")
            if c * dt / mass > 1.0:  # the damper's rule names the damper, not its spring
                damper = ("nail_damping_Nspm" if name == "wood_stiffness_Npm"  # the wood's is the nail's
                          else name.replace("stiffness_Npm", "damping_Nspm"))
                raise ValueError(
                    f"{damper}={c!r}: a {mass:g} kg plant on it has damping*dt/m = {c * dt / mass:.4f} "
                    f"with substeps={self.substeps}; the physics sub-step resolves omega*dt <= 1 and "
                    f"damping*dt/m <= 1: raise substeps or lower the damping")
        # Hunt-Crossley: its local stiffness n k d^(n-1) and damper lambda k d^n grow with
        # the penetration d; resolve them at the deepest one the contact is meant for
        d = HC_MAX_PENETRATION_M
        k_loc = e.hc_exponent * e.hc_stiffness_Npmn * d ** (e.hc_exponent - 1.0)
        c_loc = e.hc_damping_spm * e.hc_stiffness_Npmn * d ** e.hc_exponent
        w_dt = math.sqrt(k_loc / s) * dt
        if w_dt > 1.0:
            raise ValueError(
                f"hc_stiffness_Npmn={e.hc_stiffness_Npmn!r}: its local stiffness n k d^(n-1) = "
                f"{k_loc:.3g} N/m at d = {d * 1e3:g} mm gives a {s:g} kg plant omega*dt = {w_dt:.2f} "
                f"with substeps={self.substeps}; the physics sub-step resolves omega*dt <= 1: raise "
                f"substeps or lower the stiffness")
        if c_loc * dt / s > 1.0:
            raise ValueError(
                f"hc_damping_spm={e.hc_damping_spm!r}: its local damping lambda k d^n = {c_loc:.3g} N s/m "
                f"at d = {d * 1e3:g} mm gives a {s:g} kg plant damping*dt/m = {c_loc * dt / s:.4f} with "
                f"substeps={self.substeps}; the physics sub-step resolves damping*dt/m <= 1: raise "
                f"substeps or lower the damping")

    def _check_plugin_values(self) -> None:
        """plugin_values: (dotted name, value) pairs of registered plugins' parameters
        (core.plugin_table), each within its rule; stored sorted, as floats, and only
        those that differ from their plugin's default."""
        pv = self.plugin_values
        if isinstance(pv, dict):
            pv = tuple(pv.items())
        if not isinstance(pv, (tuple, list)) or not all(isinstance(x, (tuple, list)) and len(x) == 2
                                                       for x in pv):
            raise ValueError(f"plugin_values={pv!r}: must be (name, value) pairs")
        out = {}
        for name, value in pv:
            q = plugin_table.param(name) if isinstance(name, str) else None
            if q is None:
                close = difflib.get_close_matches(str(name), parameter_names(), n=1)
                hint = f"did you mean {close[0]!r}? " if close else ""
                raise ValueError(f"{name!r}: unknown parameter ({hint}no registered plugin has it: see "
                                 f"SimParams().flat() or `yanksim params` for the names)")
            v = q.check(value, name)
            if v != q.default:  # only what differs from the defaults: equal sets compare equal
                out[name] = v
        object.__setattr__(self, "plugin_values", tuple(sorted(out.items())))

    def plugin_vector(self, plugin) -> list[float]:
        """The parameter vector of a registered plugin (core.plugin_table) in its spec's
        order: the values set here, else the defaults."""
        return plugin_table.values(plugin, dict(self.plugin_values))

    @property
    def accel_cutoff_in_use_radps(self) -> float:
        """The four-channel's acceleration-estimate cut-off g_a [rad/s] the kernel uses:
        ``channel.accel_cutoff_radps`` if set (> 0), else core.physics.architectures' rule
        g_a = ACCEL_DAMPING_NSPM / (m_n,m (1 + kappa)), kappa = position_scale force_scale."""
        ch = self.channel
        if ch.accel_cutoff_radps > 0.0:
            return ch.accel_cutoff_radps
        return ACCEL_DAMPING_NSPM / (self.master.mass_n_kg * (1.0 + ch.position_scale * ch.force_scale))

    # -- flat names -------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Nested plain dict (JSON-ready)."""
        d = dataclasses.asdict(self)
        d["controller"]["eta"] = self.controller.eta
        d["plugin_values"] = dict(self.plugin_values)
        return d

    def flat(self) -> dict[str, object]:
        """Every parameter by dotted name, e.g. ``controller.y1``, ``master.mass_kg``."""
        out: dict[str, object] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "plugin_values":
                continue
            if dataclasses.is_dataclass(v):
                for g in fields(v):
                    out[f"{f.name}.{g.name}"] = getattr(v, g.name)
            else:
                out[f.name] = v
        given = dict(self.plugin_values)
        for pl in (*plugin_table.controllers().values(), *plugin_table.contacts().values()):
            for q in pl.params:
                out[f"{pl.name}.{q.name}"] = given.get(f"{pl.name}.{q.name}", q.default)
        return out

    def replace(self, **changes) -> SimParams:
        """A copy with changes by name: dotted (``slave.mass_kg``) or a short name that is
        unique across the groups (``y1``, ``alpha``, ``wall_stiffness_Npm``), plus ``eta``
        (sets the split of k_es + k_em, see ControllerParams.with_eta). Unknown names or
        bad values raise ValueError and change nothing."""
        groups: dict[str, dict] = {}
        top: dict = {}
        eta = None
        plugin = dict(self.plugin_values)
        for key, value in changes.items():
            if key == "eta" or key == "controller.eta":
                eta = value
                continue
            if key == "plugin_values":
                plugin.update(dict(value))
                continue
            if plugin_table.param(key) is not None:
                plugin[key] = value
                continue
            path = resolve_name(key)
            if "." in path:
                g, n = path.split(".")
                groups.setdefault(g, {})[n] = value
            else:
                top[path] = value
        for g, kw in groups.items():
            top[g] = replace(getattr(self, g), **kw)
        if plugin != dict(self.plugin_values):
            top["plugin_values"] = tuple(plugin.items())
        new = replace(self, **top)
        if eta is not None:
            new = dataclasses.replace(new, controller=new.controller.with_eta(eta))
        return new


GROUPS = tuple(f.name for f in fields(SimParams) if f.name not in ("T_s", "substeps", "plugin_values"))


def _name_table() -> dict[str, str]:
    table: dict[str, str] = {}
    dup: set[str] = set()
    for f in fields(SimParams):
        if f.name in GROUPS:
            for g in fields(f.default_factory):
                full = f"{f.name}.{g.name}"
                table[full] = full
                if g.name in table and table[g.name] != full:
                    dup.add(g.name)
                table.setdefault(g.name, full)
        elif f.name != "plugin_values":  # its names are the plugins' (core.plugin_table)
            table[f.name] = f.name
    for d in dup:
        del table[d]  # master/slave fields must be dotted
    return table


_NAMES = _name_table()


def resolve_name(name: str) -> str:
    """Dotted path of a parameter name; ValueError for unknown or ambiguous names."""
    if name in _NAMES:
        return _NAMES[name]
    if plugin_table.param(name) is not None:
        return name
    if name.split(".")[-1] in {f.name for f in fields(PlantParams)}:
        raise ValueError(f"{name!r}: ambiguous, say master.{name}, slave.{name} or robot.{name}")
    close = difflib.get_close_matches(name, parameter_names(), n=1)
    hint = f"did you mean {close[0]!r}? " if close else ""
    raise ValueError(f"{name!r}: unknown parameter ({hint}see SimParams().flat() or `yanksim params` for "
                     f"the names)")


def parameter_names() -> list[str]:
    """All names replace() accepts (the registered plugins' parameters included)."""
    plugins = {f"{pl.name}.{q.name}" for pl in (*plugin_table.controllers().values(),
                                                  *plugin_table.contacts().values()) for q in pl.params}
    return sorted(set(_NAMES) | {"eta"} | plugins)


def constraints(path: str) -> dict:
    """The single-field rule of a dotted parameter name, as JSON-schema-like bounds:
    {"gt": 0}, {"ge": 0}, {"gt": 0, "lt": pi/T} or {"choices": (...)}; {} if none."""
    if "." not in path:
        return {"ge": 1, "le": 1000} if path == "substeps" else {}
    q = plugin_table.param(path)
    if q is not None:
        return q.bounds()
    group, name = path.split(".")
    cls = type(getattr(SimParams(), group))
    if name in getattr(cls, "OUTER", {}):
        return dict(cls.OUTER[name])
    for rule, names in cls.RULES.items():
        if name in names:
            return {"positive": {"gt": 0.0}, "nonneg": {"ge": 0.0}, "finite": {},
                    "nyquist": {"gt": 0.0, "lt": math.pi / CONTROL_PERIOD_S}}[rule]
    if name in cls.CHOICES:
        return {"choices": cls.OPEN_CHOICES[name]() if name in cls.OPEN_CHOICES else cls.CHOICES[name]}
    return {}
