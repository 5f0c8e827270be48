"""Reproduce the paper's Fig. 8: /hi-hi-hi-hi/ voicing–devoicing gestures.

Activation (docs/model.md S3, D22): a_LCA = a_IA = a_Add(t), four rectangular pulses of
250 ms on / 250 ms off after a 250 ms abducted lead-in (baseline a_Add = 0), 20 ms
linear ramps centred on the nominal edges, total 2.25 s; a_PCA = 0, a_TA = 0.2,
a_CT = 0.1; lung pressure 800 Pa (40 ms onset ramp), vowel /i/, aspiration noise on
with a fixed seed. One run per pulse peak (0.5, 0.6, 0.7).

Voicing is detected in 20 ms windows (hop 5 ms): a window is voiced when (M1) on A_g
returns an f0 and the membranous area oscillates (peak-to-peak > 0.1 mm²). For each
pulse the voice onset (centre of the first window of the first run of >= 3 voiced
windows after the pulse start) and offset (centre of the last voiced window before the
next pulse starts) are reported, to check claim D-2 (stronger adduction -> earlier
onset, longer phonation).

Outputs in ``--out``: ``fig8_gesture.png`` (rows a_Add, A_g, U_g, P_o and a wideband
spectrogram of P_o; one column per peak), ``fig8_signals.csv`` (signals decimated by
``--decimate`` with an anti-aliasing FIR filter), ``fig8_voicing.csv`` (onset/offset per
pulse) and a printed table.

Usage::

    python scripts/fig8_gesture.py [--out outputs/fig8_gesture] [--seed 0] [--quick]
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

from tqdm import tqdm

import larynx_env
from larynx_env.cli import plot_spectrogram
from larynx_env.measures import f0_autocov

FS = 44100.0
PEAKS = (0.5, 0.6, 0.7)
A_PCA, A_CT, A_TA = 0.0, 0.1, 0.2


def a_add_signal(t: np.ndarray, peak: float, n_pulses: int = 4, lead: float = 0.25, on: float = 0.25,
                 off: float = 0.25, ramp: float = 0.02, baseline: float = 0.0) -> np.ndarray:
    """Trapezoidal pulse train: ``n_pulses`` pulses of ``on`` s (at half height) every ``on + off`` s."""
    a = np.full_like(t, baseline, dtype=float)
    for k in range(n_pulses):
        t_on = lead + k * (on + off)
        t_off = t_on + on
        if ramp > 0:
            up = np.clip((t - (t_on - ramp / 2)) / ramp, 0.0, 1.0)
            down = np.clip(((t_off + ramp / 2) - t) / ramp, 0.0, 1.0)
            w = np.minimum(up, down)
        else:
            w = ((t >= t_on) & (t < t_off)).astype(float)
        a = np.maximum(a, baseline + (peak - baseline) * w)
    return a


def voiced_windows(ag: np.ndarray, am: np.ndarray, fs: float = FS, win: float = 0.02, hop: float = 0.005,
                   min_ptp: float = 1e-7):
    """Centre times (s, first sample at t = 1/fs), voiced flags and f0 of sliding windows."""
    nw, nh = int(round(win * fs)), int(round(hop * fs))
    starts = np.arange(0, ag.size - nw + 1, nh)
    centres = (starts + nw / 2 + 0.5) / fs
    voiced = np.zeros(starts.size, dtype=bool)
    f0 = np.full(starts.size, np.nan)
    for i, s in enumerate(starts):
        seg = ag[s:s + nw]
        if np.ptp(am[s:s + nw]) <= min_ptp:
            continue
        f = f0_autocov(seg, fs)
        if np.isfinite(f):
            voiced[i] = True
            f0[i] = f
    return centres, voiced, f0


def pulse_voicing(centres, voiced, f0, t_on: float, t_end: float, min_run: int = 3):
    """Onset and offset (s) of voicing within [t_on, t_end); NaN if none."""
    sel = np.flatnonzero((centres >= t_on) & (centres < t_end))
    if sel.size == 0:
        return math.nan, math.nan, math.nan
    v = voiced[sel]
    onset = math.nan
    run = 0
    for j, flag in enumerate(v):
        run = run + 1 if flag else 0
        if run >= min_run:
            onset = float(centres[sel[j - min_run + 1]])
            break
    if not math.isfinite(onset):
        return math.nan, math.nan, math.nan
    last = sel[np.flatnonzero(v)[-1]]
    offset = float(centres[last])
    inside = sel[(centres[sel] >= onset) & (centres[sel] <= offset) & voiced[sel]]
    return onset, offset, float(np.nanmean(f0[inside])) if inside.size else math.nan


def spl_between(po: np.ndarray, t0: float, t1: float, fs: float = FS) -> float:
    i0, i1 = int(round(t0 * fs)), int(round(t1 * fs))
    if i1 - i0 < 10:
        return math.nan
    x = po[i0:i1]
    return float(20 * np.log10(np.sqrt(np.mean(x * x)) / 2e-5))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("outputs/fig8_gesture"), help="output directory")
    ap.add_argument("--quick", action="store_true", help="tiny version: peak 0.6 only, two pulses")
    ap.add_argument("--peaks", default=None, help="comma-separated a_Add peaks (default 0.5,0.6,0.7)")
    ap.add_argument("--pulses", type=int, default=4, help="number of pulses (default 4)")
    ap.add_argument("--ramp", type=float, default=0.02, help="ramp duration, s (default 0.02)")
    ap.add_argument("--ps", type=float, default=800.0, help="lung pressure, Pa (default 800)")
    ap.add_argument("--vowel", default="i", help="vowel (default i)")
    ap.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    ap.add_argument("--no-noise", action="store_true", help="switch the aspiration noise off")
    ap.add_argument("--decimate", type=int, default=10, help="CSV decimation factor (default 10)")
    args = ap.parse_args(argv)

    peaks = (0.6,) if args.quick else PEAKS
    n_pulses = 2 if args.quick else args.pulses
    if args.peaks:
        try:
            peaks = tuple(float(p) for p in args.peaks.split(","))
        except ValueError:
            ap.error(f"--peaks: expected comma-separated numbers, got {args.peaks!r}")
    if n_pulses < 1:
        ap.error("--pulses must be >= 1")
    if not 0.0 <= args.ramp <= 0.1:
        ap.error("--ramp must be in [0, 0.1] s")
    lead, on, off = 0.25, 0.25, 0.25
    duration = lead + n_pulses * (on + off)
    n = int(round(duration * FS))
    t = np.arange(1, n + 1) / FS
    args.out.mkdir(parents=True, exist_ok=True)

    runs = {}
    t0 = time.perf_counter()
    for peak in tqdm(peaks, desc="fig8", unit="run"):
        a_add = a_add_signal(t, peak, n_pulses, lead, on, off, args.ramp)
        act = np.column_stack([a_add, a_add, np.full(n, A_PCA), np.full(n, A_CT), np.full(n, A_TA)])
        try:
            r = larynx_env.simulate(act, ps=args.ps, vowel=args.vowel, duration=duration,
                                    noise=not args.no_noise, seed=args.seed)
        except (ValueError, larynx_env.SimulationError) as exc:
            print(f"peak {peak}: {exc}", file=sys.stderr)
            return 1
        centres, voiced, f0 = voiced_windows(r.ag, r.am)
        runs[peak] = (a_add, r, centres, voiced, f0)
    wall = time.perf_counter() - t0

    # ------------------------------------------------------------ voicing per pulse
    vrows = []
    for peak, (a_add, r, centres, voiced, f0) in runs.items():
        for k in range(n_pulses):
            t_on = lead + k * (on + off)
            t_off = t_on + on
            t_end = t_on + on + off
            onset, offset, f0m = pulse_voicing(centres, voiced, f0, t_on, t_end)
            i0, i1 = int(round(t_on * FS)), int(round(t_end * FS))
            vrows.append({
                "peak": peak, "pulse": k + 1, "t_on_s": t_on, "t_off_s": t_off,
                "onset_s": onset, "offset_s": offset,
                "onset_latency_ms": 1e3 * (onset - t_on), "offset_lag_ms": 1e3 * (offset - t_off),
                "phonation_ms": 1e3 * (offset - onset), "f0_mean_Hz": f0m,
                "spl_voiced_dB": spl_between(r.po, onset, offset) if math.isfinite(onset) else math.nan,
                "a_pgo_min_mm2": 1e6 * float(np.min(r.a_pgo[i0:i1])),
                "ag_min_mm2": 1e6 * float(np.min(r.ag[i0:i1])),
            })
    with open(args.out / "fig8_voicing.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(vrows[0]))
        w.writeheader()
        w.writerows(vrows)

    # ------------------------------------------------------------ decimated signals
    from scipy import signal as sig
    q = max(1, int(args.decimate))
    cols = {"t_s": t[::q] if q > 1 else t}
    nd = cols["t_s"].size
    for peak, (a_add, r, *_rest) in runs.items():
        def dec(x):
            return (sig.decimate(x, q, ftype="fir", zero_phase=True) if q > 1 else x)[:nd]
        cols[f"a_add_{peak:g}"] = a_add[::q][:nd]
        cols[f"ag_mm2_{peak:g}"] = 1e6 * dec(r.ag)
        cols[f"a_pgo_mm2_{peak:g}"] = 1e6 * r.a_pgo[::q][:nd]
        cols[f"ug_mL_s_{peak:g}"] = 1e6 * dec(r.ug)
        cols[f"po_Pa_{peak:g}"] = dec(r.po)
    with open(args.out / "fig8_signals.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(list(cols))
        w.writerows(zip(*[np.round(c, 9) for c in cols.values()]))

    # ------------------------------------------------------------ figure
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ncol = len(runs)
    fig, axes = plt.subplots(5, ncol, figsize=(4.6 * ncol + 0.6, 10), sharex=True, squeeze=False,
                             constrained_layout=True)
    for c, (peak, (a_add, r, centres, voiced, f0)) in enumerate(runs.items()):
        ax = axes[:, c]
        ax[0].plot(t, a_add, color="k", lw=1)
        ax[0].set_ylim(-0.05, 0.8)
        ax[0].set_title(f"a_Add peak {peak:g}", fontsize=10)
        ax[1].plot(t, r.ag * 1e6, lw=0.4)
        ax[1].plot(t, r.a_pgo * 1e6, lw=0.8, ls="--", color="C3")
        ax[2].plot(t, r.ug * 1e6, lw=0.4, color="C1")
        ax[3].plot(t, r.po, lw=0.3, color="C2")
        plot_spectrogram(ax[4], r.po, FS, t0=0.0, fmax=5000.0, nfft=256)
        for v in vrows:
            if v["peak"] == peak and math.isfinite(v["onset_s"]):
                for a in ax[1:4]:
                    a.axvspan(v["onset_s"], v["offset_s"], color="0.85", zorder=0, lw=0)
        ax[4].set_xlabel("time [s]")
        ax[0].set_xlim(0, duration)
    axes[0, 0].set_ylabel("$a_{Add}$")
    axes[1, 0].set_ylabel("$A_g$ [mm²]\n(dashed $A_{PGO}$)")
    axes[2, 0].set_ylabel("$U_g$ [mL/s]")
    axes[3, 0].set_ylabel("$P_o$ [Pa]")
    axes[4, 0].set_ylabel("frequency [Hz]")
    fig.suptitle(f"/hi-hi-hi-hi/: $a_{{TA}}$={A_TA}, $a_{{CT}}$={A_CT}, $a_{{PCA}}$={A_PCA}, "
                 f"$P_L$={args.ps:g} Pa,\n/{args.vowel}/, noise {'off' if args.no_noise else f'on (seed {args.seed})'}"
                 " — grey: voiced (20 ms windows)", fontsize=10)
    fig.savefig(str(args.out / "fig8_gesture.png"), dpi=100)
    plt.close(fig)

    # ------------------------------------------------------------ report
    print(f"\n{len(runs)} run(s) of {duration:g} s in {wall:.2f} s")
    print(f"{'peak':>5}{'pulse':>6}{'onset latency':>15}{'offset lag':>12}{'phonation':>11}{'f0':>8}"
          f"{'SPL':>8}{'min A_PGO':>11}")
    print(f"{'':>5}{'':>6}{'[ms]':>15}{'[ms]':>12}{'[ms]':>11}{'[Hz]':>8}{'[dB]':>8}{'[mm²]':>11}")
    for v in vrows:
        print(f"{v['peak']:5.2f}{v['pulse']:6d}{v['onset_latency_ms']:15.1f}{v['offset_lag_ms']:12.1f}"
              f"{v['phonation_ms']:11.1f}{v['f0_mean_Hz']:8.1f}{v['spl_voiced_dB']:8.1f}{v['a_pgo_min_mm2']:11.2f}")
    if len(runs) > 1:
        def mean_of(key, peak, skip_first=False):
            vals = [v[key] for v in vrows if v["peak"] == peak and (v["pulse"] > 1 or not skip_first)]
            vals = [x for x in vals if math.isfinite(x)]
            return float(np.mean(vals)) if vals else math.nan
        ps_sorted = sorted(runs)
        lat = [mean_of("onset_latency_ms", p) for p in ps_sorted]
        dur = [mean_of("phonation_ms", p) for p in ps_sorted]
        offl = [mean_of("offset_lag_ms", p) for p in ps_sorted]
        spl = [mean_of("spl_voiced_dB", p) for p in ps_sorted]
        print("\nmeans over pulses, by peak " + ", ".join(f"{p:g}" for p in ps_sorted) + ":")
        def sd_of(key, peak):
            vals = [v[key] for v in vrows if v["peak"] == peak and math.isfinite(v[key])]
            return float(np.std(vals, ddof=1)) if len(vals) > 1 else math.nan
        lat_sd = [sd_of("onset_latency_ms", p) for p in ps_sorted]
        print("  onset latency [ms]: " + ", ".join(f"{x:.1f} (SD {s:.1f})" for x, s in zip(lat, lat_sd))
              + "  [window hop 5 ms]")
        print("  offset lag [ms]:    " + ", ".join(f"{x:.1f}" for x in offl))
        print("  phonation [ms]:     " + ", ".join(f"{x:.1f}" for x in dur))
        print("  SPL voiced [dB]:    " + ", ".join(f"{x:.1f}" for x in spl))
        earlier = all(a > b for a, b in zip(lat, lat[1:]))
        longer = all(a < b for a, b in zip(dur, dur[1:]))
        later_off = all(a < b for a, b in zip(offl, offl[1:]))
        print(f"D-2 (stronger adduction -> earlier onset): {'yes' if earlier else 'NO (not monotonic)'}"
              f" [strongest vs weakest: {lat[-1] - lat[0]:+.1f} ms]; later offset: "
              f"{'yes' if later_off else 'NO'}; longer phonation: {'yes' if longer else 'NO'}")
    print(f"\noutputs in {args.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
