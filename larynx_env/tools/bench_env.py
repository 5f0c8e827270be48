"""Environment throughput: env-steps per second of the ways to run many larynx envs.

    python scripts/bench_env.py [--env Larynx/PitchTarget-v0] [--num-envs 1,8,64,256]
                                [--seconds 2] [--json F]

Modes (random actions, a new one every step or, with ``--hold-actions``, one per env
drawn once; 10 ms control period, observation features included):

* ``single``    one ``LarynxEnv`` (``gym.make``) stepped in a Python loop (the reference)
* ``sync``      ``gymnasium.vector.SyncVectorEnv`` of ``num_envs`` envs
* ``subproc``   2 worker processes, each stepping its half of the envs (a SyncVectorEnv)
                and sending observations, rewards, flags and infos back through a pipe
* ``native-1t`` ``larynx_env.vector.LarynxVectorEnv``, Numba kernel on 1 thread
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
threads slow another's). Each configuration is measured in ``--rounds`` (3) rounds in which
the single env and every mode run for ``--seconds / rounds`` in turn; a mode's number is its
best run, the single env's its best run over all rounds (a noisy machine slows all modes
alike); per second of wall-clock time, or with ``--cpu-time`` of each mode process's CPU
time (steadier on a loaded machine; all of a process's threads count). Also the single env's reset time after the first (the cached warm-up). Prints a table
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
import os
import sys
from pathlib import Path

from ..envs import ENV_IDS
from ..vector.profile import format_parts, step_parts
from .env_runners import MODES, ModeProcess, measure, threads_ab, threads_study


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="Larynx/PitchTarget-v0")
    p.add_argument("--num-envs", default="1,8,64,256", help="comma-separated numbers of envs")
    p.add_argument("--modes", default=",".join(MODES), help=f"comma-separated subset of {MODES}")
    p.add_argument("--seconds", type=float, default=3.0, help="measuring time per configuration (3 runs)")
    p.add_argument("--json", help="write the numbers as JSON")
    p.add_argument("--cpu-time", action="store_true",
                   help="env-steps per second of CPU time of each mode's process (all its threads) instead of "
                        "wall-clock time: steadier on a loaded machine")
    p.add_argument("--rounds", type=int, default=3, help="interleaved rounds of each configuration (best counts)")
    p.add_argument("--hold-actions", action="store_true",
                   help="each env holds one random action, drawn once, instead of a new one every step")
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
    return p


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
    p = build_parser()
    args = p.parse_args(argv)
    if args.parts:
        return _parts(p, args)
    if args.threads_study:
        return _threads(p, args)
    return _modes(p, args)


def _parts(p, args) -> int:
    """``--parts``: where the native env-step's time goes."""
    n = _one_size(p, args)
    results = [step_parts(args.env, n, threads=t) for t in (1, 2)]
    print(f"{args.env}, {n} envs: wall time per env-step, best of 5 rounds of 200 steps")
    print(format_parts(results))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"env": args.env, "parts": results}, indent=2))
    return 0


def _threads(p, args) -> int:
    """``--threads-study``: 1 / 2 / adaptive threads, with and without competitors."""
    if args.competitors < 1:
        p.error("--competitors: expected an integer >= 1")
    n = _one_size(p, args)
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


def _modes(p, args) -> int:
    """The modes at every ``--num-envs``, interleaved, with the ``--baseline`` modes."""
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
    if args.env not in ENV_IDS:
        p.error(f"--env: unknown {args.env!r}; valid: {', '.join(ENV_IDS)}")

    old_modes = []
    if args.baseline:
        old_modes = [m.strip() for m in args.baseline_modes.split(",")]
        bad = [m for m in old_modes if m not in MODES]
        if bad:
            p.error(f"--baseline-modes: unknown {bad}; valid: {MODES}")
    hold = args.hold_actions
    single_runner = ModeProcess("single", args.env, 1, hold=hold)
    old_single_runner = (ModeProcess("single", args.env, 1, root=args.baseline, hold=hold) if "single" in old_modes
                         else None)
    single = old_single = 0.0
    rows = []
    old_rows = []
    for n in sizes:
        runners = {"single": single_runner}
        if old_single_runner is not None:
            runners["single@old"] = old_single_runner
        for mode in modes:
            if mode != "single":
                runners[mode] = ModeProcess(mode, args.env, n, hold=hold)
        for mode in old_modes:
            if mode != "single":
                runners[f"{mode}@old"] = ModeProcess(mode, args.env, n, root=args.baseline, hold=hold)
        best = measure(runners, args.seconds, repeats=args.rounds, cpu=args.cpu_time)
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

    clock = "CPU" if args.cpu_time else "wall-clock"
    print(f"\n{args.env}: env-steps per {clock} second (random actions, 10 ms steps)")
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
    sys.exit(main())
