"""The 3D scene: a rail with the master device in front and the slave hammer behind it,
a block of wood with a nail (or a steel wall, or a spring) in front of the hammer.

The world is the simulation's x axis scaled by ``W`` (1 mm of travel = 1 cm on
screen), so the hardware is a comfortable size for the camera. The master's handle is
draggable along x: the drag moves the hand target (drawn as a translucent ghost hand);
the solid master shows where the device really is.
"""

from __future__ import annotations

import numpy as np
import viser

import core

W = 10.0  # world units per metre of travel
Y_MASTER, Y_SLAVE = -0.45, 0.45
FORCE_SCALE = 0.04  # world units per newton of force arrow
ORANGE, STEEL, SLAVE_BLUE, WOOD = (240, 140, 30), (150, 155, 165), (60, 120, 220), (160, 110, 60)


def _arrow(x0: float, f: float, y: float, z: float) -> np.ndarray:
    """One arrow of length ~ |f| starting at x0, pointing along the force's direction."""
    length = float(np.clip(f * FORCE_SCALE, -1.5, 1.5))
    if abs(length) < 1e-3:
        length = 1e-3
    return np.array([[[x0, y, z], [x0 + length, y, z]]], dtype=np.float32)


class Scene:
    """Builds the nodes once and moves them at screen rate."""

    def __init__(self, server: viser.ViserServer, params: core.SimParams):
        self.server = server
        sc = server.scene
        sc.set_up_direction("+z")
        cam = server.initial_camera
        cam.position = (0.4, -2.3, 1.5)
        cam.look_at = (0.4, 0.05, 0.1)
        sc.add_box("/base", color=(55, 60, 70), dimensions=(2.4, 1.5, 0.04), position=(0.5, 0.0, -0.04))
        for y in (Y_MASTER, Y_SLAVE):
            sc.add_box(f"/rail{y:+.2f}", color=(90, 95, 105), dimensions=(2.1, 0.06, 0.03),
                       position=(0.5, y, -0.005))
        sc.add_label("/label/master", "master (operator side)", position=(-0.45, Y_MASTER - 0.25, 0.0))
        sc.add_label("/label/slave", "slave (hammer)", position=(-0.45, Y_SLAVE + 0.25, 0.0))
        # master device: carriage + the handle the user grabs
        self.master = sc.add_box("/master", color=(200, 200, 210), dimensions=(0.22, 0.22, 0.12),
                                 position=(0.0, Y_MASTER, 0.06))
        self.handle = sc.add_cylinder("/master/handle", radius=0.06, height=0.28, color=ORANGE,
                                      position=(0.0, 0.0, 0.2))
        self.ghost = sc.add_icosphere("/ghost_hand", radius=0.09, color=(255, 220, 180),
                                      position=(0.0, Y_MASTER, 0.42), opacity=0.35)
        self.hand_line = sc.add_line_segments("/hand_spring", np.zeros((1, 2, 3), np.float32),
                                              (255, 220, 180), line_width=3.0)
        # slave: carriage + hammer head whose +x face is x_s
        self.slave = sc.add_box("/slave", color=SLAVE_BLUE, dimensions=(0.22, 0.22, 0.12),
                                position=(0.0, Y_SLAVE, 0.06))
        sc.add_box("/slave/arm", color=(120, 80, 50), dimensions=(0.05, 0.05, 0.3), position=(0.0, 0.0, 0.2))
        sc.add_box("/slave/head", color=STEEL, dimensions=(0.16, 0.12, 0.12), position=(0.0, 0.0, 0.35))
        self.twin = sc.add_box("/twin", color=(240, 80, 80), dimensions=(0.22, 0.22, 0.12),
                               position=(0.0, Y_SLAVE, 0.06), visible=False, opacity=0.35)
        sc.add_box("/twin/head", color=(240, 80, 80), dimensions=(0.16, 0.12, 0.12),
                   position=(0.0, 0.0, 0.35), opacity=0.35)
        self.flash = sc.add_icosphere("/flash", radius=0.12, color=(255, 240, 90),
                                      position=(0.0, Y_SLAVE, 0.35), visible=False)
        # forces: what the master's RFOB feels (red) and what the slave's feels (blue)
        self.arrow_m = sc.add_arrows("/force_m", _arrow(0.0, 0.0, Y_MASTER - 0.2, 0.2), (230, 60, 60),
                                     shaft_radius=0.015, head_radius=0.04, head_length=0.08)
        self.arrow_s = sc.add_arrows("/force_s", _arrow(0.0, 0.0, Y_SLAVE + 0.2, 0.35), (60, 130, 240),
                                     shaft_radius=0.015, head_radius=0.04, head_length=0.08)
        self.label_m = sc.add_label("/label/fm", "", position=(0.0, Y_MASTER - 0.35, 0.45))
        self.label_s = sc.add_label("/label/fs", "", position=(0.0, Y_SLAVE + 0.3, 0.6))
        self.label_nail = sc.add_label("/label/nail", "", position=(0.8, Y_SLAVE, 0.75))
        self._env_nodes: list = []
        self._flash_until = 0.0
        self.environment = ""
        self.build_environment("nail", params)

    # -- environments ------------------------------------------------------------------
    def build_environment(self, environment: str, params: core.SimParams) -> None:
        for n in self._env_nodes:
            n.remove()
        self._env_nodes = []
        sc = self.server.scene
        e = params.environment
        self.environment = environment
        self.nail = None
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
        elif environment == "wall":
            self._env_nodes.append(sc.add_box("/env/steel", color=STEEL, dimensions=(0.3, 0.5, 0.6),
                                              position=(W * e.wall_m + 0.15, Y_SLAVE, 0.3)))
        elif environment == "spring":
            x0 = W * e.spring_m
            t = np.linspace(0, 1, 120)
            pts = np.c_[x0 + 0.5 * t, Y_SLAVE + 0.08 * np.cos(2 * np.pi * 10 * t),
                        0.35 + 0.08 * np.sin(2 * np.pi * 10 * t)]
            self._env_nodes.append(sc.add_line_segments(
                "/env/spring", np.stack([pts[:-1], pts[1:]], axis=1).astype(np.float32), (200, 200, 90),
                line_width=3.0))
            self._env_nodes.append(sc.add_box("/env/anchor", color=STEEL, dimensions=(0.05, 0.4, 0.4),
                                              position=(x0 + 0.52, Y_SLAVE, 0.35)))

    # -- per frame ---------------------------------------------------------------------
    def update(self, s: dict, now: float, impact: float, twin: dict | None, nail_m: float) -> None:
        """Move everything to sample ``s`` (see core.CHANNELS); ``impact`` is the
        largest new contact force since the last frame (0 if none)."""
        xm, xs, xt = W * s["x_m"], W * s["x_s"], W * s["target"]
        if impact > 0.5:
            self._flash_until = now + 0.15
            self.flash.scale = float(np.clip(0.5 + impact / 40.0, 0.5, 3.0))
        with self.server.atomic():
            self.master.position = (xm, Y_MASTER, 0.06)
            self.ghost.position = (xt, Y_MASTER, 0.42)
            self.hand_line.points = np.array([[[xt, Y_MASTER, 0.42], [xm, Y_MASTER, 0.34]]], np.float32)
            self.slave.position = (xs - 0.08, Y_SLAVE, 0.06)
            self.flash.position = (xs, Y_SLAVE, 0.35)
            self.flash.visible = now < self._flash_until
            self.arrow_m.points = _arrow(xm, -s["f_m"], Y_MASTER - 0.2, 0.2)
            self.arrow_s.points = _arrow(xs, -s["f_s"], Y_SLAVE + 0.2, 0.35)
            self.label_m.text = (f"hand {s['f_op']:+.1f} N   felt {-s['f_m']:+.1f} N   "
                                 f"x_m {1e3 * s['x_m']:.1f} mm")
            self.label_s.text = (f"contact {s['f_env']:.1f} N   f_s {s['f_s']:+.1f} N   "
                                 f"x_s {1e3 * s['x_s']:.1f} mm")
            self.label_m.position = (xm, Y_MASTER - 0.3, 0.45)
            self.label_s.position = (xs, Y_SLAVE + 0.3, 0.62)
            if self.nail is not None:
                self.nail.position = (W * (nail_m + s["nail_depth"]), Y_SLAVE, 0.35)
                self.label_nail.text = f"nail depth {1e3 * s['nail_depth']:.2f} mm"
            else:
                self.label_nail.text = ""
            self.twin.visible = twin is not None
            if twin is not None:
                self.twin.position = (W * twin["x_s"] - 0.08, Y_SLAVE, 0.06)
