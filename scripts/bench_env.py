#!/usr/bin/env python
"""Environment throughput: env-steps per second of the ways to run many larynx envs.

    python scripts/bench_env.py [--env Larynx/PitchTarget-v0] [--num-envs 1,8,64,256]
                                [--seconds 2] [--json F]

Modes (random actions, 10 ms control period, observation features included):

* ``single``    one ``LarynxEnv`` (``gym.make``) stepped in a Python loop (the reference)
* ``sync``      ``gymnasium.vector.SyncVectorEnv`` of ``num_envs`` envs
* ``subproc``   2 worker processes, each stepping its half of the envs (a SyncVectorEnv)
                and sending observations, rewards, flags and infos back through a pipe
* ``native-1t`` ``larynx_env.vector.LarynxVectorEnv``, numba kernel on 1 thread
* ``native-2t`` the same on 2 threads
* ``native-auto`` the same with the default ``threads=None``: adaptive (1 thread or all,
                whichever steps faster, re-checked every 200 steps; ``larynx_env.vector.threads``)
* ``kernel-1t``, ``kernel-2t``  the batched kernel of ``native-1t``/``-2t`` alone
                (``advance_blocks``: 10 ms of every env from a fixed phonating state, again
                and again), the kernel's share of an env-step

``--threads-study`` measures only the three native modes at ``--num-envs`` (default 64),
first as the machine is, then with ``--competitors`` CPU-bound processes (busy loops)
running beside them, and prints each mode's rate and its ratio to 1 thread; then, in one
process, a 1-thread and an adaptive vector env stepped in alternating blocks (the ratio
of neighbouring blocks is less noisy on a shared machine).

``--parts`` measures only where the native env-step's time goes at ``--num-envs`` (default
64), on 1 and 2 threads: kernel, window features, action preparation and noise draws,
finish (targets, rewards, observations, infos), the rest, and the steps that reset envs
(``larynx_env.vector.profile.step_parts``, wall-clock timers around each part).

Every mode runs in a process of its own (no mode's objects, garbage collections or
threads slow another's). Each configuration is measured in 3 rounds in which the single
env and every mode run for ``--seconds / 3`` in turn; a mode's number is its best run,
the single env's its best run over all rounds (a noisy machine slows all modes alike). Also the single env's reset time after the first (the cached warm-up). Prints a table
with the ratio of each mode to ``single``; ``--json F`` writes
``{"rows": [{"mode", "num_envs", "steps_per_s", "ratio_to_single"}], "reset_ms": ...}``.

``--baseline DIR`` also runs ``--baseline-modes`` (default ``single,native-1t,native-2t``)
from another checkout of the package (e.g. the previous release, ``git worktree add
/tmp/old 66ebc11``) in processes of their own, in the same interleaved rounds, as modes
named ``<mode>@old``, and prints the new/old ratio of each: on a shared machine the
absolute numbers move with the load, the ratios measured side by side are what to compare.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

MODES = ("single", "sync", "subproc", "native-1t", "native-2t", "native-auto", "kernel-1t", "kernel-2t")
NATIVE_THREADS = {"native-1t": 1, "native-2t": 2, "native-auto": None, "kernel-1t": 1, "kernel-2t": 2}


REPEATS = 3


def _rate(step, seconds: float, per_call: int) -> float:
    """env-steps per second of repeated ``step()`` calls over about ``seconds``."""
    n = 0
    t0 = time.perf_counter()
    while True:
        step()
        n += 1
        dt = time.perf_counter() - t0
        if dt >= seconds and n >= 5:
            return n * per_call / dt


class Single:
    """One env (``gym.make``) stepped in a Python loop."""

    def __init__(self, env_id: str, rng):
        import gymnasium as gym
        self.env = gym.make(env_id)
        self.env.reset(seed=0)
        self.rng = rng
        self.per_call = 1

    def step(self):
        _, _, term, trunc, _ = self.env.step(self.rng.uniform(0, 1, self.env.action_space.shape).astype(np.float32))
        if term or trunc:
            self.env.reset()

    def reset_ms(self) -> float:
        t0 = time.perf_counter()
        for k in range(20):
            self.env.reset(seed=k)
        return (time.perf_counter() - t0) / 20 * 1e3

    def close(self):
        self.env.close()


class Sync:
    def __init__(self, env_id: str, n: int, rng):
        import gymnasium as gym
        self.venv = gym.vector.SyncVectorEnv([lambda: gym.make(env_id) for _ in range(n)])
        self.venv.reset(seed=0)
        self.rng, self.per_call = rng, n

    def step(self):
        self.venv.step(self.rng.uniform(0, 1, self.venv.action_space.shape).astype(np.float32))

    def close(self):
        self.venv.close()


def _worker(conn, env_id: str, n: int, seed: int):
    import gymnasium as gym
    import larynx_env.envs  # noqa: F401
    venv = gym.vector.SyncVectorEnv([lambda: gym.make(env_id) for _ in range(n)])
    venv.reset(seed=seed)
    conn.send(venv.single_action_space.shape)
    while True:
        msg = conn.recv()
        if msg is None:
            break
        conn.send(venv.step(msg))
    venv.close()


class Subproc:
    """``workers`` processes, each stepping its share of the envs (a SyncVectorEnv) and
    sending observations, rewards, flags and infos back through a pipe."""

    def __init__(self, env_id: str, n: int, rng, workers: int = 2):
        ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
        self.sizes = [len(a) for a in np.array_split(np.arange(n), min(workers, n))]
        self.pipes, self.procs = [], []
        for k, m in enumerate(self.sizes):
            a, b = ctx.Pipe()
            p = ctx.Process(target=_worker, args=(b, env_id, m, 1000 * k), daemon=True)
            p.start()
            self.pipes.append(a)
            self.procs.append(p)
        self.shape = tuple(self.pipes[0].recv())
        for c in self.pipes[1:]:
            c.recv()
        self.rng, self.per_call = rng, n

    def step(self):
        for c, m in zip(self.pipes, self.sizes):
            c.send(self.rng.uniform(0, 1, (m,) + self.shape).astype(np.float32))
        for c in self.pipes:
            c.recv()

    def close(self):
        for c in self.pipes:
            c.send(None)
        for p in self.procs:
            p.join(timeout=10)


class Native:
    def __init__(self, env_id: str, n: int, threads: int, rng):
        from larynx_env.vector import LarynxVectorEnv, set_threads
        self.threads, self.set_threads = threads, set_threads
        self.venv = LarynxVectorEnv(env_id, n, threads=threads)
        self.venv.reset(seed=0)
        self.rng, self.per_call = rng, n

    def step(self):
        self.venv.step(self.rng.uniform(0, 1, self.venv.action_space.shape).astype(np.float32))

    def activate(self):
        if self.threads is not None:           # (the adaptive mode sets its own each step)
            self.set_threads(self.threads)     # numba's thread count is process-wide

    def close(self):
        self.venv.close()


class NativeKernel(Native):
    """The batched kernel alone (``advance_blocks``) of a :class:`Native` vector env: from a
    snapshot of its state after 30 random steps, one env-step (10 ms) of every env with
    that step's activations, again and again (no features, task logic or Python per env)."""

    def __init__(self, env_id: str, n: int, threads: int, rng):
        super().__init__(env_id, n, threads, rng)
        from larynx_env.vector.kernel import advance_blocks, block_size
        for _ in range(30):
            super().step()
        v = self.venv
        self.snapshot = v._states.copy()
        self.active = np.ones(n, dtype=bool)
        self.advance = advance_blocks
        self.block = block_size(n, threads)
        self.out = v._out.transpose(0, 2, 1)

    def step(self):
        v = self.venv
        v._states[:] = self.snapshot
        self.advance(v._states, v._tissue, v._vf, v._sub, v._sup, v._act, v._pl, v._w, v._use_noise, self.out,
                     v._status, self.active, self.block)


def _make_runner(mode: str, env_id: str, n: int, seed: int):
    import larynx_env.envs  # noqa: F401
    rng = np.random.default_rng(seed)
    if mode == "single":
        return Single(env_id, rng)
    if mode == "sync":
        return Sync(env_id, n, rng)
    if mode == "subproc":
        return Subproc(env_id, n, rng)
    if mode.startswith("kernel"):
        return NativeKernel(env_id, n, NATIVE_THREADS[mode], rng)
    return Native(env_id, n, NATIVE_THREADS[mode], rng)


def _serve(conn, mode: str, env_id: str, n: int, seed: int, root=None):
    """A mode's own process: build its envs, then answer ("run", seconds) with steps/s.
    With ``root`` the package is imported from that checkout."""
    if root is not None:
        sys.path[:] = [str(root)] + [q for q in sys.path if Path(q or ".").resolve() != ROOT]
    runner = _make_runner(mode, env_id, n, seed)
    for _ in range(3):
        runner.step()
    conn.send("ready")
    while True:
        try:
            msg = conn.recv()
        except EOFError:                       # the parent is gone
            break
        if msg[0] == "run":
            if hasattr(runner, "activate"):
                runner.activate()
            conn.send(_rate(runner.step, msg[1], runner.per_call))
        elif msg[0] == "reset_ms":
            conn.send(runner.reset_ms())
        else:
            break
    runner.close()
    conn.send("closed")


class ModeProcess:
    """One mode in a process of its own (so that no mode's objects or threads slow another's)."""

    def __init__(self, mode: str, env_id: str, n: int, seed: int = 0, root=None):
        ctx = mp.get_context("spawn")
        self.conn, child = ctx.Pipe()
        # not a daemon: the subproc mode starts worker processes of its own
        self.proc = ctx.Process(target=_serve, args=(child, mode, env_id, n, seed, root))
        self.proc.start()
        child.close()                          # a failed child then ends recv() with EOFError
        try:
            ok = self.conn.recv() == "ready"
        except EOFError:
            ok = False
        if not ok:
            self.proc.join(timeout=30)
            raise RuntimeError(f"{mode}: its benchmark process failed (traceback above)")

    def run(self, seconds: float) -> float:
        self.conn.send(("run", seconds))
        return self.conn.recv()

    def call(self, what: str):
        self.conn.send((what,))
        return self.conn.recv()

    def close(self):
        self.conn.send(("close",))
        self.conn.recv()
        self.proc.join(timeout=30)


def measure(runners: dict, seconds: float, repeats: int = REPEATS) -> dict:
    """Best env-steps/s of each runner over ``repeats`` rounds in which every runner runs
    for ``seconds / repeats`` in turn (so a slow spell of the machine hits all alike)."""
    best = {k: 0.0 for k in runners}
    for _ in range(repeats):
        for k, r in runners.items():
            best[k] = max(best[k], r.run(seconds / repeats))
    return best


def _busy() -> None:
    """A CPU-bound competitor: spins until killed."""
    x = 0
    while True:
        x = (x * 1103515245 + 12345) & 0x7FFFFFFF


def threads_study(env_id: str, n: int, seconds: float, competitors: int) -> list:
    """Rates of native-1t/-2t/-auto at ``n`` envs, without and with CPU-bound competitors."""
    modes = list(NATIVE_THREADS)
    runners = {m: ModeProcess(m, env_id, n) for m in modes}
    rows = []
    try:
        for load in (0, competitors):
            ctx = mp.get_context("spawn")
            procs = [ctx.Process(target=_busy, daemon=True) for _ in range(load)]
            for p in procs:
                p.start()
            try:
                time.sleep(0.5 if load else 0.0)
                best = measure(runners, seconds)
            finally:
                for p in procs:
                    p.terminate()
                    p.join(timeout=10)
            for m in modes:
                rows.append({"mode": m, "num_envs": n, "competitors": load, "steps_per_s": round(best[m], 1),
                             "ratio_to_1t": round(best[m] / best["native-1t"], 3)})
    finally:
        for r in runners.values():
            r.close()
    return rows


def threads_ab(env_id: str, n: int, seconds: float, competitors: int, blocks: int = 8) -> dict:
    """In one process: a fixed 1-thread vector env and an adaptive one stepped in alternating
    blocks (``seconds / blocks`` each), with ``competitors`` busy processes beside them.

    Returns the median rate of each and the median and range of the per-block ratio
    adaptive / 1 thread (pairs of neighbouring blocks share the machine's state).
    """
    from larynx_env.vector import LarynxVectorEnv, set_threads
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_busy, daemon=True) for _ in range(competitors)]
    for p in procs:
        p.start()
    try:
        fixed = LarynxVectorEnv(env_id, n, threads=1)
        auto = LarynxVectorEnv(env_id, n)
        for v in (fixed, auto):
            v.reset(seed=0)
        a = np.random.default_rng(0).uniform(0, 1, fixed.action_space.shape)
        rates: dict = {"1t": [], "auto": []}
        for _ in range(blocks):
            for name, v in (("1t", fixed), ("auto", auto)):
                if name == "1t":
                    set_threads(1)                       # (the adaptive env sets its own each step)
                rates[name].append(_rate(lambda: v.step(a), seconds / blocks / 2, n))
        ratio = np.array(rates["auto"]) / np.array(rates["1t"])
        return {"competitors": competitors, "steps_per_s_1t": round(float(np.median(rates["1t"])), 1),
                "steps_per_s_auto": round(float(np.median(rates["auto"])), 1),
                "ratio_median": round(float(np.median(ratio)), 3), "ratio_min": round(float(ratio.min()), 3),
                "ratio_max": round(float(ratio.max()), 3), "auto_threads_at_end": auto._tuner.choice}
    finally:
        for p in procs:
            p.terminate()
            p.join(timeout=10)


def _one_size(p, args) -> int:
    """The number of envs of ``--threads-study`` and ``--parts``: the first of ``--num-envs``
    when it is given, else 64."""
    if args.num_envs == p.get_default("num_envs"):
        return 64
    try:
        n = int(args.num_envs.split(",")[0])
    except ValueError:
        p.error(f"--num-envs: expected an integer >= 1, got {args.num_envs!r}")
    if n < 1:
        p.error(f"--num-envs: expected an integer >= 1, got {args.num_envs!r}")
    return n


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="Larynx/PitchTarget-v0")
    p.add_argument("--num-envs", default="1,8,64,256", help="comma-separated numbers of envs")
    p.add_argument("--modes", default=",".join(MODES), help=f"comma-separated subset of {MODES}")
    p.add_argument("--seconds", type=float, default=3.0, help="measuring time per configuration (3 runs)")
    p.add_argument("--json", help="write the numbers as JSON")
    p.add_argument("--baseline", type=Path, default=None,
                   help="another checkout of the package (e.g. the previous release) to run side by side")
    p.add_argument("--baseline-modes", default="single,native-1t,native-2t",
                   help="modes to run from --baseline (default single,native-1t,native-2t)")
    p.add_argument("--threads-study", action="store_true",
                   help="native 1 / 2 / adaptive threads at --num-envs (default 64), with and without competitors")
    p.add_argument("--competitors", type=int, default=1, help="CPU-bound processes of --threads-study's loaded run")
    p.add_argument("--parts", action="store_true",
                   help="only the per-part time of the native env-step at --num-envs (default 64), "
                        "1 and 2 threads (larynx_env.vector.profile)")
    args = p.parse_args(argv)
    if args.parts:
        from larynx_env.vector.profile import format_parts, step_parts
        n = _one_size(p, args)
        results = [step_parts(args.env, n, threads=t) for t in (1, 2)]
        print(f"{args.env}, {n} envs: wall time per env-step, best of 5 rounds of 200 steps")
        print(format_parts(results))
        if args.json:
            Path(args.json).parent.mkdir(parents=True, exist_ok=True)
            Path(args.json).write_text(json.dumps({"env": args.env, "parts": results}, indent=2))
        return 0
    if args.threads_study:
        if args.competitors < 1:
            p.error("--competitors: expected an integer >= 1")
        n = _one_size(p, args)
        import os
        print(f"{args.env}, {n} envs, {os.cpu_count()} cores (load average before: "
              f"{', '.join(f'{x:.1f}' for x in os.getloadavg())})", flush=True)
        rows = threads_study(args.env, n, args.seconds, args.competitors)
        print(f"{'mode':>12} {'competitors':>11} {'steps/s':>9} {'x 1 thread':>10}")
        for r in rows:
            print(f"{r['mode']:>12} {r['competitors']:>11} {r['steps_per_s']:9.0f} {r['ratio_to_1t']:10.2f}")
        ab = [threads_ab(args.env, n, 2 * args.seconds, k) for k in (0, args.competitors)]
        print("\nin one process, alternating blocks (adaptive / 1 thread, per pair of blocks):")
        for r in ab:
            print(f"  {r['competitors']} competitor(s): 1 thread {r['steps_per_s_1t']:.0f}, adaptive "
                  f"{r['steps_per_s_auto']:.0f} env-steps/s; ratio {r['ratio_median']:.2f} "
                  f"({r['ratio_min']:.2f}–{r['ratio_max']:.2f}); adaptive on {r['auto_threads_at_end']} thread(s) at the end")
        if args.json:
            Path(args.json).parent.mkdir(parents=True, exist_ok=True)
            Path(args.json).write_text(json.dumps({"env": args.env, "threads_study": rows, "threads_ab": ab},
                                                  indent=2))
        return 0
    try:
        sizes = [int(x) for x in args.num_envs.split(",")]
    except ValueError:
        p.error(f"--num-envs: expected comma-separated integers, got {args.num_envs!r}")
    if any(s < 1 for s in sizes):
        p.error("--num-envs: every number must be >= 1")
    modes = [m.strip() for m in args.modes.split(",")]
    bad = [m for m in modes if m not in MODES]
    if bad:
        p.error(f"--modes: unknown {bad}; valid: {MODES}")
    import larynx_env.envs  # noqa: F401
    from larynx_env.envs import ENV_IDS
    if args.env not in ENV_IDS:
        p.error(f"--env: unknown {args.env!r}; valid: {', '.join(ENV_IDS)}")

    old_modes = []
    if args.baseline:
        old_modes = [m.strip() for m in args.baseline_modes.split(",")]
        bad = [m for m in old_modes if m not in MODES]
        if bad:
            p.error(f"--baseline-modes: unknown {bad}; valid: {MODES}")
    single_runner = ModeProcess("single", args.env, 1)
    old_single_runner = ModeProcess("single", args.env, 1, root=args.baseline) if "single" in old_modes else None
    single = old_single = 0.0
    rows = []
    old_rows = []
    for n in sizes:
        runners = {"single": single_runner}
        if old_single_runner is not None:
            runners["single@old"] = old_single_runner
        for mode in modes:
            if mode != "single":
                runners[mode] = ModeProcess(mode, args.env, n)
        for mode in old_modes:
            if mode != "single":
                runners[f"{mode}@old"] = ModeProcess(mode, args.env, n, root=args.baseline)
        best = measure(runners, args.seconds)
        for k, r in runners.items():
            if k not in ("single", "single@old"):
                r.close()
        single = max(single, best["single"])
        old_single = max(old_single, best.get("single@old", 0.0))
        for mode in modes:
            if mode != "single":
                rows.append({"mode": mode, "num_envs": n, "steps_per_s": round(best[mode], 1)})
                print(f"{mode:>10} {n:>5} envs: {best[mode]:9.0f} steps/s", flush=True)
        for mode in old_modes:
            if mode != "single":
                old_rows.append({"mode": mode, "num_envs": n, "steps_per_s": round(best[f"{mode}@old"], 1)})
                print(f"{mode + '@old':>14} {n:>5} envs: {best[mode + '@old']:9.0f} steps/s", flush=True)
    reset_ms = single_runner.call("reset_ms")
    single_runner.close()
    if old_single_runner is not None:
        old_single_runner.close()
        old_rows = [{"mode": "single", "num_envs": n, "steps_per_s": round(old_single, 1)} for n in sizes] + old_rows
    # the single env ran alongside every size: its best run is the reference
    rows = [{"mode": "single", "num_envs": n, "steps_per_s": round(single, 1)} for n in sizes
            if "single" in modes] + rows
    for r in rows:
        r["ratio_to_single"] = round(r["steps_per_s"] / single, 3)
    rows.sort(key=lambda r: (r["num_envs"], modes.index(r["mode"])))

    print(f"\n{args.env}: env-steps per second (random actions, 10 ms steps)")
    print(f"single-env reset after the first: {reset_ms:.2f} ms")
    head = f"{'num_envs':>8} " + " ".join(f"{m:>17}" for m in modes)
    print(head)
    print("-" * len(head))
    for n in sizes:
        cells = []
        for m in modes:
            r = next(r for r in rows if r["mode"] == m and r["num_envs"] == n)
            cells.append(f"{r['steps_per_s']:8.0f} ({r['ratio_to_single']:5.2f}x)")
        print(f"{n:>8} " + " ".join(f"{c:>17}" for c in cells))
    by = {(r["mode"], r["num_envs"]): r["steps_per_s"] for r in rows}
    if ("native-2t", 64) in by:
        print(f"\nnative-2t at 64 envs: {by[('native-2t', 64)] / single:.2f} x single (goal >= 3)", end="")
        if ("subproc", 64) in by:
            print(f", {by[('native-2t', 64)] / by[('subproc', 64)]:.2f} x subproc (goal >= 1.5)")
        else:
            print()
    comparison = []
    if old_rows:
        print(f"\nside by side with {args.baseline} (same interleaved rounds): env-steps/s, new / old")
        for r in old_rows:
            new = by.get((r["mode"], r["num_envs"]))
            if new is None:
                continue
            ratio = new / r["steps_per_s"] if r["steps_per_s"] > 0 else float("nan")
            comparison.append({"mode": r["mode"], "num_envs": r["num_envs"], "old_steps_per_s": r["steps_per_s"],
                               "new_steps_per_s": new, "ratio": round(ratio, 3)})
            print(f"{r['mode']:>10} {r['num_envs']:>5} envs: old {r['steps_per_s']:9.0f}  new {new:9.0f}  "
                  f"{ratio:5.2f}x")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"env": args.env, "reset_ms": round(reset_ms, 3),
                                               "single_steps_per_s": round(single, 1), "rows": rows,
                                               "baseline": str(args.baseline) if args.baseline else None,
                                               "comparison": comparison}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
