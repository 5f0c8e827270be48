"""Command line of ``scripts/validate_inverse.py``: every number and figure of docs/inverse.md.

    python scripts/validate_inverse.py --sims /work/data/inverse/male --update docs/inverse.md

Uses the shipped default posteriors (or ``--posterior STEM``, ``_calibrated`` and
``_level_free`` appended) and, as held-out voices, the box-prior batches of
``<sims>/holdout/`` that ``scripts/train_inverse.py`` simulated and never trained on (or,
without that folder, the last ``--holdout`` batches of ``--sims``).
Writes ``<json>`` (all results), the figures under ``--figures`` and, with ``--update``,
the tables between the ``<!-- inverse:NAME -->`` markers of that file.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from . import validation as V
from .posterior import Posterior, default_posterior
from .prior import NAMES
from .simulation import Dataset

__all__ = ["main", "SECTIONS"]

#: sections of the validation (``--sections``)
SECTIONS = ("training", "sbc", "heldout", "recovery", "mismatch", "tracks", "cost")


def _f(v, nd=2):
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{v:.{nd}f}"


def _plot_sbc(res: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 6, figsize=(12, 2.2), sharey=True)
    for ax, nm in zip(axes, NAMES):
        h = np.array(res["hist"][nm])
        ax.bar(np.arange(len(h)), h, width=0.9, color="C0")
        ax.axhline(res["n"] / len(h), color="k", lw=0.8)
        ax.set_title(nm, fontsize=9)
        ax.set_xticks([])
    axes[0].set_ylabel("held-out voices")
    fig.suptitle(f"SBC rank histograms ({res['n']} held-out voices, {res['n_draws']} draws; line: uniform)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _plot_tracks(tr: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(12, 3))
    for ax, (kind, r) in zip(axes, tr.items()):
        j = NAMES.index(r["param"])
        t = r["_track"]
        ax.fill_between(t.times, t.lower[:, j], t.upper[:, j], color="C0", alpha=0.2, label="90 % interval")
        ax.plot(t.times, t.mean[:, j], color="C0", label="posterior mean")
        ax.plot(t.times, r["_truth"][:, j], color="C3", label="truth")
        ax.set_title(f"{kind}: {r['param']} (Spearman {r['spearman']:.2f})", fontsize=9)
        ax.set_xlabel("time [s]")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="validate_inverse.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--sims", default="build/inverse_sims")
    p.add_argument("--holdout", type=int, default=5, help="last batches used as held-out voices (default 5)")
    p.add_argument("--posterior", default=None, help="stem of the posteriors (default: the shipped ones)")
    p.add_argument("--n-sbc", type=int, default=500, help="held-out voices for SBC (default 500)")
    p.add_argument("--n-recordings", type=int, default=60, help="held-out recordings through infer (default 60)")
    p.add_argument("--json", default="docs/inverse_validation.json")
    p.add_argument("--figures", default="docs/figures")
    p.add_argument("--update", default=None, help="a Markdown file whose inverse:* blocks to rewrite")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quick", action="store_true", help="a smoke run: fewer settings (not for the docs)")
    p.add_argument("--sections", default=None,
                   help=f"comma list of sections to run (default all: {','.join(SECTIONS)}); run several "
                        "processes with different --sections and --json, then --merge their JSON files")
    p.add_argument("--merge", nargs="+", default=None, help="JSON files of --sections runs to merge (no new runs)")
    a = p.parse_args(argv)
    q = a.quick
    if a.merge:
        return _merge(a)
    sections = None if a.sections is None else {x.strip() for x in a.sections.split(",") if x.strip()}
    bad = sorted((sections or set()) - set(SECTIONS))
    if bad:
        raise SystemExit(f"--sections: unknown {bad}; valid: {', '.join(SECTIONS)}")

    def want(k):
        return sections is None or k in sections
    if a.posterior:
        posts = {k: Posterior.load(f"{a.posterior}_{k}") for k in ("calibrated", "level_free")}
    else:
        posts = {"calibrated": default_posterior(True), "level_free": default_posterior(False)}
    paths = _held_out_paths(Path(a.sims), a.holdout)
    test = _held_out(paths, a.seed)
    figs = Path(a.figures)
    figs.mkdir(parents=True, exist_ok=True)
    out, blocks = {"held_out_batches": [q.name for q in paths], "n_held_out": len(test)}, {}
    t0 = time.process_time()

    if want("training"):
        blocks["training"] = _training_block(posts)
        out["training"] = {k: p.meta["training"] for k, p in posts.items()}

    sbc_rows, id_rows, combos = [], [], {}
    for k, post in (posts.items() if want("sbc") else ()):
        s = V.sbc(post, test.select(np.arange(len(test)) < a.n_sbc), seed=a.seed)
        idf = V.identifiability(post, test, s)
        if k == "calibrated":
            _plot_sbc(s, figs / "inverse_sbc.png")
        out[f"sbc_{k}"] = {kk: v for kk, v in s.items() if not kk.startswith("_")}
        out[f"identifiability_{k}"] = idf
        for nm in NAMES:
            sbc_rows.append([k.replace("_", "-"), nm, _f(s["coverage_50"][nm]), _f(s["coverage_90"][nm]),
                             _f(s["chi2_p"][nm], 3)])
            id_rows.append([k.replace("_", "-"), nm, _f(idf["sd_ratio_median"][nm]), _f(idf["sd_ratio_p90"][nm])])
        combos[k] = idf
    if want("sbc"):
        _sbc_blocks(out, blocks, sbc_rows, id_rows, combos)
    if want("heldout"):
        _heldout(a, posts, test, out, blocks)
    if want("recovery"):
        _recovery(a, posts, out, blocks)
    if want("mismatch"):
        _mismatch(a, posts, out, blocks)
    if want("tracks"):
        _tracks(a, posts, out, blocks, figs)
    if want("cost"):
        c = V.cost(posts["calibrated"], seed=a.seed, reps=1 if q else 3)
        out["cost"] = c
        blocks["cost"] = V.markdown_table(["call", "CPU s (median)"], [[k, _f(v, 3)] for k, v in c.items()])
    return _finish(a, out, blocks, time.process_time() - t0)


def _held_out_paths(sims: Path, holdout: int) -> list:
    if (sims / "holdout").is_dir():                  # the layout of scripts/train_inverse.py
        paths = sorted((sims / "holdout").glob("batch_[0-9][0-9][0-9][0-9].npz"))
    else:
        paths = sorted(sims.glob("batch_[0-9][0-9][0-9][0-9].npz"))[-holdout:]
    if not paths:
        raise SystemExit(f"--sims: no held-out simulation batches in {sims}")
    return paths


def _held_out(paths, seed: int):
    test = Dataset.concat(Dataset.load(q) for q in paths)
    return test.select(np.random.default_rng(seed).permutation(len(test)))


def _training_block(posts) -> str:
    """The training record of each posterior, and its restriction's check."""
    rows, notes = [], []
    for k, post in posts.items():
        m = post.meta["training"]
        n_sim = sum(m["n_drawn"].values())
        n_box = sum(m.get("n_box_examined", m["n_drawn"]).values())
        rows.append([k.replace("_", "-"), post.meta["simulation"].get("sex", "male"), m["n_simulations"], n_sim, n_box,
                     _f(m["simulation_cpu_s"], 0), _f(1e3 * m["simulation_cpu_s"] / max(n_sim, 1), 1),
                     _f(m["train_cpu_s"], 0), _f(m["train_wall_s"], 0), m["epochs"], ", ".join(post.vowels),
                     len(post.features)])
        r = m.get("restriction")
        if r and k == next(iter(posts)):
            notes.append("Restriction (the learned screen of the phonating region, "
                         "`larynx_env.inverse.restriction`): " + "; ".join(
                             f"/{v}/ keeps {100 * r['box_acceptance'][v]:.1f} % of the box and rejects "
                             f"{h['rejected']} of {h['n_phonating']} held-out phonating box draws "
                             f"({100 * h['miss_rate']:.2f} %)" for v, h in r["held_out_miss"].items()) + ".")
    table = V.markdown_table(["posterior", "sex", "training voices (phonating)", "simulations run",
                              "box draws examined", "simulation CPU s", "CPU ms per simulation", "training CPU s",
                              "training wall s", "epochs", "vowels", "features"], rows)
    return table + ("\n\n" + "\n".join(notes) if notes else "")


def _sbc_blocks(out, blocks, sbc_rows, id_rows, combos):
    blocks["sbc"] = (f"{out['sbc_calibrated']['n']} held-out voices, {out['sbc_calibrated']['n_draws']} draws each.\n\n"
                     + V.markdown_table(["posterior", "parameter", "coverage 50 %", "coverage 90 %",
                                         "rank uniformity p (chi², 10 bins)"], sbc_rows))
    crow = []
    for k, idf in combos.items():
        for c in idf["combinations"]:
            crow.append([k.replace("_", "-"), _f(c["sd_ratio"]), c["combination"]])
    corr = "; ".join(f"{c['pair']} r = {c['r']:+.2f}" for c in combos["calibrated"]["correlations"])
    blocks["identifiability"] = (V.markdown_table(["posterior", "parameter", "posterior SD / prior SD (median)",
                                                   "90th percentile"], id_rows)
                                 + "\n\nPrincipal axes of the mean posterior covariance (prior-SD units; "
                                   "SD ratio near 1 = undetermined by the voice):\n\n"
                                 + V.markdown_table(["posterior", "SD ratio", "combination"], crow)
                                 + f"\n\nStrongest mean posterior correlations (calibrated): {corr}.")


def _heldout(a, posts, test, out, blocks):
    hr = {k: V.held_out_recovery(post, test.select(np.arange(len(test)) >= len(test) - a.n_recordings), seed=a.seed)
          for k, post in posts.items()}
    out["held_out_recovery"] = hr
    rows = [[k.replace("_", "-"), r["n"]] + [_f(r["median_err_sd"][nm]) for nm in NAMES]
            + [_f(r["inside90_all"])] for k, r in hr.items()]
    blocks["heldout"] = V.markdown_table(["posterior", "recordings"] + [f"median error {nm} / prior SD" for nm in NAMES]
                                         + ["90 % intervals holding the truth"], rows)


def _recovery(a, posts, out, blocks):
    q = a.quick
    rec = V.recovery(posts["calibrated"], seed=a.seed, **({"pressures": (800.0,), "vowels": ("A",)} if q else {}))
    out["recovery"] = rec
    rows = []
    for r in rec:
        if "error" in r:
            rows.append([r["set"], f"{r['ps']:g}", r["vowel"], r["error"]] + [""] * 4)
            continue
        cells = [f"{m:.2f} [{lo:.2f}, {hi:.2f}]" if nm != "ps" else f"{m:.0f} [{lo:.0f}, {hi:.0f}]"
                 for nm, m, lo, hi in zip(NAMES, r["mean"], r["interval"][0], r["interval"][1])]
        rows.append([r["set"], f"{r['ps']:g}", r["vowel"], " / ".join(cells[:5]), cells[5],
                     f"{sum(r['inside90'])}/6", "yes" if r["check_ok"] else "no", _f(r["p"])])
    blocks["recovery"] = V.markdown_table(["set", "ps [Pa]", "vowel", "LCA / IA / PCA / CT / TA: mean [90 %]",
                                           "ps: mean [90 %]", "truth in 90 %", "check passed", "check p"], rows)


def _mismatch(a, posts, out, blocks):
    q = a.quick
    mm = V.mismatch(posts["calibrated"], seed=a.seed, **({"pressures": (800.0,)} if q else {}))
    out["mismatch"] = mm
    rows = [[lab, r["n"], _f(r["inside90"]), _f(r["median_err_sd"].get("CT")), _f(r["median_err_sd"].get("ps")),
             f"{r['check_flagged']}/{r['n']}", len(r["errors"])] for lab, r in mm.items()]
    blocks["mismatch"] = V.markdown_table(["recordings (sets I-III x 800, 1400 Pa)", "n", "truth in 90 % (all pairs)",
                                           "median error CT / prior SD", "median error ps / prior SD",
                                           "flagged by the check", "rejected as input"], rows)


def _tracks(a, posts, out, blocks, figs):
    q = a.quick
    trk = V.tracks(posts["calibrated"], seed=a.seed, **({"duration": 0.8, "hop": 0.1} if q else {}))
    _plot_tracks(trk, figs / "inverse_tracks.png")
    out["tracks"] = {k: {kk: v for kk, v in r.items() if not kk.startswith("_")} for k, r in trk.items()}
    blocks["tracks"] = V.markdown_table(["gesture (2 s, /A/)", "parameter", "Spearman (tracked vs true)",
                                         "windows", "truth in 90 %"],
                                        [[k, r["param"], _f(r["spearman"]), r["n_windows"], _f(r["inside90"])]
                                         for k, r in trk.items()])


def _finish(a, out, blocks, cpu_s):
    """Write the JSON (``validation_cpu_s`` = ``cpu_s``) and the Markdown blocks."""
    out["blocks"] = blocks
    out["validation_cpu_s"] = float(cpu_s)
    Path(a.json).write_text(json.dumps(out, indent=1, default=float) + "\n")
    for k, b in blocks.items():
        print(f"--- {k}\n{b}\n")
    if a.update:
        f = Path(a.update)
        f.write_text(V.update_markers(f.read_text(), blocks))
        print(f"updated {f}")
    print(f"wrote {a.json}; validation {out['validation_cpu_s']:.0f} CPU s")
    return 0


def _merge(a):
    """Merge the JSON files of ``--sections`` runs into ``--json`` (and ``--update``)."""
    out, blocks, cpu = {}, {}, 0.0
    for f in a.merge:
        d = json.loads(Path(f).read_text())
        blocks.update(d.pop("blocks", {}))
        cpu += float(d.pop("validation_cpu_s", 0.0))
        out.update(d)
    return _finish(a, out, blocks, cpu)
