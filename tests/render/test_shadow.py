"""The blob shadows' geometry (no GL)."""

from __future__ import annotations

import numpy as np



from game.render.snapshot import RenderSnapshot
from game.render.geometry import BLOBS, SHADOW_Y, shadow_indices, shadow_quads


def snap(foot_height: float) -> RenderSnapshot:
    # pelvis, left ankle, right ankle (the right one raised), toes ahead along +Z
    pos = np.array([[0.0, 0.9, 0.0], [0.1, 0.06, 0.0], [-0.1, 0.06 + foot_height, 0.0]])
    return RenderSnapshot(pos, [-1, 0, 0], [1, 2], [True, False], np.zeros(3), 0.0,
                          end_sites=pos[1:] + [0.0, -0.02, 0.13], end_parents=[1, 2])


def test_shadows_lie_on_the_ground_under_the_body_and_the_feet():
    v, uv = shadow_quads(snap(0.0))
    assert v.shape == (4 * BLOBS, 3)
    np.testing.assert_allclose(v[:, 1], SHADOW_Y)
    centres = v.reshape(BLOBS, 4, 3).mean(axis=1)
    np.testing.assert_allclose(centres[0, [0, 2]], [0.0, 0.0], atol=1e-9)        # under the pelvis
    assert centres[1, 0] > 0.05
    assert centres[1, 2] > 0.03
    # triangles face up (counter-clockwise seen from +Y)
    tris = v[shadow_indices()]
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    assert np.all(n[:, 1] > 0)


def test_a_raised_foot_casts_a_fainter_shadow_gone_at_35_cm():
    strength = [shadow_quads(snap(h))[1][8, 2] for h in (0.0, 0.1, 0.4)]
    assert strength[0] > strength[1] > 0.0
    assert strength[2] == 0.0
