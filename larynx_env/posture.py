"""Posture-only simulation: ``larynx_env.posture()`` (docs/model.md §3)."""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np

from . import layout as L
from .constants import FS_POSTURE, L_P, TABLE
from .physics.bilateral import check_model, is_bilateral, pgo_atbcm, split_sides
from .physics.posture_model import adductory_strain, posture_advance, update_posture_outputs
from .physics.tissue import tissue_parameters
from .simulator import SimulationError
from .validation import activation_schedule, positive_duration

__all__ = ["posture", "PostureResult", "BilateralPostureResult", "bilateral_posture", "rest_x02"]


def _tissue(params) -> np.ndarray:
    if params is None or isinstance(params, str):
        return tissue_parameters(params)
    p = np.asarray(params, dtype=float)
    if p.shape != tissue_parameters().shape:
        raise ValueError(f"params: expected a parameter-set name or a {tissue_parameters().shape} array, got shape {p.shape}")
    return p


@dataclass
class PostureHistory:
    """Time series of the posture outputs, one entry per posture step (fs/5 = 8820 Hz).

    Attributes carry the same names and units as :class:`PostureResult`; ``t`` is the
    time after each step (s).
    """

    t: np.ndarray
    strain: np.ndarray
    x02: np.ndarray
    y02: np.ndarray
    xi: np.ndarray
    psi: np.ndarray
    theta: np.ndarray
    a_pgo: np.ndarray
    eps_t: np.ndarray
    eps_r: np.ndarray
    eps_a: np.ndarray
    glottic_angle: np.ndarray
    vp_distance_pct: np.ndarray
    vf_length: np.ndarray


@dataclass
class PostureResult:
    """Posture at the end of a :func:`posture` run.

    Attributes
    ----------
    strain : float
        Total VF strain (fraction, P4).
    x02, y02 : float
        Vocal-process coordinates (m, P1, P5); x02 is a half-width.
    xi, psi : float
        CAJ centre displacements (m).
    theta : float
        Arytenoid rotation (rad, counter-clockwise = adduction).
    eps_t, eps_r, eps_a : float
        Translational, rotational and adductory strain components.
    a_pgo : float
        Posterior glottal opening area (m², full area, P18).
    glottic_angle : float
        Glottic angle (degrees, P17).
    vp_distance_pct : float
        x02 relative to the zero-activation rest, % (P19).
    vf_length : float
        TBCM VF length L0 (1 + strain) with L0 = 16 mm (m, P20).
    sigma : numpy.ndarray
        The seven total tissue stresses (Pa) in the order LCA, IA, PCA, CT, TA, LIG, MUC.
    history : PostureHistory
        Time series of every output above at the posture rate.
    state : numpy.ndarray
        The final flat simulator state (layout of :mod:`larynx_env.layout`).
    """

    strain: float
    x02: float
    y02: float
    xi: float
    psi: float
    theta: float
    eps_t: float
    eps_r: float
    eps_a: float
    a_pgo: float
    glottic_angle: float
    vp_distance_pct: float
    vf_length: float
    sigma: np.ndarray
    history: PostureHistory = field(repr=False)
    state: np.ndarray = field(repr=False)


def glottic_angle_deg(x02, strain):
    """Glottic angle in degrees (P17), with the posture rest length L_p = 17.3 mm."""
    return np.degrees(2.0 * np.arctan(np.asarray(x02) / (L_P * (1.0 + np.asarray(strain)))))


def _run(act_rows: np.ndarray, n_steps: int, tissue: np.ndarray):
    state = np.zeros(L.STATE_SIZE)
    update_posture_outputs(state)
    if act_rows.shape[0] == 1:
        act_rows = np.repeat(act_rows, n_steps, axis=0)
    out = np.zeros((n_steps, L.N_POSTURE_OUT))
    bad = posture_advance(state, tissue, np.ascontiguousarray(act_rows), out)
    if bad >= 0:
        raise SimulationError(f"posture model diverged at t = {(bad + 1) / FS_POSTURE:.6f} s", time=(bad + 1) / FS_POSTURE)
    return state, out


@lru_cache(maxsize=8)
def _rest_x02(key: bytes) -> float:
    # a writable copy: a read-only array (np.frombuffer's) would compile read-only variants
    # of posture_advance and its callees, which the simulators' writable arrays do not use
    tissue = np.frombuffer(key).reshape(tissue_parameters().shape).copy()
    n = int(round(FS_POSTURE))
    state, _ = _run(np.zeros((1, 5)), n, tissue)
    return float(state[L.X02])


def rest_x02(params=None) -> float:
    """x02 (m) after 1.0 s at zero activation: the rest of the VP distance (P19)."""
    return _rest_x02(_tissue(params).tobytes())


def posture(activation, duration: float = 1.0, params=None, model: str = "tbcm"):
    """Simulate the posture model alone (tissues, CAJ, CTJ) at fs/5 = 8820 Hz.

    Parameters
    ----------
    activation : sequence of 5 floats, mapping, array (n, 5) or callable
        Activations in [0, 1] of LCA, IA, PCA, CT, TA (``larynx_env.MUSCLES`` order): 5
        numbers held constant; a mapping by muscle name (missing muscles are 0); an array
        of n = round(duration * 8820) rows, one per posture step; or a callable
        ``f(t) -> 5 numbers`` evaluated at each step's time t = k / 8820 s (k = 1..n).
    duration : float
        Simulated time, s (> 0). Steady state needs about 0.8-1 s.
    params : str or array, optional
        Tissue stress parameter set name (default ``"Alzamendi2020"``) or an array from
        :func:`larynx_env.physics.tissue.tissue_parameters`.
    model : {"tbcm", "atbcm"}
        ``"atbcm"`` runs the bilateral posture with the aTBCM's posterior wall (E3).
        ``activation`` may also be ``{"left": A, "right": B}`` (each side in any form
        above): both sides' posture models run independently (ASYMMETRY.md A1).

    Returns
    -------
    PostureResult, or BilateralPostureResult for a bilateral activation or model="atbcm"
        Final values and their time series in ``.history`` (per side for bilateral runs).

    Raises
    ------
    ValueError
        Bad activation (wrong length, NaN, outside [0, 1], unknown muscle) or duration.
    """
    if is_bilateral(activation) or check_model(model) != "tbcm":
        return bilateral_posture(activation, duration=duration, params=params, model=model)
    d = positive_duration(duration)
    n = max(1, int(round(d * FS_POSTURE)))
    tissue = _tissue(params)
    times = np.arange(1, n + 1) / FS_POSTURE
    rows = activation_schedule(activation, times)
    state, out = _run(rows, n, tissue)
    x02_rest = rest_x02(tissue)
    h_strain = out[:, L.PO_STRAIN]
    h_x02 = out[:, L.PO_X02]
    eps_a = adductory_strain(out[:, L.PO_THETA], out[:, L.PO_PSI])
    hist = PostureHistory(
        t=times, strain=h_strain, x02=h_x02, y02=out[:, L.PO_Y02], xi=out[:, L.PO_XI],
        psi=out[:, L.PO_PSI], theta=out[:, L.PO_THETA], a_pgo=out[:, L.PO_APGO],
        eps_t=out[:, L.PO_EPS_T], eps_r=out[:, L.PO_EPS_R], eps_a=eps_a,
        glottic_angle=glottic_angle_deg(h_x02, h_strain),
        vp_distance_pct=100.0 * h_x02 / x02_rest,
        vf_length=TABLE["L0_male"] * (1.0 + h_strain),
    )
    last = -1
    return PostureResult(
        strain=float(h_strain[last]), x02=float(h_x02[last]), y02=float(hist.y02[last]),
        xi=float(hist.xi[last]), psi=float(hist.psi[last]), theta=float(hist.theta[last]),
        eps_t=float(hist.eps_t[last]), eps_r=float(hist.eps_r[last]), eps_a=float(eps_a[last]),
        a_pgo=float(hist.a_pgo[last]), glottic_angle=float(hist.glottic_angle[last]),
        vp_distance_pct=float(hist.vp_distance_pct[last]), vf_length=float(hist.vf_length[last]),
        sigma=state[L.SIGMA:L.SIGMA + 7].copy(), history=hist, state=state,
    )


@dataclass
class BilateralPostureResult:
    """Posture of both sides at the end of a bilateral :func:`larynx_env.posture` run.

    Attributes
    ----------
    left, right : PostureResult
        Each side's posture model (fully independent, ASYMMETRY.md A1), each in its own
        lateral coordinate; ``a_pgo`` of each is that side's full (mirror-image) PGO area
        with the model's posterior wall.
    a_pgo : float
        The PGO area used by the flow: the mean of the two sides' (m²).
    glottic_angle : float
        max(0, angle_L / 2) + max(0, angle_R / 2), degrees (the aTBCM driver's output).
    model : str
    """

    left: object
    right: object
    a_pgo: float
    glottic_angle: float
    model: str = "tbcm"


def bilateral_posture(activation, duration: float = 1.0, params=None, model: str = "tbcm"):
    """Posture of both sides (see :func:`larynx_env.posture`); returns :class:`BilateralPostureResult`."""
    check_model(model)
    left, right = split_sides(activation)
    sides = []
    for act in (left, right):
        r = posture(act, duration=duration, params=params)
        if model == "atbcm":
            h = r.history
            a = pgo_atbcm(h.x02, h.y02, h.xi)
            r = replace(r, a_pgo=float(a[-1]), history=replace(h, a_pgo=a))
        sides.append(r)
    ang = max(0.0, sides[0].glottic_angle / 2) + max(0.0, sides[1].glottic_angle / 2)
    return BilateralPostureResult(left=sides[0], right=sides[1], a_pgo=0.5 * (sides[0].a_pgo + sides[1].a_pgo),
                                  glottic_angle=ang, model=model)
