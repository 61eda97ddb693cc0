"""The viser 3D view of a session (read-only: it shows, the authenticated API controls).

Static parts (floor grid, obstacles, objects with labels) are drawn once per scene; every frame
moves the robot and its camera fan, repaints the heatmap of the chosen layer, redraws the gesture
cone and the human, and updates the charts and the latest camera frame: with the robot's
detections, or, after an instruction grounded on that frame, its Set-of-Marks marks, each with
its number and kappa (the best in green). Drawing runs on the view's own thread from the newest
frame, so a slow browser or a big scene never holds up the session loop.
"""

from __future__ import annotations

import itertools
import math
import threading
from typing import Any

import numpy as np
import viser

from legs_core.world import World
from robot_bridge import LookResult
from robot_bridge.sim import object_colour

from .colormap import OBSTACLE, colourise, css_gradient
from .grounding import Grounding
from .session import Session
from .stream import Frame, dequantise

PIXELS_PER_CELL = 16
TARGET_GOLD = (255, 196, 0)
_STEP_SCALES: dict[str, Any] = {"x": {"time": False}}  # x is the step number, not a time


def yaw_wxyz(yaw: float) -> tuple[float, float, float, float]:
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def fan_outline(fov_deg: float, radius: float, segments: int = 24) -> np.ndarray:
    """(N, 2, 3) line segments of the camera fan in the robot frame (x forward): two edges and the arc.

    Lines, not a filled sector: a translucent surface would hide the heatmap cells under it."""
    angles = np.radians(np.linspace(-fov_deg / 2, fov_deg / 2, segments + 1))
    rim = np.stack([radius * np.cos(angles), radius * np.sin(angles), np.zeros_like(angles)], axis=1)
    origin = np.zeros(3)
    return np.array([[origin, rim[0]], [origin, rim[-1]], *itertools.pairwise(rim)])


def cone_wire(
    apex: np.ndarray,
    axis: np.ndarray,
    half_angle: float,
    length: float,
    generators: int = 12,
    segments: int = 36,
) -> np.ndarray:
    """(N, 2, 3) line segments of a cone from `apex` along unit `axis`: its axis, generators and rim."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    phi = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    radius = length * math.tan(half_angle)
    ring = apex + length * axis + radius * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
    rim = [[ring[k], ring[(k + 1) % segments]] for k in range(segments)]
    spokes = [[apex, ring[k]] for k in range(0, segments, segments // generators)]
    return np.array([[apex, apex + length * axis], *spokes, *rim])


def layer_image(frame: dict[str, Any], world: World) -> np.ndarray:
    """RGB image of the frame's chosen layer, one block of pixels per cell, row 0 = map row 0."""
    name = frame.get("layer", "belief")
    text = frame["belief"] if name == "belief" else frame["layers"].get(name)
    h, w = world.shape
    values = np.zeros(h * w) if text is None else dequantise(text, 1.0)
    rgb = colourise(values.reshape(h, w)).astype(float)
    rgb[world.obstacles] = OBSTACLE
    rgb = rgb.astype(np.uint8)  # viser lays image row 0 along the image's -y edge: map row 0, as it is
    return np.repeat(np.repeat(rgb, PIXELS_PER_CELL, axis=0), PIXELS_PER_CELL, axis=1)


class SceneView:
    """Draws one session into a viser server's shared scene and GUI."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self._session: Session | None = None
        self._latest: Frame | None = None
        self._wake = threading.Event()
        self._world: World | None = None
        self._look: LookResult | None = None  # the look drawn last (held, so it is not a reused id)
        self._grounding: Grounding | None = None  # the instruction whose marks were drawn on it
        self._cone: tuple[float, ...] | None = None
        self._eye: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
        self._build_gui()
        server.on_client_connect(self._aim)
        threading.Thread(target=self._draw_forever, name="legs-scene-view", daemon=True).start()

    def attach(self, session: Session) -> None:
        """Follow `session`: every frame it publishes is drawn (the newest one, when busy)."""
        self._session = session
        session.add_listener(self.offer)

    def _aim(self, client: viser.ClientHandle) -> None:
        """Point a viewer's camera at the whole map, from the robot's start side."""
        if self._eye is not None:
            client.camera.position, client.camera.look_at = self._eye

    def offer(self, frame: Frame) -> None:
        self._latest = frame
        self._wake.set()

    # --- GUI ----------------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        # no share button: it would let any viewer publish the view through viser's share server
        gui.configure_theme(
            control_width="medium", show_logo=False, show_share_button=False, brand_color=(40, 90, 200)
        )
        gui.main_panel.dock_right()
        self._status = gui.add_markdown("**LEGS** — waiting for the session")
        gui.add_html(
            f'<div style="font:12px sans-serif;padding:0 4px">'
            f'<div style="height:12px;border-radius:3px;background:{css_gradient()}"></div>'
            f'<div style="display:flex;justify-content:space-between"><span>0</span>'
            f"<span>belief / likelihood (relative to the best cell)</span><span>max</span></div>"
            '<div style="margin-top:4px;color:#555"><b style="color:#1ea0e6">cyan</b>: camera fan · '
            '<b style="color:#f07828">orange</b>: pointing cone (one sigma_g) · '
            '<b style="color:#d6a000">gold</b>: true target (when revealed)</div></div>'
        )
        self._camera = gui.add_image(np.full((120, 160, 3), 230, dtype=np.uint8), label="Robot camera")
        empty = (np.zeros(1), np.zeros(1))
        self._entropy = gui.add_uplot(
            empty,
            ({"label": "step"}, {"label": "entropy (nats)", "stroke": "#2859c5", "width": 2}),
            title="Entropy",
            aspect=2.2,
            scales=_STEP_SCALES,
        )
        self._maxb = gui.add_uplot(
            empty,
            ({"label": "step"}, {"label": "max belief", "stroke": "#c5283d", "width": 2}),
            title="Max belief",
            aspect=2.2,
            scales={**_STEP_SCALES, "y": {"auto": False, "range": [0, 1]}},
        )
        self._target = gui.add_uplot(
            empty,
            ({"label": "step"}, {"label": "target belief", "stroke": "#d69a00", "width": 2}),
            title="Target belief",
            aspect=2.2,
            visible=False,
            scales={**_STEP_SCALES, "y": {"auto": False, "range": [0, 1]}},
        )

    # --- drawing ------------------------------------------------------------------------------
    def _draw_forever(self) -> None:
        while True:
            self._wake.wait()
            self._wake.clear()
            frame, session = self._latest, self._session
            if frame is None or session is None:
                continue
            try:
                self.draw(session, frame)
            except Exception as exc:  # a drawing bug must not end the view
                self._status.content = f"**3D view error:** {exc}"

    def draw(self, session: Session, frame: Frame) -> None:
        """Bring the scene up to `frame` (runs on the view's thread)."""
        world, data = session.world, frame.data
        with self.server.atomic():
            if world is not self._world:
                self._draw_static(session, world)
            self._draw_robot(world, data)
            self._heatmap.image = layer_image(data, world)
            self._draw_target(world, data)
            self._draw_cone(world, data)
            self._draw_charts(session, "target" in data)
            self._status.content = _status_markdown(data)
        self._draw_camera(session)

    def _draw_static(self, session: Session, world: World) -> None:
        scene, cs = self.server.scene, world.cell_size
        scene.reset()
        size = (world.width * cs, world.height * cs)
        centre = (size[0] / 2, size[1] / 2)
        scene.add_grid(
            "/floor/grid",
            size[0],
            size[1],
            cell_size=cs,
            section_size=cs * 5,
            position=(*centre, 0.002),
            cell_color=(120, 120, 130),
            section_color=(80, 80, 90),
        )
        self._heatmap = scene.add_image(
            "/floor/heatmap",
            layer_image(session.frame().data, world),
            size[0],
            size[1],
            format="png",
            position=(*centre, 0.0),
            receive_shadow=False,
        )
        for i, (y, x) in enumerate(zip(*np.nonzero(world.obstacles), strict=True)):
            scene.add_box(
                f"/obstacles/{i}",
                color=(110, 112, 122),
                dimensions=(cs, cs, 0.8),
                position=((x + 0.5) * cs, (y + 0.5) * cs, 0.4),
            )
        for obj in world.objects:
            x, y = (obj.cell[0] + 0.5) * cs, (obj.cell[1] + 0.5) * cs
            top = max(obj.height, 0.12)
            if obj.height > 0.05:
                scene.add_cylinder(
                    f"/objects/{obj.id}/stand",
                    radius=0.04,
                    height=obj.height,
                    color=(150, 150, 150),
                    position=(x, y, obj.height / 2),
                )
            scene.add_icosphere(
                f"/objects/{obj.id}/body",
                radius=0.12,
                color=object_colour(dict(obj.attributes), obj.id),
                position=(x, y, top),
            )
            scene.add_label(
                f"/objects/{obj.id}/label",
                f"{obj.id}: {obj.description}",
                position=(x, y, top + 0.2),
                anchor="bottom-center",
                font_screen_scale=0.8,
            )
        robot = scene.add_frame("/robot", show_axes=False)
        self._robot = robot
        scene.add_box(
            "/robot/body", color=(245, 190, 30), dimensions=(0.45, 0.25, 0.18), position=(0, 0, 0.35)
        )
        scene.add_box(
            "/robot/head", color=(40, 40, 40), dimensions=(0.08, 0.2, 0.1), position=(0.26, 0, 0.42)
        )
        for i, (dx, dy) in enumerate(((0.16, 0.1), (0.16, -0.1), (-0.16, 0.1), (-0.16, -0.1))):
            scene.add_cylinder(
                f"/robot/leg{i}", radius=0.025, height=0.3, color=(60, 60, 60), position=(dx, dy, 0.15)
            )
        vision = session.config.vision
        scene.add_line_segments(
            "/robot/fan",
            fan_outline(vision.fov_deg, vision.max_range),
            colors=(60, 190, 255),
            thickness=2.5,
            thickness_units="screen",
            position=(0, 0, 0.03),
        )
        self._target_ring = scene.add_cylinder(
            "/target", radius=0.22, height=0.02, color=TARGET_GOLD, visible=False
        )
        self._eye = ((size[0] * 0.5, -size[1] * 0.3, max(size) * 0.85), (size[0] / 2, size[1] / 2, 0.0))
        self.server.initial_camera.position, self.server.initial_camera.look_at = self._eye
        for client in self.server.get_clients().values():
            self._aim(client)
        self._world, self._cone = world, None

    def _draw_robot(self, world: World, data: dict[str, Any]) -> None:
        x, y, heading = data["pose"]
        cs = world.cell_size
        self._robot.position = ((x + 0.5) * cs, (y + 0.5) * cs, 0.0)
        self._robot.wxyz = yaw_wxyz(heading * math.pi / 2)

    def _draw_target(self, world: World, data: dict[str, Any]) -> None:
        target = data.get("target")
        self._target_ring.visible = target is not None
        if target is not None:
            cx, cy = world.object(target).cell
            self._target_ring.position = ((cx + 0.5) * world.cell_size, (cy + 0.5) * world.cell_size, 0.01)

    def _draw_cone(self, world: World, data: dict[str, Any]) -> None:
        cone = data.get("cone")
        key = None if cone is None else tuple(cone["apex"] + cone["axis"] + [cone["sigma_deg"]])
        if key == self._cone:
            return
        self._cone = key
        scene = self.server.scene
        if cone is None:
            for name in ("/gesture/cone", "/gesture/human", "/gesture/head", "/gesture/arm"):
                scene.remove_by_name(name)
            return
        apex, axis = np.array(cone["apex"]), np.array(cone["axis"])
        length = _cone_length(apex, axis, (world.width * world.cell_size, world.height * world.cell_size))
        wire = cone_wire(apex, axis, math.radians(cone["sigma_deg"]), length)  # opening: one sigma_g
        colours = np.tile(np.array([255, 120, 40], dtype=np.uint8), (len(wire), 2, 1))
        colours[0] = (230, 40, 20)  # the axis, darker
        scene.add_line_segments(
            "/gesture/cone", wire, colors=colours, thickness=2.0, thickness_units="screen"
        )
        flat = np.array([axis[0], axis[1], 0.0])
        flat = flat / (np.linalg.norm(flat) or 1.0)
        body = apex - 0.35 * flat
        shoulder = np.array([body[0], body[1], apex[2] + 0.15])
        scene.add_cylinder(
            "/gesture/human",
            radius=0.14,
            height=1.35,
            color=(70, 130, 180),
            position=(body[0], body[1], 0.675),
        )
        scene.add_icosphere(
            "/gesture/head", radius=0.12, color=(240, 200, 170), position=(body[0], body[1], 1.5)
        )
        scene.add_line_segments(
            "/gesture/arm",
            np.array([[shoulder, apex]]),
            colors=(240, 200, 170),
            thickness=6.0,
            thickness_units="screen",
        )

    def _draw_charts(self, session: Session, reveal: bool) -> None:
        history = list(session.episode.history)
        if len(history) < 2:
            history = history * 2 if history else [(0, 0.0, 0.0, None)] * 2
        steps = np.array([h[0] for h in history], dtype=float)
        self._entropy.data = (steps, np.array([h[1] for h in history]))
        self._maxb.data = (steps, np.array([h[2] for h in history]))
        self._target.visible = reveal
        if reveal:
            self._target.data = (steps, np.array([h[3] or 0.0 for h in history]))

    def _draw_camera(self, session: Session) -> None:
        look, grounding = session.episode.look, session.episode.grounding
        if look is None or not look.frames or (look is self._look and grounding is self._grounding):
            return
        self._look, self._grounding = look, grounding
        try:
            self._camera.image = camera_panel(look, grounding)
        except ImportError:  # no OpenCV to draw with: the frame as it came
            self._camera.image = look.frames[0].image


def camera_panel(look: LookResult, grounding: Grounding | None) -> np.ndarray:
    """The look's first frame with the Set-of-Marks marks of `grounding` when it was grounded on
    this look (each numbered and captioned with its kappa, the best in green), else with the
    robot's detections."""
    from legs_core.perception.draw import draw_marks

    frame = look.frames[0]
    grounded = grounding.marks if grounding is not None and grounding.look is look else ()
    marks = [m for m in grounded if m.source == frame.source]
    if not marks:
        return draw_marks(frame.image, [d.bbox for d in look.detections])
    best = max(marks, key=lambda m: m.kappa).number
    return draw_marks(frame.image, [m.box for m in marks], best, [f"{m.kappa:.2f}" for m in marks])


def _cone_length(apex: np.ndarray, axis: np.ndarray, size: tuple[float, float]) -> float:
    """How far to draw the cone: until its axis meets the floor or leaves the map."""
    ends = []
    if axis[2] < -1e-6:
        ends.append(apex[2] / -axis[2])
    for k in (0, 1):
        if abs(axis[k]) > 1e-6:
            ends.append(((size[k] if axis[k] > 0 else 0.0) - apex[k]) / axis[k])
    positive = [t for t in ends if t > 0]
    return float(min(positive)) if positive else 1.0


def _status_markdown(data: dict[str, Any]) -> str:
    lines = [
        f"**Step {data['step']}** · {data['status']} · solver `{data['solver']}`"
        + (f" · last action **{data['action']}**" if data.get("action") else ""),
        f"entropy {data['entropy']:.2f} nats · max belief {data['max_belief']:.3f}"
        + (f" · target belief {data['target_belief']:.3f}" if "target_belief" in data else ""),
    ]
    if data.get("instruction"):
        lines.append(f"instruction: “{data['instruction']}”")
    if data.get("found"):
        found = data["found"]
        verdict = "" if found["success"] is None else (" ✔ correct" if found["success"] else " ✘ wrong")
        lines.append(f"FIND → {found['object_id'] or 'cell ' + str(found['cell'])}{verdict}")
    lines.append(f"showing layer: **{data.get('layer', 'belief')}**")
    return "  \n".join(lines)
