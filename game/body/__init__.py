"""The skinned body: the MakeHuman CC0 mesh with its `game_engine` rig, fitted to a character's
skeleton and skinned by its pose (docs/rendering.md, "The skinned body").

No GL and no pyglet here, so all of it runs and is tested anywhere:

- `asset`:   `BodyAsset` (mesh, rig, weights in metres and SPEC axes), `load_body`, `save_body`
- `build`:   converting ../shared/data/mesh/makehuman-cc0 into assets/body/ (`wipnav build-body`)
- `fit`:     `fit_body(asset, character)`: the rig fitted to a character's skeleton (`FittedBody`)
- `skinning`: bone matrices from a pose, and linear blend skinning on the CPU (the shader's oracle)
- `quality`: joint centres, planted soles and knee/elbow cross-sections of the skinned mesh
"""

from __future__ import annotations

import functools

import numpy as np


def fitted_body(character, body: str = "default"):
    """The shipped body `body` ("default", "full") fitted to a character (a CharacterSpec or a
    game.body.fit.BodyRig), cached per skeleton, joint map and body; None if it has no joint map."""
    if character.joint_map is None:
        return None
    sk = character.skeleton
    key = (body, tuple(sk.names), np.asarray(sk.offsets).tobytes(), np.asarray(sk.end_offsets).tobytes(),
           np.asarray(character.sole_height, dtype=float).tobytes(), character.joint_map)
    return _fitted(_Keyed(character, key), body)


@functools.lru_cache(maxsize=8)
def _fitted(character, body: str):
    from game.body.asset import load_body
    from game.body.fit import fit_body

    return fit_body(load_body(body), character)


class _Keyed:
    """A character hashed by its key (CharacterSpecs hash by identity)."""

    def __init__(self, character, key) -> None:
        self.character, self.key = character, key
        self.skeleton, self.joint_map, self.sole_height = character.skeleton, character.joint_map, character.sole_height

    def __hash__(self) -> int:
        return hash(self.key)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _Keyed) and other.key == self.key


def rig_for_skeleton(skeleton, sole_height) -> object:
    """A BodyRig for a bare skeleton (a trace's), with the shipped joint map it fits (or None)."""
    from game.body.fit import BodyRig, joint_map_for

    return BodyRig(skeleton, joint_map_for(skeleton), np.asarray(sole_height, dtype=float))
