"""Antagonistic co-activation study (the paper's Table 2/3 experiment) as a reusable tool.

Several activation sets that reach the same target with *different co-contraction
levels* are found, then each is simulated over vowels and its Table 3 measures are
reported side by side (mean (SD) over the vowels).

Targets (one kind at a time):

* posture: ``--vp-distance PCT`` and/or ``--strain PCT`` (steady state of the posture
  model, ``larynx_env.posture``, 1 s);
* phonation: ``--f0 HZ`` and/or ``--spl DB`` at lung pressure ``--ps`` on vowel
  ``--search-vowel`` (0.6 s noise-free runs of ``larynx_env.simulate``; f0 is (M1) of
  ``larynx_env.voice_measures`` and SPL its "at the lips" (M11) value, or ``spl_far`` with
  ``--spl-measure spl_far``).
* none (the default example): the paper's sets a_I, a_II, a_III (``larynx_env.presets.ACTIVATION_SETS``),
  whose postures are nearly equal (REF VP distance 5.20 / 4.97 / 6.17 %) but whose
  phonation differs (a_II: lowest SPL, highest DC flow). ``--activation`` adds or replaces
  sets by hand.

Search: activations are parametrised as (Add = LCA = IA, PCA, CT, TA). The co-contraction
of a set is c_CT/TA = min(CT, TA) and c_PCA/Add = min(PCA, Add); its *level* is their sum.
(1) A coarse grid (``--grid`` levels per activation) is evaluated; (2) ``--sets`` target
levels are spread over the level range of the grid points closest to the target; (3) from
the grid point best for each level, the target residuals (in units of the tolerances
``--tol-*``) plus a weak pull toward the level are minimised (posture: scipy
``least_squares`` with bounds and finite differences, steps 0.001 for the posture and
0.02 for the phonation measures); (4) sets
that reach the target (every residual within tolerance) and whose levels differ by at
least ``--min-separation`` are kept (extra levels are tried in the largest gaps).

Every set is then simulated over ``--vowels`` (default the ten of Table 3) at ``--ps``
(default 800 Pa), 0.6 s, noise off, measures over the last 200 ms; posture measures are
the steady state of the posture model (strain, VP distance, A_PGO and A_MGO,rest =
L_g x02, docs/model.md D19). Work is spread over ``--workers`` processes.

Outputs in ``--out`` (default ``outputs/cocontraction``): ``cocontraction_sets.csv``,
``cocontraction_per_vowel.csv``, ``cocontraction_summary.csv`` and ``cocontraction.png``.

    python scripts/cocontraction.py                       # sets I/II/III, ten vowels
    python scripts/cocontraction.py --vp-distance 5.2 --strain -10
    python scripts/cocontraction.py --f0 120 --spl 118 --ps 800
    python scripts/cocontraction.py --quick               # 2 vowels, fewer sets (tests)
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

import larynx_env
from larynx_env.clinical import sustained_vowel
from larynx_env.constants import TABLE
from larynx_env.presets import ACTIVATION_SETS
from larynx_env.vocal_tracts import TABLE3_VOWELS, canonical_vowel

from .tables import mean_sd, mean_sd_text, report_failed, run_rows, write_rows_csv

MUSCLES = ("LCA", "IA", "PCA", "CT", "TA")
IPA = {"AE": "æ", "V": "ʌ", "A": "ɑ", "e": "e", "E": "ɛ", "I": "ɪ", "i": "i", "o": "o", "u": "u", "U": "ʊ",
       "O": "ɔ", "none": "no-int."}
QUICK_VOWELS = ("i", "A")

#: (key, label, unit, group) of the Table 3 rows
MEASURES = [
    ("strain_pct", "Strain", "%", "posture"),
    ("vp_distance_pct", "VP distance", "%", "posture"),
    ("a_pgo_mm2", "A_PGO", "mm²", "posture"),
    ("a_mgo_rest_mm2", "A_MGO,rest (L_g x02)", "mm²", "posture"),
    ("f0", "f0", "Hz", "kinematic"),
    ("oq", "OQ", "%", "kinematic"),
    ("clq", "ClQ", "%", "kinematic"),
    ("ac_flow", "AC flow", "mL/s", "aerodynamic"),
    ("dc_flow", "DC flow", "mL/s", "aerodynamic"),
    ("mfdr", "MFDR", "L/s²", "aerodynamic"),
    ("h1h2", "H1-H2", "dB", "acoustic"),
    ("spl", "SPL (at the lips)", "dB", "acoustic"),
    ("lh_ratio", "L/H ratio", "dB", "acoustic"),
]
#: rows added by --clinical (Praat measures of a sustained vowel with physiological variability)
CLINICAL_MEASURES = [
    ("cpps", "CPPS", "dB", "clinical"),
    ("hnr", "HNR", "dB", "clinical"),
    ("jitter_local", "jitter (local)", "%", "clinical"),
    ("shimmer_local", "shimmer (local)", "%", "clinical"),
    ("distance_dose", "distance dose", "m", "clinical"),
]
POSTURE_KEYS = ("strain_pct", "vp_distance_pct", "a_pgo_mm2", "a_mgo_rest_mm2")
EXTRA_KEYS = ("f0_flow", "sq", "hrf", "naq", "spl_far", "periodic", "n_cycles_valid")


# ----------------------------------------------------------------------------- activations
def activation(x) -> tuple:
    """(LCA, IA, PCA, CT, TA) of the search parameters x = (Add, PCA, CT, TA)."""
    add, pca, ct, ta = (float(np.clip(v, 0.0, 1.0)) for v in x)
    return (add, add, pca, ct, ta)


def cocontraction(a) -> tuple[float, float, float]:
    """(min(CT, TA), min(PCA, Add), level = their sum) of an activation (LCA, IA, PCA, CT, TA)."""
    ct_ta = min(a[3], a[4])
    pca_add = min(a[2], 0.5 * (a[0] + a[1]))
    return float(ct_ta), float(pca_add), float(ct_ta + pca_add)


def fmt_act(a) -> str:
    return "[" + ", ".join(f"{v:.3f}" for v in a) + "]"


# ----------------------------------------------------------------------------- model evaluations
def posture_values(a, duration: float = 1.0) -> dict:
    """Steady-state posture measures of an activation."""
    p = larynx_env.posture(list(a), duration=duration)
    return {"strain_pct": 100.0 * p.strain, "vp_distance_pct": p.vp_distance_pct, "a_pgo_mm2": 1e6 * p.a_pgo,
            "a_mgo_rest_mm2": 1e6 * TABLE["L0_male"] * (1.0 + p.strain) * max(p.x02, 0.0)}


def phonation_values(a, ps: float, vowel: str, duration: float, spl_key: str) -> dict:
    """f0 (M1) and SPL of a short noise-free simulation (NaN when it fails)."""
    try:
        r = larynx_env.simulate(list(a), ps=ps, vowel=vowel, duration=duration, noise=False)
        m = larynx_env.voice_measures(r)
    except (larynx_env.SimulationError, ValueError):
        return {"f0": math.nan, "spl": math.nan}
    return {"f0": float(m["f0"]), "spl": float(m[spl_key])}


def evaluate_target(x, target: dict) -> tuple[np.ndarray, dict]:
    """Residuals (in tolerance units) and measured values of search point x for ``target``."""
    a = activation(x)
    res = []
    if target["kind"] == "posture":
        v = posture_values(a, target.get("posture_duration", 1.0))
        if target.get("vp") is not None:
            res.append((v["vp_distance_pct"] - target["vp"]) / target["tol_vp"])
        if target.get("strain") is not None:
            res.append((v["strain_pct"] - target["strain"]) / target["tol_strain"])
        vals = {"vp_distance_pct": v["vp_distance_pct"], "strain_pct": v["strain_pct"]}
    else:
        v = phonation_values(a, target["ps"], target["vowel"], target["duration"], target["spl_key"])
        if target.get("f0") is not None:
            f0 = v["f0"]
            st = 12.0 * math.log2(f0 / target["f0"]) if math.isfinite(f0) and f0 > 0 else 48.0
            res.append(st / target["tol_st"])
        if target.get("spl") is not None:
            s = v["spl"]
            d = s - target["spl"] if math.isfinite(s) else -60.0
            res.append(d / target["tol_db"])
        vals = {"f0": v["f0"], "spl": v["spl"]}
    return np.asarray(res, dtype=float), vals


def _grid_chunk(points, target):
    out = []
    for x in points:
        res, vals = evaluate_target(x, target)
        out.append((tuple(x), res.tolist(), vals))
    return out


class _Done(Exception):
    pass


def _refine(x0, level: float, target: dict, sep: float, max_evals: int):
    """Minimise the target residuals plus a weak pull of the co-contraction level toward ``level``."""
    from scipy.optimize import least_squares
    w = target.get("level_weight", 0.3)
    best = {"f": math.inf, "x": np.asarray(x0, float), "res": None, "vals": None}

    def parts(x):
        xc = np.clip(x, 0.0, 1.0)
        res, vals = evaluate_target(xc, target)
        lev = cocontraction(activation(xc))[2]
        r_lev = math.sqrt(w) * (lev - level) / sep
        f = float(np.sum(res ** 2) + r_lev ** 2)
        if f < best["f"]:
            best.update(f=f, x=xc.copy(), res=res, vals=vals)
        return xc, res, r_lev

    def stop_check(res, r_lev):
        # good enough: every residual within half its tolerance and the level within sep / 2
        if np.all(np.abs(res) <= 0.5) and abs(r_lev) <= math.sqrt(w) * 0.5:
            raise _Done

    n_evals = [0]
    phon = target["kind"] != "posture"

    def fun(x):
        n_evals[0] += 1
        if n_evals[0] > max_evals:
            raise _Done
        _, res, r_lev = parts(x)
        if phon:
            stop_check(res, r_lev)
        return np.append(res, r_lev)
    try:
        # finite-difference steps: small for the smooth posture model, larger for the phonation
        # measures (f0 of (M1) moves in steps of fs/lag)
        least_squares(fun, np.clip(np.asarray(x0, float), 0.0, 1.0), bounds=(0.0, 1.0),
                      diff_step=0.02 if phon else 1e-3, x_scale=0.1, max_nfev=max_evals, xtol=1e-6, ftol=1e-8)
    except _Done:
        pass
    a = activation(best["x"])
    res = best["res"] if best["res"] is not None else np.array([math.inf])
    return {"x": tuple(best["x"]), "activation": a, "res": np.asarray(res).tolist(), "vals": best["vals"],
            "level_target": level, "cocontraction": cocontraction(a), "evals": n_evals[0],
            "reached": bool(np.all(np.abs(res) <= 1.0))}


def search_sets(target: dict, n_sets: int, grid: int, sep: float, workers: int, max_evals: int) -> list[dict]:
    """Distinct activation sets reaching ``target`` with different co-contraction levels."""
    levels1 = np.linspace(0.0, 1.0, grid)
    pts = [(a, p, c, t) for a in levels1 for p in levels1 for c in levels1 for t in levels1]
    n_chunks = max(1, min(len(pts), 4 * max(1, workers)))
    chunks = [pts[i::n_chunks] for i in range(n_chunks)]
    t0 = time.perf_counter()
    res_chunks = run_rows(_grid_chunk, [(c, target) for c in chunks], workers, "grid", "chunk")
    grid_res = [r for ch in res_chunks for r in ch]
    X = np.array([g[0] for g in grid_res])
    E = np.array([float(np.sqrt(np.sum(np.square(g[1])))) for g in grid_res])
    E[~np.isfinite(E)] = np.inf
    lev = np.array([cocontraction(activation(x))[2] for x in X])
    order = np.argsort(E)
    n_best = max(4 * n_sets, int(0.05 * len(X)))
    best = order[:n_best]
    best = best[np.isfinite(E[best])]
    if best.size == 0:
        raise RuntimeError("no grid point gave a finite residual (the target may be unreachable)")
    lo, hi = float(np.min(lev[best])), float(np.max(lev[best]))
    if hi - lo < sep * (n_sets - 1):
        mid = 0.5 * (lo + hi)
        lo, hi = max(0.0, mid - 0.5 * sep * (n_sets - 1)), max(0.0, mid - 0.5 * sep * (n_sets - 1)) + sep * (n_sets - 1)
    print(f"grid: {len(X)} points in {time.perf_counter() - t0:.1f} s; best residual {E[order[0]]:.2f} "
          f"(tolerance units) at {fmt_act(activation(X[order[0]]))}; co-contraction levels of the "
          f"{best.size} closest points span {float(np.min(lev[best])):.2f}..{float(np.max(lev[best])):.2f}")

    half = max(sep, (hi - lo) / (2.0 * max(1, n_sets - 1)))

    def start_for(level):
        """The grid point closest to the target among those near ``level`` (else a weighted compromise)."""
        near = np.flatnonzero((np.abs(lev - level) <= half) & np.isfinite(E))
        if near.size:
            return tuple(X[near[np.argmin(E[near])]])
        score = E ** 2 + target.get("level_weight", 0.3) * ((lev - level) / sep) ** 2
        return tuple(X[int(np.argmin(score))])

    def run_levels(levels):
        args = [(start_for(L_), float(L_), target, sep, max_evals) for L_ in levels]
        return run_rows(_refine, args, workers, "refine", "set")

    found = run_levels(list(np.linspace(lo, hi, n_sets)))

    def select(cands):
        keep = []
        for c in sorted((c for c in cands if c["reached"]), key=lambda c: np.sum(np.square(c["res"]))):
            if all(abs(c["cocontraction"][2] - k["cocontraction"][2]) >= sep for k in keep):
                keep.append(c)
        return sorted(keep, key=lambda c: c["cocontraction"][2])

    chosen = select(found)
    tried = [c["level_target"] for c in found]
    for _ in range(3):
        if len(chosen) >= n_sets or not chosen:
            break
        # try extra levels in the largest gaps between the sets found (not at levels tried already);
        # levels above the highest one reached are given up (the bounds of [0, 1] stop them)
        have = sorted([min(lo, chosen[0]["cocontraction"][2])] + [c["cocontraction"][2] for c in chosen])
        gaps = sorted(((b - a, 0.5 * (a + b)) for a, b in zip(have, have[1:])), reverse=True)
        extra = [m for g, m in gaps if g >= 2 * sep and all(abs(m - t) >= 0.5 * sep for t in tried)]
        extra = extra[: n_sets - len(chosen)]
        if not extra:
            break
        tried += extra
        found += run_levels(extra)
        chosen = select(found)
        print(f"extra levels {', '.join(f'{v:.2f}' for v in extra)}: {len(chosen)} distinct set(s) now")
    missed = [c["level_target"] for c in found if not c["reached"]]
    if missed:
        print("levels not reached: " + ", ".join(f"{v:.2f}" for v in sorted(missed)))
    if len(chosen) > n_sets:
        idx = np.round(np.linspace(0, len(chosen) - 1, n_sets)).astype(int)
        chosen = [chosen[i] for i in idx]
    if not chosen:
        print("warning: no set reached the target within tolerance; reporting the closest ones")
        chosen = sorted(found, key=lambda c: np.sum(np.square(c["res"])))[:n_sets]
        chosen.sort(key=lambda c: c["cocontraction"][2])
    elif len(chosen) < n_sets:
        print(f"warning: only {len(chosen)} distinct set(s) (levels >= {sep} apart) reached the target")
    return chosen


# ----------------------------------------------------------------------------- vowel runs
def run_case(label: str, a, vowel: str, ps: float, duration: float, clinical=None) -> dict:
    """One noise-free simulation of set ``label`` on ``vowel`` and its Table 3 measures (worker).

    With ``clinical`` (a variability level, e.g. "typical") the row also gets the clinical
    measures (:func:`larynx_env.clinical.sustained_vowel`: 1.5 s with aspiration noise and
    that variability, seed 0, Praat over the last 1 s).
    """
    t0 = time.perf_counter()
    row = {"set": label, "vowel": vowel, "ipa": IPA.get(vowel, vowel), "ps": ps}
    try:
        r = larynx_env.simulate(list(a), ps=ps, vowel=vowel, duration=duration, noise=False)
        m = r.measures()
    except (larynx_env.SimulationError, ValueError) as exc:
        row.update({k: math.nan for k, *_ in MEASURES if k not in POSTURE_KEYS}, error=str(exc).replace("\n", " "))
        return row
    for k in ("f0", "oq", "clq", "ac_flow", "dc_flow", "mfdr", "h1h2", "spl", "lh_ratio") + EXTRA_KEYS:
        row[k] = m[k]
    if clinical is not None:
        try:
            row.update(sustained_vowel(list(a), ps=ps, vowel=vowel, variability=clinical))
        except (larynx_env.SimulationError, ValueError) as exc:
            row["clinical_error"] = str(exc).replace("\n", " ")
    row["wall_s"] = time.perf_counter() - t0
    return row


def summarize(sets: list[dict], rows: list[dict]) -> list[dict]:
    out = []
    for key, label, unit, group in MEASURES:
        for s in sets:
            if key in POSTURE_KEYS:
                mean, sd, n = s["posture"][key], math.nan, 1
            else:
                mean, sd, n = mean_sd([r.get(key) for r in rows if r["set"] == s["label"]])
            out.append({"measure": key, "label": label, "unit": unit, "group": group, "set": s["label"],
                        "mean": mean, "sd": sd, "n": n})
    return out


def print_table(sets, summary, vowels, ps) -> None:
    nd = {"strain_pct": 2, "vp_distance_pct": 2, "a_pgo_mm2": 2, "a_mgo_rest_mm2": 2, "jitter_local": 2,
          "shimmer_local": 2, "distance_dose": 3}
    w0, w = 28, 17
    print(f"\nCo-contraction study: mean (SD) over {len(vowels)} vowel(s) "
          f"[{' '.join(IPA.get(v, v) for v in vowels)}] at {ps:g} Pa (posture rows: steady state)")
    print(f"{'':<{w0}}" + "".join(f"{s['label']:>{w}}" for s in sets))
    print("-" * (w0 + w * len(sets)))
    for i, m in enumerate(MUSCLES):
        print(f"{'a_' + m:<{w0}}" + "".join(f"{s['activation'][i]:>{w}.3f}" for s in sets))
    for j, name in enumerate(("min(CT, TA)", "min(PCA, Add)", "co-contraction level")):
        print(f"{name:<{w0}}" + "".join(f"{s['cocontraction'][j]:>{w}.3f}" for s in sets))
    print("-" * (w0 + w * len(sets)))
    group = None
    for key, label, unit, g in MEASURES:
        if g != group:
            print(f"[{g}]")
            group = g
        line = f"  {label + ' [' + unit + ']':<{w0 - 2}}"
        for s in sets:
            e = next(x for x in summary if x["measure"] == key and x["set"] == s["label"])
            line += f"{mean_sd_text(e['mean'], e['sd'], nd.get(key, 1)):>{w}}"
        print(line)


def plot_summary(sets, summary, path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(MEASURES) + 1
    ncol = 5
    nrow = int(math.ceil(n / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.3 * ncol, 2.8 * nrow), constrained_layout=True)
    axes = axes.ravel()
    labels = [s["label"] for s in sets]
    x = np.arange(len(sets))
    # activations
    ax = axes[0]
    wb = 0.8 / len(MUSCLES)
    for i, m in enumerate(MUSCLES):
        ax.bar(x + (i - 2) * wb, [s["activation"][i] for s in sets], wb, label=m, color=f"C{i}")
    ax.plot(x, [s["cocontraction"][2] for s in sets], "k^-", ms=5, lw=1, label="co-contr. level")
    ax.set_xticks(x, labels, fontsize=8, rotation=30 if len(sets) > 3 else 0)
    ax.set_title("activations", fontsize=9)
    ax.legend(fontsize=6, ncol=2)
    groups = {"posture": "C7", "kinematic": "C0", "aerodynamic": "C2", "acoustic": "C3", "clinical": "C4"}
    for ax, (key, label, unit, g) in zip(axes[1:], MEASURES):
        es = [next(e for e in summary if e["measure"] == key and e["set"] == s["label"]) for s in sets]
        means = [e["mean"] for e in es]
        sds = [0.0 if not math.isfinite(e["sd"]) else e["sd"] for e in es]
        ax.bar(x, means, 0.6, yerr=sds, capsize=3, color=groups[g], alpha=0.85)
        finite = [m for m in means if math.isfinite(m)]
        if finite and g != "posture" and min(finite) > 0:
            lo, hi = min(m - s for m, s in zip(means, sds) if math.isfinite(m)), max(
                m + s for m, s in zip(means, sds) if math.isfinite(m))
            pad = 0.15 * (hi - lo + 1e-9)
            if lo - pad > 0.5 * hi:
                ax.set_ylim(lo - pad, hi + pad)
        ax.set_xticks(x, labels, fontsize=8, rotation=30 if len(sets) > 3 else 0)
        ax.set_title(f"{label} [{unit}]", fontsize=9)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.tick_params(labelsize=8)
    for ax in axes[n:]:
        ax.axis("off")
    fig.suptitle(title, fontsize=10)
    fig.savefig(str(path), dpi=110)
    plt.close(fig)


# ----------------------------------------------------------------------------- main
def parse_activation(text: str) -> tuple:
    try:
        a = tuple(float(v) for v in text.replace(";", ",").split(","))
    except ValueError:
        raise ValueError(f"--activation: expected 5 numbers LCA,IA,PCA,CT,TA in [0, 1], got {text!r}") from None
    if len(a) != 5 or not all(0.0 <= v <= 1.0 for v in a):
        raise ValueError(f"--activation: expected 5 numbers LCA,IA,PCA,CT,TA in [0, 1], got {text!r}")
    return a


def parse_vowels(text: str) -> tuple:
    out = []
    for v in text.split(","):
        v = v.strip()
        if not v:
            continue
        try:
            out.append(canonical_vowel(v))
        except ValueError as exc:
            raise ValueError(f"--vowels: {str(exc).removeprefix('vowel: ')}") from None
    if not out:
        raise ValueError("--vowels: give at least one vowel")
    return tuple(out)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_argument_group("target (one kind; none = the paper's sets I, II, III)")
    g.add_argument("--vp-distance", type=float, metavar="PCT", help="target VP distance, %% of the zero-activation rest")
    g.add_argument("--strain", type=float, metavar="PCT", help="target VF strain, %%")
    g.add_argument("--f0", type=float, metavar="HZ", help="target f0 (M1 on A_g), Hz")
    g.add_argument("--spl", type=float, metavar="DB", help="target SPL, dB (see --spl-measure)")
    g.add_argument("--activation", action="append", default=[], metavar="LCA,IA,PCA,CT,TA",
                   help="evaluate this activation set too (repeatable; without a target: only these sets)")
    s = p.add_argument_group("search")
    s.add_argument("--sets", type=int, default=None, help="number of activation sets to find (default 5; --quick 3)")
    s.add_argument("--grid", type=int, default=None,
                   help="grid levels per activation (default 6 posture / 4 phonation; --quick 4 / 3)")
    s.add_argument("--min-separation", type=float, default=0.05,
                   help="minimum difference of co-contraction levels between sets (default 0.05)")
    s.add_argument("--max-evals", type=int, default=None,
                   help="model evaluations per refinement (default 150 posture / 80 phonation; --quick 60 / 30)")
    s.add_argument("--tol-vp", type=float, default=0.25, help="VP distance tolerance, %% points (default 0.25)")
    s.add_argument("--tol-strain", type=float, default=0.25, help="strain tolerance, %% points (default 0.25)")
    s.add_argument("--tol-st", type=float, default=0.25, help="f0 tolerance, semitones (default 0.25)")
    s.add_argument("--tol-db", type=float, default=1.0, help="SPL tolerance, dB (default 1)")
    s.add_argument("--search-vowel", default="A", help="vowel of the phonation search runs (default A = /ɑ/)")
    s.add_argument("--spl-measure", choices=("spl", "spl_far"), default="spl",
                   help="SPL of the --spl target: at the lips (M11, as Table 3) or far field at 0.3 m")
    e = p.add_argument_group("evaluation")
    e.add_argument("--vowels", default=None, help="comma list (default the ten of Table 3; --quick i,A)")
    e.add_argument("--ps", type=float, default=800.0, help="lung pressure, Pa (default 800, as Table 3)")
    e.add_argument("--duration", type=float, default=0.6, help="simulated time per run, s (default 0.6)")
    e.add_argument("--clinical", nargs="?", const="typical", default=None, metavar="LEVEL",
                   help="also report Praat CPPS, HNR, jitter, shimmer and the distance dose of each set and vowel "
                        "(1.5 s runs with aspiration noise and physiological variability LEVEL, default typical; "
                        "slow: ~15 s per run)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default os.cpu_count())")
    p.add_argument("--quick", action="store_true", help="small version for tests: 2 vowels, 3 sets, coarse grid")
    p.add_argument("--out", type=Path, default=Path("outputs/cocontraction"), help="output directory")
    return p


def main(argv=None) -> int:
    p = build_parser()
    args = p.parse_args(argv)
    posture_target = args.vp_distance is not None or args.strain is not None
    phon_target = args.f0 is not None or args.spl is not None
    if posture_target and phon_target:
        p.error("give either a posture target (--vp-distance/--strain) or a phonation target (--f0/--spl), not both")
    if args.f0 is not None and not (30.0 <= args.f0 <= 1000.0):
        p.error(f"--f0: expected a frequency in [30, 1000] Hz, got {args.f0:g}")
    if not (0.0 <= args.ps <= 10000.0):
        p.error(f"--ps: expected a lung pressure in [0, 10000] Pa, got {args.ps:g}")
    if not args.duration > 0.25:
        p.error(f"--duration: must exceed 0.25 s (measures use the last 200 ms), got {args.duration:g}")
    for name in ("tol_vp", "tol_strain", "tol_st", "tol_db", "min_separation"):
        if not getattr(args, name) > 0:
            p.error(f"--{name.replace('_', '-')}: must be > 0")
    n_sets = args.sets if args.sets is not None else (3 if args.quick else 5)
    if n_sets < 1:
        p.error("--sets: must be >= 1")
    grid = args.grid if args.grid is not None else (
        (4 if args.quick else 6) if posture_target else (3 if args.quick else 4))
    if grid < 2:
        p.error("--grid: must be >= 2")
    max_evals = args.max_evals if args.max_evals is not None else (
        (60 if args.quick else 150) if posture_target else (30 if args.quick else 80))
    if max_evals < 1:
        p.error("--max-evals: must be >= 1")
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    if workers < 1:
        p.error("--workers: must be >= 1")
    try:
        vowels = parse_vowels(args.vowels) if args.vowels else (QUICK_VOWELS if args.quick else TABLE3_VOWELS)
        manual = [parse_activation(t) for t in args.activation]
        search_vowel = canonical_vowel(args.search_vowel)
    except ValueError as exc:
        p.error(str(exc) if str(exc).startswith("--") else f"--search-vowel: {exc}")

    # warm the compiled kernels in the parent: forked workers inherit them
    larynx_env.posture([0.5, 0.5, 0.0, 0.1, 0.25], duration=0.01)
    larynx_env.simulate([0.5, 0.5, 0.0, 0.1, 0.25], ps=800.0, duration=0.01, noise=False)
    t_start = time.perf_counter()
    args.out.mkdir(parents=True, exist_ok=True)

    sets: list[dict] = []
    if posture_target or phon_target:
        target = {"kind": "posture" if posture_target else "phonation", "vp": args.vp_distance,
                  "strain": args.strain, "f0": args.f0, "spl": args.spl, "tol_vp": args.tol_vp,
                  "tol_strain": args.tol_strain, "tol_st": args.tol_st, "tol_db": args.tol_db, "ps": args.ps,
                  "vowel": search_vowel, "duration": args.duration, "spl_key": args.spl_measure}
        if posture_target:
            parts = [(f"VP distance {args.vp_distance:g} %" if args.vp_distance is not None else ""),
                     (f"strain {args.strain:g} %" if args.strain is not None else "")]
            desc = ", ".join(x for x in parts if x)
        else:
            parts = [(f"f0 {args.f0:g} Hz" if args.f0 is not None else ""),
                     (f"{args.spl_measure} {args.spl:g} dB" if args.spl is not None else "")]
            desc = ", ".join(x for x in parts if x) + f" at {args.ps:g} Pa on /{IPA.get(search_vowel, search_vowel)}/"
        print(f"searching {n_sets} activation sets for target {desc} (grid {grid}^4, {workers} worker(s))")
        found = search_sets(target, n_sets, grid, args.min_separation, workers, max_evals)
        for k, c in enumerate(found, 1):
            sets.append({"label": f"c{k}", "activation": c["activation"], "reached": c["reached"],
                         "target_values": c["vals"], "residual": c["res"], "evals": c["evals"]})
        title_target = f"target {desc}"
    else:
        target = None
        title_target = "paper's sets I, II, III"
    if not sets and not manual:
        for name, a in ACTIVATION_SETS.items():
            sets.append({"label": f"a_{name}", "activation": tuple(float(v) for v in a)})
    for k, a in enumerate(manual, 1):
        sets.append({"label": f"m{k}", "activation": a})
    for s in sets:
        s["cocontraction"] = cocontraction(s["activation"])
        s["posture"] = posture_values(s["activation"])

    if args.clinical is not None:
        MEASURES.extend(CLINICAL_MEASURES)
    cases = [(s["label"], s["activation"], v, args.ps, args.duration, args.clinical) for s in sets for v in vowels]
    rows = run_rows(run_case, cases, workers, "vowels", "run")
    summary = summarize(sets, rows)

    # outputs
    set_rows = []
    for s in sets:
        r = {"set": s["label"], **{f"a_{m}": s["activation"][i] for i, m in enumerate(MUSCLES)},
             "cc_ct_ta": s["cocontraction"][0], "cc_pca_add": s["cocontraction"][1],
             "cc_level": s["cocontraction"][2], **s["posture"]}
        if "reached" in s:
            r["reached"] = s["reached"]
            r.update({f"search_{k}": v for k, v in (s["target_values"] or {}).items()})
            r["search_residual_max"] = float(np.max(np.abs(s["residual"])))
            r["search_evals"] = s["evals"]
        set_rows.append(r)
    write_rows_csv(args.out / "cocontraction_sets.csv", set_rows)
    write_rows_csv(args.out / "cocontraction_per_vowel.csv", rows)
    write_rows_csv(args.out / "cocontraction_summary.csv", summary)
    plot_summary(sets, summary, args.out / "cocontraction.png",
                 f"Co-contraction study ({title_target}): mean ± SD over {len(vowels)} vowel(s), "
                 f"{args.ps:g} Pa, {args.duration:g} s, noise off")
    print_table(sets, summary, vowels, args.ps)
    if target is not None:
        print("\nsearch results (values on the search run):")
        for s in sets:
            tv = ", ".join(f"{k} {v:.2f}" for k, v in (s["target_values"] or {}).items())
            print(f"  {s['label']}: {fmt_act(s['activation'])}  {tv}  "
                  f"{'reached' if s['reached'] else 'NOT reached'} (max residual "
                  f"{np.max(np.abs(s['residual'])):.2f} tol, {s['evals']} evaluations)")
    check_default(sets, summary)
    report_failed(rows)
    print(f"\n{len(rows)} vowel runs, {time.perf_counter() - t_start:.1f} s in total with {workers} worker(s); "
          f"outputs in {args.out}/")
    return 0


def check_default(sets, summary) -> None:
    """Qualitative checks of the paper's claims when sets a_I, a_II, a_III are present."""
    labels = [s["label"] for s in sets]
    if not all(f"a_{n}" in labels for n in ("I", "II", "III")):
        return

    def val(key, lab):
        return next(e["mean"] for e in summary if e["measure"] == key and e["set"] == lab)
    trio = ("a_I", "a_II", "a_III")
    vp = [val("vp_distance_pct", s) for s in trio]
    spl = {s: val("spl", s) for s in trio}
    dc = {s: val("dc_flow", s) for s in trio}
    mfdr = {s: val("mfdr", s) for s in trio}
    oq = {s: val("oq", s) for s in trio}

    def yes(b):
        return "yes" if b else "NO"
    print("\nchecks against the paper (Table 3 claims):")
    print(f"  posture nearly equal: VP distance {' / '.join(f'{v:.2f}' for v in vp)} % "
          f"(spread {max(vp) - min(vp):.2f} %-points; REF 5.20 / 4.97 / 6.17)")
    print(f"  a_II lowest SPL: {yes(min(spl, key=spl.get) == 'a_II')} "
          f"({' / '.join(f'{spl[s]:.1f}' for s in trio)} dB)")
    print(f"  a_II highest DC flow: {yes(max(dc, key=dc.get) == 'a_II')} "
          f"({' / '.join(f'{dc[s]:.1f}' for s in trio)} mL/s)")
    print(f"  a_II lowest MFDR: {yes(min(mfdr, key=mfdr.get) == 'a_II')} "
          f"({' / '.join(f'{mfdr[s]:.0f}' for s in trio)} L/s²)")
    print(f"  a_II largest OQ: {yes(max(oq, key=oq.get) == 'a_II')} "
          f"({' / '.join(f'{oq[s]:.1f}' for s in trio)} %)")


if __name__ == "__main__":
    sys.exit(main())
