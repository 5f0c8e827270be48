"""Command line of ``scripts/train_inverse.py``: simulate training voices, train the posteriors.

    python scripts/train_inverse.py --sims /work/data/inverse/male --workers 2 --seed 0
    python scripts/train_inverse.py --sims /work/data/inverse/male --train-only --out larynx_env/inverse/data/default
    python scripts/train_inverse.py --sims /work/data/inverse/female --sex female --posteriors calibrated \\
        --out larynx_env/inverse/data/female

Simulation runs in three sets of batches under ``--sims``, each resumable (one
``batch_<k>.npz`` per batch, kept when present) and reproducible from ``--seed``:

* ``box/``: a first round of ``--box-batches`` x ``--box-draws`` box-prior draws per vowel;
  it trains the restriction (:mod:`larynx_env.inverse.restriction`, ``restriction.json``)
  and its phonating voices are training voices too;
* ``restricted/``: ``--batches`` x ``--draws`` simulated draws per vowel from the box
  restricted to the learned phonating region (from the box with ``--no-restrict``);
* ``holdout/``: ``--holdout-batches`` x ``--box-draws`` box-prior draws per vowel, never
  trained on: the held-out voices of ``scripts/validate_inverse.py`` and the check of the
  restriction (the fraction of phonating box draws it would reject).

Training uses ``box/`` and ``restricted/`` and writes ``<out>_calibrated.{json,npz}`` and/or
``<out>_level_free.{json,npz}`` (with ``--train-only`` the restriction's record is read from
``restriction.json``; run one process per posterior with ``--posteriors`` to train them in
parallel). ``--ray`` runs the simulations as Ray tasks (a local
instance, or the cluster at ADDRESS) instead of the process pool.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
from pathlib import Path

import torch

from .posterior import DEFAULT_DIR
from .restriction import PhonationRestriction
from .simulation import Dataset, SimConfig, generate_batches, load_batches
from .training import ARCH, train_posterior

__all__ = ["main", "parser"]


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="train_inverse.py", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sims", default="build/inverse_sims", help="directory of the simulation batches")
    p.add_argument("--sex", default="male", choices=("male", "female"), help="larynx and tract of the voices")
    p.add_argument("--box-batches", type=int, default=6, help="first-round batches from the box (default 6)")
    p.add_argument("--box-draws", type=int, default=4000,
                   help="box draws per vowel per first-round or held-out batch (default 4000)")
    p.add_argument("--holdout-batches", type=int, default=2, help="held-out box batches (default 2)")
    p.add_argument("--batches", type=int, default=20, help="restricted batches to simulate (default 20)")
    p.add_argument("--draws", type=int, default=4000,
                   help="simulated draws per vowel per restricted batch (default 4000)")
    p.add_argument("--no-restrict", action="store_true", help="draw the later batches from the box too")
    p.add_argument("--vowels", default="A,i", help="comma list of vowels (default A,i)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="simulation processes")
    p.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                   help="simulate as Ray tasks: no ADDRESS starts a local instance; 'auto' or host:port joins one")
    p.add_argument("--seed", type=int, default=0, help="seed of the draws, the noise, the restriction and the training")
    p.add_argument("--out", default=None, help="output stem (default larynx_env/inverse/data/default)")
    p.add_argument("--simulate-only", action="store_true", help="only simulate")
    p.add_argument("--train-only", action="store_true", help="only train on the batches present")
    p.add_argument("--posteriors", default="calibrated,level_free",
                   help="which posteriors to train (comma list of calibrated, level_free)")
    p.add_argument("--max-epochs", type=int, default=200)
    p.add_argument("--batch-size", type=int, default=1024, help="training batch size (default 1024)")
    p.add_argument("--lr", type=float, default=1e-3, help="learning rate (default 1e-3)")
    p.add_argument("--stop-after", type=int, default=15,
                   help="stop when the validation loss has not improved for this many epochs (default 15)")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    p.add_argument("--hidden", type=int, default=None, help="hidden units of the flow (default training.ARCH)")
    p.add_argument("--transforms", type=int, default=None, help="transforms of the flow")
    return p


def _restriction(args, sims: Path, vowels, box, holdout):
    """Train (or retrain: it is deterministic) the restriction on the first round; record it."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):                 # sbi prints every epoch
        r = PhonationRestriction.train(box, seed=args.seed, vowels=vowels, log=lambda *a: None)
    rec = r.record(holdout)
    (sims / "restriction.json").write_text(json.dumps(rec, indent=1) + "\n")
    for v, m in rec["held_out_miss"].items():
        print(f"restriction /{v}/: keeps {100 * rec['box_acceptance'][v]:.1f} % of the box; rejects "
              f"{m['rejected']} of {m['n_phonating']} held-out phonating box draws ({100 * m['miss_rate']:.2f} %)")
    return r, rec


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    torch.set_num_threads(max(1, args.threads))
    vowels = tuple(v.strip() for v in args.vowels.split(",") if v.strip())
    which = [w.strip() for w in args.posteriors.split(",") if w.strip()]
    bad = [w for w in which if w not in ("calibrated", "level_free")]
    if bad or not which:
        raise SystemExit(f"--posteriors: expected calibrated and/or level_free, got {args.posteriors!r}")
    cfg = SimConfig(sex=args.sex)
    sims = Path(args.sims)
    kw = dict(vowels=vowels, seed=args.seed, workers=args.workers, cfg=cfg, ray=args.ray)
    if not args.train_only:
        generate_batches(sims / "box", args.box_batches, args.box_draws, stream=0, **kw)
        generate_batches(sims / "holdout", args.holdout_batches, args.box_draws, stream=2, **kw)
    box, holdout = load_batches(sims / "box"), load_batches(sims / "holdout")
    restriction, rec = None, None
    if args.train_only and not args.no_restrict and (sims / "restriction.json").exists():
        rec = json.loads((sims / "restriction.json").read_text())          # written when simulating
    elif not args.no_restrict:
        restriction, rec = _restriction(args, sims, vowels, box, holdout)
    if not args.train_only and args.batches > 0:
        generate_batches(sims / "restricted", args.batches, args.draws, stream=1, proposal=restriction, **kw)
    if args.simulate_only:
        return 0
    parts = [box] + ([load_batches(sims / "restricted")] if (sims / "restricted").exists() else [])
    train = Dataset.concat(parts)
    n_sim = sum(train.n_drawn.values())
    print(f"training on {len(train)} phonating voices of {n_sim} simulations "
          f"({sum(train.n_proposed.values())} box draws examined; simulation {train.cpu_s:.0f} CPU s, "
          f"{train.cpu_s / max(n_sim, 1) * 1e3:.1f} ms per simulation, "
          f"{train.cpu_s / max(len(train), 1) * 1e3:.1f} ms per phonating voice)")
    arch = dict(ARCH)
    if args.hidden:
        arch["hidden_features"] = args.hidden
    if args.transforms:
        arch["num_transforms"] = args.transforms
    stem = Path(args.out) if args.out else DEFAULT_DIR / "default"
    for calibrated in [w == "calibrated" for w in which]:
        post = train_posterior(train, calibrated=calibrated, seed=args.seed, arch=arch, sim_config=cfg,
                               max_epochs=args.max_epochs, batch_size=args.batch_size, learning_rate=args.lr,
                               stop_after_epochs=args.stop_after)
        if rec is not None:
            post.meta["training"]["restriction"] = rec
        js, npz = post.save(stem.parent / f"{stem.name}_{'calibrated' if calibrated else 'level_free'}")
        print(f"wrote {js} and {npz} ({npz.stat().st_size / 1024:.0f} KiB)")
    return 0
