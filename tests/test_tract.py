"""The wave-reflection tracts (docs/model.md §8): the struct-of-arrays stepping of the
kernels against the section-ordered reference step, and the junction's algebra.

* The kernels' form (:func:`tracts_soa`, the two half-steps, the boundary conditions as
  :func:`larynx_env.physics.kernel.advance` applies them) gives the waves, lip-radiation
  memory and lip output of :func:`tract_step` bit for bit, for tracts that fit the short
  lanes (the shipped ones) and for longer ones (up to NMAX sections each).
* The one-multiplier junction (W4) equals the textbook (1 + r) f - r b, r f + (1 - r) b to
  round-off.
"""
from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from larynx_env import layout as L
from larynx_env.physics.tract import (
    SOA_BE, SOA_BO, SOA_FE, SOA_FO, SOA_SHORT, _scatter, boundary_coefficients, soa_half_step_even,
    soa_half_step_odd, lip_volume_velocity, tract_parameters, tract_step, tracts_soa, tracts_soa_store,
)


@njit  # not cached: a cached copy would keep an edited tract.py's old code inlined
def _soa_run(state, sub, sup, u, pl):
    """The tract part of the kernel's sample loop, ``u.shape[0]`` samples; returns u_lips."""
    ns, nu = int(sub[L.TR_N]), int(sup[L.TR_N])
    hs, hu = ns // 2, nu // 2
    f_sub = state[L.F_SUB:L.F_SUB + L.NMAX]
    b_sub = state[L.B_SUB:L.B_SUB + L.NMAX]
    f_sup = state[L.F_SUP:L.F_SUP + L.NMAX]
    b_sup = state[L.B_SUP:L.B_SUP + L.NMAX]
    w = tracts_soa(f_sub, b_sub, sub, f_sup, b_sup, sup)
    e_s, u0, e_u = hs - 1, hs, hs + hu - 1
    short = hs + hu <= SOA_SHORT
    k_s, g_s, lung, _ = boundary_coefficients(sub)
    k_u, g_u, _, lip = boundary_coefficients(sup)
    out = np.empty(u.shape[0])
    for s in range(u.shape[0]):
        be_s, be_u = w[SOA_BE], w[SOA_BE + u0]
        b_end = w[SOA_BO + e_u]
        soa_half_step_odd(w, short)
        w[SOA_FE] = k_s * u[s] + g_s * be_s
        w[SOA_FE + u0] = k_u * u[s] + g_u * be_u
        w[SOA_BO + e_s] = pl[s] + lung * w[SOA_FO + e_s]
        w[SOA_BO + e_u] = sup[L.TR_G2] * state[L.PHI2] + sup[L.TR_G1] * state[L.PHI1] + sup[L.TR_G3] * b_end
        soa_half_step_even(w, short)
        state[L.PO] = sup[L.TR_L2] * state[L.PHI2] + sup[L.TR_L1] * state[L.PHI1] + sup[L.TR_L3] * state[L.PO]
        state[L.PHI2] = state[L.PHI1]
        state[L.PHI1] = w[SOA_FO + e_u]
        out[s] = lip * (w[SOA_FO + e_u] - w[SOA_BO + e_u])
    tracts_soa_store(w, f_sub, b_sub, ns, f_sup, b_sup, nu)
    return out


@njit  # not cached: a cached copy would keep an edited tract.py's old code inlined
def _reference_run(state, sub, sup, u, pl):
    f_sub = state[L.F_SUB:L.F_SUB + L.NMAX]
    b_sub = state[L.B_SUB:L.B_SUB + L.NMAX]
    f_sup = state[L.F_SUP:L.F_SUP + L.NMAX]
    b_sup = state[L.B_SUP:L.B_SUP + L.NMAX]
    out = np.empty(u.shape[0])
    for s in range(u.shape[0]):
        tract_step(f_sub, b_sub, sub, u[s], pl[s], state, True)
        tract_step(f_sup, b_sup, sup, u[s], 0.0, state, False)
        out[s] = lip_volume_velocity(f_sup, b_sup, sup)
    return out


def _areas(rng, n):
    return 1e-4 * rng.uniform(0.3, 5.0, n)


@pytest.mark.parametrize("ns, nu", [(38, 44), (38, 46), (30, 36), (64, 64), (40, 62), (2, 2)])
def test_soa_tracts_equal_tract_step_bit_for_bit(ns, nu):
    rng = np.random.default_rng(ns * 100 + nu)
    sub = tract_parameters(_areas(rng, ns), 0.01, "sub")
    sup = tract_parameters(_areas(rng, nu), 0.004, "supra")
    state = np.zeros(L.STATE_SIZE)
    state[L.F_SUB:L.F_SUB + ns] = rng.normal(size=ns) * 100.0
    state[L.B_SUB:L.B_SUB + ns] = rng.normal(size=ns) * 100.0
    state[L.F_SUP:L.F_SUP + nu] = rng.normal(size=nu) * 100.0
    state[L.B_SUP:L.B_SUP + nu] = rng.normal(size=nu) * 100.0
    state[L.PHI1], state[L.PHI2], state[L.PO] = rng.normal(size=3)
    u = rng.normal(size=300) * 1e-4
    pl = 800.0 + rng.normal(size=300)
    s_ref, s_soa = state.copy(), state.copy()
    lips_ref = _reference_run(s_ref, sub, sup, u, pl)
    lips_soa = _soa_run(s_soa, sub, sup, u, pl)
    assert s_soa.tobytes() == s_ref.tobytes()            # waves, lip-radiation memory, P_o
    assert lips_soa.tobytes() == lips_ref.tobytes()
    assert np.abs(s_soa[L.F_SUP:L.F_SUP + nu]).max() > 0.0


def test_one_multiplier_junction_equals_textbook_form():
    rng = np.random.default_rng(1)
    n = 2000
    f = rng.normal(size=n)
    b = rng.normal(size=n)
    att = rng.uniform(0.9, 1.0, n)
    refl = rng.uniform(-0.9, 0.9, n)
    for j in range(0, n - 1, 2):
        ff, bb = f.copy(), b.copy()
        _scatter(ff, bb, att, refl, j)
        fa, ba, r = att[j] * f[j], att[j + 1] * b[j + 1], refl[j]
        scale = abs(fa) + abs(ba)
        assert abs(ff[j + 1] - ((1.0 + r) * fa - r * ba)) <= 4e-16 * scale
        assert abs(bb[j] - (r * fa + (1.0 - r) * ba)) <= 4e-16 * scale
