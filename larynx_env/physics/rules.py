"""Rules from activation and posture to the body-cover parameters (docs/model.md §4)."""
from __future__ import annotations

import numpy as np
from numba import njit

from .. import layout as L
from ..constants import (
    CONV_ANGLE, DEPTH_F, LIG_FRAC, MU_BODY, MU_COVER, RHO_T, STRESS_MULT, THICK_F,
)

_TA, _LIG, _MUC = 4, 5, 6
_TAN_CONV = np.tan(CONV_ANGLE)


@njit(cache=True, error_model="numpy")
def apply_rules(state, vf, a_ta):
    """Body-cover parameters from the posture state, stresses and a_TA (R1-R11).

    Reads strain, x02 and the TA/LIG/MUC total stresses from ``state`` and writes
    L_g, T_g, T_u, T_l, the masses, the stiffnesses and x01 back into it.

    Parameters
    ----------
    state : float64[STATE_SIZE], updated in place.
    vf : float64[VF_SIZE], rest dimensions L0, T0, D_muc, D_lig, D_mus (m) (R0).
    a_ta : float, TA activation.
    """
    (state[L.LG], state[L.TG], state[L.TL], state[L.TU], state[L.ML], state[L.MU], state[L.MB], state[L.KU],
     state[L.KL], state[L.KC], state[L.KB], state[L.X01]) = rules_lane(
        state[L.STRAIN], state[L.X02], state[L.SIGMA + _TA], state[L.SIGMA + _LIG], state[L.SIGMA + _MUC],
        vf[L.VF_L0], vf[L.VF_T0], vf[L.VF_DMUC], vf[L.VF_DLIG], vf[L.VF_DMUS], a_ta)
    state[L.A_TA] = a_ta


@njit(cache=True, error_model="numpy", inline="always")
def rules_lane(eps, x02, sigma_ta, sigma_lig, sigma_muc, l0, t0, d_muc, d_lig, d_mus, a_ta):
    """:func:`apply_rules` on scalars: from the strain, x02, the TA/LIG/MUC total stresses
    (Pa), the rest dimensions (m) and a_TA, the body-cover parameters (L_g, T_g, T_l, T_u,
    m_l, m_u, m_b, k_u, k_l, k_c, k_b, x01)."""
    lg = l0 * (1.0 + eps)                                                        # (R1)
    tg = t0 / (1.0 + THICK_F * eps)                                              # (R2)
    zeta = (1.0 + a_ta) / 3.0                                                    # (R3)
    zn = zeta * tg
    db = (a_ta * d_mus + LIG_FRAC * d_lig) / (1.0 + DEPTH_F * eps)              # (R4)
    dc = (d_muc + (1.0 - LIG_FRAC) * d_lig) / (1.0 + DEPTH_F * eps)
    s_ta = STRESS_MULT * sigma_ta
    s_lig = STRESS_MULT * sigma_lig
    s_muc = STRESS_MULT * sigma_muc
    sig_b = (LIG_FRAC * s_lig * d_lig + s_ta * d_mus) / db                     # (R6)
    sig_c = ((1.0 - LIG_FRAC) * s_lig * d_lig + s_muc * d_muc) / dc
    pi2 = np.pi * np.pi
    shear_c = 2.0 * MU_COVER * lg * tg / dc
    kl = shear_c * zeta + pi2 * sig_c * dc / lg * zn                             # (R7)
    ku = shear_c * (1.0 - zeta) + pi2 * sig_c * dc / lg * tg * (1.0 - zeta)      # (R8)
    zz = zeta * (1.0 - zeta)
    kc = (0.5 * MU_COVER * lg * dc / tg / (1.0 / 3.0 - zz) - shear_c) * zz      # (R9)
    m_cover = RHO_T * lg * tg * dc
    kb = 2.0 * MU_BODY * lg * tg / db + pi2 * sig_b * db / lg * tg               # (R11)
    return (lg, tg, zn, tg - zn, m_cover * zeta, m_cover * (1.0 - zeta),        # (R10)
            RHO_T * lg * tg * db, ku, kl, kc, kb, x02 + tg * _TAN_CONV)          # (R5)
