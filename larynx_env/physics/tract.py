"""Wave-reflection analog of the sub- and supraglottal tracts (docs/model.md §8).

:func:`tract_parameters` turns an area function into the flat parameter vector of
:mod:`larynx_env.layout` (attenuations, reflection coefficients, radiation filter);
the numba functions advance the travelling waves by one sample (W6).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .. import layout as L
from ..constants import C_AIR, FS, LOSS_SUB, LOSS_SUPRA, R_GLOTTIS, R_LUNG, R_RAD, RHO


def tract_parameters(areas, dz, kind):
    """Parameter vector of one tract.

    Parameters
    ----------
    areas : array of float
        Section areas A_1..A_N (m²), section 1 at the glottis; N even, N <= NMAX.
    dz : float or array
        Tabulated section length (m); enters only the losses (W1, W2, D18).
    kind : {"sub", "supra"}

    Returns
    -------
    numpy.ndarray, float64[TRACT_SIZE]
    """
    a = np.asarray(areas, dtype=float)
    n = a.size
    if n % 2 or n < 2 or n > L.NMAX:
        raise ValueError(f"areas: a tract needs an even number of sections in [2, {L.NMAX}], got {n}")
    if not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise ValueError("areas: section areas must be finite and > 0 (m^2)")
    loss = LOSS_SUB if kind == "sub" else LOSS_SUPRA
    p = np.zeros(L.TRACT_SIZE)
    p[L.TR_N] = n
    p[L.TR_A1] = a[0]
    p[L.TR_AN] = a[-1]
    p[L.TR_SIGN] = -1.0 if kind == "sub" else 1.0                                 # (W5a)
    p[L.TR_ATT:L.TR_ATT + n] = 1.0 - loss / np.sqrt(a) * np.broadcast_to(dz, a.shape)   # (W2)
    p[L.TR_REFL:L.TR_REFL + n - 1] = (a[:-1] - a[1:]) / (a[:-1] + a[1:])           # (W3)
    p[L.TR_AREA:L.TR_AREA + n] = a
    if kind != "sub":                                                             # (W5c)
        an = a[-1]
        a_n = p[L.TR_ATT + n - 1]
        inert = 2.0 * FS / C_AIR * 8.0 / 3.0 * np.sqrt(an / np.pi**3)
        r = R_RAD
        b1 = inert - r + r * inert
        b2 = inert + r + r * inert
        c1 = inert - r - r * inert
        c2 = -inert - r + r * inert
        p[L.TR_G1] = c2 / b2 * a_n
        p[L.TR_G2] = c1 / b2 * a_n
        p[L.TR_G3] = b1 / b2
        p[L.TR_L1] = (b2 + c2) / b2 * a_n
        p[L.TR_L2] = (c1 - b1) / b2 * a_n
        p[L.TR_L3] = b1 / b2
    return p


@njit(cache=True, error_model="numpy")
def _scatter(f, b, att, refl, j):
    """Junction between sections j and j+1 (0-based) (W4), in its one-multiplier form:
    with fa = a_j f_j, ba = a_{j+1} b_{j+1} and d = r_j (fa - ba), f_{j+1} = fa + d
    = (1 + r_j) fa - r_j ba and b_j = ba + d = r_j fa + (1 - r_j) ba."""
    fa = att[j] * f[j]
    ba = att[j + 1] * b[j + 1]
    d = refl[j] * (fa - ba)
    f[j + 1] = fa + d
    b[j] = ba + d


@njit(cache=True, error_model="numpy")
def tract_step(f, b, tp, u, pl, state, is_sub):
    """Advance one tract by one sample (W5, W6).

    Parameters
    ----------
    f, b : float64[NMAX] views, forward and backward waves (Pa), updated in place.
    tp : float64[TRACT_SIZE], tract parameters.
    u : float, total glottal flow of this sample (m³/s).
    pl : float, lung pressure (Pa), used by the subglottal tract only.
    state : the flat state (lip radiation memory, supraglottal tract only).
    is_sub : bool.
    """
    n = int(tp[L.TR_N])
    att = tp[L.TR_ATT:L.TR_ATT + n]
    refl = tp[L.TR_REFL:L.TR_REFL + n]
    f[0] = tp[L.TR_SIGN] * RHO * C_AIR / tp[L.TR_A1] * u + R_GLOTTIS * att[0] * b[0]   # (W5a)
    for j in range(1, n - 1, 2):                                                 # first half-step
        _scatter(f, b, att, refl, j)
    if is_sub:
        b[n - 1] = pl + R_LUNG * att[n - 1] * f[n - 1]                            # (W5b)
    else:
        b[n - 1] = tp[L.TR_G2] * state[L.PHI2] + tp[L.TR_G1] * state[L.PHI1] + tp[L.TR_G3] * b[n - 1]   # (W5c)
    for j in range(0, n - 1, 2):                                                 # second half-step
        _scatter(f, b, att, refl, j)
    if not is_sub:
        state[L.PO] = tp[L.TR_L2] * state[L.PHI2] + tp[L.TR_L1] * state[L.PHI1] + tp[L.TR_L3] * state[L.PO]
        state[L.PHI2] = state[L.PHI1]
        state[L.PHI1] = f[n - 1]


@njit(cache=True, error_model="numpy")
def lip_volume_velocity(f, b, tp):
    """Volume velocity in the last supraglottal section, m³/s, toward the lips (W7)."""
    n = int(tp[L.TR_N])
    return tp[L.TR_AREA + n - 1] / (RHO * C_AIR) * (f[n - 1] - b[n - 1])


# --- struct-of-arrays form of both tracts (what the single-env kernel steps) -------------
# One flat float64 buffer holds the waves of both tracts split by section parity, and
# the junction coefficients of the two half-steps, in rows of SOA_R lanes at constant
# offsets: lanes 0..hs-1 are the subglottal tract's section pairs (2i, 2i+1), lanes
# hs..hs+hu-1 the supraglottal tract's. A half-step (whose junctions are independent,
# W6) then runs over unit-stride rows with a compile-time trip count, so the compiler
# proves that the rows do not overlap and keeps the junction updates in vector registers.
# A junction (W4, :func:`_scatter`'s form) loads two waves and three coefficients
# (a, a', r) and stores two waves; the first half-step's a' = a_2i+2 has a row of its
# own (a_2i shifted by one lane), so that of its loads only b_2i+2 is misaligned. Lanes
# without a junction (the odd junction past each tract's last section pair, and the
# lanes past hs + hu) have r = 0, and the lanes past hs + hu also a = 0.
SOA_R = L.NMAX + 4                                                  # lanes per row (a multiple of 4)
# The f_2i row starts 3 lanes into its row: the first half-step stores f_2i+2 from lane
# i (lanes 1, 5, 9, ...) at 32-byte boundaries, so its stores are aligned vectors and
# the misaligned access is the second half-step's load instead
SOA_FE, SOA_FO, SOA_BE, SOA_BO = 3, SOA_R, 2 * SOA_R, 3 * SOA_R      # f_2i, f_2i+1, b_2i, b_2i+1
SOA_AE, SOA_AO, SOA_AX = 4 * SOA_R, 5 * SOA_R, 6 * SOA_R             # attenuations a_2i, a_2i+1, a_2i+2
SOA_RA, SOA_RB = 7 * SOA_R, 8 * SOA_R                                # r of junction 2i+1, of junction 2i
SOA_SIZE = 9 * SOA_R


@njit(cache=True, error_model="numpy")
def _soa_fill(w, f, b, tp, lane0):
    n = int(tp[L.TR_N])
    for i in range(n // 2):
        q = lane0 + i
        w[SOA_FE + q] = f[2 * i]
        w[SOA_FO + q] = f[2 * i + 1]
        w[SOA_BE + q] = b[2 * i]
        w[SOA_BO + q] = b[2 * i + 1]
        w[SOA_AE + q] = tp[L.TR_ATT + 2 * i]
        w[SOA_AO + q] = tp[L.TR_ATT + 2 * i + 1]
        w[SOA_RB + q] = tp[L.TR_REFL + 2 * i]
        if 2 * i + 1 < n - 1:
            w[SOA_RA + q] = tp[L.TR_REFL + 2 * i + 1]
        if q > 0:
            w[SOA_AX + q - 1] = w[SOA_AE + q]


@njit(cache=True, error_model="numpy")
def tracts_soa(f_sub, b_sub, sub, f_sup, b_sup, sup):
    """The struct-of-arrays buffer of both tracts from their waves and parameters.

    Stepping the buffer (:func:`soa_half_step_odd`, :func:`soa_half_step_even`) evaluates
    :func:`_scatter`'s expressions, so it is bit for bit :func:`tract_step`.
    """
    w = np.empty(SOA_SIZE)
    tracts_soa_into(w, f_sub, b_sub, sub, f_sup, b_sup, sup)
    return w


@njit(cache=True, error_model="numpy")
def tracts_soa_into(w, f_sub, b_sub, sub, f_sup, b_sup, sup):
    """:func:`tracts_soa` into ``w`` (float64[SOA_SIZE], overwritten)."""
    w[:] = 0.0
    _soa_fill(w, f_sub, b_sub, sub, np.int64(0))        # np.int64: no literal-valued specialisation
    _soa_fill(w, f_sup, b_sup, sup, int(sub[L.TR_N]) // 2)


@njit(cache=True, error_model="numpy")
def tracts_soa_store(w, f_sub, b_sub, ns, f_sup, b_sup, nu):
    """Write the waves of the buffer back into section order."""
    hs = ns // 2
    for i in range(hs):
        f_sub[2 * i] = w[SOA_FE + i]
        f_sub[2 * i + 1] = w[SOA_FO + i]
        b_sub[2 * i] = w[SOA_BE + i]
        b_sub[2 * i + 1] = w[SOA_BO + i]
    for i in range(nu // 2):
        f_sup[2 * i] = w[SOA_FE + hs + i]
        f_sup[2 * i + 1] = w[SOA_FO + hs + i]
        b_sup[2 * i] = w[SOA_BE + hs + i]
        b_sup[2 * i + 1] = w[SOA_BO + hs + i]


@njit(inline="always", error_model="numpy")
def _odd(w, lanes):
    for i in range(lanes):
        fa = w[SOA_AO + i] * w[SOA_FO + i]
        ba = w[SOA_AX + i] * w[SOA_BE + i + 1]
        d = w[SOA_RA + i] * (fa - ba)
        w[SOA_FE + i + 1] = fa + d
        w[SOA_BO + i] = ba + d


@njit(inline="always", error_model="numpy")
def _even(w, lanes):
    for i in range(lanes):
        fa = w[SOA_AE + i] * w[SOA_FE + i]
        ba = w[SOA_AO + i] * w[SOA_BO + i]
        d = w[SOA_RB + i] * (fa - ba)
        w[SOA_FO + i] = fa + d
        w[SOA_BE + i] = ba + d


#: lanes of the short half-steps: every shipped pair of tracts has at most 42 section
#: pairs (38 subglottal sections and at most 46 supraglottal ones). LLVM vectorises the
#: half-steps 4 wide with two vectors per iteration, so a trip count that is not a multiple
#: of 8 leaves its last lanes scalar (44 lanes: 40 in vectors and 4 scalar, slower than 48;
#: numba does not run LLVM's SLP vectoriser, which could pack a 4-lane tail)
SOA_SHORT = 48


@njit(cache=True, error_model="numpy", inline="always")
def soa_half_step_odd(w, short):
    """Junctions 1, 3, ..., N-3 of both tracts (the first half-step, W4, W6), over
    :data:`SOA_SHORT` lanes if ``short`` (hs + hu <= SOA_SHORT) else all but the last.
    The lane of a tract's last section pair (no junction: r = 0) writes a_N f_N into the
    next lane's f_1 and a_1 b_1 of the next lane into that tract's b_N: both are set by the
    boundary conditions afterwards (W5a-c); past the tracts' last lane (a = 0) it writes 0,
    or a_N f_N of the supraglottal tract into the unused lane hs + hu of f_2i (read only
    times its zero attenuation). The trip counts are compile-time constants (so the loop is
    vectorised without run-time overlap checks); the short one is a multiple of 8, so that
    no lane is left to a scalar remainder loop. Both are inlined: a call of the long one
    (never taken by the shipped tracts) in the sample loop made the single-env kernel
    ~3 % slower (LLVM must assume a call writes any memory)."""
    if short:
        _odd(w, SOA_SHORT)
    else:
        _odd(w, L.NMAX - 1)


@njit(cache=True, error_model="numpy", inline="always")
def soa_half_step_even(w, short):
    """Junctions 0, 2, ..., N-2 of both tracts (the second half-step, W4, W6); lanes as
    :func:`soa_half_step_odd` (all of them when not short)."""
    if short:
        _even(w, SOA_SHORT)
    else:
        _even(w, L.NMAX)


@njit(cache=True, error_model="numpy")
def boundary_coefficients(tp):
    """(k_u, g_0, k_end, lip) of a tract: the coefficient of u and of b_1 in f_1 (W5a), of
    f_N in b_N (R_lung a_N, W5b; subglottal) and A_N / (rho c) (W7), each as the
    expressions of :func:`tract_step` and :func:`lip_volume_velocity` evaluate them."""
    n = int(tp[L.TR_N])
    return (tp[L.TR_SIGN] * RHO * C_AIR / tp[L.TR_A1], R_GLOTTIS * tp[L.TR_ATT],
            R_LUNG * tp[L.TR_ATT + n - 1], tp[L.TR_AREA + n - 1] / (RHO * C_AIR))



# --- one sample of both tracts, the block every phonation kernel runs ----------------------
#: entries of :func:`tract_constants`
TC_ES, TC_U0, TC_EU, TC_SHORT = 0, 1, 2, 3
TC_KS, TC_GS, TC_LUNG, TC_KU, TC_GU, TC_LIP = 4, 5, 6, 7, 8, 9
TC_G1, TC_G2, TC_G3, TC_L1, TC_L2, TC_L3 = 10, 11, 12, 13, 14, 15
TC_AN_S, TC_HALF_C = 16, 17


@njit(cache=True, error_model="numpy")
def tract_constants(sub, sup, half_lung):
    """What :func:`tract_sample` needs of the tract pair ``sub``, ``sup`` (fixed during a run),
    as a tuple (entries ``TC_*``): the lanes of the struct-of-arrays buffer (:func:`tracts_soa`)
    holding the last subglottal section pair, the first and the last supraglottal one, and
    whether the pair fits the short half-steps (:data:`SOA_SHORT`); the boundary
    coefficients (:func:`boundary_coefficients`) of both tracts; the lip-radiation filter
    (W5c); and, for ``half_lung`` (the aTBCM lung end, W5b', E5), r_s = 1 at the glottis
    (the coefficient of b_1 in f_1 is a_1), a_N of the subglottal tract and A_N / (rho c)."""
    hs = int(sub[L.TR_N]) // 2
    hu = int(sup[L.TR_N]) // 2
    k_s, g_s, lung, _ = boundary_coefficients(sub)
    k_u, g_u, _, lip = boundary_coefficients(sup)
    if half_lung:                                                                 # (W5a) with r_s = 1
        g_s = sub[L.TR_ATT]
    return (hs - 1, hs, hs + hu - 1, hs + hu <= SOA_SHORT, k_s, g_s, lung, k_u, g_u, lip,
            sup[L.TR_G1], sup[L.TR_G2], sup[L.TR_G3], sup[L.TR_L1], sup[L.TR_L2], sup[L.TR_L3],
            sub[L.TR_ATT + 2 * hs - 1], sub[L.TR_AN] / (RHO * C_AIR))


@njit(error_model="numpy", inline="always")
def glottal_waves(w, tc):
    """The waves at the glottis of both tracts in the buffer ``w`` (:func:`tracts_soa`) with
    constants ``tc`` (:func:`tract_constants`), as a run starts: ``(be_s, be_u, p_sub,
    p_sup)``, the incident waves b_1 of the sub- and supraglottal tracts and the pressures
    f_1 + b_1 there (Pa; S2.3)."""
    u0 = tc[TC_U0]                             # lane of the first supraglottal section pair
    be_s, be_u = w[SOA_BE], w[SOA_BE + u0]
    return be_s, be_u, be_s + w[SOA_FE], be_u + w[SOA_FE + u0]


@njit(error_model="numpy", inline="always")
def tract_sample(w, tc, u, pl, be_s, be_u, phi1, phi2, po, half_lung):
    """Both tracts by one sample (S2.8): first half-step, the boundaries (W5a-c; W5b' for
    ``half_lung``), second half-step, and the lip volume velocity (W7).

    Parameters
    ----------
    w : float64[SOA_SIZE], the struct-of-arrays buffer of both tracts (:func:`tracts_soa`),
        updated in place.
    tc : tuple, :func:`tract_constants` of the pair.
    u : float, this sample's total glottal flow (m³/s).
    pl : float, this sample's lung pressure (Pa).
    be_s, be_u : float, the incident waves b_1 at the glottis of the sub- and supraglottal
        tracts (Pa), as the previous sample left them.
    phi1, phi2, po : float, the lip-radiation memory (W5c).
    half_lung : bool, the aTBCM lung end (W5b', E5; ``tc`` made with the same flag); a
        constant at the call sites of the symmetric kernels, so that the branch folds away.

    Returns
    -------
    (be_s, be_u, p_sub, p_sup, phi1, phi2, po, u_lips) : the new incident waves, the
    pressures at the glottis (Pa), the new radiation memory and the lip volume velocity
    (m³/s). The expressions of :func:`tract_step` and :func:`lip_volume_velocity` (and, for
    the aTBCM lung end, of the bilateral model's own subglottal step), in their order.
    """
    e_s, u0, e_u, short = tc[TC_ES], tc[TC_U0], tc[TC_EU], tc[TC_SHORT]
    b_end_s = w[SOA_BO + e_s]
    b_end = w[SOA_BO + e_u]
    soa_half_step_odd(w, short)
    fe_s = tc[TC_KS] * u + tc[TC_GS] * be_s                                       # (W5a)
    fe_u = tc[TC_KU] * u + tc[TC_GU] * be_u
    w[SOA_FE] = fe_s
    w[SOA_FE + u0] = fe_u
    if half_lung:                                                                 # (W5b')
        w[SOA_BO + e_s] = (pl - tc[TC_HALF_C] * (tc[TC_AN_S] * w[SOA_FO + e_s] - b_end_s)) / 2.0
    else:                                                                         # (W5b)
        w[SOA_BO + e_s] = pl + tc[TC_LUNG] * w[SOA_FO + e_s]
    w[SOA_BO + e_u] = tc[TC_G2] * phi2 + tc[TC_G1] * phi1 + tc[TC_G3] * b_end     # (W5c)
    soa_half_step_even(w, short)
    be_s = w[SOA_BE]
    be_u = w[SOA_BE + u0]
    po = tc[TC_L2] * phi2 + tc[TC_L1] * phi1 + tc[TC_L3] * po
    phi2 = phi1
    phi1 = w[SOA_FO + e_u]
    u_lips = tc[TC_LIP] * (phi1 - w[SOA_BO + e_u])                                # (W7)
    return be_s, be_u, be_s + fe_s, be_u + fe_u, phi1, phi2, po, u_lips
