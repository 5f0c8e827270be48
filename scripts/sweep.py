#!/usr/bin/env python
"""Run a grid of activations × lung pressures × vowels, one phonation simulation per case.

    python scripts/sweep.py --ct 0:1:0.1 --ta 0:1:0.1 --lca 0.5 --ia 0.5 --pca 0 \\
        --ps 800,1400,2000 --vowels A,i,none --duration 0.6           # the Fig. 7 maps
    python scripts/sweep.py ... --ray                 # on a local Ray instance (ray.init())
    python scripts/sweep.py ... --ray auto            # connect to a running cluster (or an address)

Grid specs (for --lca --ia --pca --ct --ta --ps): a number, a comma list ``a,b,c``, or an
inclusive range ``start:stop:step`` (``0:1:0.1`` = 0, 0.1, ..., 1). ``--vowels`` is a comma
list of vowel codes (``larynx_env.VOWELS``, aliases accepted; ``none`` = non-interactive).

Every case runs ``larynx_env.simulate`` (noise off unless ``--noise``; the 40 ms onset ramp)
and ``larynx_env.measures`` over the last 200 ms, plus the posture at the end of the run
(strain, VP distance, A_PGO). Cases run in local worker processes (``--workers``, default
os.cpu_count()) or as Ray tasks with ``--ray [ADDRESS]`` (Ray is the optional extra
``ray``: ``pip install 'larynx-env[ray]'``; cluster nodes need larynx_env importable).

The output ``<out>/<name>.csv`` is resumable: a row is appended and flushed as each case
finishes, keyed by a ``case_id`` hashed from the case's parameters; a rerun skips the cases
already in the file (and completes an interrupted one; a partial last line is dropped).
Failed cases (numerical blow-up) are recorded with an ``error`` and not retried unless
``--retry-errors``. ``--dry-run`` only reports what would run.
"""
from __future__ import annotations

import argparse
import csv
import hashlib
import io
import itertools
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from tqdm import tqdm  # noqa: E402

MUSCLE_OPTS = ("lca", "ia", "pca", "ct", "ta")
PARAM_COLS = ("case_id", "lca", "ia", "pca", "ct", "ta", "ps", "vowel", "duration", "noise", "seed", "params")
MEASURE_COLS = ("f0", "periodic", "f0_flow", "oq", "clq", "sq", "ac_flow", "dc_flow", "mfdr", "h1h2", "hrf", "naq",
                "spl", "spl_far", "lh_ratio", "n_cycles_valid")
EXTRA_COLS = ("strain_pct", "vp_distance_pct", "a_pgo_mm2", "psub_mean", "error", "wall_s")
COLUMNS = PARAM_COLS + MEASURE_COLS + EXTRA_COLS


# ----------------------------------------------------------------------------- grid specs
def parse_spec(text: str, option: str, lo: float, hi: float) -> list[float]:
    """Values of a grid spec (number, comma list or inclusive start:stop:step); ValueError naming ``option``."""
    usage = f"expected a number, a comma list (a,b,c) or start:stop:step, values in [{lo:g}, {hi:g}]"
    s = str(text).strip()
    try:
        if ":" in s:
            parts = [float(v) for v in s.split(":")]
            if len(parts) != 3:
                raise ValueError
            a, b, step = parts
            if not (step > 0 and math.isfinite(step)):
                raise ValueError(f"{option}: bad grid spec {text!r}: the step must be > 0")
            if b < a:
                raise ValueError(f"{option}: bad grid spec {text!r}: stop < start")
            n = int(math.floor((b - a) / step + 1e-9)) + 1
            if n > 100000:
                raise ValueError(f"{option}: bad grid spec {text!r}: {n} values is too many")
            vals = [a + k * step for k in range(n)]
        else:
            vals = [float(v) for v in s.split(",") if v.strip() != ""]
            if not vals:
                raise ValueError
    except ValueError as exc:
        if str(exc).startswith(option):
            raise
        raise ValueError(f"{option}: bad grid spec {text!r}; {usage}") from None
    vals = [round(v, 10) + 0.0 for v in vals]
    for v in vals:
        if not (math.isfinite(v) and lo <= v <= hi):
            raise ValueError(f"{option}: value {v:g} in {text!r} is outside [{lo:g}, {hi:g}]")
    return list(dict.fromkeys(vals))   # unique, in order


def parse_vowels(text: str) -> list[str]:
    from larynx_env.vocal_tracts import canonical_vowel
    out = []
    for v in str(text).split(","):
        if not v.strip():
            continue
        try:
            out.append(canonical_vowel(v.strip()))
        except ValueError as exc:
            raise ValueError(f"--vowels: {str(exc).removeprefix('vowel: ')}") from None
    if not out:
        raise ValueError("--vowels: give at least one vowel, e.g. A,i,none")
    return list(dict.fromkeys(out))


def case_id(case: dict) -> str:
    """Stable id of a case: a hash of its canonical parameters (the seed only counts with noise)."""
    key = {m: format(float(case[m]), ".10g") for m in MUSCLE_OPTS}
    key.update(ps=format(float(case["ps"]), ".10g"), vowel=case["vowel"], duration=format(float(case["duration"]), ".10g"),
               noise=bool(case["noise"]), params=case.get("params") or "")
    if case["noise"]:
        key["seed"] = int(case["seed"])
    return hashlib.sha1(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]


def build_cases(grid: dict, vowels, duration, noise, seed, params) -> list[dict]:
    cases = []
    for lca, ia, pca, ct, ta, ps, vowel in itertools.product(grid["lca"], grid["ia"], grid["pca"], grid["ct"],
                                                              grid["ta"], grid["ps"], vowels):
        c = {"lca": lca, "ia": ia, "pca": pca, "ct": ct, "ta": ta, "ps": ps, "vowel": vowel, "duration": duration,
             "noise": bool(noise), "seed": int(seed), "params": params or ""}
        c["case_id"] = case_id(c)
        cases.append(c)
    return cases


# ----------------------------------------------------------------------------- one case
def run_case(case: dict) -> dict:
    """Simulate one case and return its CSV row (runs in a worker process or a Ray task)."""
    import larynx_env
    from larynx_env.posture import rest_x02
    t0 = time.perf_counter()
    row = {k: case.get(k, "") for k in PARAM_COLS}
    a = [case[m] for m in MUSCLE_OPTS]
    try:
        r = larynx_env.simulate(a, ps=case["ps"], vowel=case["vowel"], duration=case["duration"],
                                noise=case["noise"], seed=case["seed"], params=case.get("params") or None)
        m = larynx_env.measures(r)
        for k in MEASURE_COLS:
            row[k] = m[k]
        n = min(r.t.size, int(round(0.2 * r.fs)))
        row["strain_pct"] = 100.0 * float(r.strain[-1])
        row["vp_distance_pct"] = 100.0 * float(r.x02[-1]) / rest_x02(case.get("params") or None)
        row["a_pgo_mm2"] = 1e6 * float(np.mean(r.a_pgo[-n:]))
        row["psub_mean"] = float(np.mean(r.psub[-n:]))
        row["error"] = ""
    except (larynx_env.SimulationError, ValueError) as exc:
        row["error"] = " ".join(str(exc).split()) or type(exc).__name__
    row["wall_s"] = round(time.perf_counter() - t0, 4)
    return row


# ----------------------------------------------------------------------------- resumable CSV
def read_done(path: Path, retry_errors: bool) -> tuple[set, list | None]:
    """Case ids already in ``path`` (and its header); a partial last line is cut off the file."""
    if not path.exists() or path.stat().st_size == 0:
        return set(), None
    raw = path.read_bytes()
    if not raw.endswith(b"\n"):
        cut = raw.rfind(b"\n") + 1
        with open(path, "r+b") as fh:
            fh.truncate(cut)
        print(f"note: dropped a partial last line of {path} (an interrupted write)")
        raw = raw[:cut]
    text = raw.decode("utf-8")
    if not text.strip():
        return set(), None
    reader = csv.DictReader(io.StringIO(text))
    header = reader.fieldnames
    if not header or "case_id" not in header:
        raise ValueError(f"--out: {path} exists but is not a sweep CSV (no case_id column); use another --name")
    done = set()
    for row in reader:
        cid = (row.get("case_id") or "").strip()
        if not cid or None in row:       # malformed row
            continue
        if retry_errors and (row.get("error") or "").strip():
            continue
        done.add(cid)
    return done, list(header)


class RowWriter:
    """Appends rows to the CSV, flushing after each one."""

    def __init__(self, path: Path, header):
        path.parent.mkdir(parents=True, exist_ok=True)
        new = header is None
        self.fields = list(COLUMNS) if new else list(header)
        missing = [c for c in COLUMNS if c not in self.fields]
        if missing:
            print(f"note: {path} lacks column(s) {missing}; they are not written")
        self.fh = open(path, "a", newline="", encoding="utf-8")
        self.w = csv.DictWriter(self.fh, fieldnames=self.fields, extrasaction="ignore")
        if new:
            self.w.writeheader()
            self.fh.flush()

    def write(self, row: dict) -> None:
        self.w.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in self.fields})
        self.fh.flush()

    def close(self) -> None:
        self.fh.close()


# ----------------------------------------------------------------------------- executors
def run_local(todo, workers: int, on_row, progress):
    if workers <= 1:
        for c in todo:
            on_row(run_case(c))
            progress.update(1)
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed
    import larynx_env
    # compile/load the kernels once in the parent: forked workers inherit them
    larynx_env.simulate([0.5, 0.5, 0.0, 0.1, 0.25], ps=800.0, duration=0.005, noise=False)
    with ProcessPoolExecutor(max_workers=min(workers, len(todo))) as ex:
        futs = [ex.submit(run_case, c) for c in todo]
        try:
            for f in as_completed(futs):
                on_row(f.result())
                progress.update(1)
        except KeyboardInterrupt:
            for f in futs:
                f.cancel()
            raise


def run_ray(todo, address, on_row, progress):
    try:
        import ray
    except ImportError as exc:
        raise RuntimeError("--ray: Ray is not installed; install the optional extra: pip install 'larynx-env[ray]' "
                           "(or pip install 'ray[default]')") from exc
    pp = os.environ.get("PYTHONPATH", "")
    runtime_env = {"env_vars": {"PYTHONPATH": str(ROOT) + (os.pathsep + pp if pp else "")}}
    started = not ray.is_initialized()
    if started:
        if address:
            ray.init(address=address, runtime_env=runtime_env, log_to_driver=False)
        else:
            ray.init(runtime_env=runtime_env, include_dashboard=False, log_to_driver=False)
    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        print(f"ray: {'connected to ' + address if address else 'local instance'} with {cpus} CPU(s)")
        remote = ray.remote(num_cpus=1)(run_case)
        it = iter(todo)
        pending = [remote.remote(c) for c in itertools.islice(it, 4 * cpus)]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                on_row(ray.get(ref))
                progress.update(1)
                nxt = next(it, None)
                if nxt is not None:
                    pending.append(remote.remote(nxt))
    finally:
        if started:
            ray.shutdown()


# ----------------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_argument_group("grid (number, a,b,c or start:stop:step)")
    g.add_argument("--lca", default="0.5", help="LCA activation (default 0.5)")
    g.add_argument("--ia", default="0.5", help="IA activation (default 0.5)")
    g.add_argument("--pca", default="0", help="PCA activation (default 0)")
    g.add_argument("--ct", default="0.1", help="CT activation (default 0.1)")
    g.add_argument("--ta", default="0.25", help="TA activation (default 0.25)")
    g.add_argument("--ps", default="800", help="lung pressure, Pa, in [0, 10000] (default 800)")
    g.add_argument("--vowels", default="A", help="comma list of vowels (default A = /ɑ/; 'none' = non-interactive)")
    s = p.add_argument_group("simulation")
    s.add_argument("--duration", type=float, default=0.6, help="simulated time per case, s (default 0.6)")
    s.add_argument("--noise", action="store_true", help="aspiration noise on (default off)")
    s.add_argument("--seed", type=int, default=0, help="noise seed (with --noise; default 0)")
    s.add_argument("--params", default=None, help="tissue parameter set (default Alzamendi2020)")
    r = p.add_argument_group("execution and output")
    r.add_argument("--workers", type=int, default=None, help="local worker processes (default os.cpu_count())")
    r.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                   help="run on Ray: no ADDRESS starts a local instance (ray.init()); 'auto' or host:port connects")
    r.add_argument("--out", type=Path, default=Path("outputs/sweep"), help="output directory (default outputs/sweep)")
    r.add_argument("--name", default="sweep", help="CSV file stem in --out (default sweep)")
    r.add_argument("--retry-errors", action="store_true", help="rerun cases recorded with an error")
    r.add_argument("--max-cases", type=int, default=None, help="run at most this many of the pending cases")
    r.add_argument("--dry-run", action="store_true", help="only report how many cases are done and pending")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def main(argv=None) -> int:
    p = build_parser()
    args = p.parse_args(argv)
    try:
        grid = {m: parse_spec(getattr(args, m), f"--{m}", 0.0, 1.0) for m in MUSCLE_OPTS}
        grid["ps"] = parse_spec(args.ps, "--ps", 0.0, 10000.0)
        vowels = parse_vowels(args.vowels)
    except ValueError as exc:
        p.error(str(exc))
    if not (args.duration > 0.05 and math.isfinite(args.duration)):
        p.error(f"--duration: must be a number of seconds > 0.05 (the measures need 50 ms), got {args.duration:g}")
    if args.workers is not None and args.workers < 1:
        p.error("--workers: must be >= 1")
    if args.max_cases is not None and args.max_cases < 0:
        p.error("--max-cases: must be >= 0")
    if not args.name or "/" in args.name or os.sep in args.name:
        p.error(f"--name: expected a file stem without directories, got {args.name!r}")
    if args.params is not None:
        try:
            from larynx_env.tissue import tissue_parameters
            tissue_parameters(args.params)
        except (ValueError, KeyError) as exc:
            p.error(f"--params: {exc}")
    if args.ray is not None and not args.dry_run:
        import importlib.util
        if importlib.util.find_spec("ray") is None:
            p.error("--ray: Ray is not installed; install the optional extra: pip install 'larynx-env[ray]'")

    path = args.out / f"{args.name}.csv"
    cases = build_cases(grid, vowels, args.duration, args.noise, args.seed, args.params)
    try:
        done, header = read_done(path, args.retry_errors)
    except ValueError as exc:
        p.error(str(exc))
    todo = [c for c in cases if c["case_id"] not in done]
    n_skip = len(cases) - len(todo)
    extra = len(done - {c["case_id"] for c in cases})
    if args.max_cases is not None:
        todo = todo[: args.max_cases]
    workers = args.workers or (os.cpu_count() or 1)
    where = (f"ray ({args.ray or 'local'})" if args.ray is not None else f"{workers} local worker(s)")
    print(f"sweep: {len(cases)} cases ({' x '.join(f'{len(grid[k])} {k}' for k in (*MUSCLE_OPTS, 'ps'))} x "
          f"{len(vowels)} vowel(s)); skipped {n_skip} done, {len(todo)} to run on {where}; output {path}"
          + (f" (the file also holds {extra} case(s) of other grids)" if extra else ""))
    if args.dry_run or not todo:
        return 0

    writer = RowWriter(path, header)
    n_err = [0]

    def on_row(row):
        writer.write(row)
        if row.get("error"):
            n_err[0] += 1

    t0 = time.perf_counter()
    bar = tqdm(total=len(todo), desc="sweep", unit="case", disable=args.no_progress)
    try:
        if args.ray is not None:
            run_ray(todo, args.ray or None, on_row, bar)
        else:
            run_local(todo, workers, on_row, bar)
    except KeyboardInterrupt:
        print(f"\ninterrupted: {bar.n} of {len(todo)} case(s) written to {path}; rerun to resume")
        return 130
    except RuntimeError as exc:
        p.error(str(exc))
    finally:
        bar.close()
        writer.close()
    dt = time.perf_counter() - t0
    print(f"finished {len(todo)} case(s) in {dt:.1f} s ({dt / max(1, len(todo)):.3f} s per case)"
          + (f"; {n_err[0]} failed (see the error column)" if n_err[0] else "") + f"; output {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
