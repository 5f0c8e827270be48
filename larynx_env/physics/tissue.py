"""Kelvin tissue model of the seven laryngeal tissues (docs/model.md §2).

Tissue order (index 0..6): LCA, IA, PCA, CT, TA, LIG, MUC. The five muscles take
activations in [0, 1]; the ligament and the mucosa are passive.

The per-tissue constants (Table 2.2) come from ``data/tissue_constants.csv`` and the
stress parameters (Table 2.1 and the alternative sets) from
``data/tissue_stress_parameters.csv``. :func:`tissue_parameters` packs one set into a
``(7, N_TISSUE_PARAMS)`` float64 array that the numba kernels read by the column
indices defined here.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..constants import read_csv

TISSUES = ("LCA", "IA", "PCA", "CT", "TA", "LIG", "MUC")
N_TISSUES = len(TISSUES)

#: selectable stress parameter sets; the first is the default (docs/model.md D1, D32)
PARAMETER_SETS = ("Alzamendi2020", "PaperTableA1", "Titze2006", "Palaparthi2019")
DEFAULT_PARAMETER_SET = PARAMETER_SETS[0]

# column indices of the tissue parameter array
SIGMA0, SIGMA2, EPS1, EPS2, BEXP, SIGMA_M = 0, 1, 2, 3, 4, 5
L0, AC, B_ACT, EPS_M, T_A, T_S, T_P, DEPS_MAX = 6, 7, 8, 9, 10, 11, 12, 13
ALPHA, BETA, GAMMA = 14, 15, 16
N_TISSUE_PARAMS = 17


def _tissue_constants() -> dict[str, dict[str, float]]:
    out = {}
    for row in read_csv("tissue_constants.csv"):
        out[row["tissue"]] = {k: float(v) for k, v in row.items() if k != "tissue"}
    return out


def _stress_sets() -> dict[str, dict[str, dict[str, float]]]:
    out: dict[str, dict[str, dict[str, float]]] = {}
    for row in read_csv("tissue_stress_parameters.csv"):
        vals = {k: float(row[k]) for k in ("sigma0_Pa", "sigma2_Pa", "eps1", "eps2", "B", "sigma_m_Pa")}
        out.setdefault(row["parameter_set"], {})[row["tissue"]] = vals
    return out


_CONST = _tissue_constants()
_SETS = _stress_sets()


def tissue_parameters(parameter_set: str | None = None) -> np.ndarray:
    """Parameter array of the seven tissues for a named stress parameter set.

    Parameters
    ----------
    parameter_set : str, optional
        One of :data:`PARAMETER_SETS`; default ``"Alzamendi2020"`` (the reference
        implementation's set, recommended by docs/model.md §2.4).

    Returns
    -------
    numpy.ndarray
        ``(7, N_TISSUE_PARAMS)`` float64, SI units (Pa, m, m², s), columns as the
        module-level indices ``SIGMA0 ... GAMMA``.
    """
    name = DEFAULT_PARAMETER_SET if parameter_set is None else parameter_set
    if name not in _SETS:
        raise ValueError(f"params: unknown tissue parameter set {name!r}; valid: {', '.join(PARAMETER_SETS)}")
    p = np.zeros((N_TISSUES, N_TISSUE_PARAMS))
    for i, t in enumerate(TISSUES):
        s, c = _SETS[name][t], _CONST[t]
        p[i, SIGMA0] = s["sigma0_Pa"]
        p[i, SIGMA2] = s["sigma2_Pa"]
        p[i, EPS1] = s["eps1"]
        p[i, EPS2] = s["eps2"]
        p[i, BEXP] = s["B"]
        p[i, SIGMA_M] = s["sigma_m_Pa"]
        p[i, L0] = c["L0_m"]
        p[i, AC] = c["Ac_m2"]
        p[i, B_ACT] = c["b"]
        p[i, EPS_M] = c["eps_m"]
        p[i, T_A] = c["t_a_s"]
        p[i, T_S] = c["t_s_s"]
        p[i, T_P] = c["t_p_s"]
        p[i, DEPS_MAX] = c["deps_max_per_s"]
        p[i, ALPHA] = c["alpha_dircos_x"]
        p[i, BETA] = c["beta_dircos_y"]
        p[i, GAMMA] = c["gamma_moment_arm_m"]
    return p


@njit(cache=True, error_model="numpy")
def passive_stress(eps, sigma0, sigma2, eps1, eps2, b):
    """Passive fibre stress sigma_p(eps) in Pa (K1)."""
    return passive_stress_pre(eps, -sigma0 / eps1, sigma2, eps1, eps2, b)


@njit(cache=True, error_model="numpy")
def passive_stress_pre(eps, slope, sigma2, eps1, eps2, b):
    """:func:`passive_stress` with its linear slope ``-sigma0 / eps1`` given (the same value)."""
    if eps < eps1:
        return 0.0
    s = slope * (eps - eps1)
    if eps > eps2:
        d = b * (eps - eps2)
        s += sigma2 * (np.exp(d) - 1.0 - d)
    return s


@njit(cache=True, error_model="numpy")
def active_factor(eps, b_act, eps_m):
    """Active stress-strain factor f(eps) (K3)."""
    f = 1.0 - b_act * (eps - eps_m) ** 2
    return f if f > 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def kelvin_update(sig, sig_a, a, eps, p, h):
    """One forward-Euler step of the Kelvin ODEs of one tissue (K5-K8, zero strain rate K13).

    Parameters
    ----------
    sig, sig_a : float
        Total and active stress at the start of the step (Pa).
    a : float
        Activation (0 for LIG and MUC).
    eps : float
        Tissue strain.
    p : 1-D array
        The tissue's row of the parameter array.
    h : float
        Step (s), T_L.

    Returns
    -------
    (sig_new, sig_a_new) : floats, Pa. With zero strain rate g = 1 and the
    parallel-damping term vanishes.
    """
    return kelvin_update_pre(sig, sig_a, a, eps, p, h / p[T_S], h / p[T_A], -p[SIGMA0] / p[EPS1])


@njit(cache=True, error_model="numpy")
def kelvin_update_pre(sig, sig_a, a, eps, p, rate_s, rate_a, slope):
    """:func:`kelvin_update` with ``h / t_s``, ``h / t_a`` and the passive slope
    ``-sigma0 / eps1`` given (:func:`larynx_env.physics.posture_model.tissue_rates`): bit for bit the same step."""
    return kelvin_lane(sig, sig_a, a, eps, p[SIGMA2], p[EPS1], p[EPS2], p[BEXP], p[SIGMA_M], p[B_ACT],
                       p[EPS_M], rate_s, rate_a, slope, False)


@njit(cache=True, error_model="numpy", inline="always")
def kelvin_lane(sig, sig_a, a, eps, sigma2, eps1, eps2, bexp, sigma_m, b_act, eps_m, rate_s, rate_a, slope,
                select):
    """:func:`kelvin_update_pre` on scalars (the tissue's parameters given one by one).

    ``select`` (a constant at each call site) evaluates the passive stress with every case
    computed and the result selected (the exponential always evaluated), for a loop across
    envs in vector registers; otherwise with branches. Both give the same values."""
    if select:
        lin = slope * (eps - eps1)                                            # (K1)
        d = bexp * (eps - eps2)
        ex = np.exp(d)
        sp = lin + sigma2 * (ex - 1.0 - d) if eps > eps2 else lin
        sp = 0.0 if eps < eps1 else sp
    else:
        sp = passive_stress_pre(eps, slope, sigma2, eps1, eps2, bexp)
    target = a * sigma_m * active_factor(eps, b_act, eps_m)                   # (K5)
    sig_new = sig + rate_s * (-sig + sig_a + sp)                               # (K8), old sig_a
    sig_a_new = sig_a + rate_a * (-sig_a + target)                             # (K8)
    return sig_new, sig_a_new
