"""Reproduce the paper's Table 3: sets I, II, III over the ten vowels at 800 Pa.

Every run: constant activation (Table 2 set), lung pressure 800 Pa with the 40 ms
onset ramp, vowel of Story (2008), noise off, 0.6 s; measures over the last 200 ms
(docs/model.md §10). Per vowel and set the script records every Table 3 measure:

* strain [%], VP distance [% of the zero-activation rest x02], A_MGO,rest = L_g x02
  [mm²] (D19: the TBCM membranous area at its rest position, L_g = 16 mm (1 + strain)),
  A_PGO [mm²] -- means over the analysis window (as in the reference phonation.csv);
* f0 (M1 on A_g) [Hz], OQ, ClQ [%], AC and DC flow [mL/s], MFDR [L/s²], H1-H2 [dB],
  SPL "at the lips" (M11) [dB], L/H ratio (M12) [dB].

It writes ``table3_per_vowel.csv`` (one row per set and vowel, with the REF per-vowel
values of set I from docs/model.md §11.2), ``table3_summary.csv`` (mean and sample SD over
the vowels next to the REF ten-vowel statistics and the paper's Table 3), and
``table3.png`` (one panel per measure) plus ``table3_vowels_setI.png`` (per-vowel
values of set I against REF). A text table is printed.

Usage::

    python scripts/table3.py [--out outputs/table3] [--workers N] [--quick]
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
from larynx_env.constants import TABLE
from larynx_env.posture import rest_x02
from larynx_env.presets import ACTIVATION_SETS as SETS
from larynx_env.vocal_tracts import TABLE3_VOWELS

from .tables import mean_sd, mean_sd_text, report_failed, run_rows, write_rows_csv

IPA = {"AE": "æ", "V": "ʌ", "A": "ɑ", "e": "e", "E": "ɛ", "I": "ɪ", "i": "i", "o": "o", "u": "u", "U": "ʊ"}

#: (key, label, unit) of the Table 3 rows
MEASURES = [
    ("strain_pct", "Strain", "%"),
    ("vp_distance_pct", "VP distance", "%"),
    ("a_mgo_rest_mm2", "A_MGO (rest, L_g x02)", "mm²"),
    ("a_pgo_mm2", "A_PGO", "mm²"),
    ("f0", "f0 (M1 on A_g)", "Hz"),
    ("oq", "OQ", "%"),
    ("clq", "ClQ", "%"),
    ("ac_flow", "AC flow", "mL/s"),
    ("dc_flow", "DC flow", "mL/s"),
    ("mfdr", "MFDR", "L/s²"),
    ("h1h2", "H1-H2", "dB"),
    ("spl", "SPL (at the lips)", "dB"),
    ("lh_ratio", "L/H ratio", "dB"),
]
EXTRA = ["f0_flow", "sq", "hrf", "naq", "spl_far", "psub_mean", "periodic", "n_cycles_valid"]

#: paper Table 3: mean (SD) over the ten vowels (posture rows: single values)
PAPER = {
    "strain_pct": {"I": (-9.5, None), "II": (-11.3, None), "III": (-10.3, None)},
    "vp_distance_pct": {"I": (5.3, None), "II": (6.0, None), "III": (6.3, None)},
    "a_mgo_rest_mm2": {"I": (0.8, None), "II": (0.9, None), "III": (1.0, None)},
    "a_pgo_mm2": {"I": (1.4, None), "II": (3.0, None), "III": (1.1, None)},
    "f0": {"I": (116.4, 4.7), "II": (105.1, 4.4), "III": (115.1, 3.7)},
    "oq": {"I": (81.7, 7.6), "II": (98.6, 3.8), "III": (79.7, 11.7)},
    "clq": {"I": (24.0, 8.5), "II": (33.9, 5.9), "III": (25.5, 8.4)},
    "ac_flow": {"I": (395.2, 34.1), "II": (367.6, 35.0), "III": (372.2, 28.1)},
    "dc_flow": {"I": (11.1, 1.1), "II": (65.6, 1.7), "III": (6.1, 1.0)},
    "mfdr": {"I": (710.6, 146.9), "II": (375.7, 92.7), "III": (648.4, 133.2)},
    "h1h2": {"I": (12.9, 1.5), "II": (12.7, 1.1), "III": (12.2, 1.4)},
    "spl": {"I": (84.9, 3.5), "II": (77.2, 3.5), "III": (84.5, 3.4)},
    "lh_ratio": {"I": (31.0, 14.1), "II": (41.4, 4.7), "III": (31.7, 14.1)},
}
#: REF (authors' code / docs/model.md equations) ten-vowel statistics, docs/model.md §11.2;
#: posture rows are the steady-state REF posture values (D19)
REF10 = {
    "strain_pct": {"I": (-9.95, None), "II": (-11.56, None), "III": (-10.52, None)},
    "vp_distance_pct": {"I": (5.20, None), "II": (4.97, None), "III": (6.17, None)},
    "a_mgo_rest_mm2": {"I": (3.08, None), "II": (2.88, None), "III": (3.63, None)},
    "a_pgo_mm2": {"I": (1.49, None), "II": (2.77, None), "III": (1.09, None)},
    "f0": {"I": (126.7, 6.3), "II": (115.7, 5.5), "III": (124.3, 4.8)},
    "oq": {"I": (93.2, 4.9), "II": (96.3, 4.2), "III": (91.4, 5.4)},
    "clq": {"I": (26.6, 6.0), "II": (25.4, 3.8), "III": (25.8, 5.5)},
    "ac_flow": {"I": (431.3, 39.1), "II": (398.4, 42.4), "III": (393.0, 27.6)},
    "dc_flow": {"I": (1.8, 5.0), "II": (34.9, 7.3), "III": (1.5, 2.9)},
    "mfdr": {"I": (746.8, 186.4), "II": (473.5, 116.8), "III": (640.7, 144.1)},
    "h1h2": {"I": (12.6, 1.5), "II": (12.7, 1.7), "III": (12.0, 1.6)},
    "spl": {"I": (121.5, 3.1), "II": (116.8, 3.6), "III": (120.7, 3.2)},
    "lh_ratio": {"I": (48.4, 5.7), "II": (48.8, 4.4), "III": (47.4, 7.2)},
}
#: REF per-vowel values of set I (f0, OQ, AC, DC, MFDR, H1-H2, SPL), docs/model.md §11.2
REF_I_VOWELS_KEYS = ("f0", "oq", "ac_flow", "dc_flow", "mfdr", "h1h2", "spl")
REF_I_VOWELS = {
    "AE": (134.45, 91.9, 458.9, -5.22, 970.1, 12.65, 120.61),
    "V": (121.82, 99.2, 360.5, 0.76, 609.5, 12.11, 123.43),
    "A": (123.53, 96.9, 402.9, -1.52, 604.5, 13.34, 117.99),
    "e": (133.64, 89.1, 479.4, 3.39, 1007.0, 10.83, 121.85),
    "E": (132.43, 90.8, 468.3, -4.78, 919.6, 11.94, 124.22),
    "I": (127.09, 100.0, 428.4, 4.10, 798.0, 11.53, 118.65),
    "i": (127.46, 86.3, 456.2, 9.93, 708.7, 15.68, 116.87),
    "o": (127.09, 89.0, 446.4, 1.20, 729.4, 11.20, 126.57),
    "u": (113.37, 98.1, 379.6, 8.85, 398.4, 14.58, 121.03),
    "U": (125.64, 90.3, 432.4, 1.52, 722.9, 12.05, 123.86),
}


def run_case(set_name: str, vowel: str, ps: float, duration: float, noise: bool, seed) -> dict:
    """One simulation and its Table 3 measures (executed in a worker process)."""
    t0 = time.perf_counter()
    row = {"set": set_name, "vowel": vowel, "ipa": IPA.get(vowel, vowel), "ps": ps}
    try:
        r = larynx_env.simulate(list(SETS[set_name]), ps=ps, vowel=vowel, duration=duration,
                                noise=noise, seed=seed)
    except larynx_env.SimulationError as exc:
        row.update({k: math.nan for k, _, _ in MEASURES}, error=str(exc))
        return row
    m = r.measures()
    n_win = min(r.t.size, int(round(0.2 * r.fs)))
    w = slice(r.t.size - n_win, None)
    strain = float(np.mean(r.strain[w]))
    x02 = float(np.mean(r.x02[w]))
    row.update(
        strain_pct=100.0 * strain,
        vp_distance_pct=100.0 * x02 / rest_x02(),
        a_mgo_rest_mm2=1e6 * TABLE["L0_male"] * (1.0 + strain) * x02,
        a_pgo_mm2=1e6 * float(np.mean(r.a_pgo[w])),
        psub_mean=float(np.mean(r.psub[w])),
        wall_s=time.perf_counter() - t0,
    )
    for k in ("f0", "oq", "clq", "ac_flow", "dc_flow", "mfdr", "h1h2", "spl", "lh_ratio",
              "f0_flow", "sq", "hrf", "naq", "spl_far", "periodic", "n_cycles_valid"):
        row[k] = m[k]
    return row


def summarize(rows: list[dict], vowels) -> list[dict]:
    out = []
    for key, label, unit in MEASURES:
        for s in SETS:
            vals = [r[key] for r in rows if r["set"] == s]
            if not vals:
                continue
            mean, sd, n = mean_sd(vals)
            ref = REF10.get(key, {}).get(s, (None, None))
            pap = PAPER.get(key, {}).get(s, (None, None))
            out.append({"measure": key, "label": label, "unit": unit, "set": s,
                        "n": n,
                        "mean": mean, "sd": sd,
                        "ref_mean": ref[0], "ref_sd": ref[1],
                        "paper_mean": pap[0], "paper_sd": pap[1],
                        "diff_vs_ref": (mean - ref[0]) if ref[0] is not None else None,
                        "diff_vs_paper": (mean - pap[0]) if pap[0] is not None else None})
    return out


def print_tables(rows: list[dict], summary: list[dict], vowels) -> None:
    nd = {"strain_pct": 2, "vp_distance_pct": 2, "a_mgo_rest_mm2": 2, "a_pgo_mm2": 2, "f0": 1}
    print(f"\nTable 3 — mean (SD) over {len(vowels)} vowels [{' '.join(IPA.get(v, v) for v in vowels)}], "
          f"ours | REF (docs/model.md §11.2) | paper")
    hdr = f"{'measure':<24}{'unit':<6}" + "".join(f"{'a_' + s + ' ours':>17}{'REF':>15}{'paper':>15}" for s in SETS)
    print(hdr)
    print("-" * len(hdr))
    for key, label, unit in MEASURES:
        line = f"{label:<24}{unit:<6}"
        for s in SETS:
            e = next((x for x in summary if x["measure"] == key and x["set"] == s), None)
            if e is None:
                line += f"{'':>17}{'':>15}{'':>15}"
                continue
            d = nd.get(key, 1)
            line += f"{mean_sd_text(e['mean'], e['sd'], d):>17}{mean_sd_text(e['ref_mean'], e['ref_sd'], d):>15}" \
                    f"{mean_sd_text(e['paper_mean'], e['paper_sd'], 1):>15}"
        print(line)
    print("\nPer vowel, set I: ours / REF (f0 Hz, OQ %, AC mL/s, DC mL/s, MFDR L/s², H1-H2 dB, SPL dB)")
    for r in rows:
        if r["set"] != "I":
            continue
        ref = REF_I_VOWELS.get(r["vowel"])
        cells = []
        for j, k in enumerate(REF_I_VOWELS_KEYS):
            ours = r[k]
            cells.append(f"{ours:8.2f}/{ref[j]:<8.2f}" if ref else f"{ours:8.2f}")
        print(f"  {r['ipa']:<3}" + " ".join(cells))


def plot_summary(summary: list[dict], path: Path, vowels) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(MEASURES)
    ncol = 5
    nrow = int(math.ceil(n / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.3 * ncol, 2.8 * nrow), constrained_layout=True)
    axes = axes.ravel()
    x = np.arange(len(SETS))
    wbar = 0.27
    for ax, (key, label, unit) in zip(axes, MEASURES):
        for j, (src, col, name) in enumerate((("", "C0", "ours"), ("ref_", "C1", "REF"),
                                              ("paper_", "C2", "paper"))):
            means, sds = [], []
            for s in SETS:
                e = next((x for x in summary if x["measure"] == key and x["set"] == s), None)
                m = e[src + "mean"] if e else None
                sd = e[src + "sd"] if e else None
                means.append(np.nan if m is None else m)
                sds.append(0.0 if sd is None or not np.isfinite(sd) else sd)
            ax.bar(x + (j - 1) * wbar, means, wbar, yerr=sds, color=col, label=name, capsize=2)
        ax.set_xticks(x, [f"a_{s}" for s in SETS])
        ax.set_title(f"{label} [{unit}]", fontsize=9)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.tick_params(labelsize=8)
    for ax in axes[n:]:
        ax.axis("off")
    handles, labs = axes[0].get_legend_handles_labels()
    (axes[n] if n < axes.size else fig).legend(handles, labs, loc="center", fontsize=10,
                                               title="mean ± SD over vowels")
    fig.suptitle(f"Table 3: mean (SD) over {len(vowels)} vowels, 800 Pa, last 200 ms of 0.6 s, "
                 "noise off — ours vs REF (docs/model.md §11.2) vs paper", fontsize=10)
    fig.savefig(str(path), dpi=110)
    plt.close(fig)


def plot_vowels_set_i(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rs = [r for r in rows if r["set"] == "I" and r["vowel"] in REF_I_VOWELS]
    labels = {k: (lab, u) for k, lab, u in MEASURES}
    fig, axes = plt.subplots(2, 4, figsize=(13, 6.4), constrained_layout=True)
    axes = axes.ravel()
    axes[-1].axis("off")
    for j, (ax, k) in enumerate(zip(axes, REF_I_VOWELS_KEYS)):
        ref = np.array([REF_I_VOWELS[r["vowel"]][j] for r in rs])
        ours = np.array([r[k] for r in rs], dtype=float)
        ax.plot(ref, ours, "o", ms=4)
        for rv, ov, r in zip(ref, ours, rs):
            ax.annotate(r["ipa"], (rv, ov), fontsize=7, xytext=(2, 2), textcoords="offset points")
        lo = np.nanmin(np.r_[ref, ours]) if ref.size else 0.0
        hi = np.nanmax(np.r_[ref, ours]) if ref.size else 1.0
        pad = 0.05 * (hi - lo + 1e-9)
        ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], "k--", lw=0.6)
        ax.set_title(f"{labels[k][0]} [{labels[k][1]}]", fontsize=9)
        ax.set_xlabel("REF", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0].set_ylabel("ours")
    axes[4].set_ylabel("ours")
    fig.suptitle("Set I per vowel: ours vs REF (docs/model.md §11.2)", fontsize=10)
    fig.savefig(str(path), dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("outputs/table3"), help="output directory")
    ap.add_argument("--quick", action="store_true", help="tiny version (2 vowels, one worker)")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default os.cpu_count())")
    ap.add_argument("--ps", type=float, default=800.0, help="lung pressure, Pa (default 800)")
    ap.add_argument("--duration", type=float, default=0.6, help="simulated time per run, s (default 0.6)")
    ap.add_argument("--noise", action="store_true", help="aspiration noise on (default off, as REF)")
    ap.add_argument("--seed", type=int, default=0, help="noise seed (with --noise)")
    args = ap.parse_args(argv)

    vowels = ("i", "A") if args.quick else TABLE3_VOWELS
    workers = args.workers if args.workers is not None else (1 if args.quick else (os.cpu_count() or 1))
    if workers < 1:
        ap.error("--workers must be >= 1")
    args.out.mkdir(parents=True, exist_ok=True)
    cases = [(s, v) for s in SETS for v in vowels]
    t0 = time.perf_counter()
    rows = run_rows(run_case, [(s, v, args.ps, args.duration, args.noise, args.seed) for s, v in cases], workers,
                    "table3")
    for r in rows:
        if r["set"] == "I" and r["vowel"] in REF_I_VOWELS:
            for j, k in enumerate(REF_I_VOWELS_KEYS):
                r[f"ref_{k}"] = REF_I_VOWELS[r["vowel"]][j]
    summary = summarize(rows, vowels)
    write_rows_csv(args.out / "table3_per_vowel.csv", rows)
    write_rows_csv(args.out / "table3_summary.csv", summary)
    plot_summary(summary, args.out / "table3.png", vowels)
    plot_vowels_set_i(rows, args.out / "table3_vowels_setI.png")
    print_tables(rows, summary, vowels)
    report_failed(rows)
    print(f"\n{len(rows)} runs in {time.perf_counter() - t0:.1f} s with {workers} worker(s); "
          f"outputs in {args.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
