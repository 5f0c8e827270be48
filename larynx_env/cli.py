"""Command-line phonation simulator: ``larynx-sim`` (``python -m larynx_env.cli``).

Examples::

    larynx-sim --activation I --ps 800 --vowel i --no-noise
    larynx-sim --activation 0.5,0.5,0,0.3,0.2 --vowel a --duration 1 --wav out.wav --plot out.png
    larynx-sim --activation III --json measures.json

Runs :func:`larynx_env.simulate` with a constant activation and lung pressure, prints
the voice measures of the last 200 ms (docs/model.md §10) and optionally writes the
radiated pressure as a WAV file, a PNG with the A_g, U_g and P_o traces and a
spectrogram of P_o, and the measures as JSON. Invalid input (any ``ValueError``) gives a
one-line message and exit status 2 (argparse convention); a numerical blow-up, a failed
write or a lack of memory gives a one-line message and exit status 1. Runs longer than
10 s show progress on stderr (a bar on a terminal, else a line every 30 s); the longest
run is ``larynx_env.simulate.MAX_DURATION`` (600 s).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

import larynx_env
from .constants import FS
from .presets import ACTIVATION_SETS
from .progress import Progress
from .simulate import STREAM_CHUNK, format_bytes, result_bytes, simulation_duration
from .validation import check_seed
from .vocal_tracts import canonical_vowel

__all__ = ["main", "TABLE2_SETS", "parse_activation", "MEASURE_UNITS", "format_measures", "output_problem",
           "plot_result", "plot_spectrogram"]

#: Table 2 activation sets [LCA, IA, PCA, CT, TA] (docs/model.md §11.2)
TABLE2_SETS = ACTIVATION_SETS

#: display units of the entries of :func:`larynx_env.voice_measures`
MEASURE_UNITS = {
    "f0": "Hz", "periodic": "", "f0_flow": "Hz", "oq": "%", "clq": "%", "sq": "%",
    "ac_flow": "mL/s", "dc_flow": "mL/s", "mfdr": "L/s^2", "h1h2": "dB", "hrf": "dB",
    "naq": "", "spl": "dB (at the lips)", "spl_far": "dB (0.3 m)", "lh_ratio": "dB",
    "n_cycles_valid": "",
}


def parse_activation(text: str) -> tuple[float, ...]:
    """Five comma-separated activations in [0, 1] (LCA, IA, PCA, CT, TA) or a Table 2 set name.

    Set names: ``I``, ``II``, ``III`` (also ``set I``, ``a_I``, ``setII``; case-insensitive).
    Raises ``argparse.ArgumentTypeError`` with a readable message.
    """
    s = str(text).strip()
    key = s.upper().replace(" ", "").replace("_", "")
    for prefix in ("SET", "A"):
        if key.startswith(prefix) and key[len(prefix):] in TABLE2_SETS:
            key = key[len(prefix):]
    if key in TABLE2_SETS:
        return TABLE2_SETS[key]
    parts = [p for p in s.replace(";", ",").split(",")]
    if len(parts) != 5:
        raise argparse.ArgumentTypeError(
            f"expected 5 comma-separated numbers (LCA,IA,PCA,CT,TA) or a Table 2 set "
            f"({', '.join(TABLE2_SETS)}), got {text!r}")
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"activations must be numbers, got {text!r}") from None
    for v in vals:
        if not (math.isfinite(v) and 0.0 <= v <= 1.0):
            raise argparse.ArgumentTypeError(f"activations must lie in [0, 1], got {text!r}")
    return vals


def _finite_float(name: str):
    def conv(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
        return v
    return conv


def _fmt(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—" if v is None or math.isnan(v) else str(v)
    return f"{float(v):.4g}" if abs(float(v)) < 1e5 else f"{float(v):.6g}"


def format_measures(m: dict) -> str:
    """A two-column text table of a measures dictionary."""
    lines = [f"{'measure':<16}{'value':>12}  unit", "-" * 44]
    for k, v in m.items():
        lines.append(f"{k:<16}{_fmt(v):>12}  {MEASURE_UNITS.get(k, '')}")
    return "\n".join(lines)


def _jsonable(v):
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_jsonable(x) for x in v]
    return v


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="larynx-sim",
        description="Simulate sustained phonation of the muscle-controlled triangular body-cover "
                    "model (Alzamendi et al.) and print the voice measures of the last 200 ms.")
    p.add_argument("--activation", type=parse_activation, default=TABLE2_SETS["I"],
                   help="LCA,IA,PCA,CT,TA activations in [0,1] (e.g. 0.5,0.5,0,0.1,0.25) "
                        "or a Table 2 set: I, II, III (default I)")
    p.add_argument("--ps", type=_finite_float("--ps"), default=800.0,
                   help="lung (subglottal) pressure in Pa, 0-10000 (default 800)")
    p.add_argument("--vowel", default="a",
                   help="vowel code (i I e E AE V A O o U u), IPA symbol or 'none' for the "
                        "non-interactive tract (default a = /ɑ/)")
    p.add_argument("--duration", type=_finite_float("--duration"), default=0.6,
                   help="simulated time in s (default 0.6; at least 0.05 for the measures, at most 600)")
    p.add_argument("--noise", action=argparse.BooleanOptionalAction, default=True,
                   help="aspiration noise on/off (default on)")
    p.add_argument("--seed", type=int, default=None, help="seed of the noise generator")
    p.add_argument("--params", default=None, help="tissue parameter set (default Alzamendi2020)")
    p.add_argument("--wav", type=Path, default=None, help="write the radiated pressure to this WAV file")
    p.add_argument("--plot", type=Path, default=None,
                   help="write a PNG with A_g, U_g, P_o and a spectrogram of P_o")
    p.add_argument("--json", type=Path, default=None, help="write the measures (and inputs) as JSON")
    p.add_argument("--quiet", action="store_true", help="do not print the measures table")
    return p


def plot_spectrogram(ax, x, fs: float, t0: float = 0.0, fmax: float = 6000.0,
                     nfft: int = 1024, dyn_range_db: float = 70.0):
    """Draw a spectrogram of ``x`` (dB re its maximum, ``dyn_range_db`` range) on ``ax``."""
    from scipy import signal

    x = np.asarray(x, dtype=float)
    nfft = int(min(nfft, max(16, len(x) // 4)))
    f, tt, S = signal.spectrogram(x - np.mean(x), fs=fs, window="hann", nperseg=nfft,
                                  noverlap=nfft * 7 // 8, detrend=False, scaling="density")
    with np.errstate(divide="ignore"):
        db = 10.0 * np.log10(S / max(np.max(S), 1e-300))
    keep = f <= fmax
    im = ax.pcolormesh(tt + t0, f[keep], db[keep], shading="auto", cmap="magma",
                       vmin=-dyn_range_db, vmax=0.0, rasterized=True)
    ax.set_ylim(0, fmax)
    return im


def plot_result(result, path, title: str = "") -> None:
    """PNG with A_g (mm²), U_g (mL/s), P_o (Pa) over time and a spectrogram of P_o."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result.t
    fig, ax = plt.subplots(4, 1, figsize=(10, 9), sharex=True, constrained_layout=True)
    ax[0].plot(t, result.ag * 1e6, lw=0.6, label="$A_g$")
    ax[0].plot(t, result.a_pgo * 1e6, lw=0.8, ls="--", label="$A_{PGO}$")
    ax[0].set_ylabel("area [mm²]")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[1].plot(t, result.ug * 1e6, lw=0.6, color="C1")
    ax[1].set_ylabel("$U_g$ [mL/s]")
    ax[2].plot(t, result.po, lw=0.4, color="C2")
    ax[2].set_ylabel("$P_o$ [Pa]")
    plot_spectrogram(ax[3], result.po, result.fs, t0=float(t[0]) - 1.0 / result.fs)
    ax[3].set_ylabel("frequency [Hz]")
    ax[3].set_xlabel("time [s]")
    ax[3].set_xlim(t[0] - 1.0 / result.fs, t[-1])
    if title:
        ax[0].set_title(title, fontsize=9)
    fig.savefig(str(path), dpi=110)
    plt.close(fig)


def output_problem(path: Path, image: bool = False) -> str | None:
    """Why ``path`` cannot be an output file, checked before any work; None if it can.

    Output files never create directories: the parent directory must exist (``larynx-sim``
    and ``scripts/rollout.py`` alike). An ``image`` (``--plot``) needs an extension of a
    format matplotlib writes (none: PNG).
    """
    parent = Path(path).resolve().parent
    if not parent.is_dir():
        return f"directory {str(parent)!r} does not exist"
    if image and Path(path).suffix:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        formats = sorted(FigureCanvasAgg.get_supported_filetypes())
        if Path(path).suffix[1:].lower() not in formats:
            return (f"unsupported image format {Path(path).suffix!r}; use one of "
                    + ", ".join("." + f for f in formats))
    return None


_OPTION_OF = {"ps": "--ps", "activation": "--activation", "duration": "--duration", "vowel": "--vowel",
              "params": "--params", "seed": "--seed"}


def _option_message(msg: str) -> str:
    """A ValueError's message with its parameter name replaced by the command-line option, on one line."""
    msg = " ".join(str(msg).split())
    name = msg.split(":", 1)[0].strip() if ":" in msg else ""
    opt = _OPTION_OF.get(name, "")
    return opt + msg[len(name):] if opt else msg


def main(argv=None) -> int:
    """Entry point of ``larynx-sim``. Returns the exit status (0 on success, 1 on failure, 2 on bad input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return _run(parser, args)
    except (ValueError, KeyError) as exc:
        msg = _option_message(exc.args[0] if isinstance(exc, KeyError) and exc.args else exc)
        parser.exit(2, f"larynx-sim: error: {msg}\n")       # one line, exit status 2 (SystemExit)
    except MemoryError:
        need = format_bytes(result_bytes(round(args.duration * FS)))
        print(f"larynx-sim: error: not enough memory for a {args.duration:g} s run (its result needs {need}); "
              "try a shorter --duration", file=sys.stderr)
        return 1


def _run(parser, args) -> int:
    if args.duration < 0.05:
        parser.error(f"--duration: at least 0.05 s is needed for the measures, got {args.duration:g}")
    for opt in ("wav", "plot", "json"):
        path = getattr(args, opt)
        problem = None if path is None else output_problem(path, image=opt == "plot")
        if problem:
            parser.error(f"--{opt}: {problem}")

    vowel = canonical_vowel(args.vowel)
    simulation_duration(args.duration)          # the bounds, before any progress display
    check_seed(args.seed)
    long_run = round(args.duration * FS) > STREAM_CHUNK
    # simulated seconds done (whole seconds), on stderr so that stdout keeps only the measures
    bar = Progress(int(args.duration), "larynx-sim", unit="simulated s", mode="auto" if long_run else "off",
                   stream=sys.stderr)
    try:
        with bar:
            result = larynx_env.simulate(list(args.activation), ps=args.ps, vowel=vowel,
                                         duration=args.duration, noise=args.noise, seed=args.seed,
                                         params=args.params,
                                         progress=lambda k, n: bar.set(int(k / FS)))
    except larynx_env.SimulationError as exc:
        print(f"larynx-sim: error: {exc}", file=sys.stderr)
        return 1
    m = result.measures()
    a = ", ".join(f"{x:g}" for x in args.activation)
    head = (f"activation [LCA, IA, PCA, CT, TA] = [{a}], ps = {args.ps:g} Pa, vowel = {vowel}, "
            f"duration = {args.duration:g} s, noise = {'on' if args.noise else 'off'}"
            + (f" (seed {args.seed})" if args.noise and args.seed is not None else ""))
    if not args.quiet:
        print(head)
        print(f"measures over the last {min(0.2, args.duration):g} s:")
        print(format_measures(m))
    try:
        if args.wav is not None:
            result.to_wav(args.wav)
        if args.plot is not None:
            plot_result(result, args.plot, title=head)
        if args.json is not None:
            doc = {"inputs": {"activation": list(args.activation), "ps": args.ps, "vowel": vowel,
                              "duration": args.duration, "noise": args.noise, "seed": args.seed,
                              "params": args.params},
                   "measures": {k: _jsonable(v) for k, v in m.items()},
                   "units": MEASURE_UNITS}
            Path(args.json).write_text(json.dumps(doc, indent=2, ensure_ascii=False))
    except OSError as exc:
        print(f"larynx-sim: error: cannot write output: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
