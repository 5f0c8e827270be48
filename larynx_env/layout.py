"""Index layout of the flat simulator state vector.

The whole simulator state is one float64 vector (so that it can be copied, saved,
restored and stacked into ``(num_envs, STATE_SIZE)`` arrays for batched stepping).
These integer offsets name its entries; numba folds them in as constants.
"""

# --- posture: CAJ and CTJ states (P, §3.2) and tissue stresses (K) ----------
XI, DXI, PSI, DPSI, THETA, DTHETA = 0, 1, 2, 3, 4, 5
EPS_T, DEPS_T, EPS_R, DEPS_R = 6, 7, 8, 9
SIGMA = 10            # 7 total stresses, Pa
SIGMA_A = 17          # 7 active stresses, Pa
# derived posture outputs (after the last posture step)
X02, Y02, STRAIN, A_PGO, THETA_C = 24, 25, 26, 27, 28
# --- body-cover parameters (R, §4) -------------------------------------------
LG, TG, TU, TL, MU, ML, MB, KU, KL, KC, KB, X01 = 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40
A_TA = 41             # a_TA used by the rules
# --- TBCM (T, §5) ---------------------------------------------------------------
XU, VU, XL, VL, XB, VB = 42, 43, 44, 45, 46, 47
# --- noise filter memory (N3) ----------------------------------------------------
NZ_U1, NZ_U2, NZ_W1 = 48, 49, 50
# --- lip radiation memory (W5c) ----------------------------------------------------
PHI1, PHI2, PO = 51, 52, 53
# --- bookkeeping ------------------------------------------------------------------
N_SAMPLE = 54         # number of samples simulated so far (the 1-based index of the last one)
U_LAST = 55           # total glottal flow of the last sample (m^3/s)
P_COL = 56            # mean contact pressure of the last sample (Pa)
AM_LAST = 57          # membranous area after the last sample (m^2)
N_POSTURE = 58        # number of posture steps taken
N_SCALARS = 64

#: maximum number of sections of a tract
NMAX = 64
F_SUB = N_SCALARS
B_SUB = F_SUB + NMAX
F_SUP = B_SUB + NMAX
B_SUP = F_SUP + NMAX
STATE_SIZE = B_SUP + NMAX

# --- tract parameter vector (W1-W5) ------------------------------------------------
TR_N, TR_A1, TR_AN, TR_SIGN = 0, 1, 2, 3
TR_G1, TR_G2, TR_G3, TR_L1, TR_L2, TR_L3 = 4, 5, 6, 7, 8, 9
TR_HEADER = 16
TR_ATT = TR_HEADER            # a_k, NMAX entries
TR_REFL = TR_ATT + NMAX       # r_k, NMAX entries (N-1 used)
TR_AREA = TR_REFL + NMAX      # A_k, NMAX entries
TRACT_SIZE = TR_AREA + NMAX

# --- vocal-fold rest dimensions (R0) -------------------------------------------------
VF_L0, VF_T0, VF_DMUC, VF_DLIG, VF_DMUS = 0, 1, 2, 3, 4
VF_SIZE = 5

# --- per-sample output columns of the phonation kernel -------------------------------
OUT_AG, OUT_AM, OUT_APGO, OUT_U, OUT_UG, OUT_PO = 0, 1, 2, 3, 4, 5
OUT_PSUB, OUT_PSUP, OUT_XU, OUT_XL, OUT_XB = 6, 7, 8, 9, 10
OUT_STRAIN, OUT_X02, OUT_PCOL, OUT_ULIPS, OUT_PL = 11, 12, 13, 14, 15
N_OUT = 16

# --- per-step output columns of the posture kernel -------------------------------------
PO_STRAIN, PO_X02, PO_Y02, PO_XI, PO_PSI, PO_THETA, PO_APGO, PO_EPS_T, PO_EPS_R = range(9)
N_POSTURE_OUT = 9

# --- the batched kernel's lane arrays (larynx_env.vector.kernel) ---------------------------
# A lane group of up to LANES envs keeps what its envs step together in flat env-minor
# arrays: entry ``row`` of lane (env) ``e`` at ``row * LANES + e``, so that a loop over the
# lanes reads unit-stride rows at constant offsets of each other (vector registers).
#: envs per lane group
LANES = 8

# the glottis array (one sample's TBCM, flow and noise of every lane: vector.kernel._glottis_lanes)
GL_XU, GL_VU, GL_XL, GL_VL, GL_XB, GL_VB = 0, 1, 2, 3, 4, 5                  # mass states (T13)
GL_X01, GL_X02, GL_LG, GL_TU, GL_TL, GL_KU, GL_KL, GL_KC, GL_KB = 6, 7, 8, 9, 10, 11, 12, 13, 14   # body cover
GL_APGO = 15
# tbcm_coefficients, in their order: damping roots (T8), 1/masses (T12), t = T_l + T_u,
# T_l / t, 1/T_u, 1/T_l, 1/A_e (T10), 1/max(0, x02), 1/max(0, x01) (T2)
GL_SQ_U, GL_SQ_L, GL_C_B, GL_INV_MU, GL_INV_ML, GL_INV_MB = 16, 17, 18, 19, 20, 21
GL_T, GL_TL_T, GL_INV_TU, GL_INV_TL, GL_C_INV_AE, GL_INV_SU, GL_INV_SL = 22, 23, 24, 25, 26, 27, 28
# cover-mass geometry of the current state (T1-T3: tbcm.geometry_pre, in its order)
GL_DU, GL_DL, GL_AU, GL_AL, GL_AREA_U, GL_AREA_L = 29, 30, 31, 32, 33, 34
GL_GM, GL_INV_AE, GL_INV_AS = 35, 36, 37              # viscous flow term, 1/A_e, 1/A* (F3-F6)
GL_NZ1, GL_NZ2, GL_NZW, GL_USE = 38, 39, 40, 41      # noise filter memory (N3), noise on (1.0)
GL_PS, GL_PE, GL_PSP, GL_PEM, GL_W = 42, 43, 44, 45, 46    # this sample's inputs: P_s, P_e, p_s+, p_e-, draw
GL_U, GL_UG, GL_AG, GL_AM, GL_PCOL = 47, 48, 49, 50, 51    # this sample's outputs
GL_ROWS = 52
#: the rows of tbcm_coefficients and of the cover geometry
GL_COEFS = (GL_SQ_U, GL_SQ_L, GL_C_B, GL_INV_MU, GL_INV_ML, GL_INV_MB, GL_T, GL_TL_T, GL_INV_TU, GL_INV_TL,
            GL_C_INV_AE, GL_INV_SU, GL_INV_SL)
GL_GEO = (GL_DU, GL_DL, GL_AU, GL_AL, GL_AREA_U, GL_AREA_L)
#: the rows of the mass states and the state entries they hold
GL_MASS = (GL_XU, GL_VU, GL_XL, GL_VL, GL_XB, GL_VB)
GL_MASS_STATE = (XU, VU, XL, VL, XB, VB)
#: the rows carried from sample to sample, and their state entries
GL_CARRY = GL_MASS + (GL_NZ1, GL_NZ2, GL_NZW, GL_U, GL_PCOL, GL_AM)
GL_CARRY_STATE = GL_MASS_STATE + (NZ_U1, NZ_U2, NZ_W1, U_LAST, P_COL, AM_LAST)
#: the rows of the body-cover parameters (set at posture steps), and their state entries
GL_BODY = (GL_X01, GL_X02, GL_LG, GL_TU, GL_TL, GL_KU, GL_KL, GL_KC, GL_KB, GL_APGO)
GL_BODY_STATE = (X01, X02, LG, TU, TL, KU, KL, KC, KB, A_PGO)

# the posture array (a posture step of every lane: vector.kernel._posture_lanes): rows
# 0 .. A_TA are the posture and body-cover entries of the state (rows = state indices),
# then the activations (LCA, IA, PCA, CT, TA), the tissue forces (K9), the CT strain
# (K11), the rest dimensions (rows PQ_VF + VF_*), A_e, and from PQ_TISSUE on the tissue
# parameters and the tissue rates (their row tables in vector.kernel: their sizes are the
# tissue model's)
PQ_STATE = A_TA + 1
PQ_ACT = PQ_STATE
PQ_FX, PQ_FY, PQ_TQ, PQ_FCT, PQ_FVF = PQ_ACT + 5, PQ_ACT + 6, PQ_ACT + 7, PQ_ACT + 8, PQ_ACT + 9
PQ_EPS_CT = PQ_ACT + 10
PQ_VF = PQ_EPS_CT + 1
PQ_AE = PQ_VF + VF_SIZE
PQ_TISSUE = PQ_AE + 1

# --- names (for error messages) ---------------------------------------------------------
#: name of each output column, as the :class:`larynx_env.SimulationResult` attribute
OUT_NAMES = ("ag", "am", "a_pgo", "ug", "ug_clean", "po", "psub", "psup", "xu", "xl", "xb",
             "strain", "x02", "p_col", "u_lips", "pl")

_SCALAR_NAMES = {
    XI: "xi", DXI: "dxi", PSI: "psi", DPSI: "dpsi", THETA: "theta", DTHETA: "dtheta",
    EPS_T: "eps_t", DEPS_T: "deps_t", EPS_R: "eps_r", DEPS_R: "deps_r",
    X02: "x02", Y02: "y02", STRAIN: "strain", A_PGO: "a_pgo", THETA_C: "theta_c",
    LG: "lg", TG: "tg", TU: "tu", TL: "tl", MU: "mu", ML: "ml", MB: "mb", KU: "ku", KL: "kl",
    KC: "kc", KB: "kb", X01: "x01", A_TA: "a_ta", XU: "xu", VU: "vu", XL: "xl", VL: "vl",
    XB: "xb", VB: "vb", NZ_U1: "noise_u1", NZ_U2: "noise_u2", NZ_W1: "noise_w1",
    PHI1: "radiation_phi1", PHI2: "radiation_phi2", PO: "radiation_po", N_SAMPLE: "n_sample",
    U_LAST: "u_last", P_COL: "p_col_last", AM_LAST: "am_last", N_POSTURE: "n_posture",
}


def state_name(i: int) -> str:
    """Name of entry ``i`` of the flat state (e.g. ``"xu"``, ``"sigma[3]"``, ``"f_sup[12]"``)."""
    if i in _SCALAR_NAMES:
        return _SCALAR_NAMES[i]
    if SIGMA <= i < SIGMA + 7:
        return f"sigma[{i - SIGMA}]"
    if SIGMA_A <= i < SIGMA_A + 7:
        return f"sigma_a[{i - SIGMA_A}]"
    for base, label in ((F_SUB, "f_sub"), (B_SUB, "b_sub"), (F_SUP, "f_sup"), (B_SUP, "b_sup")):
        if base <= i < base + NMAX:
            return f"{label}[{i - base}]"
    return f"state[{i}]"
