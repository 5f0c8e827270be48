"""Batched stepping: advance many independent larynges in one compiled, parallel call."""
from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit, prange

from .. import layout as L
from ..constants import C_AIR, R_GLOTTIS, R_LUNG, RHO
from ..physics.flow import aspiration_noise, glottal_flow_pre, inverse_reduced_area, viscous_term
from ..physics.kernel import advance, posture_check, sample_check, state_finite
from ..physics.posture_model import (
    collision_angles, posture_advance, posture_forces_pre, posture_joints, tissue_rates, vp_x,
)
from ..physics.record import record_glottis, record_tracts
from ..physics.rules import apply_rules
from ..physics.tbcm import N_TBCM_COEFS, cover_geometry, tbcm_advance, tbcm_coefficients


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


@njit(cache=True, nogil=True, error_model="numpy")
def _soa_params(tp, idx, n):
    """Attenuations and reflection coefficients of the tracts of envs ``idx``, float64[n, m] each."""
    m = idx.shape[0]
    att = np.empty((n, m))
    refl = np.zeros((n, m))
    for e in range(m):
        for j in range(n):
            att[j, e] = tp[idx[e], L.TR_ATT + j]
        for j in range(n - 1):
            refl[j, e] = tp[idx[e], L.TR_REFL + j]
    return att, refl


@njit(cache=True, nogil=True, error_model="numpy")
def _half_step(f, b, att, refl, j0, n):
    """Junctions j0, j0 + 2, ... of a tract for every env of a block (W4, the expressions of
    :func:`larynx_env.physics.tract._scatter`), env-minor arrays."""
    m = f.shape[1]
    for j in range(j0, n - 1, 2):
        for e in range(m):                     # independent lanes: vectorised across envs
            fa = att[j, e] * f[j, e]
            ba = att[j + 1, e] * b[j + 1, e]
            d = refl[j, e] * (fa - ba)
            f[j + 1, e] = fa + d
            b[j, e] = ba + d


@njit(cache=True, nogil=True, error_model="numpy")
def _half_step_shared(f, b, att, refl, j0, n):
    """:func:`_half_step` for a block whose envs share one tract (``att``, ``refl`` 1-D):
    the coefficients of a junction are loaded once for all envs (same arithmetic)."""
    m = f.shape[1]
    for j in range(j0, n - 1, 2):
        r = refl[j]
        a0 = att[j]
        a1 = att[j + 1]
        for e in range(m):
            fa = a0 * f[j, e]
            ba = a1 * b[j + 1, e]
            d = r * (fa - ba)
            f[j + 1, e] = fa + d
            b[j, e] = ba + d


@njit(cache=True, nogil=True, error_model="numpy")
def _same_rows(tp, idx):
    """Whether the tracts ``tp[idx]`` are one and the same (every parameter equal)."""
    for e in range(1, idx.shape[0]):
        for j in range(tp.shape[1]):
            if tp[idx[e], j] != tp[idx[0], j]:
                return False
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def advance_block(states, tissue, vf, sub, sup, act, pl, noise_w, use_noise, out, status, idx):
    """Advance envs ``idx`` sample by sample together: :func:`larynx_env.physics.kernel.advance` for each.

    The glottis of each env (posture, rules, body-cover model, flow, noise) runs the
    single-env functions; at a posture sample the collision angles of all colliding envs
    are iterated together (:func:`larynx_env.physics.posture_model.collision_angles`). The sub-
    and supraglottal travelling waves of the block live in env-minor arrays
    ``[section, env]``, so each junction update (W4-W6) runs over all envs of the block in
    vector registers (with the coefficients loaded once per junction when the envs share
    a tract). Every arithmetic expression is the single-env one, evaluated in the same
    order, so each env's results are bit for bit those of ``advance`` (all envs must have
    tracts with the same numbers of sections).
    Arguments as :func:`advance_batch`; ``idx`` (int64[m]) selects the envs.
    """
    m = idx.shape[0]
    n = pl.shape[1]
    hold = act.shape[1] == 1
    ns = int(sub[idx[0], L.TR_N])
    nu = int(sup[idx[0], L.TR_N])
    att_s, refl_s = _soa_params(sub, idx, ns)
    att_u, refl_u = _soa_params(sup, idx, nu)
    shared = _same_rows(sub, idx) and _same_rows(sup, idx)     # the usual case: one vowel for all
    att_s1, refl_s1 = att_s[:, 0].copy(), refl_s[:, 0].copy()
    att_u1, refl_u1 = att_u[:, 0].copy(), refl_u[:, 0].copy()
    f_s = np.empty((ns, m))
    b_s = np.empty((ns, m))
    f_u = np.empty((nu, m))
    b_u = np.empty((nu, m))
    k_s = np.empty(m)                          # (W5a) coefficient of u, per env
    k_u = np.empty(m)
    g_s = np.empty(m)                          # R_glottis * a_1
    g_u = np.empty(m)
    lung = np.empty(m)                         # R_lung * a_N (W5b)
    lip = np.empty(m)                          # A_N / (rho c) (W7)
    g1, g2, g3 = np.empty(m), np.empty(m), np.empty(m)
    l1, l2, l3 = np.empty(m), np.empty(m), np.empty(m)
    phi1, phi2, po = np.empty(m), np.empty(m), np.empty(m)
    ae, inv_ae, inv_a_star = np.empty(m), np.empty(m), np.empty(m)
    coef = np.empty((m, N_TBCM_COEFS))         # tbcm_coefficients of each env
    gm = np.empty(m)
    geo = np.empty((m, 6))                     # cover-mass geometry of each env's current state
    rates = np.empty((m, tissue.shape[1], 4))  # tissue quotients of each env (tissue_rates)
    u = np.zeros(m)
    live = np.ones(m, dtype=np.bool_)
    fail = np.zeros(m, dtype=np.bool_)        # a posture step of this sample was not finite
    for e in range(m):
        g = idx[e]
        st, ps, pu = states[g], sub[g], sup[g]
        for j in range(ns):
            f_s[j, e] = st[L.F_SUB + j]
            b_s[j, e] = st[L.B_SUB + j]
        for j in range(nu):
            f_u[j, e] = st[L.F_SUP + j]
            b_u[j, e] = st[L.B_SUP + j]
        k_s[e] = ps[L.TR_SIGN] * RHO * C_AIR / ps[L.TR_A1]
        k_u[e] = pu[L.TR_SIGN] * RHO * C_AIR / pu[L.TR_A1]
        g_s[e] = R_GLOTTIS * att_s[0, e]
        g_u[e] = R_GLOTTIS * att_u[0, e]
        lung[e] = R_LUNG * att_s[ns - 1, e]
        lip[e] = pu[L.TR_AREA + nu - 1] / (RHO * C_AIR)
        g1[e], g2[e], g3[e] = pu[L.TR_G1], pu[L.TR_G2], pu[L.TR_G3]
        l1[e], l2[e], l3[e] = pu[L.TR_L1], pu[L.TR_L2], pu[L.TR_L3]
        phi1[e], phi2[e], po[e] = st[L.PHI1], st[L.PHI2], st[L.PO]
        ae[e], inv_ae[e] = pu[L.TR_A1], 1.0 / pu[L.TR_A1]
        inv_a_star[e] = inverse_reduced_area(pu[L.TR_A1], ps[L.TR_A1])
        _posture_caches(st, e, ae[e], coef, gm, geo)
        rates[e] = tissue_rates(tissue[g])
        status[g] = -1
    pf = np.zeros((m, 5))                      # posture forces of this sample's posture steps
    posture = np.zeros(m, dtype=np.bool_)
    col = np.zeros(m, dtype=np.int64)          # envs whose vocal processes collide ...
    col_th, col_xi, col_out = np.empty(m), np.empty(m), np.empty(m)
    th_c = np.empty(m)
    for s in range(n):
        # posture steps (S2.2): forces of every env, then the collision angles of the
        # colliding ones together (their iterations interleave), then the joints
        ncol = 0
        for e in range(m):
            posture[e] = False
            if not live[e]:
                continue
            g = idx[e]
            st = states[g]
            k = int(st[L.N_SAMPLE]) + 1
            st[L.N_SAMPLE] = k
            if k % 5 == 0:
                a = act[g, 0] if hold else act[g, s]
                posture[e] = True
                pf[e, 0], pf[e, 1], pf[e, 2], pf[e, 3], pf[e, 4] = posture_forces_pre(st, tissue[g], rates[e],
                                                                                      a)
                th_c[e] = st[L.THETA]
                if st[L.X02] <= 0.0:           # vp_x of this state (P1)
                    col[ncol] = e
                    col_th[ncol] = st[L.THETA]
                    col_xi[ncol] = st[L.XI]
                    ncol += 1
        if ncol > 0:
            collision_angles(col_th[:ncol], col_xi[:ncol], col_out[:ncol])
            for q in range(ncol):
                th_c[col[q]] = col_out[q]
        # glottis of every env (S2.2-S2.7)
        for e in range(m):
            if not live[e]:
                continue
            g = idx[e]
            st = states[g]
            if posture[e]:
                a = act[g, 0] if hold else act[g, s]
                posture_joints(st, pf[e, 0], pf[e, 1], pf[e, 2], pf[e, 3], pf[e, 4],
                               st[L.X02] <= 0.0, th_c[e])
                apply_rules(st, vf[g], a[4])
                _posture_caches(st, e, ae[e], coef, gm, geo)
                if not posture_check(st):
                    fail[e] = True
            ps_plus = b_s[0, e]
            pe_minus = b_u[0, e]
            p_col, gn = tbcm_advance(st, ps_plus + f_s[0, e], pe_minus + f_u[0, e], coef[e],
                                     (geo[e, 0], geo[e, 1], geo[e, 2], geo[e, 3], geo[e, 4], geo[e, 5]))
            geo[e, 0], geo[e, 1], geo[e, 2], geo[e, 3], geo[e, 4], geo[e, 5] = gn
            am = max(0.0, min(gn[4], gn[5]))
            ag = am + st[L.A_PGO]
            ug = glottal_flow_pre(ag, ps_plus, pe_minus, inv_ae[e], inv_a_star[e], gm[e])
            ue = ug
            if use_noise[g]:
                ue += aspiration_noise(st, ug, noise_w[g, s])
            u[e] = ue
            st[L.U_LAST] = ue
            st[L.P_COL] = p_col
            st[L.AM_LAST] = am
            o = out[g]
            if o.shape[0] > 0:
                record_glottis(o, s, ag, am, st[L.A_PGO], ue, ug, st[L.XU], st[L.XL], st[L.XB], st[L.STRAIN],
                               st[L.X02], p_col, pl[g, s])
        # both tracts of every env (S2.8: W5, W6), across envs
        for e in range(m):
            f_s[0, e] = k_s[e] * u[e] + g_s[e] * b_s[0, e]
            f_u[0, e] = k_u[e] * u[e] + g_u[e] * b_u[0, e]
        if shared:
            _half_step_shared(f_s, b_s, att_s1, refl_s1, 1, ns)
            _half_step_shared(f_u, b_u, att_u1, refl_u1, 1, nu)
        else:
            _half_step(f_s, b_s, att_s, refl_s, 1, ns)
            _half_step(f_u, b_u, att_u, refl_u, 1, nu)
        for e in range(m):
            b_s[ns - 1, e] = pl[idx[e], s] + lung[e] * f_s[ns - 1, e]
            b_u[nu - 1, e] = g2[e] * phi2[e] + g1[e] * phi1[e] + g3[e] * b_u[nu - 1, e]
        if shared:
            _half_step_shared(f_s, b_s, att_s1, refl_s1, 0, ns)
            _half_step_shared(f_u, b_u, att_u1, refl_u1, 0, nu)
        else:
            _half_step(f_s, b_s, att_s, refl_s, 0, ns)
            _half_step(f_u, b_u, att_u, refl_u, 0, nu)
        for e in range(m):
            po[e] = l2[e] * phi2[e] + l1[e] * phi1[e] + l3[e] * po[e]
            phi2[e] = phi1[e]
            phi1[e] = f_u[nu - 1, e]
        for e in range(m):
            if not live[e]:
                continue
            g = idx[e]
            st = states[g]
            o = out[g]
            p_sub = b_s[0, e] + f_s[0, e]
            p_sup = b_u[0, e] + f_u[0, e]
            u_lips = lip[e] * (f_u[nu - 1, e] - b_u[nu - 1, e])
            if o.shape[0] > 0:
                record_tracts(o, s, po[e], p_sub, p_sup, u_lips)
            ag = st[L.AM_LAST] + st[L.A_PGO]
            if fail[e] or not sample_check(st[L.XU], u[e], st[L.P_COL], ag, po[e], p_sub, p_sup, u_lips):
                status[g] = s                  # stop this env here, as advance returns
                live[e] = False
                _store_waves(st, f_s, b_s, f_u, b_u, phi1, phi2, po, e, ns, nu)
                u[e] = 0.0
    for e in range(m):
        if live[e]:
            st = states[idx[e]]
            _store_waves(st, f_s, b_s, f_u, b_u, phi1, phi2, po, e, ns, nu)
            if n > 0 and not state_finite(st):
                status[idx[e]] = n - 1


@njit(cache=True, nogil=True, error_model="numpy")
def _posture_caches(st, e, ae, coef, gm, geo):
    """Env ``e``'s quantities that change only at posture steps (as :func:`advance` keeps them)."""
    tbcm_coefficients(st, ae, coef[e])
    gm[e] = viscous_term(st[L.TG])
    geo[e, 0], geo[e, 1], geo[e, 2], geo[e, 3], geo[e, 4], geo[e, 5] = cover_geometry(st, coef[e])


@njit(cache=True, nogil=True, error_model="numpy")
def _store_waves(st, f_s, b_s, f_u, b_u, phi1, phi2, po, e, ns, nu):
    for j in range(ns):
        st[L.F_SUB + j] = f_s[j, e]
        st[L.B_SUB + j] = b_s[j, e]
    for j in range(nu):
        st[L.F_SUP + j] = f_u[j, e]
        st[L.B_SUP + j] = b_u[j, e]
    st[L.PHI1], st[L.PHI2], st[L.PO] = phi1[e], phi2[e], po[e]


#: status of an env whose recorded outputs are not all finite while its state stayed
#: bounded; no longer produced (kept for compatibility): the kernels now stop an env at
#: the first sample with a non-finite output or state and return that sample's index
NONFINITE = -2


@njit(cache=True, parallel=True, error_model="numpy")
def advance_blocks(states, tissue, vf, sub, sup, act, pl, noise_w, use_noise, out, status, active, block):
    """:func:`advance_batch` with the active envs cut into blocks of ``block`` (blocks in
    parallel). In a block, the envs whose vocal processes collide at the start (x02 <= 0)
    are stepped together by :func:`advance_block` (their collision iterations interleave),
    the others one by one by :func:`larynx_env.physics.kernel.advance` (whose sample-to-sample
    chain is the shorter). Equal to ``advance_batch`` bit for bit, statuses included."""
    for b in range(states.shape[0]):
        status[b] = -1
    idx = np.flatnonzero(active)
    nb = (idx.shape[0] + block - 1) // block
    for ib in prange(nb):
        sel = idx[ib * block:min(idx.shape[0], (ib + 1) * block)]
        col = np.empty(sel.shape[0], dtype=np.int64)
        ncol = 0
        for g in sel:
            if states[g, L.X02] <= 0.0:
                col[ncol] = g
                ncol += 1
            else:
                status[g] = advance(states[g], tissue[g], vf[g], sub[g], sup[g], act[g], pl[g], noise_w[g],
                                    use_noise[g], out[g])
        if ncol > 0:
            advance_block(states, tissue, vf, sub, sup, act, pl, noise_w, use_noise, out, status, col[:ncol])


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
