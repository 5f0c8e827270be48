"""Recording of the per-sample outputs (columns ``layout.OUT_*``), shared by the kernels.

The single-env kernel (:func:`larynx_env.physics.kernel.advance`), the batched lane
groups (:func:`larynx_env.vector.kernel.advance_block`) and the bilateral kernel
(:func:`larynx_env.physics.bilateral_kernel.advance_bilateral`) all write a sample's row
``o[s]`` of an output array ``o`` (float64[n, N_OUT] of any strides: the simulator's
:func:`output_buffer`, the batched kernels' per-env rows) with these helpers, inlined (a few stores: a compiled function of their own would be
compiled again for each output layout and linked into each kernel).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .. import layout as L


def output_buffer(n: int, n_out: int = L.N_OUT, record: bool = True) -> np.ndarray:
    """The output array a phonation kernel records ``n`` samples into: float64[m, n_out],
    column-major (each signal contiguous), with m = n rows, or two rows that the kernel
    skips when not recording (a kernel records only into an array of at least ``n``
    rows), and never fewer than two.

    So that every run of the simulator calls one compiled specialisation of its kernel:
    numba types a column-major array of at least two rows as Fortran-ordered ('F'), but
    one of zero rows or one row, contiguous both ways, as C-ordered ('C'), which would
    compile the kernel again. Callers take the first ``n`` rows (or none) of it.
    """
    rows = max(n, 2) if record else 2
    return np.empty((n_out, rows)).T


@njit(nogil=True, error_model="numpy", inline="always")
def record_glottis(o, s, ag, am, a_pgo, u, ug, xu, xl, xb, strain, x02, p_col, pl):
    """The columns known after the glottis update of sample ``s`` (S2.2-S2.7)."""
    o[s, L.OUT_AG] = ag
    o[s, L.OUT_AM] = am
    o[s, L.OUT_APGO] = a_pgo
    o[s, L.OUT_U] = u
    o[s, L.OUT_UG] = ug
    o[s, L.OUT_XU] = xu
    o[s, L.OUT_XL] = xl
    o[s, L.OUT_XB] = xb
    o[s, L.OUT_STRAIN] = strain
    o[s, L.OUT_X02] = x02
    o[s, L.OUT_PCOL] = p_col
    o[s, L.OUT_PL] = pl


@njit(nogil=True, error_model="numpy", inline="always")
def record_tracts(o, s, po, p_sub, p_sup, u_lips):
    """The columns known after the tract update of sample ``s`` (S2.8, W7)."""
    o[s, L.OUT_PO] = po
    o[s, L.OUT_PSUB] = p_sub
    o[s, L.OUT_PSUP] = p_sup
    o[s, L.OUT_ULIPS] = u_lips


@njit(nogil=True, error_model="numpy", inline="always")
def record_sample(o, s, ag, am, a_pgo, u, ug, po, p_sub, p_sup, xu, xl, xb, strain, x02, p_col, u_lips, pl):
    """All ``N_OUT`` columns of sample ``s``."""
    record_glottis(o, s, ag, am, a_pgo, u, ug, xu, xl, xb, strain, x02, p_col, pl)
    record_tracts(o, s, po, p_sub, p_sup, u_lips)
