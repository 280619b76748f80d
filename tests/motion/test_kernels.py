"""The compiled kernels (game.motion.kernels) equal their NumPy references."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from game.motion import kernels, kinematics, quat
from game.motion import retarget as rt
from game.sensor.frame import NUM_JOINTS
from tests.conftest import assert_same_rotation, random_quats, shared

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed: the NumPy paths run")


def test_forward_kernel_equals_numpy_over_frames_and_one_pose(branchy, rng):
    rot = random_quats(rng, (7, len(branchy)))
    pos = np.broadcast_to(branchy.offsets, (7, len(branchy), 3)).copy()
    pos[:, 0] = rng.normal(size=(7, 3))
    ref = kinematics.forward_numpy(rot, pos, branchy.parents, branchy.levels)
    got = kinematics.forward(rot, pos, branchy.parents, branchy.levels)
    assert_allclose(got[0], ref[0], atol=1e-12)
    assert_allclose(got[1], ref[1], atol=1e-12)
    one = kinematics.forward(rot[3], branchy.offsets, branchy.parents, branchy.levels)   # broadcast offsets
    ref1 = kinematics.forward_numpy(rot[3], branchy.offsets, branchy.parents, branchy.levels)
    assert_allclose(one[1], ref1[1], atol=1e-12)
    assert one[0].shape == (len(branchy), 4)


def test_forward_kernel_does_not_write_its_input(chain, rng):
    rot = random_quats(rng, (len(chain),))
    before = rot.copy()
    kinematics.forward(rot, chain.offsets, chain.parents, chain.levels)
    assert np.array_equal(rot, before)


def _sensor_poses(rng, n):
    """n random 15-joint sensor skeletons around a standing T-pose (character space)."""
    base = rt.reference_tpose() @ rt.sensor_to_world().T
    return base + rng.normal(scale=0.08, size=(n, NUM_JOINTS, 3))


@pytest.mark.parametrize("jmap", [rt.deepmimic_map])
def test_segment_solver_kernel_equals_numpy(humanoid, jmap, rng):
    plan = rt.compile_plan(humanoid, jmap())
    P = _sensor_poses(rng, 40)
    got = rt.solve_from_positions(plan, P)                   # one batched call
    assert got.shape == (40, len(plan.seg_joint), 4)
    for k in range(len(P)):
        ref = rt.solve_from_positions_numpy(plan, P[k])
        assert_same_rotation(got[k], ref, atol=1e-9)
        assert_allclose(rt.solve_from_positions(plan, P[k]), got[k], atol=1e-12)


def test_segment_solver_kernel_takes_every_from_matrix_branch(humanoid, rng):
    """Large rotations (trace <= 0) take Shepperd's other branches: still the same rotations."""
    plan = rt.compile_plan(humanoid, rt.deepmimic_map())
    P = _sensor_poses(rng, 60)
    P = P - P.mean(axis=1, keepdims=True)
    spin = quat.to_matrix(quat.from_axis_angle(rng.normal(size=(60, 3)), rng.uniform(2.2, 3.1, 60)))
    P = np.einsum("fij,fkj->fki", spin, P)
    got = rt.solve_from_positions(plan, P)
    for k in range(len(P)):
        assert_same_rotation(got[k], rt.solve_from_positions_numpy(plan, P[k]), atol=1e-9)
    assert np.all(got[..., 0] >= 0.0)                        # canonical, as quat.from_matrix


def test_orientations_to_world_by_quaternions_equals_matrices(rng):
    Q = random_quats(rng, (15,))
    for R in (rt.sensor_to_world(), rt.sensor_to_world(mirror=True), rt.sensor_to_world(pitch=0.3)):
        got = rt.orientations_to_world(Q, R)
        assert_same_rotation(got, quat.from_matrix(R @ quat.to_matrix(Q) @ R.T), atol=1e-9)   # R Q R^T
        assert np.all(got[..., 0] >= 0.0)


@pytest.mark.realdata
def test_segment_solver_kernel_on_real_kinect_frames(humanoid):
    from game.sensor.formats import read_recording

    files = sorted(shared("kinect", "kinder-gator-dev").rglob("*.csv"))
    seq = read_recording(files[0])
    R = rt.sensor_to_world()
    P = np.asarray(seq.positions[::5], dtype=float) @ R.T
    P = P[np.all(np.isfinite(P), axis=(1, 2))]
    assert len(P) > 20
    plan = rt.compile_plan(humanoid, rt.deepmimic_map())
    got = rt.solve_from_positions(plan, P)
    for k in range(0, len(P), 7):
        assert_same_rotation(got[k], rt.solve_from_positions_numpy(plan, P[k]), atol=1e-9)


def _performer_frames(seconds=3.0, seed=2):
    from game.sensor.performer import VirtualPerformer

    seq, _ = VirtualPerformer(seed=seed, timeline=[(0.0, "walk"), (1.0, "wave")], noise="harsh").generate(seconds)
    return seq


@pytest.mark.parametrize("with_orientations", [True, False])
def test_retarget_pose_kernel_equals_numpy(humanoid, rng, with_orientations):
    """The batched pose kernel (filter, segments, orientations, eq. 1, gating) against its NumPy
    reference, on performer frames with harsh noise plus injected NaN and untrusted joints."""
    plan = rt.compile_plan(humanoid, rt.deepmimic_map())
    settings = rt.RetargetSettings()
    seq = _performer_frames()
    B = 24
    idx = rng.choice(len(seq), B, replace=False)
    P = np.array(seq.positions[idx], dtype=float)
    conf = np.array(seq.confidence[idx], dtype=float)
    P[rng.random((B, NUM_JOINTS)) < 0.05] = np.nan
    conf[rng.random((B, NUM_JOINTS)) < 0.1] = 0.0
    Q = np.array(seq.orientations[idx], dtype=float) if with_orientations else np.zeros((B, 0, 4))
    x_prev = P + rng.normal(scale=0.01, size=P.shape)
    dx_prev = rng.normal(scale=0.3, size=P.shape)
    dt = rng.uniform(0.02, 0.05, B)
    last = random_quats(rng, (B, len(humanoid)))
    has_last = rng.random(B) < 0.5
    R, r = rt._world_basis(False, 0.0)
    C = rt._calibration(plan, False, 0.0)
    got = rt.retarget_pose_kernel(plan, settings, R, r, P, conf, Q, x_prev, dx_prev, dt, last, has_last, C)
    ref = rt.retarget_pose_numpy(plan, settings, R, r, P, conf, Q, x_prev, dx_prev, dt, last, has_last, C)
    for k in (0, 1, 2, 4):                       # filtered positions, filter state, P_safe
        assert_allclose(got[k], ref[k], atol=1e-12, equal_nan=True)
    assert np.array_equal(got[3], ref[3])        # segment validity
    assert not got[3].all()                      # the injected faults made some segments untrusted
    for b in range(B):
        assert_same_rotation(got[5][b], ref[5][b], atol=1e-9)


def test_retarget_frames_batched_equals_one_by_one():
    """Several characters retargeted in one call equal each retargeted alone, frame after frame."""
    from game.character import default_character

    plan, settings = default_character().plan, rt.RetargetSettings()
    seqs = [_performer_frames(2.0, seed) for seed in (3, 4, 5)]
    alone = [rt.RetargetState() for _ in seqs]
    together = [rt.RetargetState() for _ in seqs]
    for i in range(0, 60):
        frames = [s.frame(i) for s in seqs]
        outs = rt.retarget_frames(plan, settings, together, [f.positions for f in frames],
                                  [f.confidence for f in frames], [f.orientations for f in frames], [1 / 30] * 3)
        together = [o[1] for o in outs]
        for k, f in enumerate(frames):
            out, alone[k] = rt.retarget_frame(plan, settings, alone[k], f.positions, f.confidence, f.orientations,
                                              1 / 30)
            assert_allclose(outs[k][0].positions, out.positions, atol=1e-12)
            assert_allclose(outs[k][0].rotations, out.rotations, atol=1e-12)
            assert outs[k][0].facing_yaw == pytest.approx(out.facing_yaw, abs=1e-12)
    assert together[0].calibrated


def test_without_numba_the_numpy_paths_give_the_same_puppet(monkeypatch):
    """Where numba is missing (kernels.AVAILABLE False) retargeting and FK run in NumPy: same pose."""
    from game.character import default_character

    plan, settings = default_character().plan, rt.RetargetSettings()
    seq = _performer_frames(1.5, 6)

    def run():
        st, outs = rt.RetargetState(), []
        for i in range(len(seq)):
            f = seq.frame(i)
            out, st = rt.retarget_frame(plan, settings, st, f.positions, f.confidence, f.orientations, 1 / 30)
            outs.append(out)
        return outs

    fast = run()
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    slow = run()
    for a, b in zip(fast, slow, strict=True):
        assert_allclose(a.positions, b.positions, atol=1e-9)
        assert_same_rotation(a.rotations, b.rotations, atol=1e-9)


def test_two_bone_ik_kernel_equals_numpy(rng):
    """Random legs, straight legs (the fallback axis), targets beyond reach and behind the hip."""
    from game.motion import ik

    n = 64
    a = rng.normal(size=(n, 3))
    b = a + rng.normal(size=(n, 3)) * 0.4
    c = b + rng.normal(size=(n, 3)) * 0.4
    c[:8] = b[:8] + (b[:8] - a[:8])                          # straight legs
    t = a + rng.normal(size=(n, 3)) * 0.5
    t[8:16] = a[8:16] + (c[8:16] - a[8:16]) * 5.0            # out of reach
    t[16:20] = a[16:20] - (c[16:20] - a[16:20])              # straight behind: between()'s opposite case
    g_a, g_b = random_quats(rng, (n,)), random_quats(rng, (n,))
    axis = rng.normal(size=(n, 3))
    for fb in (axis, None):
        got = ik.two_bone_ik(a, b, c, t, g_a, g_b, fallback_axis=fb)
        ref = ik.two_bone_ik_numpy(a, b, c, t, g_a, g_b, fallback_axis=fb)
        assert_same_rotation(got[0], ref[0], atol=1e-7)
        assert_same_rotation(got[1], ref[1], atol=1e-7)
    two = ik.two_bone_ik(a[:2], b[:2], c[:2], t[:2], g_a[:2], g_b[:2], fallback_axis=axis[0])   # broadcast axis
    assert two[0].shape == (2, 4)
    assert_same_rotation(two[1], ik.two_bone_ik_numpy(a[:2], b[:2], c[:2], t[:2], g_a[:2], g_b[:2],
                                                      fallback_axis=axis[0])[1], atol=1e-7)


@pytest.mark.parametrize("mode", ["adaptive", "faithful"])
def test_contact_kernel_equals_numpy(rng, mode):
    """kernels.contact_update against contact.contact_arrays on random feet, knees, thresholds,
    first frames (NaN knee baselines), flight and both-feet-up frames."""
    from game.motion import contact as ct

    s = ct.ContactSettings(mode=mode)
    C = 200
    foot = rng.normal(scale=0.1, size=(C, 2, 3))
    prev = foot + rng.normal(scale=0.02, size=(C, 2, 3))
    h = np.abs(rng.normal(scale=0.05, size=(C, 2)))
    h[:20] += 0.3                                            # both feet up: eq. (5) raises
    knee = rng.normal(scale=0.05, size=(C, 2))
    base = rng.normal(scale=0.05, size=(C, 3))
    base[::7] = np.nan                                       # first frames
    peak = np.abs(rng.normal(scale=0.05, size=(C, 2)))
    was = rng.random((C, 2)) < 0.5
    p_max, v_max = rng.uniform(0.03, 0.4, C), rng.uniform(0.4, 1.2, C)
    k_thr = rng.uniform(0.02, 0.08, (C, 2))
    run_start = np.where(rng.random((C, 2)) < 0.3, np.nan, rng.uniform(0, 5, (C, 2)))
    airborne = np.where(rng.random(C) < 0.1, 0.08, 0.0)
    t, dt = rng.uniform(0, 10, C), rng.uniform(0.01, 0.07, C)
    args = (foot, prev, h, knee, base, peak, was, p_max, v_max, k_thr, run_start, airborne, t, dt)
    got = kernels.contact_results(*kernels.contact_update(*args, ct._params(s), mode == "faithful"))
    ref = ct.contact_arrays(*args, s)
    names = "v lift base peak contact p_max v_max k_thr landed lifted run_start travel flight".split()
    for name, a, b in zip(names, got, ref, strict=True):
        assert_allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float), atol=1e-12, equal_nan=True,
                        err_msg=name)
    assert got[4].any()
    assert not got[4].all()


def test_place_legs_kernel_equals_numpy(rng):
    """The legs of the default character solved toward random targets: the kernel and its NumPy
    reference give the same pose; bone lengths kept; the toes below the feet carried along."""
    from game.character import default_character
    from game.motion import ik

    spec = default_character()
    sk = spec.skeleton
    feet, knees = spec.feet, spec.knees
    hips = sk.parents[knees]
    side = np.full(len(sk), -1)
    side[feet] = [0, 1]
    for j in range(1, len(sk)):
        if side[j] < 0 and side[sk.parents[j]] >= 0:
            side[j] = side[sk.parents[j]]
    side[feet] = -1
    below = np.flatnonzero(side >= 0)
    for _ in range(20):
        rot = quat.from_rotvec(rng.normal(scale=0.3, size=(len(sk), 3)))
        g_rot, g_pos = kinematics.forward(rot, sk.offsets, sk.parents, sk.levels)
        target = g_pos[feet] + rng.normal(scale=0.1, size=(2, 3))
        # the default humanoid has nothing below its ankles: carry two other joints as if there were
        carried = np.concatenate([below, [1, 2]]).astype(int)
        which = np.concatenate([side[below], [0, 1]]).astype(int)
        got = ik.place_legs(g_rot, g_pos, hips, knees, feet, sk.offsets, target, carried, which)
        ref = ik.place_legs_numpy(g_rot, g_pos, hips, knees, feet, sk.offsets, target, carried, which)
        assert_allclose(got[1][1] - g_pos[1], got[1][feet[0]] - g_pos[feet[0]], atol=1e-12)
        assert_same_rotation(got[0], ref[0], atol=1e-7)
        assert_allclose(got[1], ref[1], atol=1e-9)
        assert_allclose(np.linalg.norm(got[1][feet] - got[1][knees], axis=-1),
                        np.linalg.norm(sk.offsets[feet], axis=-1), atol=1e-9)


@pytest.mark.parametrize("facing_from", ["shoulders", "hips"])
def test_retarget_place_kernel_equals_numpy(rng, facing_from):
    """Eq. (3), FK, the ground snap and the body angle: kernel and NumPy, with a NaN hip frame."""
    from game.character import default_character

    plan = default_character().plan
    settings = rt.RetargetSettings(facing_from=facing_from)
    R, _ = rt._world_basis(False, 0.0)
    B = 12
    P_s = rt.reference_tpose()[None] + rng.normal(scale=0.05, size=(B, NUM_JOINTS, 3))
    P_s[3, 9] = np.nan                                                       # a hip lost: root falls back to p0
    P_safe = np.nan_to_num(P_s @ R.T)
    local = random_quats(rng, (B, len(plan.skeleton)))
    P0 = P_s[:, 9:11].mean(axis=1) + rng.normal(scale=0.02, size=(B, 3))
    ratio = rng.uniform(0.8, 1.2, B)
    got = rt._place_kernel(plan, settings, R, local, P_s, P_safe, P0, ratio)
    ref = rt._place_numpy(plan, settings, R, local, P_s, P_safe, P0, ratio)
    for a, b in zip(got, ref, strict=True):
        assert_allclose(a, b, atol=1e-12, equal_nan=True)
    assert np.isfinite(got[1]).all()                     # the roots


def test_apply_rotation_offset_kernel_equals_numpy(rng):
    from game.motion import springs

    off = rng.normal(scale=0.4, size=(40, 3))
    off[:10] *= 1e-7                      # the exponential map's series branch
    off[10] = 0.0
    q = random_quats(rng, (40,))
    assert_allclose(springs.apply_rotation_offset(off, q), springs.apply_rotation_offset_numpy(off, q), atol=1e-14)
    one = springs.apply_rotation_offset(off[0], q[0])            # other shapes: the NumPy form
    assert_allclose(one, springs.apply_rotation_offset_numpy(off[0], q[0]), atol=1e-14)


def test_sample_blend_kernel_equals_sample_then_blend(rng):
    """The splice's per-tick blend: kernels.sample_blend against blend.sample + blend.blend_sample
    on the default character's walk and run examples, over generic times and weights."""
    from game.character import default_character
    from game.motion import blend
    from game.motion.splice import library_for

    lib = library_for(default_character())
    for gait in lib.spaces:
        for ex in lib.space(gait).examples:
            for _ in range(40):
                w = rng.random(len(ex)) * (rng.random(len(ex)) < 0.6)
                w = w / w.sum() if w.sum() > 0 else np.eye(len(ex))[0]
                g = float(rng.uniform(-0.05, 1.05))
                knots = blend.knots_for(ex, w)
                smp = blend.sample(ex, g, knots)
                ref = blend.blend_sample(smp, w)
                got = kernels.sample_blend(g, knots, ex.keys, ex.rows.astype(np.int64), ex.rotations, ex.pelvis_rot,
                                           ex.pelvis_pos, ex.track, ex.planted, w)
                for a, b in zip(got[:3], ref[:3], strict=True):
                    assert_allclose(a, b, atol=1e-12)
                assert np.array_equal(got[3], ref[3])
                assert_allclose(got[4], smp.track, atol=1e-12)
                assert_allclose(kernels.sample_track(g, knots, ex.keys, ex.rows.astype(np.int64), ex.track),
                                smp.track, atol=1e-12)


def test_place_legs_rows_solves_only_its_rows_as_place_legs_does(rng):
    """Three of five poses' legs solved in one call, in place: each is what place_legs gives that
    pose alone, bit for bit, and the two poses not named are untouched."""
    from game.character import default_character

    spec = default_character()
    sk = spec.skeleton
    feet, knees = np.asarray(spec.feet, dtype=np.int64), np.asarray(spec.knees, dtype=np.int64)
    hips = np.asarray(sk.parents, dtype=np.int64)[knees]
    below, side = np.array([1, 2], dtype=np.int64), np.array([0, 1], dtype=np.int64)   # (as if below the feet)
    poses = [kinematics.forward(quat.from_rotvec(rng.normal(scale=0.3, size=(len(sk), 3))), sk.offsets, sk.parents,
                                sk.levels) for _ in range(5)]
    g_rot = np.array([p[0] for p in poses])
    g_pos = np.array([p[1] for p in poses])
    before = g_rot.copy(), g_pos.copy()
    rows = np.array([3, 0, 4], dtype=np.int64)
    target = g_pos[rows[:, None], feet] + rng.normal(scale=0.1, size=(3, 2, 3))
    offsets = np.asarray(sk.offsets, dtype=float)
    kernels.place_legs_rows(g_rot, g_pos, rows, np.tile(hips, (3, 1)), np.tile(knees, (3, 1)), np.tile(feet, (3, 1)),
                            np.tile(offsets[knees], (3, 1, 1)), np.tile(offsets[feet], (3, 1, 1)), target, below, side)
    for r, c in enumerate(rows):
        rot, pos = kernels.place_legs(before[0][c], before[1][c], hips, knees, feet, offsets[knees], offsets[feet],
                                      target[r], below, side)
        assert np.array_equal(g_rot[c], rot)
        assert np.array_equal(g_pos[c], pos)
        moved = np.linalg.norm(g_pos[c][feet] - target[r], axis=-1)
        assert (moved < np.linalg.norm(before[1][c][feet] - target[r], axis=-1)).all()     # toward the targets
    for c in (1, 2):
        assert np.array_equal(g_rot[c], before[0][c])
        assert np.array_equal(g_pos[c], before[1][c])


def test_foot_lock_kernel_equals_numpy_in_a_walking_world(monkeypatch):
    """Two characters walking on mocap with their feet locked: the compiled foot-lock step gives the
    same world poses and lock states as foot_lock_update + ik.place_legs (kernels off)."""
    from components.pose import GlobalPose
    from components.splice import FootLock, Gait
    from game import bench
    from game.sensor.replay import ReplaySource

    frames = bench.performer_frames(2, 6.0, seed=21)

    def run():
        sim = bench.make_simulation([ReplaySource(f) for f in frames])
        poses, locks, kept = [], [], []
        try:
            for _ in range(150):
                sim.tick()
                poses.append([sim.get(GlobalPose, e).positions.copy() for e in sim.entities])
                locks.append([sim.get(FootLock, e).weight.copy() for e in sim.entities])
                # the release hold: released, at full weight, walking (no chase then)
                kept.append([(~sim.get(FootLock, e).locked & (sim.get(FootLock, e).weight == 1.0)).any()
                             and sim.get(Gait, e).weight >= 1.0 for e in sim.entities])
        finally:
            sim.close()
        return np.array(poses), np.array(locks), np.array(kept)

    fast = run()
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    slow = run()
    assert_allclose(fast[0], slow[0], atol=1e-9)
    assert_allclose(fast[1], slow[1], atol=1e-12)
    assert (fast[1] > 0.5).any()                   # feet were locked
    assert np.array_equal(fast[2], slow[2])
    assert fast[2].any()                           # and held at their toe-offs


def test_swing_update_kernel_equals_numpy(rng):
    """Walking in place's swing measures: the kernel and the NumPy form, bit for bit, over random
    frames (lifts, landings, flight, held frames)."""
    from game.motion import gesture as gs

    fast, slow = gs.Swings(), gs.Swings()
    for i in range(600):
        obs = gs.Footwork(t=i / 30, in_contact=rng.random(2) < 0.6, landed=rng.random(2) < 0.2,
                          lifted=rng.random(2) < 0.2, lift=rng.random(2) * 0.1, height=rng.random(2) * 0.1,
                          feet=rng.normal(size=(2, 3)), travel=rng.random(2) * 0.05, flexion=rng.random(2) * 0.3,
                          flight=bool(rng.random() < 0.1), tilt=float(rng.random()), trusted=bool(rng.random() < 0.9))
        twist = float(rng.random())
        fast, slow = gs.swing_update(fast, obs, twist), gs.swing_update_numpy(slow, obs, twist)
        for name in vars(slow):
            assert np.array_equal(getattr(fast, name), getattr(slow, name), equal_nan=True), name


def test_track_delta_kernel_equals_numpy(rng, monkeypatch):
    from game.motion import blend

    cases = []
    for n in (1, 3, 7):
        a = rng.normal(size=(n, 3))
        cases.append((a, a + rng.normal(scale=0.05, size=(n, 3)), rng.dirichlet(np.ones(n))))
    fast = [blend.track_delta(*c) for c in cases]
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    for (d, y), c in zip(fast, cases, strict=True):
        d_ref, y_ref = blend.track_delta(*c)
        assert_allclose(d, d_ref, atol=1e-14)
        assert y == pytest.approx(y_ref, abs=1e-14)


def test_decay_and_apply_kernel_equals_numpy(rng, monkeypatch):
    """The splice's per-tick inertialization (decay the offsets, apply them): the kernel and the
    NumPy form, bit for bit."""
    from game.motion import springs

    cases = []
    for m in (1, 5, 13):
        cases.append((rng.normal(scale=0.3, size=(m, 3)), rng.normal(size=(m, 3)), rng.normal(size=3),
                      rng.normal(size=3), float(rng.uniform(0.05, 0.3)), 1 / 30, random_quats(rng, (m - 1,)),
                      random_quats(rng, ()), rng.normal(size=3)))
    copies = [[np.array(x) if isinstance(x, np.ndarray) else x for x in c] for c in cases]
    before = np.array(cases[0][0])
    fast = [springs.decay_and_apply(*c) for c in cases]
    slow = [springs.decay_and_apply_numpy(*c) for c in copies]
    for f, s, c, c2 in zip(fast, slow, cases, copies, strict=True):
        for a, b in zip((*f, *c[:4]), (*s, *c2[:4]), strict=True):        # the results, the offsets decayed in place
            assert np.array_equal(a, b)
    assert not np.array_equal(cases[0][0], before)                    # they did decay


def test_rotation_offset_kernel_equals_numpy(rng):
    """The inertialization offset at a switch: kernels.rotation_offset against the NumPy form, over
    random pairs, nearly equal pairs (the series below 1e-8) and opposite hemispheres."""
    from game.motion import springs

    src = random_quats(rng, (60,))
    dst = random_quats(rng, (60,))
    dst[:20] = src[:20] + rng.normal(scale=1e-10, size=(20, 4))
    dst[20:30] = -src[20:30]
    got = springs.rotation_offset(src, dst)
    ref = springs.rotation_offset_numpy(src, dst)
    assert_allclose(got, ref, rtol=0, atol=1e-13)
    assert_same_rotation(springs.apply_rotation_offset(got, dst), src, atol=1e-9)


def _assert_candidates_equal(space, turns, rng, monkeypatch):
    """BlendSpace.candidates, candidate_steps and query_step_length with the kernel against the
    NumPy path (kernels off), over turn rates and random step-length queries."""
    queries = [(int(rng.integers(2)), float(rng.uniform(0.1, 1.2)), float(t), float(rng.uniform(0.3, 1.0)))
               for t in turns]
    def run():
        cands = [space.candidates(lead, t) for lead in (0, 1) for t in turns]
        steps = [space.candidate_steps(t) for t in turns]
        picks = [space.query_step_length(lead, length, t, step) for lead, length, t, step in queries]
        picks += [space.query_step_length(lead, length, t) for lead, length, t, _ in queries[:20]]
        return cands, steps, picks

    fast = run()
    with monkeypatch.context() as m:
        m.setattr(kernels, "AVAILABLE", False)
        slow = run()
    for f, s in zip(fast, slow, strict=True):
        for a, b in zip(f, s, strict=True):
            for x, y in zip(a, b, strict=True):
                assert x.shape == y.shape
                assert_allclose(x, y, rtol=0, atol=1e-12)


def _turns(space, rng):
    """Turn rates inside, outside and at the ends of the examples' range (rad/s), and straight."""
    b = space.bases[0]
    lo, hi = (b.lo[-1] * b.scale[-1], b.hi[-1] * b.scale[-1]) if space.dims == 2 else (-1.0, 1.0)
    return [0.0, lo, hi, *rng.uniform(lo - 0.5 * (hi - lo), hi + 0.5 * (hi - lo), 150)]


def test_blend_candidates_kernel_equals_numpy_on_the_default_character(rng, monkeypatch):
    from game.character import default_character
    from game.motion.splice import library_for

    lib = library_for(default_character())
    assert any(s.dims == 2 for s in lib.spaces.values())          # a hull is projected onto
    for space in lib.spaces.values():
        _assert_candidates_equal(space, _turns(space, rng), rng, monkeypatch)


@pytest.mark.realdata
def test_blend_candidates_kernel_equals_numpy_on_the_bandai_character(rng, monkeypatch):
    from game.character import bandai_character
    from game.motion.splice import library_for

    folder = shared("mocap", "bandai", "dataset-2")
    lib = library_for(bandai_character(sorted(folder.glob("dataset-2_walk_*.bvh"))))
    for space in lib.spaces.values():
        _assert_candidates_equal(space, _turns(space, rng), rng, monkeypatch)


def test_blend_candidates_kernel_equals_numpy_on_hulls_with_edges_along_the_query(rng, monkeypatch):
    """Hand-made 2D spaces whose hull has edges at constant turn rate (both ends count), collinear
    examples (no hull: the box) and a triangle, queried at and around those turn rates."""
    from types import SimpleNamespace

    from game.motion import blend
    from game.motion.splice import BlendSpace

    sets = [np.array([[0.5, 0.0], [1.5, 0.0], [1.6, 0.25], [1.4, 0.5], [0.6, 0.5], [0.4, 0.25]]),  # flat ends
            np.array([[0.5, 0.0], [1.0, 0.2], [1.5, 0.4]]),                               # collinear
            np.array([[0.6, -0.4], [1.4, 0.1], [0.8, 0.6]])]
    for params in sets:
        n = len(params)
        basis = blend.fit_cardinal(params, scale=np.array([1.0, 0.5]))
        ex = SimpleNamespace(length=rng.uniform(0.3, 0.8, n), duration=rng.uniform(0.4, 0.7, n))
        space = BlendSpace("walk", (ex, ex), (basis, basis), 2, False)
        turns = [*params[:, 1], -0.3, 0.0, 0.5, 0.6, *rng.uniform(-1.0, 1.0, 60)]
        _assert_candidates_equal(space, turns, rng, monkeypatch)


@pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed: nothing is compiled")
def test_compiled_on_disk_looks_for_numbas_index_files(tmp_path, monkeypatch, capsys):
    """A fresh clone has no cache, and its first run compiles the kernels (~20 s): `wipnav run`
    and `play` say so first (play also compiles them before its window opens)."""
    from game.commands import run

    assert all(hasattr(getattr(kernels, n), "py_func") for n in kernels.TICK_KERNELS)   # numba kernels all
    assert not kernels.compiled_on_disk([tmp_path])
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "kernels.forward-120.py311.nbi").write_bytes(b"")     # loading compiles that one
    assert not kernels.compiled_on_disk([tmp_path])
    for i, name in enumerate(kernels.TICK_KERNELS):
        (tmp_path / "sub" / f"kernels.{name}-{i}.py311.nbi").write_bytes(b"")
    assert kernels.compiled_on_disk([tmp_path])
    assert not kernels.compiled_on_disk([tmp_path / "nowhere"])
    monkeypatch.setattr(kernels, "compiled_on_disk", lambda: False)
    assert run.compile_notice("run")
    assert "compiling the motion kernels (the first run only" in capsys.readouterr().err
    monkeypatch.setattr(kernels, "compiled_on_disk", lambda: True)
    assert not run.compile_notice("run")
    assert capsys.readouterr().err == ""


def test_body_angles_kernel_equals_numpy_on_real_kinect_frames_and_nan(rng):
    """The verifier's joint angles, every character of a tick in one call, against verifier.body_angles
    frame by frame: real Kinect v1 skeletons (Kinder-Gator walking in place), random ones, missing joints."""
    from game.motion import verifier as vf
    from game.sensor.formats import read_recording

    root = shared("kinect", "kinder-gator-dev")
    seq = read_recording(sorted(root.rglob("POSE-p565_17-*.csv"))[0])
    P = np.concatenate([np.asarray(seq.positions[::3], dtype=float), rng.normal(size=(40, NUM_JOINTS, 3))])
    P[-5:, rng.integers(0, NUM_JOINTS, 5)] = np.nan
    angles, pitch = kernels.body_angles(P)
    for k in range(len(P)):
        a, p = vf.body_angles(P[k])
        assert_allclose(angles[k], a, atol=1e-12, equal_nan=True)
        assert_allclose(pitch[k], p, atol=1e-12, equal_nan=True)
    assert np.isnan(angles[-1]).any()
    assert np.isfinite(angles[0]).all()
    got = vf.body_angles_of(P[:1])
    assert got[0].shape == (1, 2, 3)
    assert got[1].shape == (1,)


def test_cues_update_kernel_equals_frame_cues_and_cues_update(rng, monkeypatch):
    """The verifier's per-frame swing cues: the compiled frame_update against frame_cues then
    cues_update (its NumPy reference), over random frames with lifts, landings and NaN angles."""
    from game.motion import verifier as vf

    fast = slow = vf.SwingCues()
    for _ in range(400):
        lifted, up = rng.random(2) < 0.2, rng.random(2) < 0.5
        args = (rng.random(2) * 0.1, rng.random(2) * 0.1, rng.normal(size=(2, 3)), rng.normal(size=3),
                np.array([np.sin(a := rng.uniform(-3, 3)), 0.0, np.cos(a)]), rng.random(2) * 0.1, rng.random(2) * 0.2,
                float(rng.random()), float(rng.uniform(-4, 4)),
                np.where(rng.random((2, 3)) < 0.05, np.nan, rng.normal(size=(2, 3))), float(rng.random()))
        flags = (lifted, up, rng.random(2) < 0.5, rng.random(2) < 0.2)
        raw_f, fast = vf.frame_update(fast, *args, *flags)
        with monkeypatch.context() as m:
            m.setattr(kernels, "AVAILABLE", False)
            raw_s, slow = vf.frame_update(slow, *args, *flags)
        assert_allclose(raw_f, raw_s, rtol=0, atol=0, equal_nan=True)
        for name in ("origin", "peak", "frames", "support"):
            assert_allclose(getattr(fast, name), getattr(slow, name), rtol=0, atol=1e-15, equal_nan=True, err_msg=name)


def test_in_step_bounds_kernel_equals_numpy(rng):
    """The speed bounds of walking in step (splice.in_step_bounds), compiled and in NumPy, bit for bit:
    on the default character's candidate blends at turn rates and cadences, and on random ones
    (some with no blend in step)."""
    from game.character import default_character
    from game.motion import splice as sp

    space = sp.library_for(default_character()).spaces["walk"]
    for turn in (0.0, 0.3, -0.6):
        lengths, durations = space.candidate_steps(turn)
        for cadence in (0.8, 1.2, 1.6, 2.0, 2.6, 4.0):
            assert sp.in_step_bounds(lengths, durations, cadence, 1.3) == \
                sp.in_step_bounds_numpy(lengths, durations, cadence, 1.3)
    for _ in range(300):
        lengths, durations = rng.uniform(0.2, 0.9, (2, 9)), rng.uniform(0.3, 1.2, (2, 9))
        cadence = float(rng.uniform(0.5, 5.0))
        assert sp.in_step_bounds(lengths, durations, cadence, 1.3) == \
            sp.in_step_bounds_numpy(lengths, durations, cadence, 1.3)


def test_mocap_feet_heights_kernel_equals_numpy(rng):
    """splice.mocap_feet_heights (the kernel) against its NumPy reference on the default
    character, random locals, legs and pelvis; the puppet's locals are not written."""
    from game.character import default_character
    from game.motion import splice as sp

    spec = default_character()
    sk = spec.skeleton
    joints = np.array([7, 8, 9, 10, 11, 12])
    rotations = random_quats(rng, (len(sk),))
    before = rotations.copy()
    heights = []
    for _ in range(5):
        legs, prot, ppos = random_quats(rng, (len(joints),)), random_quats(rng, ()), rng.normal(size=3)
        got = sp.mocap_feet_heights(rotations, sk, joints, spec.feet, legs, prot, ppos)
        assert got.shape == (2,)
        assert_allclose(got, sp.mocap_feet_heights_numpy(rotations, sk, joints, spec.feet, legs, prot, ppos),
                        atol=1e-12)
        heights.append(got)
    assert np.ptp(heights) > 0.01                                # the poses differ, and so do the feet
    np.testing.assert_array_equal(rotations, before)
