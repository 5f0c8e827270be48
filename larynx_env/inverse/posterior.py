"""A trained posterior: an ``sbi`` normalizing flow, stored without pickle.

A posterior is two files with a common stem: ``<stem>.json`` (the architecture given to
:func:`sbi.neural_nets.posterior_nn`, the features and vowels it is conditioned on, how
its training voices were simulated, and the training record) and ``<stem>.npz`` (the flow's
``state_dict`` as float32 arrays, the z-scoring of theta and x included). Loading rebuilds
the same network with ``posterior_nn`` and loads the arrays into it (``numpy.load`` with
``allow_pickle=False``).

The flow's condition is the feature vector followed by a one-hot code of the vowel, so one
flow serves every vowel it was trained on.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from sbi.neural_nets import posterior_nn
from sbi.utils import BoxUniform

from ..vocal_tracts import canonical_vowel
from .prior import HIGH, LOW, NAMES
from .sampling import sample_in_box

__all__ = ["Posterior", "box_prior", "DEFAULT_DIR", "default_posterior", "FORMAT"]

#: where the shipped default posteriors live (package data)
DEFAULT_DIR = Path(__file__).resolve().parent / "data"
FORMAT = "larynx-env-inverse-posterior/1"


def box_prior() -> BoxUniform:
    """The box prior as an ``sbi`` distribution (float32)."""
    return BoxUniform(torch.as_tensor(LOW, dtype=torch.float32), torch.as_tensor(HIGH, dtype=torch.float32))


def _builder(arch: dict):
    return posterior_nn(model=arch["model"], hidden_features=int(arch["hidden_features"]),
                        num_transforms=int(arch["num_transforms"]), num_bins=int(arch.get("num_bins", 10)),
                        z_score_theta="independent", z_score_x="independent")


class Posterior:
    """A flow ``q(theta | features, vowel)`` with its metadata.

    Parameters
    ----------
    net : sbi density estimator
    meta : dict
        ``arch`` (posterior_nn arguments), ``features`` (names, in order), ``vowels``
        (canonical codes of the one-hot condition), ``calibrated`` (bool: ``spl`` among the
        features), ``simulation`` (SimConfig fields), ``training`` (record).
    """

    def __init__(self, net, meta: dict):
        self.net = net.eval()
        self.meta = dict(meta)
        self.features = tuple(meta["features"])
        self.vowels = tuple(meta["vowels"])
        self.calibrated = bool(meta["calibrated"])
        self.prior = box_prior()

    # ------------------------------------------------------------------ conditioning
    def vowel_code(self, vowel: str) -> str:
        v = canonical_vowel(vowel)
        if v not in self.vowels:
            raise ValueError(f"vowel: this posterior was trained on the vowels {', '.join(self.vowels)}, got {vowel!r}")
        return v

    def condition(self, x, vowel) -> torch.Tensor:
        """The flow's condition rows ``(m, n_features + n_vowels)`` for features ``x`` (m, n_features)
        and a vowel (one for all rows, or one per row)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        if x.shape[1] != len(self.features):
            raise ValueError(f"x: expected {len(self.features)} features ({', '.join(self.features)}), "
                             f"got {x.shape[1]}")
        vw = [vowel] * len(x) if isinstance(vowel, str) else list(vowel)
        onehot = np.zeros((len(x), len(self.vowels)))
        for i, v in enumerate(vw):
            onehot[i, self.vowels.index(self.vowel_code(v))] = 1.0
        return torch.as_tensor(np.hstack([x, onehot]), dtype=torch.float32)

    # ------------------------------------------------------------------ sampling
    def _draw(self, c: torch.Tensor, n: int, seed=None) -> np.ndarray:
        """``n`` draws ``(m, n, 6)`` per condition row from the flow restricted to the box.

        :func:`larynx_env.inverse.sampling.sample_in_box` draws them (the same rejection
        that :func:`larynx_env.inverse.infer` uses); a row whose condition puts almost all of
        the flow's mass outside the box is filled with draws clipped to it, counted in
        ``last_clipped``.
        """
        out, self.last_clipped = sample_in_box(self.net, c, n, seed=seed)
        return out

    def sample(self, x, vowel: str, n: int = 1000, seed=None) -> np.ndarray:
        """``n`` posterior draws ``(n, 6)`` given one feature vector ``x``."""
        return self.sample_batched(x, vowel, n, seed)[0]

    def sample_batched(self, x, vowel, n: int = 1000, seed=None) -> np.ndarray:
        """``n`` draws for each row of ``x`` (m, n_features): an array ``(m, n, 6)``."""
        return self._draw(self.condition(x, vowel), int(n), seed)

    def log_prob(self, theta, x, vowel: str) -> np.ndarray:
        """log q(theta | x) of rows of ``theta`` (n, 6) given one feature vector (flow density,
        not renormalised to the box)."""
        c = self.condition(x, vowel)
        th = torch.as_tensor(np.atleast_2d(theta), dtype=torch.float32)
        with torch.no_grad():
            return self.net.log_prob(th[None], condition=c[:1]).squeeze(0).double().numpy()

    # ------------------------------------------------------------------ storage
    def save(self, stem) -> tuple[Path, Path]:
        """Write ``<stem>.json`` and ``<stem>.npz``; returns both paths."""
        stem = Path(stem)
        stem.parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: v.detach().cpu().numpy().astype(np.float32) for k, v in self.net.state_dict().items()}
        npz = stem.with_suffix(".npz")
        np.savez_compressed(npz, **arrays)
        js = stem.with_suffix(".json")
        js.write_text(json.dumps({"format": FORMAT, "names": list(NAMES), **self.meta}, indent=1) + "\n")
        return js, npz

    @classmethod
    def load(cls, stem) -> "Posterior":
        """Read a posterior written by :meth:`save` (``stem`` with or without a suffix)."""
        stem = Path(stem)
        if stem.suffix in (".json", ".npz"):
            stem = stem.with_suffix("")
        js, npz = stem.with_suffix(".json"), stem.with_suffix(".npz")
        for p in (js, npz):
            if not p.exists():
                raise FileNotFoundError(f"posterior: {p} does not exist (a posterior is <stem>.json + <stem>.npz)")
        meta = json.loads(js.read_text())
        if meta.get("format") != FORMAT:
            raise ValueError(f"posterior: {js} is not a {FORMAT} file (format {meta.get('format')!r})")
        meta.pop("format")
        meta.pop("names", None)
        d_x = len(meta["features"]) + len(meta["vowels"])
        g = torch.Generator().manual_seed(0)
        net = _builder(meta["arch"])(torch.rand((64, 6), generator=g), torch.randn((64, d_x), generator=g))
        with np.load(npz, allow_pickle=False) as z:
            state = {k: torch.as_tensor(z[k]) for k in z.files}
        ref = net.state_dict()
        state = {k: v.to(ref[k].dtype) if k in ref else v for k, v in state.items()}
        net.load_state_dict(state)
        return cls(net, meta)


_DEFAULT: dict = {}


def default_posterior(calibrated: bool = True) -> Posterior:
    """The shipped default posterior (calibrated: with ``spl``; else level-free), cached."""
    key = "calibrated" if calibrated else "level_free"
    if key not in _DEFAULT:
        stem = DEFAULT_DIR / f"default_{key}"
        if not stem.with_suffix(".json").exists():
            raise FileNotFoundError(f"the default {key} posterior is missing ({stem}.json); "
                                    f"train one with scripts/train_inverse.py")
        _DEFAULT[key] = Posterior.load(stem)
    return _DEFAULT[key]
