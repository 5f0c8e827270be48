"""Asymmetry study of the bilateral larynx (the kind of Parra et al. 2024).

Three parts, each a list of bilateral simulations (noise off, 0.6 s, measures over the last
200 ms; the other muscles at activation set I = [0.5, 0.5, 0, 0.1, 0.25]):

* ``ta``: left TA against right TA over ``--levels`` (all pairs);
* ``ct``: left CT against right CT over ``--levels``;
* ``lesions``: the intact larynx and each lesion of ``larynx_env.presets.LESIONS``.

Per case: f0 (Hz), SPL (dB), DC flow (mL/s), closure (fraction of the last 200 ms with
A_MGO = 0, minimum A_MGO in mm²), phase difference of the upper masses (degrees, positive:
left leads), the authors' AsP and AsA (%), and each side's strain and vocal-process
position. Outputs in ``--out``: ``asymmetry_<part>.csv`` and, for the sweeps,
``asymmetry_<part>.png`` (maps of f0, SPL, closed fraction and phase difference over
left × right activation; blank = not periodic).

Usage::

    python scripts/asymmetry.py [--out outputs/asymmetry] [--parts ta,ct,lesions]
        [--levels 0:1:0.1] [--model tbcm|atbcm] [--vowel A] [--ps 800] [--workers N] [--quick]
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

import numpy as np

from tqdm import tqdm

from ..presets import LESIONS
from .asymmetry import case_table, lesion_cases, run_cases, side_sweep
from .tables import write_rows_csv

PARTS = ("ta", "ct", "lesions")
MAPS = (("f0", "f0 (Hz)"), ("spl", "SPL (dB)"), ("closed_fraction", "closed fraction"),
        ("phase_lr", "phase L-R (deg)"))


def parse_levels(text: str) -> list[float]:
    """Activation levels from a comma list or an inclusive start:stop:step, each in [0, 1]."""
    s = text.strip()
    try:
        if ":" in s:
            a, b, c = (float(x) for x in s.split(":"))
            if c <= 0:
                raise ValueError
            vals = [round(a + k * c, 10) for k in range(int(math.floor((b - a) / c + 1e-9)) + 1)]
        else:
            vals = [float(x) for x in s.split(",")]
    except ValueError:
        raise SystemExit(f"--levels: expected a comma list or start:stop:step with step > 0, got {text!r}")
    if not vals or any(not 0.0 <= v <= 1.0 for v in vals):
        raise SystemExit(f"--levels: activation levels must lie in [0, 1], got {vals}")
    return vals


def plot_maps(rows: list[dict], muscle: str, levels: list[float], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = len(levels)
    fig, axes = plt.subplots(1, len(MAPS), figsize=(4.2 * len(MAPS), 3.6), constrained_layout=True)
    for ax, (key, title) in zip(axes, MAPS):
        z = np.full((n, n), np.nan)
        for r in rows:
            i, j = levels.index(r["value_right"]), levels.index(r["value_left"])
            periodic = r.get("periodic") is True
            v = r.get(key)
            if isinstance(v, (int, float)) and (periodic or key == "closed_fraction"):
                z[i, j] = float(v)
        lim = {}
        if key == "phase_lr" and np.isfinite(z).any():
            v = max(1e-6, float(np.nanmax(np.abs(z))))
            lim = {"vmin": -v, "vmax": v}                 # symmetric about 0: white = in phase
        h = 0.5 * (levels[-1] - levels[0]) / max(1, n - 1)      # cells centred on the levels
        ext = (levels[0] - h, levels[-1] + h, levels[0] - h, levels[-1] + h)
        im = ax.imshow(z, origin="lower", extent=ext, aspect="auto",
                       cmap="RdBu_r" if key == "phase_lr" else "viridis", interpolation="nearest", **lim)
        ax.set_xlabel(f"left a_{muscle}")
        ax.set_ylabel(f"right a_{muscle}")
        ax.set_title(title)
        fig.colorbar(im, ax=ax)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("outputs/asymmetry"), help="output directory")
    ap.add_argument("--parts", default=",".join(PARTS), help=f"comma list of {PARTS}")
    ap.add_argument("--levels", default="0:1:0.1", help="activation levels of the sweeps (default 0:1:0.1)")
    ap.add_argument("--model", default="tbcm", choices=("tbcm", "atbcm"))
    ap.add_argument("--vowel", default="A")
    ap.add_argument("--ps", type=float, default=800.0, help="lung pressure, Pa")
    ap.add_argument("--duration", type=float, default=0.6, help="simulated time per case, s")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--quick", action="store_true", help="3 levels, 0.3 s per case")
    args = ap.parse_args(argv)

    parts = [p.strip() for p in args.parts.split(",") if p.strip()]
    bad = [p for p in parts if p not in PARTS]
    if bad:
        ap.error(f"--parts: unknown {bad}; valid: {', '.join(PARTS)}")
    levels = [0.0, 0.5, 1.0] if args.quick else parse_levels(args.levels)
    duration = 0.3 if args.quick else args.duration
    kw = dict(ps=args.ps, vowel=args.vowel, duration=duration, model=args.model)
    args.out.mkdir(parents=True, exist_ok=True)
    for part in parts:
        if part == "lesions":
            cases = lesion_cases(["none", *LESIONS], **kw)
        else:
            cases = side_sweep(part.upper(), levels, **kw)
        rows = case_table(run_cases(cases, workers=args.workers,
                                    progress=lambda it, total: tqdm(it, total=total, desc=part, unit="case")))
        csv_path = args.out / f"asymmetry_{part}.csv"
        write_rows_csv(csv_path, rows)
        print(f"{part}: {len(rows)} cases -> {csv_path}")
        if part != "lesions":
            png = args.out / f"asymmetry_{part}.png"
            plot_maps(rows, part.upper(), levels, png)
            print(f"   maps -> {png}")
        else:
            for r in rows:
                print(f"   {r['label']:<20} f0 {r['f0']:7.1f} Hz  SPL {r['spl']:6.1f} dB  "
                      f"closed {r['closed_fraction']:.2f}  phase {r['phase_lr']:7.1f} deg  AsP {r['asp']:6.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
