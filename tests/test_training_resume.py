"""Training resume: continues to the configured total, keeps the evaluation history, and
refuses (or falls back from) checkpoints it cannot use, with messages naming the file."""
from __future__ import annotations

import shutil

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from agents.training import ResumeError, resolve_config, train  # noqa: E402

pytestmark = pytest.mark.train

BASE = {"env_id": "Larynx/PitchTarget-v0", "env": {"episode_length": 0.1}, "task": {},
        "train": {"algo": "ppo", "n_envs": 2, "vec": "native", "total_timesteps": 1024, "eval_freq": 512,
                  "eval_episodes": 1, "checkpoint_freq": 512, "policy_kwargs": {"net_arch": [16]},
                  "hyperparams": {"n_steps": 256, "batch_size": 128, "n_epochs": 1}}}


def _cfg(**train):
    return resolve_config(BASE, **train)


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("train") / "run"
    summary = train(_cfg(), out, progress="off", log=lambda m: None)
    assert summary["timesteps"] == 1024
    return out


def _copy(run, dest):
    shutil.copytree(run, dest)
    return dest


def _evals(run):
    with np.load(run / "eval" / "evaluations.npz") as z:
        return list(z["timesteps"]), z["results"].shape


def test_resume_continues_to_the_total_and_keeps_the_evaluations(first_run, tmp_path):
    run = _copy(first_run, tmp_path / "run")
    assert _evals(run)[0] == [512, 1024]
    msgs = []
    summary = train(_cfg(total_timesteps=2048), run, resume=run / "checkpoints" / "model_1024_steps.zip",
                    progress="off", log=msgs.append)
    assert summary["timesteps"] == 2048 and summary["trained_timesteps"] == 1024
    ts, shape = _evals(run)
    assert ts == [512, 1024, 1536, 2048] and shape == (4, 1)
    assert any("kept 2 earlier evaluation(s)" in m for m in msgs)
    # resuming into a new directory carries the history of the checkpoint's run along
    other = tmp_path / "other"
    train(_cfg(total_timesteps=1536), other, resume=run / "checkpoints" / "model_1024_steps.zip",
          progress="off", log=msgs.append)
    assert _evals(other)[0] == [512, 1024, 1536]
    # already at the total: nothing trained, nothing lost
    s = train(_cfg(total_timesteps=1024), tmp_path / "same", resume=run / "checkpoints" / "model_1024_steps.zip",
              progress="off", log=msgs.append)
    assert s["timesteps"] == 1024 and s["trained_timesteps"] == 0


def test_truncated_checkpoint_falls_back_to_the_newest_intact_one(first_run, tmp_path):
    run = _copy(first_run, tmp_path / "run")
    ck = run / "checkpoints" / "model_1024_steps.zip"
    data = ck.read_bytes()
    ck.write_bytes(data[: len(data) // 2])
    msgs = []
    s = train(_cfg(total_timesteps=1536), run, resume=ck, progress="off", log=msgs.append)
    text = "\n".join(msgs)
    assert "model_1024_steps.zip is truncated or unreadable" in text
    assert "falling back to the newest intact checkpoint" in text and "model_512_steps.zip" in text
    assert s["resumed_from"].endswith("model_512_steps.zip") and s["timesteps"] == 1536
    # nothing intact at all: a clear refusal
    for f in (run / "checkpoints").glob("model_*_steps.zip"):
        f.write_bytes(b"PK\x03\x04 truncated")
    (run / "model.zip").write_bytes(b"")
    with pytest.raises(ResumeError, match="no intact checkpoint"):
        train(_cfg(total_timesteps=2048), run, resume=run, progress="off", log=msgs.append)


def test_refuses_checkpoint_without_statistics_or_of_another_env(first_run, tmp_path):
    run = _copy(first_run, tmp_path / "run")
    ck = run / "checkpoints" / "model_512_steps.zip"
    (run / "checkpoints" / "model_vecnormalize_512_steps.pkl").unlink()
    with pytest.raises(ResumeError, match=r"model_512_steps.zip has no normalisation statistics.*"
                                          r"model_vecnormalize_512_steps.pkl"):
        train(_cfg(total_timesteps=2048), tmp_path / "a", resume=ck, progress="off")
    assert not (tmp_path / "a").exists()             # refused before writing anything
    ck = run / "checkpoints" / "model_1024_steps.zip"
    other = dict(BASE, env_id="Larynx/LoudnessTarget-v0")
    with pytest.raises(ResumeError, match="trained on Larynx/PitchTarget-v0.*LoudnessTarget"):
        train(resolve_config(other), tmp_path / "b", resume=ck, progress="off")
    (run / "config.yaml").unlink()                   # without the run's config: the shapes decide
    other = dict(BASE, env_id="Larynx/PitchContour-v0")
    with pytest.raises(ResumeError, match=r"observation shape \(22,\).*\(23,\)"):
        train(resolve_config(other), tmp_path / "c", resume=ck, progress="off")
    with pytest.raises(ResumeError, match="no such checkpoint"):
        train(_cfg(), tmp_path / "d", resume=tmp_path / "missing.zip", progress="off")


def test_linear_schedules_in_the_hyperparams():
    """``"lin_<x>"`` learning rates and clip ranges become SB3 schedules falling from x to 0;
    a malformed one is refused by ``resolve_config``, naming the key."""
    from agents.training import resolve_config, sb3_hyperparams
    hp = sb3_hyperparams({"learning_rate": "lin_0.0005", "clip_range": "lin_0.2", "gamma": 0.98})
    assert hp["gamma"] == 0.98
    assert hp["learning_rate"](1.0) == pytest.approx(5e-4) and hp["learning_rate"](0.25) == pytest.approx(1.25e-4)
    assert hp["clip_range"](0.5) == pytest.approx(0.1) and hp["clip_range"](0.0) == 0.0
    assert sb3_hyperparams({"learning_rate": 3e-4}) == {"learning_rate": 3e-4}
    for bad in ("lin_", "lin_-1", "cos_0.001", "lin_nan"):
        with pytest.raises(ValueError, match="train.hyperparams.learning_rate"):
            resolve_config({"env_id": "Larynx/PitchTarget-v0", "train": {"hyperparams": {"learning_rate": bad}}})
