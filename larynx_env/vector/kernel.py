"""Batched stepping: advance many independent larynges in one compiled, parallel call."""
from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit, prange

from .. import layout as L
from ..constants import COS_PHI, R_CT, R_TA, T_THETA0
from ..physics.flow import glottal_flow_pre, inverse_reduced_area, noise_lane, viscous_term
from ..physics.checks import posture_check, sample_check, state_finite
from ..physics.kernel import advance
from ..physics.posture_model import (
    N_RATES, RATE_A, RATE_S, SLOPE, STRAIN_K, _CT, _LIG, _MUC, _TA, collision_angles, joints_lane,
    outputs_lane, posture_advance, posture_forces_pre, posture_joints, posture_step_pre, tissue_rates,
)
from ..physics.record import record_sample
from ..physics.rules import apply_rules, rules_lane
from ..physics.tbcm import N_TBCM_COEFS, coefs_lane, cover_geometry, geometry_pre, tbcm_coefficients, tbcm_lane
from ..physics.tissue import (
    AC, ALPHA, B_ACT, BETA, BEXP, EPS1, EPS2, EPS_M, GAMMA, N_TISSUE_PARAMS, N_TISSUES, SIGMA2, SIGMA_M,
    kelvin_lane,
)
from ..physics.tract import SOA_SIZE, glottal_waves, tract_constants, tract_sample, tracts_soa_into, tracts_soa_store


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

    Each env runs exactly the single-env kernel :func:`larynx_env.physics.kernel.advance`, so the
    results equal separate runs bit for bit.
    """
    for b in prange(states.shape[0]):
        status[b] = -1
        if active[b]:
            status[b] = advance(states[b], tissue[b], vf[b], sub[b], sup[b], act[b], pl[b], noise_w[b],
                                use_noise[b], out[b])


#: envs per lane group of :func:`advance_block` (the lanes of its env-minor arrays, ``layout.GL_*``, ``PQ_*``)
LANES = L.LANES
#: doubles per vector register (AVX2): a lane group's glottis steps a multiple of this many lanes
VECTOR = 4

@njit(cache=True, nogil=True, error_model="numpy")
def _load_posture(h, e, st, coef, gm, geo):
    """Lane ``e``'s body-cover parameters and posture-step caches from env state ``st``."""
    for i in range(len(L.GL_BODY)):
        h[L.GL_BODY[i] * LANES + e] = st[L.GL_BODY_STATE[i]]
    for i in range(N_TBCM_COEFS):
        h[L.GL_COEFS[i] * LANES + e] = coef[e, i]
    for i in range(6):
        h[L.GL_GEO[i] * LANES + e] = geo[e, i]
    h[L.GL_GM * LANES + e] = gm[e]


def lane_array() -> np.ndarray:
    """A zeroed glottis array of a lane group (the ``h`` of :func:`load_lane`, :func:`glottis_step`)."""
    return np.zeros(L.GL_ROWS * LANES)


@njit(cache=True, nogil=True, error_model="numpy")
def load_lane(h, e, st, sub, sup, use_noise, coef, gm, geo):
    """Lane ``e`` of the glottis array ``h`` (float64[L.GL_ROWS * LANES]) from env state ``st``
    with tracts ``sub``, ``sup``: mass states, noise memory, last-sample values, the tract
    constants of the flow and the posture-step caches (``coef``, ``gm``, ``geo``: rows ``e``
    of the caller's per-lane arrays)."""
    h[L.GL_INV_AE * LANES + e] = 1.0 / sup[L.TR_A1]
    h[L.GL_INV_AS * LANES + e] = inverse_reduced_area(sup[L.TR_A1], sub[L.TR_A1])
    h[L.GL_USE * LANES + e] = 1.0 if use_noise else 0.0
    for i in range(len(L.GL_CARRY)):
        h[L.GL_CARRY[i] * LANES + e] = st[L.GL_CARRY_STATE[i]]
    _posture_caches(st, e, sup[L.TR_A1], coef, gm, geo)
    _load_posture(h, e, st, coef, gm, geo)


@njit(cache=True, nogil=True, error_model="numpy")
def glottis_step(h, m, mp, ps, pe, ps_plus, pe_minus, w):
    """One sample's glottis of a lane group, what :func:`_lane_group` steps
    (:func:`_glottis_sample`), callable on its own (for profiles of the lane groups)."""
    _glottis_sample(h, m, mp, ps, pe, ps_plus, pe_minus, w)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _glottis_sample(h, m, mp, ps, pe, ps_plus, pe_minus, w):
    """The pressures at the glottis, the incident waves and the noise draws of lanes 0..m-1
    (float64[m] each) into ``h``, then lanes 0..mp-1 stepped (:func:`_glottis_lanes`; lanes
    m..mp-1 are padding: they step their own inputs, and their results are not used)."""
    for e in range(m):
        h[L.GL_PS * LANES + e] = ps[e]
        h[L.GL_PE * LANES + e] = pe[e]
        h[L.GL_PSP * LANES + e] = ps_plus[e]
        h[L.GL_PEM * LANES + e] = pe_minus[e]
        h[L.GL_W * LANES + e] = w[e]
    _glottis_lanes(h, mp)


@njit(cache=True, nogil=True, error_model="numpy")
def _store_glottis(h, e, st):
    """Lane ``e``'s mass states, noise memory and last-sample values back into env state ``st``."""
    for i in range(len(L.GL_CARRY)):
        st[L.GL_CARRY_STATE[i]] = h[L.GL_CARRY[i] * LANES + e]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _glottis_lanes(h, m):
    """The glottis of lanes 0..m-1 for one sample (S2.4-S2.7): TBCM step, membranous area,
    flow and aspiration noise, the single-env functions' arithmetic (:func:`tbcm_lane`,
    :func:`glottal_flow_pre`, :func:`noise_lane`) on the env-minor rows of ``h``. The lanes
    are independent and every row sits at a constant offset of the others, so LLVM runs
    this loop in vector registers across envs (branches become selects)."""
    for e in range(m):
        mass = (h[L.GL_XU * LANES + e], h[L.GL_VU * LANES + e], h[L.GL_XL * LANES + e], h[L.GL_VL * LANES + e],
                h[L.GL_XB * LANES + e], h[L.GL_VB * LANES + e])
        body = (h[L.GL_X01 * LANES + e], h[L.GL_X02 * LANES + e], h[L.GL_LG * LANES + e], h[L.GL_TU * LANES + e],
                h[L.GL_TL * LANES + e], h[L.GL_KU * LANES + e], h[L.GL_KL * LANES + e], h[L.GL_KC * LANES + e],
                h[L.GL_KB * LANES + e])
        coefs = (h[L.GL_SQ_U * LANES + e], h[L.GL_SQ_L * LANES + e], h[L.GL_C_B * LANES + e], h[L.GL_INV_MU * LANES + e],
                 h[L.GL_INV_ML * LANES + e], h[L.GL_INV_MB * LANES + e], h[L.GL_T * LANES + e],
                 h[L.GL_TL_T * LANES + e], h[L.GL_INV_TU * LANES + e], h[L.GL_INV_TL * LANES + e],
                 h[L.GL_C_INV_AE * LANES + e], h[L.GL_INV_SU * LANES + e], h[L.GL_INV_SL * LANES + e])
        geo = (h[L.GL_DU * LANES + e], h[L.GL_DL * LANES + e], h[L.GL_AU * LANES + e],
               h[L.GL_AL * LANES + e], h[L.GL_AREA_U * LANES + e], h[L.GL_AREA_L * LANES + e])
        xu, vu, xl, vl, xb, vb, p_col, gn = tbcm_lane(mass, body, coefs, geo, h[L.GL_PS * LANES + e],
                                                      h[L.GL_PE * LANES + e], True)               # (S2.4)
        h[L.GL_XU * LANES + e] = xu
        h[L.GL_VU * LANES + e] = vu
        h[L.GL_XL * LANES + e] = xl
        h[L.GL_VL * LANES + e] = vl
        h[L.GL_XB * LANES + e] = xb
        h[L.GL_VB * LANES + e] = vb
        h[L.GL_DU * LANES + e] = gn[0]
        h[L.GL_DL * LANES + e] = gn[1]
        h[L.GL_AU * LANES + e] = gn[2]
        h[L.GL_AL * LANES + e] = gn[3]
        h[L.GL_AREA_U * LANES + e] = gn[4]
        h[L.GL_AREA_L * LANES + e] = gn[5]
        am = max(0.0, min(gn[4], gn[5]))                                        # (S2.5, T4)
        ag = am + h[L.GL_APGO * LANES + e]
        ug = glottal_flow_pre(ag, h[L.GL_PSP * LANES + e], h[L.GL_PEM * LANES + e], h[L.GL_INV_AE * LANES + e],
                              h[L.GL_INV_AS * LANES + e], h[L.GL_GM * LANES + e])      # (S2.6)
        u1 = h[L.GL_NZ1 * LANES + e]
        un, u0 = noise_lane(u1, h[L.GL_NZ2 * LANES + e], h[L.GL_NZW * LANES + e], ug, h[L.GL_W * LANES + e])  # (S2.7)
        on = h[L.GL_USE * LANES + e] != 0.0
        h[L.GL_U * LANES + e] = ug + un if on else ug
        h[L.GL_NZ1 * LANES + e] = u0 if on else u1
        h[L.GL_NZ2 * LANES + e] = u1 if on else h[L.GL_NZ2 * LANES + e]
        h[L.GL_NZW * LANES + e] = h[L.GL_W * LANES + e] if on else h[L.GL_NZW * LANES + e]
        h[L.GL_UG * LANES + e] = ug
        h[L.GL_AG * LANES + e] = ag
        h[L.GL_AM * LANES + e] = am
        h[L.GL_PCOL * LANES + e] = p_col


# the posture array's tissue rows (its other rows: layout.PQ_*): parameter j of tissue i
# at row _PQ_TISSUE + i * N_TISSUE_PARAMS + j, rate j (tissue_rates) at _PQ_RATES + i * N_RATES + j
_PQ_TISSUE = L.PQ_TISSUE
_PQ_RATES = _PQ_TISSUE + N_TISSUES * N_TISSUE_PARAMS
_PQ_ROWS = _PQ_RATES + N_TISSUES * N_RATES


@njit(inline="always", error_model="numpy")
def _tp(pq, i, j, e):
    """Parameter ``j`` of tissue ``i`` of lane ``e``."""
    return pq[(_PQ_TISSUE + i * N_TISSUE_PARAMS + j) * LANES + e]


@njit(inline="always", error_model="numpy")
def _rt(pq, i, j, e):
    """Rate ``j`` (:func:`tissue_rates`) of tissue ``i`` of lane ``e``."""
    return pq[(_PQ_RATES + i * N_RATES + j) * LANES + e]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _tissue_lanes(pq, m, i):
    """Kelvin tissue ``i`` (K8-K10, K12) of lanes 0..m-1 and its share of the forces (K9);
    :func:`_posture_lanes` calls it for each tissue in order. The row offsets and branches
    depend on ``i`` only, so the loop over the lanes runs in vector registers; the call sits
    in a loop over the tissues (not written out once per tissue: seven inlined copies made
    the batched kernel's compilation 15 s of CPU time longer)."""
    for e in range(m):
        if i < 3:
            e_i = _rt(pq, i, STRAIN_K, e) * pq[L.THETA * LANES + e]          # (K10)
        elif i == _CT:
            e_i = pq[L.PQ_EPS_CT * LANES + e]
        else:
            e_i = pq[L.STRAIN * LANES + e]                                   # (K12)
        a_i = pq[(L.PQ_ACT + i) * LANES + e] if i < 5 else 0.0
        s_new, sa_new = kelvin_lane(
            pq[(L.SIGMA + i) * LANES + e], pq[(L.SIGMA_A + i) * LANES + e], a_i, e_i,
            _tp(pq, i, SIGMA2, e), _tp(pq, i, EPS1, e), _tp(pq, i, EPS2, e), _tp(pq, i, BEXP, e),
            _tp(pq, i, SIGMA_M, e), _tp(pq, i, B_ACT, e), _tp(pq, i, EPS_M, e),
            _rt(pq, i, RATE_S, e), _rt(pq, i, RATE_A, e), _rt(pq, i, SLOPE, e), True)
        pq[(L.SIGMA + i) * LANES + e] = s_new
        pq[(L.SIGMA_A + i) * LANES + e] = sa_new
        f = _tp(pq, i, AC, e) * s_new                                        # (K9)
        pq[L.PQ_FX * LANES + e] += _tp(pq, i, ALPHA, e) * f                    # fx
        pq[L.PQ_FY * LANES + e] += _tp(pq, i, BETA, e) * f              # fy
        if i != _CT:
            pq[L.PQ_TQ * LANES + e] += _tp(pq, i, GAMMA, e) * f         # tq
        if i == _CT:
            pq[L.PQ_FCT * LANES + e] = f                                  # f_ct
        elif i >= _TA:
            pq[L.PQ_FVF * LANES + e] += f                                 # f_vf


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _posture_lanes(pq, h, m):
    """One posture step of lanes 0..m-1 (none colliding), across the lanes in vector
    registers: Kelvin tissues and forces (K8-K12), joints (P7-P11, P14, P15), outputs (P1,
    P4, P5, P18), rules (R1-R11) and the posture-step caches of the glottis array ``h``
    (:func:`tbcm_coefficients`, :func:`viscous_term`, :func:`cover_geometry`). The
    single-env functions' arithmetic (:func:`kelvin_lane`, :func:`joints_lane`,
    :func:`outputs_lane`, :func:`rules_lane`, :func:`coefs_lane`), in the same order."""
    for e in range(m):
        et = pq[L.EPS_T * LANES + e]
        er = pq[L.EPS_R * LANES + e]
        pq[L.PQ_EPS_CT * LANES + e] = _rt(pq, _CT, STRAIN_K, e) * (et / COS_PHI + R_CT / R_TA * er)   # (K11)
        pq[L.PQ_FX * LANES + e] = 0.0
        pq[L.PQ_FY * LANES + e] = 0.0
        pq[L.PQ_TQ * LANES + e] = 0.0
        pq[L.PQ_FCT * LANES + e] = 0.0
        pq[L.PQ_FVF * LANES + e] = 0.0
    # (K8-K10, K12): the tissues in order, as in one env
    for i in range(N_TISSUES):
        _tissue_lanes(pq, m, i)
    for e in range(m):
        th = pq[L.THETA * LANES + e]
        q = (pq[L.XI * LANES + e], pq[L.DXI * LANES + e], pq[L.PSI * LANES + e], pq[L.DPSI * LANES + e], pq[L.THETA * LANES + e], pq[L.DTHETA * LANES + e],
             pq[L.EPS_T * LANES + e], pq[L.DEPS_T * LANES + e], pq[L.EPS_R * LANES + e], pq[L.DEPS_R * LANES + e])   # XI .. DEPS_R
        xi, dxi, psi, dpsi, thn, dth, etn, det, ern, der = joints_lane(
            q, pq[L.PQ_FX * LANES + e], pq[L.PQ_FY * LANES + e], pq[L.PQ_TQ * LANES + e],
            pq[L.PQ_FCT * LANES + e], pq[L.PQ_FVF * LANES + e], 0.0, 0.0, 0.0, T_THETA0)
        pq[L.XI * LANES + e], pq[L.DXI * LANES + e], pq[L.PSI * LANES + e], pq[L.DPSI * LANES + e] = xi, dxi, psi, dpsi
        pq[L.THETA * LANES + e], pq[L.DTHETA * LANES + e], pq[L.EPS_T * LANES + e], pq[L.DEPS_T * LANES + e] = thn, dth, etn, det
        pq[L.EPS_R * LANES + e], pq[L.DEPS_R * LANES + e] = ern, der
        pq[L.THETA_C * LANES + e] = th                                           # no collision: theta_c = theta
        x02, y02, eps, a_pgo = outputs_lane(thn, xi, psi, etn, ern)
        pq[L.X02 * LANES + e] = x02
        pq[L.Y02 * LANES + e] = y02
        pq[L.STRAIN * LANES + e] = eps
        pq[L.A_PGO * LANES + e] = a_pgo
        a_ta = pq[(L.PQ_ACT + _TA) * LANES + e]
        lg, tg, tl, tu, ml, mu, mb, ku, kl, kc, kb, x01 = rules_lane(
            eps, x02, pq[(L.SIGMA + _TA) * LANES + e], pq[(L.SIGMA + _LIG) * LANES + e],
            pq[(L.SIGMA + _MUC) * LANES + e], pq[(L.PQ_VF + L.VF_L0) * LANES + e], pq[(L.PQ_VF + L.VF_T0) * LANES + e],
            pq[(L.PQ_VF + L.VF_DMUC) * LANES + e], pq[(L.PQ_VF + L.VF_DLIG) * LANES + e], pq[(L.PQ_VF + L.VF_DMUS) * LANES + e], a_ta)
        (pq[L.LG * LANES + e], pq[L.TG * LANES + e], pq[L.TL * LANES + e], pq[L.TU * LANES + e],
         pq[L.ML * LANES + e], pq[L.MU * LANES + e], pq[L.MB * LANES + e]) = lg, tg, tl, tu, ml, mu, mb
        (pq[L.KU * LANES + e], pq[L.KL * LANES + e], pq[L.KC * LANES + e], pq[L.KB * LANES + e],
         pq[L.X01 * LANES + e], pq[L.A_TA * LANES + e]) = ku, kl, kc, kb, x01, a_ta
        c = coefs_lane(tu, tl, x02, x01, mu, ku, ml, kl, mb, kb, pq[L.PQ_AE * LANES + e])
        g = geometry_pre(h[L.GL_XU * LANES + e], h[L.GL_XL * LANES + e], x01, x02, lg, c[11], c[12])
        # the glottis array's copy of the body-cover parameters (as _load_posture)
        (h[L.GL_X01 * LANES + e], h[L.GL_X02 * LANES + e], h[L.GL_LG * LANES + e], h[L.GL_TU * LANES + e],
         h[L.GL_TL * LANES + e]) = x01, x02, lg, tu, tl
        (h[L.GL_KU * LANES + e], h[L.GL_KL * LANES + e], h[L.GL_KC * LANES + e], h[L.GL_KB * LANES + e],
         h[L.GL_APGO * LANES + e]) = ku, kl, kc, kb, a_pgo
        h[L.GL_SQ_U * LANES + e], h[L.GL_SQ_L * LANES + e], h[L.GL_C_B * LANES + e] = c[0], c[1], c[2]
        h[L.GL_INV_MU * LANES + e], h[L.GL_INV_ML * LANES + e], h[L.GL_INV_MB * LANES + e] = c[3], c[4], c[5]
        h[L.GL_T * LANES + e], h[L.GL_TL_T * LANES + e], h[L.GL_INV_TU * LANES + e] = c[6], c[7], c[8]
        h[L.GL_INV_TL * LANES + e], h[L.GL_C_INV_AE * LANES + e], h[L.GL_INV_SU * LANES + e] = c[9], c[10], c[11]
        h[L.GL_INV_SL * LANES + e] = c[12]
        h[L.GL_DU * LANES + e], h[L.GL_DL * LANES + e], h[L.GL_AU * LANES + e] = g[0], g[1], g[2]
        h[L.GL_AL * LANES + e], h[L.GL_AREA_U * LANES + e], h[L.GL_AREA_L * LANES + e] = g[3], g[4], g[5]
        h[L.GL_GM * LANES + e] = viscous_term(tg)


@njit(cache=True, nogil=True, error_model="numpy")
def advance_block(states, tissue, vf, sub, sup, act, pl, noise_w, use_noise, out, status, idx):
    """Advance envs ``idx`` sample by sample together: :func:`larynx_env.physics.kernel.advance` for each.

    The envs run in lane groups of :data:`VECTOR` (:func:`_lane_group`) in the order of
    ``idx``, which the callers sort by posture phase and collision (:func:`_lane_order`: a
    group whose envs all take their posture steps at the same samples steps them across
    its lanes, and its colliding envs iterate their collision angles together; any order
    gives the same results). In a group, each sample's glottis
    (TBCM, membranous area, flow, noise: S2.4-S2.7) runs across the envs in vector registers
    (:func:`_glottis_lanes`, on an env-minor array), and so do the posture steps when every
    env of the group takes one at that sample and none collides (:func:`_posture_lanes`);
    otherwise the posture steps run env by env with the single-env functions, the
    collision angles of the colliding envs iterated together
    (:func:`larynx_env.physics.posture_model.collision_angles`: their iterations
    interleave). Each env's tracts are stepped by the single-env kernel's block
    (:func:`larynx_env.physics.tract.tract_sample`). Every arithmetic expression is the
    single-env one, evaluated in the same order, so each env's results are bit for bit
    those of ``advance``. Arguments as :func:`advance_batch`; ``idx`` (int64[m]) selects
    the envs (their ``status`` entries are set, the others' left alone).
    """
    for i in range(0, idx.shape[0], VECTOR):
        _lane_group(states, tissue, vf, sub, sup, act, pl, noise_w, use_noise, out, status,
                    idx[i:min(idx.shape[0], i + VECTOR)])


@njit(cache=True, nogil=True, error_model="numpy")
def _lane_group(states, tissue, vf, sub, sup, act, pl, noise_w, use_noise, out, status, idx):
    """:func:`advance_block` for one lane group, at most :data:`LANES` envs (a compiled
    function of its own, called only from :func:`advance_block`: one specialisation)."""
    m = idx.shape[0]
    n = pl.shape[1]
    hold = act.shape[1] == 1
    record = out.shape[1] >= n
    wv = np.empty((m, SOA_SIZE))               # each env's tracts in struct-of-arrays form (tracts_soa)
    tcs = [tract_constants(sub[idx[e]], sup[idx[e]], False) for e in range(m)]   # and their constants
    be_s, be_u, p_sub, p_sup = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    phi1, phi2, po = np.empty(m), np.empty(m), np.empty(m)
    ae = np.empty(m)
    coef = np.empty((m, N_TBCM_COEFS))         # tbcm_coefficients of each env
    gm = np.empty(m)
    geo = np.empty((m, 6))                     # cover-mass geometry of each env's current state
    rates = np.empty((m, tissue.shape[1], N_RATES))   # tissue quotients of each env (tissue_rates)
    h = np.zeros(L.GL_ROWS * LANES)               # the glottis of every env, env-minor (_glottis_lanes)
    # lanes stepped: whole vectors, also for an env alone (padding lanes). A trip count
    # known to be a multiple of VECTOR and at most LANES lets LLVM vectorise the lane
    # loops; with mp = 1 for an env alone it vectorised about half as many of them
    # (354 against 658 packed AVX instructions in this function) and the batched env
    # ran ~20 % slower.
    mp = min(LANES, (m + VECTOR - 1) // VECTOR * VECTOR)
    kk = np.empty(m, dtype=np.int64)           # 1-based index of each env's last sample
    wn = np.empty(m)                           # this sample's noise draws
    live = np.ones(m, dtype=np.bool_)
    fail = np.zeros(m, dtype=np.bool_)        # a posture step of this sample was not finite
    for e in range(m):
        g = idx[e]
        st, ps, pu = states[g], sub[g], sup[g]
        w = wv[e]
        tracts_soa_into(w, st[L.F_SUB:L.F_SUB + L.NMAX], st[L.B_SUB:L.B_SUB + L.NMAX], ps,
                        st[L.F_SUP:L.F_SUP + L.NMAX], st[L.B_SUP:L.B_SUP + L.NMAX], pu)
        be_s[e], be_u[e], p_sub[e], p_sup[e] = glottal_waves(w, tcs[e])
        phi1[e], phi2[e], po[e] = st[L.PHI1], st[L.PHI2], st[L.PO]
        ae[e] = pu[L.TR_A1]
        kk[e] = int(st[L.N_SAMPLE])
        load_lane(h, e, st, ps, pu, use_noise[g], coef, gm, geo)
        r = tissue_rates(tissue[g])
        for i in range(r.shape[0]):
            for j in range(N_RATES):
                rates[e, i, j] = r[i, j]
        status[g] = -1
    for e in range(m, mp):                     # padding lanes: lane 0's glottis, held inputs
        for r in range(L.GL_ROWS):
            h[r * LANES + e] = h[r * LANES]
    pq = np.zeros(_PQ_ROWS * LANES)            # the posture steps of the group, env-minor (_posture_lanes)
    for e in range(mp):
        e0 = e if e < m else 0                 # padding lanes: lane 0's env
        g = idx[e0]
        r = rates[e0]
        for i in range(N_TISSUES):
            for j in range(N_TISSUE_PARAMS):
                pq[(_PQ_TISSUE + i * N_TISSUE_PARAMS + j) * LANES + e] = tissue[g, i, j]
            for j in range(N_RATES):
                pq[(_PQ_RATES + i * N_RATES + j) * LANES + e] = r[i, j]
        for j in range(L.VF_SIZE):
            pq[(L.PQ_VF + j) * LANES + e] = vf[g, j]
        pq[L.PQ_AE * LANES + e] = ae[e0]
    pf = np.zeros((m, 5))                      # posture forces of this sample's posture steps
    posture = np.zeros(m, dtype=np.bool_)
    col = np.zeros(m, dtype=np.int64)          # envs whose vocal processes collide ...
    col_th, col_xi, col_out = np.empty(m), np.empty(m), np.empty(m)
    for s in range(n):
        # posture steps (S2.2); the collision angles of the colliding envs are iterated
        # together (their iterations interleave), between their forces and their joints
        npost = 0
        together = True                        # every env of the group steps its posture now, none collides
        for e in range(m):
            posture[e] = False
            if not live[e]:
                together = False
                continue
            kk[e] += 1
            if kk[e] % 5 == 0:
                posture[e] = True
                npost += 1
                together = together and states[idx[e], L.X02] > 0.0   # vp_x of this state (P1)
            else:
                together = False
        if together:
            # the whole group at once, in vector registers (no collision: P12 is not needed)
            for e in range(mp):
                g = idx[e if e < m else 0]
                a = act[g, 0] if hold else act[g, s]
                for i in range(L.PQ_STATE):
                    pq[i * LANES + e] = states[g, i]
                for i in range(5):
                    pq[(L.PQ_ACT + i) * LANES + e] = a[i]
            _posture_lanes(pq, h, mp)
            for e in range(m):
                st = states[idx[e]]
                for i in range(L.PQ_STATE):
                    st[i] = pq[i * LANES + e]
                st[L.N_POSTURE] += 1.0
                _check_posture(st, h, e, fail)
        elif npost > 0:
            ncol = 0
            for e in range(m):
                if not posture[e]:
                    continue
                g = idx[e]
                st = states[g]
                a = act[g, 0] if hold else act[g, s]
                if st[L.X02] > 0.0:            # vp_x of this state (P1): no collision, the whole step
                    posture_step_pre(st, tissue[g], rates[e], a)
                    _posture_done(st, h, e, vf[g], a[4], ae[e], coef, gm, geo, fail)
                else:
                    pf[e, 0], pf[e, 1], pf[e, 2], pf[e, 3], pf[e, 4] = posture_forces_pre(
                        st, tissue[g], rates[e], a)
                    col[ncol] = e
                    col_th[ncol] = st[L.THETA]
                    col_xi[ncol] = st[L.XI]
                    ncol += 1
            if ncol > 0:
                collision_angles(col_th[:ncol], col_xi[:ncol], col_out[:ncol])
                for q in range(ncol):
                    e = col[q]
                    g = idx[e]
                    st = states[g]
                    a = act[g, 0] if hold else act[g, s]
                    posture_joints(st, pf[e, 0], pf[e, 1], pf[e, 2], pf[e, 3], pf[e, 4], np.bool_(True), col_out[q])
                    _posture_done(st, h, e, vf[g], a[4], ae[e], coef, gm, geo, fail)
        # glottis of every env (S2.3-S2.7, W7), across envs
        for e in range(m):
            wn[e] = noise_w[idx[e], s]
        _glottis_sample(h, m, mp, p_sub, p_sup, be_s, be_u, wn)
        # both tracts of each env (S2.8: first half-step, W5a-c, second half-step), as advance
        for e in range(m):
            if not live[e]:
                continue
            g = idx[e]
            u = h[L.GL_U * LANES + e]
            be_s[e], be_u[e], p_sub[e], p_sup[e], phi1[e], phi2[e], po[e], u_lips = tract_sample(
                wv[e], tcs[e], u, pl[g, s], be_s[e], be_u[e], phi1[e], phi2[e], po[e], False)   # (S2.8, W7)
            if record:
                record_sample(out[g], s, h[L.GL_AG * LANES + e], h[L.GL_AM * LANES + e], h[L.GL_APGO * LANES + e], u,
                              h[L.GL_UG * LANES + e], po[e], p_sub[e], p_sup[e], h[L.GL_XU * LANES + e],
                              h[L.GL_XL * LANES + e], h[L.GL_XB * LANES + e], states[g, L.STRAIN], states[g, L.X02],
                              h[L.GL_PCOL * LANES + e], u_lips, pl[g, s])
            if fail[e] or not sample_check(h[L.GL_XU * LANES + e], u, h[L.GL_PCOL * LANES + e], h[L.GL_AG * LANES + e],
                                           po[e], p_sub[e], p_sup[e], u_lips):
                status[g] = s                  # stop this env here, as advance returns
                live[e] = False
                _store_lane(states[g], h, wv, phi1, phi2, po, kk, e, sub[g], sup[g])
    for e in range(m):
        if live[e]:
            st = states[idx[e]]
            _store_lane(st, h, wv, phi1, phi2, po, kk, e, sub[idx[e]], sup[idx[e]])
            if n > 0 and not state_finite(st):
                status[idx[e]] = n - 1


@njit(cache=True, nogil=True, error_model="numpy")
def _posture_done(st, h, e, vf, a_ta, ae, coef, gm, geo, fail):
    """After lane ``e``'s posture step: the rules (R1-R11), the posture-step caches into the
    glottis array, and the posture check (which, like the caches, reads the mass states)."""
    apply_rules(st, vf, a_ta)
    _check_posture(st, h, e, fail)             # (writes back the mass states the caches read too)
    _posture_caches(st, e, ae, coef, gm, geo)
    _load_posture(h, e, st, coef, gm, geo)


@njit(cache=True, nogil=True, error_model="numpy")
def _check_posture(st, h, e, fail):
    """:func:`posture_check` of lane ``e``'s env after its posture step, with the mass
    states it reads written back from the glottis array; ``fail[e]`` set if not finite."""
    for i in range(6):
        st[L.GL_MASS_STATE[i]] = h[L.GL_MASS[i] * LANES + e]
    if not posture_check(st):
        fail[e] = True


@njit(cache=True, nogil=True, error_model="numpy")
def _store_lane(st, h, wv, phi1, phi2, po, kk, e, ps, pu):
    """Everything lane ``e`` of :func:`_lane_group` holds back into env state ``st``."""
    st[L.N_SAMPLE] = kk[e]
    _store_glottis(h, e, st)
    tracts_soa_store(wv[e], st[L.F_SUB:L.F_SUB + L.NMAX], st[L.B_SUB:L.B_SUB + L.NMAX], int(ps[L.TR_N]),
                     st[L.F_SUP:L.F_SUP + L.NMAX], st[L.B_SUP:L.B_SUP + L.NMAX], int(pu[L.TR_N]))
    st[L.PHI1], st[L.PHI2], st[L.PO] = phi1[e], phi2[e], po[e]


@njit(cache=True, nogil=True, error_model="numpy")
def _posture_caches(st, e, ae, coef, gm, geo):
    """Env ``e``'s quantities that change only at posture steps (as :func:`advance` keeps them)."""
    tbcm_coefficients(st, ae, coef[e])
    gm[e] = viscous_term(st[L.TG])
    geo[e, 0], geo[e, 1], geo[e, 2], geo[e, 3], geo[e, 4], geo[e, 5] = cover_geometry(st, coef[e])


#: status of an env whose recorded outputs are not all finite while its state stayed
#: bounded; no longer produced (kept for compatibility): the kernels now stop an env at
#: the first sample with a non-finite output or state and return that sample's index
NONFINITE = -2


def advance_blocks(states, tissue, vf, sub, sup, act, pl, noise_w, use_noise, out, status, active, block):
    """:func:`advance_batch` with the active envs cut into blocks of ``block``, each block
    run by :func:`advance_block` (its envs ordered by posture phase and collision, in lane
    groups of :data:`VECTOR`: the glottis of a group in vector registers, and its posture
    steps too where the group's envs are at the same phase and none collides). Equal to
    ``advance_batch`` bit for bit, statuses included (-1 for the inactive envs).

    On one numba thread the blocks run one after the other from here, as
    :func:`lane_plan` assigns the envs: a block's last lane group of at most
    :data:`ALONE_MAX` envs runs them through the single-env kernel instead (``advance``,
    called as the simulator calls it: no other specialisation of it). On more threads the
    blocks run in parallel, every env in a lane group (:func:`_advance_blocks_parallel`,
    compiled on the first call with more than one thread: a process that stays on one
    thread never compiles it; an env run alone from here would wait for the parallel
    region and then run on one thread).
    """
    if numba.get_num_threads() > 1:
        _advance_blocks_parallel(states, tissue, vf, sub, sup, act, pl, noise_w, use_noise, out, status, active,
                                 block)
        return
    status[:] = -1
    blocks, alone = lane_plan(states, np.flatnonzero(active), block)
    for sel in blocks:
        advance_block(states, tissue, vf, sub, sup, act, pl, noise_w, use_noise, out, status, sel)
    advance_each(states, tissue, vf, sub, sup, act, pl, noise_w, use_noise, out, status, alone)


def advance_each(states, tissue, vf, sub, sup, act, pl, noise_w, use_noise, out, status, envs) -> None:
    """The single-env kernel ``advance`` for each env of ``envs`` (ints), called from
    Python with the simulator's argument types (``out[g]`` column-major as the
    simulator's, for ``out`` as :func:`advance_batch` takes it from the vector env: one
    compiled specialisation, no other); their ``status`` entries set, as
    :func:`advance_batch` sets them. For :func:`advance_blocks`' envs alone and the vector
    env's steps while the batched kernels compile."""
    for g in envs:
        status[g] = advance(states[g], tissue[g], vf[g], sub[g], sup[g], act[g], pl[g], noise_w[g], use_noise[g],
                            out[g])


#: a block's last lane group of at most this many envs (of :data:`VECTOR` lanes) runs them
#: through the single-env kernel instead, on one thread (:func:`lane_plan`)
ALONE_MAX = 2


def lane_plan(states, idx, block: int) -> tuple[list, list]:
    """Where :func:`advance_blocks` steps the envs ``idx`` on one thread: ``(blocks, alone)``.

    ``idx`` (int64) is cut into blocks of ``block`` envs, each ordered by
    :func:`_lane_order`; ``blocks`` holds each block's envs for :func:`advance_block`
    (int64 arrays), in whole lane groups of :data:`VECTOR` but for a last group of more
    than :data:`ALONE_MAX` envs, and ``alone`` the envs of a block's last group of at most
    :data:`ALONE_MAX` (a list of ints), for the single-env kernel: a group steps all its
    lanes, and for one or two envs the padding lanes cost more than the lanes save.
    Measured in one process (kernel CPU per env-step of the whole vector env, one thread,
    PitchTarget after 30 steps of one random action per env, 5 action seeds), with the
    last group's envs alone against the padded group: a group of 1 env (5 and 9 envs)
    7-14 % less, of 2 envs (6 envs) 1-12 % less, of 3 envs (7 envs) 3-19 % more in 4 of
    the 5 seeds (5 % less in one).
    """
    blocks, alone = [], []
    for a in range(0, idx.shape[0], block):
        sel = _lane_order(states, idx[a:a + block])
        k = sel.shape[0] % VECTOR
        if 0 < k <= ALONE_MAX:
            alone += sel[sel.shape[0] - k:].tolist()
            sel = sel[:sel.shape[0] - k]
        if sel.shape[0]:
            blocks.append(sel)
    return blocks, alone


@njit(cache=True, parallel=True, error_model="numpy")
def _advance_blocks_parallel(states, tissue, vf, sub, sup, act, pl, noise_w, use_noise, out, status, active, block):
    """:func:`advance_blocks` with the blocks in parallel (numba threads)."""
    for b in range(states.shape[0]):
        status[b] = -1
    idx = np.flatnonzero(active)
    nb = (idx.shape[0] + block - 1) // block
    for ib in prange(nb):
        advance_block(states, tissue, vf, sub, sup, act, pl, noise_w, use_noise, out, status,
                      _lane_order(states, idx[ib * block:min(idx.shape[0], (ib + 1) * block)]))


@njit(cache=True, nogil=True, error_model="numpy")
def _lane_order(states, sel):
    """Envs ``sel`` ordered for lane groups: by posture phase (N_SAMPLE mod 5), and in each
    phase the envs whose vocal processes collide now (x02 <= 0, P1) after those that do not;
    envs of one class in their order in ``sel`` (a stable counting sort).

    A group of one phase and no collision steps its posture steps across its lanes
    (:func:`_posture_lanes`), and a group of colliding envs iterates their collision angles
    together (:func:`collision_angles`); a group that mixes the two does neither (its
    posture steps run env by env, a colliding env's iteration alone). With the colliding
    envs grouped apart, the batched kernel took 26 % less CPU per env-step (64 and 8
    PitchTarget envs after 30 random steps, 9 of 64 colliding). The order does not change
    any env's results (each env's arithmetic is its own)."""
    key = np.empty(sel.shape[0], dtype=np.int64)
    for q in range(sel.shape[0]):
        st = states[sel[q]]
        key[q] = int(st[L.N_SAMPLE]) % 5 * 2 + (1 if st[L.X02] <= 0.0 else 0)
    out = np.empty_like(sel)
    k = 0
    for p in range(10):
        for q in range(sel.shape[0]):
            if key[q] == p:
                out[k] = sel[q]
                k += 1
    return out


def block_size(num_active: int, threads: int, max_block: int = 64) -> int:
    """Envs per block of :func:`advance_blocks`: all threads busy, blocks of at most ``max_block``."""
    per_thread = math.ceil(num_active / max(1, threads))
    if per_thread <= 0:
        return 1
    return max(1, min(max_block, math.ceil(per_thread / math.ceil(per_thread / max_block))))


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
