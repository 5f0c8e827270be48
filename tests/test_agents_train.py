"""Scripted agents, the feedback controller, and training end to end (save, resume, reload, evaluate)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import larynx_env.envs  # noqa: F401
from agents import ACTIVATION_SETS, make_agent
from agents.evaluation import evaluate, run_episode

ROOT = Path(__file__).resolve().parents[1]


def test_feedback_controller_reaches_target_f0():
    """The closed-loop baseline ends within 1 semitone of the target on PitchTarget-v0."""
    env = gym.make("Larynx/PitchTarget-v0")
    summary, per = evaluate(env, make_agent("feedback", env), episodes=10, seed=1000)
    assert summary["f0_error_st"] < 1.0
    assert all(p["f0_error_st"] < 1.0 for p in per)
    assert summary["success_rate"] >= 0.9


def test_feedback_controller_pitch_and_loudness():
    env = gym.make("Larynx/PitchLoudness-v0")
    summary, _ = evaluate(env, make_agent("feedback", env), episodes=6, seed=2000)
    assert summary["f0_error_st"] < 1.0 and summary["spl_error_db"] < 2.0


def test_baselines_are_ordered():
    env = gym.make("Larynx/PitchTarget-v0")
    res = {name: evaluate(env, make_agent(name, env, **({"seed": 0} if name == "random" else {})),
                          episodes=5, seed=1000)[0]["f0_error_st"] for name in ("random", "constant:I", "feedback")}
    assert res["feedback"] < res["constant:I"] < res["random"]


def test_constant_and_random_agents_act_in_the_space():
    env = gym.make("Larynx/Hyperfunction-v0")
    for name in ("constant:I", "constant:II", "constant:III", "random"):
        agent = make_agent(name, env, **({"seed": 1} if name == "random" else {}))
        ep = run_episode(env, agent, seed=3)
        assert all(env.action_space.contains(np.asarray(a, np.float32)) for a in ep.actions)
    agent = make_agent("constant:II", env)
    assert np.allclose(agent.act(None)[:5], ACTIVATION_SETS["II"])
    with pytest.raises(ValueError, match="agent"):
        make_agent("nope", env)


def _train(*args, timeout=600):
    return subprocess.run([sys.executable, str(ROOT / "scripts" / "train.py"), *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.train
@pytest.mark.parametrize("vec", ["dummy", "native"])
def test_train_save_resume_reload_evaluate(tmp_path, vec):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "run"
    r = _train("--total-timesteps", 1024, "--n-envs", 2, "--vec", vec, "--checkpoint-freq", 512,
               "--eval-episodes", 2, "--out", out)
    assert r.returncode == 0, r.stdout + r.stderr
    for f in ("model.zip", "vecnormalize.pkl", "config.yaml", "run.json", "evaluation.json", "evaluation.csv"):
        assert (out / f).exists(), f
    run = json.loads((out / "run.json").read_text())
    assert run["timesteps"] >= 1024 and "torch" in run["versions"]
    table = json.loads((out / "evaluation.json").read_text())
    assert set(table) == {"trained", "random", "constant:I", "feedback"}
    assert "Evaluation on Larynx/PitchTarget-v0" in r.stdout
    assert r.stdout.startswith("train: PPO on Larynx/PitchTarget-v0, 1024 steps")     # the start line
    assert "[train run (ppo, Larynx/PitchTarget-v0)] start: 0/1024 steps" in r.stdout    # off a terminal: log lines
    assert "[train run (ppo, Larynx/PitchTarget-v0)] done: 1024/1024 steps" in r.stdout
    ckpts = sorted((out / "checkpoints").glob("model_*_steps.zip"))
    assert ckpts and sorted((out / "checkpoints").glob("model_vecnormalize_*_steps.pkl"))
    # resume from the last checkpoint and continue to 2048 steps in all
    out2 = tmp_path / "resumed"
    r = _train("--total-timesteps", 2048, "--n-envs", 2, "--vec", vec, "--resume", ckpts[-1], "--no-eval",
               "--checkpoint-freq", 0, "--out", out2)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "resumed from" in r.stdout
    assert json.loads((out2 / "run.json").read_text())["timesteps"] == 2048
    # reload as an agent and act
    from agents import load_policy
    env = gym.make("Larynx/PitchTarget-v0")
    agent = load_policy(out2, env)
    ep = run_episode(env, agent, seed=0)
    assert len(ep.actions) == 50 and all(env.action_space.contains(np.asarray(a, np.float32)) for a in ep.actions)


def test_train_config_errors(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("env_id: Larynx/PitchTarget-v0\ntrain:\n  algo: ppo\n  learning_rat: 1\n")
    r = _train("--config", bad, "--out", tmp_path / "x")
    assert r.returncode == 2 and "learning_rat" in r.stderr
    r = _train("--resume", tmp_path / "missing.zip", "--out", tmp_path / "y")
    assert r.returncode == 2 and "--resume" in r.stderr


@pytest.mark.train
def test_make_vec_subproc_starts_its_worker_processes():
    """``train.vec: subproc`` with more than one env builds SB3's ``SubprocVecEnv`` (a start
    method by platform), whose workers step the envs."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from agents.vec import make_vec
    venv = make_vec({"env_id": "Larynx/Posture-v0", "env": {}, "task": {}}, 2, 0, "subproc", monitor=False)
    try:
        assert isinstance(venv, SubprocVecEnv) and venv.num_envs == 2
        obs = venv.reset()
        obs, reward, done, info = venv.step(np.zeros((2, *venv.action_space.shape), np.float32))
        assert obs.shape[0] == 2 and reward.shape == (2,) and np.isfinite(reward).all()
    finally:
        venv.close()
