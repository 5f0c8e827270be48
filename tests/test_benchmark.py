"""The benchmark suite: references, the quick benchmark end to end, pretrained agents, docs/benchmarks.md.

* The non-learned references of Posture-v0 (inverse) and VoicingGesture-v0 (schedule) reach
  their goals; every task has its references among evaluate.py's default baselines.
* ``scripts/benchmark.py`` at a tiny budget (2 tasks, 1 seed, a few held-out episodes) runs
  end to end, writes the documented benchmarks.json and the docs page, resumes (a finished
  run is kept, an unfinished one continues from its checkpoint), and its trained model
  exported in the pretrained format acts as the SB3 policy does.
* Every shipped pretrained agent loads without torch and without pickle, and runs an
  episode; ``evaluate.py --agent pretrained`` writes the ``"pretrained"`` key.
* ``docs/benchmarks.md`` is current: rendering ``docs/benchmarks.json`` gives its generated block.
"""
from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import larynx_env.envs  # noqa: F401
from agents import available_pretrained, load_pretrained, make_agent
from agents import benchmark as B
from agents.cli import benchmark as script
from agents.evaluation import evaluate, run_episode
from larynx_env.registration import LATEST_IDS

ROOT = Path(__file__).resolve().parents[1]


def _run(script, *args, timeout=600):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["MPLBACKEND"] = "Agg"
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / script), *map(str, args)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"{script} failed\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    return proc


# ----------------------------------------------------------------------------- references
def test_posture_inverse_reaches_the_targets():
    env = gym.make("Larynx/Posture-v0")
    summary, per = evaluate(env, make_agent("inverse", env, table_size=256), episodes=4, seed=1000)
    assert summary["success_rate"] == 1.0
    assert summary["strain_error_pct"] < 1.0 and summary["vp_distance_error_pct"] < 5.0


def test_voicing_schedule_follows_the_schedule():
    env = gym.make("Larynx/VoicingGesture-v0")
    summary, _ = evaluate(env, make_agent("schedule", env), episodes=3, seed=1000)
    assert summary["voicing_error"] < 0.15          # voicing matches the target on > 85 % of the steps
    const, _ = evaluate(env, make_agent("constant:I", env), episodes=3, seed=1000)
    assert summary["return"] > const["return"] + 10


@pytest.mark.parametrize("eid,expect", [
    ("Larynx/Posture-v0", {"random", "constant:I", "inverse"}),
    ("Larynx/PitchContour-v0", {"random", "constant:I", "feedback"}),
    ("Larynx/VoicingGesture-v0", {"random", "constant:I", "schedule"}),
    ("Larynx/ParalysisCompensation-v0", {"random", "compensation"}),
])
def test_every_task_has_its_reference(eid, expect):
    env = gym.make(eid)
    assert set(B.reference_agents(env)) == expect
    with pytest.raises(ValueError, match="env"):
        make_agent("inverse" if "Posture" not in eid else "schedule", env)


def test_compensation_reference_phonates_with_closure():
    """The paresis reference drives both sides with one command and beats random on the held-out kind of episode."""
    env = gym.make("Larynx/ParalysisCompensation-v0")
    agent = make_agent("compensation", env)
    obs, _ = env.reset(seed=1000)
    agent.reset()
    a = agent.act(obs)
    assert a.shape == (11,) and np.array_equal(a[:5], a[5:10])
    summary, _ = evaluate(env, agent, episodes=3, seed=1000)
    rand, _ = evaluate(env, make_agent("random", env, seed=0), episodes=3, seed=1000)
    assert summary["success_rate"] >= 1 / 3 and rand["success_rate"] == 0.0
    assert summary["f0_error_st"] < 3.0 and summary["return"] > rand["return"] + 10
    with pytest.raises(ValueError, match="unilateral paralysis"):
        make_agent("compensation", gym.make("Larynx/PitchLoudness-v0"))


def test_plan_and_config_errors():
    runs = B.plan(["PitchTarget", "posture"], ["ppo"], seeds=2, budget_scale=0.5)
    assert [(r["task"], r["seed"]) for r in runs] == [("PitchTarget", 0), ("Posture", 0), ("PitchTarget", 1),
                                                      ("Posture", 1)]
    assert runs[0]["steps"] == 150_000
    for task in B.task_names():          # PPO for every task
        assert "ppo" in B.available_algos(task), task
    with pytest.raises(ValueError, match="task"):
        B.plan(["Nope"])
    with pytest.raises(ValueError, match="algos"):
        B.plan(["Posture"], ["dqn"])
    with pytest.raises(ValueError, match="budget_scale"):
        B.plan(["Posture"], budget_scale=0)


# ----------------------------------------------------------------------------- quick benchmark
@pytest.mark.train
def test_quick_benchmark_end_to_end(tmp_path):
    pytest.importorskip("stable_baselines3")
    out, docs = tmp_path / "bench", tmp_path / "docs" / "benchmarks.md"
    args = ("--tasks", "Posture,PitchTarget", "--algos", "ppo", "--seeds", 1, "--budget-scale", 0.01,
            "--episodes", 3, "--curve-episodes", 1, "--out", out, "--docs", docs, "--progress", "log", "--jobs", 2)
    proc = _run("benchmark.py", *args)
    assert "benchmark: 2 run(s) (0 finished before, 2 to run)" in proc.stdout and "; 2 job(s)" in proc.stdout
    assert "[Posture-v1 ppo seed 0] start:" in proc.stdout          # the progress mechanism's start line
    bench = json.loads((out / "benchmarks.json").read_text())
    assert bench["meta"]["heldout_episodes"] == 3 and bench["meta"]["seeds"] == [0]
    assert set(bench["tasks"]) == {"Larynx/Posture-v1", "Larynx/PitchTarget-v0"}
    pt = bench["tasks"]["Larynx/PitchTarget-v0"]
    assert set(pt["agents"]) == {"ppo", "random", "constant:I", "feedback"}
    for agent, metrics in pt["agents"].items():
        for key in ("return", "success_rate", "f0_error_st", "penalty_sum", "term_pitch", "effort",
                    "cocontraction_ct_ta"):
            assert set(metrics[key]) == {"mean", "sd", "n"}, (agent, key)
    assert pt["agents"]["feedback"]["success_rate"]["mean"] > 0.5
    assert "strain_error_pct" in bench["tasks"]["Larynx/Posture-v1"]["agents"]["inverse"]
    curve = pt["curves"]["ppo"]
    assert len(curve["timesteps"]) >= 1 and len(curve["return_mean"]) == len(curve["timesteps"])
    run = B.run_dir(out, "PitchTarget", "ppo", 0)
    result = json.loads((run / "result.json").read_text())
    assert result["heldout_seed"] == B.HELDOUT_SEED and result["heldout"]["episodes"] == 3
    # the docs page and its learning curves
    text = docs.read_text()
    assert "## Larynx/PitchTarget-v0" in text and "| feedback |" in text
    assert B.render_markdown(json.loads(docs.with_suffix(".json").read_text())) in text
    png = docs.with_suffix("") / "PitchTarget-v0.png"
    assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size < 200_000
    # resume: finished runs are kept; a run without result.json continues from its checkpoint
    (run / "result.json").unlink()
    proc = _run("benchmark.py", *args)
    assert "(1 finished before, 1 to run)" in proc.stdout and "resumed from" in proc.stdout
    # the resumed run (in this process) ends where the first one (in a worker process) had:
    # results do not depend on --jobs
    assert json.loads((run / "result.json").read_text())["heldout"]["return"] == pytest.approx(
        result["heldout"]["return"])
    # the run in the pretrained format acts as the SB3 policy does (NumPy, no pickle)
    from agents import load_policy
    from agents.pretrained import export_pretrained
    d = export_pretrained(run, tmp_path / "PitchTarget-v0")
    meta = json.loads((d / "pretrained.json").read_text())
    assert meta["env_id"] == "Larynx/PitchTarget-v0" and "torch" in meta["versions"] and meta["config"]["train"]
    env = gym.make("Larynx/PitchTarget-v0")
    a, b = load_pretrained(d, env=env), load_policy(run, env)
    obs, _ = env.reset(seed=5)
    for _ in range(10):
        x = a.act(obs)
        np.testing.assert_allclose(x, b.act(obs), atol=1e-5)
        obs, *_ = env.step(x)


@pytest.mark.train
@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="ray not installed")
def test_benchmark_on_ray(tmp_path):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "bench"
    proc = _run("benchmark.py", "--tasks", "PitchTarget", "--seeds", 1, "--budget-scale", 0.005, "--episodes", 2,
                "--curve-episodes", 1, "--out", out, "--no-docs", "--ray", "--progress", "log")
    assert "ray: local instance" in proc.stdout and "[benchmark (ray)] start: 0/1 runs" in proc.stdout
    assert (B.run_dir(out, "PitchTarget", "ppo", 0) / "result.json").is_file()
    assert "ppo" in json.loads((out / "benchmarks.json").read_text())["tasks"]["Larynx/PitchTarget-v0"]["agents"]


# ----------------------------------------------------------------------------- pretrained agents
@pytest.mark.parametrize("task_id", available_pretrained() or [pytest.param(None, marks=pytest.mark.skip(
    reason="no pretrained agent shipped"))])
def test_pretrained_agent_loads_and_runs(task_id):
    d = B.ROOT / "agents" / "pretrained" / task_id
    assert sum(f.stat().st_size for f in d.iterdir()) < 1_000_000
    for f in d.glob("*.npz"):
        with np.load(f, allow_pickle=False) as z:       # plain arrays only
            assert all(z[k].dtype != object for k in z.files)
    meta = json.loads((d / "pretrained.json").read_text())
    for key in ("env_id", "algo", "network", "config", "versions", "evaluation"):
        assert key in meta, key
    agent = load_pretrained(f"Larynx/{task_id}")
    env = agent.env
    ep = run_episode(env, agent, seed=B.HELDOUT_SEED)
    assert len(ep.actions) == env.unwrapped.max_steps
    assert all(env.action_space.contains(np.asarray(x, np.float32)) for x in ep.actions)
    if env.unwrapped.cfg.action_mode == "delta":
        # trained with delta actions: it acts the same in the default (absolute-mode) env
        plain = gym.make(f"Larynx/{task_id}")
        ep2 = run_episode(plain, load_pretrained(f"Larynx/{task_id}", env=plain), seed=B.HELDOUT_SEED)
        assert sum(ep2.rewards) == pytest.approx(sum(ep.rewards), rel=1e-4)


def test_load_pretrained_unknown_names_the_available():
    with pytest.raises(ValueError, match="available"):
        load_pretrained("Larynx/Nope-v0")


@pytest.mark.skipif(not available_pretrained(), reason="no pretrained agent shipped")
def test_evaluate_and_rollout_run_the_pretrained_agent(tmp_path):
    eid = f"Larynx/{available_pretrained()[0]}"
    js = tmp_path / "e.json"
    _run("evaluate.py", "--agent", "pretrained", "--env", eid, "--episodes", 1, "--no-baselines", "--json", js,
         "--out", tmp_path / "e", "--no-plot", "--no-progress")
    assert set(json.loads(js.read_text())) == {"pretrained"}
    _run("rollout.py", "--agent", "pretrained", "--env", eid, "--out", tmp_path / "r", "--steps", 5)
    assert (tmp_path / "r" / "rollout_steps.csv").is_file()


# ----------------------------------------------------------------------------- docs
def _bench(tasks: dict, budget_scale=1.0, seeds=(0, 1, 2)):
    meta = {"heldout_episodes": 50, "heldout_seed": B.HELDOUT_SEED, "curve_seed": B.CURVE_SEED,
            "budget_scale": budget_scale, "seeds": list(seeds), "versions": {"larynx-env": "x"}}
    entries = {}
    for eid, (train_s, run_s) in tasks.items():
        runs = [{"seed": k, "timesteps": 10, "train_seconds": train_s / len(seeds), "success_rate": 1.0,
                 "return": 1.0} for k in seeds]
        e = {"agents": {"ppo": {"return": {"mean": 1.0, "sd": 0.0, "n": 3}}}, "runs": {"ppo": runs},
             "curves": {"ppo": {"timesteps": [5, 10], "return_mean": [0.5, 1.0], "return_sd": [0.1, 0.1],
                                "success_mean": [0.5, 1.0], "success_sd": [0.1, 0.1], "n_seeds": 3}},
             "missing": []}
        if run_s is not None:
            e.update(train_seconds=train_s, run_seconds=run_s)
        entries[eid] = e
    meta["train_seconds_total"] = sum(t for t, _ in tasks.values())
    meta["run_seconds_total"] = sum(r or t for t, r in tasks.values())
    return {"meta": meta, "tasks": entries}


def test_a_benchmark_of_some_tasks_replaces_their_tables_and_keeps_the_others(tmp_path):
    old = _bench({"Larynx/Posture-v0": (100.0, None), "Larynx/PitchTarget-v0": (200.0, None),
                  "Larynx/LoudnessTarget-v0": (300.0, None)})
    new = _bench({"Larynx/LoudnessTarget-v1": (50.0, 60.0), "Larynx/Posture-v0": (10.0, 12.0)}, seeds=(0,))
    m = B.merge_benchmarks(old, new)
    # the re-run tasks replace their entries (LoudnessTarget's v0 table goes), in registration order
    assert list(m["tasks"]) == ["Larynx/Posture-v0", "Larynx/PitchTarget-v0", "Larynx/LoudnessTarget-v1"]
    assert m["tasks"]["Larynx/Posture-v0"] is new["tasks"]["Larynx/Posture-v0"]
    assert m["tasks"]["Larynx/PitchTarget-v0"] is old["tasks"]["Larynx/PitchTarget-v0"]
    assert m["meta"]["train_seconds_total"] == pytest.approx(200.0 + 50.0 + 10.0)
    assert m["meta"]["run_seconds_total"] is None          # the kept entry has no evaluation time
    assert m["meta"]["kept"] == {"tasks": ["Larynx/PitchTarget-v0"], "versions": {"larynx-env": "x"}}
    assert m["meta"]["seeds"] == [0, 1, 2]
    assert "Tables kept from an earlier benchmark (not re-run with the others): Larynx/PitchTarget-v0." in \
        B.render_markdown(m)
    assert B.merge_benchmarks(None, new) is new and B.merge_benchmarks(old, old)["tasks"] == old["tasks"]
    with pytest.raises(ValueError, match="budget_scale.*--docs"):
        B.merge_benchmarks(old, _bench({"Larynx/Posture-v0": (1.0, 1.0)}, budget_scale=0.01))
    # on the page: the JSON is merged, the PNG of the replaced version is removed
    docs = tmp_path / "benchmarks.md"
    B.write_docs(old, docs)
    assert (tmp_path / "benchmarks" / "LoudnessTarget-v0.png").is_file()
    written = B.write_docs(new, docs)
    assert json.loads(docs.with_suffix(".json").read_text())["tasks"].keys() == written["tasks"].keys() \
        == m["tasks"].keys()
    assert B.render_markdown(written) in docs.read_text()
    assert sorted(f.name for f in (tmp_path / "benchmarks").iterdir()) == [
        "LoudnessTarget-v1.png", "PitchTarget-v0.png", "Posture-v0.png"]
    B.write_docs(new, docs, merge=False)
    assert list(json.loads(docs.with_suffix(".json").read_text())["tasks"]) == list(new["tasks"])


def test_benchmarks_doc_is_current():
    """docs/benchmarks.md is what scripts/benchmark.py renders from docs/benchmarks.json."""
    doc, src = ROOT / "docs" / "benchmarks.md", ROOT / "docs" / "benchmarks.json"
    bench = json.loads(src.read_text(encoding="utf-8"))
    assert B.render_markdown(bench) in doc.read_text(encoding="utf-8"), \
        "regenerate: python scripts/benchmark.py --report (or rerun the benchmark)"
    assert set(bench["tasks"]) == set(LATEST_IDS), "every task has a table, of its latest version"
    for eid, entry in bench["tasks"].items():
        if entry.get("curves"):
            png = doc.with_suffix("") / B.curve_png_name(eid)
            assert png.is_file() and png.stat().st_size < 300_000, png


def test_best_run_is_by_success_then_task_error_then_return(tmp_path):
    """The pretrained export's choice: success rate first, then the task's errors (each
    relative to its mean over the runs, so that st and dB weigh alike), then return."""
    from agents import benchmark as B

    def put(task, seed, success, ret, **errors):
        d = B.run_dir(tmp_path, task, "ppo", seed)
        d.mkdir(parents=True)
        (d / "result.json").write_text(json.dumps({"task": task, "algo": "ppo", "seed": seed,
                                                   "heldout": {"success_rate": success, "return": ret, **errors}}))
        return {"task": task, "algo": "ppo", "seed": seed}

    runs = [put("PitchLoudness", 0, 1.0, 40.0, f0_error_st=0.20, spl_error_db=0.30),
            put("PitchLoudness", 1, 1.0, 39.0, f0_error_st=0.10, spl_error_db=0.25),   # best errors, lower return
            put("PitchLoudness", 2, 0.9, 45.0, f0_error_st=0.05, spl_error_db=0.10),   # lower success
            put("PitchTarget", 0, 1.0, 30.0, f0_error_st=0.3),
            put("PitchTarget", 1, 1.0, 31.0, f0_error_st=0.3),                        # tie on error: return
            put("Posture", 0, 0.9, 46.0, strain_error_pct=0.1, vp_distance_error_pct=None),
            put("Posture", 1, 0.9, 47.0, strain_error_pct=0.2, vp_distance_error_pct=None)]
    runs.append({"task": "PitchContour", "algo": "ppo", "seed": 0})                   # not finished: skipped
    best = B.best_runs(tmp_path, runs)
    assert {t: r["seed"] for t, r in best.items()} == {"PitchLoudness": 1, "PitchTarget": 1, "Posture": 0}


def test_jobs_must_be_positive(capsys):
    with pytest.raises(SystemExit):
        script.main(["--jobs", "0", "--dry-run"])
    assert "--jobs: must be >= 1" in capsys.readouterr().err
    assert B.default_jobs() >= 1


def test_evaluation_config_keeps_the_observation_options_only():
    """Reward shaping of a recipe is dropped; error_knee (observation only) is kept, so the agent sees its inputs."""
    cfg = {"env_id": "Larynx/Posture-v1", "env": {"action_mode": "delta", "max_delta": 0.1},
           "task": {"strain_tol": 0.0, "sigmoid": "reciprocal", "error_knee": {"strain_error": 0.1}}}
    ec = B.evaluation_config(cfg)
    assert ec == {"env": {"action_mode": "delta", "max_delta": 0.1}, "task": {"error_knee": {"strain_error": 0.1}}}
    assert B.evaluation_config({"env": {}, "task": {"strain_tol": 0.5}}) == {"env": {}}
    env = B.make_task_env("Posture", ec)
    t = env.unwrapped.task
    assert t.config.strain_tol == 1.0 and t.config.sigmoid == "gaussian"          # the registered task's reward
    j = env.unwrapped.observation_names.index("strain_error")
    assert env.observation_space.high[j] == pytest.approx(0.1 * np.log1p(100.0 / 0.1))
