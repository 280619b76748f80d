"""The renderer: level, character, trail, markers, HUD and the raw-sensor inset, drawn with pyglet.

Needs a current GL context (create it with `game.render.context`); import this module only after
`context.configure(...)` (importing pyglet.gl fixes the windowing backend: X11/GLX or EGL).

One `Renderer` per window/context (vertex arrays do not cross contexts). Static geometry (the
level) is built once per level; the character, trail and inset are vertex lists whose buffers are
rewritten in place each frame (`np.frombuffer(vertex_list.position)[:] = ...`, the pattern of
pyglet's shapes). pyglet's Mat4 only carries the camera matrices into the shader.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pyglet
from pyglet import gl
from pyglet.math import Mat4

from game.render import geometry as geo
from game.render.camera import DEFAULT, CameraParams, camera_eye, camera_reset, camera_update, look_at, perspective
from game.render.shaders import lit_program, shadow_program, skin_program
from game.render.skin_scene import SceneGroup, ShadowGroup, ShadowView, SkinnedView

if TYPE_CHECKING:
    from collections.abc import Sequence

    from game.level import Level
    from game.render.snapshot import RenderSnapshot

SKY = (0.62, 0.74, 0.86)
INSET_BACKGROUND = (0.12, 0.13, 0.15)
GOAL = (0.95, 0.78, 0.10)
WAYPOINT = (0.25, 0.45, 0.95)
TRAIL = (1.00, 0.95, 0.35)
BODIES = ("skinned", "full", "capsules")     # the MakeHuman body (decimated / every vertex), the debug figure
CONFIDENCE_COLORS = ((0.85, 0.15, 0.15), (1.0, 0.70, 0.20), (0.92, 0.94, 0.98))   # none, inferred, tracked


def _f32(a: np.ndarray) -> list[float]:
    return np.asarray(a, dtype=np.float32).ravel().tolist()


def _write(vlist, name: str, data: np.ndarray) -> None:
    """Overwrite a vertex list attribute in place (the buffer is re-uploaded before drawing)."""
    region = getattr(vlist, name)                 # a ctypes view; getting it marks it dirty
    np.frombuffer(region, dtype=np.float32)[:] = np.asarray(data, dtype=np.float32).ravel()


def _colours(rgb, count: int) -> np.ndarray:
    c = np.ones((count, 4))
    c[:, :3] = rgb
    return c


class Renderer:
    """Draws a `Level` and `RenderSnapshot`s into the current context."""

    def __init__(self, level: Level, *, camera: CameraParams = DEFAULT, inset: bool = True,
                 trail_capacity: int = 2000, body: str = "skinned") -> None:
        if body not in BODIES:
            raise ValueError(f"body must be one of {', '.join(BODIES)}, not {body!r}")
        self.body = body
        self.program = lit_program()
        self.skin_program = skin_program()
        self.shadow_program = shadow_program()
        self.shadow_group = ShadowGroup(self.shadow_program)
        self.views: list[_CharacterView] = []
        self.camera_params = camera
        self.batch = pyglet.graphics.Batch()
        self.inset_batch = pyglet.graphics.Batch()
        self.hud_batch = pyglet.graphics.Batch()
        self.group = SceneGroup(self.program)
        self.inset_group = SceneGroup(self.program)
        self.show_inset = inset
        self.level_lists: list = []
        self.sensor_mesh = None
        self.sensor_list = None
        self.sensor_framing = (np.array([0.0, 0.0, 2.5]), 46.0)
        self.camera = None
        self.trail_capacity = trail_capacity
        idx = geo.trail_indices(trail_capacity)
        self.trail_list = self.program.vertex_list_indexed(
            2 * trail_capacity, gl.GL_TRIANGLES, idx.ravel().tolist(), batch=self.batch, group=self.group,
            position=("f", [0.0] * (6 * trail_capacity)),
            normal=("f", np.tile(geo.UP, 2 * trail_capacity).tolist()),
            colour=("f", _f32(_colours(TRAIL, 2 * trail_capacity))))
        self._trail_key = None
        self._hud_text = None
        self.hud_panel = pyglet.shapes.Rectangle(8, 8, 10, 10, color=(20, 22, 26, 170), batch=self.hud_batch)
        self.hud_label = pyglet.text.Label("", x=18, y=0, width=760, multiline=True, font_size=11,
                                           color=(245, 245, 245, 255), anchor_y="top", batch=self.hud_batch)
        self.inset_label = pyglet.text.Label("sensor (raw)", font_size=10, color=(230, 230, 230, 255),
                                             batch=self.hud_batch)
        self.set_level(level)

    # -- level ---------------------------------------------------------------------------------
    def set_level(self, level: Level) -> None:
        """Replace the static geometry (ground, obstacles, goal, waypoints)."""
        for vl in self.level_lists:
            vl.delete()
        self.level_lists = []
        self.level = level
        g = level.spec.ground
        v, n, t, c = geo.ground_mesh(g.size, g.center, g.cell, g.pattern, g.colors)
        self._static(v, n, t, np.c_[c, np.ones(len(c))])
        for ob, mesh in zip(level.obstacles, level.meshes, strict=True):
            v, n = geo.flat(mesh.vertices, mesh.faces, mesh.face_normals)
            self._static(v, n, np.arange(len(v)).reshape(-1, 3), _colours(ob.color, len(v)))
        if level.spec.goal is not None:
            goal = level.goal_center
            r = level.spec.goal.radius
            v, n, t = geo.disc(goal, r, 0.8 * r, y=0.012)
            self._static(v, n, t, _colours(GOAL, len(v)))
            v, n, t = geo.disc(goal, 0.8 * r, 0.0, y=0.008)
            self._static(v, n, t, _colours(np.add(GOAL, 1.0) / 2, len(v)))
            pole = geo.LimbMesh(np.array([[0, 1]]), 2, 0.05, 0.07)
            pole.update(np.array([goal, goal + [0.0, 2.2, 0.0]]))
            self._static(pole.positions, pole.normals, pole.indices, _colours(GOAL, pole.count))
        for w in level.waypoints:
            v, n, t = geo.disc(w, 0.22, 0.0, y=0.01, sections=24)
            self._static(v, n, t, _colours(WAYPOINT, len(v)))
        self.camera = None

    def _static(self, v: np.ndarray, n: np.ndarray, tris: np.ndarray, colours: np.ndarray) -> None:
        self.level_lists.append(self.program.vertex_list_indexed(
            len(v), gl.GL_TRIANGLES, np.asarray(tris).ravel().tolist(), batch=self.batch, group=self.group,
            position=("f", _f32(v)), normal=("f", _f32(n)), colour=("f", _f32(colours))))

    # -- per frame -----------------------------------------------------------------------------
    def update(self, snap: RenderSnapshot, dt: float, others: Sequence[RenderSnapshot] = ()) -> None:
        """Follow the character with the camera and refill the dynamic vertex lists; `others`:
        more characters to draw (the camera follows `snap`'s)."""
        if self.camera is None:
            self.camera = camera_reset(snap.position, snap.heading, self.camera_params)
        else:
            self.camera = camera_update(self.camera, snap.position, snap.heading, dt, self.camera_params)
        snaps = [snap, *others]
        for view in self.views[len(snaps):]:
            view.delete()
        del self.views[len(snaps):]
        for i, s in enumerate(snaps):
            if i == len(self.views):
                self.views.append(_CharacterView(self))
            self.views[i].update(s)
        self._update_trail(snap.trail)
        self._update_sensor(snap)
        self._update_hud(snap)

    def skinned_body(self, snap: RenderSnapshot):
        """The fitted body to draw a snapshot with, or None for capsules (the capsule view, or a
        snapshot without rotations or a character the body fits)."""
        if self.body == "capsules" or snap.rig is None or len(snap.rotations) != len(snap.positions):
            return None
        from game.body import fitted_body

        return fitted_body(snap.rig, "full" if self.body == "full" else "default")

    def _update_trail(self, trail: np.ndarray) -> None:
        key = (len(trail), tuple(trail[-1]) if len(trail) else None)
        if key == self._trail_key:
            return
        self._trail_key = key
        _write(self.trail_list, "position", geo.trail_ribbon(trail, self.trail_capacity))

    def _update_sensor(self, snap: RenderSnapshot) -> None:
        s = snap.sensor
        if s is None or not self.show_inset:
            return
        if self.sensor_mesh is None or self.sensor_mesh.n_bones != len(s.bones):
            if self.sensor_list is not None:
                self.sensor_list.delete()
            r = np.full(len(s.positions), 0.045)
            r[0] = 0.10                                               # head
            self.sensor_mesh = geo.LimbMesh(s.bones, len(s.positions), 0.035, r)
            m = self.sensor_mesh
            self.sensor_list = self.program.vertex_list_indexed(
                m.count, gl.GL_TRIANGLES, m.indices.ravel().tolist(), batch=self.inset_batch,
                group=self.inset_group, position=("f", [0.0] * (3 * m.count)),
                normal=("f", [0.0] * (3 * m.count)), colour=("f", [1.0] * (4 * m.count)))
        m = self.sensor_mesh
        m.update(s.positions)
        self.sensor_framing = self.frame_skeleton(s.positions)
        level = np.digitize(s.confidence, [0.25, 0.75])                # 0 none, 1 inferred, 2 tracked
        bone_level = level[s.bones].min(axis=1)
        table = np.asarray(CONFIDENCE_COLORS)
        colours = np.ones((m.count, 4))
        colours[:, :3] = m.per_vertex(table[bone_level], table[level])
        _write(self.sensor_list, "position", m.positions)
        _write(self.sensor_list, "normal", m.normals)
        _write(self.sensor_list, "colour", colours)

    def _update_hud(self, snap: RenderSnapshot) -> None:
        h = snap.hud

        def num(x: float, fmt: str = "{:.2f}") -> str:
            return "-" if x is None or not np.isfinite(x) else fmt.format(x)

        def pair(a: np.ndarray, fmt: str) -> str:
            a = np.atleast_1d(np.asarray(a, dtype=float))
            if np.all(np.isnan(a)):
                return "-"
            if np.all(a == a[0]):                          # shared by both feet (eq. 5)
                return num(a[0], fmt)
            return "/".join(num(x, fmt) for x in a)

        feet = " ".join(f"{side} {'DOWN' if c else 'up'}" for side, c in zip("LR", snap.in_contact, strict=True))
        lines = [
            f"{self.level.name}   t {h.time:6.1f} s   {num(h.fps, '{:.0f}')} fps" + ("   [PAUSED]" if h.paused else ""),
            f"state {h.state or '-'}" + ("   (collided)" if h.collided else ""),
            f"speed {num(h.speed)} m/s   target {num(h.target_speed)} m/s   cadence {num(h.cadence)} steps/s",
            f"contact p_max {pair(h.p_max, '{:.3f}')} m   v_max {pair(h.v_max, '{:.2f}')} m/s   {feet}",
        ]
        if h.text:
            lines += h.text.splitlines()
        lines.append("P/space pause  . step  R restart  N/1-9 level  Esc quit")
        text = "\n".join(lines)
        if text != self._hud_text:
            self._hud_text = text
            self.hud_label.text = text

    # -- drawing -------------------------------------------------------------------------------
    def view_proj(self, width: int, height: int) -> np.ndarray:
        """(4, 4) the main camera's projection times view for a framebuffer of this size."""
        eye, target = camera_eye(self.camera, self.camera_params)
        p = self.camera_params
        return perspective(p.fov, width / max(height, 1), p.near, p.far) @ look_at(eye, target)

    @staticmethod
    def light_for(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
        """A sun over the viewer's shoulder: it travels forward (along the view, horizontally), down,
        and a little to the right, so what the camera sees is lit whichever way it turns."""
        f = np.asarray(target, dtype=float) - eye
        f[1] = 0.0
        f /= max(np.linalg.norm(f), 1e-9)
        right = np.cross(f, geo.UP)
        d = f - 0.8 * geo.UP + 0.3 * right
        return d / np.linalg.norm(d)

    def inset_rect(self, width: int, height: int) -> tuple[int, int, int, int]:
        """(x, y, w, h) of the inset in framebuffer pixels: bottom right, a quarter of the height."""
        h = max(int(height * 0.32), 64)
        w = int(h * 0.75)
        margin = max(int(height * 0.02), 4)
        return width - w - margin, margin, w, h

    def draw(self, width: int, height: int, window_size: tuple[int, int] | None = None) -> None:
        """Draw a frame into the current framebuffer (width x height pixels)."""
        gl.glViewport(0, 0, width, height)
        gl.glClearColor(*SKY, 1.0)
        gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
        eye, target = camera_eye(self.camera, self.camera_params)
        self._uniforms(self.view_proj(width, height), self.light_for(eye, target))
        self.batch.draw()
        if self.show_inset and self.sensor_mesh is not None:
            x, y, w, h = self.inset_rect(width, height)
            gl.glEnable(gl.GL_SCISSOR_TEST)
            gl.glScissor(x, y, w, h)
            gl.glClearColor(*INSET_BACKGROUND, 1.0)
            gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
            gl.glViewport(x, y, w, h)
            self._uniforms(self._inset_view_proj(w, h), self.light_for(np.zeros(3), self.sensor_framing[0]))
            self.inset_batch.draw()
            gl.glDisable(gl.GL_SCISSOR_TEST)
            gl.glViewport(0, 0, width, height)
        self._layout_hud(width, height, window_size or (width, height))
        self.hud_batch.draw()

    def _uniforms(self, view_proj: np.ndarray, light_dir: np.ndarray) -> None:
        vp = Mat4(*view_proj.T.ravel().tolist())                          # column-major, as GL wants
        for program in (self.program, self.skin_program):
            program.use()
            program["view_proj"] = vp
            program["light_dir"] = tuple(light_dir.tolist())
            program["ambient"] = 0.45
            program.stop()
        self.shadow_program.use()
        self.shadow_program["view_proj"] = vp
        self.shadow_program.stop()

    def _inset_view_proj(self, w: int, h: int) -> np.ndarray:
        """What the sensor sees: from its origin toward the user, framed to the whole skeleton."""
        target, fov = self.sensor_framing
        return perspective(fov, w / max(h, 1), 0.1, 20.0) @ look_at(np.zeros(3), target)

    @staticmethod
    def frame_skeleton(points: np.ndarray, margin: float = 0.25) -> tuple[np.ndarray, float]:
        """(look-at point, vertical field of view in degrees) that fit a sensor-frame skeleton."""
        pts = points[np.isfinite(points).all(axis=1)]
        if len(pts) == 0:
            return np.array([0.0, 0.0, 2.5]), 46.0
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre = (lo + hi) / 2
        dist = max(float(np.linalg.norm(centre)), 0.5)
        half = max(hi[1] - lo[1], 0.6 * (hi[0] - lo[0])) / 2 + margin
        return centre, float(np.clip(2 * np.degrees(np.arctan2(half, dist)), 20.0, 90.0))

    def _layout_hud(self, width: int, height: int, window_size: tuple[int, int]) -> None:
        ww, wh = window_size
        size = float(np.clip(11.0 * wh / 720.0, 7.0, 16.0))            # text scales with the window
        if self.hud_label.font_size != size:
            self.hud_label.font_size = size
            self.hud_label.width = int(760 * size / 11.0)
        sx, sy = ww / max(width, 1), wh / max(height, 1)
        self.hud_label.x, self.hud_label.y = 18, wh - 14
        self.hud_panel.x, self.hud_panel.y = 8, wh - 22 - self.hud_label.content_height
        self.hud_panel.width = min(self.hud_label.content_width + 24, ww - 16)
        self.hud_panel.height = self.hud_label.content_height + 16
        x, y, w, h = self.inset_rect(width, height)
        self.inset_label.x, self.inset_label.y = x * sx, (y + h) * sy + 6
        self.inset_label.visible = self.show_inset and self.sensor_mesh is not None

    def delete(self) -> None:
        for view in self.views:
            view.delete()
        self.views = []
        for vl in [*self.level_lists, self.sensor_list, self.trail_list]:
            if vl is not None:
                vl.delete()
        self.level_lists = []
        self.sensor_list = None


class _CharacterView:
    """One character in the renderer: its body (capsules or skinned, rebuilt when the skeleton or
    the kind changes) and its shadows."""

    def __init__(self, renderer: Renderer) -> None:
        self.r = renderer
        self.key = None
        self.capsules: geo.CharacterMesh | None = None
        self.vlist = None
        self.skinned: SkinnedView | None = None
        self.shadow = ShadowView(renderer.shadow_program, renderer.batch, renderer.shadow_group)

    def update(self, snap: RenderSnapshot) -> None:
        body = self.r.skinned_body(snap)
        key = ("skinned", id(body)) if body is not None else ("capsules", len(snap.parents), snap.parents.tobytes(),
                                                                len(snap.end_sites))
        if key != self.key:
            self._clear()
            self.key = key
            if body is not None:
                self.skinned = SkinnedView(self.r.skin_program, self.r.batch, body)
            else:
                self.capsules = m = geo.CharacterMesh(snap)
                self.vlist = self.r.program.vertex_list_indexed(
                    m.count, gl.GL_TRIANGLES, m.indices.ravel().tolist(), batch=self.r.batch, group=self.r.group,
                    position=("f", [0.0] * (3 * m.count)), normal=("f", [0.0] * (3 * m.count)),
                    colour=("f", [1.0] * (4 * m.count)))
        if self.skinned is not None:
            self.skinned.update(snap)
        else:
            m = self.capsules
            m.update(snap)
            _write(self.vlist, "position", m.positions)
            _write(self.vlist, "normal", m.normals)
            _write(self.vlist, "colour", m.colors)
        self.shadow.update(snap)

    def _clear(self) -> None:
        if self.skinned is not None:
            self.skinned.delete()
        if self.vlist is not None:
            self.vlist.delete()
        self.skinned = self.capsules = self.vlist = None

    def delete(self) -> None:
        self._clear()
        self.shadow.delete()

