"""Pretrained-agent manifests and the env contract (issue 31 item 6, issue 32 item 11).

* :mod:`larynx_env.contracts`: the contract of an env is plain JSON data, its hash is stable,
  the golden rollout is reproducible and sees a change of the rewards where nothing else
  changes, and the differences are named entry by entry.
* Every shipped pretrained agent has a ``manifest.json`` with the documented entries, whose
  contract (golden rollout included) a fresh env reproduces.
* ``load_pretrained`` refuses a mismatched env, naming what differs: another version of
  the task (a VoicingGesture-v1 agent in v2), another task with the same spaces
  (PitchLoudness in Hyperfunction-v0), an option left at its default in training, other
  reward weights; a changed dynamics/reward when the package version differs from the
  manifest's; a hand-edited manifest or changed weights files.
* A garbage or pickled ``normalization.npz`` gives a clear error (not numpy's advice to
  pass ``allow_pickle``).
"""
from __future__ import annotations

import json
import shutil

import gymnasium as gym
import numpy as np
import pytest

import larynx_env.envs  # noqa: F401
from agents import available_pretrained, load_pretrained
from agents import manifest as M
from agents.pretrained import PRETRAINED_DIR, make_pretrained_env
from larynx_env.contracts import (contract_differences, contract_hash, digest, env_contract, golden_rollout, rollout,
                                   space_spec)
from larynx_env.envs import LarynxEnv

SHIPPED = available_pretrained()


def _copy(tmp_path, name, manifest=True):
    d = tmp_path / name
    shutil.copytree(PRETRAINED_DIR / name, d)
    if not manifest:
        (d / "manifest.json").unlink()
    return d


# ----------------------------------------------------------------------------- the contract
def test_space_spec_is_json_data_with_infinite_bounds_as_strings():
    s = space_spec(gym.spaces.Box(low=np.array([-np.inf, 0.0]), high=np.array([1.0, np.inf]), dtype=np.float32))
    assert s == {"type": "Box", "shape": [2], "dtype": "float32", "low": ["-inf", 0.0], "high": [1.0, "inf"]}
    json.dumps(s, allow_nan=False)
    assert space_spec(gym.spaces.Discrete(3))["n"] == 3


def test_contract_hash_is_stable_and_differences_are_named():
    a = env_contract(gym.make("Larynx/PitchTarget-v0"))
    b = env_contract(gym.make("Larynx/PitchTarget-v0"))
    assert contract_hash(a) == contract_hash(b) and contract_differences(a, b) == []
    c = env_contract(gym.make("Larynx/PitchTarget-v0", control_period=0.02, task_options={"weights": {"effort": -0.1}}))
    diffs = contract_differences(a, c)
    assert contract_hash(c) != contract_hash(a)
    assert any(d.startswith("env_options:") and "control_period 0.02 (expected 0.01)" in d for d in diffs)
    assert any(d.startswith("reward_weights:") and "effort -0.1" in d for d in diffs)
    assert contract_differences(a, c, ignore=("control_period", "reward_weights")) == []


def test_golden_rollout_is_reproducible_and_sees_a_reward_change(monkeypatch):
    r1 = golden_rollout(gym.make("Larynx/LoudnessTarget-v1"), seed=7, steps=4)
    r2 = golden_rollout(gym.make("Larynx/LoudnessTarget-v1"), seed=7, steps=4)
    assert r1 == r2 and len(r1["rewards"]) == 4
    assert golden_rollout(gym.make("Larynx/LoudnessTarget-v1"), seed=8, steps=4) != r1
    from larynx_env.envs.tasks.base import CompiledTask
    evaluate = CompiledTask.evaluate

    def shifted(self, *args):                  # the scores with every reward 1e-3 higher
        scores = evaluate(self, *args)
        scores[-2] += 1e-3
        return scores

    monkeypatch.setattr(CompiledTask, "evaluate", shifted)
    r3 = golden_rollout(gym.make("Larynx/LoudnessTarget-v1"), seed=7, steps=4)
    assert r3["observations_sha256"] == r1["observations_sha256"] and r3["rewards_sha256"] != r1["rewards_sha256"]
    (line,) = contract_differences({"rollout": r1}, {"rollout": r3})
    assert "gives other rewards" in line and "largest reward difference 0.001" in line


class _ThreeStepEnv(gym.Env):
    """Ends every episode after 3 steps; observes the reset seed, then the step count plus the action."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.n = 0
        return np.array([seed, 0.0], np.float32), {}

    def step(self, a):
        self.n += 1
        return np.array([self.n, a[0]], np.float32), float(2.0 * a[0]), self.n == 3, False, {}


def test_golden_rollout_resets_with_the_next_seed_and_hashes_like_the_replay():
    """Episodes ending inside the rollout are reset with seed + 1, seed + 2, ... (the
    reset observation after the last step included); the hashes are :func:`digest` of the
    concatenated float32 arrays, the same rollout the golden data of the ids replay."""
    env = _ThreeStepEnv()
    g = golden_rollout(env, seed=5, steps=7)
    a = np.random.default_rng(5).uniform(-1.0, 1.0, size=(7, 1)).astype(np.float32)
    obs = [[5, 0], [1, a[0, 0]], [2, a[1, 0]], [3, a[2, 0]], [6, 0], [1, a[3, 0]], [2, a[4, 0]], [3, a[5, 0]],
           [7, 0], [1, a[6, 0]]]
    assert g["observations_sha256"] == digest(np.array(obs, np.float32))
    assert g["rewards"] == [float(np.float32(2.0 * x)) for x in a[:, 0]]
    g6 = golden_rollout(env, seed=5, steps=6)                    # the 6th step ends an episode: reset with 7
    assert g6["observations_sha256"] == digest(np.array(obs[:9], np.float32))
    r = rollout(env, a[None, :6], [5])                            # one episode: stops at its end
    assert r["lengths"].tolist() == [3] and r["terminated"].tolist() == [False, False, True]
    assert digest(r["obs"]) == digest(np.array(obs[:4], np.float32))


# ----------------------------------------------------------------------------- shipped manifests
@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_agent_has_a_manifest_that_a_fresh_env_reproduces(name):
    d = PRETRAINED_DIR / name
    m = M.read_manifest(d)
    assert m is not None, f"{name}: no manifest.json (run scripts/pretrained_manifests.py)"
    meta = json.loads((d / "pretrained.json").read_text())
    assert m["env_id"] == meta["env_id"] == f"Larynx/{name}" == m["contract"]["env_id"]
    assert m["package"]["version"] == M.package_version()
    assert m["commit"] and len(m["commit"]) == 40
    assert m["training"]["config"] == meta["config"] and m["training"]["algo"] == meta["algo"]
    assert 0.0 <= m["heldout"]["success_rate"] <= 1.0 and m["heldout"]["heldout_episodes"] == 50
    assert any(k in m["heldout"] for k in ("f0_error_st", "spl_error_db", "strain_error_pct", "voicing_error"))
    assert set(m["files"]) == {"policy.npz", "normalization.npz"}
    assert m["contract"]["reward_weights"] and m["contract"]["rollout"]["steps"] >= 1
    M.check_files(m, d)
    env = make_pretrained_env(d)
    M.check_env(m, env, rollout=True)          # raises on any difference, golden rollout included


def test_benchmarked_agents_carry_the_benchmark_results():
    bench = json.loads(M.BENCHMARKS_JSON.read_text())
    m = M.read_manifest(PRETRAINED_DIR / "Posture-v1")
    ppo = bench["tasks"]["Larynx/Posture-v1"]["agents"]["ppo"]
    assert m["benchmark"]["strain_error_pct"] == ppo["strain_error_pct"] and m["benchmark"]["seeds"] == [0, 1, 2]
    assert M.read_manifest(PRETRAINED_DIR / "Posture-v0")["benchmark"] is None     # not on the page


# ----------------------------------------------------------------------------- mismatched envs
def test_an_agent_of_another_version_is_refused():
    env = gym.make("Larynx/VoicingGesture-v2", action_mode="delta", max_delta=0.5)
    with pytest.raises(ValueError, match=r"env_id: 'Larynx/VoicingGesture-v2' \(expected 'Larynx/VoicingGesture-v1'\)"
                                         r".*max_time_to_switch"):
        load_pretrained("Larynx/VoicingGesture-v1", env=env)


def test_an_agent_of_another_task_with_the_same_spaces_is_refused():
    a, b = make_pretrained_env("PitchLoudness-v0"), gym.make("Larynx/Hyperfunction-v0", action_mode="delta")
    assert a.observation_space == b.observation_space and a.action_space == b.action_space
    with pytest.raises(ValueError, match="env_id: .*Hyperfunction-v0.*reward_weights"):
        load_pretrained("Larynx/PitchLoudness-v0", env=b)


def test_an_option_left_at_its_default_in_training_is_compared():
    name = "PitchTarget-v0"
    assert "control_period" not in (json.loads((PRETRAINED_DIR / name / "pretrained.json").read_text())
                                    ["config"].get("env") or {})
    with pytest.raises(ValueError, match=r"env_options: control_period 0.02 \(expected 0.01\)"):
        load_pretrained(name, env=gym.make("Larynx/PitchTarget-v0", control_period=0.02))
    with pytest.raises(ValueError, match="noise False"):
        load_pretrained(name, env=gym.make("Larynx/PitchTarget-v0", noise=False))
    # options that only add info or move the truncation are not part of the contract
    load_pretrained(name, env=gym.make("Larynx/PitchTarget-v0", max_episode_steps=80))


def test_other_reward_weights_are_refused_unless_accepted():
    env = gym.make("Larynx/PitchTarget-v0", task_options={"weights": {"effort": -0.2}})
    with pytest.raises(ValueError, match=r"reward_weights: effort -0.2"):
        load_pretrained("PitchTarget-v0", env=env)
    agent = load_pretrained("PitchTarget-v0", env=env, ignore=("reward_weights",))
    obs, _ = env.reset(seed=1)
    assert env.action_space.contains(agent.act(obs))


def test_a_delta_agent_still_acts_in_an_absolute_env_but_not_a_normalised_one():
    load_pretrained("Posture-v1", env=gym.make("Larynx/Posture-v1"))
    with pytest.raises(ValueError, match="normalize_action True"):
        load_pretrained("Posture-v1", env=gym.make("Larynx/Posture-v1", normalize_action=True))


def test_a_bare_env_is_compared_on_everything_but_the_id():
    load_pretrained("VoicingGesture-v2", env=LarynxEnv(task="VoicingGesture-v2", action_mode="delta", max_delta=0.5))
    with pytest.raises(ValueError, match="task_options: .*final_no_switch False"):
        load_pretrained("VoicingGesture-v2", env=LarynxEnv(task="VoicingGesture", action_mode="delta", max_delta=0.5))


def test_changed_rewards_are_found_when_the_package_version_differs(monkeypatch):
    from larynx_env.envs.tasks.base import CompiledTask
    evaluate = CompiledTask.evaluate

    def scaled(self, *args):                   # the scores with every reward 1 % higher
        scores = evaluate(self, *args)
        scores[-2] *= 1.01
        return scores

    monkeypatch.setattr(CompiledTask, "evaluate", scaled)
    load_pretrained("LoudnessTarget-v1")         # same version: no replay (cheap load)
    with pytest.raises(ValueError, match="rollout: the golden rollout .* gives other rewards"):
        load_pretrained("LoudnessTarget-v1", verify_rollout=True)
    monkeypatch.setattr(M, "package_version", lambda: "999.0")
    with pytest.raises(ValueError, match=r"larynx_env 0\.1\.0\).* rollout: .*no longer behaves"):
        load_pretrained("LoudnessTarget-v1")
    monkeypatch.setattr(CompiledTask, "evaluate", evaluate)
    load_pretrained("LoudnessTarget-v1")         # the same physics under another version: accepted


def test_an_agent_without_a_manifest_is_still_checked(tmp_path):
    d = _copy(tmp_path, "VoicingGesture-v1", manifest=False)
    load_pretrained(d)
    with pytest.raises(ValueError, match="env_id: 'Larynx/VoicingGesture-v2'"):
        load_pretrained(d, env=gym.make("Larynx/VoicingGesture-v2", action_mode="delta", max_delta=0.5))


def test_a_hand_edited_manifest_or_changed_weights_are_refused(tmp_path):
    d = _copy(tmp_path, "PitchTarget-v0")
    m = json.loads((d / "manifest.json").read_text())
    m["contract"]["reward_weights"]["effort"] = 0.0
    (d / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(ValueError, match="contract_hash does not match"):
        load_pretrained(d)
    (d / "manifest.json").write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_pretrained(d)
    d2 = _copy(tmp_path, "LoudnessTarget-v1")
    with np.load(d2 / "normalization.npz") as z:
        norm = {k: z[k] for k in z.files}
    norm["obs_mean"] = norm["obs_mean"] + 1.0
    np.savez(d2 / "normalization.npz", **norm)
    with pytest.raises(ValueError, match="normalization.npz in .* differ from the manifest's SHA-256"):
        load_pretrained(d2)


# ----------------------------------------------------------------------------- broken normalization.npz
@pytest.mark.parametrize("kind", ["garbage", "pickled", "truncated", "wrong shape"])
def test_a_broken_normalization_file_gives_a_clear_error(tmp_path, kind):
    d = _copy(tmp_path, "PitchTarget-v0", manifest=False)
    f = d / "normalization.npz"
    if kind == "garbage":
        f.write_bytes(b"this is not an npz file at all" * 10)
    elif kind == "pickled":
        np.savez(f, obs_mean=np.array([{"a": 1}], dtype=object))
    elif kind == "truncated":
        f.write_bytes(f.read_bytes()[:200])
    else:
        np.savez(f, obs_mean=np.zeros(3), obs_var=np.ones(3), clip_obs=10.0, epsilon=1e-8)
    with pytest.raises(ValueError) as exc:
        load_pretrained(d)
    msg = str(exc.value)
    assert "normalization" in msg and str(f) in msg and "allow_pickle" not in msg
    if kind == "wrong shape":
        assert "obs_mean must be" in msg
    else:
        assert "is not a valid normalization file" in msg


# ----------------------------------------------------------------------------- the script
def test_the_manifest_script_checks_and_rewrites(tmp_path, capsys):
    from agents.cli import pretrained_manifests as script
    assert script.main(["--check", "PitchTarget-v0"]) == 0
    assert "PitchTarget-v0: ok" in capsys.readouterr().out
    d = _copy(tmp_path, "PitchTarget-v0", manifest=False)
    assert script.main([str(d)]) == 0
    assert M.read_manifest(d)["contract_hash"] == M.read_manifest(PRETRAINED_DIR / "PitchTarget-v0")["contract_hash"]
    with np.load(d / "normalization.npz") as z:                    # a changed file: --check says so, exit 1
        np.savez(d / "normalization.npz", **{k: z[k] * 1.5 for k in z.files})
    assert script.main(["--check", str(d)]) == 1
    assert "MISMATCH" in capsys.readouterr().out


def test_info_only_options_leave_the_contract_alone():
    """Options that add to ``info`` only (``text_info``, ``clinical_info``, the VoicingGesture
    task's ``rff_info``) do not change what an agent relies on; a dynamics option does."""
    from larynx_env.contracts import contract_differences, env_contract
    base = env_contract(gym.make("Larynx/VoicingGesture-v2"))
    for kwargs in ({"text_info": True}, {"clinical_info": True}, {"task_options": {"rff_info": True}}):
        assert contract_differences(base, env_contract(gym.make("Larynx/VoicingGesture-v2", **kwargs))) == []
    assert contract_differences(base, env_contract(gym.make("Larynx/VoicingGesture-v2", noise=False)))
