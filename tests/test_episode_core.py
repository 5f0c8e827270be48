"""The episode core's compiled loops against the NumPy formulas they replace, bit for bit.

* :meth:`Episodes.observation`: the columns of [values, targets], NaN/inf -> 0, then
  ``np.minimum(np.maximum(v, low), high)`` cast to float32, signed zeros included (a tie
  of -0.0 and +0.0 gives the bound, as NumPy's ufuncs do).
* :func:`larynx_env.envs.tasks.base.error_values`: each kind of signed error, clipped,
  with NaN and inf, for contiguous and strided (column) inputs.
* A reset reports no reward terms: its reward and terms are 0.
* A task written with Python terms and success scores through them (:meth:`Task.evaluate`).
"""
from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from conftest import make_quiet
from larynx_env.envs import features as F
from larynx_env.envs import LarynxEnv
from larynx_env.envs.episode import Episodes
from larynx_env.envs.features import Feature
from larynx_env.envs.tasks import RewardTerm, Task, make_task
from larynx_env.envs.tasks.base import ERROR_FEATURES, ErrorFeature, error_values
from larynx_env.envs.rewards import semitones


def _nasty(rng, shape):
    """Random values with NaN, ±inf, ±0.0 and the bounds' values mixed in."""
    v = rng.normal(0.0, 3.0, shape)
    pick = rng.integers(0, 8, shape)
    v[pick == 0] = np.nan
    v[pick == 1] = np.inf
    v[pick == 2] = -np.inf
    v[pick == 3] = 0.0
    v[pick == 4] = -0.0
    return v


@pytest.mark.parametrize("n", [1, 3, 8])
@pytest.mark.parametrize("permute", [False, True])
def test_observation_is_numpys_formula(n, permute):
    rng = np.random.default_rng(n + 10 * permute)
    nv, nt = 7, 3
    names = tuple(f"v{j}" for j in range(nv))
    tnames = tuple(f"t{j}" for j in range(nt))
    order = list(names + tnames)
    if permute:
        order = [order[j] for j in rng.permutation(len(order))][:-2]      # a subset, reordered
    lows = rng.choice([0.0, -0.0, -1.0, -2.5], len(order))
    highs = rng.choice([0.0, -0.0, 1.0, 2.5], len(order))
    highs = np.maximum(highs, lows)
    feats = tuple(F.Feature(k, "", float(lo), float(hi), "") for k, lo, hi in zip(order, lows, highs))
    ep = Episodes(n, None, 5, names, feats, tnames)
    for trial in range(20):
        ep.values[:] = _nasty(rng, (n, nv))
        targets = _nasty(rng, (n, nt))
        got = ep.observation(targets)
        vt = np.concatenate((ep.values, targets), axis=1)[:, [(names + tnames).index(k) for k in order]]
        vt = np.where(np.isfinite(vt), vt, 0.0)
        want = np.minimum(np.maximum(vt, ep.low), ep.high).astype(np.float32)
        assert got.dtype == np.float32 and got.shape == want.shape
        assert got.tobytes() == want.tobytes()          # the same bits, signs of zeros included
        out = np.full_like(want, 7.0)
        assert ep.observation(targets, out=out) is out and out.tobytes() == want.tobytes()


def _numpy_error(e: ErrorFeature, measured, target):
    """The signed error by NumPy operations (the formula the compiled loop follows)."""
    lo, hi = e.feature.low, e.feature.high
    with np.errstate(invalid="ignore"):              # inf - inf: NaN, mapped to lo below
        v = _numpy_signed(e, measured, target, lo)
    v = np.where(np.isfinite(v), v, lo)
    return np.minimum(np.maximum(v, lo), hi)


def _numpy_signed(e: ErrorFeature, measured, target, lo):
    if e.kind == "semitones":
        v = semitones(measured, target)
    elif e.kind == "db":
        v = np.where(measured > 0.0, measured - target, lo)
    else:
        v = measured - target
    return v


@pytest.mark.parametrize("name", sorted(ERROR_FEATURES))
def test_error_values_are_numpys_formula(name):
    e = ERROR_FEATURES[name]
    rng = np.random.default_rng(len(name))
    scale = {"semitones": 150.0, "db": 80.0, "difference": 50.0}[e.kind]
    m = _nasty(rng, (400, 2)) * scale + rng.choice([0.0, scale], (400, 2))
    t = np.abs(rng.normal(scale, scale / 3, (400, 2)))
    t[:5, 0] = [0.0, -1.0, np.nan, np.inf, 1e-300]
    for measured, target in ((m[:, 0].copy(), t[:, 0].copy()), (m[:, 1], t[:, 1])):   # contiguous, strided
        got = error_values(e, measured, target)
        want = _numpy_error(e, np.asarray(measured), np.asarray(target))
        assert got.tobytes() == want.tobytes()
        out = np.empty(measured.shape[0])
        assert error_values(e, measured, target, out=out) is out and out.tobytes() == want.tobytes()


@pytest.mark.parametrize("name, knee", [("Hyperfunction-v1", {}), ("Posture-v1", {}),
                                        ("Posture-v1", {"strain_error": 0.1, "vp_distance_error": 0.4})])
def test_append_errors_is_error_values(name, knee):
    """The episode core's one-loop form (Task.append_errors: the targets, then every error
    entry, the knee's compression included) equals the targets and Task.error_values."""
    task = make_task(name, error_knee=knee)
    rng = np.random.default_rng(7)
    n = 300
    names = ("f0", "spl", "strain", "vp_distance", "voicing")
    values = _nasty(rng, (n, len(names))) * 60.0 + rng.choice([0.0, 120.0], (n, len(names)))
    index = {k: j for j, k in enumerate(names)}
    tnames = tuple(f.name for f in task.target_features)
    targets = np.abs(rng.normal(100.0, 40.0, (n, len(tnames))))
    got = task.append_errors(values, index, targets, tnames)
    want = task.error_values({k: values[:, j] for k, j in index.items()},
                             {k: targets[:, j] for j, k in enumerate(tnames)})
    assert got.shape == (n, len(tnames) + len(want)) and list(want) == [e.name for e in task.error_features()]
    assert got[:, :len(tnames)].tobytes() == targets.tobytes()
    for j, k in enumerate(want, len(tnames)):
        assert got[:, j].tobytes() == want[k].tobytes(), k


def test_reset_reports_no_reward_terms(monkeypatch):
    env = make_quiet("Larynx/Hyperfunction-v1").unwrapped
    calls = []
    orig = type(env.task).evaluate
    monkeypatch.setattr(type(env.task), "evaluate", lambda self, *a: calls.append(1) or orig(self, *a))
    _, info = env.reset(seed=0)
    assert calls == [1] and set(info["reward_terms"].values()) == {0.0}    # scored once (success), reported 0
    _, r, *_, info = env.step(env.action_space.sample())
    assert calls == [1, 1] and r == sum(env.task.weights[k] * v for k, v in info["reward_terms"].items())


class _AboveTask(Task):
    """A task written with the mapping API only (terms and success in Python)."""

    name = "Above"
    target_features = (Feature("target_f0", "Hz", 0.0, 1000.0, "target f0"),)

    @classmethod
    def reward_terms(cls):
        return (RewardTerm("above", 2.0, "f0 above its target"), RewardTerm("effort", -0.5, "activation"))

    def draw_targets(self, rng, context):
        return {"target_f0": 120.0}

    def terms(self, readout, targets, action, lung_pressure):
        return {"above": (readout["f0"] > targets["target_f0"]).astype(float), "effort": action[:, 3].copy()}

    def success(self, readout, targets):
        return readout["f0"] > 2.0 * targets["target_f0"]


def test_a_task_of_python_terms_scores_through_them():
    """Task.evaluate (what the envs call) of a task with Python terms: its terms, their
    weighted sum and its success, in the step's reward and info."""
    env = LarynxEnv(task=_AboveTask(), max_episode_steps=5, noise=False)
    env.reset(seed=0)
    for a in (np.full(5, 0.2), np.array([0.5, 0.5, 0.0, 0.6, 0.1])):
        _, r, _, _, info = env.step(a.astype(np.float32))
        above = float(info["f0"] > 120.0)
        assert info["reward_terms"] == {"above": above, "effort": info["a_CT"]}
        assert r == 2.0 * above + -0.5 * info["a_CT"]
        assert info["success"] == (info["f0"] > 240.0)


def test_readout_follows_its_array_in_pickles_and_copies():
    """The readout's columns are views of the core's values, in a pickled or copied core too."""
    ep = Episodes(2, None, 5, ("a", "b"), (), ())
    for clone in (ep, pickle.loads(pickle.dumps(ep)), copy.deepcopy(ep), copy.copy(ep.readout())):
        values = clone.values
        r = clone.readout() if isinstance(clone, Episodes) else clone
        values[:] = [[1.0, 2.0], [3.0, 4.0]]
        assert r["b"].tolist() == [2.0, 4.0] and np.shares_memory(r["a"], values)
