"""Clinical voice measures: Praat's acoustic measures, relative fundamental frequency and vocal doses.

* :func:`acoustic` -- CPPS, HNR, jitter and shimmer of a sustained vowel by Praat
  (``praat-parselmouth``, the ``clinical`` extra), with fixed, documented settings.
* :func:`rff` -- relative fundamental frequency (offset and onset cycles, semitones)
  around the voiceless consonant of a /VCV/, from the glottal closures of the area or
  (``signal="acoustic"``) from the sound, after the Stepp lab's aRFF-AP.
* :func:`doses` -- time, cycle and distance doses (Titze & Hunter).
* :func:`measures` -- all of them for a simulation (``larynx_env.simulate`` result).
* :func:`glottal_closures` -- the closure instants the cycle measures are built on.
* :func:`rff_scalars` -- onset cycle 1 and offset cycle 10 of an episode's RFF entries
  (VoicingGesture's ``info["rff"]``), for tables.
"""
from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ..simulate import simulate
from .acoustic import ACOUSTIC_KEYS, PRAAT_SETTINGS, acoustic
from .cycles import CLOSURE_LEVEL, RFF_CYCLES, doses, glottal_closures, glottal_cycles, rff

__all__ = ["acoustic", "rff", "rff_scalars", "RFF_SCALARS", "doses", "measures", "sustained_vowel", "scalars",
           "CLINICAL_SCALARS", "glottal_closures", "glottal_cycles", "ACOUSTIC_KEYS", "PRAAT_SETTINGS",
           "CLOSURE_LEVEL", "RFF_CYCLES", "CLINICAL_KEYS"]

#: keys of :func:`measures` (``rff_offset``/``rff_onset`` are lists of 10 values or None)
CLINICAL_KEYS = ACOUSTIC_KEYS + ("time_dose", "cycle_dose", "distance_dose", "voiced_fraction",
                                 "rff_offset", "rff_onset", "rff_error")

#: the scalar keys of :func:`measures` (what tables report)
CLINICAL_SCALARS = ACOUSTIC_KEYS + ("time_dose", "cycle_dose", "distance_dose", "voiced_fraction")


#: keys of :func:`rff_scalars`
RFF_SCALARS = ("rff_on1_area", "rff_off10_area", "rff_on1_acoustic", "rff_off10_acoustic")


def rff_scalars(entries) -> dict:
    """Mean onset cycle 1 and offset cycle 10 (st) over RFF entries, per measure.

    ``entries``: a list of {``area``, ``acoustic``: {``offset``, ``onset``, ``error``}} (the
    ``info["rff"]`` of a VoicingGesture episode with the task option ``rff_info``). Returns
    :data:`RFF_SCALARS`, NaN where no entry was measurable."""
    out = {}
    for meas in ("area", "acoustic"):
        ok = [e[meas] for e in (entries or []) if e.get(meas) and e[meas].get("error") is None]
        out[f"rff_on1_{meas}"] = float(np.mean([q["onset"][0] for q in ok])) if ok else math.nan
        out[f"rff_off10_{meas}"] = float(np.mean([q["offset"][-1] for q in ok])) if ok else math.nan
    return out


def scalars(d) -> dict:
    """The :data:`CLINICAL_SCALARS` of a :func:`measures` dict (NaN where missing)."""
    d = d or {}
    return {k: float(d.get(k, math.nan)) for k in CLINICAL_SCALARS}


def sustained_vowel(activation, ps: float = 800.0, vowel: str = "a", duration: float = 1.5,
                    segment: float = 1.0, seed=0, variability="typical") -> dict:
    """Clinical measures of a sustained vowel: :func:`larynx_env.simulate` (noise on, the given
    ``variability`` and ``seed``) and :func:`measures` (no RFF) over the last ``segment`` s.

    Returns the :data:`CLINICAL_SCALARS` (the doses over the whole run).
    """
    if not 0.0 < segment <= duration - 0.1:
        raise ValueError(f"segment must be in (0, duration - 0.1] s (onset transient), got {segment!r}")
    r = simulate(activation, ps=ps, vowel=vowel, duration=duration, seed=seed, variability=variability)
    return scalars(measures(r, start=duration - segment, rff_measures=False))


def _get(result, name):
    return result.get(name) if isinstance(result, Mapping) else getattr(result, name, None)


def measures(result, start: float | None = None, end: float | None = None, acoustic_measures: bool = True,
             rff_measures: bool = True) -> dict:
    """Clinical measures of a simulation.

    Parameters
    ----------
    result : SimulationResult or mapping
        Per-sample ``po`` (Pa), ``ag`` (m²), ``xu``, ``xl`` (m), ``fs`` (Hz, default 44100).
    start, end : float, optional
        Segment (s from the first sample) of the acoustic measures; default the last
        1 s of ``po`` (the whole signal if shorter), as Praat measures a stable vowel.
    acoustic_measures, rff_measures : bool
        Compute the Praat measures (slow: ``Get CPPS`` with "Robust slow" takes ~15 s
        per second of signal at 44.1 kHz) and the RFF.

    Returns
    -------
    dict
        :data:`CLINICAL_KEYS`: the :func:`acoustic` measures (NaN when not computed),
        the :func:`doses` over the whole signal, ``rff_offset`` / ``rff_onset`` (lists of
        10 st, None when the signal holds no /VCV/ with 10 cycles on each side) and
        ``rff_error`` (the reason, or None).
    """
    fs_v = _get(result, "fs")
    fs = 44100.0 if fs_v is None else float(fs_v)
    out = {k: math.nan for k in ACOUSTIC_KEYS}
    if acoustic_measures:
        po = np.asarray(_get(result, "po"), dtype=float)
        n = po.size
        for name, v in (("start", start), ("end", end)):
            if v is not None and (isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.number))
                                  or not math.isfinite(v)):
                raise ValueError(f"{name}: expected None or a finite time in s within the signal "
                                 f"(0-{n / fs:.6g} s), got {v!r}")
        i1 = n if end is None else int(round(float(end) * fs))
        i0 = max(0, i1 - int(round(fs))) if start is None else int(round(float(start) * fs))
        if not 0 <= i0 < i1 <= n:
            raise ValueError(f"start/end must select a segment within the signal (0-{n / fs:.6g} s), "
                             f"got start={start}, end={end}")
        out.update(acoustic(po[i0:i1], fs))
    out.update(doses(result))
    out["rff_offset"] = out["rff_onset"] = out["rff_error"] = None
    if rff_measures:
        try:
            r = rff(_get(result, "ag"), fs)
            out["rff_offset"] = [float(v) for v in r["offset"]]
            out["rff_onset"] = [float(v) for v in r["onset"]]
        except ValueError as exc:
            out["rff_error"] = str(exc)
    return out
