"""The per-sample loop of the bilateral larynx (two folds, two posture models), compiled
with numba (ASYMMETRY.md §§1-10).

State: one flat float64 vector of ``2 * layout.STATE_SIZE`` entries, the left fold's
block first. Each block is a complete symmetric-model state (layout of
:mod:`larynx_env.layout`) holding that side's posture, tissue stresses, rules output and
three-mass state, each fold in its own lateral coordinate (positive = away from the
midline). The quantities the two folds share -- the sub- and supraglottal waves, the
lip-radiation and noise memories and the bookkeeping scalars -- live in the **left**
block only; those entries of the right block stay unused.

The model variant is a small parameter vector (``MP_*`` below) built by
:func:`larynx_env.physics.bilateral.model_parameters`: ``"tbcm"`` uses docs/model.md's constants,
``"atbcm"`` the authors' aTBCM code's (ASYMMETRY.md E1-E6), so one compiled loop serves both.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .. import layout as L
from ..constants import C_AIR, H_COL_F, RHO, T_S, X_B0, ZETA_B, ZETA_L0, ZETA_LCOL, ZETA_U0, ZETA_UCOL
from .checks import posture_check, sample_check, state_finite
from .flow import aspiration_noise, glottal_flow
from .posture_model import posture_step, update_posture_outputs
from .record import record_sample
from .rules import apply_rules
from .tract import _scatter, glottal_waves, tract_constants, tract_sample, tracts_soa, tracts_soa_store
from .forces import elastic_forces
from .tbcm import _intraglottal_pressures

S = L.STATE_SIZE
BI_STATE_SIZE = 2 * S

# --- model parameters ---------------------------------------------------------------------
MP_SPR = 0            # separation-point ratio of the driving forces (T10b; aTBCM 1.2, E1)
MP_NU_U = 1           # cubic collision coefficient per total penetration^2, upper (eta_col/4; aTBCM 0, E2)
MP_NU_L = 2           # the same, lower
MP_D10 = 3            # 1: the lower cubic term uses the upper level's spread (docs/model.md D10)
MP_YC_RIGHT = 4       # 1: collision length alpha_R * L_R for both folds (aTBCM, O2); 0: the shorter contact
MP_PGO_ATBCM = 5      # 1: recompute A_PGO per side with the aTBCM wall (E3)
MP_XP = 6             # posterior-wall half-width x_p, m (E3)
MP_YP = 7             # posterior-wall position y_p, m (E3)
MP_TG_FLOW = 8        # > 0: fixed thickness in the viscous flow term (equivalent, E4); 0: mean T_g(t)
MP_LUNG_HALF = 9      # 1: the aTBCM lung end B_N = (P_L - A_N/(rho c)(a_N F_N - B_N))/2 (E5)
MP_PCOL_LEFT = 10     # 1: P_col from the collision at the new state over the left contact area (aTBCM, O9)
MP_SIZE = 12

# --- per-sample output columns: layout.OUT_* (shared; xu, xl, xb, strain, x02 = mean of the
# two sides) followed by the per-side signals, each side in its own lateral coordinate --------
OUT_XU_L, OUT_XU_R, OUT_XL_L, OUT_XL_R, OUT_XB_L, OUT_XB_R = range(L.N_OUT, L.N_OUT + 6)
OUT_STRAIN_L, OUT_STRAIN_R, OUT_X02_L, OUT_X02_R, OUT_APGO_L, OUT_APGO_R = range(L.N_OUT + 6, L.N_OUT + 12)
OUT_ALPHA_U_L, OUT_ALPHA_U_R = L.N_OUT + 12, L.N_OUT + 13
BI_N_OUT = L.N_OUT + 14

#: per-side result fields and their (left, right) output columns
SIDE_FIELDS = {
    "xu": (OUT_XU_L, OUT_XU_R), "xl": (OUT_XL_L, OUT_XL_R), "xb": (OUT_XB_L, OUT_XB_R),
    "strain": (OUT_STRAIN_L, OUT_STRAIN_R), "x02": (OUT_X02_L, OUT_X02_R),
    "a_pgo": (OUT_APGO_L, OUT_APGO_R), "alpha_u": (OUT_ALPHA_U_L, OUT_ALPHA_U_R),
}


@njit(cache=True, error_model="numpy")
def pgo_area_atbcm(state, mp):
    """A_PGO of one side with the aTBCM posterior wall, no clamp (P18', E3), m²."""
    a = (state[L.X02] + mp[MP_XP] + state[L.XI]) * (state[L.Y02] - mp[MP_YP])
    return a if a > 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def level_geometry(x_r, d_r, lg_r, x_l, d_l, lg_l):
    """Contact and area of one mass level of two folds (T2', T3'; ``@TwoFolds/CalcuParam.m``).

    Parameters
    ----------
    x_r, x_l : mass positions of the right and left folds, each in its own lateral coordinate (m).
    d_r, d_l : posterior offsets max(0, x0j) of the level (m).
    lg_r, lg_l : fold lengths (m).

    Returns
    -------
    (alpha_r, alpha_l, area, pen0, slope) : contact fractions, the level's glottal area (m²),
    the total penetration at the anterior commissure (m) and its slope along the fold (-).
    """
    xb_r = x_r - 0.5 * d_r
    xb_l = -x_l + 0.5 * d_l                       # the left edge in the physical x coordinate
    n_r = d_r / lg_r
    n_l = -d_l / lg_l
    if d_r == 0.0 and d_l == 0.0:
        yc = min(lg_r, lg_l) if xb_l >= xb_r else 0.0
    else:
        yc = max(0.0, (xb_l - xb_r) / (n_r - n_l))
    a_r = max(0.0, min(yc / lg_r, 1.0))
    a_l = max(0.0, min(yc / lg_l, 1.0))
    area = ((1.0 - a_r) ** 2) * lg_r * d_r / 2.0 + ((1.0 - a_l) ** 2) * lg_l * d_l / 2.0 \
        + max(0.0, -(xb_l - xb_r)) * (lg_l + lg_r) / 2.0
    return a_r, a_l, area, xb_l - xb_r, n_l - n_r


@njit(cache=True, error_model="numpy")
def two_fold_geometry(st_l, st_r):
    """Both levels of the two folds: (au_l, au_r, al_l, al_r, A_u, A_l, pen/slope of each level)."""
    au_r, au_l, area_u, pu0, mu_ = level_geometry(
        st_r[L.XU], max(0.0, st_r[L.X02]), st_r[L.LG], st_l[L.XU], max(0.0, st_l[L.X02]), st_l[L.LG])
    al_r, al_l, area_l, pl0, ml_ = level_geometry(
        st_r[L.XL], max(0.0, st_r[L.X01]), st_r[L.LG], st_l[L.XL], max(0.0, st_l[L.X01]), st_l[L.LG])
    return au_l, au_r, al_l, al_r, area_u, area_l, pu0, mu_, pl0, ml_


@njit(cache=True, error_model="numpy")
def two_fold_area(st_l, st_r):
    """A_MGO = max(0, min(A_u, A_l)) of the two folds (T4'), m²."""
    g = two_fold_geometry(st_l, st_r)
    return max(0.0, min(g[4], g[5]))


@njit(cache=True, error_model="numpy")
def _contact_force(k_l, k_r, y, pen0, slope, nu, q_cubic):
    """kappa_T * integral_0^y p (1 + nu p^2) dz of a linear penetration p = pen0 + slope z
    (``@TwoFolds/CollisionForce.m``); ``q_cubic`` is the half-spread used in the cubic term."""
    kt = k_l * k_r / (k_l + k_r)
    c2 = 2.0 * pen0 + slope * y
    return 0.25 * kt * y * c2 * (2.0 + nu * (0.5 * c2 * c2 + 2.0 * q_cubic * q_cubic))


@njit(cache=True, error_model="numpy")
def collision_forces(st_l, st_r, g, mp):
    """The collision pair (F_u,col, F_l,col) of the two folds (N, >= 0 while penetrating), §5.

    ``g`` is :func:`two_fold_geometry` of the same state. With ``nu = eta_col/4`` the
    cubic term is docs/model.md's (T9) for equal sides; the aTBCM multiplies it by 0 (E2).
    """
    au_l, au_r, al_l, al_r = g[0], g[1], g[2], g[3]
    lg_l, lg_r = st_l[L.LG], st_r[L.LG]
    if mp[MP_YC_RIGHT] > 0.0:
        y_u = au_r * lg_r                                                          # (O2)
        y_l = al_r * lg_r
    else:
        y_u = min(au_r * lg_r, au_l * lg_l)
        y_l = min(al_r * lg_r, al_l * lg_l)
    q_u = 0.5 * g[7] * y_u
    q_l = 0.5 * g[9] * y_l
    f_u = _contact_force(H_COL_F * st_l[L.KU] / lg_l, H_COL_F * st_r[L.KU] / lg_r, y_u, g[6], g[7],
                         mp[MP_NU_U], q_u)
    f_l = _contact_force(H_COL_F * st_l[L.KL] / lg_l, H_COL_F * st_r[L.KL] / lg_r, y_l, g[8], g[9],
                         mp[MP_NU_L], q_u if mp[MP_D10] > 0.0 else q_l)
    return f_u, f_l


@njit(cache=True, error_model="numpy")
def _fold_update(st, a_u, a_l, area_u, area_l, f_ucol, f_lcol, ps, pe, ae, spr):
    """Forces on one fold (T6-T8, T10-T12 with the shared areas and collision pair) and
    its truncated Taylor update (T13)."""
    xu, vu = st[L.XU], st[L.VU]
    xl, vl = st[L.XL], st[L.VL]
    xb, vb = st[L.XB], st[L.VB]
    mu, ml, mb = st[L.MU], st[L.ML], st[L.MB]
    ku, kl, kb = st[L.KU], st[L.KL], st[L.KB]
    fku, fkl, fkb, fkc = elastic_forces(st)
    fdu = -2.0 * (ZETA_U0 + ZETA_UCOL * a_u) * np.sqrt(mu * ku) * (vu - vb)          # (T8)
    fdl = -2.0 * (ZETA_L0 + ZETA_LCOL * a_l) * np.sqrt(ml * kl) * (vl - vb)
    fdb = -2.0 * ZETA_B * np.sqrt(mb * kb) * vb
    pu, pl = _intraglottal_pressures(area_u, area_l, st[L.TU], st[L.TL], ps, pe, ae, spr)  # (T10)
    feu = (1.0 - a_u) * st[L.LG] * st[L.TU] * pu                                     # (T11)
    fel = (1.0 - a_l) * st[L.LG] * st[L.TL] * pl
    acc_u = (fku + fdu - fkc + feu + f_ucol) / mu                                    # (T12)
    acc_l = (fkl + fdl + fkc + fel + f_lcol) / ml
    acc_b = (fkb + fdb - (fku + fdu + fkl + fdl)) / mb
    h = T_S
    hh = 0.5 * h * h
    st[L.XU] = xu + h * vu + hh * acc_u                                              # (T13)
    st[L.VU] = vu + h * acc_u
    st[L.XL] = xl + h * vl + hh * acc_l
    st[L.VL] = vl + h * acc_l
    st[L.XB] = xb + h * vb + hh * acc_b
    st[L.VB] = vb + h * acc_b


@njit(cache=True, error_model="numpy")
def _contact_area(st, a_u, a_l):
    """Contact area L_g (T_u alpha_u + T_l alpha_l) of one fold (T5), m²."""
    return st[L.LG] * (st[L.TU] * a_u + st[L.TL] * a_l)


@njit(cache=True, error_model="numpy", inline="always")
def two_fold_step(st_l, st_r, ps, pe, ae, mp):
    """Advance both folds by one sample (``@TwoFolds/Simulate.m``); returns P_col (Pa)."""
    g = two_fold_geometry(st_l, st_r)                                               # (T2', T3')
    f_u, f_l = collision_forces(st_l, st_r, g, mp)                                  # (§5)
    spr = mp[MP_SPR]
    _fold_update(st_l, g[0], g[2], g[4], g[5], f_u, f_l, ps, pe, ae, spr)
    _fold_update(st_r, g[1], g[3], g[4], g[5], f_u, f_l, ps, pe, ae, spr)
    if mp[MP_PCOL_LEFT] > 0.0:                       # the driver's output: new state, left fold (O9)
        g = two_fold_geometry(st_l, st_r)
        f_u, f_l = collision_forces(st_l, st_r, g, mp)
        a_cont = max(0.0, _contact_area(st_l, g[0], g[2]))
    else:                                            # (T5) over the mean contact area of both folds
        a_cont = 0.5 * (_contact_area(st_l, g[0], g[2]) + _contact_area(st_r, g[1], g[3]))
    return (f_u + f_l) / a_cont if a_cont > 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def subglottal_step_half_lung(f, b, tp, u, pl):
    """Subglottal tract step with the aTBCM lung end (W5b', E5); otherwise (W5a, W6)."""
    n = int(tp[L.TR_N])
    att = tp[L.TR_ATT:L.TR_ATT + n]
    refl = tp[L.TR_REFL:L.TR_REFL + n]
    f[0] = tp[L.TR_SIGN] * RHO * C_AIR / tp[L.TR_A1] * u + att[0] * b[0]              # (W5a), r_s = 1
    for j in range(1, n - 1, 2):
        _scatter(f, b, att, refl, j)
    b[n - 1] = (pl - tp[L.TR_AN] / (RHO * C_AIR) * (att[n - 1] * f[n - 1] - b[n - 1])) / 2.0   # (W5b')
    for j in range(0, n - 1, 2):
        _scatter(f, b, att, refl, j)


@njit(cache=True, error_model="numpy", inline="always")
def posture_side(st, tissue, vf, a, mp):
    """Posture step and rules of one side (S2'.2)."""
    posture_step(st, tissue, a)
    if mp[MP_PGO_ATBCM] > 0.0:
        st[L.A_PGO] = pgo_area_atbcm(st, mp)
    apply_rules(st, vf, a[4])


@njit(cache=True, error_model="numpy")
def init_bilateral_state(state, vf, a_ta_left, a_ta_right, mp):
    """Initial state (S0'): cadaveric posture on both sides, rules with each side's a_TA,
    folds at rest, silent tracts."""
    state[:] = 0.0
    for side in range(2):
        st = state[side * S:(side + 1) * S]
        update_posture_outputs(st)
        if mp[MP_PGO_ATBCM] > 0.0:
            st[L.A_PGO] = pgo_area_atbcm(st, mp)
        apply_rules(st, vf, a_ta_left if side == 0 else a_ta_right)
        st[L.XU] = 0.5 * st[L.X02]                                                 # (R12)
        st[L.XL] = 0.5 * st[L.X01]
        st[L.XB] = X_B0
    state[L.AM_LAST] = two_fold_area(state[:S], state[S:])


@njit(cache=True, error_model="numpy")
def _record_side(row, st, side, alpha_u):
    """Per-side output columns of one sample (``side`` 0 = left, 1 = right: the columns
    alternate left, right)."""
    row[OUT_XU_L + side] = st[L.XU]
    row[OUT_XL_L + side] = st[L.XL]
    row[OUT_XB_L + side] = st[L.XB]
    row[OUT_STRAIN_L + side] = st[L.STRAIN]
    row[OUT_X02_L + side] = st[L.X02]
    row[OUT_APGO_L + side] = st[L.A_PGO]
    row[OUT_ALPHA_U_L + side] = alpha_u


@njit(cache=True, error_model="numpy")
def advance_bilateral(state, tissue, vf, sub, sup, act_l, act_r, pl, noise_w, use_noise, mp, out):
    """Advance the bilateral simulator by ``pl.shape[0]`` samples (S2').

    Parameters
    ----------
    state : float64[BI_STATE_SIZE], updated in place.
    tissue, vf, sub, sup : as :func:`larynx_env.physics.kernel.advance`.
    act_l, act_r : float64[n, 5] or [1, 5], activations of the left and right sides.
    pl, noise_w, use_noise : as :func:`larynx_env.physics.kernel.advance`.
    mp : float64[MP_SIZE], model parameters.
    out : float64[n, BI_N_OUT], or fewer rows to skip recording; any strides.

    Returns
    -------
    int
        -1 on success, else the index (within this call) of the first sample whose state
        or outputs were not finite or ran away, as :func:`larynx_env.physics.kernel.advance`
        (:mod:`larynx_env.physics.checks`; either side's x_u), or the last sample's index
        if the state is not all finite at the end of the call.
    """
    n = pl.shape[0]
    record = out.shape[0] >= n
    hold_l = act_l.shape[0] == 1
    hold_r = act_r.shape[0] == 1
    st_l = state[:S]
    st_r = state[S:]
    f_sub = st_l[L.F_SUB:L.F_SUB + L.NMAX]
    b_sub = st_l[L.B_SUB:L.B_SUB + L.NMAX]
    f_sup = st_l[L.F_SUP:L.F_SUP + L.NMAX]
    b_sup = st_l[L.B_SUP:L.B_SUP + L.NMAX]
    ae = sup[L.TR_A1]
    a_s = sub[L.TR_A1]
    lung_half = mp[MP_LUNG_HALF] > 0.0
    tg_flow = mp[MP_TG_FLOW]
    # both tracts in the struct-of-arrays form of the symmetric kernel, stepped by its
    # block (tract_sample: the values of tract_step and subglottal_step_half_lung bit for bit)
    ns = int(sub[L.TR_N])
    nu = int(sup[L.TR_N])
    w = tracts_soa(f_sub, b_sub, sub, f_sup, b_sup, sup)
    tc = tract_constants(sub, sup, lung_half)
    be_s, be_u, p_sub, p_sup = glottal_waves(w, tc)
    phi1, phi2, po = st_l[L.PHI1], st_l[L.PHI2], st_l[L.PO]
    bad = -1
    for s in range(n):
        k = int(st_l[L.N_SAMPLE]) + 1
        st_l[L.N_SAMPLE] = k
        if k % 5 == 0:                                                             # (S2'.2)
            posture_side(st_l, tissue, vf, act_l[0] if hold_l else act_l[s], mp)
            posture_side(st_r, tissue, vf, act_r[0] if hold_r else act_r[s], mp)
            if not (posture_check(st_l) and posture_check(st_r)):
                bad = s
        ps_plus = be_s                                                             # (S2'.3)
        pe_minus = be_u
        p_col = two_fold_step(st_l, st_r, p_sub, p_sup, ae, mp)                    # (S2'.4-5)
        am = two_fold_area(st_l, st_r)                                             # (S2'.6, T4')
        a_pgo = 0.5 * (st_l[L.A_PGO] + st_r[L.A_PGO])                              # (S2'.7)
        ag = am + a_pgo
        tg = tg_flow if tg_flow > 0.0 else 0.5 * (st_l[L.TG] + st_r[L.TG])
        ug = glottal_flow(ag, ps_plus, pe_minus, ae, a_s, tg)
        u = ug
        if use_noise:                                                              # (S2'.8)
            u += aspiration_noise(st_l, ug, noise_w[s])
        # (S2'.9) both tracts (W5b' for the aTBCM lung end), W7
        be_s, be_u, p_sub, p_sup, phi1, phi2, po, u_lips = tract_sample(
            w, tc, u, pl[s], be_s, be_u, phi1, phi2, po, lung_half)
        st_l[L.U_LAST] = u
        st_l[L.P_COL] = p_col
        st_l[L.AM_LAST] = am
        if record:
            record_sample(out, s, ag, am, a_pgo, u, ug, po, p_sub, p_sup,
                          0.5 * (st_l[L.XU] + st_r[L.XU]), 0.5 * (st_l[L.XL] + st_r[L.XL]),
                          0.5 * (st_l[L.XB] + st_r[L.XB]), 0.5 * (st_l[L.STRAIN] + st_r[L.STRAIN]),
                          0.5 * (st_l[L.X02] + st_r[L.X02]), p_col, u_lips, pl[s])
            g = two_fold_geometry(st_l, st_r)
            _record_side(out[s], st_l, 0, g[0])
            _record_side(out[s], st_r, 1, g[1])
        # the symmetric kernel's checks (each side's x_u bounded, the outputs finite)
        if bad >= 0 or not (sample_check(st_l[L.XU], u, p_col, ag, po, p_sub, p_sup, u_lips)
                            and abs(st_r[L.XU]) < 1.0):
            bad = s
            break
    st_l[L.PHI1], st_l[L.PHI2], st_l[L.PO] = phi1, phi2, po
    tracts_soa_store(w, f_sub, b_sub, ns, f_sup, b_sup, nu)
    if bad < 0 and n > 0 and not state_finite(state):
        bad = n - 1
    return bad


@njit(cache=True, parallel=True, error_model="numpy")
def advance_bilateral_batch(states, tissue, vf, sub, sup, act, pl, noise_w, use_noise, mp, out, status, active):
    """:func:`advance_bilateral` of every active env of a batch, envs in parallel (numba threads).

    ``states`` (B, BI_STATE_SIZE), ``tissue`` (B, 7, P), ``vf`` (B, VF_SIZE), ``sub``/``sup``
    (B, TRACT_SIZE), ``act`` (B, m, 10) with m = 1 (held) or n, ``pl``/``noise_w`` (B, n),
    ``use_noise`` (B,), ``mp`` (MP_SIZE,), ``out`` (B, n, BI_N_OUT) (any strides); ``status[b]``
    receives the return value of env b (-1 = fine).
    """
    for b in prange(states.shape[0]):
        if active[b]:
            status[b] = advance_bilateral(states[b], tissue[b], vf[b], sub[b], sup[b],
                                          np.ascontiguousarray(act[b, :, :5]), np.ascontiguousarray(act[b, :, 5:]),
                                          pl[b], noise_w[b], use_noise[b], mp, out[b])
