"""Behaviour-cloning warm start (``train.pretrain``) and ``LarynxEnv.action_for_command``."""
from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import larynx_env.envs  # noqa: F401
from agents.pretrain import PRETRAIN_KEYS, demonstrations, resolve_pretrain

VG = "Larynx/VoicingGesture-v2"


# ----------------------------------------------------------------------------- action_for_command
def test_action_for_command_absolute_modes():
    env = gym.make("Larynx/PitchTarget-v0").unwrapped
    env.reset(seed=0)
    c = np.array([0.1, 0.5, 0.0, 0.9, 1.0])
    assert np.array_equal(env.action_for_command(c), c.astype(np.float32))
    norm = gym.make("Larynx/PitchTarget-v0", normalize_action=True).unwrapped
    norm.reset(seed=0)
    assert np.allclose(norm.action_for_command(c), 2.0 * c - 1.0)


def test_action_for_command_delta_reaches_or_approaches_the_command():
    env = gym.make(VG, action_mode="delta", max_delta=0.3).unwrapped
    env.reset(seed=0)
    start = env._act.copy()
    c = np.clip(start + np.array([0.2, -0.1, 0.0, 0.8, -0.8]), 0.0, 1.0)
    env.step(env.action_for_command(c))
    got = np.array([env._act[k] for k in range(5)])
    # within max_delta: reached (float32 rounding of the action); beyond it: max_delta towards it
    expect = np.where(np.abs(c - start) <= 0.3, c, start + 0.3 * np.sign(c - start))
    assert np.allclose(got, expect, atol=1e-6)
    # a command equal to the state is a zero action
    assert np.allclose(env.action_for_command(got), 0.0, atol=1e-6)


def test_action_for_command_delta_lung_pressure():
    env = gym.make("Larynx/PitchLoudness-v0", action_mode="delta", max_delta=0.5).unwrapped
    env.reset(seed=0)
    span = env.cfg.ps_max - env.cfg.ps_min
    target_frac = (env._ps - env.cfg.ps_min) / span + 0.1
    c = np.concatenate([env._act, [target_frac]])
    env.step(env.action_for_command(c))
    assert env._ps == pytest.approx(env.cfg.ps_min + target_frac * span, rel=1e-6)


@pytest.mark.parametrize("bad", [[0.1] * 4, [0.1, 0.2, 0.3, 0.4, 1.5], [np.nan] * 5, "x"])
def test_action_for_command_rejects_bad_commands(bad):
    env = gym.make(VG, action_mode="delta").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="command"):
        env.action_for_command(bad)


# ----------------------------------------------------------------------------- config
def test_resolve_pretrain_defaults_and_errors():
    assert resolve_pretrain(None, "ppo") is None
    spec = resolve_pretrain({"agent": "schedule"}, "ppo")
    assert spec == {**PRETRAIN_KEYS, "agent": "schedule"}
    for bad, match in [({"agent": "schedule", "epoch": 3}, "unknown key"), ({"episodes": 3}, "agent"),
                       ({"agent": "schedule", "episodes": 0}, "episodes"),
                       ({"agent": "schedule", "noise": 3.0}, "noise"),
                       ({"agent": "schedule", "learning_rate": -1}, "learning_rate"), ("schedule", "mapping")]:
        with pytest.raises(ValueError, match=match):
            resolve_pretrain(bad, "ppo")
    with pytest.raises(ValueError, match="ppo"):
        resolve_pretrain({"agent": "schedule"}, "sac")


def test_resolve_config_checks_pretrain():
    from agents.training import resolve_config
    with pytest.raises(ValueError, match="train.pretrain"):
        resolve_config({"env_id": VG, "train": {"pretrain": {"agent": "schedule", "bogus": 1}}})


# ----------------------------------------------------------------------------- demonstrations, cloning
def _cfg(max_delta=1.0):
    from agents.training import resolve_config
    return resolve_config({"env_id": VG, "env": {"action_mode": "delta", "max_delta": max_delta},
                           "train": {"n_envs": 2, "total_timesteps": 256,
                                     "hyperparams": {"n_steps": 128, "batch_size": 64, "gamma": 0.98}}})


def test_demonstrations_replay_the_reference_in_delta_actions():
    """With max_delta 1 the schedule's delta actions reproduce its absolute-mode episode."""
    import agents
    cfg = _cfg(1.0)
    d = demonstrations(cfg, "schedule", episodes=2, seed=5)
    assert d["obs"].shape[0] == d["actions"].shape[0] == d["rewards"].shape[0] == 240
    assert d["episode_start"].sum() == 2 and d["episode_start"][0] and d["episode_start"][120]
    assert np.all(np.abs(d["actions"]) <= 1.0)
    ab = gym.make(VG)
    ref = agents.make_agent("schedule", ab)
    rew = []
    for i in range(2):
        obs, _ = ab.reset(seed=5 + i)
        ref.reset()
        done = False
        while not done:
            obs, r, te, tr, _ = ab.step(ref.act(obs))
            rew.append(r)
            done = te or tr
    assert np.allclose(d["rewards"], rew, rtol=0, atol=1e-6)
    assert d["mean_return"] == pytest.approx(np.sum(rew) / 2, abs=1e-4)


def test_clone_fits_the_policy_and_the_normalisation(tmp_path):
    pytest.importorskip("stable_baselines3")
    from agents.training import train
    cfg = _cfg(1.0)
    cfg["train"]["pretrain"] = resolve_pretrain({"agent": "schedule", "episodes": 4, "epochs": 40,
                                                 "noise": 0.3}, "ppo")
    cfg["train"].update(eval_freq=256, eval_episodes=1, checkpoint_freq=0)
    run = train(cfg, tmp_path / "run", progress="off", log=lambda m: None)
    pre = run["pretrain"]
    assert pre["steps"] == 480 and pre["agent"] == "schedule"
    assert pre["last_epoch"]["action_mse"] < 0.5 * pre["first_epoch"]["action_mse"]
    assert pre["last_epoch"]["value_mse"] < pre["first_epoch"]["value_mse"]
    assert json.loads((tmp_path / "run" / "run.json").read_text())["pretrain"]["steps"] == 480
