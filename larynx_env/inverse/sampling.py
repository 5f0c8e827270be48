"""Fast draws from a posterior flow restricted to the prior box.

An ``sbi`` flow ``q(theta | x)`` puts some of its mass outside the box prior ("leakage");
the posterior is the flow restricted to the box. :func:`sample_in_box` draws it by
rejection, directly from the flow (``net.sample``: no ``sbi`` accept/reject loop, which
waits without limit when a condition puts almost all its mass outside the box), all
conditions in one batched call per round:

* the first round draws ``n`` per condition row;
* each later round draws, for each row still short, its deficit divided by the acceptance
  rate observed so far for that row (times 1.2, plus 8), rather than another ``n`` for
  every row: when a tenth of the mass leaks, one extra round of about a seventh of ``n``;
* after :data:`MAX_DRAWS_FACTOR` ``* n`` draws of a row, the rest of it is filled with draws
  clipped to the box, counted and reported (the condition is far outside the training
  range).

The flow runs on :data:`SAMPLING_THREADS` torch thread(s) (:func:`torch_threads`):
on the project's loaded 2-core machine one thread costs 10-25 times less CPU time than
two for these small networks (1000 draws: 0.03 against 0.69 CPU s), and is faster in
wall time too.
"""
from __future__ import annotations

import contextlib
import warnings

import numpy as np
import torch

from .prior import HIGH, LOW

__all__ = ["sample_in_box", "torch_threads", "SAMPLING_THREADS", "MAX_DRAWS_FACTOR"]

#: torch threads the flow is sampled with
SAMPLING_THREADS = 1
#: draws per requested draw of a row before the rest of the row is clipped to the box
MAX_DRAWS_FACTOR = 20
_OVERSAMPLE = 1.2
_EXTRA = 8


@contextlib.contextmanager
def torch_threads(n: int):
    """Run the block with ``n`` torch intra-op threads (restored afterwards)."""
    old = torch.get_num_threads()
    if n != old:
        torch.set_num_threads(int(n))
    try:
        yield
    finally:
        if n != old:
            torch.set_num_threads(old)


def _flow_draws(net, condition: torch.Tensor, k: int) -> np.ndarray:
    """``k`` flow draws per condition row, as an array ``(rows, k, dim)``."""
    with torch.no_grad(), warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*triangular_solve is deprecated")
        s = net.sample(torch.Size((int(k),)), condition=condition)        # (k, rows, dim)
    return np.transpose(s.double().numpy(), (1, 0, 2))


def sample_in_box(net, condition: torch.Tensor, n: int, seed=None, low=LOW, high=HIGH,
                  threads: int = SAMPLING_THREADS):
    """``n`` draws per condition row from the flow ``net`` restricted to the box [low, high].

    Parameters
    ----------
    net : sbi conditional density estimator (``net.sample(shape, condition=c)`` returns
        ``(*shape, rows, dim)``)
    condition : torch.Tensor (rows, d)
        The flow's condition rows (:meth:`larynx_env.inverse.posterior.Posterior.condition`).
    n : int
        Draws per row.
    seed : int, optional
        Seed of torch's generator for these draws (the global generator is restored after).
    low, high : array (dim,)
        The box (default: the prior's, ps in Pa).

    Returns
    -------
    (draws, clipped) : (ndarray (rows, n, dim), int)
        The draws, and how many of them were clipped to the box rather than accepted
        (0 unless a row's condition put almost all the flow's mass outside the box).
    """
    n = int(n)
    if n < 1:
        raise ValueError(f"n: must be >= 1, got {n}")
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    m = int(condition.shape[0])
    out = np.empty((m, n, low.size))
    filled = np.zeros(m, dtype=int)
    drawn = np.zeros(m, dtype=int)
    last = [None] * m
    budget = MAX_DRAWS_FACTOR * n
    with torch.random.fork_rng(), torch_threads(threads):
        if seed is not None:
            torch.manual_seed(int(seed))
        need, k = np.arange(m), np.full(m, n)
        while need.size:
            # one call: row i repeated ceil(k_i / base) times, ``base`` draws each
            base = int(max(1, np.min(k)))
            reps = -(-k // base)
            d = _flow_draws(net, condition[torch.as_tensor(np.repeat(need, reps))], base)
            d = d.reshape(-1, d.shape[-1])
            start = 0
            for i, r in zip(need, reps):
                di = d[start:start + r * base]
                start += r * base
                ok = di[np.all((di >= low) & (di <= high), axis=1)][:n - filled[i]]
                out[i, filled[i]:filled[i] + len(ok)] = ok
                filled[i] += len(ok)
                drawn[i] += len(di)
                last[i] = di
            need = np.flatnonzero((filled < n) & (drawn < budget))
            if need.size:
                acc = np.maximum(filled[need], 1) / drawn[need]
                want = np.ceil((n - filled[need]) / acc * _OVERSAMPLE + _EXTRA)
                k = np.minimum(np.minimum(want, budget - drawn[need]), 4 * n + _EXTRA).astype(int)
                k = np.maximum(k, 1)
    clipped = 0
    for i in np.flatnonzero(filled < n):
        rest = n - filled[i]
        src = last[i]
        out[i, filled[i]:] = np.clip(src[np.arange(rest) % len(src)], low, high)
        clipped += rest
    return out, clipped
