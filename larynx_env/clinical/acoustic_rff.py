"""Acoustic RFF: the cycles of a /VCV/ found in the microphone signal (radiated pressure).

After the Stepp lab's automated RFF algorithm aRFF-AP (Vojtech et al. 2019, JASA
146:3184-3202; its MATLAB routine ``find_RFFcycles_aswipep.m``, J. Vojtech, Stepp Lab,
Boston University, read in a public copy), which grew from the semi-automated algorithm of
Lien & Stepp (2013, IEEE EMBC 461-464; Lien et al. 2017): the voiceless consonant is
located from the sound, the cycles are found in the waveform period by period between the
consonant and the vowel with the average period of the vowel as the step, a cycle is
accepted while its waveform stays periodic and similar to its neighbour, and RFF is
computed from 11 successive cycle marks on each side (``12 log2(f_i / f_ref)``). See
:func:`acoustic_rff` for what is done here and where it differs from aRFF-AP.
"""
from __future__ import annotations

import math

import numpy as np

from ..measures._common import _check_fs, _check_signal
from ._rff import RFF_CYCLES, rff_values
from .acoustic import _parselmouth

__all__ = ["acoustic_rff", "acoustic_cycle_marks", "ACOUSTIC_RFF_SETTINGS"]

#: settings of :func:`acoustic_rff` (documented there)
ACOUSTIC_RFF_SETTINGS = {
    "pitch_time_step": 0.005,     # s, Praat "To Pitch (ac)"
    "lowpass_hz": 2000.0,         # zero-phase low-pass of the tracked excitation
    "highpass_hz": 50.0,          # and high-pass
    "min_correlation": 0.6,       # normalised cross-correlation of successive cycles
    "min_level": 0.04,            # cycle RMS re the vowel's (-28 dB)
    "min_step_level": 0.45,       # cycle RMS re the cycle before it in the walk
    "max_step_st": 5.0,           # largest period change between successive cycles, st
    "anchor_cycles": 16,          # the walk starts this many vowel periods from the consonant
    "lag_window_hz": 60.0,        # Gaussian lag window of the LPC fit (bandwidth expansion)
    "steady_cycles": 4,           # cycles of the typical-cycle template (farthest from the consonant)
    "align_lowpass_hz": 5000.0,   # low-pass of the excitation the marks are aligned on
    "align_periods": 0.1,         # marks aligned to the typical cycle within this many periods
    "min_voiced_run": 12,         # periods; shorter voiced runs inside the consonant are unvoiced
    "fit_margin_periods": 2.0,    # the refitted predictor: voiced frames up to this far from the cycles found
}


#: the cycle window around a mark, in periods: (before it, length) for the walk, and per side of
#: the consonant for the alignment (offset: the closing excitation and what leads to it, not the
#: closed phase an abduction starting at the last closure changes; onset: the closing
#: excitation and what follows, not the time before the first pulse, which has no cycle before
#: it to ring into it)
WINDOW = (0.15, 0.5)
ALIGN_WINDOW = {"before": (0.3, 0.45), "after": (0.15, 0.5)}


def _voicing(x: np.ndarray, fs: float, fmin: float, fmax: float):
    """Praat's pitch track: frame times (s) and f0 (Hz, 0 = unvoiced)."""
    pm = _parselmouth("the acoustic RFF")
    snd = pm.Sound(x, sampling_frequency=fs)
    pitch = snd.to_pitch_ac(time_step=ACOUSTIC_RFF_SETTINGS["pitch_time_step"], pitch_floor=fmin,
                            pitch_ceiling=fmax)
    return np.asarray(pitch.xs()), np.asarray(pitch.selected_array["frequency"], dtype=float)


def _consonant(times: np.ndarray, f0: np.ndarray, min_run: int = 1):
    """The longest unvoiced run of frames with voiced frames on both sides: (first, last) index.

    Voiced runs of fewer than ``min_run`` frames between two unvoiced ones (aspiration noise
    or a stray pulse inside the consonant taken for voice) count as unvoiced."""
    v = f0 > 0
    n = v.size
    runs, i = [], 0                                   # (start, end, voiced)
    while i < n:
        j = i
        while j + 1 < n and v[j + 1] == v[i]:
            j += 1
        runs.append((i, j, bool(v[i])))
        i = j + 1
    for k in range(1, len(runs) - 1):
        a, b, voiced = runs[k]
        if voiced and b - a + 1 < min_run:
            v[a:b + 1] = False
    best, i = None, 0
    while i < n:
        if not v[i]:
            j = i
            while j + 1 < n and not v[j + 1]:
                j += 1
            if i > 0 and j < n - 1 and (best is None or j - i > best[1] - best[0]):
                best = (i, j)
            i = j + 1
        else:
            i += 1
    return best


def _lpc_residual(x: np.ndarray, fs: float, segments=None) -> np.ndarray:
    """``x`` inverse-filtered by its linear predictor: the vocal tract's resonances removed,
    leaving the excitation, whose main peak in each cycle is the glottal closure.

    Autocorrelation method, order 2 + fs/1 kHz (at most 48), on the pre-emphasised signal
    (0.97) summed over ``segments`` (sample ranges, default the whole signal: here the two
    vowels, so the consonant's noise does not shape the fit), with a Gaussian lag window of
    ``lag_window_hz`` (bandwidth expansion: the fit follows the spectral envelope rather than
    the harmonics of a high f0)."""
    from scipy.linalg import solve_toeplitz
    from scipy.signal import lfilter
    order = min(48, 2 + int(fs / 1000.0))
    xe = np.append(x[0], x[1:] - 0.97 * x[:-1])          # pre-emphasis for the fit only
    r = np.zeros(order + 1)
    for a, b in (segments or [(0, xe.size)]):
        seg = xe[max(0, a):min(xe.size, b)]
        if seg.size > order:
            f = np.fft.rfft(seg, 2 * seg.size)
            r += np.fft.irfft(np.abs(f) ** 2)[:order + 1]
    bw = ACOUSTIC_RFF_SETTINGS["lag_window_hz"]
    r = r * np.exp(-0.5 * (2.0 * np.pi * bw * np.arange(order + 1) / fs) ** 2)
    if not r[0] > 0:
        return x.copy()
    r[0] *= 1.0 + 1e-9
    a = solve_toeplitz(r[:order], r[1:order + 1])
    return lfilter(np.concatenate([[1.0], -a]), [1.0], x)


def _ncc_many(a: np.ndarray, y: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Normalised cross-correlation of ``a`` with each window ``y[s:s + len(a)]`` of ``starts``
    (0 where a window is constant)."""
    L = a.size
    a = a - a.mean()
    w = np.lib.stride_tricks.sliding_window_view(y, L)[starts]
    w = w - w.mean(axis=1, keepdims=True)
    d = np.sqrt(float(np.dot(a, a)) * np.einsum("ij,ij->i", w, w))
    num = w @ a
    return np.divide(num, d, out=np.zeros_like(num), where=d > 0)


def _walk(y: np.ndarray, m0: float, T0: float, direction: int, stop: float, ref_rms: float) -> list:
    """Cycle marks (samples) from ``m0`` towards ``stop``, one period at a time.

    Each cycle is the waveform from its mark over one period; the next mark is the lag
    (within ``max_step_st`` of the current period) at which the next cycle best matches the
    current one (normalised cross-correlation, sub-sample by a parabola through the peak).
    The walk ends when the match falls below ``min_correlation``, the cycle's RMS below
    ``min_level`` times ``ref_rms``, or the mark passes ``stop``."""
    S = ACOUSTIC_RFF_SETTINGS
    r = 2.0 ** (S["max_step_st"] / 12.0)
    marks = [m0]
    m, T = m0, T0
    while True:
        # the window: the closing excitation and what follows it up to mid-cycle (not the next
        # opening, which a pulse also has without a closure before it)
        L = int(round(WINDOW[1] * T))
        pre = int(round(WINDOW[0] * T))
        i = int(round(m)) - pre
        if i < 0 or i + L > y.size:
            break
        cur = y[i:i + L]
        lags = np.arange(int(math.floor(T / r)), int(math.ceil(T * r)) + 1)
        starts = i + direction * lags
        ok = (starts >= 0) & (starts + L <= y.size)
        if not np.any(ok):
            break
        lags, starts = lags[ok], starts[ok]
        c = _ncc_many(cur, y, starts)
        k = int(np.argmax(c))
        if c[k] < S["min_correlation"]:
            break
        d = 0.0
        if 0 < k < c.size - 1:
            den = c[k - 1] - 2.0 * c[k] + c[k + 1]
            if den < 0:
                d = 0.5 * (c[k - 1] - c[k + 1]) / den
        tau = lags[k] + d
        m_new = m + direction * tau
        s = int(round(m_new)) - pre
        seg = y[max(s, 0):max(s, 0) + L]
        if seg.size == 0:
            break
        rms = math.sqrt(float(np.mean(seg ** 2)))
        if rms < S["min_level"] * ref_rms or rms < S["min_step_level"] * math.sqrt(float(np.mean(cur ** 2))):
            break
        if (m_new - stop) * direction > 0:
            break
        marks.append(m_new)
        m, T = m_new, tau
    return marks


def _align(y: np.ndarray, marks: np.ndarray, T0: float, steady: int, window: tuple) -> np.ndarray:
    """Each mark moved to where its cycle best matches the vowel's typical cycle.

    The template is the mean of the windows (``window``: periods before the mark, length;
    :data:`ALIGN_WINDOW`) of the ``steady`` marks farthest from the consonant; each mark is
    shifted by the
    lag within ``align_periods`` of a period at which its window's normalised
    cross-correlation with the template is largest (sub-sample by a parabola through the
    peak). Twice: the second time with the template of the aligned steady marks. Unlike the
    excitation's minimum, which is ill-defined on a smooth (rounded) closing pulse and moves
    with any residual ringing, the best match uses the whole closing excitation, so every
    cycle is marked at the same phase."""
    pre, L = int(round(window[0] * T0)), int(round(window[1] * T0))
    h = max(1, int(round(ACOUSTIC_RFF_SETTINGS["align_periods"] * T0)))
    out = np.asarray(marks, dtype=float).copy()
    for _ in range(2):
        starts = [int(round(m)) - pre for m in out[:steady]]
        segs = [y[i:i + L] for i in starts if i >= 0 and i + L <= y.size]
        if not segs:
            return out
        tpl = np.mean(segs, axis=0)
        new = out.copy()
        for n, m in enumerate(out):
            i = int(round(m)) - pre
            lags = np.arange(-h, h + 1)
            ok = (i + lags >= 0) & (i + lags + L <= y.size)
            if np.count_nonzero(ok) < 3:
                continue
            lg = lags[ok]
            c = _ncc_many(tpl, y, i + lg)
            k = int(np.argmax(c))
            d = 0.0
            if 0 < k < c.size - 1:
                den = c[k - 1] - 2.0 * c[k] + c[k + 1]
                if den < 0:
                    d = 0.5 * (c[k - 1] - c[k + 1]) / den
            new[n] = int(round(m)) + lg[k] + d
        out = new
    return out


def acoustic_cycle_marks(x, fs: float, fmin: float = 75.0, fmax: float = 500.0) -> dict:
    """Cycle marks of the two vowels around the voiceless consonant of a /VCV/ sound.

    See :func:`acoustic_rff`. Returns ``before`` / ``after`` (marks, s, increasing; the
    cycles of the first vowel up to the consonant and of the second from it), the
    consonant's unvoiced interval of Praat's pitch track (``unvoiced``: start, end, s) and
    the vowels' median f0 next to it (``f0_before``, ``f0_after``, Hz), and the end of the
    first vowel and the start of the second as the inverse filter was fitted (``fit``: s)."""
    fs = _check_fs(fs)
    x = _check_signal(x, "x", min_len=int(0.1 * fs))
    fmin = _check_fs(fmin, "fmin")
    fmax = _check_fs(fmax, "fmax")
    if not fmin < fmax:
        raise ValueError(f"fmin must be smaller than fmax, got fmin={fmin}, fmax={fmax}")
    S = ACOUSTIC_RFF_SETTINGS
    x = x - float(np.mean(x))
    times, f0 = _voicing(x, fs, fmin, fmax)
    voiced = f0 > 0
    if np.any(voiced):
        # frames far from the typical f0 (octave errors, aspiration noise taken for voice) are unvoiced
        fm = float(np.median(f0[voiced]))
        f0 = np.where(voiced & (np.abs(np.log2(np.where(voiced, f0, fm) / fm)) <= 0.5), f0, 0.0)
    step = float(times[1] - times[0]) if times.size > 1 else S["pitch_time_step"]
    fm = float(np.median(f0[f0 > 0])) if np.any(f0 > 0) else fmin
    cons = _consonant(times, f0, int(math.ceil(S["min_voiced_run"] / fm / step)))
    if cons is None:
        raise ValueError("acoustic rff: no voiceless interval between two voiced stretches in Praat's pitch "
                         f"track ({int(np.sum(f0 > 0))} of {f0.size} frames voiced)")
    i0, i1 = cons
    t_off, t_on = float(times[i0 - 1]), float(times[i1 + 1])     # last / first voiced frame
    mid = 0.5 * (t_off + t_on) * fs
    out = {"unvoiced": (float(times[i0]), float(times[i1]))}
    sides = {}
    for side, direction in (("before", 1), ("after", -1)):
        vf = (f0 > 0) & ((times <= t_off) if direction == 1 else (times >= t_on))
        near = vf & (np.abs(times - (t_off if direction == 1 else t_on)) <= 0.15)
        out["f0_" + side] = float(np.median(f0[near]))
        # the voiced stretch on this side (contiguous voiced frames up to the consonant)
        j = i0 - 1 if direction == 1 else i1 + 1
        while 0 <= j - direction < f0.size and f0[j - direction] > 0:
            j -= direction
        sides[side] = dict(direction=direction, T0=fs / out["f0_" + side], far=float(times[j]) * fs,
                           edge=(t_off if direction == 1 else t_on) * fs)
    # pass 1: the inverse filter fitted on the voiced frames of the pitch track; pass 2: refitted
    # on those of them within fit_margin_periods of the cycles the walk found (the pitch track
    # can take the consonant's aspiration noise for voice, and noise in the fit moves the marks)
    end, start = int(t_off * fs), int(t_on * fs)
    y, ya = _excitation(x, fs, [(0, end), (start, x.size)])
    walks = {side: _side_walk(y, side, mid, **kw) for side, kw in sides.items()}
    margin = S["fit_margin_periods"]
    if walks["before"].size > RFF_CYCLES:
        end = min(end, int(math.ceil(walks["before"][-1] + margin * sides["before"]["T0"])))
    if walks["after"].size > RFF_CYCLES:
        start = max(start, int(math.floor(walks["after"][-1] - margin * sides["after"]["T0"])))
    if (end, start) != (int(t_off * fs), int(t_on * fs)):
        y, ya = _excitation(x, fs, [(0, end), (start, x.size)])
        walks = {side: _side_walk(y, side, mid, **kw) for side, kw in sides.items()}
    out["fit"] = (end / fs, start / fs)
    for side, kw in sides.items():
        marks = np.sort(_align(ya, walks[side], kw["T0"], S["steady_cycles"], ALIGN_WINDOW[side]))
        out[side] = marks / fs
    return out


def _excitation(x: np.ndarray, fs: float, segments) -> tuple:
    """The excitation of ``x`` (:func:`_lpc_residual` fitted on ``segments``) band-passed to
    ``highpass_hz``-``lowpass_hz`` (for the walk) and ``highpass_hz``-``align_lowpass_hz``
    (for the alignment): zero-phase Butterworth filters of order 4."""
    from scipy.signal import butter, sosfiltfilt
    S = ACOUSTIC_RFF_SETTINGS
    e = _lpc_residual(x, fs, segments)
    return tuple(sosfiltfilt(butter(4, [S["highpass_hz"], min(lp, 0.45 * fs)], btype="band", fs=fs, output="sos"), e)
                 for lp in (S["lowpass_hz"], S["align_lowpass_hz"]))


def _side_walk(y: np.ndarray, side: str, mid: float, direction: int, T0: float, far: float,
               edge: float) -> np.ndarray:
    """The walk (:func:`_walk`) of one vowel towards the consonant (``direction`` 1 before it,
    -1 after it), started ``anchor_cycles`` periods (``T0``, samples) from the pitch track's
    voicing boundary ``edge`` (samples), 2 or 3 times that when it finds too few cycles, at
    least half a period inside the voiced stretch that ends at ``far``; unsorted marks."""
    S = ACOUSTIC_RFF_SETTINGS
    for k in range(1, 4):
        # the walk starts k x anchor_cycles periods from the consonant (farther when it found
        # too few cycles: a voicing boundary placed late by the pitch track)
        a = edge - direction * k * S["anchor_cycles"] * T0
        a = max(a, far + 0.5 * T0) if direction == 1 else min(a, far - 1.5 * T0)
        lo = int(round(a)) if direction == 1 else int(round(a - T0))
        seg = y[max(lo, 0):max(lo, 0) + int(round(T0))]
        if seg.size < 2:
            raise ValueError(f"acoustic rff: the vowel {side} the consonant is too short")
        m0 = float(max(lo, 0) + int(np.argmin(seg)))       # the main (closing) excitation
        ref = float(np.sqrt(np.mean(y[int(min(m0, edge)):int(max(m0, edge))] ** 2))) if abs(edge - m0) > T0 \
            else float(np.sqrt(np.mean(seg ** 2)))
        walk = np.asarray(_walk(y, m0, T0, direction, mid, ref))      # from the vowel to the consonant
        if walk.size > RFF_CYCLES or (a - far) * direction <= 0.5 * T0 + 1:
            break
    return walk


def acoustic_rff(x, fs: float, fmin: float = 75.0, fmax: float = 500.0) -> dict:
    """Relative fundamental frequency of a /VCV/ from the sound (microphone or radiated pressure).

    Steps (settings :data:`ACOUSTIC_RFF_SETTINGS`):

    1. The voiceless consonant is the longest unvoiced stretch, between two voiced ones,
       of Praat's pitch track (``To Pitch (ac)``, time step 5 ms, pitch floor ``fmin`` and
       ceiling ``fmax``, Praat's default voicing and silence thresholds; via
       ``praat-parselmouth``); frames more than half an octave from the median f0 count as
       unvoiced, and so do voiced runs shorter than 12 median periods between two unvoiced
       ones (aspiration noise through a narrow F1 taken for voice). Each vowel's f0 is the
       median of its voiced frames within 150 ms of the consonant; T0 its period.
    2. The sound is inverse-filtered by its linear predictor (autocorrelation method,
       order 2 + fs/1 kHz, at most 48, on the pre-emphasised sound of the two vowels only,
       with a Gaussian lag window of 60 Hz) and band-passed to 50-2000 Hz for the walk and
       to 50-5000 Hz for the marks (zero-phase Butterworth filters of order 4): the vocal
       tract's resonances are removed, leaving the excitation, whose main (negative) peak
       in each cycle is the glottal closure. Fitting the vowels only keeps the consonant's
       noise out of the predictor; the lag window (bandwidth expansion) makes it follow
       the spectral envelope rather than the harmonics, which at a high f0 (F1 of /ɑ/
       between the 3rd and 4th harmonic at 210 Hz) left formant ringing in the excitation.
       Once the walk (step 3) has found the cycles (at least 11 marks on a side), the
       predictor is refitted on the voiced frames within two periods of them (up to two
       periods after the last offset mark, from two before the first onset mark; the
       fit keeps the vocal tract's free response to the last offset pulse) and the walk
       is redone: the pitch track can take the consonant's aspiration noise for voice (up to
       59 ms of 0 dB noise through the narrow F1 of /i/), and with that noise in the fit
       (a source of flat spectrum, unlike the voice's) the marks of the first onset
       cycles moved by up to 0.01 period against the others (up to 0.16 st on ON1 of
       /ihi/ at 160 Hz). With one period instead of two the fit loses part of that free
       response and /ɑhɑ/ at 210 Hz came out up to 0.024 st worse.
    3. In each vowel the walk starts 16 periods from the consonant (at least half a period
       inside the voiced stretch; 32 or 48 when it finds fewer than 11 cycles, as when the
       pitch track lets the vowel run into the consonant's noise), at the excitation's
       largest negative peak within one period, and goes towards the consonant one cycle
       at a time: a cycle's window runs from 0.15 period before its mark to 0.35 period
       after it (the closing excitation, not the next opening); the next mark is the lag,
       within ±5 st of the current period, at which the next window best matches the
       current one (normalised cross-correlation, refined to a fraction of a sample by a
       parabola through the peak). The walk stops when the best match falls below 0.6,
       when the next window's RMS falls below 0.45 of the current one's or below 0.04 of
       the vowel's (-28 dB), or at the middle of the consonant. Each mark is then aligned
       (:func:`_align`) to the typical cycle of the vowel, the mean of the 4 cycles
       farthest from the consonant: shifted, within ±0.1 period, to the best normalised
       cross-correlation of the 5 kHz excitation from 0.3 period before the mark to 0.15
       after it before the consonant, from 0.15 before to 0.35 after it after the consonant
       (twice, the second time with the aligned template). The excitation's
       minimum, used before, is ill-defined on a rounded closing pulse and moved by
       0.01-0.05 period near the consonant (up to 0.28 st on /ɑhɑ/ at 210 Hz and 0.2 st
       with aspiration noise).
    4. The last 11 marks before the consonant and the first 11 after it give the 10 offset and
       10 onset cycles; RFF as for the glottal area (:func:`larynx_env.clinical.rff`).

    Differences from aRFF-AP (Vojtech et al. 2019; code ``find_RFFcycles_aswipep.m``): there,
    f0 comes from Auditory-SWIPE′ and the consonant from the balance of vowel-like and
    fricative-like band energies (checked by a technician); the cycles are waveform peaks and
    troughs searched one average period at a time starting three periods inside the
    fricative and walking into the vowel; the voicing boundary is placed where three cycle
    features (peak-to-peak amplitude of an f0-filtered waveform, zero crossings, Procrustes
    shape similarity of successive cycles) change, with thresholds and shifts trained on
    speakers' recordings per pitch-strength category; RFF comes from the peak or the trough
    marks, whichever lies nearer the consonant, and samples failing checks are rejected.
    Here: Praat's f0 and voicing, the LPC residual (its predictor refitted on the vowels
    next to the cycles found) instead of the waveform, cross-correlation
    of successive cycles for the walk (the period between two cycles is measured by their
    best alignment) and alignment to the vowel's typical cycle for the marks (one mark per
    cycle at the same phase, instead of peak or trough picking), fixed thresholds not trained on speech (the model has no technician-labelled
    recordings), the walk from the vowel towards the consonant, and no rejection rules
    beyond too few cycles.

    Parameters
    ----------
    x : array_like, shape (L,)
        Sound pressure (Pa or any unit): the radiated pressure ``po`` of a simulation or a
        recording, holding one vowel - voiceless consonant - vowel.
    fs : float
        Sampling rate, Hz.
    fmin, fmax : float
        Pitch floor and ceiling, Hz (default 75-500).

    Returns
    -------
    dict
        As :func:`larynx_env.clinical.rff`: ``offset``, ``onset`` (10 st each), ``offset_f0``,
        ``onset_f0`` (Hz), ``voiceless_start``, ``voiceless_end`` (the marks bounding the
        consonant, s); plus ``unvoiced`` (Praat's unvoiced interval, s).

    Raises
    ------
    ValueError
        On invalid input, no voiceless interval in the pitch track, or fewer than 11 cycle
        marks on a side (the message gives the count).
    ImportError
        If ``praat-parselmouth`` is not installed (the ``clinical`` extra).
    """
    m = acoustic_cycle_marks(x, fs, fmin, fmax)
    for side in ("before", "after"):
        if m[side].size < RFF_CYCLES + 1:
            raise ValueError(f"acoustic rff: only {m[side].size - 1} voicing cycle(s) found {side} the voiceless "
                             f"interval ({m['unvoiced'][0]:.4f}-{m['unvoiced'][1]:.4f} s); need {RFF_CYCLES}")
    r = rff_values(m["before"], m["after"])
    r["unvoiced"] = m["unvoiced"]
    return r
