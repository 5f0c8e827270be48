"""Reproduce the f0 maps of the paper's Fig. 7 (CT × TA, LCA = IA = 0.5, PCA = 0).

For each lung pressure (800, 1400, 2000 Pa) and tract (vowels æ i ɑ u o e of Story
2008 and the non-interactive 30 cm² tubes), an 11 × 11 grid a_CT, a_TA ∈ {0, 0.1, …, 1}
is simulated for 0.6 s (noise off, 40 ms onset ramp); f0 is (M1) on A_g over the last
200 ms, NaN (blank) where not periodic. Runs are spread over all cores
(a process pool whose workers end with it: larynx_env.workers.worker_pool).

Outputs in ``--out``: ``fig7_maps.csv`` (one row per case), ``fig7_maps.png`` (heat map
with iso-frequency contours per vowel and pressure; abscissa a_CT, ordinate a_TA as in
the paper), ``fig7_ref_comparison.csv`` (the REF cells of docs/model.md §11.3: /ɑ/ and the
non-interactive case at 800 and 2000 Pa) and a printed comparison (max |Δf0| over the
cells periodic in both, and periodicity agreement).

Usage::

    python scripts/fig7_maps.py [--out outputs/fig7_maps] [--workers N] [--quick]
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

from .tables import run_rows, write_rows_csv

VOWELS = ("AE", "i", "A", "u", "o", "e", "none")
IPA = {"AE": "/æ/", "i": "/i/", "A": "/ɑ/", "u": "/u/", "o": "/o/", "e": "/e/", "none": "non-interactive"}
PRESSURES = (800.0, 1400.0, 2000.0)
LEVELS = tuple(k / 10 for k in range(11))

_N = None
#: REF f0 maps of docs/model.md §11.3: rows a_CT, columns a_TA = 0, 0.2, ..., 1.0 (None = not periodic)
REF_LEVELS = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
REF_MAPS = {
    ("A", 800.0): [
        [_N, _N, 71.4, 72.9, 72.9, 69.2],
        [_N, 173.6, 159.8, 110.2, 76.8, 73.7],
        [_N, 222.7, 212.0, 173.6, 158.1, 133.6],
        [_N, 256.4, 239.7, 230.9, 217.2, 191.7],
        [_N, 280.9, 257.9, _N, 257.9, 239.7],
        [_N, 302.1, 267.3, _N, _N, _N]],
    ("A", 2000.0): [
        [_N, _N, 98.7, 95.2, 33.7, 32.2],
        [180.0, 196.9, 182.2, 133.6, 105.0, 101.4],
        [210.0, 245.0, 227.3, 208.0, 193.4, 170.3],
        [_N, 277.4, 260.9, 237.1, 226.2, 211.0],
        [_N, 304.1, 290.1, 259.4, 243.6, 234.6],
        [_N, 324.3, 312.8, 264.1, 254.9, 247.8]],
    ("none", 800.0): [
        [94.0, _N, _N, 72.8, 71.1, 35.6],
        [_N, 148.0, 138.2, 106.5, 77.8, 71.5],
        [_N, 183.0, 190.1, 169.0, 150.5, 127.8],
        [_N, 212.0, 222.7, 230.9, 216.2, 186.9],
        [_N, 235.8, 246.4, _N, _N, _N],
        [_N, 256.4, 298.0, _N, _N, _N]],
    ("none", 2000.0): [
        [133.6, _N, _N, 51.2, 49.1, 45.6],
        [195.1, 170.3, 161.5, 132.8, 54.1, 48.9],
        [241.0, 205.1, 199.5, 186.9, 172.3, 155.3],
        [268.9, 229.7, 229.7, 215.1, 203.2, 190.9],
        [_N, 252.0, 254.9, 238.4, 225.0, 215.1],
        [_N, 270.6, 277.4, 250.6, 239.7, 228.5]],
}


def run_row(vowel: str, ps: float, ct: float, tas, duration: float) -> list[dict]:
    """Simulate one a_CT row of a map (executed in a worker process)."""
    rows = []
    for ta in tas:
        t0 = time.perf_counter()
        row = {"vowel": vowel, "ps_Pa": ps, "a_CT": ct, "a_TA": ta, "a_LCA": 0.5, "a_IA": 0.5, "a_PCA": 0.0}
        try:
            r = larynx_env.simulate([0.5, 0.5, 0.0, ct, ta], ps=ps, vowel=vowel, duration=duration, noise=False)
            m = r.measures()
            n_win = min(r.t.size, int(round(0.2 * r.fs)))
            row.update(f0_Hz=m["f0"] if m["periodic"] else math.nan, periodic=bool(m["periodic"]),
                       f0_flow_Hz=m["f0_flow"],
                       ag_ptp_mm2=1e6 * float(np.ptp(r.ag[-n_win:])),
                       am_ptp_mm2=1e6 * float(np.ptp(r.am[-n_win:])),
                       ag_mean_mm2=1e6 * float(np.mean(r.ag[-n_win:])),
                       spl_dB=m["spl"], strain=float(r.strain[-1]), error="")
        except larynx_env.SimulationError as exc:
            row.update(f0_Hz=math.nan, periodic=False, f0_flow_Hz=math.nan, ag_ptp_mm2=math.nan,
                       am_ptp_mm2=math.nan, ag_mean_mm2=math.nan, spl_dB=math.nan, strain=math.nan,
                       error=str(exc))
        row["wall_s"] = time.perf_counter() - t0
        rows.append(row)
    return rows


def _key(x: float) -> int:
    return int(round(10 * x))


def compare_with_ref(rows: list[dict]) -> tuple[list[dict], list[str]]:
    """Cell-by-cell comparison with REF_MAPS over the cells that were simulated."""
    by = {(r["vowel"], r["ps_Pa"], _key(r["a_CT"]), _key(r["a_TA"])): r for r in rows}
    out, lines = [], []
    for (vowel, ps), grid in REF_MAPS.items():
        devs, agree, total, disagree = [], 0, 0, []
        for i, ct in enumerate(REF_LEVELS):
            for j, ta in enumerate(REF_LEVELS):
                r = by.get((vowel, ps, _key(ct), _key(ta)))
                if r is None:
                    continue
                ref = grid[i][j]
                ours = r["f0_Hz"]
                ours_p = bool(np.isfinite(ours))
                ref_p = ref is not None
                total += 1
                agree += ours_p == ref_p
                d = (ours - ref) if (ours_p and ref_p) else math.nan
                if ours_p and ref_p:
                    devs.append(abs(d))
                if ours_p != ref_p:
                    disagree.append(f"CT {ct:.1f}/TA {ta:.1f}: ours {'—' if not ours_p else f'{ours:.1f}'}, "
                                    f"REF {'—' if not ref_p else f'{ref:.1f}'}")
                out.append({"vowel": vowel, "ps_Pa": ps, "a_CT": ct, "a_TA": ta,
                            "f0_ours_Hz": ours, "f0_ref_Hz": math.nan if ref is None else ref,
                            "periodic_ours": ours_p, "periodic_ref": ref_p, "diff_Hz": d})
        if total == 0:
            continue
        mx = max(devs) if devs else math.nan
        rel = max((abs(o["diff_Hz"]) / o["f0_ref_Hz"] for o in out
                   if o["vowel"] == vowel and o["ps_Pa"] == ps and np.isfinite(o["diff_Hz"])), default=math.nan)
        lines.append(f"{IPA[vowel]:>16} {ps:6.0f} Pa: {total:2d} REF cells, periodicity agrees in "
                     f"{agree}/{total}; max |Δf0| = {mx:.2f} Hz (max rel {100 * rel:.2f} %) over "
                     f"{len(devs)} cells periodic in both")
        lines.extend(f"{'':>24}disagreement: {s}" for s in disagree)
    return out, lines


def plot_maps(rows: list[dict], path: Path, vowels, pressures, levels) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nv, npr = len(vowels), len(pressures)
    fig, axes = plt.subplots(nv, npr, figsize=(3.3 * npr + 1.2, 2.7 * nv), squeeze=False,
                             constrained_layout=True)
    lv = np.array(levels)
    idx = {_key(x): i for i, x in enumerate(levels)}
    vmin, vmax = 50.0, 350.0
    im = None
    for a, v in enumerate(vowels):
        for b, ps in enumerate(pressures):
            ax = axes[a, b]
            F = np.full((len(levels), len(levels)), np.nan)          # [TA index, CT index]
            for r in rows:
                if r["vowel"] == v and r["ps_Pa"] == ps:
                    F[idx[_key(r["a_TA"])], idx[_key(r["a_CT"])]] = r["f0_Hz"]
            im = ax.pcolormesh(lv, lv, np.ma.masked_invalid(F), shading="nearest", cmap="viridis",
                               vmin=vmin, vmax=vmax)
            if len(levels) >= 3 and np.sum(np.isfinite(F)) >= 4:
                Fc = np.ma.masked_invalid(F)
                try:
                    cs = ax.contour(lv, lv, Fc, levels=np.arange(50, 401, 50), colors="w", linewidths=0.7)
                    ax.clabel(cs, fontsize=6, fmt="%d")
                except (ValueError, TypeError):
                    pass
            h = 0.5 * (lv[1] - lv[0]) if lv.size > 1 else 0.05
            ax.set_xlim(lv[0] - h, lv[-1] + h)
            ax.set_ylim(lv[0] - h, lv[-1] + h)
            ax.set_aspect("equal")
            ax.tick_params(labelsize=7)
            if a == 0:
                ax.set_title(f"$P_s$ = {ps / 1000:.1f} kPa", fontsize=10)
            if b == 0:
                ax.set_ylabel(f"{IPA[v]}\n$a_{{TA}}$", fontsize=9)
            if a == nv - 1:
                ax.set_xlabel("$a_{CT}$", fontsize=9)
    cb = fig.colorbar(im, ax=axes, shrink=0.35, location="right")
    cb.set_label("f0 [Hz] (blank: not periodic)")
    fig.suptitle("f0 maps (M1 on $A_g$, last 200 ms of 0.6 s), $a_{LCA}=a_{IA}=0.5$, $a_{PCA}=0$", fontsize=11)
    fig.savefig(str(path), dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("outputs/fig7_maps"), help="output directory")
    ap.add_argument("--quick", action="store_true",
                    help="tiny version: /ɑ/ and non-interactive, 800 and 2000 Pa, a 3 × 3 grid")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default os.cpu_count())")
    ap.add_argument("--duration", type=float, default=0.6, help="simulated time per run, s (default 0.6)")
    ap.add_argument("--vowels", default=None, help="comma-separated subset of " + ",".join(VOWELS))
    ap.add_argument("--pressures", default=None, help="comma-separated lung pressures, Pa")
    args = ap.parse_args(argv)

    if args.quick:
        vowels, pressures, levels = ("A", "none"), (800.0, 2000.0), (0.2, 0.6, 1.0)
    else:
        vowels, pressures, levels = VOWELS, PRESSURES, LEVELS
    if args.vowels:
        vowels = tuple(v.strip() for v in args.vowels.split(",") if v.strip())
        bad = [v for v in vowels if v not in IPA]
        if bad:
            ap.error(f"--vowels: unknown {bad}; valid: {', '.join(VOWELS)}")
    if args.pressures:
        try:
            pressures = tuple(float(p) for p in args.pressures.split(","))
        except ValueError:
            ap.error(f"--pressures: expected comma-separated numbers, got {args.pressures!r}")
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    if workers < 1:
        ap.error("--workers must be >= 1")
    args.out.mkdir(parents=True, exist_ok=True)

    tasks = [(v, ps, ct) for v in vowels for ps in pressures for ct in levels]
    n_runs = len(tasks) * len(levels)
    t0 = time.perf_counter()
    map_rows = run_rows(run_row, [(v, ps, ct, levels, args.duration) for v, ps, ct in tasks], workers, "fig7",
                        runs_per_case=len(levels))
    rows = [r for row in map_rows for r in row]
    wall = time.perf_counter() - t0
    order = {v: i for i, v in enumerate(vowels)}
    rows.sort(key=lambda r: (order[r["vowel"]], r["ps_Pa"], r["a_CT"], r["a_TA"]))
    write_rows_csv(args.out / "fig7_maps.csv", rows)
    plot_maps(rows, args.out / "fig7_maps.png", vowels, pressures, levels)
    comp, lines = compare_with_ref(rows)
    write_rows_csv(args.out / "fig7_ref_comparison.csv", comp)

    print(f"\n{n_runs} runs in {wall:.1f} s with {workers} worker(s) "
          f"({wall / max(n_runs, 1) * workers * 1e3:.1f} ms per run and worker)")
    print("\nperiodic cells and f0 range per map:")
    for v in vowels:
        for ps in pressures:
            f = np.array([r["f0_Hz"] for r in rows if r["vowel"] == v and r["ps_Pa"] == ps])
            ok = np.isfinite(f)
            rng = f"{np.min(f[ok]):6.1f}-{np.max(f[ok]):6.1f} Hz" if ok.any() else "—"
            print(f"  {IPA[v]:>16} {ps:6.0f} Pa: {ok.sum():3d}/{f.size} periodic, f0 {rng}")
    err = [r for r in rows if r.get("error")]
    if err:
        print(f"  {len(err)} run(s) diverged: " + "; ".join(f"{r['vowel']} {r['ps_Pa']:.0f} CT {r['a_CT']} "
                                                        f"TA {r['a_TA']}" for r in err[:10]))
    print("\ncomparison with the REF maps of docs/model.md §11.3:")
    for line in lines or ["  (no REF cells among the simulated cases)"]:
        print(line)
    print(f"\noutputs in {args.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
