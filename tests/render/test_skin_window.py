"""The skinned body on a real GL context (Xvfb): the vertex shader against the CPU skinning, and
`wipnav play`'s picture with the skinned body and with the capsules."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

from game.body.fit import COLOURS
from game.render.geometry import BODY, CONTACT
from tests.render.helpers import colour_mask, load_png, run_python

pytestmark = pytest.mark.window

# Captures the shader's skinned positions by transform feedback (no rasterising) for a random
# pose of the default character, and the CPU's for the same bone matrices.
FEEDBACK = textwrap.dedent("""
    import ctypes, json
    import numpy as np
    from game.render import context
    context.configure(False)
    window = context.create_window(64, 64, headless=False, visible=False)
    from pyglet import gl
    from game.body import fitted_body
    from game.body.skinning import bone_matrices, skin
    from game.character import default_character
    from game.motion import kinematics, quat
    from game.render.shaders import SKIN_FUNCTIONS

    ch = default_character(); sk = ch.skeleton; body = fitted_body(ch)
    rng = np.random.default_rng(7)
    local = quat.from_rotvec(rng.normal(0.0, 0.5, (len(sk), 3)))
    offsets = np.array(sk.offsets); offsets[0] = [0.3, 0.9, -0.2]
    rot, pos = kinematics.forward(local, offsets, sk.parents, sk.levels)
    m = bone_matrices(body, rot, pos, np.array([True, False]))
    cpu = skin(body.positions.astype(float), body.joints, body.weights, m)

    src = "#version 330 core\\n" + SKIN_FUNCTIONS + "out vec3 skinned;\\nvoid main() { vec3 n; skin(skinned, n); }\\n"
    sh = gl.glCreateShader(gl.GL_VERTEX_SHADER)
    buf = ctypes.create_string_buffer(src.encode())
    ptr = ctypes.cast(ctypes.pointer(ctypes.pointer(buf)), ctypes.POINTER(ctypes.POINTER(gl.GLchar)))
    gl.glShaderSource(sh, 1, ptr, None); gl.glCompileShader(sh)
    prog = gl.glCreateProgram(); gl.glAttachShader(prog, sh)
    name = ctypes.create_string_buffer(b"skinned")
    names = ctypes.cast(ctypes.pointer(ctypes.pointer(name)), ctypes.POINTER(ctypes.POINTER(gl.GLchar)))
    gl.glTransformFeedbackVaryings(prog, 1, names, gl.GL_INTERLEAVED_ATTRIBS)
    gl.glLinkProgram(prog)
    ok = gl.GLint(); gl.glGetProgramiv(prog, gl.GL_LINK_STATUS, ctypes.byref(ok)); assert ok.value, "link failed"
    gl.glUseProgram(prog)
    vao = gl.GLuint(); gl.glGenVertexArrays(1, ctypes.byref(vao)); gl.glBindVertexArray(vao)
    def attribute(label, data):
        data = np.ascontiguousarray(data, dtype=np.float32)
        vbo = gl.GLuint(); gl.glGenBuffers(1, ctypes.byref(vbo)); gl.glBindBuffer(gl.GL_ARRAY_BUFFER, vbo)
        gl.glBufferData(gl.GL_ARRAY_BUFFER, data.nbytes, data.ctypes.data, gl.GL_STATIC_DRAW)
        loc = gl.glGetAttribLocation(prog, label.encode())
        if loc >= 0:
            gl.glEnableVertexAttribArray(loc)
            gl.glVertexAttribPointer(loc, data.shape[1], gl.GL_FLOAT, gl.GL_FALSE, 0, None)
        return vbo
    keep = [attribute("position", body.positions), attribute("normal", body.normals),
            attribute("joints", body.joints), attribute("weights", body.weights)]
    bones = np.ascontiguousarray(m, dtype=np.float32)
    gl.glUniform4fv(gl.glGetUniformLocation(prog, b"bones"), 3 * len(bones),
                    bones.ctypes.data_as(ctypes.POINTER(gl.GLfloat)))
    n = len(body.positions)
    out = gl.GLuint(); gl.glGenBuffers(1, ctypes.byref(out))
    gl.glBindBuffer(gl.GL_TRANSFORM_FEEDBACK_BUFFER, out)
    gl.glBufferData(gl.GL_TRANSFORM_FEEDBACK_BUFFER, 12 * n, None, gl.GL_STATIC_READ)
    gl.glBindBufferBase(gl.GL_TRANSFORM_FEEDBACK_BUFFER, 0, out)
    gl.glEnable(gl.GL_RASTERIZER_DISCARD)
    gl.glBeginTransformFeedback(gl.GL_POINTS); gl.glDrawArrays(gl.GL_POINTS, 0, n); gl.glEndTransformFeedback()
    gl.glDisable(gl.GL_RASTERIZER_DISCARD); gl.glFinish()
    got = np.zeros((n, 3), dtype=np.float32)
    gl.glGetBufferSubData(gl.GL_TRANSFORM_FEEDBACK_BUFFER, 0, got.nbytes, got.ctypes.data)
    err = np.linalg.norm(got - cpu, axis=1)
    print(json.dumps({"max_err": float(err.max()), "n": n, "spread": float(np.ptp(cpu, axis=0).max())}))
""")


def test_vertex_shader_skins_like_the_cpu_oracle(display):
    r = run_python(["-c", FEEDBACK], {"DISPLAY": display})
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["n"] > 4000
    assert out["spread"] > 1.0
    assert out["max_err"] < 1e-4                              # metres: float32 rounding only


@pytest.fixture(scope="module")
def play_shots(display, tmp_path_factory):
    folder = tmp_path_factory.mktemp("skin")
    shots = {}
    for body in ("skinned", "capsules"):
        path = folder / f"{body}.png"
        r = run_python(["-m", "game.cli", "play", "--frames", "45", "--screenshot", str(path), "--size", "640x400",
                        "--body", body], {"DISPLAY": display}, timeout=180)
        assert r.returncode == 0, r.stderr
        shots[body] = load_png(path)
    return shots


def test_play_draws_a_clothed_person_with_contact_soles(play_shots):
    img = play_shots["skinned"]
    shirt = colour_mask(img, COLOURS["shirt"], hue_tol=6)
    skin = colour_mask(img, COLOURS["skin"], hue_tol=6, min_sat=0.2)
    contact = colour_mask(img, CONTACT)
    counts = (int(shirt.sum()), int(skin.sum()), int(contact.sum()))
    assert counts[0] > 300, counts
    assert counts[1] > 60, counts
    assert counts[2] > 4, counts
    sy, sx = np.nonzero(shirt)
    ky, kx = np.nonzero(skin)
    cy, cx = np.nonzero(contact)
    assert ky.min() < sy.min()                                    # a head above the shirt
    assert cy.min() > sy.max()                                    # soles below it
    assert sx.min() - 10 <= cx.mean() <= sx.max() + 10
    assert colour_mask(img, BODY, min_sat=0.7).sum() < 50         # no orange capsules (skin is paler)


def test_play_body_capsules_is_the_debug_figure(play_shots):
    img = play_shots["capsules"]
    assert colour_mask(img, BODY, min_sat=0.7).sum() > 300
    assert colour_mask(img, COLOURS["shirt"], hue_tol=6).sum() < 50


def test_bench_render_reports_fps_for_both_bodies_at_1_and_10_characters(display):
    r = run_python(["-m", "game.cli", "bench", "--render", "--json", "--frames", "3", "--size", "320x200"],
                   {"DISPLAY": display}, timeout=180)
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)["render"]
    assert [(row["body"], row["characters"]) for row in rows] == [
        ("skinned", 1), ("skinned", 10), ("capsules", 1), ("capsules", 10)]
    for row in rows:
        assert row["fps"] > 0
        assert row["frame_ms"] == pytest.approx(1e3 / row["fps"], rel=0.01)
