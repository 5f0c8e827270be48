"""The per-sample simulation loop (docs/model.md §9), compiled with numba.

:func:`advance` advances the whole flat state by ``n`` samples at fs = 44.1 kHz,
with the posture step (and the rules) at every 5th sample (S2). :func:`init_state`
builds the initial state (S0).

What changes only at posture steps (damping roots, reciprocals of the masses, thicknesses
and widths: :func:`larynx_env.physics.tbcm.state_coefs`; the viscous flow term; the tissue
quotients) is computed once per posture step or per call, the geometry of the cover
masses once per sample, and the tracts are stepped in their struct-of-arrays form
(:func:`larynx_env.physics.tract.tracts_soa`). The loop calls no function: its callees
are inlined, and the TBCM's mass states, body-cover parameters and coefficients stay in
registers (tuples) between posture steps. The batched kernel
(:func:`larynx_env.vector.kernel.advance_block`) evaluates the same expressions, so the
two agree bit for bit.
"""
from __future__ import annotations

from numba import njit

from .. import layout as L
from ..constants import X_B0
from .checks import posture_check, sample_check, state_finite
from .flow import aspiration_noise, glottal_flow_pre, inverse_reduced_area, viscous_term
from .posture_model import posture_step_pre, tissue_rates, update_posture_outputs
from .record import record_sample
from .rules import apply_rules
from .tbcm import geometry_pre, membranous_area, state_body, state_coefs, state_masses, store_masses, tbcm_lane
from .tract import glottal_waves, tract_constants, tract_sample, tracts_soa, tracts_soa_store


@njit(cache=True, error_model="numpy")
def init_state(state, vf, a_ta):
    """Initial state (S0): cadaveric posture, zero stresses, TBCM at rest, silent tracts.

    Parameters
    ----------
    state : float64[STATE_SIZE], overwritten.
    vf : float64[VF_SIZE], rest dimensions (R0).
    a_ta : float, initial TA activation (R3, R4).
    """
    state[:] = 0.0
    update_posture_outputs(state)
    apply_rules(state, vf, a_ta)
    state[L.XU] = 0.5 * state[L.X02]                                             # (R12)
    state[L.XL] = 0.5 * state[L.X01]
    state[L.XB] = X_B0
    state[L.AM_LAST] = membranous_area(state)


@njit(cache=True, error_model="numpy")
def advance(state, tissue, vf, sub, sup, act, pl, noise_w, use_noise, out):
    """Advance the simulator by ``pl.shape[0]`` samples (S2).

    Parameters
    ----------
    state : float64[STATE_SIZE], updated in place.
    tissue : float64[7, N_TISSUE_PARAMS], tissue parameters.
    vf : float64[VF_SIZE], VF rest dimensions.
    sub, sup : float64[TRACT_SIZE], sub- and supraglottal tract parameters.
    act : float64[n, 5] or float64[1, 5]
        Activations per sample (only rows at posture samples matter); a single row
        is held for the whole call.
    pl : float64[n], lung pressure per sample (Pa), onset ramp included.
    noise_w : float64[n], standard normal draws for the aspiration noise.
    use_noise : bool.
    out : float64[n, N_OUT], or fewer rows to skip recording
        Per-sample outputs (columns ``layout.OUT_*``), any strides (the simulator passes
        :func:`larynx_env.physics.record.output_buffer`: one compiled specialisation).

    Returns
    -------
    int
        -1 on success, else the index (within this call) of the first sample whose
        state or outputs were not finite or ran away (:func:`sample_check`,
        :func:`posture_check`; the state then holds that sample's values), or the last
        sample's index if the state is not all finite at the end of the call.
    """
    n = pl.shape[0]
    record = out.shape[0] >= n
    hold = act.shape[0] == 1
    ns = int(sub[L.TR_N])
    nu = int(sup[L.TR_N])
    f_sub = state[L.F_SUB:L.F_SUB + L.NMAX]
    b_sub = state[L.B_SUB:L.B_SUB + L.NMAX]
    f_sup = state[L.F_SUP:L.F_SUP + L.NMAX]
    b_sup = state[L.B_SUP:L.B_SUP + L.NMAX]
    w = tracts_soa(f_sub, b_sub, sub, f_sup, b_sup, sup)
    tc = tract_constants(sub, sup, False)
    be_s, be_u, p_sub, p_sup = glottal_waves(w, tc)
    phi1, phi2, po = state[L.PHI1], state[L.PHI2], state[L.PO]
    ae = sup[L.TR_A1]
    inv_ae = 1.0 / ae
    inv_a_star = inverse_reduced_area(ae, sub[L.TR_A1])
    # the TBCM's mass states, body-cover parameters and coefficients live in registers
    # (tuples) between posture steps: tbcm_advance's arithmetic (tbcm_lane), no array traffic
    mass = state_masses(state)
    body = state_body(state)
    c = state_coefs(state, ae)
    gm = viscous_term(state[L.TG])
    # cover_geometry's arithmetic on the tuples (cover_geometry(state, c) here and at the
    # posture steps, the mass states stored first, made simulate() ~6 % slower with recording)
    g = geometry_pre(mass[0], mass[2], body[0], body[1], body[2], c[11], c[12])
    rates = tissue_rates(tissue)
    k0 = int(state[L.N_SAMPLE])
    u = state[L.U_LAST]
    p_col = state[L.P_COL]
    am = state[L.AM_LAST]
    bad = -1
    for s in range(n):
        k = k0 + s + 1                                                             # 1-based sample index
        if k % 5 == 0:                                                             # (S2.2)
            a = act[0] if hold else act[s]
            posture_step_pre(state, tissue, rates, a)
            apply_rules(state, vf, a[4])
            body = state_body(state)
            c = state_coefs(state, ae)
            gm = viscous_term(state[L.TG])
            g = geometry_pre(mass[0], mass[2], body[0], body[1], body[2], c[11], c[12])
            store_masses(state, mass)                                              # posture_check reads x_l, x_b
            if not posture_check(state):
                bad = s
        ps_plus = be_s                                                             # (S2.3, W7)
        pe_minus = be_u
        xu, vu, xl, vl, xb, vb, p_col, g = tbcm_lane(mass, body, c, g, p_sub, p_sup, False)   # (S2.4)
        mass = (xu, vu, xl, vl, xb, vb)
        am = max(0.0, min(g[4], g[5]))                                             # (S2.5, T4)
        ag = am + state[L.A_PGO]
        ug = glottal_flow_pre(ag, ps_plus, pe_minus, inv_ae, inv_a_star, gm)       # (S2.6)
        u = ug
        if use_noise:                                                              # (S2.7)
            u += aspiration_noise(state, ug, noise_w[s])
        be_s, be_u, p_sub, p_sup, phi1, phi2, po, u_lips = tract_sample(
            w, tc, u, pl[s], be_s, be_u, phi1, phi2, po, False)                   # (S2.8, W7)
        if record:
            record_sample(out, s, ag, am, state[L.A_PGO], u, ug, po, p_sub, p_sup, xu, xl, xb,
                          state[L.STRAIN], state[L.X02], p_col, u_lips, pl[s])
        if bad >= 0 or not sample_check(xu, u, p_col, ag, po, p_sub, p_sup, u_lips):
            bad = s
            break
    store_masses(state, mass)
    state[L.N_SAMPLE] = k0 + (n if bad < 0 else bad + 1)
    state[L.U_LAST] = u
    state[L.P_COL] = p_col
    state[L.AM_LAST] = am
    state[L.PHI1], state[L.PHI2], state[L.PO] = phi1, phi2, po
    tracts_soa_store(w, f_sub, b_sub, ns, f_sup, b_sup, nu)
    if bad < 0 and n > 0 and not state_finite(state):
        bad = n - 1
    return bad
