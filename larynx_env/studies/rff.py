"""RFF of simulated /VCV/ gestures under muscle strategies and onset mechanisms.

``scripts/rff.py`` and ``python -m larynx_env.studies.rff`` are its command line
(:func:`main`; outputs by :mod:`.rff_output`).

A run is one /V C V/ utterance (:func:`vcv_activation`): the vowel at lung pressure ``ps``
with a strategy's activations (LCA = IA, CT, TA), and a voiceless consonant made by an
abduction gesture as in VoicingGesture and the paper's Fig. 8 (LCA = IA fall to 0 and PCA
rises over the consonant, linear ramps centred on its edges). A :class:`Mechanism` adds
what the model offers for a raised onset f0: a CT increase during the consonant released
after it, and a lung-pressure pulse timed against the re-adduction. Physiological
variability is on. Each run is measured twice: the glottal-area RFF and the acoustic RFF
of the radiated pressure (:func:`larynx_env.clinical.rff` with ``signal="area"`` and
``"acoustic"``), plus the transglottal pressure over the first onset cycle.
"""
from __future__ import annotations

import argparse
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..clinical import rff
from ..clinical._rff import RFF_CYCLES
from ..simulate import simulate
from ..workers import worker_pool
from . import rff_output

__all__ = ["STRATEGIES", "MECHANISMS", "Mechanism", "VCV", "vcv_activation", "vcv_pressure", "run_vcv",
           "run_study", "summarise", "align_measures", "agreement", "AGREEMENT_TOL", "MEASURES", "main"]

#: the agreement of the two measures is counted within this (st; the acoustic RFF's goal on
#: synthetic signals)
AGREEMENT_TOL = 0.12

#: name -> (a_LCA = a_IA, a_CT, a_TA)
STRATEGIES = {
    "low co-contraction, low adduction": (0.5, 0.1, 0.2),
    "high CT/TA co-contraction": (0.5, 0.3, 0.5),
    "high adductory tension": (0.8, 0.1, 0.2),
    "high co-contraction and adduction": (0.8, 0.3, 0.5),
}

#: the two RFF measures of a run
MEASURES = ("area", "acoustic")


@dataclass(frozen=True)
class Mechanism:
    """What happens around the consonant besides the abduction.

    ``ct_boost``: a_CT raised by this much during the consonant (same ramps as the
    gesture), falling back linearly over ``ct_release`` s after the consonant ends.
    ``ps_boost``: lung pressure raised by this fraction in a raised-cosine pulse of
    ``ps_width`` s whose peak lies ``ps_shift`` s after the end of the consonant (the
    re-adduction)."""

    ct_boost: float = 0.0
    ct_release: float = 0.06
    ps_boost: float = 0.0
    ps_shift: float = 0.0
    ps_width: float = 0.2


#: name -> Mechanism
MECHANISMS = {
    "none": Mechanism(),
    "CT +0.15 in /h/, released over 60 ms": Mechanism(ct_boost=0.15, ct_release=0.06),
    "CT +0.15 in /h/, released over 150 ms": Mechanism(ct_boost=0.15, ct_release=0.15),
    "P_L +25 % falling at the onset": Mechanism(ps_boost=0.25, ps_shift=0.06, ps_width=0.2),
    "P_L +25 % rising at the onset": Mechanism(ps_boost=0.25, ps_shift=0.2, ps_width=0.2),
}


@dataclass(frozen=True)
class VCV:
    """Timing of a /VCV/: vowel time, consonant length, gesture ramps (s), PCA during the
    consonant, lung pressure (Pa), vowel, and the initial ``skip`` (s) of phonation from rest
    left out of the analysis."""

    vowel_time: float = 0.35
    consonant: float = 0.1
    ramp: float = 0.03
    pca: float = 0.3
    ps: float = 800.0
    vowel: str = "i"
    skip: float = 0.15

    @property
    def c0(self) -> float:
        return self.skip + self.vowel_time

    @property
    def c1(self) -> float:
        return self.c0 + self.consonant

    @property
    def duration(self) -> float:
        return self.c1 + self.vowel_time


def _window(t, c0, c1, ramp):
    up = np.clip((t - (c0 - ramp / 2)) / ramp, 0.0, 1.0) if ramp > 0 else (t >= c0).astype(float)
    down = np.clip(((c1 + ramp / 2) - t) / ramp, 0.0, 1.0) if ramp > 0 else (t < c1).astype(float)
    return np.minimum(up, down)


def vcv_activation(add: float, ct: float, ta: float, c0: float, c1: float, ramp: float, pca: float,
                   mechanism: Mechanism = Mechanism()):
    """Activation schedule (callable of t, s) of a /VCV/ with the abduction over [c0, c1] s."""
    def f(t):
        t = np.asarray(t, dtype=float)
        w = _window(t, c0, c1, ramp)                   # 1 during the consonant
        a = add * (1.0 - w)
        ct_t = np.full_like(t, ct)
        if mechanism.ct_boost:
            rel = max(mechanism.ct_release, 1e-6)
            wc = np.minimum(_window(t, c0, 1e9, ramp), np.clip((c1 + rel - t) / rel, 0.0, 1.0))
            ct_t = np.clip(ct + mechanism.ct_boost * wc, 0.0, 1.0)
        return np.stack([a, a, pca * w, ct_t, np.full_like(t, ta)], axis=-1)
    return f


def vcv_pressure(ps: float, c1: float, mechanism: Mechanism = Mechanism()):
    """Lung pressure (Pa; a float, or a callable of t) of a /VCV/ with the mechanism's pulse."""
    if not mechanism.ps_boost:
        return ps
    tp, wdt = c1 + mechanism.ps_shift, mechanism.ps_width

    def f(t):
        u = np.clip((np.asarray(t, dtype=float) - tp) / wdt, -0.5, 0.5)
        return ps * (1.0 + mechanism.ps_boost * 0.5 * (1.0 + np.cos(2.0 * np.pi * u)))
    return f


def _measure(x, fs, signal):
    try:
        q = rff(x, fs, signal=signal)
    except ValueError as exc:
        return {"error": str(exc)}
    return {"offset": q["offset"].tolist(), "onset": q["onset"].tolist(), "offset_f0": q["offset_f0"].tolist(),
            "onset_f0": q["onset_f0"].tolist(), "voiceless_start": q["voiceless_start"],
            "voiceless_end": q["voiceless_end"], "error": None}


def run_vcv(strategy: str, mechanism: str = "none", seed: int = 0, vcv: VCV = VCV(),
            variability="typical") -> dict:
    """One /VCV/ run: both RFF measures (``area``, ``acoustic``: dicts with ``offset``,
    ``onset`` (10 st each), their f0 (Hz), the voiceless interval (s), ``error``) and
    ``ptg_onset`` (mean transglottal pressure psub - psup over the first onset cycle of the
    area, Pa; NaN when not measurable)."""
    add, ct, ta = STRATEGIES[strategy]
    mech = MECHANISMS[mechanism]
    act = vcv_activation(add, ct, ta, vcv.c0, vcv.c1, vcv.ramp, vcv.pca, mech)
    r = simulate(act, ps=vcv_pressure(vcv.ps, vcv.c1, mech), vowel=vcv.vowel, duration=vcv.duration, seed=seed,
                 variability=variability)
    i0 = int(round(vcv.skip * r.fs))                   # leave out the phonation onset from rest
    out = {"strategy": strategy, "mechanism": mechanism, "seed": seed,
           "area": _measure(r.ag[i0:], r.fs, "area"), "acoustic": _measure(r.po[i0:], r.fs, "acoustic")}
    a = out["area"]
    ptg = math.nan
    if a["error"] is None:
        t0 = a["voiceless_end"] + vcv.skip
        t1 = t0 + 1.0 / a["onset_f0"][0]
        j0, j1 = int(round(t0 * r.fs)), int(round(t1 * r.fs))
        ptg = float(np.mean(r.psub[j0:j1] - r.psup[j0:j1]))
    out["ptg_onset"] = ptg
    return out


def _run(args):
    return run_vcv(*args)


def run_study(strategies, mechanisms, seeds, vcv: VCV = VCV(), variability="typical", workers: int = 1):
    """:func:`run_vcv` over every strategy x mechanism x seed (in ``workers`` processes)."""
    jobs = [(s, m, seed, vcv, variability) for s in strategies for m in mechanisms for seed in seeds]
    if workers <= 1:
        return [_run(j) for j in jobs]
    with worker_pool(workers) as pool:
        return list(pool.map(_run, jobs))


def align_measures(run: dict):
    """The same cycles in both measures of a run measurable by both.

    The acoustic boundary can lie whole cycles from the area's (a last weak pulse of the area
    that leaves no periodic trace in the sound): ``shift_offset`` / ``shift_onset`` are those
    cycles (positive: the acoustic voiceless interval starts earlier / ends later), from the
    boundary times and the boundary cycle's period. ``offset`` / ``onset``: per acoustic cycle
    (10 each), the f0 difference acoustic - area (st) from the area cycle at the same place,
    NaN where that cycle lies outside the area's 10."""
    a, q = run["area"], run["acoustic"]
    s_off = int(round((a["voiceless_start"] - q["voiceless_start"]) * a["offset_f0"][-1]))
    s_on = int(round((q["voiceless_end"] - a["voiceless_end"]) * a["onset_f0"][0]))
    out = {"shift_offset": s_off, "shift_onset": s_on}
    for side, shift in (("offset", -s_off), ("onset", s_on)):
        d = np.full(RFF_CYCLES, np.nan)
        for k in range(RFF_CYCLES):
            j = k + shift
            if 0 <= j < RFF_CYCLES:
                d[k] = 12.0 * math.log2(q[side + "_f0"][k] / a[side + "_f0"][j])
        out[side] = d
    return out


def summarise(runs) -> list:
    """Per strategy x mechanism x measure: mean and SD over the measurable runs of every cycle,
    the number of runs, and the per-cycle area-acoustic difference (mean, SD, max |.|) over
    the runs measurable by both."""
    groups = {}
    for r in runs:
        groups.setdefault((r["strategy"], r["mechanism"]), []).append(r)
    rows = []
    for (s, m), rs in groups.items():
        for meas in MEASURES:
            ok = [r[meas] for r in rs if r[meas]["error"] is None]
            row = {"strategy": s, "mechanism": m, "measure": meas, "n": len(ok), "n_runs": len(rs)}
            for side in ("offset", "onset"):
                v = np.array([q[side] for q in ok]) if ok else np.full((0, RFF_CYCLES), np.nan)
                row[side + "_mean"] = v.mean(axis=0) if len(v) else np.full(RFF_CYCLES, np.nan)
                row[side + "_sd"] = v.std(axis=0) if len(v) else np.full(RFF_CYCLES, np.nan)
            row["ptg_onset"] = float(np.nanmean([r["ptg_onset"] for r in rs])) if rs else math.nan
            rows.append(row)
        both = [r for r in rs if r["area"]["error"] is None and r["acoustic"]["error"] is None]
        d = {"strategy": s, "mechanism": m, "measure": "acoustic - area", "n": len(both), "n_runs": len(rs)}
        for side in ("offset", "onset"):
            diff = np.array([np.subtract(r["acoustic"][side], r["area"][side]) for r in both]) if both else \
                np.full((0, RFF_CYCLES), np.nan)
            d[side + "_mean"] = diff.mean(axis=0) if len(diff) else np.full(RFF_CYCLES, np.nan)
            d[side + "_sd"] = diff.std(axis=0) if len(diff) else np.full(RFF_CYCLES, np.nan)
            d[side + "_maxabs"] = np.abs(diff).max(axis=0) if len(diff) else np.full(RFF_CYCLES, np.nan)
        d["ptg_onset"] = math.nan
        rows.append(d)
        al = [align_measures(r) for r in both]
        e = {"strategy": s, "mechanism": m, "measure": "acoustic - area, same cycles", "n": len(both),
             "n_runs": len(rs), "ptg_onset": math.nan,
             "shift_offset": float(np.mean([x["shift_offset"] for x in al])) if al else math.nan,
             "shift_onset": float(np.mean([x["shift_onset"] for x in al])) if al else math.nan}
        for side in ("offset", "onset"):
            v = np.array([x[side] for x in al]) if al else np.full((0, RFF_CYCLES), np.nan)
            with warnings.catch_warnings():              # cycles no run has in common: NaN
                warnings.simplefilter("ignore", RuntimeWarning)
                e[side + "_mean"] = np.nanmean(v, axis=0) if len(v) else np.full(RFF_CYCLES, np.nan)
                e[side + "_sd"] = np.nanstd(v, axis=0) if len(v) else np.full(RFF_CYCLES, np.nan)
        rows.append(e)
    return rows



def agreement(runs) -> list:
    """Per-cycle agreement of the acoustic and the area RFF over the runs measurable by both.

    Rows ``by index`` (acoustic minus area, cycle k of each measure) and ``same cycles``
    (:func:`align_measures`: the area cycle at the acoustic cycle's place), each with
    ``side``, ``cycle`` (1-10), ``n`` (pairs), ``mean``, ``sd``, ``maxabs`` (st) and
    ``within`` (fraction of pairs within :data:`AGREEMENT_TOL`). Reference cycles (offset 1,
    onset 10) are 0 in both by definition and left out of ``by index``."""
    both = [r for r in runs if r["area"]["error"] is None and r["acoustic"]["error"] is None]
    al = [align_measures(r) for r in both]
    rows = []
    for kind in ("by index", "same cycles"):
        for side in ("offset", "onset"):
            for k in range(RFF_CYCLES):
                if kind == "by index":
                    if (side, k) in (("offset", 0), ("onset", RFF_CYCLES - 1)):
                        continue
                    d = np.array([r["acoustic"][side][k] - r["area"][side][k] for r in both])
                else:
                    d = np.array([a[side][k] for a in al])
                d = d[np.isfinite(d)]
                rows.append({"kind": kind, "side": side, "cycle": k + 1, "n": int(d.size),
                             "mean": float(d.mean()) if d.size else math.nan,
                             "sd": float(d.std()) if d.size else math.nan,
                             "maxabs": float(np.abs(d).max()) if d.size else math.nan,
                             "within": float(np.mean(np.abs(d) <= AGREEMENT_TOL)) if d.size else math.nan})
    return rows


def main(argv=None) -> int:
    """Command line: every strategy x mechanism x seed, both measures; writes
    ``rff_cycles.csv``, ``rff_summary.csv`` and ``rff.png`` in ``--out`` and prints OFF10 and
    ON1 per strategy, mechanism and measure (and any run that could not be measured)."""
    ap = argparse.ArgumentParser(prog="rff", description="RFF of simulated /VCV/ gestures: muscle strategies x "
                                 "onset mechanisms, from the glottal area and from the sound")
    ap.add_argument("--out", type=Path, default=Path("outputs/rff"))
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--mechanisms", default="all", help="'all' or a comma list of MECHANISMS names")
    ap.add_argument("--vowel", default="i")
    ap.add_argument("--ps", type=float, default=800.0)
    ap.add_argument("--variability", default="typical", help="'typical' or 'none'")
    ap.add_argument("--vowel-time", type=float, default=0.35, help="duration of each vowel, s (default 0.35)")
    ap.add_argument("--consonant", type=float, default=0.1, help="consonant (abduction) duration, s (default 0.1)")
    ap.add_argument("--ramp", type=float, default=0.03, help="gesture ramps, s (default 0.03)")
    ap.add_argument("--pca", type=float, default=0.3, help="PCA activation during the consonant (default 0.3)")
    ap.add_argument("--skip", type=float, default=0.15, help="initial s left out of the analysis (onset from rest)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="two seeds, no mechanism")
    args = ap.parse_args(argv)
    if args.seeds < 1:
        ap.error("--seeds must be >= 1")
    mechs = list(MECHANISMS) if args.mechanisms == "all" else [m.strip() for m in args.mechanisms.split(",")]
    unknown = [m for m in mechs if m not in MECHANISMS]
    if unknown:
        ap.error(f"--mechanisms: unknown {unknown}; known: {list(MECHANISMS)}")
    if args.quick:
        mechs = ["none"]
    seeds = range(2 if args.quick else args.seeds)
    vcv = VCV(vowel_time=args.vowel_time, consonant=args.consonant, ramp=args.ramp, pca=args.pca, ps=args.ps,
              vowel=args.vowel, skip=args.skip)
    runs = run_study(list(STRATEGIES), mechs, seeds, vcv, None if args.variability == "none" else args.variability,
                     workers=args.workers)
    args.out.mkdir(parents=True, exist_ok=True)
    rff_output.write_cycles_csv(runs, args.out / "rff_cycles.csv", MEASURES)
    summary = summarise(runs)
    rff_output.write_summary_csv(summary, args.out / "rff_summary.csv")
    agree = agreement(runs)
    rff_output.write_agreement_csv(agree, args.out / "rff_agreement.csv")
    print("\n".join(rff_output.table_lines(summary) + rff_output.error_lines(runs, MEASURES)
                    + rff_output.agreement_lines(agree)))
    rff_output.plot(summary, args.out / "rff.png", f"model /{args.vowel}h{args.vowel}/, variability "
                    f"{args.variability}, {len(seeds)} seeds; filled: glottal area, open: acoustic (typical "
                    "speakers: ON1 > 0)", MEASURES)
    print(f"wrote {args.out}/rff_cycles.csv, rff_summary.csv, rff_agreement.csv, rff.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
