"""The skinned body and the soft shadows in the renderer (needs a GL context; see scene.py).

`SkinnedView` draws one character's fitted body (game.body.fit): its rest mesh, normals,
clothing fields, sole marks, bone indices and weights are uploaded once; each frame only the
bone matrices change (game.body.skinning.bone_matrices from the snapshot's pose: 3 x 4 floats per
bone, one uniform array) and the vertex shader skins (game.render.shaders.SKIN_VERTEX).
`ShadowView` draws blob shadows under a character: one under the body, one under each foot
growing fainter as the foot rises.
"""

from __future__ import annotations

import ctypes
from typing import TYPE_CHECKING

import numpy as np
import pyglet
from pyglet import gl

from game.body.fit import CLOTHING, COLOURS
from game.body.skinning import bone_matrices
from game.render import geometry as geo

if TYPE_CHECKING:
    from game.render.snapshot import RenderSnapshot


class SceneGroup(pyglet.graphics.Group):
    """3D state: a program in use, depth testing on (off again afterwards); groups compare by
    identity (each is one draw state)."""

    def __init__(self, program, order: int = 0) -> None:
        super().__init__(order=order)
        self.program = program

    def set_state(self) -> None:
        self.program.use()
        gl.glEnable(gl.GL_DEPTH_TEST)

    def unset_state(self) -> None:
        gl.glDisable(gl.GL_DEPTH_TEST)
        self.program.stop()

    def __eq__(self, other: object) -> bool:
        return self is other

    def __hash__(self) -> int:
        return id(self)


class SkinGroup(SceneGroup):
    """One character's skinned draw: the skin program with this character's bone matrices and
    sole colours (drawn after the shadows)."""

    def __init__(self, program, order: int = 2) -> None:
        super().__init__(program, order)
        self.bones = np.zeros((1, 3, 4), dtype=np.float32)
        self.soles = np.ones((2, 3), dtype=np.float32)
        self._bones_at = gl.glGetUniformLocation(program.id, b"bones")
        self._soles_at = gl.glGetUniformLocation(program.id, b"sole_colour")
        self._cloth_at = gl.glGetUniformLocation(program.id, b"cloth_colour")
        self.cloth = np.ascontiguousarray([COLOURS[c] for c in CLOTHING], dtype=np.float32)

    def set_state(self) -> None:
        super().set_state()
        flat = np.ascontiguousarray(self.bones, dtype=np.float32)
        gl.glUniform4fv(self._bones_at, 3 * len(flat), flat.ctypes.data_as(ctypes.POINTER(gl.GLfloat)))
        gl.glUniform3fv(self._soles_at, 2, self.soles.ctypes.data_as(ctypes.POINTER(gl.GLfloat)))
        gl.glUniform3fv(self._cloth_at, len(self.cloth), self.cloth.ctypes.data_as(ctypes.POINTER(gl.GLfloat)))


class SkinnedView:
    """One character drawn as the skinned body."""

    def __init__(self, program, batch, body) -> None:
        from game.render.shaders import MAX_BONES

        if len(body.bone_names) > MAX_BONES:
            raise ValueError(f"the body has {len(body.bone_names)} bones; the shader takes {MAX_BONES}")
        self.body = body
        self.group = SkinGroup(program)
        # the sole's field, and which foot (its side; the soles of the two feet share no triangle)
        side = np.where(body.positions[:, 0] > 0, 0.0, 1.0)
        sole = np.c_[body.clothing[:, 4], side]
        n = len(body.positions)
        self.vlist = program.vertex_list_indexed(
            n, gl.GL_TRIANGLES, body.faces.ravel().tolist(), batch=batch, group=self.group,
            position=("f", body.positions.ravel().tolist()), normal=("f", body.normals.ravel().tolist()),
            cloth=("f", body.clothing[:, :4].ravel().tolist()), sole=("f", sole.astype(np.float32).ravel().tolist()),
            joints=("f", body.joints.astype(np.float32).ravel().tolist()), weights=("f", body.weights.ravel().tolist()))

    def update(self, snap: RenderSnapshot) -> None:
        self.group.bones = bone_matrices(self.body, snap.rotations, snap.positions, snap.planted).astype(np.float32)
        foot = np.where(np.asarray(snap.in_contact, dtype=bool)[:, None], geo.CONTACT, geo.SWING)
        self.group.soles = np.ascontiguousarray(foot, dtype=np.float32)

    def delete(self) -> None:
        self.vlist.delete()


class ShadowGroup(SceneGroup):
    """Alpha-blended shadows on the ground: after the ground, before the characters; they test
    depth but do not write it."""

    def __init__(self, program, order: int = 1) -> None:
        super().__init__(program, order)

    def set_state(self) -> None:
        super().set_state()
        gl.glDepthMask(gl.GL_FALSE)
        gl.glEnable(gl.GL_BLEND)
        gl.glBlendFunc(gl.GL_SRC_ALPHA, gl.GL_ONE_MINUS_SRC_ALPHA)

    def unset_state(self) -> None:
        gl.glDisable(gl.GL_BLEND)
        gl.glDepthMask(gl.GL_TRUE)
        super().unset_state()


class ShadowView:
    """Blob shadows under one character."""

    def __init__(self, program, batch, group) -> None:
        n = 4 * geo.BLOBS
        self.vlist = program.vertex_list_indexed(
            n, gl.GL_TRIANGLES, geo.shadow_indices().ravel().tolist(), batch=batch, group=group,
            position=("f", [0.0] * (3 * n)), blob=("f", [0.0] * (3 * n)))

    def update(self, snap: RenderSnapshot) -> None:
        v, uv = geo.shadow_quads(snap)
        np.frombuffer(self.vlist.position, dtype=np.float32)[:] = v.astype(np.float32).ravel()
        np.frombuffer(self.vlist.blob, dtype=np.float32)[:] = uv.astype(np.float32).ravel()

    def delete(self) -> None:
        self.vlist.delete()
