"""The 3D scene: a rail with the master device in front and the slave hammer behind it,
a block of wood with a nail (or a wall, or a spring) in front of the hammer.

The world is the simulation's x axis scaled by ``W`` (1 mm of travel = 1 cm on
screen), so the hardware is a comfortable size for the camera. The master's handle is
draggable along x: the drag moves the hand target (drawn as a translucent ghost hand
above the handle, tied to it by the hand's spring); the solid master shows where the
device really is. With the operator robot, the robot is drawn behind the master with
its link instead of the hand. The compare twin's slave is drawn in magenta (the colour
of its chart traces) and labelled with its mode.

Sign convention of the labels: every force is given as felt, **+ in +x** (toward the
environment): the operator's hand force f_op, the force the master's RFOB reports on the
hand's side (-f_m) and the slave's (-f_s), as "feels"; the contact force f_env is its
magnitude. Positions and the twin's readings are in the panel's status.
"""

from __future__ import annotations

import math

import numpy as np
import viser

import core

W = 10.0  # world units per metre of travel
Y_MASTER, Y_SLAVE = -0.45, 0.45
FORCE_SCALE = 0.04  # world units per newton of force arrow
ORANGE, STEEL, SLAVE_BLUE, WOOD = (240, 140, 30), (150, 155, 165), (60, 120, 220), (160, 110, 60)
TWIN_RGB = (255, 79, 216)  # app.gui.charts.TWIN
GHOST_Z = 0.62  # the ghost hand floats above the handle's top (0.40), never over it
SPRING_TURNS = 10


CAMERA_LOOK_AT = (0.4, 0.05, 0.1)
CAMERA_OFFSET = (0.0, -2.35, 1.4)  # from the look-at point: the view at aspect >= FIT_ASPECT
FIT_ASPECT = 0.75  # canvas width / height at which the rails just fit


def camera_pose(aspect: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(position, look_at) that shows both rails whole on a canvas of ``aspect``: the
    camera backs off by FIT_ASPECT / aspect on narrow canvases (the field of view is
    vertical, so a narrow canvas cuts the sides)."""
    k = max(1.0, FIT_ASPECT / aspect) if aspect > 0 and math.isfinite(aspect) else 1.0
    pos = tuple(c + k * o for c, o in zip(CAMERA_LOOK_AT, CAMERA_OFFSET, strict=True))
    return pos, CAMERA_LOOK_AT


def fit_camera(client, aspect: float | None = None) -> None:
    """Put ``client``'s camera at :func:`camera_pose` for its canvas."""
    cam = client.camera
    if aspect is None:
        try:
            aspect = cam.aspect
        except AssertionError:  # no camera report from that client yet
            aspect = 1.0
    pos, look = camera_pose(aspect)
    with client.atomic():
        cam.up_direction = (0.0, 0.0, 1.0)
        cam.position = pos
        cam.look_at = look


def _arrow(x0: float, f: float, y: float, z: float) -> np.ndarray:
    """One arrow of length ~ |f| starting at x0, pointing along the force's direction."""
    length = float(np.clip(f * FORCE_SCALE, -1.5, 1.5))
    if abs(length) < 1e-3:
        length = 1e-3
    return np.array([[[x0, y, z], [x0 + length, y, z]]], dtype=np.float32)


def wall_look(k: float) -> tuple[tuple[int, int, int], float, str]:
    """Colour, opacity and name of a wall of stiffness ``k`` [N/m]: foam (10 N/m) to
    rubber to wood to steel (1e5 N/m and up), interpolated in log10 k."""
    stops = ((1.0, (235, 200, 90), 0.45, "foam"), (3.0, (200, 90, 70), 0.7, "rubber"),
             (4.5, WOOD, 0.9, "wood"), (5.0, STEEL, 1.0, "steel"))
    x = math.log10(max(k, 1e-9))
    if x <= stops[0][0]:
        _, c, a, n = stops[0]
        return c, a, n
    for (x0, c0, a0, n0), (x1, c1, a1, n1) in zip(stops, stops[1:], strict=False):
        if x <= x1:
            u = (x - x0) / (x1 - x0)
            c = tuple(int(round(p + u * (q - p))) for p, q in zip(c0, c1, strict=True))
            return c, a0 + u * (a1 - a0), n1 if u > 0.5 else n0
    _, c, a, n = stops[-1]
    return c, a, n


def spring_points(x0: float, x1: float, y: float, z: float, r: float = 0.08) -> np.ndarray:
    """Segments of a coil from x0 to x1 (world): compressing it packs its turns."""
    t = np.linspace(0, 1, 12 * SPRING_TURNS)
    pts = np.c_[x0 + (x1 - x0) * t, y + r * np.cos(2 * np.pi * SPRING_TURNS * t),
                z + r * np.sin(2 * np.pi * SPRING_TURNS * t)]
    return np.stack([pts[:-1], pts[1:]], axis=1).astype(np.float32)


class Scene:
    """Builds the nodes once and moves them at screen rate."""

    def __init__(self, server: viser.ViserServer, params: core.SimParams):
        self.server = server
        sc = server.scene
        sc.set_up_direction("+z")
        cam = server.initial_camera
        cam.position, cam.look_at = camera_pose(1.0)
        sc.add_box("/base", color=(55, 60, 70), dimensions=(2.4, 1.5, 0.04), position=(0.5, 0.0, -0.04))
        for y in (Y_MASTER, Y_SLAVE):
            sc.add_box(f"/rail{y:+.2f}", color=(90, 95, 105), dimensions=(2.1, 0.06, 0.03),
                       position=(0.5, y, -0.005))
        # the readouts sit at the rails' left ends (never over a moving part or off the canvas)
        self.label_m = sc.add_label("/label/master", "master", position=(-0.6, Y_MASTER - 0.25, 0.0))
        self.label_s = sc.add_label("/label/slave", "slave", position=(-0.6, Y_SLAVE + 0.3, 0.0))
        # master device: carriage + the handle the user grabs
        self.master = sc.add_box("/master", color=(200, 200, 210), dimensions=(0.22, 0.22, 0.12),
                                 position=(0.0, Y_MASTER, 0.06))
        self.handle = sc.add_cylinder("/master/handle", radius=0.06, height=0.28, color=ORANGE,
                                      position=(0.0, 0.0, 0.2))
        self.ghost = sc.add_icosphere("/ghost_hand", radius=0.07, color=(255, 220, 180),
                                      position=(0.0, Y_MASTER, GHOST_Z), opacity=0.35)
        self.hand_line = sc.add_line_segments("/hand_spring", np.zeros((1, 2, 3), np.float32),
                                              (255, 220, 180), line_width=3.0)
        # the operator robot (experiment 1) and its link, shown only when it acts
        self.robot = sc.add_box("/robot", color=(120, 200, 120), dimensions=(0.2, 0.2, 0.2),
                                position=(-0.4, Y_MASTER, 0.1), visible=False)
        self.robot_link = sc.add_line_segments("/robot_link", np.zeros((1, 2, 3), np.float32),
                                               (120, 200, 120), line_width=5.0, visible=False)
        # slave: carriage + hammer head whose +x face is x_s
        self.slave = sc.add_box("/slave", color=SLAVE_BLUE, dimensions=(0.22, 0.22, 0.12),
                                position=(0.0, Y_SLAVE, 0.06))
        sc.add_box("/slave/arm", color=(120, 80, 50), dimensions=(0.05, 0.05, 0.3), position=(0.0, 0.0, 0.2))
        sc.add_box("/slave/head", color=STEEL, dimensions=(0.16, 0.12, 0.12), position=(0.0, 0.0, 0.35))
        self.twin = sc.add_box("/twin", color=TWIN_RGB, dimensions=(0.22, 0.22, 0.12),
                               position=(0.0, Y_SLAVE, 0.06), visible=False, opacity=0.45)
        sc.add_box("/twin/head", color=TWIN_RGB, dimensions=(0.16, 0.12, 0.12),
                   position=(0.0, 0.0, 0.35), opacity=0.45)
        self.label_twin = sc.add_label("/twin/label", "twin", position=(-0.1, 0.0, 0.55))
        self.flash = sc.add_icosphere("/flash", radius=0.12, color=(255, 240, 90),
                                      position=(0.0, Y_SLAVE, 0.35), visible=False)
        # forces as felt, + in +x: on the hand's side (red) and the slave's (blue)
        self.arrow_m = sc.add_arrows("/force_m", _arrow(0.0, 0.0, Y_MASTER - 0.2, 0.2), (230, 60, 60),
                                     shaft_radius=0.015, head_radius=0.04, head_length=0.08)
        self.arrow_s = sc.add_arrows("/force_s", _arrow(0.0, 0.0, Y_SLAVE + 0.2, 0.35), (60, 130, 240),
                                     shaft_radius=0.015, head_radius=0.04, head_length=0.08)
        self.label_env = sc.add_label("/label/env", "", position=(0.8, Y_SLAVE + 0.35, 0.95), visible=False)
        self._env_nodes: list = []
        self._flash_until = 0.0
        self._env_key: tuple = ()
        self.environment = ""
        self.nail = None
        self.spring = None
        self.build_environment("nail", params)

    # -- environments ------------------------------------------------------------------
    def build_environment(self, environment: str, params: core.SimParams) -> None:
        """(Re)build what the slave meets, for ``environment`` and its parameters."""
        e = params.environment
        key = (environment, e.wall_m, e.wall_stiffness_Npm, e.spring_m, e.nail_m, e.nail_length_m, e.hc_m,
               e.hc_stiffness_Npmn, e.hc_exponent, e.hc_damping_spm)
        if key == self._env_key:
            return
        self._env_key = key
        for n in self._env_nodes:
            n.remove()
        self._env_nodes = []
        sc = self.server.scene
        self.environment = environment
        self.nail = None
        self.spring = None
        self.label_env.visible = environment != "free"
        if environment == "nail":
            face = W * (e.nail_m + e.nail_length_m)
            self._env_nodes.append(sc.add_box("/env/wood", color=WOOD, dimensions=(0.5, 0.5, 0.5),
                                              position=(face + 0.25, Y_SLAVE, 0.3)))
            self.nail = sc.add_frame("/env/nail", show_axes=False, position=(W * e.nail_m, Y_SLAVE, 0.35))
            self._env_nodes.append(self.nail)
            wxyz = (np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0)  # cylinder axis z -> x
            sc.add_cylinder("/env/nail/head", radius=0.05, height=0.015, color=(200, 200, 210),
                            wxyz=wxyz, position=(0.0075, 0.0, 0.0))
            sc.add_cylinder("/env/nail/shank", radius=0.012, height=0.35, color=(180, 180, 190),
                            wxyz=wxyz, position=(0.175, 0.0, 0.0))
            self.label_env.position = (face + 0.25, Y_SLAVE + 0.35, 1.0)
        elif environment == "wall":
            colour, opacity, name = wall_look(e.wall_stiffness_Npm)
            self._env_nodes.append(sc.add_box("/env/wall", color=colour, dimensions=(0.3, 0.5, 0.6),
                                              position=(W * e.wall_m + 0.15, Y_SLAVE, 0.3), opacity=opacity))
            self.label_env.text = f"{name} wall, {e.wall_stiffness_Npm:.3g} N/m"
            self.label_env.position = (W * e.wall_m + 0.15, Y_SLAVE + 0.35, 1.0)
        elif environment == "spring":
            x0 = W * e.spring_m
            self.spring = sc.add_line_segments("/env/spring", spring_points(x0, x0 + 0.5, Y_SLAVE, 0.35),
                                               (200, 200, 90), line_width=3.0)
            self._env_nodes.append(self.spring)
            self._env_nodes.append(sc.add_box("/env/anchor", color=STEEL, dimensions=(0.05, 0.4, 0.4),
                                              position=(x0 + 0.52, Y_SLAVE, 0.35)))
            self.label_env.text = f"spring {e.spring_stiffness_Npm:.3g} N/m"
            self.label_env.position = (x0 + 0.52, Y_SLAVE + 0.35, 1.0)
        elif environment == "hunt_crossley":
            # a soft-faced block: the contact stiffens as it is pressed in (k d^n), and its
            # damping grows with the penetration, so it never pulls at release
            x0 = W * e.hc_m
            self._env_nodes.append(sc.add_box("/env/hc_block", color=STEEL, dimensions=(0.3, 0.5, 0.6),
                                              position=(x0 + 0.17, Y_SLAVE, 0.3)))
            self._env_nodes.append(sc.add_box("/env/hc_face", color=(90, 140, 200),
                                              dimensions=(0.04, 0.5, 0.6), position=(x0 + 0.02, Y_SLAVE, 0.3),
                                              opacity=0.85))
            self.label_env.text = (f"Hunt-Crossley contact: k d^{e.hc_exponent:g} "
                                   f"(1 + {e.hc_damping_spm:g} v), k = {e.hc_stiffness_Npmn:.3g}")
            self.label_env.position = (x0 + 0.17, Y_SLAVE + 0.35, 1.0)

    # -- per frame ---------------------------------------------------------------------
    def update(self, s: dict, now: float, impact: float, twin: dict | None, params: core.SimParams,
               operator: str = "hand", robot_x: float = 0.0, twin_mode: str = "") -> None:
        """Move everything to sample ``s`` (see core.CHANNELS); ``impact`` is the
        largest new contact force since the last frame (0 if none)."""
        e = params.environment
        xm, xs, xt = W * s["x_m"], W * s["x_s"], W * s["target"]
        hand = operator in ("hand", "hammer")
        if impact > 0.5:
            self._flash_until = now + 0.15
            self.flash.scale = float(np.clip(0.5 + impact / 40.0, 0.5, 3.0))
        with self.server.atomic():
            self.master.position = (xm, Y_MASTER, 0.06)
            self.ghost.visible = self.hand_line.visible = hand
            if hand:
                self.ghost.position = (xt, Y_MASTER, GHOST_Z)
                self.hand_line.points = np.array([[[xt, Y_MASTER, GHOST_Z - 0.07], [xm, Y_MASTER, 0.34]]],
                                                 np.float32)
            robot = operator == "robot"
            self.robot.visible = self.robot_link.visible = robot
            if robot:
                xr = W * robot_x - 0.35  # the robot stands behind the master, at its own position
                self.robot.position = (xr, Y_MASTER, 0.1)
                self.robot_link.points = np.array([[[xr + 0.1, Y_MASTER, 0.1], [xm - 0.11, Y_MASTER, 0.1]]],
                                                  np.float32)
            self.slave.position = (xs - 0.08, Y_SLAVE, 0.06)
            self.flash.position = (xs, Y_SLAVE, 0.35)
            self.flash.visible = now < self._flash_until
            self.arrow_m.points = _arrow(xm, -s["f_m"], Y_MASTER - 0.2, 0.2)
            self.arrow_s.points = _arrow(xs, -s["f_s"], Y_SLAVE + 0.2, 0.35)
            who = {"robot": "robot", "constant": "force source", "hammer": "hand"}.get(operator, "hand")
            self.label_m.text = f"master: {who} {s['f_op']:+.1f} N, feels {-s['f_m']:+.1f} N"
            self.label_s.text = f"slave: contact {s['f_env']:.1f} N, feels {-s['f_s']:+.1f} N"
            if self.nail is not None:
                self.nail.position = (W * (e.nail_m + s["nail_depth"]), Y_SLAVE, 0.35)
                self.label_env.text = f"nail {1e3 * s['nail_depth']:.2f} / {1e3 * e.nail_length_m:.0f} mm"
            if self.spring is not None:
                x0 = W * max(e.spring_m, s["x_s"])  # the hammer's face pushes the free end
                self.spring.points = spring_points(x0, W * e.spring_m + 0.5, Y_SLAVE, 0.35)
            self.twin.visible = twin is not None
            if twin is not None:
                self.twin.position = (W * twin["x_s"] - 0.08, Y_SLAVE, 0.06)
                self.label_twin.text = f"twin {twin_mode}"

