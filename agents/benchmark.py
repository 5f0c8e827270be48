"""The benchmark suite: trained agents on every task next to the non-learned references.

``scripts/benchmark.py`` is a command line over :func:`run_benchmark`::

    from agents.benchmark import run_benchmark
    bench = run_benchmark(tasks=["Posture", "PitchTarget"], seeds=1, budget_scale=0.05, out="runs/bq")

What it does
------------
* **Runs.** For every task and algorithm with a config ``larynx_env/configs/benchmark/<task>_<algo>.yaml``
  (PPO for every task, SAC where it was tried) and every seed ``0 .. seeds-1``, one
  training run (:func:`agents.training.train`) of ``total_timesteps x budget_scale`` env
  steps in ``<out>/runs/<Task>-v<N>/<algo>-seed<k>/``, ``v<N>`` the task's latest version
  (:func:`larynx_env.registration.env_id`, which every config's ``env_id`` must name). A learning-curve callback evaluates the
  current policy every ``eval_freq x budget_scale`` steps on ``curve_episodes`` episodes
  seeded :data:`CURVE_SEED` + i (mean return and success rate at the last step) and writes
  ``curve.json``.
* **Held-out evaluation.** Every evaluation runs the registered task with the config's
  ``env:`` section; a config's ``task:`` section (reward shaping) is part of the training
  recipe only (:func:`evaluation_config`). Every final model runs :data:`HELDOUT_EPISODES` (50) episodes seeded
  :data:`HELDOUT_SEED` + i, i = 0..49: seeds disjoint from each other, from the curve episodes
  and from training (training envs are seeded ``seed + rank`` and ``seed + 10000``; every
  later training episode continues those generators). The non-learned references that
  apply to the task (:func:`reference_agents`) run the same episodes.
* **Resuming.** A run is finished when its ``result.json`` exists; a run killed before that
  continues from its newest checkpoint (or starts again without one), so re-running the same
  command completes a killed benchmark. Reference evaluations are cached in
  ``<out>/references/<Task>-v<N>.json``.
* **Results.** ``<out>/benchmarks.json`` (:func:`aggregate`): per task and agent, the mean
  and SD across seeds of the return, success rate, each task error, each hyperfunction
  measure, each reward term and the weighted penalty sum; ``docs/benchmarks.md`` is rendered
  from it (:func:`render_markdown`) with one learning-curve PNG per task.
* **Distribution.** ``ray=ADDRESS`` (or ``""`` for a local instance) runs the training runs as
  Ray tasks, one CPU each, as ``scripts/sweep.py`` does.
"""
from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import numpy as np

from larynx_env.configs import CONFIG_DIR as SHIPPED_CONFIGS
from larynx_env.envs import TASKS
from larynx_env.envs.config import gym_make_kwargs
from larynx_env.progress import Progress
from larynx_env.registration import env_id as latest_id, task_of
from larynx_env.runlock import RunLock
from larynx_env.workers import worker_pool

from .evaluation import HYPERFUNCTION_KEYS, TASK_ERROR_KEYS, evaluate
from .pretrained import PRETRAINED_DIR, export_pretrained
from .protocol import OBSERVATION_TASK_OPTIONS, evaluation_config  # noqa: F401  (re-exported)
from .registry import BASELINES, REFERENCES, agent_classes, make_agent
from .sb3 import SB3Agent
from .training import existing_run, resolve_config, train, versions

ROOT = Path(__file__).resolve().parents[1]
CONFIG_DIR = SHIPPED_CONFIGS / "benchmark"
DOCS = ROOT / "docs" / "benchmarks.md"
ALGOS = ("ppo", "sac")
#: the lock file of a benchmark directory (:class:`larynx_env.runlock.RunLock`)
LOCK_NAME = ".lock"
#: first seed of the held-out evaluation episodes (seed HELDOUT_SEED + i for episode i)
HELDOUT_SEED = 1_000_000
HELDOUT_EPISODES = 50
#: first seed of the learning-curve evaluation episodes
CURVE_SEED = 2_000_000
CURVE_EPISODES = 10
#: metrics of every agent in benchmarks.json (besides the reward terms ``term_*`` and ``penalty_sum``)
METRICS = ("return", "success_rate", "step_success") + TASK_ERROR_KEYS + HYPERFUNCTION_KEYS


def _log(message: str) -> None:
    print(message, flush=True)


# ----------------------------------------------------------------------------- names and configs
def task_names() -> list[str]:
    """Every registered task name, in registration order."""
    return list(TASKS)


def snake(task: str) -> str:
    """``PitchTarget`` -> ``pitch_target`` (config file names)."""
    return "".join("_" + c.lower() if c.isupper() and i else c.lower() for i, c in enumerate(task))


def parse_task(name: str) -> str:
    """A task name from ``PitchTarget``, ``PitchTarget-v0``, ``Larynx/PitchTarget-v0`` or ``pitch_target``."""
    tasks = task_names()
    key = task_of(name)
    for t in tasks:
        if key in (t, snake(t)) or key.lower() == t.lower():
            return t
    raise ValueError(f"task: unknown {name!r}; valid: {', '.join(tasks)}")


def env_id(task: str) -> str:
    """The id the benchmark trains and evaluates: the task's latest version."""
    return latest_id(task)


def task_id(task: str) -> str:
    """``<Task>-v<N>`` of the benchmarked version (run, reference and pretrained directory names)."""
    return env_id(task).split("/", 1)[1]


def config_path(task: str, algo: str) -> Path:
    return CONFIG_DIR / f"{snake(task)}_{algo}.yaml"


def available_algos(task: str) -> list[str]:
    """Algorithms with a benchmark config for ``task``."""
    return [a for a in ALGOS if config_path(task, a).is_file()]


def run_dir(out, task: str, algo: str, seed: int) -> Path:
    return Path(out) / "runs" / task_id(task) / f"{algo}-seed{seed}"


def scaled_config(task: str, algo: str, seed: int, budget_scale: float) -> dict:
    """The resolved training config of one run: budget (steps, evaluation, checkpoints) scaled, seed set."""
    cfg = resolve_config(config_path(task, algo))
    if cfg.get("env_id") != env_id(task):
        raise ValueError(f"env_id: {config_path(task, algo)} trains {cfg.get('env_id')!r}, but the benchmark "
                         f"trains and evaluates the latest version {env_id(task)!r}")
    tr = cfg["train"]
    tr["seed"] = int(seed)
    tr["total_timesteps"] = max(int(tr["n_envs"]), int(round(tr["total_timesteps"] * budget_scale)))
    tr["eval_freq"] = max(int(tr["n_envs"]), int(round(tr["eval_freq"] * budget_scale)))
    if tr["checkpoint_freq"]:
        tr["checkpoint_freq"] = max(int(tr["n_envs"]), int(round(tr["checkpoint_freq"] * budget_scale)))
    return cfg


def plan(tasks=None, algos=None, seeds: int = 3, budget_scale: float = 1.0) -> list[dict]:
    """The runs of a benchmark: one dict (task, algo, seed, steps) per training run, seed by seed.

    ``algos`` None takes every algorithm with a config; a requested algorithm without a
    config for a task is skipped for that task (it raises when no task has one).
    """
    tasks = [parse_task(t) for t in (tasks or task_names())]
    if seeds < 1:
        raise ValueError(f"seeds: must be >= 1, got {seeds}")
    if not (budget_scale > 0):
        raise ValueError(f"budget_scale: must be > 0, got {budget_scale}")
    if algos is not None:
        bad = [a for a in algos if a not in ALGOS]
        if bad:
            raise ValueError(f"algos: unknown {bad}; valid: {', '.join(ALGOS)}")
    runs = []
    for s in range(seeds):          # seed-major: a partial benchmark covers every task
        for t in tasks:
            for a in available_algos(t):
                if algos is not None and a not in algos:
                    continue
                steps = scaled_config(t, a, s, budget_scale)["train"]["total_timesteps"]
                runs.append({"task": t, "algo": a, "seed": s, "steps": steps})
    if not runs:
        raise ValueError(f"no benchmark config for tasks {tasks} and algos {list(algos or ALGOS)} in {CONFIG_DIR}")
    return runs


# ----------------------------------------------------------------------------- references
def reference_agents(env) -> list[str]:
    """Names of the non-learned agents that apply to ``env``: random, constant:I and the task's references.

    ``feedback`` applies where the task has an f0 or SPL target, ``inverse`` on Posture,
    ``schedule`` on VoicingGesture and ``compensation`` on ParalysisCompensation (see
    :mod:`agents.references`).
    """
    out = []
    for name in BASELINES:
        cls = agent_classes()[name.partition(":")[0]]
        check = getattr(cls, "applicable", None)
        if check is None or check(env) is None:
            out.append(name)
    return out


def make_task_env(task: str, cfg: dict | None = None):
    import gymnasium as gym
    cfg = cfg or {}
    return gym.make(env_id(task), task_options=cfg.get("task") or None,
                    **gym_make_kwargs(env_id(task), cfg.get("env") or {}))


def penalty_sum(summary: dict, weights: dict) -> float:
    """Weighted sum of the penalty terms (negative weights), as a positive number: sum |w| * mean term."""
    return float(sum(-w * summary.get(f"term_{k}", 0.0) for k, w in weights.items() if w < 0))


def _evaluate(env, agent, episodes: int, seed: int) -> dict:
    s, _ = evaluate(env, agent, episodes=episodes, seed=seed)
    s["penalty_sum"] = penalty_sum(s, env.unwrapped.task.weights)
    return s


def evaluate_references(task: str, out, episodes: int = HELDOUT_EPISODES, seed: int = HELDOUT_SEED,
                        log=_log) -> dict:
    """Every applicable non-learned agent on the held-out episodes (cached in ``<out>/references/``)."""
    f = Path(out) / "references" / f"{task_id(task)}.json"
    if f.is_file():
        data = json.loads(f.read_text())
        if data.get("episodes") == episodes and data.get("seed") == seed:
            return data["agents"]
    env = make_task_env(task)
    res = {}
    for name in reference_agents(env):
        t0 = time.perf_counter()
        kw = {"seed": seed} if name == "random" else {}
        res[name] = _evaluate(env, make_agent(name, env, **kw), episodes, seed)
        log(f"[references {task_id(task)}] {name}: return {res[name]['return']:.2f}, success "
            f"{100 * res[name]['success_rate']:.0f} % ({time.perf_counter() - t0:.0f} s)")
    env.close()
    f.parent.mkdir(parents=True, exist_ok=True)
    _write_json(f, {"task": task, "episodes": episodes, "seed": seed, "agents": res})
    return res


# ----------------------------------------------------------------------------- learning curves
def curve_callback(cfg: dict, path: Path, freq: int, episodes: int = CURVE_EPISODES, progress=None,
                   keep_until: int | None = None):
    """SB3 callback: every ``freq`` env steps, the current policy's mean return and success rate.

    Runs ``episodes`` episodes seeded :data:`CURVE_SEED` + i in a separate env with the
    training run's current observation normalisation; appends ``{"timesteps", "return",
    "success_rate"}`` to ``path`` (JSON, rewritten after every point). Points of an earlier,
    resumed part of the run up to ``keep_until`` steps are kept.
    """
    from stable_baselines3.common.callbacks import BaseCallback


    points = []
    if keep_until is not None and path.is_file():
        points = [p for p in json.loads(path.read_text()).get("points", []) if p["timesteps"] <= keep_until]

    class CurveCallback(BaseCallback):
        def __init__(self):
            super().__init__()
            self.env = None
            self.next_at = (points[-1]["timesteps"] if points else 0) + freq

        def _on_training_start(self) -> None:
            self.env = make_task_env(parse_task(cfg["env_id"]), evaluation_config(cfg))

        def _point(self) -> None:
            vn = self.model.get_vec_normalize_env()
            agent = SB3Agent(self.env, self.model, obs_rms=None if vn is None or not vn.norm_obs else vn.obs_rms,
                             clip_obs=getattr(vn, "clip_obs", 10.0), epsilon=getattr(vn, "epsilon", 1e-8))
            s = _evaluate(self.env, agent, episodes, CURVE_SEED)
            points.append({"timesteps": int(self.num_timesteps), "return": s["return"],
                           "success_rate": s["success_rate"]})
            _write_json(path, {"episodes": episodes, "seed": CURVE_SEED, "points": points})
            if progress is not None:
                progress.note(eval=f"return {s['return']:.1f}, success {100 * s['success_rate']:.0f} % "
                                   f"at {self.num_timesteps} steps")

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_at:
                self._point()
                while self.next_at <= self.num_timesteps:
                    self.next_at += freq
            return True

        def _on_training_end(self) -> None:
            if not points or points[-1]["timesteps"] < self.num_timesteps:
                self._point()
            if self.env is not None:
                self.env.close()

    return CurveCallback()


# ----------------------------------------------------------------------------- one run
def run_one(task: str, algo: str, seed: int, out, budget_scale: float = 1.0, episodes: int = HELDOUT_EPISODES,
            curve_episodes: int = CURVE_EPISODES, progress: str = "auto", log=_log) -> dict:
    """Train one run (or continue a killed one), evaluate it on the held-out episodes; return its result.

    The result (also ``result.json`` in the run directory, the marker of a finished run) has
    ``task``, ``algo``, ``seed``, ``timesteps``, ``train_seconds``, ``heldout`` (the summary
    over the held-out episodes) and ``curve`` (the learning-curve points).
    """
    d = run_dir(out, task, algo, seed)
    done = d / "result.json"
    if done.is_file():
        return json.loads(done.read_text())
    cfg = scaled_config(task, algo, seed, budget_scale)
    tr = cfg["train"]
    resume = None
    ckpts = sorted((d / "checkpoints").glob("model_*_steps.zip"), key=lambda f: _checkpoint_steps(f) or 0) \
        if d.is_dir() else []
    if existing_run(d):             # a killed run: continue its newest model (checkpoint or model.zip)
        resume = d
    steps0 = _checkpoint_steps(ckpts[-1]) if ckpts else None
    bar = Progress(tr["total_timesteps"], f"{task_id(task)} {algo} seed {seed}", unit="steps", initial=steps0 or 0,
                   mode=progress)
    curve = curve_callback(cfg, d / "curve.json", tr["eval_freq"], curve_episodes, bar, keep_until=steps0)
    t0 = time.time()
    summary = train(cfg, d, resume=resume, progress=bar, log=log, callbacks=[curve])
    env = make_task_env(task, evaluation_config(cfg))
    heldout = _evaluate(env, SB3Agent.load(d, env=env), episodes, HELDOUT_SEED)
    env.close()
    result = {"task": task, "algo": algo, "seed": seed, "budget_scale": budget_scale,
              "timesteps": summary["timesteps"], "train_seconds": summary["train_seconds"],
              "wall_seconds": round(time.time() - t0, 1), "heldout_episodes": episodes, "heldout_seed": HELDOUT_SEED,
              "heldout": heldout, "curve": json.loads((d / "curve.json").read_text())["points"]}
    _write_json(done, result)
    log(f"[{task_id(task)} {algo} seed {seed}] held-out: return {heldout['return']:.2f}, success "
        f"{100 * heldout['success_rate']:.0f} %")
    return result


def _checkpoint_steps(path: Path) -> int | None:
    try:
        return int(path.stem.split("_")[-2])
    except (IndexError, ValueError):
        return None


def _run_task(spec: dict) -> dict:
    """One run from a plain dict (the unit of work of a Ray task)."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    return run_one(spec["task"], spec["algo"], spec["seed"], spec["out"], spec["budget_scale"], spec["episodes"],
                   spec["curve_episodes"], progress="log" if spec.get("log") else "off", log=_log)


def _worker_pythonpath() -> str:
    """PYTHONPATH of a worker process (Ray's or the local pool's): this checkout first."""
    return os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)


def _run_ray(specs: list[dict], address, on_result, progress):
    try:
        import ray
    except ImportError as exc:
        raise RuntimeError("--ray: Ray is not installed; install the optional extra: pip install 'larynx-env[ray]'") \
            from exc
    runtime_env = {"env_vars": {"PYTHONPATH": _worker_pythonpath()}}
    started = not ray.is_initialized()
    try:
        if started:
            if address:
                ray.init(address=address, runtime_env=runtime_env, log_to_driver=False)
            else:
                ray.init(runtime_env=runtime_env, include_dashboard=False, log_to_driver=False)
        cpus = int(ray.cluster_resources().get("CPU", 1))
        print(f"ray: {'connected to ' + address if address else 'local instance'} with {cpus} CPU(s)", flush=True)
        remote = ray.remote(num_cpus=1)(_run_task)
        pending = [remote.remote(s) for s in specs]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1, timeout=10.0)
            for ref in ready:
                on_result(ray.get(ref))
            if progress is not None:
                progress.note(latest=_latest_points(specs))
    finally:
        if started:
            ray.shutdown()


#: seconds a benchmark worker has, after SIGTERM, to save the checkpoint at the interrupt
WORKER_GRACE = 60.0
#: thread counts of a benchmark worker process (one core per run)
_WORKER_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}


def default_jobs() -> int:
    """The cores this process may use (the default of ``scripts/benchmark.py --jobs``)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:                      # not on Linux
        return max(1, os.cpu_count() or 1)


def _run_pool(specs: list[dict], jobs: int, on_result, progress):
    """The runs in ``jobs`` spawned worker processes, one thread each; results as they finish.

    The workers are bound to this process (:func:`larynx_env.workers.worker_pool`): they end
    with it however it ends. A run that raises, Ctrl-C or SIGTERM stops the benchmark: the
    runs not started are cancelled and the running ones are sent SIGTERM, on which each
    saves a checkpoint at the interrupt (:func:`agents.training.train`); finished runs keep
    their ``result.json``, so the same command continues.
    """
    import concurrent.futures as cf
    import multiprocessing as mp

    saved = {k: os.environ.get(k) for k in (*_WORKER_ENV, "PYTHONPATH")}
    os.environ["PYTHONPATH"] = _worker_pythonpath()
    os.environ.update(_WORKER_ENV)
    try:
        with worker_pool(min(jobs, len(specs)), mp_context=mp.get_context("spawn"), grace=WORKER_GRACE) as ex:
            pending = {ex.submit(_run_task, s) for s in specs}
            while pending:
                done, pending = cf.wait(pending, timeout=10.0, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    on_result(fut.result())
                if progress is not None:
                    progress.note(latest=_latest_points(specs))
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _latest_points(specs: list[dict]) -> str:
    """The newest learning-curve point of every unfinished run (what the Ray workers have written)."""
    parts = []
    for sp in specs:
        d = run_dir(sp["out"], sp["task"], sp["algo"], sp["seed"])
        if (d / "result.json").is_file() or not (d / "curve.json").is_file():
            continue
        try:
            p = json.loads((d / "curve.json").read_text())["points"][-1]
        except (ValueError, KeyError, IndexError, OSError):
            continue
        parts.append(f"{task_id(sp['task'])} {sp['algo']} seed {sp['seed']}: {p['timesteps']}/{sp['steps']} steps, "
                     f"return {p['return']:.1f}, success {100 * p['success_rate']:.0f} %")
    return " | ".join(parts) or "no evaluation yet"


# ----------------------------------------------------------------------------- the benchmark
def run_benchmark(tasks=None, algos=None, seeds: int = 3, budget_scale: float = 1.0, out="runs/benchmark",
                  episodes: int = HELDOUT_EPISODES, curve_episodes: int = CURVE_EPISODES, ray=None,
                  docs=DOCS, progress: str = "auto", log=_log, train: bool = True, export=None,
                  merge_docs: bool = True, jobs: int = 1) -> dict:
    """Run (or finish) a benchmark and write ``<out>/benchmarks.json`` and, unless ``docs`` is None, the docs.

    Parameters
    ----------
    tasks, algos : lists of names, default every task and every algorithm with a config.
    seeds : int, runs per task and algorithm (seeds 0 .. seeds-1).
    budget_scale : float, multiplies every config's env steps (and evaluation/checkpoint intervals).
    out : path, the benchmark directory.
    episodes : int, held-out episodes per agent (default 50).
    curve_episodes : int, episodes per learning-curve point.
    ray : None (local), ``""`` (a local Ray instance) or a Ray address.
    jobs : int, local runs at a time (worker processes, one core each; 1: one run after
        another in this process). Results do not depend on it: every run is single-threaded
        and seeded, and the batched env's kernel is bit-identical on any thread count.
    docs : path of the Markdown page to regenerate (the PNGs go into ``<docs stem>/``), or None.
    progress : {"auto", "bar", "log", "off"}, see :class:`larynx_env.progress.Progress`.
    train : bool, False only reports what is finished (the references are evaluated if not cached).
    export : None, or a directory to write each task's best run to in the pretrained format
        (``agents/pretrained`` ships them).
    merge_docs : bool, lay this benchmark's tasks over the page's current tables (default; the
        other tasks' tables are kept, :func:`merge_benchmarks`) instead of writing the page from
        this benchmark alone.

    Returns the aggregated results (the content of ``benchmarks.json``).

    One benchmark at a time writes ``out``: a second one is refused with
    :class:`larynx_env.runlock.LockError` naming the first (the lock file ``<out>/.lock``),
    and each run directory is locked by its training.
    """
    out = Path(out)
    runs = plan(tasks, algos, seeds, budget_scale)
    out.mkdir(parents=True, exist_ok=True)
    with RunLock(out / LOCK_NAME, f"benchmark directory {out}", log=log):      # raises LockError
        return _run_benchmark(runs, out, budget_scale, episodes, curve_episodes, ray, docs, progress, log, train,
                              export, merge_docs, jobs)


def _run_benchmark(runs, out, budget_scale, episodes, curve_episodes, ray, docs, progress, log, train, export,
                   merge_docs, jobs) -> dict:
    todo = [r for r in runs if not (run_dir(out, r["task"], r["algo"], r["seed"]) / "result.json").is_file()]
    total_steps = sum(r["steps"] for r in runs)
    log(f"benchmark: {len(runs)} run(s) ({len(runs) - len(todo)} finished before, {len(todo)} to run), "
        f"{total_steps} env steps in all, budget scale {budget_scale:g}, {episodes} held-out episodes "
        f"(seeds {HELDOUT_SEED}..{HELDOUT_SEED + episodes - 1}); out {out}"
        + (f"; ray {ray or 'local'}" if ray is not None else f"; {jobs} job(s)" if jobs > 1 else ""))
    t0 = time.time()
    for t in dict.fromkeys(r["task"] for r in runs):
        evaluate_references(t, out, episodes, log=log)

    def write():            # after every run: a killed benchmark leaves its results so far
        bench = aggregate(out, runs, episodes, budget_scale, wall_seconds=time.time() - t0)
        _write_json(out / "benchmarks.json", bench)
        return bench

    write()
    if not train:
        todo = []
    if ray is None and (jobs <= 1 or len(todo) <= 1):
        for r in todo:
            run_one(r["task"], r["algo"], r["seed"], out, budget_scale, episodes, curve_episodes, progress, log)
            write()
    elif todo:
        label = "benchmark (ray)" if ray is not None else f"benchmark ({min(jobs, len(todo))} jobs)"
        with Progress(len(todo), label, unit="runs", mode=progress) as bar:
            # local worker processes each write their own log lines where the bar writes log lines
            specs = [dict(r, out=str(out.resolve()), budget_scale=budget_scale, episodes=episodes,
                          curve_episodes=curve_episodes, log=ray is None and bar.mode == "log") for r in todo]

            def on_result(res):
                bar.update(1)
                bar.note(last=f"{task_id(res['task'])} {res['algo']} seed {res['seed']}: success "
                              f"{100 * res['heldout']['success_rate']:.0f} %")
                write()
            if ray is not None:
                _run_ray(specs, ray, on_result, bar)
            else:
                _run_pool(specs, jobs, on_result, bar)
    bench = write()
    log(f"wrote {out / 'benchmarks.json'}")
    if export is not None:
        export_best(out, runs, export, log=log)
    if docs is not None:
        write_docs(bench, docs, merge=merge_docs)
        log(f"wrote {docs} and its learning curves")
    return bench


# ----------------------------------------------------------------------------- pretrained agents
def best_runs(out, runs: list[dict]) -> dict:
    """Per task, the finished run with the best held-out result: the highest success rate,
    then the lowest task error, then the highest return.

    The task error of a run is the mean over the task's error measures (``TASK_ERROR_KEYS``
    the task reports, e.g. f0 and SPL error) of each measure divided by its mean over the
    task's finished runs, so that measures in different units weigh alike; a task without
    error measures goes by success rate, then return. This is the order in which item 4 of
    the benchmark compares an agent with its reference (success first, then the errors).
    """
    results: dict = {}
    for r in runs:
        f = run_dir(out, r["task"], r["algo"], r["seed"]) / "result.json"
        if f.is_file():
            results.setdefault(r["task"], []).append(json.loads(f.read_text()))
    best = {}
    for task, rs in results.items():
        scale = {k: float(np.mean([res["heldout"][k] for res in rs])) for k in TASK_ERROR_KEYS
                 if all(_finite(res["heldout"].get(k)) for res in rs)}
        keys = [k for k, v in scale.items() if v > 0]

        def rank(res):
            h = res["heldout"]
            err = float(np.mean([h[k] / scale[k] for k in keys])) if keys else 0.0
            return (h["success_rate"], -err, h["return"])
        best[task] = max(rs, key=rank)
    return best


def _finite(x) -> bool:
    return x is not None and isinstance(x, (int, float)) and math.isfinite(x)


def export_best(out, runs: list[dict], dest=None, log=_log) -> list[Path]:
    """Write the best run of every task in the pretrained format to ``dest/<Task>-v<N>/`` (default agents/pretrained)."""
    dest = Path(dest) if dest is not None else PRETRAINED_DIR
    written = []
    for task, res in best_runs(out, runs).items():
        d = export_pretrained(run_dir(out, task, res["algo"], res["seed"]), dest / task_id(task),
                              evaluation={"heldout_episodes": res["heldout_episodes"],
                                          "heldout_seed": res["heldout_seed"], **res["heldout"]},
                              extra={"benchmark": {"algo": res["algo"], "seed": res["seed"],
                                                   "budget_scale": res["budget_scale"]}},
                              benchmarks=Path(out) / "benchmarks.json")
        log(f"pretrained agent of {task_id(task)} ({res['algo']} seed {res['seed']}, held-out success "
            f"{100 * res['heldout']['success_rate']:.0f} %) -> {d}")
        written.append(d)
    return written


# ----------------------------------------------------------------------------- aggregation
def _stats(values) -> dict:
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return {"mean": None, "sd": None, "n": 0}
    return {"mean": float(v.mean()), "sd": float(v.std(ddof=1)) if v.size > 1 else None, "n": int(v.size)}


def _metric_keys(summaries: list[dict]) -> list[str]:
    keys = [k for k in METRICS if any(k in s for s in summaries)]
    keys += sorted({k for s in summaries for k in s if k.startswith("term_")})
    return keys + ["penalty_sum"]


def aggregate(out, runs: list[dict], episodes: int, budget_scale: float, wall_seconds: float | None = None) -> dict:
    """benchmarks.json from the finished runs and reference evaluations in ``out``.

    Layout: ``{"meta": {...}, "tasks": {env_id: {"agents": {agent: {metric: {"mean", "sd", "n"}}},
    "runs": {algo: [per-seed {seed, timesteps, train_seconds, success_rate, return}]},
    "curves": {algo: {"timesteps": [...], "return_mean"/"return_sd"/"success_mean"/"success_sd": [...]}},
    "missing": [...] }}}``. Trained agents are keyed by algorithm (``ppo``, ``sac``); the
    non-learned references by name (their ``n`` is 1: they have no training seed). Each task
    entry also holds ``train_seconds`` and ``run_seconds`` (with the held-out evaluations),
    summed over its runs.
    """
    out = Path(out)
    tasks = {}
    train_s = wall_s = 0.0
    for task in dict.fromkeys(r["task"] for r in runs):
        refs = json.loads((out / "references" / f"{task_id(task)}.json").read_text())["agents"]
        entry = {"agents": {}, "runs": {}, "curves": {}, "missing": []}
        for algo in dict.fromkeys(r["algo"] for r in runs if r["task"] == task):
            results = []
            for r in runs:
                if r["task"] != task or r["algo"] != algo:
                    continue
                f = run_dir(out, task, algo, r["seed"]) / "result.json"
                if f.is_file():
                    results.append(json.loads(f.read_text()))
                else:
                    entry["missing"].append(f"{algo} seed {r['seed']}")
            if not results:
                continue
            t_s = sum(res["train_seconds"] for res in results)
            w_s = sum(res.get("wall_seconds", res["train_seconds"]) for res in results)
            entry["train_seconds"] = round(entry.get("train_seconds", 0.0) + t_s, 1)
            entry["run_seconds"] = round(entry.get("run_seconds", 0.0) + w_s, 1)
            train_s += t_s
            wall_s += w_s
            summaries = [res["heldout"] for res in results]
            entry["agents"][algo] = {k: _stats([s.get(k) for s in summaries]) for k in _metric_keys(summaries)}
            entry["runs"][algo] = [{"seed": res["seed"], "timesteps": res["timesteps"],
                                    "train_seconds": res["train_seconds"],
                                    "success_rate": res["heldout"]["success_rate"],
                                    "return": res["heldout"]["return"]} for res in results]
            entry["curves"][algo] = _mean_curve([res["curve"] for res in results])
        for name, s in refs.items():
            entry["agents"][name] = {k: _stats([s.get(k)]) for k in _metric_keys([s])}
        tasks[env_id(task)] = entry
    meta = {"heldout_episodes": episodes, "heldout_seed": HELDOUT_SEED, "curve_seed": CURVE_SEED,
            "budget_scale": budget_scale, "seeds": sorted({r["seed"] for r in runs}),
            "train_seconds_total": round(train_s, 1), "run_seconds_total": round(wall_s, 1),
            "versions": versions()}
    if wall_seconds is not None:
        meta["wall_seconds_last_invocation"] = round(wall_seconds, 1)
    return {"meta": meta, "tasks": tasks}


#: meta entries that must agree for two benchmarks to share one page
MERGE_KEYS = ("heldout_episodes", "heldout_seed", "curve_seed", "budget_scale")


def merge_benchmarks(old: dict | None, new: dict) -> dict:
    """``new`` (a benchmark of some tasks) laid over ``old`` (e.g. the current docs/benchmarks.json).

    Every task of ``new`` replaces ``old``'s entry of the same task, whatever its version
    (a task re-benchmarked on ``-v1`` drops its ``-v0`` table); the other tasks of ``old`` are
    kept as they are. The tasks are ordered as registered. The totals in ``meta`` are summed
    over the kept entries (``run_seconds_total`` only when every entry has its
    ``run_seconds``); ``meta["kept"]`` lists the tasks taken from ``old`` with the package
    versions they were trained with.

    Raises
    ------
    ValueError
        If the two were evaluated differently (held-out episodes or seeds, curve seed,
        budget scale): their tables would not be comparable on one page.
    """
    if not old or not old.get("tasks"):
        return new
    om, nm = old["meta"], new["meta"]
    for key in MERGE_KEYS:
        if om.get(key) != nm.get(key):
            raise ValueError(f"cannot merge benchmarks with different {key} ({om.get(key)!r} on the page, "
                             f"{nm.get(key)!r} in this run): write this run to another page (--docs PATH)")
    replaced = {task_of(eid) for eid in new["tasks"]}
    kept = {eid: e for eid, e in old["tasks"].items() if task_of(eid) not in replaced}
    if not kept:
        return new
    order = {t: i for i, t in enumerate(task_names())}
    tasks = dict(sorted({**kept, **new["tasks"]}.items(), key=lambda kv: order.get(task_of(kv[0]), len(order))))

    def train_s(e):
        return e.get("train_seconds", sum(r["train_seconds"] for rs in e.get("runs", {}).values() for r in rs))

    meta = dict(nm)
    meta["seeds"] = sorted(set(om.get("seeds", [])) | set(nm.get("seeds", [])))
    meta["train_seconds_total"] = round(sum(train_s(e) for e in tasks.values()), 1)
    runs_s = [e.get("run_seconds") for e in tasks.values()]
    meta["run_seconds_total"] = round(sum(runs_s), 1) if None not in runs_s else None
    meta["kept"] = {"tasks": list(kept), "versions": om.get("kept", {}).get("versions", om.get("versions"))}
    return {"meta": meta, "tasks": tasks}


def _mean_curve(curves: list[list[dict]]) -> dict:
    """Mean and SD across seeds of curves, on the evaluation steps common to all (nearest point)."""
    n = min(len(c) for c in curves)
    ts = [int(np.mean([c[i]["timesteps"] for c in curves])) for i in range(n)]
    ret = np.array([[c[i]["return"] for i in range(n)] for c in curves])
    suc = np.array([[c[i]["success_rate"] for i in range(n)] for c in curves])
    return {"timesteps": ts, "return_mean": ret.mean(0).tolist(), "return_sd": ret.std(0).tolist(),
            "success_mean": suc.mean(0).tolist(), "success_sd": suc.std(0).tolist(), "n_seeds": len(curves)}


def _write_json(path: Path, data) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=_clean) + "\n", encoding="utf-8")
    os.replace(tmp, path)


def _clean(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    return str(v)


# ----------------------------------------------------------------------------- docs
#: columns of the docs table: (metric, header, format, scale)
COLUMNS = (("success_rate", "success", "{:.0f} %", 100.0), ("return", "return", "{:.1f}", 1.0),
           ("f0_error_st", "f0 error (st)", "{:.2f}", 1.0), ("spl_error_db", "SPL error (dB)", "{:.2f}", 1.0),
           ("strain_error_pct", "strain error (%)", "{:.2f}", 1.0),
           ("vp_distance_error_pct", "VP-distance error (%)", "{:.2f}", 1.0),
           ("voicing_error", "voicing error (steps)", "{:.1f} %", 100.0), ("penalty_sum", "penalty sum", "{:.3f}", 1.0))
HYPER_COLUMNS = tuple((f"term_{k}", k, "{:.3f}", 1.0) for k in ("cocontraction_ct_ta", "cocontraction_pca_add",
                                                               "effort", "excess_pressure", "collision",
                                                               "incomplete_closure"))


def _cell(stat: dict | None, fmt: str, scale: float) -> str:
    if not stat or stat.get("mean") is None:
        return "–"
    s = fmt.format(stat["mean"] * scale)
    if stat.get("sd") is not None:
        s += " ± " + fmt.format(stat["sd"] * scale).replace(" %", "")
    return s


def curve_png_name(eid: str) -> str:
    return eid.split("/", 1)[1] + ".png"


BEGIN = "<!-- BEGIN GENERATED by scripts/benchmark.py from docs/benchmarks.json -->"
END = "<!-- END GENERATED -->"


def render_markdown(bench: dict, png_dir: str = "benchmarks") -> str:
    """The generated block of docs/benchmarks.md for ``bench`` (the content of benchmarks.json), markers included."""
    m = bench["meta"]
    lines = [BEGIN, "",
             f"Every agent runs the same {m['heldout_episodes']} held-out episodes (reset seeds "
             f"{m['heldout_seed']}–{m['heldout_seed'] + m['heldout_episodes'] - 1}, disjoint from the training and "
             f"learning-curve seeds). Trained agents: mean ± SD across training seeds "
             f"(seeds {', '.join(map(str, m['seeds']))}; budget scale {m['budget_scale']:g} of the configs in "
             "`larynx_env/configs/benchmark/`); non-learned references are deterministic given the episode seeds "
             "(one value). Success: the task's goal met at the last step; errors over the last 5 steps "
             "(voicing error: fraction of steps whose voicing misses the schedule); penalty sum: the weighted sum "
             "|w|·term of the task's penalty terms (effort, and on Hyperfunction the hyperfunction terms), "
             "episode mean per step.", "",
             f"Time of the runs in this table: {m['train_seconds_total']:.0f} s of training"
             + (f", {m['run_seconds_total']:.0f} s with their evaluations." if m.get("run_seconds_total") is not None
                else "."), ""]
    if m.get("kept"):
        lines[-1:-1] = [f"Tables kept from an earlier benchmark (not re-run with the others): "
                        f"{', '.join(m['kept']['tasks'])}."]
    for eid, entry in bench["tasks"].items():
        lines += [f"## {eid}", ""]
        agents = entry["agents"]
        cols = [c for c in COLUMNS if any((a.get(c[0]) or {}).get("mean") is not None for a in agents.values())]
        if eid.startswith("Larynx/Hyperfunction"):
            cols += list(HYPER_COLUMNS)
        lines.append("| agent | " + " | ".join(c[1] for c in cols) + " |")
        lines.append("|---|" + "---|" * len(cols))
        for name, a in agents.items():
            label = f"{name.upper()} (trained, n = {(a.get('return') or {}).get('n', 0)})" if name in ALGOS else name
            lines.append(f"| {label} | " + " | ".join(_cell(a.get(c[0]), c[2], c[3]) for c in cols) + " |")
        lines.append("")
        for algo, rs in entry.get("runs", {}).items():
            per = "; ".join(f"seed {r['seed']}: {r['timesteps']} steps in {r['train_seconds']:.0f} s, success "
                            f"{100 * r['success_rate']:.0f} %" for r in rs)
            lines.append(f"{algo.upper()} runs: {per}.")
        if entry.get("missing"):
            lines.append(f"Not run yet: {', '.join(entry['missing'])}.")
        if entry.get("curves"):
            lines += ["", f"![learning curves of {eid}]({png_dir}/{curve_png_name(eid)})"]
        lines.append("")
    return "\n".join(lines).rstrip() + "\n\n" + END + "\n"


def update_markdown(text: str, block: str) -> str:
    """``text`` with its generated block replaced by ``block`` (appended under a title if it has none)."""
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        return head + block.rstrip("\n") + rest.split(END, 1)[1]
    return (text.rstrip() + "\n\n" if text.strip() else "# Benchmarks\n\n") + block


def plot_curves(entry: dict, eid: str, path: Path) -> None:
    """Evaluation return and success rate against env steps, mean ± SD across seeds (small PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(7.0, 2.6), constrained_layout=True)
    for i, (algo, c) in enumerate(entry["curves"].items()):
        t = np.array(c["timesteps"]) / 1e3
        for ax, key, scale in ((ax1, "return", 1.0), (ax2, "success", 100.0)):
            mu, sd = np.array(c[f"{key}_mean"]) * scale, np.array(c[f"{key}_sd"]) * scale
            ax.plot(t, mu, color=f"C{i}", lw=1.3, label=f"{algo.upper()} (n = {c['n_seeds']})")
            ax.fill_between(t, mu - sd, mu + sd, color=f"C{i}", alpha=0.2, lw=0)
    refs = [n for n in REFERENCES if n in entry["agents"]]
    for j, name in enumerate(refs):
        a = entry["agents"][name]
        ax1.axhline(a["return"]["mean"], color="k", ls="--" if j == 0 else ":", lw=0.9, label=name)
        ax2.axhline(100 * a["success_rate"]["mean"], color="k", ls="--" if j == 0 else ":", lw=0.9)
    ax1.set_ylabel("evaluation return")
    ax2.set_ylabel("success (%)")
    for ax in (ax1, ax2):
        ax.set_xlabel("env steps (thousands)")
        ax.grid(alpha=0.3)
    ax1.legend(fontsize=7, loc="lower right")
    fig.suptitle(eid, fontsize=9)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(str(path), dpi=80)
    plt.close(fig)


def write_docs(bench: dict, docs=DOCS, merge: bool = True) -> dict:
    """Write the Markdown page, its JSON source next to it and the learning-curve PNGs.

    With ``merge`` (the default) ``bench`` is laid over the page's current JSON
    (:func:`merge_benchmarks`): re-benchmarking some tasks updates their tables and keeps the
    others. A PNG of a task version no longer on the page is removed. Returns what was written.
    """
    docs = Path(docs)
    png_dir = docs.with_suffix("")
    src = docs.with_suffix(".json")
    if merge and src.is_file():
        bench = merge_benchmarks(json.loads(src.read_text(encoding="utf-8")), bench)
    docs.parent.mkdir(parents=True, exist_ok=True)
    _write_json(src, bench)
    pngs = {curve_png_name(eid) for eid, e in bench["tasks"].items() if e.get("curves")}
    for eid, entry in bench["tasks"].items():
        if entry.get("curves"):
            plot_curves(entry, eid, png_dir / curve_png_name(eid))
    for stale in png_dir.glob("*-v*.png") if png_dir.is_dir() else ():
        if stale.name not in pngs:
            stale.unlink()
    old = docs.read_text(encoding="utf-8") if docs.is_file() else ""
    docs.write_text(update_markdown(old, render_markdown(bench, png_dir.name)), encoding="utf-8")
    return bench
