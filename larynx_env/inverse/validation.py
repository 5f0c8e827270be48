"""Validation of a posterior: calibration (SBC), identifiability, recovery, model mismatch,
time-varying voices and cost. ``scripts/validate_inverse.py`` runs it and writes the tables
of docs/inverse.md (between ``<!-- inverse:NAME -->`` markers) and the figures.
"""
from __future__ import annotations

import time

import numpy as np

from .. import simulate
from ..presets import ACTIVATION_SETS
from .features import FEATURES
from .inference import infer, infer_track
from .prior import NAMES
from .simulation import simulate_features

__all__ = ["sbc", "identifiability", "recovery", "held_out_recovery", "mismatch", "tracks", "cost",
           "markdown_table", "update_markers"]


def _cols(post):
    return [FEATURES.index(f) for f in post.features]


def _prior_sd(post):
    return np.asarray(post.meta["theta_sd"], dtype=float)


def sbc(post, test, n_draws: int = 500, seed: int = 0, bins: int = 10) -> dict:
    """Simulation-based calibration on held-out simulations ``test`` (a Dataset).

    For each voice the rank of the true value among ``n_draws`` posterior draws (per
    parameter); a calibrated posterior has uniform ranks. Coverage of the central 50 % and
    90 % intervals; rank histograms with ``bins`` bins; the chi-square p-value of each
    histogram's uniformity.
    """
    from scipy.stats import chisquare
    draws = post.sample_batched(test.x[:, _cols(post)], test.vowel.tolist(), n_draws, seed=seed)   # (m, n, 6)
    ranks = np.sum(draws < test.theta[:, None, :], axis=1)                                        # (m, 6)
    out = {"n": int(len(test)), "n_draws": int(n_draws), "coverage_50": {}, "coverage_90": {}, "hist": {},
           "chi2_p": {}}
    for level in (50, 90):
        a = 0.5 * (1 - level / 100)
        lo, hi = np.quantile(draws, [a, 1 - a], axis=1)
        inside = (test.theta >= lo) & (test.theta <= hi)
        out[f"coverage_{level}"] = {nm: float(np.mean(inside[:, j])) for j, nm in enumerate(NAMES)}
    for j, nm in enumerate(NAMES):
        h, _ = np.histogram(ranks[:, j], bins=bins, range=(0, n_draws + 1))
        out["hist"][nm] = h.tolist()
        out["chi2_p"][nm] = float(chisquare(h).pvalue)
    out["_ranks"] = ranks
    out["_draws"] = draws
    return out


def identifiability(post, test, sbc_result: dict) -> dict:
    """Posterior SD over prior SD per parameter (median over the held-out voices), the mean
    posterior correlations, and the least-determined combinations: eigenvectors of the mean
    posterior covariance in prior-SD units (ratio near 1: the voice does not determine it)."""
    draws = sbc_result["_draws"]
    psd = _prior_sd(post)
    z = draws / psd
    sd = draws.std(axis=1, ddof=1) / psd                                   # (m, 6)
    cors = np.array([np.corrcoef(d, rowvar=False) for d in draws])
    cov = np.mean([np.cov(d, rowvar=False) for d in z], axis=0)
    w, v = np.linalg.eigh(cov)
    combos = []
    for k in np.argsort(w)[::-1]:
        vec = v[:, k] * np.sign(v[np.argmax(np.abs(v[:, k])), k])
        terms = [f"{vec[j]:+.2f} {NAMES[j]}" for j in np.argsort(-np.abs(vec)) if abs(vec[j]) >= 0.25]
        combos.append({"sd_ratio": float(np.sqrt(w[k])), "combination": " ".join(terms)})
    mc = np.nanmean(cors, axis=0)
    pairs = sorted(((float(mc[i, j]), NAMES[i], NAMES[j]) for i in range(6) for j in range(i + 1, 6)),
                   key=lambda t: -abs(t[0]))
    return {"sd_ratio_median": {nm: float(np.median(sd[:, j])) for j, nm in enumerate(NAMES)},
            "sd_ratio_p90": {nm: float(np.quantile(sd[:, j], 0.9)) for j, nm in enumerate(NAMES)},
            "combinations": combos, "correlations": [{"pair": f"{a}-{b}", "r": r} for r, a, b in pairs[:5]]}


#: seconds of each validation recording (through ``simulate``), as in docs/inverse.md's
#: quick start: a 0.6 s recording's analysis segments still hold the voicing onset, which
#: raises f0_sd and level_sd above the steady training voices' and trips the predictive
#: check (sets I-III of /i/ at 800-2000 Pa: 6 of 9 flagged at 0.6 s, 0 of 3 tried at 1 s)
RECORDING_S = 1.0


def _record(theta, vowel="A", seed=0, duration=RECORDING_S, **kw):
    return simulate(list(theta[:5]), ps=float(theta[5]), vowel=vowel, duration=duration, seed=seed, **kw)


def _score(res, truth, psd):
    iv = res.interval(0.9)
    return {"mean": res.mean.tolist(), "truth": list(map(float, truth)),
            "inside90": ((truth >= iv[0]) & (truth <= iv[1])).tolist(),
            "err_sd": (np.abs(res.mean - truth) / psd).tolist(), "check_ok": None if res.check is None
            else bool(res.check.ok), "p": None if res.check is None else float(res.check.p_value)}


def held_out_recovery(post, test, n: int = 60, seed: int = 0, n_check: int = 0) -> dict:
    """Recordings across the phonating region through the public path: ``larynx_env.simulate``
    (:data:`RECORDING_S`, typical variability, noise) of ``n`` held-out thetas, then :func:`infer`. Reports
    the median error of the posterior mean over the prior SD per parameter and the fraction
    of (recording, parameter) pairs whose 90 % interval holds the truth."""
    psd = _prior_sd(post)
    rows = []
    for k in range(min(n, len(test))):
        th, v = test.theta[k], str(test.vowel[k])
        try:
            r = _record(th, v, seed=seed + k, variability="typical")
            res = infer(r.po, r.fs, vowel=v, n_samples=500, seed=k, posterior=post, check=n_check > 0,
                        n_check=n_check)
        except ValueError:
            continue
        rows.append(_score(res, th, psd))
    err = np.array([r["err_sd"] for r in rows])
    ins = np.array([r["inside90"] for r in rows])
    return {"n": len(rows), "median_err_sd": dict(zip(NAMES, np.median(err, axis=0).tolist())),
            "inside90": dict(zip(NAMES, ins.mean(axis=0).tolist())), "inside90_all": float(ins.mean())}


def recovery(post, pressures=(500.0, 800.0, 1400.0, 2000.0), vowels=("A", "i"), seed: int = 0) -> list:
    """The paper's activation sets I-III at several lung pressures (:data:`RECORDING_S`, typical variability)."""
    psd = _prior_sd(post)
    rows = []
    for name, act in ACTIVATION_SETS.items():
        for ps in pressures:
            for v in vowels:
                th = np.array(list(act) + [ps])
                row = {"set": name, "ps": ps, "vowel": v}
                try:
                    r = _record(th, v, seed=seed, variability="typical")
                    res = infer(r.po, r.fs, vowel=v, n_samples=1000, seed=seed, posterior=post, n_check=40)
                except ValueError as exc:
                    row["error"] = str(exc)
                    rows.append(row)
                    continue
                row.update(_score(res, th, psd))
                row["interval"] = res.interval(0.9).tolist()
                rows.append(row)
    return rows


MISMATCH = {
    "aTBCM (model='atbcm'; no variability: not available for bilateral runs)": dict(model="atbcm", variability=None),
    "female larynx and tract": dict(sex="female", variability="typical"),
    "no variability": dict(variability=None),
    "vowel /u/ inferred as /A/": dict(vowel="u", variability="typical"),
    "vowel /e/ inferred as /i/": dict(vowel="e", variability="typical", infer_vowel="i"),
}


def mismatch(post, pressures=(800.0, 1400.0), seed: int = 0) -> dict:
    """Recordings the posterior was not trained on (:data:`MISMATCH`), sets I-III."""
    psd = _prior_sd(post)
    out = {}
    for label, kw in MISMATCH.items():
        kw = dict(kw)
        v_rec = kw.pop("vowel", "A")
        v_inf = kw.pop("infer_vowel", "A")
        rows, errors = [], []
        for name, act in ACTIVATION_SETS.items():
            for ps in pressures:
                th = np.array(list(act) + [ps])
                try:
                    r = _record(th, v_rec, seed=seed, **kw)
                    res = infer(r.po, r.fs, vowel=v_inf, n_samples=1000, seed=seed, posterior=post, n_check=40)
                    rows.append(_score(res, th, psd))
                except ValueError as exc:
                    errors.append(f"set {name} {ps:g} Pa: {exc}")
        ins = np.array([r["inside90"] for r in rows]) if rows else np.zeros((0, 6))
        err = np.array([r["err_sd"] for r in rows]) if rows else np.zeros((0, 6))
        out[label] = {"n": len(rows), "errors": errors,
                      "inside90": float(ins.mean()) if rows else float("nan"),
                      "median_err_sd": dict(zip(NAMES, np.median(err, axis=0).tolist())) if rows else {},
                      "check_flagged": int(sum(1 for r in rows if r["check_ok"] is False))}
    return out


def _gesture(kind: str, duration: float):
    """(activation callable, ps callable, true-parameter function of t) of a test gesture."""
    base = np.array([0.6, 0.6, 0.0, 0.15, 0.3])
    if kind == "CT glide":
        def act(t):
            a = base.copy()
            a[3] = 0.05 + 0.6 * min(max(t / duration, 0.0), 1.0)
            return a
        return act, (lambda t: 1000.0), 3
    if kind == "abduction gesture":
        def act(t):
            a = base.copy()
            s = np.sin(np.pi * min(max(t / duration, 0.0), 1.0)) ** 2
            a[0] = a[1] = 0.6 - 0.2 * s
            a[2] = 0.2 * s
            return a
        return act, (lambda t: 1000.0), 2
    if kind == "pressure ramp":
        return (lambda t: base), (lambda t: 500.0 + 1500.0 * min(max(t / duration, 0.0), 1.0)), 5
    raise ValueError(kind)


def tracks(post, duration: float = 2.0, hop: float = 0.05, seed: int = 0) -> dict:
    """``infer_track`` of a CT glide, an abduction gesture and a pressure ramp (/A/, typical
    variability): the Spearman correlation of the tracked against the true values of the
    varied parameter over the voiced windows (the truth at each window's centre)."""
    from scipy.stats import spearmanr
    out = {}
    for kind in ("CT glide", "abduction gesture", "pressure ramp"):
        act, ps, j = _gesture(kind, duration)
        t = np.arange(int(round(duration * 44100))) / 44100.0
        r = simulate(act, ps=np.array([ps(x) for x in t]), vowel="A", duration=duration, seed=seed,
                     variability="typical")
        tr = infer_track(r.po, r.fs, vowel="A", window=0.25, hop=hop, n_samples=300, seed=seed, posterior=post)
        truth = np.array([np.append(act(c), ps(c)) for c in tr.times])
        ok = tr.voiced & (tr.times > 0.2)
        rho = float(spearmanr(tr.mean[ok, j], truth[ok, j])[0]) if ok.sum() > 2 else float("nan")
        inside = float(np.mean((truth[ok] >= tr.lower[ok]) & (truth[ok] <= tr.upper[ok])))
        out[kind] = {"param": NAMES[j], "spearman": rho, "n_windows": int(ok.sum()), "inside90": inside,
                     "_track": tr, "_truth": truth}
    return out


def cost(post, seed: int = 0, reps: int = 3) -> dict:
    """CPU seconds of ``infer`` on 1 s of /A/ (with the 100-simulation predictive check and
    without it) and of ``infer_track`` on it (0.05 s hop), median of ``reps``; and of one
    training simulation (``simulate_voice`` + features of a phonating draw, single-threaded
    BLAS as in the training tasks, median of 20)."""
    r = simulate(list(ACTIVATION_SETS["I"]), ps=800.0, duration=1.0, seed=seed, variability="typical")
    out = {}
    for label, fn in (("infer, no check", lambda: infer(r.po, r.fs, "A", posterior=post, check=False, seed=1)),
                      ("infer with check (100 sims)", lambda: infer(r.po, r.fs, "A", posterior=post, seed=1)),
                      ("infer_track (hop 0.05 s)", lambda: infer_track(r.po, r.fs, "A", posterior=post, seed=1))):
        fn()
        ts = []
        for _ in range(reps):
            c0 = time.process_time()
            fn()
            ts.append(time.process_time() - c0)
        out[label] = float(np.median(ts))
    from threadpoolctl import threadpool_limits
    th = np.array(list(ACTIVATION_SETS["I"]) + [800.0])
    ts = []
    with threadpool_limits(limits=1, user_api="blas"):           # as in the training tasks
        for k in range(20):
            c0 = time.process_time()
            simulate_features(th, "A", k)
            ts.append(time.process_time() - c0)
    out["one training simulation + features (phonating)"] = float(np.median(ts))
    return out


def markdown_table(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def update_markers(text: str, blocks: dict) -> str:
    """Replace the text between ``<!-- inverse:NAME -->`` and ``<!-- /inverse:NAME -->``."""
    for name, body in blocks.items():
        a, b = f"<!-- inverse:{name} -->", f"<!-- /inverse:{name} -->"
        if a not in text or b not in text:
            raise ValueError(f"marker {a} ... {b} missing")
        i, j = text.index(a) + len(a), text.index(b)
        text = text[:i] + "\n" + body.strip() + "\n" + text[j:]
    return text
