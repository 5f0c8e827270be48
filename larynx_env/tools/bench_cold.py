"""Cold start: seconds from an empty numba cache to the first batched env step.

    python scripts/bench_cold.py [--runs 3] [--baseline DIR] [--json F] [--only vector]
    python scripts/bench_cold.py --dispatchers 25 [--only vector]

(also ``python -m larynx_env.tools.bench_cold``)

Each run is a fresh process with an empty ``NUMBA_CACHE_DIR`` that imports the package,
runs a 0.1 s ``simulate()``, makes a ``Larynx/PitchTarget-v0`` env (reset and one step)
and an 8-env ``LarynxVectorEnv`` (reset and one step); then a second process does the
same on the cache the first one left (the warm start). Prints each phase's wall and CPU
time (CPU time is what to compare on a shared machine), cumulative; on an empty cache the
vector env compiles its batched kernels in a background process
(:mod:`larynx_env.vector.precompile`) and steps env by env meanwhile: "vector step" is
its first step, "batched step" the first step with the batched kernels, after the
background process ended (its CPU time is reported as the children's). ``--only vector`` probes a
process that makes the 8-env vector env and steps it, nothing else first (the issue's
measure: an empty cache to the first batched step). ``--baseline DIR`` runs another
checkout of the package (``git worktree add /tmp/old <rev>``) in alternating processes.

``--dispatchers N`` instead runs one cold probe that records numba's ``numba:compile``
events and prints the N compiled functions that cost the most CPU time (exclusive of the
callees compiled meanwhile) with their number of specialisations and the phase(s) that
compiled them (those the probe's process compiles itself, not the background process's;
the import compiles nothing: the kernels compile on first use).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

#: the directory holding the package (the probes' PYTHONPATH)
ROOT = Path(__file__).resolve().parents[2]

LISTENER = r"""
import collections, time
from numba.core import event
_stack, _excl, _count = [], collections.defaultdict(float), collections.Counter()
_phase, _phases = ["import"], collections.defaultdict(set)   # the phase running (set by mark())
class _Compiles(event.Listener):
    def on_start(self, e):
        _stack.append([time.process_time(), 0.0])
    def on_end(self, e):
        t0, child = _stack.pop()
        dt = time.process_time() - t0
        f = e.data["dispatcher"].py_func
        key = f.__module__ + "." + f.__qualname__
        _excl[key] += dt - child
        _count[key] += 1
        _phases[key].add(_phase[0])
        if _stack:
            _stack[-1][1] += dt
event.register("numba:compile", _Compiles())
"""

PROBE = r"""
import json, resource, time
w0, c0 = time.perf_counter(), time.process_time()
marks = {}
ORDER = ["import"] + (["simulate", "env step"] if ONLY != "vector" else []) + [
    "vector make", "vector reset", "vector step", "batched step"]
NEXT = dict(zip(ORDER, ORDER[1:]))                      # the phase that runs after each mark
def mark(name):
    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    marks[name] = (time.perf_counter() - w0, time.process_time() - c0, ch.ru_utime + ch.ru_stime)
    if "_phase" in globals():
        _phase[0] = NEXT.get(name, "after")
import numpy as np
import larynx_env
mark("import")
if ONLY != "vector":
    larynx_env.simulate([0.2, 0.2, 0.0, 0.3, 0.3], duration=0.1, seed=0)
    mark("simulate")
    import gymnasium as gym
    env = gym.make("Larynx/PitchTarget-v0")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    mark("env step")
from larynx_env.vector import LarynxVectorEnv
venv = LarynxVectorEnv("Larynx/PitchTarget-v0", 8)
mark("vector make")
venv.reset(seed=0)
mark("vector reset")
venv.step(venv.action_space.sample())
mark("vector step")
if getattr(venv, "_kernel_job", None) is not None:     # batched kernels compiling in the background
    while not venv._kernels_ready():
        time.sleep(0.02)
venv.step(venv.action_space.sample())
mark("batched step")
if "_excl" in globals():
    marks["dispatchers"] = sorted(([k, v, _count[k], sorted(_phases[k])] for k, v in _excl.items()),
                                  key=lambda r: -r[1])
print(json.dumps(marks))
"""


def run_probe(root: Path, cache: str, dispatchers: bool = False, only: str = "all") -> dict:
    """The probe's cumulative (wall, cpu) seconds per phase, in a process importing ``root``'s
    package; ``only="vector"``: the vector env alone (no ``simulate()``, no single env first)."""
    env = dict(os.environ, PYTHONPATH=str(root), NUMBA_CACHE_DIR=cache)
    code = f"ONLY = {only!r}\n" + (LISTENER if dispatchers else "") + PROBE
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True, cwd=root)
    return json.loads(res.stdout.strip().splitlines()[-1])


#: the probe's phases, in order (``--only vector`` runs no ``simulate`` and no single env)
PHASES = ("import", "simulate", "env step", "vector make", "vector reset", "vector step", "batched step")


def dispatcher_report(marks: dict, n: int) -> list:
    """The lines ``--dispatchers n`` prints for a probe's ``marks`` (with its
    ``"dispatchers"`` rows: name, exclusive CPU s, specialisations, phases): the cold start,
    the CPU time of each phase the probe ran and what compiled in it, and the ``n``
    costliest compiled functions as a Markdown table."""
    marks = dict(marks)
    rows = marks.pop("dispatchers")
    phases = [k for k in PHASES[:-1] if k in marks]
    lines = [f"cold start: {marks['vector step'][1]:.1f} s CPU, {sum(r[1] for r in rows):.1f} s of it compiling "
             f"{sum(r[2] for r in rows)} specialisations of {len(rows)} functions",
             "phase (cumulative CPU s): " + ", ".join(f"{k} {marks[k][1]:.1f}" for k in phases)]
    lines += [f"  compiled during {ph}: {sum(r[1] for r in rows if ph in r[3]):.1f} s" for ph in phases]
    lines.append("| compiled function | CPU s | specialisations | first used in |\n|---|---:|---:|---|")
    lines += [f"| `{name}` | {t:.2f} | {k} | {', '.join(ph)} |" for name, t, k, ph in rows[:n]]
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--baseline", type=Path, default=None, help="another checkout, measured alternately")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--only", choices=("all", "vector"), default="all",
                    help="vector: a process that only makes the vector env and steps it")
    ap.add_argument("--dispatchers", type=int, default=0, metavar="N",
                    help="one cold probe: the N costliest compiled functions")
    args = ap.parse_args(argv)
    if args.dispatchers:
        with tempfile.TemporaryDirectory(prefix="numba-cold-") as cache:
            marks = run_probe(ROOT, cache, dispatchers=True, only=args.only)
        print("\n".join(dispatcher_report(marks, args.dispatchers)))
        return 0
    trees = {"new": ROOT}
    if args.baseline is not None:
        if not (args.baseline / "larynx_env" / "__init__.py").is_file():
            ap.error(f"--baseline: {args.baseline} is not a checkout of the package (no larynx_env/__init__.py)")
        trees["old"] = args.baseline.resolve()
    rows = []
    for i in range(args.runs):
        for name, root in trees.items():
            with tempfile.TemporaryDirectory(prefix="numba-cold-") as cache:
                for start in ("cold", "warm"):
                    marks = run_probe(root, cache, only=args.only)
                    rows.append({"tree": name, "run": i, "start": start, "marks": marks})
                    first, full = marks["vector step"], marks["batched step"]
                    print(f"{name} run {i} {start}: first batched step wall {first[0]:6.1f} s cpu {first[1]:6.1f} s; "
                          f"batched kernels ready wall {full[0]:6.1f} s cpu {full[1]:6.1f} s + children {full[2]:.1f} s"
                          "\n    cpu " + "  ".join(f"{k} {v[1]:.1f}" for k, v in marks.items()), flush=True)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
