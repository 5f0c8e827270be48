"""Batched stepping: advance many independent larynges in one compiled, parallel call."""
from __future__ import annotations

import numba
from numba import njit, prange

from ..kernel import advance
from ..posture_model import posture_advance


@njit(cache=True, parallel=True, error_model="numpy")
def advance_batch(states, tissue, vf, sub, sup, act, pl, noise_w, use_noise, out, status, active):
    """Advance ``states.shape[0]`` simulators by ``pl.shape[1]`` samples each, in parallel.

    Parameters
    ----------
    states : float64[B, STATE_SIZE], updated in place.
    tissue : float64[B, 7, N_TISSUE_PARAMS]
    vf : float64[B, VF_SIZE]
    sub, sup : float64[B, TRACT_SIZE]
    act : float64[B, m, 5] with m = n (per sample) or 1 (held)
    pl : float64[B, n], lung pressure per sample (Pa)
    noise_w : float64[B, n], standard normal draws
    use_noise : bool[B]
    out : float64[B, n, N_OUT] per-sample outputs
    status : int64[B], set to -1 (ok) or the index of the first non-finite sample of each env.
    active : bool[B], envs to advance (the others are left untouched, status -1).

    Each env runs exactly the single-env kernel :func:`larynx_env.kernel.advance`, so the
    results equal separate runs bit for bit.
    """
    for b in prange(states.shape[0]):
        status[b] = -1
        if active[b]:
            status[b] = advance(states[b], tissue[b], vf[b], sub[b], sup[b], act[b], pl[b], noise_w[b],
                                use_noise[b], out[b])


@njit(cache=True, parallel=True, error_model="numpy")
def posture_batch(states, tissue, act, out, status, active):
    """Posture-only steps for a batch (``act`` float64[B, m, 5], ``out`` float64[B, m, N_POSTURE_OUT]).

    Like :meth:`larynx_env.simulator.Simulator.run_posture` for each active env.
    """
    for b in prange(states.shape[0]):
        status[b] = -1
        if active[b]:
            status[b] = posture_advance(states[b], tissue[b], act[b], out[b])


def set_threads(n: int | None) -> int:
    """Set the number of numba threads used by the batched kernels (None = all); returns it."""
    if n is not None:
        numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    return numba.get_num_threads()
