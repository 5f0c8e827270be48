"""Resumable grids of phonation simulations (activations x lung pressures x vowels).

``scripts/sweep.py`` is the command line over this module. The pieces:

* grid specs (:func:`parse_spec`, :func:`parse_vowels`) and cases (:func:`build_cases`), each
  keyed by :func:`case_id`, a hash of its canonical parameters;
* :func:`run_case`: one ``simulate`` + ``measures`` + posture, as a CSV row;
* the result file: :func:`scan` reads a CSV and validates every row (complete, parseable,
  its ``case_id`` equal to the hash of its own parameters, a trailing newline); invalid
  rows do not count as done, and :func:`repair` moves them out of the file into
  ``<name>.rejected.csv`` (nothing is deleted) so their cases are recomputed;
  :class:`RowWriter` appends and flushes one row per finished case; one writer at a time
  (the lock file :func:`lock_path`, :mod:`larynx_env.runlock`);
* executors: :func:`run_local` (in-process, or a :func:`larynx_env.workers.worker_pool`
  whose workers die with the parent however it ends) and :func:`run_ray`.
"""
from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import SimulationError, simulate, voice_measures
from .posture import rest_x02
from .vocal_tracts import canonical_vowel
from .workers import worker_pool

MUSCLE_OPTS = ("lca", "ia", "pca", "ct", "ta")
PARAM_COLS = ("case_id", "lca", "ia", "pca", "ct", "ta", "ps", "vowel", "duration", "noise", "seed", "params")
MEASURE_COLS = ("f0", "periodic", "f0_flow", "oq", "clq", "sq", "ac_flow", "dc_flow", "mfdr", "h1h2", "hrf", "naq",
                "spl", "spl_far", "lh_ratio", "n_cycles_valid")
EXTRA_COLS = ("strain_pct", "vp_distance_pct", "a_pgo_mm2", "psub_mean", "error", "wall_s")
COLUMNS = PARAM_COLS + MEASURE_COLS + EXTRA_COLS
#: columns that must parse as numbers where not empty (parameters and wall_s must not be empty)
NUMERIC_COLS = tuple(c for c in COLUMNS if c not in ("case_id", "vowel", "noise", "params", "error", "periodic"))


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
    """Canonical vowel codes of a comma list; ValueError naming ``--vowels``."""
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
    """Every case of the grid (``grid`` maps lca, ia, pca, ct, ta, ps to value lists)."""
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
    t0 = time.perf_counter()
    row = {k: case.get(k, "") for k in PARAM_COLS}
    a = [case[m] for m in MUSCLE_OPTS]
    try:
        r = simulate(a, ps=case["ps"], vowel=case["vowel"], duration=case["duration"], noise=case["noise"],
                     seed=case["seed"], params=case.get("params") or None)
        m = voice_measures(r)
        for k in MEASURE_COLS:
            row[k] = m[k]
        n = min(r.t.size, int(round(0.2 * r.fs)))
        row["strain_pct"] = 100.0 * float(r.strain[-1])
        row["vp_distance_pct"] = 100.0 * float(r.x02[-1]) / rest_x02(case.get("params") or None)
        row["a_pgo_mm2"] = 1e6 * float(np.mean(r.a_pgo[-n:]))
        row["psub_mean"] = float(np.mean(r.psub[-n:]))
        row["error"] = ""
    except (SimulationError, ValueError) as exc:
        row["error"] = " ".join(str(exc).split()) or type(exc).__name__
    row["wall_s"] = round(time.perf_counter() - t0, 4)
    return row


# ----------------------------------------------------------------------------- resumable CSV
@dataclass
class Scan:
    """What a result file holds: valid rows' ids, its header, and the invalid lines with reasons."""

    header: list | None = None
    done: set = field(default_factory=set)
    errors: set = field(default_factory=set)          # ids of valid rows recorded with an error
    valid_lines: list = field(default_factory=list)   # raw text of the header and valid rows
    invalid: list = field(default_factory=list)       # (line number, reason, raw text)

    def done_ids(self, retry_errors: bool = False) -> set:
        return self.done - self.errors if retry_errors else set(self.done)


def _check_row(row: dict) -> str | None:
    """Why a parsed row is invalid, or None."""
    for c in NUMERIC_COLS:
        if c not in row:
            continue
        v = row[c].strip()
        if v == "":
            if c in PARAM_COLS or c == "wall_s":       # always written; the measures may be empty
                return f"column {c} is empty"
            continue
        try:
            float(v)
        except ValueError:
            return f"column {c} is not a number: {v[:20]!r}"
    if not all(c in row for c in PARAM_COLS):
        return None      # an old file without the key columns: cannot recompute the key
    noise = row["noise"].strip()
    if noise not in ("True", "False"):
        return f"column noise is not True/False: {noise[:20]!r}"
    try:
        expect = case_id({**row, "noise": noise == "True", "seed": int(float(row["seed"] or 0))})
    except (ValueError, KeyError) as exc:
        return f"parameters unreadable ({exc})"
    if row["case_id"].strip() != expect:
        return f"case_id {row['case_id'][:20]!r} does not match its parameters ({expect})"
    return None


def scan(path) -> Scan:
    """Read and validate a result CSV without changing it.

    A row is valid when it ends with a newline, has exactly the header's fields, its numeric
    columns parse, and its ``case_id`` equals the hash of its own parameters.

    Raises
    ------
    ValueError
        The file exists but is not a sweep CSV (no ``case_id`` column).
    """
    path = Path(path)
    s = Scan()
    if not path.exists() or path.stat().st_size == 0:
        return s
    text = path.read_bytes().decode("utf-8", errors="replace")
    lines = text.splitlines(keepends=True)
    if not lines or not lines[0].endswith("\n"):
        s.invalid = [(1, "partial header line", text)] if text else []
        return s
    header = next(csv.reader([lines[0]]))
    if "case_id" not in header:
        raise ValueError(f"--out: {path} exists but is not a sweep CSV (no case_id column); use another --name")
    s.header = header
    s.valid_lines.append(lines[0])
    for no, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        reason = None
        if not line.endswith("\n"):
            reason = "partial last line (no newline: an interrupted write)"
        else:
            try:
                vals = next(csv.reader([line]))
            except csv.Error as exc:
                vals, reason = None, f"unparseable ({exc})"
            if vals is not None:
                if len(vals) != len(header):
                    reason = f"incomplete: {len(vals)} of {len(header)} fields"
                else:
                    reason = _check_row(dict(zip(header, vals)))
        if reason:
            s.invalid.append((no, reason, line))
            continue
        row = dict(zip(header, vals))
        cid = row["case_id"].strip()
        s.done.add(cid)
        if row.get("error", "").strip():
            s.errors.add(cid)
        else:
            s.errors.discard(cid)
        s.valid_lines.append(line)
    return s


def repair(path, s: Scan) -> Path | None:
    """Move the invalid lines of ``path`` to ``<stem>.rejected.csv`` (appended); return that path.

    The file is rewritten atomically (a temporary file and ``os.replace``) with its header
    and valid rows, byte for byte. Nothing happens when every row is valid.
    """
    if not s.invalid:
        return None
    path = Path(path)
    rejected = path.with_name(path.stem + ".rejected.csv")
    with open(rejected, "a", encoding="utf-8") as fh:
        for no, reason, line in s.invalid:
            fh.write(f"# line {no}: {reason}\n{line if line.endswith(chr(10)) else line + chr(10)}")
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("".join(s.valid_lines), encoding="utf-8")
    os.replace(tmp, path)
    return rejected


def lock_path(path) -> Path:
    """The lock file of a result CSV (:class:`larynx_env.runlock.RunLock`): ``<name>.csv.lock``."""
    path = Path(path)
    return path.with_name(path.name + ".lock")


class RowWriter:
    """Appends rows to the CSV, flushing after each one; ``n`` counts the rows written."""

    def __init__(self, path: Path, header, log=print):
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        new = header is None
        self.fields = list(COLUMNS) if new else list(header)
        missing = [c for c in COLUMNS if c not in self.fields]
        if missing:
            log(f"note: {path} lacks column(s) {missing}; they are not written")
        self.fh = open(path, "w" if new else "a", newline="", encoding="utf-8")
        self.w = csv.DictWriter(self.fh, fieldnames=self.fields, extrasaction="ignore")
        self.n = 0
        if new:
            self.w.writeheader()
            self.fh.flush()

    def write(self, row: dict) -> None:
        self.w.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in self.fields})
        self.n += 1          # counted once in the buffer: close() flushes it even if interrupted here
        self.fh.flush()

    def close(self) -> None:
        self.fh.close()


# ----------------------------------------------------------------------------- executors
def run_local(todo, workers: int, on_row, progress=None):
    """Run the cases here (``workers`` <= 1) or in a pool bound to this process; ``on_row`` per result."""
    if workers <= 1 or len(todo) <= 1:
        for c in todo:
            on_row(run_case(c))
            if progress is not None:
                progress.update(1)
        return
    from concurrent.futures import as_completed
    # compile/load the kernels once in the parent: forked workers inherit them
    simulate([0.5, 0.5, 0.0, 0.1, 0.25], ps=800.0, duration=0.005, noise=False)
    with worker_pool(min(workers, len(todo))) as ex:
        futs = [ex.submit(run_case, c) for c in todo]
        for f in as_completed(futs):
            on_row(f.result())
            if progress is not None:
                progress.update(1)


def run_ray(todo, address, on_row, progress=None, log=print):
    """Run the cases as Ray tasks (a local instance, or the cluster at ``address``)."""
    try:
        import ray
    except ImportError as exc:
        raise RuntimeError("--ray: Ray is not installed; install the optional extra: pip install 'larynx-env[ray]' "
                           "(or pip install 'ray[default]')") from exc
    root = str(Path(__file__).resolve().parents[1])
    pp = os.environ.get("PYTHONPATH", "")
    runtime_env = {"env_vars": {"PYTHONPATH": root + (os.pathsep + pp if pp else "")}}
    started = not ray.is_initialized()
    if started:
        if address:
            ray.init(address=address, runtime_env=runtime_env, log_to_driver=False)
        else:
            ray.init(runtime_env=runtime_env, include_dashboard=False, log_to_driver=False)
    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        log(f"ray: {'connected to ' + address if address else 'local instance'} with {cpus} CPU(s)")
        remote = ray.remote(num_cpus=1)(run_case)
        it = iter(todo)
        pending = [remote.remote(c) for c in itertools.islice(it, 4 * cpus)]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                on_row(ray.get(ref))
                if progress is not None:
                    progress.update(1)
                nxt = next(it, None)
                if nxt is not None:
                    pending.append(remote.remote(nxt))
    finally:
        if started:
            ray.shutdown()

