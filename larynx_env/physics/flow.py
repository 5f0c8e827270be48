"""Interactive glottal flow (docs/model.md §6, solver 'LUCERO2015') and aspiration noise (§7)."""
from __future__ import annotations

import numpy as np
from numba import njit

from .. import layout as L
from ..constants import (
    C_AIR, L_F, MU_AIR, NOISE_AR1, NOISE_AR2, NOISE_MA1, NOISE_MA_GAIN, NOISE_SCALE, RE_C, RHO,
)


_RE_FACTOR = RHO / (L_F * MU_AIR)                  # Re = rho U / (L_f mu) (N1)


@njit(cache=True, error_model="numpy")
def glottal_flow(ag, ps_plus, pe_minus, ae, a_s, tg):
    """Glottal volume velocity U_g (m³/s) from the incident waves (F1-F6).

    Parameters
    ----------
    ag : float, total glottal area A_MGO + A_PGO (m²).
    ps_plus, pe_minus : float, incident sub- and supraglottal waves at section 1 (Pa).
    ae, a_s : float, first supra- and subglottal section areas (m²).
    tg : float, current VF thickness (m).
    """
    return glottal_flow_pre(ag, ps_plus, pe_minus, 1.0 / ae, inverse_reduced_area(ae, a_s), viscous_term(tg))


@njit(cache=True, error_model="numpy")
def inverse_reduced_area(ae, a_s):
    """1/A* = 1/A_e + 1/A_s (F2), 1/m²: fixed by the tracts."""
    return 1.0 / ae + 1.0 / a_s                                                 # (F2)


@njit(cache=True, error_model="numpy")
def viscous_term(tg):
    """12 mu L_f² T_g (F5): changes only at posture steps."""
    return 12.0 * MU_AIR * L_F * L_F * tg                                        # (F5)


@njit(cache=True, error_model="numpy")
def glottal_flow_pre(ag, ps_plus, pe_minus, inv_ae, inv_a_star, gm):
    """:func:`glottal_flow` with 1/A_e, 1/A* (:func:`inverse_reduced_area`) and the viscous
    term (:func:`viscous_term`) computed beforehand: products instead of divisions."""
    if ag <= 0.0:
        return 0.0
    r = ag * inv_ae
    kt = (1.0 - r) ** 2 + r * r                                                  # (F3)
    dp = 2.0 * ps_plus - 2.0 * pe_minus                                          # (F4), r_s = r_e = 1
    ag3 = ag * ag * ag
    b = RHO * C_AIR * ag3 * inv_a_star + gm
    return 2.0 * ag3 * dp / (b + np.sqrt(b * b + 2.0 * kt * RHO * ag3 * ag * abs(dp)))   # (F6)


@njit(cache=True, error_model="numpy")
def aspiration_noise(state, ug, w):
    """Advance the coloured-noise filter by one sample and return the noise flow U_n (N1-N4).

    Parameters
    ----------
    state : float64[STATE_SIZE], noise memory updated in place.
    ug : float, glottal flow (m³/s).
    w : float, standard normal draw of this sample.
    """
    un, u = noise_lane(state[L.NZ_U1], state[L.NZ_U2], state[L.NZ_W1], ug, w)
    state[L.NZ_U2] = state[L.NZ_U1]
    state[L.NZ_U1] = u
    state[L.NZ_W1] = w
    return un


@njit(cache=True, error_model="numpy")
def noise_lane(u1, u2, w1, ug, w):
    """:func:`aspiration_noise` on scalars: the filter memory u[n-1], u[n-2], w[n-1], the
    glottal flow and this sample's draw give (U_n, u[n]); the memory then shifts to
    (u[n], u[n-1], w)."""
    u = NOISE_AR1 * u1 + NOISE_AR2 * u2 + NOISE_MA_GAIN * (w + NOISE_MA1 * w1)   # (N3)
    re = ug * _RE_FACTOR                                                          # (N1)
    if re - RE_C > 0.0:
        sigma = NOISE_SCALE * max(0.0, re * re - RE_C * RE_C)                     # (N2)
        return sigma * u, u                                                       # (N4)
    return 0.0, u
