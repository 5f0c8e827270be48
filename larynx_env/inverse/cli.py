"""``larynx-infer``: the muscles and lung pressure of a recorded sustained vowel.

    larynx-infer voice.wav --vowel A                    # level-free (uncalibrated WAV)
    larynx-infer voice.wav --vowel A --calibration 2.0  # Pa at the lips per full scale
    larynx-infer voice.wav --track --hop 0.05           # a track over time

Prints the posterior table (means, SDs, 90 % intervals, derived quantities, the predictive
check) and writes ``<out>.json`` and ``<out>.png`` (the posterior marginals against the
prior; the track with ``--track``). Bad input exits with status 2 and names the problem; a
recording outside the model's range is reported as such (status 3).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .inference import RecordingError, infer, infer_track
from .plots import plot_marginals, plot_track

__all__ = ["main", "parser"]


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="larynx-infer", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("wav", help="mono WAV file of a sustained vowel")
    p.add_argument("--vowel", default="A", help="the vowel of the recording (A or i; default A)")
    p.add_argument("--calibration", type=float, default=None,
                   help="Pa (at the lips, as the model's radiated pressure) per full scale; default: unknown "
                        "level (level-free posterior)")
    p.add_argument("--samples", type=int, default=1000, help="posterior draws (default 1000)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--posterior", default=None, help="a posterior stem (<stem>.json + <stem>.npz); default shipped")
    p.add_argument("--out", default=None, help="output stem (default: the WAV's path without .wav)")
    p.add_argument("--no-check", action="store_true", help="skip the predictive check (and simulated derived quantities)")
    p.add_argument("--track", action="store_true", help="infer over sliding windows (infer_track)")
    p.add_argument("--window", type=float, default=0.25, help="track window, s (default 0.25)")
    p.add_argument("--hop", type=float, default=0.05, help="track hop, s (default 0.05)")
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    out = Path(args.out) if args.out else Path(args.wav).with_suffix("")
    try:
        if args.track:
            tr = infer_track(args.wav, vowel=args.vowel, window=args.window, hop=args.hop, n_samples=args.samples // 2,
                             seed=args.seed, calibration=args.calibration, posterior=args.posterior)
        else:
            res = infer(args.wav, vowel=args.vowel, n_samples=args.samples, seed=args.seed,
                        calibration=args.calibration, posterior=args.posterior, check=not args.no_check)
    except (RecordingError, ValueError, FileNotFoundError) as exc:
        print(f"larynx-infer: error: {exc}", file=sys.stderr)
        return 2
    import json
    if args.track:
        print(f"{'t [s]':>7} " + " ".join(f"{n:>8}" for n in tr.names))
        for t, m in zip(tr.times, tr.mean):
            print(f"{t:7.3f} " + " ".join(f"{v:8.3g}" for v in m))
        out.with_suffix(".json").write_text(json.dumps(tr.to_dict(), indent=1) + "\n")
        plot_track(tr, out.with_suffix(".png"))
    else:
        print(res.summary())
        res.to_json(out.with_suffix(".json"))
        plot_marginals(res, out.with_suffix(".png"))
    print(f"wrote {out.with_suffix('.json')} and {out.with_suffix('.png')}")
    if not args.track and res.check is not None and not res.check.ok:
        return 3
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
