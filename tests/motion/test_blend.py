"""Blend spaces (paper §3.3.2): eq. (6) cardinal weights, eq. (8)/(9) time normalisation, sampling."""

from __future__ import annotations

import numpy as np
import pytest

from game.character import default_character
from game.motion import blend, quat
from game.motion.splice import library_for

SPEEDS = np.array([0.5, 0.9, 1.0, 1.4])


def test_eq6_weights_are_cardinal_one_at_own_example_zero_at_the_others():
    b = blend.fit_cardinal(SPEEDS)
    w = blend.eq6_weights(b, (SPEEDS / b.scale)[:, None])
    np.testing.assert_allclose(w, np.eye(4), atol=1e-9)


def test_eq6_weights_2d_are_cardinal_over_speed_and_turn_rate(rng):
    p = np.column_stack([rng.uniform(0.6, 1.4, 7), rng.uniform(-1.2, 1.2, 7)])
    b = blend.fit_cardinal(p, scale=np.array([0.2, 0.5]))
    np.testing.assert_allclose(blend.eq6_weights(b, p / b.scale), np.eye(7), atol=1e-8)


def test_eq6_weights_sum_to_one_and_reproduce_the_parameter_linearly():
    """The linear part gives the cardinal interpolant linear precision: sum w = 1, sum w p_i = p."""
    b = blend.fit_cardinal(SPEEDS)
    v = np.linspace(0.5, 1.4, 37)
    w = blend.eq6_weights(b, v[:, None] / b.scale)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-9)
    np.testing.assert_allclose(w @ SPEEDS, v, atol=1e-9)


def test_eq6_raw_weights_dip_negative_and_the_policy_clamps_and_renormalises():
    b = blend.fit_cardinal(SPEEDS)
    v = np.linspace(0.5, 1.4, 91)
    grid = blend.eq6_weights(b, v[:, None] / b.scale)
    raw = grid[np.argmin(grid.min(axis=1))]
    assert raw.min() < -0.01                     # the method itself gives negative weights somewhere
    w = blend.clamp_weights(raw)
    assert np.all(w >= 0.0)
    assert w.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(w, np.where(raw > 0, raw, 0) / np.sum(np.where(raw > 0, raw, 0)))


def test_blend_weights_outside_the_examples_are_those_of_the_nearest_end():
    b = blend.fit_cardinal(SPEEDS)
    w_hi, p_hi = blend.blend_weights(b, np.array([2.5]))
    w_lo, p_lo = blend.blend_weights(b, np.array([0.1]))
    np.testing.assert_allclose(w_hi, [0, 0, 0, 1], atol=1e-9)
    np.testing.assert_allclose(w_lo, [1, 0, 0, 0], atol=1e-9)
    assert p_hi[0] == pytest.approx(1.4)
    assert p_lo[0] == pytest.approx(0.5)


def test_hull_projection_keeps_the_turn_rate_and_clamps_the_speed():
    """A fast straight walk asks for the fastest straight blend, not the nearest turning corner."""
    p = np.array([[0.98, 0.02], [0.99, 0.42], [0.89, 0.76], [0.71, -1.42], [0.80, -0.77]])
    b = blend.fit_cardinal(p, scale=np.array([0.1, 0.75]))
    q = blend.project_to_hull(b, np.array([1.6, 0.0]) / b.scale) * b.scale
    assert q[1] == pytest.approx(0.0, abs=1e-9)
    assert 0.97 < q[0] < 0.99
    inside = np.array([0.85, 0.0])
    np.testing.assert_allclose(blend.project_to_hull(b, inside / b.scale) * b.scale, inside)


def test_eq8_hand_worked_example_and_eq9_inverts_it():
    keys = np.array([10.0, 14.0, 30.0])
    assert blend.eq8_generic_time(np.array(12.0), keys) == pytest.approx(0.25)
    assert blend.eq8_generic_time(np.array(22.0), keys) == pytest.approx(0.75)
    assert blend.eq9_frame(0.25, keys) == pytest.approx(12.0)
    f = np.linspace(10.0, 30.0, 41)
    np.testing.assert_allclose(blend.eq9_frame(blend.eq8_generic_time(f, keys), keys), f)


def test_eq8_eq9_with_knots_map_the_key_times_onto_the_knots():
    keys = np.array([[4.0, 9.0, 23.0], [2.0, 8.0, 22.0]])
    knots = np.array([0.0, 0.3, 1.0])
    np.testing.assert_allclose(blend.eq8_generic_time(keys[:, 1], keys, knots), [0.3, 0.3])
    np.testing.assert_allclose(blend.eq9_frame(0.3, keys, knots), keys[:, 1])
    np.testing.assert_allclose(blend.eq9_frame(1.0, keys, knots), keys[:, 2])


def test_knots_of_a_single_example_make_generic_time_run_evenly_in_its_own_time():
    keys = np.array([[4.5, 9.0, 23.5]])
    frac = blend.key_fractions(keys)
    g = np.linspace(0.0, 1.0, 11)
    f = np.array([blend.eq9_frame(x, keys, frac[0])[0] for x in g])
    np.testing.assert_allclose(np.diff(f), (23.5 - 4.5) / 10)


@pytest.fixture(scope="module")
def walk():
    return library_for(default_character()).spaces["walk"]


def test_a_single_example_blend_reproduces_its_clip_frames(walk):
    ex = walk.examples[0]
    cyc = [c for c in __import__("game.motion.cycles", fromlist=["x"]).load_clip_set()
           if f"{c.file}:{c.start_frame}-{c.end_frame}".endswith(ex.names[0].split("/")[-1])][0]
    w = np.eye(len(ex))[0]
    knots = blend.knots_for(ex, w)
    for g in (0.0, 0.37, 0.81):
        rot, _, _, _ = blend.blend_sample(blend.sample(ex, g, knots), w)
        frame = blend.eq9_frame(g, cyc.key_times[None], knots)[0]
        ref, _ = cyc.sample(frame)
        np.testing.assert_allclose(quat.angle_between(rot, ref[ex.joints]), 0.0, atol=2e-2)


def test_sampling_is_vectorised_over_examples_batched_equals_looped(walk):
    ex = walk.examples[1]
    knots = np.array([0.0, 0.27, 1.0])
    s = blend.sample(ex, 0.6, knots)
    for i in range(len(ex)):
        one = blend.Examples(ex.lead, ex.joints, ex.keys[i:i + 1], ex.rotations[i:i + 1], ex.pelvis_rot[i:i + 1],
                             ex.pelvis_pos[i:i + 1], ex.track[i:i + 1], ex.planted[i:i + 1], ex.rows[i:i + 1],
                             ex.duration[i:i + 1], ex.speed[i:i + 1], ex.turn[i:i + 1], ex.length[i:i + 1],
                             ex.names[i:i + 1], ex.fractions[i:i + 1])
        si = blend.sample(one, 0.6, knots)
        np.testing.assert_allclose(s.rotations[i], si.rotations[0])
        np.testing.assert_allclose(s.track[i], si.track[0])


def test_root_motion_over_a_cycle_is_the_examples_step_length_and_turn(walk):
    """§3.3.3: the heading frame's travel over one cycle, in its own frame, is the step: an
    example's length and speed are what root motion covers (so rate x speed is the speed the
    character walks), not the instantaneous pelvis's travel (up to 6% off on Bandai's walks)."""
    ex = walk.examples[0]
    for i in range(len(ex)):
        w = np.eye(len(ex))[i]
        knots = blend.knots_for(ex, w)
        d, yaw = blend.track_delta(blend.sample_track(ex, 0.0, knots), blend.sample_track(ex, 1.0, knots), w)
        assert np.linalg.norm(d) == pytest.approx(ex.length[i], rel=1e-9)
        assert ex.speed[i] == pytest.approx(ex.length[i] / ex.duration[i])
        assert yaw == pytest.approx(ex.turn[i] * ex.duration[i], abs=0.06)



@pytest.mark.parametrize("compiled", [True, False])
def test_plants_at_is_the_sampled_blends_plants_without_the_pose(walk, rng, compiled, monkeypatch):
    """blend.plants_at (the splice's Gait.landing asks it of the next tick's phase): the feet
    blend.sample_blend plants at the same generic time, for random blends of either lead, compiled
    (kernels.plants_at) and in NumPy."""
    from game.motion import kernels

    monkeypatch.setattr(kernels, "AVAILABLE", compiled and kernels.AVAILABLE)
    seen = set()
    for lead in (0, 1):
        ex = walk.examples[lead]
        for _ in range(5):
            w = rng.dirichlet(np.ones(len(ex)))
            knots = blend.knots_for(ex, w)
            for g in np.linspace(0.0, 0.999, 61):
                (_, _, _, planted), _ = blend.sample_blend(ex, float(g), w, knots)
                got = blend.plants_at(ex, float(g), w, knots)
                assert got.tolist() == np.asarray(planted, dtype=bool).tolist(), (lead, g)
                seen.add(tuple(got.tolist()))
    assert len(seen) >= 3                     # single and double supports both came up

def test_the_moving_average_is_scipys_uniform_filter_with_the_ends_repeated(rng):
    from scipy import ndimage

    for window in (1, 2, 3, 4, 19, 20, 39):
        for frames in (1, 3, 10, 50):
            x = rng.normal(size=(frames, 2))
            np.testing.assert_allclose(blend.moving_average(x, window),
                                       ndimage.uniform_filter1d(x, window, axis=0, mode="nearest"), atol=1e-12)
            np.testing.assert_allclose(blend.moving_average(x[:, 0], window),
                                       ndimage.uniform_filter1d(x[:, 0], window, mode="nearest"), atol=1e-12)


def test_the_convex_hull_is_scipys(rng):
    from scipy.spatial import ConvexHull

    for n in (3, 4, 5, 8, 30):
        pts = rng.normal(size=(n, 2))
        eq, vertices = blend.convex_hull_2d(pts)
        ref = ConvexHull(pts)
        assert len(vertices) == len(ref.vertices)
        start = int(np.flatnonzero(np.all(pts[ref.vertices] == vertices[0], axis=1))[0])
        np.testing.assert_allclose(np.roll(pts[ref.vertices], -start, axis=0), vertices)  # counter-clockwise
        for e in eq:                                    # each edge one of Qhull's, and all of them
            assert np.min(np.abs(ref.equations - e).sum(axis=1)) < 1e-9
        assert np.all(eq[:, :2] @ pts.T + eq[:, 2:] <= 1e-9)
    assert blend.convex_hull_2d(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]])) is None      # collinear
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5], [0.5, 0.0]])
    eq, vertices = blend.convex_hull_2d(square)         # the centre and an edge's midpoint are no vertices
    np.testing.assert_allclose(vertices, [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def _two_examples_sample(rng) -> blend.Sample:
    """Two examples at one generic time: heading frames turned opposite ways, off the origin."""
    return blend.Sample(quat.normalize(rng.normal(size=(2, 3, 4))), quat.normalize(rng.normal(size=(2, 4))),
                        rng.normal(size=(2, 3)) * 0.2, np.array([[0.10, 0.30, 0.4], [-0.05, 0.25, -0.6]]),
                        np.ones((2, 2)))


def test_the_pelvis_is_blended_in_the_cycles_coordinates_and_given_relative_to_the_blended_frame(rng):
    s = _two_examples_sample(rng)
    w = np.array([0.3, 0.7])
    rot, prot, ppos, _ = blend.blend_sample(s, w)
    world_rot, world_pos = blend.cycle_pelvis(s.track, s.pelvis_rot, s.pelvis_pos)
    yaw, ground = blend.blended_heading(s.track, w)
    assert yaw == pytest.approx(0.3 * 0.4 - 0.7 * 0.6)
    np.testing.assert_allclose(ground, [0.3 * 0.10 - 0.7 * 0.05, 0.0, 0.3 * 0.30 + 0.7 * 0.25])
    # placed by the blended frame, the pelvis is the blend of the examples' own placements
    heading = quat.from_yaw(yaw)
    np.testing.assert_allclose(quat.rotate(heading, ppos) + ground, w @ world_pos, atol=1e-12)
    assert quat.same_rotation(quat.mul(heading, prot), quat.blend(world_rot, w, axis=0))
    np.testing.assert_allclose(rot, quat.blend(s.rotations, w, axis=0), atol=1e-12)
    for i in range(2):                          # one example alone: its own pelvis, as tabulated
        _, prot_i, ppos_i, _ = blend.blend_sample(s, np.eye(2)[i])
        assert quat.same_rotation(prot_i, s.pelvis_rot[i])
        np.testing.assert_allclose(ppos_i, s.pelvis_pos[i], atol=1e-12)


def test_a_foot_is_planted_in_a_blend_where_examples_of_more_than_half_the_weight_plant_it(rng):
    s = _two_examples_sample(rng)
    s = blend.Sample(s.rotations, s.pelvis_rot, s.pelvis_pos, s.track, np.array([[1.0, 0.0], [0.0, 1.0]]))
    for w, planted in (([0.6, 0.4], [True, False]), ([0.4, 0.6], [False, True]), ([0.5, 0.5], [False, False])):
        np.testing.assert_array_equal(blend.blend_sample(s, np.array(w))[3], planted)


def test_the_roots_motion_has_the_examples_own_distance_along_the_blended_frames_direction():
    a = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    b = np.array([[0.2, 0.5, 0.3], [-0.3, 0.4, -0.5]])
    w = np.array([0.5, 0.5])
    d, yaw = blend.track_delta(a, b, w)
    assert yaw == pytest.approx(-0.1)
    assert d[1] == 0.0
    # the distance: each example's step in its own frame, blended (both frames at yaw 0 here)
    assert np.linalg.norm(d) == pytest.approx(np.hypot(-0.05, 0.45))
    # the direction: the blended frame's, from (0, 0) to the mean of the two (x, z)
    np.testing.assert_allclose(d[[0, 2]] / np.linalg.norm(d), np.array([-0.05, 0.45]) / np.hypot(-0.05, 0.45))
    turned = a.copy()
    turned[:, 2] = [0.6, -0.2]                  # the frames at a turned: the direction in their blend
    d2, _ = blend.track_delta(turned, b + turned * [0, 0, 1], w)
    c, s = np.cos(0.2), np.sin(0.2)             # the blended yaw at a is 0.2
    mean = np.array([-0.05, 0.45])
    np.testing.assert_allclose(d2[[0, 2]] / np.linalg.norm(d2), np.array([c * mean[0] - s * mean[1],
                                                                          s * mean[0] + c * mean[1]]) / np.hypot(*mean))


def _stance_speeds(space, lead: int, w: np.ndarray, skeleton, feet, dt: float = 1.0 / 30.0) -> np.ndarray:
    """The horizontal speeds (m/s) of the feet the blend w has planted on this tick and the one
    before, over one cycle of the lead played as the splice composes it: the root moved by
    track_delta, the pose placed in the frame it moves (no foot lock)."""
    from game.motion import kinematics, metrics

    ex = space.examples[lead]
    knots = blend.knots_for(ex, w)
    x, yaw, prev, feet_at, plants = np.zeros(3), 0.0, None, [], []
    for g in np.arange(0.0, 1.0, dt / float(w @ ex.duration)):
        (rot, prot, ppos, planted), track = blend.sample_blend(ex, g, w, knots)
        if prev is not None:
            d, turn = blend.track_delta(prev, track, w)
            x, yaw = x + quat.rotate(quat.from_yaw(yaw), d), yaw + turn
        prev = track
        heading = quat.from_yaw(yaw)
        local = np.tile(np.array([1.0, 0.0, 0.0, 0.0]), (len(skeleton.offsets), 1))
        local[ex.joints], local[0] = rot, quat.mul(heading, prot)
        offsets = np.array(skeleton.offsets, dtype=float)
        offsets[0] = x + quat.rotate(heading, ppos)
        feet_at.append(kinematics.forward(local, offsets, skeleton.parents, skeleton.levels)[1][list(feet)])
        plants.append(planted)
    held = np.array(plants, dtype=bool)
    held[1:] &= held[:-1]
    held[0] = False
    return metrics.horizontal_speed(np.array(feet_at), dt)[held]


def test_a_left_and_a_right_turn_blended_keep_their_stance_foot_nearly_still(walk):
    """The default walks' sharpest left and right turns, half and half, with no foot lock: the
    stance foot moves at a median 0.088 m/s (lead 0; its turns' cycles end across their clips'
    loop seams) and 0.054 (lead 1), against 0.151 and 0.159 with the pelvis blended relative to
    each example's own heading frame; each example alone 0.011-0.025."""
    from game.motion import cycles

    spec = default_character()
    feet = cycles.find_feet(spec.skeleton).ankle
    for lead, ex in enumerate(walk.examples):
        n = len(ex)
        for i in range(n):
            assert np.median(_stance_speeds(walk, lead, np.eye(n)[i], spec.skeleton, feet)) < 0.03
        w = np.zeros(n)
        w[int(np.argmax(ex.turn))] = w[int(np.argmin(ex.turn))] = 0.5
        assert np.median(_stance_speeds(walk, lead, w, spec.skeleton, feet)) < 0.11, lead


def test_every_examples_cycle_coordinates_start_at_its_first_key(walk):
    """The heading frames blend_sample averages are all at the origin at g = 0 (k_0), and the
    rows after it are the frame's own travel from there."""
    for ex in walk.examples:
        for i in range(len(ex)):
            w = np.eye(len(ex))[i]
            knots = blend.knots_for(ex, w)
            np.testing.assert_allclose(blend.sample_track(ex, 0.0, knots)[i], 0.0, atol=1e-9)
            end = blend.sample_track(ex, 1.0, knots)[i]
            assert np.hypot(end[0], end[1]) == pytest.approx(ex.length[i], rel=1e-9)


def test_compose_deltas_turns_the_second_motion_by_the_first_yaw():
    d, yaw = blend.compose_deltas(np.array([0.0, 0.0, 1.0]), np.pi / 2, np.array([0.0, 0.0, 1.0]), 0.1)
    np.testing.assert_allclose(d, [1.0, 0.0, 1.0], atol=1e-12)      # +Z turned by +90° is +X
    assert yaw == pytest.approx(np.pi / 2 + 0.1)


def test_planted_feet_labels_a_foot_that_stands_and_not_one_that_swings():
    f = 20
    pos = np.zeros((f, 2, 3))
    pos[:, 1, 2] = np.linspace(0.0, 1.0, f)          # right foot sweeps 1 m in 20 frames (1.5 m/s)
    pos[:, 1, 1] = 0.1 * np.sin(np.linspace(0, np.pi, f))
    p = blend.planted_feet(pos, (0, 1), fps=30.0)
    assert p[:, 0].all()
    assert not p[2:-2, 1].any()


def test_planted_feet_measures_low_from_the_stance_not_from_a_heel_strike_dip():
    """A run's heel strike dips the ankle under the stance that follows while it still rolls
    forward: the stance is planted (measured from the lowest slow frame), the dip and the swing
    are not. Measured from the lowest point, 3 cm under the stance, nothing was planted."""
    f = np.arange(30)
    pos = np.zeros((30, 2, 3))
    z = np.where(f < 10, 0.05 * (f - 10), np.where(f > 20, 0.05 * (f - 20), 0.0))   # 1.5 m/s, stop, 1.5 m/s
    pos[:, 0, 2] = z
    pos[:, 0, 1] = np.where(f < 10, 0.03 + 0.02 * (10 - f), np.where(f > 20, 0.03 + 0.02 * (f - 20), 0.03))
    pos[10, 0, 1] = 0.0                                                              # the dip, still moving
    p = blend.planted_feet(pos, (0, 1), fps=30.0)
    assert p[11:20, 0].all()                        # frame 10 (0.75 m/s) and 20 are the moving ends
    assert not p[:11, 0].any()
    assert not p[20:, 0].any()
    assert p[:, 1].all()                            # the other foot stands throughout


def test_planted_feet_of_the_run_clip_are_in_each_stance_and_never_in_flight():
    """The shipped run clip (DeepMimic humanoid3d_run): each table holds the lead foot's stance
    (k_0 to k_1, its own lift-off) and the other foot's landing (k_2) after the flight. Both
    stances have plants; none is outside them (the flights before k_0 and between k_1 and k_2)."""
    run = library_for(default_character()).spaces["run"]
    for ex in run.examples:
        lead, other = ex.lead, 1 - ex.lead
        for i in range(len(ex)):
            rows = np.arange(int(ex.rows[i]))
            k0, k1, k2 = ex.keys[i]
            planted = ex.planted[i, :len(rows)] > 0.5
            in_lead = (rows >= k0) & (rows <= k1)
            in_other = rows >= k2
            assert planted[in_lead, lead].any(), ex.names[i]
            assert planted[in_other, other].any(), ex.names[i]
            assert not planted[~in_lead, lead].any(), ex.names[i]
            assert not planted[~in_other, other].any(), ex.names[i]


def test_ground_offset_raises_a_clip_onto_the_floor_by_its_planted_ankles():
    """The offset is sole height - the planted ankle level (5th percentile): a clip captured 3 cm
    higher needs 3 cm less; the shipped walks stand within 1 cm of the sole height as captured,
    the run 1.8 cm deep (its soles would sink into the floor)."""
    import dataclasses

    from game.motion import cycles

    spec = default_character()
    feet = cycles.find_feet(spec.skeleton).ankle
    offsets = {}
    for path in spec.clips:
        clip = cycles.analyse_file(path).clip
        offsets[path.name] = blend.ground_offset(clip, feet, spec.sole_height)
        raised = clip.positions.copy()
        raised[:, 0, 1] += 0.03
        higher = dataclasses.replace(clip, positions=raised)
        assert blend.ground_offset(higher, feet, spec.sole_height) == pytest.approx(offsets[path.name] - 0.03, abs=1e-9)
    run = offsets.pop("humanoid3d_run.bvh")
    assert 0.015 < run < 0.02
    assert max(abs(x) for x in offsets.values()) < 0.01


def _ankle_heights(ex: blend.Examples, i: int, skeleton, feet: tuple[int, int]) -> np.ndarray:
    """(rows, 2) the ankles' heights over example i's table rows (forward kinematics of its lower
    body under its pelvis: the upper body does not move the legs)."""
    from game.motion import kinematics

    rows = int(ex.rows[i])
    rot = np.tile(np.array([1.0, 0.0, 0.0, 0.0]), (rows, len(skeleton.offsets), 1))
    rot[:, ex.joints] = ex.rotations[i, :rows]
    rot[:, 0] = ex.pelvis_rot[i, :rows]
    pos = np.tile(skeleton.offsets, (rows, 1, 1))
    pos[:, 0] = ex.pelvis_pos[i, :rows]
    _, g_pos = kinematics.forward(rot, pos, skeleton.parents, skeleton.levels)
    return g_pos[:, list(feet), 1]


def test_every_gaits_examples_plant_their_feet_on_the_floor():
    """Re-grounding (tabulate's sole_height): in every example of both gaits the ankles' planted
    level is the character's sole height, within 6 mm (one cycle's rows, not the whole clip).
    Without it the run's stood 1.8 cm deep, and the ground contact bent the knee at each landing
    (the demo's seam 1.017)."""
    from game.motion import cycles

    spec = default_character()
    feet = cycles.find_feet(spec.skeleton).ankle
    for gait, space in library_for(spec).spaces.items():
        for ex in space.examples:
            for i in range(len(ex)):
                level = np.percentile(_ankle_heights(ex, i, spec.skeleton, feet), blend.GROUND_PERCENTILE, axis=0)
                assert np.all(np.abs(level - spec.sole_height) < 0.006), (gait, ex.names[i], level)


def _project_to_hull_reference(basis: blend.CardinalBasis, p: np.ndarray) -> np.ndarray:
    """project_to_hull as it was written in NumPy (the float form per query must give its values)."""
    box = np.clip(p, basis.lo, basis.hi)
    if basis.hull is None or basis.hull_points is None:
        return box
    n, b = basis.hull[:, :-1], basis.hull[:, -1]
    if np.all(n @ p + b <= 1e-12):
        return p
    a = basis.hull_points
    e = np.roll(a, -1, axis=0) - a
    y = box[1]
    lo_y, hi_y = np.minimum(a[:, 1], a[:, 1] + e[:, 1]), np.maximum(a[:, 1], a[:, 1] + e[:, 1])
    cross = (lo_y <= y + 1e-12) & (y - 1e-12 <= hi_y)
    t = np.where(np.abs(e[:, 1]) > 1e-12, (y - a[:, 1]) / np.where(np.abs(e[:, 1]) > 1e-12, e[:, 1], 1.0), 0.0)
    xs = np.concatenate([(a[:, 0] + np.clip(t, 0.0, 1.0) * e[:, 0])[cross],
                         np.where(np.abs(e[:, 1]) <= 1e-12, a[:, 0] + e[:, 0], np.nan)[cross]])
    xs = xs[np.isfinite(xs)]
    if len(xs) == 0:
        return box
    return np.array([np.clip(p[0], xs.min(), xs.max()), y])


def test_project_to_hull_gives_the_numpy_forms_values(rng):
    """Every blend space of the default character, queries inside, outside and on the hull's
    bounds: the same parameters bit for bit; eq. 6 likewise against np.linalg.norm's distances."""
    lib = library_for(default_character())
    for space in lib.spaces.values():
        for b in space.bases:
            span = b.hi - b.lo
            points = rng.uniform(-0.5, 1.5, (500, b.dims)) * span + b.lo
            points[:50, -1] = b.lo[-1]
            points[50:100, -1] = b.hi[-1]
            for p in points:
                assert np.array_equal(blend.project_to_hull(b, p), _project_to_hull_reference(b, p))
            P = points[:17]
            A = np.concatenate([np.ones((17, 1)), P], axis=-1)
            dist = np.linalg.norm(P[:, None, :] - b.centres, axis=-1)
            ref = A @ b.a + blend.cubic_bspline(dist / b.alpha) @ b.r
            assert np.array_equal(blend.eq6_weights(b, P), ref)
