"""Voice measures of the muscle-controlled body-cover model (docs/model.md §10).

This subpackage implements the analysis functions of docs/model.md §10 ("Measures", labels
M0-M13) as realised in the reference implementation, including its index quirks
(docs/model.md §12, D24 and D25), plus a few documented additions:

* :func:`f0_autocov` -- (M1) f0 by normalised-autocovariance peak picking, with the
  reference's two-sample lag offset and the 80 dB spectral sanity check. This is the
  primary f0 and defines *periodicity*.
* :func:`f0_pitch_autocorr` -- (M2) the Espinoza-Mehta autocorrelation estimator used
  inside the flow measures.
* :func:`f0_refined` -- not in the reference: an unbiased f0 estimator with
  sub-sample resolution for short (e.g. 40 ms) observation windows.
* :func:`flow_measures` -- (M3)-(M9): f0 of the flow, OQ, ClQ, SQ, AC flow, MFDR,
  H1-H2, HRF and NAQ, cycle by cycle.
* :func:`dc_flow` -- (M10) the minimum-flow definition of DC flow.
* :func:`spl` -- (M11) SPL "at the lips" of the radiated pressure.
* :func:`spl_far` -- not in the reference (D20): free-field level at a distance of
  a monopole driven by the lip volume velocity.
* :func:`lh_ratio` -- (M12) low/high (4 kHz) spectral energy ratio (D21).
* :func:`voice_measures` -- the user-facing aggregate over an analysis segment (M0), also
  ``larynx_env.voice_measures``.
* :func:`asymmetry_measures` -- left-right phase difference and the aTBCM authors' AsP/AsA
  indices of bilateral runs (:mod:`.asymmetry`, ASYMMETRY.md §10).

Units: everything is SI at the interface (s, Hz, m^2, m^3/s, Pa) except where the
spec reports in other units: flow measures work internally on flow in mL/s
(``1e6`` x m^3/s), so AC and DC flow are returned in mL/s and MFDR in L/s^2
(mL/s^2 / 1000). Levels are in dB (re 20 uPa for SPL).

Index conventions: comments that mention 1-based indices refer to the reference
(MATLAB) formulation in docs/model.md; the code uses 0-based numpy indices and converts
explicitly where the absolute index value matters (line intercepts and rounding).

Modules: :mod:`.f0` (M1, M2, refined f0), :mod:`.flow` (M3-M10), :mod:`.spectra`
(H1-H2/HRF, L/H ratio), :mod:`.spl` (SPL, far-field SPL), :mod:`.aggregate`
(:func:`voice_measures`), :mod:`._common` (validation, windows, constants). Every public name is
importable from ``larynx_env.measures``, which is this subpackage, and nothing else.

Deprecated: the function was called ``measures`` and was the attribute ``larynx_env.measures``,
shadowing this subpackage. The old calls ``larynx_env.measures(result)`` and ``from
larynx_env.measures import measures`` still work and return the same dict, with a
``FutureWarning`` naming :func:`voice_measures`; they will be removed in a later release.
"""
from __future__ import annotations

import sys
import types
import warnings

from ._common import FS_DEFAULT, LH_SPLIT_HZ, P_REF, RHO_AIR, SEGMENT_S, WINDOW_S
from .aggregate import MEASURE_KEYS, voice_measures
from .asymmetry import ASYMMETRY_KEYS, asymmetry_indices, asymmetry_measures, phase_difference
from .f0 import (f0_autocov, f0_centred_row, f0_from_autocorrelation, f0_lag_range, f0_pitch_autocorr, f0_refined,
                 f0_refined_row, f0_searchable, fft_length)
from .flow import FLOW_KEYS, dc_flow, flow_measures
from .spectra import harmonic_levels, lh_ratio
from .spl import spl, spl_far

__all__ = [
    "f0_autocov",
    "f0_pitch_autocorr",
    "f0_refined",
    "flow_measures",
    "dc_flow",
    "spl",
    "spl_far",
    "lh_ratio",
    "voice_measures",
    "FLOW_KEYS",
    "MEASURE_KEYS",
    "harmonic_levels",
    "fft_length",
    "f0_lag_range",
    "f0_refined_row",
    "f0_centred_row",
    "f0_from_autocorrelation",
    "f0_searchable",
    "ASYMMETRY_KEYS",
    "asymmetry_indices",
    "asymmetry_measures",
    "phase_difference",
    "FS_DEFAULT",
    "LH_SPLIT_HZ",
    "P_REF",
    "RHO_AIR",
    "SEGMENT_S",
    "WINDOW_S",
]

_RENAMED = ("larynx_env.measures is the subpackage of the voice measures, the function is "
            "larynx_env.voice_measures (also larynx_env.measures.voice_measures); the old name will be removed")


def __getattr__(name: str):
    """``larynx_env.measures.measures``: the former name of :func:`voice_measures` (deprecated)."""
    if name == "measures":
        warnings.warn(f"larynx_env.measures.measures is deprecated: {_RENAMED}", FutureWarning, stacklevel=2)
        return voice_measures
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class _MeasuresModule(types.ModuleType):
    """This subpackage, callable as the function it used to shadow (deprecated)."""

    def __call__(self, result, start=None, end=None) -> dict:
        warnings.warn(f"calling larynx_env.measures(result) is deprecated: {_RENAMED}", FutureWarning, stacklevel=2)
        return voice_measures(result, start=start, end=end)


sys.modules[__name__].__class__ = _MeasuresModule
