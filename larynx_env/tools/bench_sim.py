"""Benchmark of the phonation simulator.

Measures

1. numba warm-up: wall time of a fresh Python process that imports ``larynx_env`` and
   runs a tiny simulation (includes the import, the numba cache load or compilation),
   plus, separately, the import alone (best of ``--warmup-repeats`` fresh processes);
2. simulated seconds per wall second of one 1 s simulation via ``simulate()`` (after
   warm-up, best of ``--repeats``), and via ``Simulator.run(record=False)``;
3. the same for 441-sample (10 ms) chunks driven from a Python loop (one
   ``Simulator.run`` call per chunk, 1 s worth of chunks), with and without recording.

Goals (printed next to the numbers): >= 150 sim-s/wall-s for one simulation and >= 30
for chunks. ``--json F`` writes the numbers.

``--baseline DIR`` also measures another checkout of the package (e.g. the previous
release: ``git worktree add /tmp/old 66ebc11``) in the same run: the measurements 2 and 3
run in two worker processes, this checkout's and DIR's, in interleaved rounds (every
round times each measurement once in each worker), and a table gives both, best of the
rounds, with their ratio. A worker runs the source of :func:`cases` and :func:`serve`
with ``PYTHONPATH`` set to its checkout, so that it times that checkout's package
through the public API only (any checkout, this module need not exist there). On a shared machine the absolute numbers move with the load;
the ratios, measured side by side, are what to compare. Both wall time and the worker's
CPU time (``time.thread_time``: time spent descheduled does not count) are reported.

Command line: ``python scripts/bench_sim.py [--out outputs/bench_sim] [--json F] [--quick]
[--baseline DIR]`` (or ``python -m larynx_env.tools.bench_sim``).
"""
from __future__ import annotations

import argparse
import inspect
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..simulate import simulate

#: the directory holding this checkout's package (what ``PYTHONPATH`` names for its workers)
ROOT = Path(__file__).resolve().parents[2]
__all__ = ["cases", "serve", "compare", "fresh_process_warmup", "main"]

FS = 44100
SET_I = [0.5, 0.5, 0.0, 0.1, 0.25]     # the activations of every measurement (set I)
GOAL_SINGLE = 150.0
GOAL_CHUNKS = 30.0

_WARM_CODE = r"""
import time, json
t0 = time.perf_counter()
import larynx_env
t1 = time.perf_counter()
larynx_env.simulate([0.5, 0.5, 0.0, 0.1, 0.25], 800.0, "i", duration=0.01, noise=True, seed=0)
t2 = time.perf_counter()
larynx_env.measures  # noqa
print(json.dumps({"import_s": t1 - t0, "first_sim_s": t2 - t1, "total_s": t2 - t0}))
"""


def fresh_process_warmup(repeats: int) -> dict:
    """Best-of-N wall times of a fresh interpreter: import, first simulate(), both."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    res = []
    for _ in tqdm(range(repeats), desc="warm-up (fresh processes)", unit="proc"):
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-c", _WARM_CODE], capture_output=True, text=True, env=env,
                           cwd=str(ROOT), timeout=900)
        wall = time.perf_counter() - t0
        if p.returncode != 0:
            raise RuntimeError(f"warm-up subprocess failed:\n{p.stderr}")
        d = json.loads(p.stdout.strip().splitlines()[-1])
        d["process_wall_s"] = wall
        res.append(d)
    best = {k: min(r[k] for r in res) for k in res[0]}
    first = res[0]
    return {"best": best, "first": first, "all": res}


def cases(duration: float, chunk: int) -> dict:
    """name -> callable of the measurements 2 and 3, on the ``larynx_env`` this process imports.

    Self-contained (its imports inside, its constants literal): a worker process runs its
    source (:func:`serve`) against the checkout its ``PYTHONPATH`` names."""
    import numpy as np
    import larynx_env
    from larynx_env.simulator import Simulator, onset_ramp

    fs, act = 44100, [0.5, 0.5, 0.0, 0.1, 0.25]
    n = int(round(duration * fs))
    larynx_env.simulate(act, 800.0, "i", duration=0.01, noise=True, seed=0)   # warm-up
    pl = 800.0 * onset_ramp(1, n, 1764)
    row = np.array([act], dtype=float)

    def one_simulate(noise=True):
        return lambda: larynx_env.simulate(act, 800.0, "i", duration=duration, noise=noise, seed=0)

    def sim_run(record):
        sim = Simulator("i", noise=True, seed=0)
        sim.reset(act)

        def f():
            sim.reset(act)
            sim.run(row, pl, record=record)
        return f

    def chunked(record):
        sim = Simulator("i", noise=True, seed=0)
        bounds = [(i, min(n, i + chunk)) for i in range(0, n, chunk)]

        def f():
            sim.reset(act)
            for a, b in bounds:
                sim.run(row, pl[a:b], record=record)
        return f

    return {"simulate_noise": one_simulate(True), "simulate_no_noise": one_simulate(False),
            "run_record_false": sim_run(False), "run_record_true": sim_run(True),
            "chunks_record_true": chunked(True), "chunks_record_false": chunked(False)}


def serve(duration: float, chunk: int) -> None:
    """A worker: answer each measurement name read from stdin with one timed call, as JSON
    ``{"wall", "cpu"}`` (CPU: ``time.thread_time``); an empty line ends it."""
    import json
    import sys
    import time
    named = cases(duration, chunk)
    for f in named.values():
        f()
    print(json.dumps(sorted(named)), flush=True)
    for line in sys.stdin:
        name = line.strip()
        if not name:
            break
        t0, c0 = time.perf_counter(), time.thread_time()
        named[name]()
        print(json.dumps({"wall": time.perf_counter() - t0, "cpu": time.thread_time() - c0}), flush=True)


def _worker_source(duration: float, chunk: int) -> str:
    return (inspect.getsource(cases) + "\n\n" + inspect.getsource(serve)
            + f"\n\nserve({duration!r}, {chunk!r})\n")


class _Worker:
    def __init__(self, root: Path, duration: float, chunk: int):
        env = dict(os.environ)
        env["PYTHONPATH"] = str(root)
        self.p = subprocess.Popen([sys.executable, "-c", _worker_source(duration, chunk)],
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env,
                                  cwd=str(root))
        self.names = json.loads(self.p.stdout.readline())

    def time(self, name: str) -> dict:
        self.p.stdin.write(name + "\n")
        self.p.stdin.flush()
        return json.loads(self.p.stdout.readline())

    def close(self):
        self.p.stdin.write("\n")
        self.p.stdin.flush()
        self.p.wait(timeout=60)


def compare(baseline: Path, duration: float, chunk: int, rounds: int) -> dict:
    """Best wall and CPU times of every measurement in this checkout and in ``baseline``,
    interleaved rounds (each round: every measurement once in each)."""
    workers = {"new": _Worker(ROOT, duration, chunk), "old": _Worker(baseline, duration, chunk)}
    names = [k for k in workers["new"].names if k in workers["old"].names]
    best = {(w, k, m): np.inf for w in workers for k in names for m in ("wall", "cpu")}
    for _ in tqdm(range(rounds), desc=f"new vs {baseline}", unit="round"):
        for k in names:
            for w, wk in workers.items():
                t = wk.time(k)
                for m in ("wall", "cpu"):
                    best[(w, k, m)] = min(best[(w, k, m)], t[m])
    for wk in workers.values():
        wk.close()
    return {k: {f"{w}_{m}_s": best[(w, k, m)] for w in workers for m in ("wall", "cpu")} for k in names}


def best_of(fn, repeats: int, desc: str) -> float:
    times = []
    for _ in tqdm(range(repeats), desc=desc, unit="rep", leave=False):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def bilateral_timings(duration: float, repeats: int) -> dict:
    """Best-of wall times of bilateral simulate() runs (set I on both sides, noise on), per model."""
    act = {"left": SET_I, "right": SET_I}
    out = {}
    for model in ("tbcm", "atbcm"):
        simulate(act, 800.0, "i", duration=0.01, seed=0, model=model)   # cache load / compile
        out[f"simulate_bilateral_{model}"] = best_of(
            lambda: simulate(act, 800.0, "i", duration=duration, noise=True, seed=0, model=model),
            repeats, f"bilateral simulate(), model={model}")
    return out


def main(argv=None) -> int:
    """The command line (``scripts/bench_sim.py``): measures, prints the table, writes the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("outputs/bench_sim"), help="output directory")
    ap.add_argument("--json", type=Path, default=None, help="write the numbers to this JSON file "
                                                            "(default <out>/bench_sim.json)")
    ap.add_argument("--quick", action="store_true", help="tiny version (0.1 s runs, 2 repeats, 1 fresh process)")
    ap.add_argument("--repeats", type=int, default=5, help="repeats per measurement (best of; default 5)")
    ap.add_argument("--warmup-repeats", type=int, default=2, help="fresh processes for the warm-up (default 2)")
    ap.add_argument("--duration", type=float, default=1.0, help="simulated time per measurement, s (default 1)")
    ap.add_argument("--chunk", type=int, default=441, help="samples per chunk (default 441 = 10 ms)")
    ap.add_argument("--baseline", type=Path, default=None,
                    help="another checkout of the package (e.g. the previous release) to measure side by side")
    ap.add_argument("--rounds", type=int, default=15, help="interleaved rounds of --baseline (default 15)")
    args = ap.parse_args(argv)

    repeats = 2 if args.quick else args.repeats
    wrep = 1 if args.quick else args.warmup_repeats
    duration = 0.1 if args.quick else args.duration
    if repeats < 1 or wrep < 1 or duration <= 0 or args.chunk < 1:
        ap.error("--repeats, --warmup-repeats, --duration and --chunk must be positive")
    args.out.mkdir(parents=True, exist_ok=True)
    json_path = args.json or (args.out / "bench_sim.json")

    warm = fresh_process_warmup(wrep)

    n = int(round(duration * FS))
    meas = {k: best_of(f, repeats, k) for k, f in cases(duration, args.chunk).items()}
    comparison = compare(args.baseline, duration, args.chunk, args.rounds) if args.baseline else None
    meas.update(bilateral_timings(duration, repeats))
    r = simulate(SET_I, 800.0, "i", duration=max(duration, 0.25), noise=False)
    r.measures()                                   # first call imports scipy.signal
    t0 = time.perf_counter()
    for _ in range(repeats):
        r.measures()
    meas_measures = (time.perf_counter() - t0) / repeats

    rate = {k: duration / v for k, v in meas.items()}
    n_chunks = int(np.ceil(n / args.chunk))
    doc = {
        "python": sys.version.split()[0], "platform": platform.platform(), "cpu_count": os.cpu_count(),
        "numba": __import__("numba").__version__, "duration_s": duration, "repeats": repeats,
        "chunk_samples": args.chunk, "n_chunks": n_chunks,
        "warmup_fresh_process_total_s": warm["best"]["total_s"],
        "warmup_fresh_process_import_s": warm["best"]["import_s"],
        "warmup_fresh_process_first_sim_s": warm["best"]["first_sim_s"],
        "warmup_fresh_process_wall_s": warm["best"]["process_wall_s"],
        "warmup_first_process_total_s": warm["first"]["total_s"],
        "wall_s": meas, "sim_s_per_wall_s": rate,
        "chunk_overhead_us": 1e6 * (meas["chunks_record_true"] - meas["run_record_true"]) / n_chunks,
        "measures_wall_s_last_200ms": meas_measures,
        "goals": {"single_simulation": GOAL_SINGLE, "chunks": GOAL_CHUNKS},
        "baseline": str(args.baseline) if args.baseline else None, "comparison": comparison,
        "goals_met": {"single_simulation": rate["simulate_noise"] >= GOAL_SINGLE,
                      "chunks": rate["chunks_record_true"] >= GOAL_CHUNKS},
    }
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(doc, indent=2))

    print(f"\nbenchmark: vowel /i/, set I, 800 Pa, {duration:g} s simulated, best of {repeats}, "
          f"{os.cpu_count()} CPU(s), Python {doc['python']}, numba {doc['numba']}")
    print(f"{'measurement':<52}{'wall':>11}{'sim-s/wall-s':>14}{'goal':>8}")
    print("-" * 85)
    print(f"{'numba warm-up, fresh process (import + tiny sim)':<52}{warm['best']['total_s']:>10.2f}s"
          f"{'':>14}{'':>8}")
    print(f"{'   of which import larynx_env':<52}{warm['best']['import_s']:>10.2f}s")
    print(f"{'   of which first simulate() (cache load/compile)':<52}{warm['best']['first_sim_s']:>10.2f}s")
    print(f"{'   whole subprocess (interpreter start incl.)':<52}{warm['best']['process_wall_s']:>10.2f}s")
    labels = [
        ("simulate_noise", "simulate(), noise on", GOAL_SINGLE),
        ("simulate_no_noise", "simulate(), noise off", None),
        ("run_record_false", "Simulator.run(record=False), one call", GOAL_SINGLE),
        ("run_record_true", "Simulator.run(record=True), one call", None),
        ("chunks_record_true", f"{n_chunks} chunks of {args.chunk} samples, record=True", GOAL_CHUNKS),
        ("chunks_record_false", f"{n_chunks} chunks of {args.chunk} samples, record=False", GOAL_CHUNKS),
        ("simulate_bilateral_tbcm", "bilateral simulate(), model=tbcm, noise on", None),
        ("simulate_bilateral_atbcm", "bilateral simulate(), model=atbcm, noise on", None),
    ]
    for key, lab, goal in labels:
        ok = "" if goal is None else (f"≥{goal:g} " + ("ok" if rate[key] >= goal else "MISS"))
        print(f"{lab:<52}{1e3 * meas[key]:>9.1f}ms{rate[key]:>14.1f}{ok:>12}")
    print(f"{'per-chunk overhead (chunks vs one call, record=True)':<52}{doc['chunk_overhead_us']:>9.1f}µs")
    print(f"{'bilateral / symmetric cost (tbcm, simulate())':<52}"
          f"{meas['simulate_bilateral_tbcm'] / meas['simulate_noise']:>10.2f}x")
    print(f"{'measures() of the last 200 ms':<52}{1e3 * meas_measures:>9.1f}ms")
    if comparison:
        print(f"\nside by side with {args.baseline} (worker processes, interleaved rounds, best of "
              f"{args.rounds}): sim-s per wall-s and per CPU-s")
        print(f"{'measurement':<24}{'old wall':>10}{'new wall':>10}{'ratio':>8}{'old CPU':>10}{'new CPU':>10}"
              f"{'ratio':>8}")
        for k, v in comparison.items():
            rw = v["old_wall_s"] / v["new_wall_s"]
            rc = v["old_cpu_s"] / v["new_cpu_s"]
            print(f"{k:<24}{duration / v['old_wall_s']:>10.1f}{duration / v['new_wall_s']:>10.1f}{rw:>7.2f}x"
                  f"{duration / v['old_cpu_s']:>10.1f}{duration / v['new_cpu_s']:>10.1f}{rc:>7.2f}x")
        v = comparison["chunks_record_true"]
        print(f"per {args.chunk}-sample chunk (record=True): old {1e6 * v['old_cpu_s'] / n_chunks:.1f} us, "
              f"new {1e6 * v['new_cpu_s'] / n_chunks:.1f} us CPU")
    print(f"\nnumbers written to {json_path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
