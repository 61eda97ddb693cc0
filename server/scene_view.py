"""The viser 3D view of a session (read-only: it shows, the authenticated API controls).

Static parts (floor grid, obstacles, objects with labels) are drawn once per scene; every frame
moves the robot and its camera fan, repaints the heatmap of the chosen layer, redraws the gesture
cone and the human, and updates the charts and the latest camera frame: with the robot's
detections, or, after an instruction grounded on that frame, the Set-of-Marks marks that match
the words (`server.frame.matching_marks`), each with its number and kappa (the best in green).
The view reads nothing of the session: it is a listener of published frames (`Published`,
immutable), and draws the newest on its own thread, so a slow browser or a big scene never holds
up the session loop. Every user-supplied text in the side panel goes through
`server.text.markdown_text` (viser renders Markdown as HTML).
"""

from __future__ import annotations

import itertools
import math
import threading
from typing import Any

import numpy as np
import viser

from legs_core.config import VisionConfig
from legs_core.world import World
from robot_bridge import LookResult
from robot_bridge.sim import object_colour

from .colormap import OBSTACLE, colourise, css_gradient
from .frame import Frame, FrameFound, HistoryPoint, Published, matching_marks
from .grounding import InstructionGrounding
from .session import Session
from .stream import dequantise
from .text import markdown_text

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


def fan_segments(pose: tuple[int, int, int], world: World, vision: VisionConfig) -> np.ndarray:
    """(N, 2, 3) segments of the camera fan from grid `pose`, in the map frame, clipped to the map."""
    x, y, heading = pose
    cs, yaw = world.cell_size, heading * math.pi / 2
    rotation = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    flat = fan_outline(vision.fov_deg, vision.max_range)[..., :2] @ rotation.T + (
        (x + 0.5) * cs,
        (y + 0.5) * cs,
    )
    size = (world.width * cs, world.height * cs)
    kept = [seg for seg in (clip_segment(a, b, size) for a, b in flat) if seg is not None]
    segments = np.zeros((len(kept), 2, 3))
    if kept:
        segments[..., :2] = kept
    return segments


def clip_segment(a: np.ndarray, b: np.ndarray, size: tuple[float, float]) -> np.ndarray | None:
    """The part of segment a-b inside [0, size[0]] x [0, size[1]] (Liang-Barsky), None if none."""
    d, lo, hi = b - a, 0.0, 1.0
    for k in (0, 1):
        for p, q in ((-d[k], a[k]), (d[k], size[k] - a[k])):
            if p == 0:
                if q < 0:
                    return None
                continue
            t = q / p
            lo, hi = (max(lo, t), hi) if p < 0 else (lo, min(hi, t))
    return None if lo > hi else np.array([a + lo * d, a + hi * d])


def layer_text(frame: Frame) -> str | None:
    """The quantised map of the frame's chosen layer (None: that modality has no evidence yet)."""
    return frame.belief if frame.layer == "belief" else frame.layers.get(frame.layer)


def layer_image(text: str | None, world: World) -> np.ndarray:
    """RGB image of a quantised layer, one block of pixels per cell, row 0 = map row 0."""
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
        self._latest: Published | None = None
        self._wake = threading.Event()
        self._world: World | None = None
        self._look: LookResult | None = None  # the look drawn last (held, so it is not a reused id)
        self._grounding: InstructionGrounding | None = None  # the instruction whose marks were drawn on it
        self._cone: tuple[float, ...] | None = None
        self._eye: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
        self._build_gui()
        server.on_client_connect(self._aim)
        threading.Thread(target=self._draw_forever, name="legs-scene-view", daemon=True).start()

    def attach(self, session: Session) -> None:
        """Follow `session`: every frame it publishes is drawn (the newest one, when busy)."""
        session.add_listener(self.offer)

    def _aim(self, client: viser.ClientHandle) -> None:
        """Point a viewer's camera at the whole map, from the robot's start side."""
        if self._eye is not None:
            client.camera.position, client.camera.look_at = self._eye

    def offer(self, published: Published) -> None:
        self._latest = published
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
            published = self._latest
            if published is None:
                continue
            try:
                self.draw(published)
            except Exception as exc:  # a drawing bug must not end the view
                self._status.content = f"**3D view error:** {exc}"

    def draw(self, published: Published) -> None:
        """Bring the scene up to `published` (runs on the view's thread)."""
        world, frame = published.world, published.frame
        with self.server.atomic():
            if world is not self._world:
                self._draw_static(world, frame)
            self._draw_robot(world, frame, published.vision)
            self._heatmap.image = layer_image(layer_text(frame), world)
            self._draw_target(world, frame)
            self._draw_cone(world, frame)
            self._draw_charts(published.history, frame.target is not None)
            self._status.content = status_markdown(frame)
        self._draw_camera(published.look, published.grounding)

    def _draw_static(self, world: World, frame: Frame) -> None:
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
            layer_image(layer_text(frame), world),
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
        self._target_ring = scene.add_cylinder(
            "/target", radius=0.22, height=0.02, color=TARGET_GOLD, visible=False
        )
        self._eye = ((size[0] * 0.5, -size[1] * 0.3, max(size) * 0.85), (size[0] / 2, size[1] / 2, 0.0))
        self.server.initial_camera.position, self.server.initial_camera.look_at = self._eye
        for client in self.server.get_clients().values():
            self._aim(client)
        self._world, self._cone = world, None

    def _draw_robot(self, world: World, frame: Frame, vision: VisionConfig) -> None:
        x, y, heading = frame.pose
        cs = world.cell_size
        self._robot.position = ((x + 0.5) * cs, (y + 0.5) * cs, 0.0)
        self._robot.wxyz = yaw_wxyz(heading * math.pi / 2)
        self.server.scene.add_line_segments(  # in the map frame: clipped to the map, not the robot's
            "/fan",
            fan_segments(frame.pose, world, vision),
            colors=(60, 190, 255),
            thickness=2.5,
            thickness_units="screen",
            position=(0, 0, 0.03),
        )

    def _draw_target(self, world: World, frame: Frame) -> None:
        target = frame.target
        self._target_ring.visible = target is not None
        if target is not None:
            cx, cy = world.object(target).cell
            self._target_ring.position = ((cx + 0.5) * world.cell_size, (cy + 0.5) * world.cell_size, 0.01)

    def _draw_cone(self, world: World, frame: Frame) -> None:
        cone = frame.cone
        key = None if cone is None else (*cone.apex, *cone.axis, cone.sigma_deg)
        if key == self._cone:
            return
        self._cone = key
        scene = self.server.scene
        if cone is None:
            for name in ("/gesture/cone", "/gesture/human", "/gesture/head", "/gesture/arm"):
                scene.remove_by_name(name)
            return
        apex, axis = np.array(cone.apex), np.array(cone.axis)
        length = _cone_length(apex, axis, (world.width * world.cell_size, world.height * world.cell_size))
        wire = cone_wire(apex, axis, math.radians(cone.sigma_deg), length)  # opening: one sigma_g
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

    def _draw_charts(self, history: tuple[HistoryPoint, ...], reveal: bool) -> None:
        points = list(history) * 2 if len(history) < 2 else list(history)
        points = points or [HistoryPoint(0, 0.0, 0.0, None)] * 2
        steps = np.array([p.step for p in points], dtype=float)
        self._entropy.data = (steps, np.array([p.entropy for p in points]))
        self._maxb.data = (steps, np.array([p.max_belief for p in points]))
        self._target.visible = reveal
        if reveal:
            self._target.data = (steps, np.array([p.target_belief or 0.0 for p in points]))

    def _draw_camera(self, look: LookResult | None, grounding: InstructionGrounding | None) -> None:
        if look is None or not look.frames or (look is self._look and grounding is self._grounding):
            return
        self._look, self._grounding = look, grounding
        try:
            self._camera.image = camera_panel(look, grounding)
        except ImportError:  # no OpenCV to draw with: the frame as it came
            self._camera.image = look.frames[0].image


def camera_panel(look: LookResult, grounding: InstructionGrounding | None) -> np.ndarray:
    """The look's first frame with the Set-of-Marks marks of `grounding` that match the words
    when it was grounded on this look (each numbered and captioned with its kappa, the best in
    green), else with the robot's detections."""
    from legs_core.perception.draw import draw_marks

    frame = look.frames[0]
    grounded = grounding.marks if grounding is not None and grounding.look is look else ()
    marks = matching_marks([m for m in grounded if m.source == frame.source])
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


def status_markdown(frame: Frame) -> str:
    """The side panel's status; user-supplied text (instructions, ids, labels) escaped."""
    lines = [
        f"**Step {frame.step}** · {frame.status} · solver `{markdown_text(frame.solver)}`"
        + (f" · last action **{frame.action}**" if frame.action else ""),
        f"entropy {frame.entropy:.2f} nats · max belief {frame.max_belief:.3f}"
        + (f" · target belief {frame.target_belief:.3f}" if frame.target_belief is not None else ""),
    ]
    for text in frame.instructions:
        lines.append(f"instruction: “{markdown_text(text)}”")
    if frame.found is not None:
        lines.append(found_markdown(frame.found))
    if frame.error:
        lines.append(f"⚠ {markdown_text(frame.error)}")
    elif frame.outcome is not None and frame.outcome.outcome != "done":
        lines.append(f"{frame.outcome.action} {frame.outcome.outcome}: {markdown_text(frame.outcome.reason)}")
    lines.append(f"showing layer: **{frame.layer}**")
    return "  \n".join(lines)


def found_markdown(found: FrameFound) -> str:
    """The result of FIND: what it named and, when known, whether it was right."""
    what = markdown_text(found.label or found.object_id) if found.object_id else f"cell {found.cell}"
    if found.cell < 0:
        what = "nothing in view"
    verdict = "" if found.success is None else (" ✔ correct" if found.success else " ✘ wrong")
    return f"**FIND → {what}**{verdict}"
