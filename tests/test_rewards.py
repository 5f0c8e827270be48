"""Reward shaping (``larynx_env.envs.rewards``) and the direction of each task's reward terms.

Each direction test holds a constant action from a warm-up at that same activation
(``initial_activation`` task option) with fixed targets (``reset(options={"targets": ...})``),
noise on, and compares the mean over the last steps of the episode.
"""
from __future__ import annotations


import gymnasium as gym
import numpy as np
import pytest

import larynx_env.envs  # noqa: F401  (registers the envs)
from larynx_env.envs.rewards import SIGMOIDS, semitones, tolerance

P_1400 = 1400.0 / 2500.0          # 6th action entry giving 1.4 kPa with the default range


# ---------------------------------------------------------------------- tolerance
@pytest.mark.parametrize("sigmoid", SIGMOIDS)
def test_tolerance_shape(sigmoid):
    assert tolerance(0.3, (0.0, 0.5), 1.0, sigmoid) == 1.0
    assert tolerance(0.5, (0.0, 0.5), 1.0, sigmoid) == 1.0
    assert tolerance(1.5, (0.0, 0.5), 1.0, sigmoid, value_at_margin=0.1) == pytest.approx(0.1)
    assert tolerance(-1.0, (0.0, 0.5), 1.0, sigmoid, value_at_margin=0.1) == pytest.approx(0.1)
    xs = np.linspace(0.5, 3.0, 40)
    v = [tolerance(float(x), (0.0, 0.5), 1.0, sigmoid) for x in xs]
    assert all(0.0 <= a <= 1.0 for a in v)
    assert all(a >= b for a, b in zip(v, v[1:]))          # non-increasing away from the bounds
    assert type(tolerance(2.0, (0, 1), 1.0, sigmoid)) is float


def test_tolerance_edge_cases():
    assert tolerance(float("nan"), (0, 1), 1.0) == 0.0
    assert tolerance(float("inf"), (0, 1), 1.0) == 0.0
    assert tolerance(1.01, (0, 1), 0.0) == 0.0            # margin 0: a step
    with pytest.raises(ValueError, match="bounds"):
        tolerance(0.0, (1.0, 0.0), 1.0)
    with pytest.raises(ValueError, match="margin"):
        tolerance(0.0, (0.0, 1.0), -1.0)
    with pytest.raises(ValueError, match="sigmoid"):
        tolerance(2.0, (0.0, 1.0), 1.0, "cubic")


def test_semitones():
    assert semitones(200.0, 100.0) == pytest.approx(12.0)
    assert semitones(100.0, 200.0) == pytest.approx(-12.0)
    assert semitones(0.0, 100.0) == -48.0 and semitones(float("nan"), 100.0) == -48.0


# ---------------------------------------------------------------------- helpers
def hold(env_id, action, targets, steps=25, last=10, **kw):
    """Mean reward, reward terms and features over the last ``last`` of ``steps`` steps."""
    a = np.asarray(action, dtype=np.float32)
    opts = {"initial_activation": [float(x) for x in a[:5]], **kw.pop("task_options", {})}
    env = gym.make(env_id, task_options=opts, **kw)
    env.reset(seed=0, options={"targets": targets} if targets is not None else None)
    infos, rewards = [], []
    for _ in range(steps):
        _, r, term, trunc, info = env.step(a)
        assert not term
        infos.append(info)
        rewards.append(r)
    tail = infos[-last:]
    out = {"reward": float(np.mean(rewards[-last:]))}
    for k in tail[0]["reward_terms"]:
        out[k] = float(np.mean([i["reward_terms"][k] for i in tail]))
    for k in ("f0", "spl", "voicing", "ag_min", "contact_pressure"):
        if k in tail[0]:
            out["feat_" + k] = float(np.median([i[k] for i in tail]))
    return out


# ---------------------------------------------------------------------- directions
def test_pitch_target_closer_f0_higher_reward():
    target = {"target_f0": 190.0}
    near = hold("Larynx/PitchTarget-v0", [0.5, 0.5, 0.0, 0.2, 0.3], target)      # ~186 Hz
    mid = hold("Larynx/PitchTarget-v0", [0.5, 0.5, 0.0, 0.4, 0.4], target)       # ~225 Hz
    far = hold("Larynx/PitchTarget-v0", [0.5, 0.5, 0.0, 0.6, 0.3], target)       # ~280 Hz
    errs = [abs(semitones(x["feat_f0"], 190.0)) for x in (near, mid, far)]
    assert errs[0] < errs[1] < errs[2]
    assert near["reward"] > mid["reward"] > far["reward"]
    assert near["pitch"] > 0.5 > far["pitch"]
    assert near["pitch_coarse"] > mid["pitch_coarse"] > far["pitch_coarse"]


def test_pitch_target_fixed_by_task_option_range():
    env = gym.make("Larynx/PitchTarget-v0", task_options={"f0_range": [186.0, 186.0 * 1.0001]})
    _, info = env.reset(seed=4)
    assert 186.0 <= info["target_f0"] <= 186.02


def test_pitch_target_unvoiced_scores_nothing():
    """An abducted larynx (no voice) gets no pitch reward, whatever the target."""
    r = hold("Larynx/PitchTarget-v0", [0.1, 0.1, 0.6, 0.2, 0.3], {"target_f0": 150.0})
    assert r["feat_f0"] == 0.0
    assert r["pitch"] == 0.0 and r["pitch_coarse"] < 1e-6


def test_hyperfunction_cocontraction_lowers_reward():
    """At (nearly) equal f0, higher CT+TA co-contraction costs reward."""
    env_id = "Larynx/Hyperfunction-v0"
    low_a = [0.5, 0.5, 0.0, 0.3, 0.3, P_1400]
    high_a = [0.5, 0.5, 0.0, 0.6, 0.8, P_1400]
    ref = hold(env_id, low_a, None)
    targets = {"target_f0": ref["feat_f0"], "target_spl": ref["feat_spl"]}
    low = hold(env_id, low_a, targets)
    high = hold(env_id, high_a, targets)
    assert abs(semitones(high["feat_f0"], low["feat_f0"])) < 0.5          # similar f0 (≈ 215 Hz)
    assert high["cocontraction_ct_ta"] > low["cocontraction_ct_ta"]
    assert high["effort"] > low["effort"]
    assert high["reward"] < low["reward"]
    # also with the loudness goal switched off: the penalties alone decide
    w = {"loudness": 0.0, "loudness_coarse": 0.0}
    low_p = hold(env_id, low_a, targets, task_options={"weights": w})
    high_p = hold(env_id, high_a, targets, task_options={"weights": w})
    assert high_p["reward"] < low_p["reward"]
    assert high_p["pitch"] > 0.9 and low_p["pitch"] > 0.9


def test_hyperfunction_penalties_respond():
    env_id = "Larynx/Hyperfunction-v0"
    targets = {"target_f0": 180.0, "target_spl": 85.0}
    base = hold(env_id, [0.5, 0.5, 0.0, 0.2, 0.3, P_1400], targets)
    loud = hold(env_id, [0.5, 0.5, 0.0, 0.2, 0.3, 1.0], targets)                 # 2.5 kPa
    breathy = hold(env_id, [0.38, 0.38, 0.0, 0.2, 0.3, P_1400], targets)
    pca = hold(env_id, [0.5, 0.5, 0.3, 0.2, 0.3, P_1400], targets)
    assert loud["excess_pressure"] > base["excess_pressure"]                     # 85 dB needs < 1 kPa
    assert loud["collision"] > base["collision"] > 0.0
    assert breathy["incomplete_closure"] > base["incomplete_closure"]
    assert pca["cocontraction_pca_add"] == pytest.approx(0.3) and base["cocontraction_pca_add"] == 0.0
    for r in (base, loud, breathy, pca):
        for k in ("cocontraction_ct_ta", "cocontraction_pca_add", "effort", "excess_pressure", "collision",
                  "incomplete_closure"):
            assert 0.0 <= r[k] <= 1.0


def test_loudness_target_louder_is_closer_to_high_target():
    env_id = "Larynx/LoudnessTarget-v0"
    target = {"target_spl": 95.0}
    out = []
    for p in (800.0, 1400.0, 2000.0):
        out.append(hold(env_id, [0.5, 0.5, 0.0, 0.2, 0.3, p / 2500.0], target,
                        task_options={"initial_lung_pressure": p}))
    spl = [o["feat_spl"] for o in out]
    assert spl[0] < spl[1] < spl[2] <= 96.0
    assert out[0]["loudness_coarse"] < out[1]["loudness_coarse"] < out[2]["loudness_coarse"]
    assert out[0]["reward"] < out[1]["reward"] < out[2]["reward"]
    assert out[2]["loudness"] > 0.5


def test_pitch_loudness_both_goals():
    env_id = "Larynx/PitchLoudness-v0"
    ref = hold(env_id, [0.5, 0.5, 0.0, 0.2, 0.3, P_1400], None)
    targets = {"target_f0": ref["feat_f0"], "target_spl": ref["feat_spl"]}
    on = hold(env_id, [0.5, 0.5, 0.0, 0.2, 0.3, P_1400], targets)
    quiet = hold(env_id, [0.5, 0.5, 0.0, 0.2, 0.3, 0.2], targets, task_options={"initial_lung_pressure": 500.0})
    assert on["pitch"] > 0.9 and on["loudness"] > 0.9
    assert quiet["loudness"] < on["loudness"] and quiet["reward"] < on["reward"]


def test_voicing_gesture_adducted_and_abducted():
    """A closed (adducted) posture scores voicing_match in the voiced segments, an open
    (abducted) one in the voiceless segments (and the abduction term there)."""
    def by_segment(action):
        a = np.asarray(action, dtype=np.float32)
        env = gym.make("Larynx/VoicingGesture-v0", task_options={"initial_activation": list(action)}, warmup=1.0)
        env.reset(seed=0)
        seg = {0: [], 1: []}
        abd = []
        while True:
            _, r, term, trunc, info = env.step(a)
            v = int(info["target_voiced"])
            seg[v].append(info["reward_terms"]["voicing_match"])
            if v == 0:
                abd.append(info["reward_terms"]["abduction"])
            if term or trunc:
                break
        return np.mean(seg[1]), np.mean(seg[0]), np.mean(abd)
    voiced_ad, voiceless_ad, abd_ad = by_segment((0.6, 0.6, 0.0, 0.1, 0.2))
    voiced_ab, voiceless_ab, abd_ab = by_segment((0.0, 0.0, 0.0, 0.1, 0.2))
    assert voiced_ad > 0.9 and voiceless_ad < 0.1
    assert voiceless_ab > 0.9 and voiced_ab < 0.1          # aspiration-noise jitter is not voice
    assert abd_ab > 0.9 and abd_ad < 0.2


def test_voicing_decision_term_is_the_success_flag_and_weighs_nothing_by_default():
    """``voicing_decision`` is 1 exactly where the step succeeds (decision = target); with
    its default weight 0 the reward is the other terms' sum, with a weight it adds."""
    rng = np.random.default_rng(3)
    actions = rng.uniform(0.0, 1.0, (40, 5)).astype(np.float32)
    actions[:, :2] = np.repeat([[0.0], [0.7]], 20, axis=0)          # abducted, then adducted
    runs = {}
    for w in (None, 0.5):
        opts = {} if w is None else {"weights": {"voicing_decision": w}}
        env = gym.make("Larynx/VoicingGesture-v2", task_options=opts)
        env.reset(seed=5)
        rows = []
        for a in actions:
            _, r, term, trunc, info = env.step(a)
            rows.append((r, info["reward_terms"], bool(info["success"])))
        runs[w] = rows
    decisions = [t["voicing_decision"] for _, t, _ in runs[None]]
    assert set(decisions) == {0.0, 1.0}                              # both outcomes occur
    assert decisions == [float(ok) for _, _, ok in runs[None]]
    for (r0, t0, _), (r1, t1, _) in zip(runs[None], runs[0.5]):
        assert t0 == t1                                              # same episode, same terms
        base = 0.8 * t0["voicing_match"] + 0.2 * t0["abduction"] - 0.05 * t0["effort"]
        assert r0 == pytest.approx(base, rel=1e-12, abs=1e-12)
        assert r1 == pytest.approx(base + 0.5 * t0["voicing_decision"], rel=1e-12, abs=1e-12)


def test_posture_task_closer_posture_higher_reward():
    """Holding the activation that defines the posture target scores (near) full reward; a
    different activation scores less."""
    from larynx_env.posture import posture
    a = np.array([0.3, 0.6, 0.1, 0.5, 0.2], dtype=np.float32)
    p = posture(a, duration=1.0)
    targets = {"target_strain": 100 * p.strain, "target_vp_distance": p.vp_distance_pct}
    on = hold("Larynx/Posture-v0", a, targets, warmup=1.0)
    off = hold("Larynx/Posture-v0", [0.1, 0.1, 0.5, 0.1, 0.6], targets, warmup=1.0)
    assert on["strain"] > 0.9 and on["vp_distance"] > 0.9
    assert off["strain"] < on["strain"] and off["vp_distance"] < on["vp_distance"]
    assert off["reward"] < on["reward"]
