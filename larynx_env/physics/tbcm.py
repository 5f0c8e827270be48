"""Triangular body-cover model: geometry, forces and one integration step (docs/model.md §5)."""
from __future__ import annotations

import numpy as np
from numba import njit

from .. import layout as L
from ..constants import (
    ETA_B, ETA_L, ETA_LCOL, ETA_U, ETA_UCOL, H_COL_F, P_H, SEP_RATIO, T_S, UPPER_REST_CLAMP,
    X_B0, X_LCOL, X_UCOL, ZETA_B, ZETA_L0, ZETA_LCOL, ZETA_U0, ZETA_UCOL,
)


@njit(cache=True, error_model="numpy")
def _contact_fraction(x, s, xcol):
    """Contact fraction alpha of a cover mass (T2)."""
    if s == 0.0:
        return 1.0 if x <= 0.0 else 0.0
    a = -(x - 0.5 * s - xcol) / s
    if a < 0.0:
        return 0.0
    if a > 1.0:
        return 1.0
    return a


@njit(cache=True, error_model="numpy")
def _contact_fraction_inv(x, s, inv_s, xcol):
    """:func:`_contact_fraction` with 1/s given (a product instead of a division)."""
    if s == 0.0:
        return 1.0 if x <= 0.0 else 0.0
    a = -(x - 0.5 * s - xcol) * inv_s
    if a < 0.0:
        return 0.0
    if a > 1.0:
        return 1.0
    return a


@njit(cache=True, error_model="numpy")
def geometry_pre(xu, xl, x01, x02, lg, inv_u, inv_l):
    """:func:`geometry` with the reciprocals ``inv_u`` = 1/max(0, x02) and ``inv_l`` =
    1/max(0, x01) given (0 where the width is 0): products instead of divisions."""
    su = max(0.0, x02)
    sl = max(0.0, x01)
    du = 0.5 * su                                                                 # (T1)
    dl = 0.5 * max(x01 - x02, x01)
    au = _contact_fraction_inv(xu, su, inv_u, X_UCOL)                            # (T2)
    al = _contact_fraction_inv(xl, sl, inv_l, X_LCOL)
    area_u = 2.0 * max(0.0, (1.0 - au) * lg * (xu + au * du))                    # (T3)
    area_l = 2.0 * max(0.0, (1.0 - al) * lg * (xl + al * dl))
    return du, dl, au, al, area_u, area_l


@njit(cache=True, error_model="numpy")
def geometry(xu, xl, x01, x02, lg):
    """Triangular geometry of the cover masses (T1-T3).

    Returns
    -------
    (delta_u, delta_l, alpha_u, alpha_l, a_u, a_l) : half-offsets (m), contact
    fractions and full upper/lower glottal areas (m²).
    """
    du = 0.5 * max(0.0, x02)                                                      # (T1)
    dl = 0.5 * max(x01 - x02, x01)
    au = _contact_fraction(xu, max(0.0, x02), X_UCOL)                            # (T2)
    al = _contact_fraction(xl, max(0.0, x01), X_LCOL)
    area_u = 2.0 * max(0.0, (1.0 - au) * lg * (xu + au * du))                    # (T3)
    area_l = 2.0 * max(0.0, (1.0 - al) * lg * (xl + al * dl))
    return du, dl, au, al, area_u, area_l


@njit(cache=True, error_model="numpy")
def membranous_area(state):
    """A_MGO = max(0, min(A_u, A_l)) of the current state, m² (T4)."""
    g = geometry(state[L.XU], state[L.XL], state[L.X01], state[L.X02], state[L.LG])
    return max(0.0, min(g[4], g[5]))


@njit(cache=True, error_model="numpy")
def _intraglottal_pressures(a_u, a_l, tu, tl, ps, pe, ae, spr=SEP_RATIO):
    """Pressures (P_u, P_l) on the upper and lower masses, 'new' solver (T10a, T10b), Pa.

    ``spr`` is the separation-point ratio of A_d = max(0, min(spr A_l, A_u)) (T10b); the
    bilateral kernel passes its model's.
    """
    t = tl + tu
    return _intraglottal_pressures_pre(a_u, a_l, tu, tl, t, tl / t, 1.0 / tu, 1.0 / tl, ps, pe, 1.0 / ae, spr)


@njit(cache=True, error_model="numpy", inline="always")
def _intraglottal_pressures_pre(a_u, a_l, tu, tl, t, tl_t, inv_tu, inv_tl, ps, pe, inv_ae, spr):
    """:func:`_intraglottal_pressures` with t = T_l + T_u, T_l / t, 1/T_u, 1/T_l and 1/A_e
    given (fixed between posture steps): products instead of divisions."""
    am = max(0.0, min(a_l, a_u))
    if am <= 0.0:                                                                 # (T10a)
        if a_u <= 0.0 and a_l <= 0.0:
            return P_H, P_H
        zc = abs(a_l) / (abs(a_u) + abs(a_l)) * t
        if a_u <= 0.0:                       # upper closed, lower open
            if zc < tl:
                return P_H, (zc * ps + (tl - zc) * P_H) * inv_tl
            return ((zc - tl) * ps + (t - zc) * P_H) * inv_tu, ps
        # lower closed, upper open
        if zc < tl:
            return pe, (zc * P_H + (tl - zc) * pe) * inv_tl
        return ((zc - tl) * P_H + (t - zc) * pe) * inv_tu, P_H
    ad = max(0.0, min(spr * a_l, a_u))                                            # (T10b)
    an = a_l + tl_t * (a_u - a_l)
    q = ad * inv_ae
    ke = 2.0 * q * (1.0 - q)
    # the area quotients do not depend on the pressures: the divisions run while the
    # pressures are still being computed (off the sample-to-sample dependency chain)
    dp = ps - pe
    if a_l >= a_u:                       # one division: a_u / (an (1 - ke)) and a_u^2 / (a_l an (1 - ke))
        inv = 1.0 / ((1.0 - ke) * an * a_l)
        return ps - dp * (a_u * a_l * inv), ps - dp * (a_u * a_u * inv)
    q = 1.0 / (1.0 - ke)                                                          # p_kd = dp q
    zd = min(t, max(0.0, (ad - a_l) * t / (a_u - a_l)))
    if zd > tl:
        pl = ps - dp * (q * (ad * ad / (a_l * an)))
        pu = ps - dp * (q * inv_tu * (t - zd + ad / an * (zd - tl)))
        return pu, pl
    return ps - dp * q, ps - dp * (q * inv_tl * (tl - zd + ad / a_l * zd))


@njit(cache=True, error_model="numpy", inline="always")
def _intraglottal_pressures_sel(a_u, a_l, tu, tl, t, tl_t, inv_tu, inv_tl, ps, pe, inv_ae, spr):
    """:func:`_intraglottal_pressures_pre` with every case evaluated and the result selected:
    the same expressions, so the same values bit for bit, but no branches, so that a loop
    over envs runs it in vector registers (:func:`tbcm_lane` with ``select``)."""
    am = max(0.0, min(a_l, a_u))
    # (T10a) a closed glottis: zc from the open side
    zc = abs(a_l) / (abs(a_u) + abs(a_l)) * t
    low = zc < tl
    pu_uc = P_H if low else ((zc - tl) * ps + (t - zc) * P_H) * inv_tu      # upper closed, lower open
    pl_uc = (zc * ps + (tl - zc) * P_H) * inv_tl if low else ps
    pu_lc = pe if low else ((zc - tl) * P_H + (t - zc) * pe) * inv_tu       # lower closed, upper open
    pl_lc = (zc * P_H + (tl - zc) * pe) * inv_tl if low else P_H
    upper_closed = a_u <= 0.0
    both_closed = upper_closed & (a_l <= 0.0)
    pu_a = P_H if both_closed else (pu_uc if upper_closed else pu_lc)
    pl_a = P_H if both_closed else (pl_uc if upper_closed else pl_lc)
    # (T10b) an open glottis
    ad = max(0.0, min(spr * a_l, a_u))
    an = a_l + tl_t * (a_u - a_l)
    q = ad * inv_ae
    ke = 2.0 * q * (1.0 - q)
    dp = ps - pe
    inv = 1.0 / ((1.0 - ke) * an * a_l)                                    # convergent (a_l >= a_u)
    pu_c = ps - dp * (a_u * a_l * inv)
    pl_c = ps - dp * (a_u * a_u * inv)
    qd = 1.0 / (1.0 - ke)                                                  # divergent
    zd = min(t, max(0.0, (ad - a_l) * t / (a_u - a_l)))
    sep = zd > tl
    pu_d = ps - dp * (qd * inv_tu * (t - zd + ad / an * (zd - tl))) if sep else ps - dp * qd
    pl_d = ps - dp * (qd * (ad * ad / (a_l * an))) if sep else ps - dp * (qd * inv_tl * (tl - zd + ad / a_l * zd))
    conv = a_l >= a_u
    pu_b = pu_c if conv else pu_d
    pl_b = pl_c if conv else pl_d
    closed = am <= 0.0
    return (pu_a if closed else pu_b), (pl_a if closed else pl_b)


@njit(cache=True, error_model="numpy")
def tbcm_step(state, ps, pe, ae):
    """Advance the three masses by one sample (T6-T13).

    Parameters
    ----------
    state : float64[STATE_SIZE], updated in place (x_u, v_u, x_l, v_l, x_b, v_b).
    ps, pe : float, subglottal and supraglottal pressures at the glottis (Pa).
    ae : float, area of the first supraglottal section (m²).

    Returns
    -------
    float
        Mean contact pressure over the contact area (Pa, T5), 0 without contact.
    """
    c = np.empty(N_TBCM_COEFS)
    tbcm_coefficients(state, ae, c)
    return tbcm_advance(state, ps, pe, c, cover_geometry(state, c))[0]


#: number of entries of :func:`tbcm_coefficients`
N_TBCM_COEFS = 13


@njit(cache=True, error_model="numpy")
def tbcm_coefficients(state, ae, c):
    """What the TBCM steps between two posture steps share, computed once into ``c``
    (float64[N_TBCM_COEFS]): the damping roots sqrt(m_u k_u), sqrt(m_l k_l),
    -2 zeta_b sqrt(m_b k_b) (T8); 1/m_u, 1/m_l, 1/m_b (T12); t = T_l + T_u, T_l/t, 1/T_u,
    1/T_l, 1/A_e (T10); 1/max(0, x02), 1/max(0, x01) (T2; 0 for a zero width)."""
    (c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], c[10], c[11], c[12]) = state_coefs(state, ae)


@njit(cache=True, error_model="numpy", inline="always")
def state_coefs(state, ae):
    """:func:`tbcm_coefficients` of ``state`` as a tuple (what :func:`tbcm_lane` takes)."""
    return coefs_lane(state[L.TU], state[L.TL], state[L.X02], state[L.X01], state[L.MU], state[L.KU], state[L.ML],
                      state[L.KL], state[L.MB], state[L.KB], ae)


@njit(cache=True, error_model="numpy", inline="always")
def state_masses(state):
    """The mass states (x_u, v_u, x_l, v_l, x_b, v_b) of ``state`` (m, m/s), as :func:`tbcm_lane` takes them."""
    return state[L.XU], state[L.VU], state[L.XL], state[L.VL], state[L.XB], state[L.VB]


@njit(cache=True, error_model="numpy", inline="always")
def store_masses(state, mass):
    """Write the mass states ``mass`` (:func:`state_masses`) into ``state``."""
    state[L.XU], state[L.VU], state[L.XL], state[L.VL], state[L.XB], state[L.VB] = mass


@njit(cache=True, error_model="numpy", inline="always")
def state_body(state):
    """The body-cover parameters (x01, x02, L_g, T_u, T_l, k_u, k_l, k_c, k_b) of ``state``, as
    :func:`tbcm_lane` takes them (fixed between posture steps)."""
    return (state[L.X01], state[L.X02], state[L.LG], state[L.TU], state[L.TL], state[L.KU], state[L.KL],
            state[L.KC], state[L.KB])


@njit(cache=True, error_model="numpy", inline="always")
def coefs_lane(tu, tl, x02, x01, mu, ku, ml, kl, mb, kb, ae):
    """:func:`tbcm_coefficients` on scalars: the 13 coefficients as a tuple."""
    t = tl + tu
    su = max(0.0, x02)
    sl = max(0.0, x01)
    return (np.sqrt(mu * ku), np.sqrt(ml * kl), -2.0 * ZETA_B * np.sqrt(mb * kb),
            1.0 / mu, 1.0 / ml, 1.0 / mb, t, tl / t, 1.0 / tu, 1.0 / tl, 1.0 / ae,
            1.0 / su if su > 0.0 else 0.0, 1.0 / sl if sl > 0.0 else 0.0)


@njit(cache=True, error_model="numpy")
def cover_geometry(state, c):
    """:func:`geometry_pre` of the current state with the reciprocals of ``c``
    (:func:`tbcm_coefficients`)."""
    return geometry_pre(state[L.XU], state[L.XL], state[L.X01], state[L.X02], state[L.LG], c[11], c[12])


@njit(cache=True, error_model="numpy")
def tbcm_advance(state, ps, pe, c, g):
    """:func:`tbcm_step` with the coefficients ``c`` (:func:`tbcm_coefficients`) and the
    geometry ``g`` of the current state (:func:`cover_geometry`) given.

    Returns
    -------
    (p_col, g_new) : the mean contact pressure (Pa, T5) and the geometry of the updated
    state (valid until x01, x02 or L_g change, i.e. until the next posture step).
    """
    xu, vu, xl, vl, xb, vb, p_col, g_new = tbcm_lane(
        state_masses(state), state_body(state),
        (c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], c[10], c[11], c[12]), g, ps, pe, False)
    store_masses(state, (xu, vu, xl, vl, xb, vb))
    return p_col, g_new


@njit(cache=True, error_model="numpy", inline="always")
def tbcm_lane(mass, body, coefs, geo, ps, pe, select):
    """One TBCM step (T6-T13) on scalars: the mass states ``mass`` = (x_u, v_u, x_l, v_l,
    x_b, v_b), the body-cover parameters ``body`` = (x01, x02, L_g, T_u, T_l, k_u, k_l, k_c,
    k_b), the coefficients ``coefs`` of :func:`tbcm_coefficients` and the geometry ``geo``
    (:func:`cover_geometry`), all tuples of floats; ``ps``, ``pe`` the pressures at the glottis.

    The arithmetic of :func:`tbcm_advance`, with no memory of its own, so that the batched
    kernel can run it across envs in vector registers
    (:func:`larynx_env.vector.kernel.advance_block`) with the same results bit for bit.
    ``select`` (a constant at each call site) picks the intraglottal pressures with every
    case evaluated and selected (:func:`_intraglottal_pressures_sel`, for a loop across
    envs) or with branches (:func:`_intraglottal_pressures_pre`, for one env): the same values.

    Returns
    -------
    (x_u, v_u, x_l, v_l, x_b, v_b, p_col, g_new) : the updated mass states (m, m/s), the
    mean contact pressure (Pa, T5) and the geometry of the updated state.
    """
    xu, vu, xl, vl, xb, vb = mass
    x01, x02, lg, tu, tl, ku, kl, kc, kb = body
    sq_u, sq_l, c_b, inv_mu, inv_ml, inv_mb, t, tl_t, inv_tu, inv_tl, inv_ae, inv_su, inv_sl = coefs
    du_, dl_, au, al, area_u, area_l = geo
    # (T6) displacements from rest
    xhat_u = 0.5 * max(UPPER_REST_CLAMP, x02) - X_UCOL
    xhat_l = dl_ - X_LCOL
    d_u = xu - xhat_u - X_UCOL
    d_l = xl - xhat_l - X_LCOL
    d_b = xb - X_B0
    # (T7) elastic forces
    su = d_u - d_b
    sl = d_l - d_b
    fku = -ku * (su + ETA_U * su * su * su)
    fkl = -kl * (sl + ETA_L * sl * sl * sl)
    fkb = -kb * (d_b + ETA_B * d_b * d_b * d_b)
    fkc = -kc * (d_l - d_u)
    # (T8) damping
    fdu = -2.0 * (ZETA_U0 + ZETA_UCOL * au) * sq_u * (vu - vb)
    fdl = -2.0 * (ZETA_L0 + ZETA_LCOL * al) * sq_l * (vl - vb)
    fdb = c_b * vb
    # (T9) collision (lower cubic term with the upper-mass offset, D10)
    ad_u = au * du_
    ru = xu - du_ - X_UCOL + ad_u
    rl = xl - dl_ - X_LCOL + al * dl_
    fcu = -H_COL_F * ku * au * (ru + ETA_UCOL * ru * (ru * ru + ad_u * ad_u))
    fcl = -H_COL_F * kl * al * (rl + ETA_LCOL * rl * (rl * rl + ad_u * ad_u))
    # (T10, T11) aerodynamic driving forces
    if select:
        pu, pl = _intraglottal_pressures_sel(area_u, area_l, tu, tl, t, tl_t, inv_tu, inv_tl, ps, pe, inv_ae,
                                             SEP_RATIO)
    else:
        pu, pl = _intraglottal_pressures_pre(area_u, area_l, tu, tl, t, tl_t, inv_tu, inv_tl, ps, pe, inv_ae,
                                             SEP_RATIO)
    feu = (1.0 - au) * lg * tu * pu
    fel = (1.0 - al) * lg * tl * pl
    # (T12) accelerations
    acc_u = (fku + fdu - fkc + fcu + feu) * inv_mu        # the pressure term last: it comes last
    acc_l = (fkl + fdl + fkc + fcl + fel) * inv_ml
    acc_b = (fkb + fdb - (fku + fdu + fkl + fdl)) * inv_mb
    # (T13) truncated Taylor update (U2)
    h = T_S
    hh = 0.5 * h * h
    xu_n = xu + h * vu + hh * acc_u
    xl_n = xl + h * vl + hh * acc_l
    g_new = geometry_pre(xu_n, xl_n, x01, x02, lg, inv_su, inv_sl)
    a_cont = lg * (tu * au + tl * al)                                              # (T5)
    p_col = (fcu + fcl) / a_cont if a_cont > 0.0 else 0.0
    return xu_n, vu + h * acc_u, xl_n, vl + h * acc_l, xb + h * vb + hh * acc_b, vb + h * acc_b, p_col, g_new
