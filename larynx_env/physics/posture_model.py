"""Posture model: arytenoid (CAJ) and cricothyroid (CTJ) joint dynamics (docs/model.md §3).

Pure numba functions on the flat state vector of :mod:`larynx_env.layout`. One call of
:func:`posture_step` advances tissues and joints by T_L = 1/8820 s (P16).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .. import layout as L
from ..constants import (
    C_AR, COL_CUBIC, COL_EPS, COL_KFACTOR, COL_MAXITER, COL_MU, COS_PHI, C_DTHETA, D_R, D_T,
    D_X, D_Y, I_AC, I_CC, KAPPA0, KAPPA_QUAD, KAPPA_QUART, KAPPA_THMAX, KR0, KR_QUAD, KR_QUART,
    KR_TRANS, KR_WMAX, KT0, KT_DMAX, KT_QUAD, KT_QUART, KT_ROT, KX0, KXY_QUAD, KXY_QUART,
    KXY_SMAX, KY0, L_P, M_AC, M_CC, R_CAJ, R_CT, R_TA, T_L, T_THETA0, X_CAJ, X_P, XBAR_0,
    Y_CAJ, Y_P,
)
from .tissue import AC, ALPHA, BETA, EPS1, GAMMA, L0, SIGMA0, T_A, T_S, kelvin_update_pre

_DX0 = X_CAJ - XBAR_0          # x_CAJ - xbar_0
_CT, _TA, _LIG, _MUC = 3, 4, 5, 6


@njit(cache=True, error_model="numpy")
def vp_x(theta, xi):
    """Vocal-process x coordinate (half-width), m (P1)."""
    return X_CAJ - _DX0 * np.cos(theta) + Y_CAJ * np.sin(theta) + xi


@njit(cache=True, error_model="numpy")
def adductory_strain(theta, psi):
    """Adductory strain eps_a (P2)."""
    return -(Y_CAJ * (1.0 - np.cos(theta)) - _DX0 * np.sin(theta) + psi) / L_P


@njit(cache=True, error_model="numpy")
def vf_strain(state):
    """Total VF strain eps = eps_t + eps_r + eps_a (P4) of the current state."""
    return state[L.EPS_T] + state[L.EPS_R] + adductory_strain(state[L.THETA], state[L.PSI])


@njit(cache=True, error_model="numpy")
def pgo_area(x02, y02, xi):
    """Posterior glottal opening area (full), m² (P18)."""
    xpw = X_P + xi
    if xpw < 0.0:
        xpw = 0.0
    a = (x02 + xpw) * (y02 - Y_P)
    return a if a > 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def _quartic_gate(s, smax):
    d = abs(s) - smax
    return d**4 if d > 0.0 else 0.0


#: largest step of the collision iteration carried by the Taylor recurrence (larger: direct)
COL_TAYLOR_MAX = 3e-3


@njit(cache=True, error_model="numpy")
def _rotate(s, c, d):
    """sin and cos of an angle advanced by a small ``d``, from its sin ``s`` and cos ``c``
    (angle addition with Taylor series of sin d, cos d; truncation < 1e-20 for |d| < 3e-3)."""
    d2 = d * d
    sd = d * (1.0 - d2 * _INV6 * (1.0 - d2 * _INV20))          # products: no division on the chain
    cd = 1.0 - d2 * 0.5 * (1.0 - d2 * _INV12 * (1.0 - d2 * _INV30))
    return s * cd + c * sd, c * cd - s * sd


_INV6, _INV12, _INV20, _INV30 = 1.0 / 6.0, 1.0 / 12.0, 1.0 / 20.0, 1.0 / 30.0


@njit(cache=True, error_model="numpy")
def _collision_iterate(s, c, xi):
    """x02 of an iterate with sin ``s`` and cos ``c`` (P1) and its gradient step (P12)."""
    x = X_CAJ - _DX0 * c + Y_CAJ * s + xi
    return x, -COL_MU * (2.0 * (x - COL_EPS) * (_DX0 * s + Y_CAJ * c))


@njit(cache=True, error_model="numpy")
def collision_angle(theta, xi):
    """Collision angle theta_c by the reference's fixed gradient iteration (P12, D26).

    Up to 101 gradient steps; they do not converge in practice, so all of them run
    whenever the arytenoids collide. Each step moves the angle by a small ``d`` (below
    1e-3 rad in practice), so sin and cos of the iterate are carried by :func:`_rotate`
    rather than evaluated anew (a step of ``COL_TAYLOR_MAX`` or more is evaluated
    directly); this agrees with direct evaluation to ~1e-15 rad. The same arithmetic
    runs lane by lane in :func:`collision_angles`.
    """
    th = theta
    c = np.cos(th)
    s = np.sin(th)
    j = 0
    while True:
        x, d = _collision_iterate(s, c, xi)
        if (0.0 < x < COL_EPS) or j > COL_MAXITER:
            break
        th = th + d
        if abs(d) < COL_TAYLOR_MAX:
            s, c = _rotate(s, c, d)
        else:
            c = np.cos(th)
            s = np.sin(th)
        j += 1
    return th


@njit(cache=True, error_model="numpy")
def collision_angles(theta, xi, out):
    """:func:`collision_angle` of many (theta, xi) pairs at once, bit for bit.

    The iterations of all pairs advance together, so their dependency chains
    interleave (and vectorise); a pair that stops keeps its value (its step is 0).
    A pair that ever needs a large step is redone by :func:`collision_angle`.
    """
    m = theta.shape[0]
    th = theta.copy()
    c = np.cos(th)
    s = np.sin(th)
    go = np.ones(m, dtype=np.bool_)
    big = np.zeros(m, dtype=np.bool_)
    for j in range(COL_MAXITER + 2):
        for e in range(m):
            x, d = _collision_iterate(s[e], c[e], xi[e])
            step = go[e] and not (0.0 < x < COL_EPS) and j <= COL_MAXITER
            if not step:
                d = 0.0
            big[e] = big[e] or abs(d) >= COL_TAYLOR_MAX
            th[e] = th[e] + d
            s[e], c[e] = _rotate(s[e], c[e], d)          # d = 0 leaves s, c exactly
            go[e] = step
    for e in range(m):
        out[e] = collision_angle(theta[e], xi[e]) if big[e] else th[e]


@njit(cache=True, error_model="numpy")
def posture_step(state, tissue, act):
    """Advance tissues, CAJ and CTJ by one posture step T_L (P16).

    Parameters
    ----------
    state : float64[STATE_SIZE]
        Flat simulator state, updated in place (posture part and derived outputs).
    tissue : float64[7, N_TISSUE_PARAMS]
        Tissue parameters (:func:`larynx_env.physics.tissue.tissue_parameters`).
    act : float64[5]
        Activations LCA, IA, PCA, CT, TA in [0, 1].

    The step is :func:`posture_forces`, the collision angle when the vocal processes
    collide (x02 <= 0, P12) and :func:`posture_joints`.
    """
    posture_step_pre(state, tissue, tissue_rates(tissue), act)


@njit(cache=True, error_model="numpy", inline="always")
def posture_step_pre(state, tissue, rates, act):
    """:func:`posture_step` with the tissue quotients :func:`tissue_rates` given."""
    fx, fy, tq, f_ct, f_vf = posture_forces_pre(state, tissue, rates, act)
    th = state[L.THETA]
    collide = state[L.X02] <= 0.0               # x02 = vp_x(theta, xi) of this state (P1)
    th_c = collision_angle(th, state[L.XI]) if collide else th
    posture_joints(state, fx, fy, tq, f_ct, f_vf, collide, th_c)


#: columns of :func:`tissue_rates`
RATE_S, RATE_A, SLOPE, STRAIN_K = 0, 1, 2, 3
N_RATES = 4


@njit(cache=True, error_model="numpy")
def tissue_rates(tissue):
    """Quotients of a tissue parameter array that every posture step uses, computed once,
    float64[7, N_RATES]: T_L / t_s, T_L / t_a (K8), -sigma0 / eps1 (K1) and the strain
    factor (-c_ar gamma / L0 for the CAJ muscles, K10; -L_p / L0 for the CT, K11), each
    the value the expression in the step evaluates to."""
    r = np.zeros((tissue.shape[0], N_RATES))
    for i in range(tissue.shape[0]):
        p = tissue[i]
        r[i, RATE_S] = T_L / p[T_S]
        r[i, RATE_A] = T_L / p[T_A]
        r[i, SLOPE] = -p[SIGMA0] / p[EPS1]
        if i < 3:
            r[i, STRAIN_K] = -C_AR * p[GAMMA] / p[L0]
        elif i == _CT:
            r[i, STRAIN_K] = -L_P / p[L0]
    return r


@njit(cache=True, error_model="numpy")
def posture_forces(state, tissue, act):
    """First part of a posture step: Kelvin tissue stresses (updated in state) and the
    resulting forces (K8-K12). Reads the derived outputs (strain, x02) of the state, as
    :func:`update_posture_outputs` leaves them.

    Returns
    -------
    (fx, fy, tq, f_ct, f_vf) : CAJ force components (N), CAJ torque (N m), CT force and
    vocal-fold (TA + ligament + mucosa) force (N).
    """
    return posture_forces_pre(state, tissue, tissue_rates(tissue), act)


@njit(cache=True, error_model="numpy")
def posture_forces_pre(state, tissue, rates, act):
    """:func:`posture_forces` with the tissue quotients :func:`tissue_rates` given."""
    th = state[L.THETA]
    et = state[L.EPS_T]
    er = state[L.EPS_R]
    # 1. strains from the state at the start of the step (K10-K12); the total strain
    # (P4) is the state's STRAIN, which update_posture_outputs keeps for this state
    eps = state[L.STRAIN]
    eps_ct = rates[_CT, STRAIN_K] * (et / COS_PHI + R_CT / R_TA * er)              # (K11)

    # 2. Kelvin tissues (K8) and forces (K9)
    fx = 0.0
    fy = 0.0
    tq = 0.0
    f_ct = 0.0
    f_vf = 0.0
    for i in range(7):
        p = tissue[i]
        if i < 3:
            e_i = rates[i, STRAIN_K] * th                                        # (K10)
        elif i == _CT:
            e_i = eps_ct
        else:
            e_i = eps                                                            # (K12)
        a_i = act[i] if i < 5 else 0.0
        s_new, sa_new = kelvin_update_pre(state[L.SIGMA + i], state[L.SIGMA_A + i], a_i, e_i, p,
                                          rates[i, RATE_S], rates[i, RATE_A], rates[i, SLOPE])
        state[L.SIGMA + i] = s_new
        state[L.SIGMA_A + i] = sa_new
        f = p[AC] * s_new                                                        # (K9)
        fx += p[ALPHA] * f
        fy += p[BETA] * f
        if i != _CT:
            tq += p[GAMMA] * f
        if i == _CT:
            f_ct = f
        elif i >= _TA:
            f_vf += f
    return fx, fy, tq, f_ct, f_vf


@njit(cache=True, error_model="numpy")
def posture_joints(state, fx, fy, tq, f_ct, f_vf, collide, th_c):
    """Second part of a posture step: CAJ (with the collision torque when ``collide``,
    at collision angle ``th_c``) and CTJ dynamics, derived outputs (P7-P15, P18)."""
    xi, dxi = state[L.XI], state[L.DXI]
    psi, dpsi = state[L.PSI], state[L.DPSI]
    th, dth = state[L.THETA], state[L.DTHETA]
    et, det = state[L.EPS_T], state[L.DEPS_T]
    er, der = state[L.EPS_R], state[L.DEPS_R]

    # 3. CAJ collision torque (P12, P13); the joints themselves in joints_lane
    fxc = 0.0
    fyc = 0.0
    tqc = 0.0
    t_theta = T_THETA0
    if not collide:
        th_c = th
    else:
        t_theta = 10.0 * T_THETA0
        kap = KAPPA0 * (1.0 + KAPPA_QUAD * th * th + KAPPA_QUART * _quartic_gate(th, KAPPA_THMAX))
        kc = COL_KFACTOR * kap / R_CAJ
        d = th - th_c
        tp = -kc * (d + COL_CUBIC * d * d * d)                                   # (P13)
        fxc = tp * (-_DX0 * np.cos(th) + Y_CAJ * np.sin(th))
        fyc = tp * (-Y_CAJ * np.cos(th) - _DX0 * np.sin(th))
        tqc = tp * R_CAJ
    (state[L.XI], state[L.DXI], state[L.PSI], state[L.DPSI], state[L.THETA], state[L.DTHETA],
     state[L.EPS_T], state[L.DEPS_T], state[L.EPS_R], state[L.DEPS_R]) = joints_lane(
        (xi, dxi, psi, dpsi, th, dth, et, det, er, der), fx, fy, tq, f_ct, f_vf, fxc, fyc, tqc, t_theta)
    state[L.THETA_C] = th_c
    update_posture_outputs(state)
    state[L.N_POSTURE] += 1.0


@njit(cache=True, error_model="numpy", inline="always")
def joints_lane(q, fx, fy, tq, f_ct, f_vf, fxc, fyc, tqc, t_theta):
    """CAJ and CTJ dynamics of one posture step on scalars (P7-P11, P14, P15, U2): the joint
    states ``q`` = (xi, dxi, psi, dpsi, theta, dtheta, eps_t, deps_t, eps_r, deps_r), the
    tissue forces, the collision forces (0 without collision) and the CAJ damping time; the
    new joint states in the same order. :func:`posture_joints`' arithmetic, for a loop
    across envs in vector registers too."""
    xi, dxi, psi, dpsi, th, dth, et, det, er, der = q
    # 3. CAJ (P7-P9, P12-P14)
    kx = KX0 * (1.0 + KXY_QUAD * xi * xi + KXY_QUART * _quartic_gate(xi, KXY_SMAX))
    ky = KY0 * (1.0 + KXY_QUAD * psi * psi + KXY_QUART * _quartic_gate(psi, KXY_SMAX))
    kap = KAPPA0 * (1.0 + KAPPA_QUAD * th * th + KAPPA_QUART * _quartic_gate(th, KAPPA_THMAX))
    delta = C_DTHETA * t_theta
    ax = (fx - kx * xi - D_X * dxi + fxc) / M_AC                                 # (P14)
    ay = (fy - ky * psi - D_Y * dpsi + fyc) / M_AC
    ath = (tq - kap * th - delta * dth + tqc) / I_AC
    h = T_L

    # 4. CTJ (P10, P11, P15)
    dt_ = L_P * et
    dr_ = L_P * er
    om = dr_ / R_TA
    kt = KT0 * (1.0 + KT_ROT / (np.pi * R_TA) * abs(dr_)) * (
        1.0 + KT_QUAD * dt_ * dt_ + KT_QUART * _quartic_gate(dt_, KT_DMAX))
    kr = KR0 * (1.0 + KR_TRANS * abs(dt_)) * (
        1.0 + KR_QUAD * om * om + KR_QUART * _quartic_gate(om, KR_WMAX))
    a_er = R_TA / (I_CC * L_P) * (R_CT * f_ct - R_TA * f_vf - kr * L_P / R_TA * er - D_R * L_P / R_TA * der)
    a_et = (COS_PHI * f_ct - f_vf - kt * L_P * et - D_T * L_P * det) / (M_CC * L_P)
    return (xi + h * dxi + 0.5 * h * h * ax, dxi + h * ax,                      # (U2)
            psi + h * dpsi + 0.5 * h * h * ay, dpsi + h * ay,
            th + h * dth + 0.5 * h * h * ath, dth + h * ath,
            et + h * det + 0.5 * h * h * a_et, det + h * a_et,
            er + h * der + 0.5 * h * h * a_er, der + h * a_er)


@njit(cache=True, error_model="numpy")
def update_posture_outputs(state):
    """Derived posture outputs x02, y02, strain, A_PGO of the current state (P1, P4, P5, P18)."""
    state[L.X02], state[L.Y02], state[L.STRAIN], state[L.A_PGO] = outputs_lane(
        state[L.THETA], state[L.XI], state[L.PSI], state[L.EPS_T], state[L.EPS_R])


@njit(cache=True, error_model="numpy", inline="always")
def outputs_lane(th, xi, psi, et, er):
    """:func:`update_posture_outputs` on scalars: (x02, y02, strain, A_PGO) of the joint
    state theta, xi, psi, eps_t, eps_r (P1, P4, P5, P18)."""
    x02 = vp_x(th, xi)
    eps = et + er + adductory_strain(th, psi)                                     # (P4)
    y02 = -L_P * eps                                                              # (P5)
    return x02, y02, eps, pgo_area(x02, y02, xi)


@njit(cache=True, error_model="numpy")
def posture_advance(state, tissue, act, out):
    """Run ``act.shape[0]`` posture steps, recording the posture outputs per step.

    Parameters
    ----------
    state : float64[STATE_SIZE], updated in place (the sample counter advances 5 per step).
    tissue : float64[7, N_TISSUE_PARAMS]
    act : float64[n, 5], activation of each step.
    out : float64[n, N_POSTURE_OUT], filled with the outputs after each step.

    Returns
    -------
    int
        -1 on success, else the index of the first step whose state was not finite.
    """
    n = act.shape[0]
    rates = tissue_rates(tissue)
    for k in range(n):
        posture_step_pre(state, tissue, rates, act[k])
        state[L.N_SAMPLE] += 5.0                 # a posture step spans 5 audio samples (U1)
        out[k, L.PO_STRAIN] = state[L.STRAIN]
        out[k, L.PO_X02] = state[L.X02]
        out[k, L.PO_Y02] = state[L.Y02]
        out[k, L.PO_XI] = state[L.XI]
        out[k, L.PO_PSI] = state[L.PSI]
        out[k, L.PO_THETA] = state[L.THETA]
        out[k, L.PO_APGO] = state[L.A_PGO]
        out[k, L.PO_EPS_T] = state[L.EPS_T]
        out[k, L.PO_EPS_R] = state[L.EPS_R]
        q = 0.0
        for i in range(L.THETA_C + 1):           # the posture part of the state
            q += state[i]
        if not abs(q) < np.inf:
            return k
    return -1
