"""game.motion.actions: the jump and kick cues, their decision points and the fitted model, on
constructed frames with known answers (the real recordings: tests/test_recogniser.py)."""

import json
import math

import numpy as np
import pytest

from game.motion import actions as ac

SETTINGS = ac.ActionSettings()
GATE = 0.04
HIPS = np.array([[0.09, 0.88, 0.0], [-0.09, 0.88, 0.0]])          # facing +Z: the left hip at +x


def frame(t, raw_rise=(0.0, 0.0, 0.0), feet=None, down=(True, True), ratio=1.0, height=(0.0, 0.0), root_y=0.88):
    """One frame of a user standing (raw hip centre 0.0 m, feet -0.8 m in the sensor frame) with the
    raw joints risen by raw_rise, the puppet's feet at `feet` (2, 3)."""
    feet = np.array([[0.09, 0.06, 0.0], [-0.09, 0.06, 0.0]]) if feet is None else np.asarray(feet, dtype=float)
    knees = (HIPS + feet) / 2 + np.array([0.0, 0.0, 0.02])
    raw = np.array([0.0, -0.8, -0.8]) + np.asarray(raw_rise, dtype=float)
    return ac.ActionFrame(t, np.array(down), np.array(height, dtype=float), 0.0, feet, knees, HIPS,
                          np.array([0.0, root_y, 0.0]), np.array([0.0, 1.35, 0.0]), raw, ratio)


def run(frames):
    cues, out = ac.ActionCues(), []
    for f in frames:
        cues, dps = ac.cues_update(cues, f, SETTINGS, GATE)
        out += [(f.t, *d) for d in dps]
    return cues, out


def test_a_jump_both_feet_and_the_hips_up_together_is_a_flight_with_decision_points():
    fps = 30.0
    stand = [frame(k / fps) for k in range(30)]
    rise = [0.02, 0.06, 0.10, 0.12, 0.10, 0.06, 0.02]               # a 0.12 m flight, 7 frames
    flight = [frame((30 + k) / fps, (r, r, r)) for k, r in enumerate(rise)]
    after = [frame((37 + k) / fps) for k in range(10)]
    _, dps = run([*stand, *flight, *after])
    jumps = [d for d in dps if d[1] == "jump"]
    assert jumps, "no jump decision point"
    names = list(ac.JUMP_FEATURES)
    # the lift is the median of the last three frames: one frame of 6 cm is no flight; from the
    # median's first frame over the gate on, one DP a frame (not the first: two frames make a flight)
    assert {d[3] for d in jumps} == {jumps[0][3]}                   # one episode
    last = jumps[-1][5]
    # the median of 0.10, 0.12, 0.10 (less the little the levels rose while the lift was under the gate)
    assert last[names.index("lift")] == pytest.approx(0.10, abs=1e-3)
    assert last[names.index("asym")] == pytest.approx(0.0)
    assert jumps[0][4] <= jumps[-1][4]                               # its size (peak lift) only grows
    assert not [d for d in dps if d[1] == "kick"]


def test_one_foot_up_a_running_step_is_no_flight_and_a_short_spike_is_none():
    fps = 30.0
    frames = [frame(k / fps) for k in range(30)]
    frames += [frame((30 + k) / fps, (0.05, 0.15, 0.0)) for k in range(6)]          # one foot and the hips
    frames += [frame(36 / fps, (0.2, 0.2, 0.2))]                                    # a one-frame spike
    frames += [frame((37 + k) / fps) for k in range(5)]
    _, dps = run(frames)
    assert not [d for d in dps if d[1] == "jump"]


def test_a_missing_joint_measures_no_lift_and_keeps_the_standing_levels():
    fps = 30.0
    frames = [frame(k / fps) for k in range(10)]
    broken = frame(10 / fps, (0.3, 0.3, 0.3))
    broken = ac.ActionFrame(**{**broken.__dict__, "raw": np.array([np.nan, -0.5, -0.5])})
    cues, dps = run([*frames, broken, broken, broken])
    assert not dps
    assert np.all(np.isfinite(cues.standing))


def test_the_rise_is_in_the_character_domain_a_childs_small_jump_scaled_by_its_leg_ratio():
    fps = 30.0
    stand = [frame(k / fps, ratio=1.6) for k in range(30)]
    flight = [frame((30 + k) / fps, (0.05, 0.05, 0.05), ratio=1.6) for k in range(5)]
    _, dps = run([*stand, *flight])
    jumps = [d for d in dps if d[1] == "jump"]
    assert jumps[-1][5][ac.JUMP_FEATURES.index("lift")] == pytest.approx(0.08)      # 5 cm x 1.6


def test_the_standing_levels_follow_the_user_with_their_halflife_only_while_both_feet_are_down():
    fps = 30.0
    frames = [frame(k / fps) for k in range(3)]
    frames += [frame((3 + k) / fps, (0.02, 0.02, 0.02)) for k in range(60)]       # the user 2 cm higher, 2 s
    cues, _ = run(frames)
    moved = cues.standing - np.array([0.0, -0.8, -0.8])
    assert moved == pytest.approx(np.full(3, 0.02 * 0.5), abs=0.002)              # half way after one halflife
    cues2, _ = run([*frames[:3], *[frame((3 + k) / fps, (0.02, 0.02, 0.02), down=(True, False))
                                   for k in range(60)]])
    assert cues2.standing == pytest.approx(np.array([0.0, -0.8, -0.8]))


def kick_frames(foot=1, reach=0.6, up=0.4, fps=30.0):
    """Standing, then `foot` swung forward and up (the other down) over 0.5 s, then down again."""
    out = [frame(k / fps) for k in range(30)]
    n = 15
    for k in range(n):
        s = math.sin(math.pi * (k + 1) / (n + 1))
        feet = np.array([[0.09, 0.06, 0.0], [-0.09, 0.06, 0.0]])
        feet[foot] += [0.0, up * s, reach * s]
        h = np.zeros(2)
        h[foot] = up * s
        down = [True, True]
        down[foot] = False
        out.append(frame((30 + k) / fps, feet=feet, down=tuple(down), height=h))
    out += [frame((30 + n + k) / fps) for k in range(5)]
    return out


@pytest.mark.parametrize("foot", [0, 1])
def test_a_kick_swing_gives_decision_points_of_that_foot_ahead_and_up(foot):
    _, dps = run(kick_frames(foot))
    kicks = [d for d in dps if d[1] == "kick"]
    assert kicks
    assert {d[2] for d in kicks} == {foot}
    names = list(ac.KICK_FEATURES)
    v = kicks[-1][5]
    assert v[names.index("ahead")] == pytest.approx(0.6, abs=0.02)
    assert v[names.index("height")] == pytest.approx(0.4, abs=0.02)
    assert v[names.index("support")] == 1.0
    assert v[names.index("speed")] > 1.0                          # thrown: over a metre a second
    assert v[names.index("thigh")] > 0.5                          # the thigh raised ahead
    # the first DP comes once the swing has lasted min_swing
    assert kicks[0][0] - kicks[0][6] >= SETTINGS.min_swing - 1e-9
    assert not [d for d in dps if d[1] == "jump"]


def test_the_landings_before_a_swing_count_only_real_steps():
    fps = 30.0
    frames = [frame(k / fps) for k in range(20)]
    flicker = [frame((20 + k) / fps, down=(k % 2 == 0, True)) for k in range(10)]     # one-frame flickers
    steps = []
    t = 30
    for _ in range(2):                                                                 # two real steps
        steps += [frame((t + k) / fps, down=(False, True)) for k in range(6)]
        steps += [frame((t + 6 + k) / fps) for k in range(4)]
        t += 10
    cues, _ = run([*frames, *flicker, *steps])
    assert len(cues.landings) == 2


def _model(kind="kick", **kw):
    n = len(ac.FEATURES[kind])
    coef = np.zeros(n)
    coef[0] = 1.0
    args = {"kind": kind, "features": ac.FEATURES[kind], "mean": np.zeros(n), "scale": np.ones(n), "coef": coef,
            "intercept": 0.0, "envelope": {"tilt": (None, 0.5)}, "threshold": 0.6, "fitted": {"command": "test"}}
    return ac.ActionModel(**{**args, **kw})


def test_the_model_scores_inside_its_envelope_and_round_trips_through_its_file(tmp_path):
    m = _model()
    x = np.zeros(len(ac.KICK_FEATURES))
    x[0] = 0.5                                                     # ahead 0.5 m (not a log feature)
    assert m.probability(x) == pytest.approx(1 / (1 + math.exp(-0.5)))
    x[1] = 0.3                                                     # height enters as log(0.3 + 1 cm)
    assert ac.transform("kick", x)[1] == pytest.approx(math.log(0.31))
    x[ac.KICK_FEATURES.index("tilt")] = 0.8                        # bowed: out of the envelope
    assert m.probability(x) == 0.0
    path = tmp_path / "m.json"
    ac.write_models({"kick": m, "jump": _model("jump", envelope={})}, path)
    back = ac.load_models(path)
    assert set(back) == {"kick", "jump"}
    np.testing.assert_allclose(back["kick"].coef, m.coef)
    assert back["kick"].envelope == {"tilt": (None, 0.5)}
    assert json.loads(path.read_text())["format"] == ac.FORMAT


def test_a_model_of_other_features_or_a_bad_file_is_refused(tmp_path):
    with pytest.raises(ValueError, match="not this version's"):
        _model(features=("a", "b"))
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "something else"}')
    with pytest.raises(ValueError, match="not an action model file"):
        ac.load_models(bad)
    with pytest.raises(ValueError, match="cannot read"):
        ac.load_models(tmp_path / "missing.json")
    with pytest.raises(ValueError, match="gestures must be a list"):
        ac.ActionSettings(gestures="jump")


def test_the_shipped_models_load_with_thresholds_at_least_the_models_own_boundary():
    models = ac.models_of(SETTINGS)
    assert set(models) == set(ac.KINDS)
    for m in models.values():
        assert 0.5 <= m.threshold <= 1.0
        assert m.fitted["command"].startswith("wipnav fit-recogniser")
    assert ac.models_of(ac.ActionSettings(model=ac.NO_MODEL)) is None


# -- the compiled cues (kernels.action_frames) against the reference --------------------------------

def same_dps(a: tuple, b: tuple) -> bool:
    """Two frames' decision points equal, bit for bit (NaN equal to NaN)."""
    if len(a) != len(b):
        return False
    return all(x[:4] == y[:4] and x[5] == y[5] and np.array_equal(x[4], y[4], equal_nan=True)
               for x, y in zip(a, b, strict=True))


def kick_and_jump(fps=30.0):
    """Constructed frames: standing, a left kick thrown ahead and up, standing, a crouch and a jump."""
    out = [frame(k / fps) for k in range(int(fps))]
    n = len(out)
    for k in range(int(0.4 * fps)):                         # the left foot swung ahead and up
        s = math.sin(math.pi * k / (0.4 * fps))
        feet = [[0.09, 0.06 + 0.3 * s, 0.5 * s], [-0.09, 0.06, 0.0]]
        out.append(frame((n + k) / fps, (0.0, 0.3 * s, 0.0), feet=feet, down=(False, True), height=(0.3 * s, 0.0)))
    n = len(out)
    out += [frame((n + k) / fps) for k in range(int(fps))]
    n = len(out)
    for k in range(int(0.3 * fps)):                          # the crouch
        out.append(frame((n + k) / fps, (-0.1 * math.sin(math.pi * k / (0.3 * fps)), 0.0, 0.0)))
    n = len(out)
    for k in range(int(0.3 * fps)):                          # the flight
        r = 0.15 * math.sin(math.pi * k / (0.3 * fps))
        out.append(frame((n + k) / fps, (r, r, r), down=(r < 0.02, r < 0.02)))
    n = len(out)
    return out + [frame((n + k) / fps) for k in range(int(fps))]


def test_the_compiled_cues_equal_the_reference_frame_by_frame_on_a_kick_and_a_jump():
    frames = kick_and_jump()
    cues, rows, kinds = ac.ActionCues(), ac.cue_rows(1), set()
    for f in frames:
        cues, ref = ac.cues_update(cues, f, SETTINGS, GATE)
        rows, (got,) = ac.cues_update_many(rows, [ac.frame_row(f)], SETTINGS, GATE)
        assert same_dps(ref, got), f"t={f.t}: {ref} != {got}"
        kinds |= {d[0] for d in ref}
    assert kinds == {"jump", "kick"}                  # (both paths exercised, not only standing)
    assert int(rows[0, ac.kernels.ACTION_EPISODES]) == cues.episodes


def test_several_characters_in_one_call_each_get_what_they_get_alone():
    a, b = kick_and_jump(), kick_and_jump()[5:]       # two users out of step
    b = [ac.ActionFrame(**{**vars(f), "ratio": 1.3}) for f in b]          # and one of them smaller
    alone = []
    for seq in (a, b):
        rows, out = ac.cue_rows(1), []
        for f in seq:
            rows, (d,) = ac.cues_update_many(rows, [ac.frame_row(f)], SETTINGS, GATE)
            out.append(d)
        alone.append(out)
    rows, together = ac.cue_rows(2), ([], [])
    for k in range(len(b)):
        rows, (da, db) = ac.cues_update_many(rows, [ac.frame_row(a[k]), ac.frame_row(b[k])], SETTINGS, GATE)
        together[0].append(da)
        together[1].append(db)
    assert all(same_dps(x, y) for x, y in zip(alone[0], together[0], strict=False))
    assert all(same_dps(x, y) for x, y in zip(alone[1], together[1], strict=True))
    assert any(alone[1])
    assert not all(same_dps(x, y) for x, y in zip(alone[0], alone[1], strict=False))   # (the batch kept them apart)


def test_a_sensor_faster_than_the_lift_ring_still_jumps_with_the_crouch_of_its_last_frames():
    # 200 frames/s: JUMP_BEFORE holds 120 lifts, the ring ACTION_LIFTS (64). The flight and its
    # features are the reference's; the crouch looks back over the last 64 frames (0.32 s), which
    # hold this crouch's deepest frame, so it is the reference's too
    frames = kick_and_jump(fps=200.0)
    cues, rows = ac.ActionCues(), ac.cue_rows(1)
    jumps = 0
    for f in frames:
        cues, ref = ac.cues_update(cues, f, SETTINGS, GATE)
        rows, (got,) = ac.cues_update_many(rows, [ac.frame_row(f)], SETTINGS, GATE)
        assert same_dps(ref, got), f"t={f.t}"
        jumps += sum(d[0] == "jump" for d in got)
    assert jumps
    assert int(rows[0, ac.kernels.ACTION_NLIFTS]) == ac.kernels.ACTION_LIFTS


@pytest.mark.realdata
def test_the_compiled_cues_equal_the_reference_on_real_recordings(monkeypatch):
    """The ActionFrames the pipeline builds from four Kinder-Gator recordings (two jumps, a kick and
    jumping jacks, three participants), through both: bit for bit, alone and together."""
    from tests.conftest import kinder_gator

    import systems.actions as sa
    from game.motion.contact import ContactSettings
    from game.scenario import run_scenario, scenario_for

    files = kinder_gator("p565_21", "p565_49", "p169_23", "p290_56")
    seen: list = []
    build = sa.action_row

    def recorded(view):
        row = build(view)
        if row is not None:
            seen[-1].append(ac.ActionFrame.from_row(row))
            assert ac.frame_row(seen[-1][-1]) == row            # (the frame and its row say the same)
        return row

    monkeypatch.setattr(sa, "action_row", recorded)
    for path in files:
        seen.append([])
        run_scenario(scenario_for(f"replay:{path}"))
    gate = ContactSettings().flight_height
    kinds, refs = set(), []
    for frames in seen:
        cues, out = ac.ActionCues(), []
        for f in frames:
            cues, d = ac.cues_update(cues, f, SETTINGS, gate)
            out.append(d)
            kinds |= {x[0] for x in d}
        refs.append(out)
    assert kinds == {"jump", "kick"}
    n = min(len(s) for s in seen)
    rows = ac.cue_rows(len(seen))
    for k in range(n):
        rows, dps = ac.cues_update_many(rows, [ac.frame_row(s[k]) for s in seen], SETTINGS, gate)
        for c, d in enumerate(dps):
            assert same_dps(refs[c][k], d), f"{files[c].name} frame {k}"
    for c, frames in enumerate(seen):               # and each alone to its end
        row = ac.cue_rows(1)
        for k, f in enumerate(frames):
            row, (d,) = ac.cues_update_many(row, [ac.frame_row(f)], SETTINGS, gate)
            assert same_dps(refs[c][k], d), f"{files[c].name} frame {k}"
