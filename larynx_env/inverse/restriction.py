"""A learned screen of the phonating region: simulate only box draws that can phonate.

About 88 % of the box prior does not phonate (11.5 % of 29,000 draws did), so most
simulations of a box-prior training set are wasted. :class:`PhonationRestriction` trains,
per vowel, ``sbi``'s :class:`sbi.utils.RestrictionEstimator` (a residual-network classifier
of ``theta`` into phonating / not phonating) on a first round of box draws, and accepts a
new box draw when the classifier's probability of phonation exceeds :data:`MARGIN` times
its lowest value over the first round's phonating draws (a margin below every phonating
setting seen).

Why this keeps the posterior's definition: the prior of the inversion is the box restricted
to the phonating region, and the training voices are draws of ``p(theta, x | phonates)``.
A proposal that is uniform on any region containing the whole phonating region gives
phonating draws with exactly that distribution (the uniform box, conditioned on
phonation); only phonating settings the screen rejects would be missing.
:meth:`PhonationRestriction.miss_rate` measures that fraction on held-out *box* draws that
phonated (never seen by the classifier); docs/inverse.md reports it.
"""
from __future__ import annotations

import json
import time

import numpy as np
import torch
from sbi.utils import RestrictionEstimator

from .posterior import box_prior
from .prior import sample_box
from .simulation import Dataset

__all__ = ["PhonationRestriction", "MARGIN"]

#: the acceptance threshold over the lowest phonation probability of a first-round phonating draw
MARGIN = 0.2


def _theta_x(data: Dataset, vowel: str):
    """theta of every simulated draw of ``vowel`` and x = 1 (phonates) or NaN (does not)."""
    if data.rejected is None:
        raise ValueError("restriction: the dataset has no record of its non-phonating draws (Dataset.rejected)")
    ok = data.theta[data.vowel == vowel]
    bad = data.rejected[data.rejected_vowel == vowel]
    th = np.concatenate([ok, bad])
    x = np.concatenate([np.ones(len(ok)), np.full(len(bad), np.nan)])[:, None]
    return torch.as_tensor(th, dtype=torch.float32), torch.as_tensor(x, dtype=torch.float32)


class PhonationRestriction:
    """Per-vowel classifiers of the phonating region of the box (see the module docstring).

    Build one with :meth:`train`; :meth:`accept` screens box draws, :meth:`miss_rate` checks
    it on held-out phonating draws, :meth:`acceptance` is the fraction of the box it keeps.
    """

    def __init__(self, classifiers: dict, stats: dict, margin: float = MARGIN):
        self._clf = classifiers        # vowel -> (sbi RestrictionEstimator, its classifier)
        self.stats = stats
        self.set_margin(margin)

    def set_margin(self, margin: float) -> None:
        """Accept above ``margin`` times the lowest phonation probability of a first-round
        phonating draw (sbi's ``restrict_prior(reweigh_factor=...)``)."""
        if not 0.0 < margin <= 1.0:
            raise ValueError(f"margin: expected a value in (0, 1], got {margin!r}")
        self.margin = float(margin)
        self.stats["margin"] = self.margin
        self._priors = {}
        for v, (est, clf) in self._clf.items():
            thr = self.margin * self.stats["vowels"][v]["p_min"]
            self.stats["vowels"][v]["threshold"] = thr
            self._priors[v] = est.restrict_prior(classifier=clf, reweigh_factor=thr)

    @property
    def vowels(self) -> tuple:
        return tuple(self._priors)

    @classmethod
    def train(cls, data: Dataset, seed: int = 0, vowels=None, max_epochs: int = 300, margin: float = MARGIN,
              log=print) -> "PhonationRestriction":
        """Train the classifiers on ``data`` (box draws with their non-phonating record).

        A draw is accepted when the classifier's probability of phonation exceeds ``margin``
        times its lowest value over the phonating draws of ``data`` (sbi's
        ``restrict_prior(reweigh_factor=...)``).

        ``seed`` seeds torch (initialisation, batches, the validation split): the same data
        and seed give the same restriction.
        """
        vowels = tuple(sorted(set(data.vowel.tolist()))) if vowels is None else tuple(vowels)
        priors, stats = {}, {"seed": int(seed), "vowels": {}}
        for k, v in enumerate(vowels):
            th, x = _theta_x(data, v)
            torch.manual_seed(int(seed) * 101 + k)
            c0 = time.process_time()
            est = RestrictionEstimator(prior=box_prior())
            est.append_simulations(th, x)
            clf = est.train(max_num_epochs=max_epochs, training_batch_size=500, validation_fraction=0.2,
                            stop_after_epochs=20, loss_importance_weights=True).eval()
            with torch.no_grad():
                p_ok = torch.softmax(clf(th[torch.isfinite(x[:, 0])]), dim=1)[:, 1]
            priors[v] = (est, clf)
            stats["vowels"][v] = {"n_draws": int(len(th)), "n_phonating": int(torch.isfinite(x).sum()),
                                  "p_min": float(p_ok.min()), "train_cpu_s": round(time.process_time() - c0, 1)}
            log(f"restriction /{v}/: classifier trained on {len(th)} box draws "
                f"({stats['vowels'][v]['n_phonating']} phonating), {stats['vowels'][v]['train_cpu_s']} CPU s")
        return cls(priors, stats, margin)

    def accept(self, theta, vowel: str) -> np.ndarray:
        """Whether each row of ``theta`` (n, 6) lies in the restricted region of ``vowel``."""
        if vowel not in self._priors:
            raise ValueError(f"vowel: the restriction was trained on {', '.join(self._priors)}, got {vowel!r}")
        t = torch.as_tensor(np.atleast_2d(theta), dtype=torch.float32)
        out = np.empty(len(t), dtype=bool)
        with torch.no_grad():
            for a in range(0, len(t), 50000):
                lp = self._priors[vowel].log_prob(t[a:a + 50000], norm_restricted_prior=False)
                out[a:a + 50000] = torch.isfinite(lp).numpy()
        return out

    def acceptance(self, n: int = 100000, seed: int = 0) -> dict:
        """Fraction of ``n`` box draws accepted, per vowel."""
        th = sample_box(n, np.random.default_rng(seed))
        return {v: float(np.mean(self.accept(th, v))) for v in self._priors}

    def miss_rate(self, held_out: Dataset) -> dict:
        """Per vowel: the phonating held-out draws (of the box prior) and the fraction of them
        the restriction would reject (phonating settings missing from a restricted training set)."""
        out = {}
        for v in self._priors:
            th = held_out.theta[held_out.vowel == v]
            rej = ~self.accept(th, v) if len(th) else np.zeros(0, dtype=bool)
            out[v] = {"n_phonating": int(len(th)), "rejected": int(rej.sum()),
                      "miss_rate": float(rej.mean()) if len(th) else float("nan")}
        return out

    def record(self, held_out: Dataset | None = None) -> dict:
        """The training record, the box acceptance and (with ``held_out``) the miss rate."""
        rec = json.loads(json.dumps(self.stats))
        rec["box_acceptance"] = self.acceptance()
        if held_out is not None:
            rec["held_out_miss"] = self.miss_rate(held_out)
        return rec
