"""Observation features computed from the last analysis window of simulator output.

Every feature has a name, a unit and finite bounds (the observation space); values are
clipped to their bounds and NaN is replaced by the documented "absent" value (0), so
observations are always finite.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import numba
from numba import njit, prange

from .. import layout as L
from ..constants import FS, RHO
from ..measures import f0_from_autocorrelation, f0_lag_range, f0_searchable

P_REF = 2.0e-5          # Pa
VOICING_THRESHOLD = 0.5
#: A_g peak-to-peak (mm²) below which the window does not count as oscillating: the
#: voicing strength is multiplied by a gate rising linearly from 0 at ``AG_PP_GATE[0]``
#: to 1 at ``AG_PP_GATE[1]``. With aspiration noise on, a non-oscillating glottis jitters
#: at the folds' resonance with A_g peak-to-peak up to ~0.8 mm² and a normalised
#: autocorrelation of 0.5-0.9 (it would pass for voice); self-sustained oscillation has
#: peak-to-peak >= ~1.8 mm² even at 300 Pa (see docs/environments.md).
AG_PP_GATE = (0.6, 1.2)


@dataclass(frozen=True)
class Feature:
    name: str
    unit: str
    low: float
    high: float
    description: str


#: phonation features, in observation order
PHONATION_FEATURES = (
    Feature("ag_max", "mm^2", 0.0, 120.0, "maximum glottal area A_g over the window"),
    Feature("ag_min", "mm^2", 0.0, 120.0, "minimum glottal area over the window"),
    Feature("ag_mean", "mm^2", 0.0, 120.0, "mean glottal area over the window"),
    Feature("a_pgo", "mm^2", 0.0, 60.0, "posterior glottal opening area (end of window)"),
    Feature("dc_flow", "mL/s", -1000.0, 10000.0, "minimum glottal flow over the window"),
    Feature("ac_flow", "mL/s", 0.0, 10000.0, "peak-to-peak glottal flow over the window"),
    Feature("mfdr", "L/s^2", 0.0, 200000.0, "maximum flow declination rate, max(-dU/dt)"),
    Feature("f0", "Hz", 0.0, 1000.0, "fundamental frequency of A_g (0 when unvoiced); normalised "
            "autocorrelation peak refined by parabolic interpolation"),
    Feature("voicing", "-", 0.0, 1.0, "voicing strength: normalised autocorrelation of A_g at the f0 peak, "
            "gated to 0 when A_g peak-to-peak < 0.6 mm^2 (full above 1.2 mm^2); voiced when >= 0.5"),
    Feature("spl", "dB", 0.0, 150.0, "far-field SPL (free-field monopole from the lip flow) at the "
            "configured distance (default 0.3 m)"),
    Feature("h1h2", "dB", -40.0, 60.0, "H1-H2 of the glottal flow spectrum (0 when unvoiced)"),
    Feature("lh_ratio", "dB", -40.0, 80.0, "energy of P_o below 4 kHz over energy above 4 kHz"),
    Feature("strain", "%", -60.0, 40.0, "vocal-fold strain"),
    Feature("vp_distance", "%", -20.0, 200.0, "vocal-process distance relative to the zero-activation rest"),
    Feature("contact_pressure", "kPa", 0.0, 100.0, "peak mean contact pressure of the cover masses"),
)

#: posture-only features (Posture-v0)
POSTURE_FEATURES = (
    Feature("strain", "%", -60.0, 40.0, "vocal-fold strain"),
    Feature("vp_distance", "%", -20.0, 200.0, "vocal-process distance relative to the zero-activation rest"),
    Feature("a_pgo", "mm^2", 0.0, 60.0, "posterior glottal opening area"),
    Feature("x02", "mm", -2.0, 10.0, "vocal-process half-width"),
    Feature("y02", "mm", -10.0, 25.0, "vocal-process y coordinate (anterior positive)"),
)

ACTIVATION_FEATURES = tuple(
    Feature(f"a_{m}", "-", 0.0, 1.0, f"current {m} activation") for m in ("LCA", "IA", "PCA", "CT", "TA"))
LUNG_FEATURE = Feature("lung_pressure", "kPa", 0.0, 10.0, "current lung pressure P_L")
#: activation features of bilateral envs (``bilateral=True``): the commanded activations per side
BILATERAL_ACTIVATION_FEATURES = tuple(
    Feature(f"a_{side}_{m}", "-", 0.0, 1.0, f"commanded {side} {m} activation")
    for side in ("left", "right") for m in ("LCA", "IA", "PCA", "CT", "TA"))


#: phonation feature names, in observation order (the columns of :func:`phonation_feature_array`)
PHONATION_NAMES = tuple(f.name for f in PHONATION_FEATURES)
#: the output columns the phonation features read (a batched env slides only these)
WINDOW_COLUMNS = (L.OUT_AG, L.OUT_U, L.OUT_PO, L.OUT_ULIPS, L.OUT_PCOL, L.OUT_APGO, L.OUT_STRAIN, L.OUT_X02)


@lru_cache(maxsize=8)
def _analysis(n: int, fs: float):
    """Constants of the analysis of an ``n``-sample window: Hann window, FFT length, f0 lags."""
    w = np.hanning(n)
    w.flags.writeable = False
    # spectra: the power of two >= n (zero-padding to 2n changes H1-H2 by < 0.06 dB and
    # L/H by < 0.02 dB on phonating windows, at twice the cost)
    nfft = 1 << (n - 1).bit_length()
    lag_lo, lag_hi, nfft_ac = f0_lag_range(n, fs, 50.0, 1000.0)
    return w, nfft, lag_lo, lag_hi, nfft_ac


@njit(cache=True, nogil=True, error_model="numpy")
def _peak(spec, fc, bw, df):
    """Largest magnitude of the spectrum ``spec`` within fc ± bw, refined by parabolic
    interpolation in log magnitude (magnitudes are taken of the bins read only)."""
    lo = int(max(1.0, math.floor((fc - bw) / df)))
    hi = int(min(spec.shape[0] - 2.0, math.ceil((fc + bw) / df)))
    if hi < lo:
        return 0.0
    k = lo
    mk = abs(spec[lo])
    for j in range(lo + 1, hi + 1):
        mj = abs(spec[j])
        if mj > mk:
            k, mk = j, mj
    a, b, c = abs(spec[k - 1]), mk, abs(spec[k + 1])
    if a > 0.0 and b > 0.0 and c > 0.0:
        la, lb, lc = math.log(a), math.log(b), math.log(c)
        d = la - 2.0 * lb + lc
        if d < 0.0:
            # vertex of the parabola through the three log magnitudes, kept within half a
            # bin (it lies there whenever b is a local maximum; at a band edge it may not)
            p = min(0.5, max(-0.5, 0.5 * (la - lc) / d))
            return math.exp(lb + 0.5 * p * (lc - la) + 0.5 * p * p * d)
    return b


#: windows analysed together: their FFTs run as the rows of 2-D transforms, which numba's
#: FFT (rocket-fft's ducc0) computes in vector registers several rows at a time; a row's
#: result is the same whatever rows are beside it (tests/test_features.py checks it)
FFT_GROUP = 8
# the statistics of a window's time-domain pass (the columns of group_features' ``st``)
_AG_MAX, _AG_MIN, _AG_SUM, _SCALE, _UG_MAX, _UG_MIN, _DROP, _P2, _PCOL, _N_ST = range(10)


@njit(cache=True, nogil=True, error_model="numpy")
def window_features(sig, x02_rest, distance, fs, w, nfft, lag_lo, lag_hi, nfft_ac, out):
    """The phonation features of one window, in :data:`PHONATION_NAMES` order, into ``out``.

    ``sig`` is float64[N_OUT, W]: one analysis window, a row per output signal
    (``layout.OUT_*``). Values are in the units of :data:`PHONATION_FEATURES`, unclipped.
    """
    zero = np.int64(0)          # np.int64: no literal-valued specialisation of group_features
    group_features(sig[np.newaxis], zero, zero + 1, zero, sig.shape[1], x02_rest, distance, fs, w, nfft, lag_lo,
                   lag_hi, nfft_ac, out[np.newaxis])


@njit(cache=True, nogil=True, error_model="numpy")
def group_features(bufs, b0, b1, start, n, x02_rest, distance, fs, w, nfft, lag_lo, lag_hi, nfft_ac, out):
    """:func:`window_features` of the windows ``bufs[b, :, start:start + n]``, ``b0 <= b < b1``,
    into ``out[b]``: each window's time-domain pass, then the group's FFTs as 2-D
    transforms (the windows whose f0 is searched, then the pressure spectra of all and
    the flow spectra of the voiced), then each window's features from its rows."""
    G = b1 - b0
    st = np.empty((G, _N_ST))
    xc = np.empty((G, n))
    cs = np.empty((G, n + 1))
    y = np.empty((2 * G, n))                    # rows 0..G-1: windowed P_o; G..: windowed U_g
    for g in range(G):
        _time_pass(bufs[b0 + g], start, n, w, st[g], xc[g], cs[g], y[g], y[G + g])
    # f0 (normalised autocorrelation, docs/environments.md): the searched windows' rows moved to the front
    row = np.full(G, -1, dtype=np.int64)
    m = 0
    for g in range(G):
        if f0_searchable(cs[g], st[g, _SCALE], lag_lo, lag_hi):
            if m != g:
                _copy(xc[g], xc[m])
            row[g] = m
            m += 1
    f0 = np.zeros(G)
    voicing = np.zeros(G)
    if m:
        spec = np.fft.rfft(xc[:m], nfft_ac)
        pw = np.empty((m, spec.shape[1]))
        for j in range(m):
            for k in range(spec.shape[1]):
                pw[j, k] = spec[j, k].real * spec[j, k].real + spec[j, k].imag * spec[j, k].imag
        ac = np.fft.irfft(pw, nfft_ac)          # linear autocorrelation at lags < nfft_ac - n
        for g in range(G):
            if row[g] >= 0:
                f0[g], voicing[g] = f0_from_autocorrelation(ac[row[g]], cs[g], fs, lag_lo, lag_hi,
                                                            VOICING_THRESHOLD)
    for g in range(G):
        f0[g], voicing[g] = _gated(f0[g], voicing[g], st[g, _AG_MAX] - st[g, _AG_MIN])
    # spectra: P_o of every window, U_g of the voiced ones (for H1-H2) behind them
    m = G
    for g in range(G):
        row[g] = -1
        if f0[g] > 0.0:
            if m != G + g:
                _copy(y[G + g], y[m])
            row[g] = m
            m += 1
    spec_y = np.fft.rfft(y[:m], nfft)
    for g in range(G):
        _window_result(bufs[b0 + g], start, n, st[g], f0[g], voicing[g], spec_y[g],
                       spec_y[row[g]] if row[g] >= 0 else spec_y[g], x02_rest, distance, fs, nfft, out[b0 + g])


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _time_pass(buf, start, n, w, st, xc, cs, y_p, y_u):
    """The time-domain pass over the window ``buf[:, start:start + n]``: extremes and sums
    into ``st`` (columns ``_AG_MAX`` ...), the centred glottal area ``xc`` and its running
    energy ``cs``, the Hann-windowed centred pressure ``y_p`` and flow ``y_u``."""
    stop = start + n
    ag, ug, po = buf[L.OUT_AG, start:stop], buf[L.OUT_U, start:stop], buf[L.OUT_PO, start:stop]
    ulips, pcol = buf[L.OUT_ULIPS, start:stop], buf[L.OUT_PCOL, start:stop]
    # one pass for the extremes and sums (independent chains, each summed in sample order
    # as f0_refined_row and the spectra did), one for the centred (and windowed) signals
    ag_max, ag_min, ag_sum, scale = ag[0], ag[0], 0.0, 0.0
    ug_max, ug_min, ug_sum, po_sum = ug[0], ug[0], 0.0, 0.0
    drop = -np.inf
    p2 = 0.0
    p_col = pcol[0]
    for i in range(n):
        ag_max = max(ag_max, ag[i])
        ag_min = min(ag_min, ag[i])
        ag_sum += ag[i]
        scale = max(scale, abs(ag[i]))
        ug_max = max(ug_max, ug[i])
        ug_min = min(ug_min, ug[i])
        ug_sum += ug[i]
        po_sum += po[i]
        p_col = max(p_col, pcol[i])
        if i > 0:
            drop = max(drop, ug[i - 1] - ug[i])
            d = ulips[i] - ulips[i - 1]
            p2 += d * d
    m_ag, m_ug, m_po = ag_sum / n, ug_sum / n, po_sum / n
    # the running energy carried in a register (a chain through cs[i] in memory costs ~3x;
    # the same additions in the same order), the windowed signals in loops of their own
    cs[0] = 0.0
    acc = 0.0
    for i in range(n):
        x = ag[i] - m_ag
        xc[i] = x
        acc += x * x
        cs[i + 1] = acc
    for i in range(n):
        y_u[i] = (ug[i] - m_ug) * w[i]
    for i in range(n):
        y_p[i] = (po[i] - m_po) * w[i]
    st[_AG_MAX], st[_AG_MIN], st[_AG_SUM], st[_SCALE] = ag_max, ag_min, ag_sum, scale
    st[_UG_MAX], st[_UG_MIN], st[_DROP], st[_P2], st[_PCOL] = ug_max, ug_min, drop, p2, p_col


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _gated(f0, voicing, ag_pp):
    """f0 and voicing strength after the checks on them (``ag_pp``: A_g peak-to-peak, m²)."""
    if f0 == 0.0 and voicing >= VOICING_THRESHOLD:
        voicing = 0.0                          # high correlation but no periodicity peak: a slow drift
    # noise-driven jitter of a non-oscillating glottis is not voice
    gate = min(1.0, max(0.0, (ag_pp * 1e6 - AG_PP_GATE[0]) / (AG_PP_GATE[1] - AG_PP_GATE[0])))
    if gate < 1.0:
        voicing *= gate
        if voicing < VOICING_THRESHOLD:
            f0 = 0.0
    return f0, voicing


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _window_result(buf, start, n, st, f0, voicing, spec_p, spec_u, x02_rest, distance, fs, nfft, out):
    """A window's features into ``out`` from its time-domain statistics ``st``, f0, voicing
    and spectra (``spec_u`` read only when ``f0 > 0``)."""
    stop = start + n
    ag_max, ag_min, ug_max, ug_min = st[_AG_MAX], st[_AG_MIN], st[_UG_MAX], st[_UG_MIN]
    # far-field pressure of a monopole: rho / (4 pi r) dU_lips/dt
    rms = RHO / (4.0 * math.pi * distance) * fs * math.sqrt(st[_P2] / (n - 1))
    df = fs / nfft
    h1h2 = 0.0
    if f0 > 0.0:
        bw = max(0.3 * f0, 2.0 * df)
        h1, h2 = _peak(spec_u, f0, bw, df), _peak(spec_u, 2.0 * f0, bw, df)
        if h1 > 0.0 and h2 > 0.0:
            h1h2 = 20.0 * math.log10(h1 / h2)
    k4 = int(round(4000.0 / df))
    lo_e = 0.0
    hi_e = 0.0
    k4c = min(max(k4, 1), spec_p.shape[0])             # bins 1..k4-1 below 4 kHz, the rest above
    for k in range(1, k4c):
        lo_e += spec_p[k].real * spec_p[k].real + spec_p[k].imag * spec_p[k].imag
    for k in range(k4c, spec_p.shape[0]):
        hi_e += spec_p[k].real * spec_p[k].real + spec_p[k].imag * spec_p[k].imag
    out[0] = ag_max * 1e6                                  # ag_max, mm²
    out[1] = ag_min * 1e6                                  # ag_min
    out[2] = st[_AG_SUM] / n * 1e6                         # ag_mean
    out[3] = buf[L.OUT_APGO, stop - 1] * 1e6               # a_pgo
    out[4] = ug_min * 1e6                                  # dc_flow, mL/s
    out[5] = (ug_max - ug_min) * 1e6                       # ac_flow
    out[6] = max(0.0, st[_DROP] * fs * 1e3)                # mfdr, L/s²
    out[7] = f0
    out[8] = voicing
    out[9] = 20.0 * math.log10(rms / P_REF) if rms > 0.0 else 0.0      # spl, dB
    out[10] = h1h2
    out[11] = 10.0 * math.log10(lo_e / hi_e) if lo_e > 0.0 and hi_e > 0.0 else 0.0   # lh_ratio, dB
    out[12] = buf[L.OUT_STRAIN, stop - 1] * 100.0          # strain, %
    out[13] = 100.0 * buf[L.OUT_X02, stop - 1] / x02_rest  # vp_distance, %
    out[14] = max(0.0, st[_PCOL]) * 1e-3                   # contact_pressure, kPa


@njit(cache=True, parallel=True, error_model="numpy")
def _features_parallel(sigs, x02_rest, distance, fs, w, nfft, lag_lo, lag_hi, nfft_ac, out, group):
    B = sigs.shape[0]
    for i in prange((B + group - 1) // group):
        group_features(sigs, i * group, min(B, (i + 1) * group), 0, sigs.shape[2], x02_rest, distance, fs, w,
                       nfft, lag_lo, lag_hi, nfft_ac, out)


@njit(cache=True, parallel=True, error_model="numpy")
def slide_and_features(bufs, start, width, new, cols, x02_rest, distance, fs, w, nfft, lag_lo, lag_hi, nfft_ac,
                       out, group):
    """Slide the windows ``bufs[:, :, start:start + width]`` by this step's output ``new``
    (float64[B, N_OUT, n]) in the rows ``cols`` and compute their features into ``out``
    (float64[B, n_features]); groups of ``group`` windows (:func:`group_features`) in
    parallel. Returns the new window start.

    ``bufs`` (float64[B, N_OUT, M], M >= width + n) holds each window with room after
    it: the new samples are appended behind the window, which then starts ``n`` later,
    and only when no room is left are the window's last ``width - n`` samples moved to
    the buffer's start (once every ``(M - width) // n`` steps), so that most steps copy
    just the new samples. Rows not in ``cols`` are not kept.
    """
    s = _slid_start(start, width, new.shape[2], bufs.shape[2])
    B = bufs.shape[0]
    for i in prange((B + group - 1) // group):
        b0, b1 = i * group, min(B, (i + 1) * group)
        for b in range(b0, b1):
            for j in cols:
                _slide_row(bufs[b, j], start, s, width, new[b, j])
        group_features(bufs, b0, b1, s, width, x02_rest, distance, fs, w, nfft, lag_lo, lag_hi, nfft_ac, out)
    return s


def slide_and_features_each(bufs, start, width, new, cols, x02_rest, distance, fs, w, nfft, lag_lo, lag_hi,
                            nfft_ac, out, group=1):
    """:func:`slide_and_features` with the single env's compiled code: the windows slid
    by NumPy copies, then :func:`window_features` of each window (the same values bit for
    bit; a window's features do not depend on the windows beside it). For a vector env
    whose batched kernels are still being compiled (:mod:`larynx_env.vector.precompile`);
    ``group`` is ignored."""
    n = new.shape[2]
    s = _slid_start.py_func(start, width, n, bufs.shape[2])
    cols = np.asarray(cols)
    if n >= width:
        bufs[:, cols, :width] = new[:, cols, n - width:]
    elif s == 0:
        bufs[:, cols, :width - n] = bufs[:, cols, start + n:start + width]   # (a copy: fancy indexing)
        bufs[:, cols, width - n:width] = new[:, cols]
    else:
        bufs[:, cols, start + width:start + width + n] = new[:, cols]
    for b in range(bufs.shape[0]):
        window_features(bufs[b, :, s:s + width], x02_rest, distance, fs, w, nfft, lag_lo, lag_hi, nfft_ac, out[b])
    return s


@njit(inline="always", error_model="numpy")
def _copy(src, dst):
    """``dst[:] = src`` for 1-D arrays of one length, as a loop: numba's array assignment
    compiles its shape-mismatch error message (string formatting, ~2 s of compilation)."""
    for i in range(src.shape[0]):
        dst[i] = src[i]


@njit(inline="always", error_model="numpy")
def _slid_start(start, width, n, m):
    """Start of a ``width``-sample window at ``start`` in a row of ``m`` samples after ``n``
    new samples: ``n`` later while there is room behind it, else 0 (moved back)."""
    if n < width and start + width + n <= m:
        return start + n
    return 0


@njit(inline="always", error_model="numpy")
def _slide_row(row, start, s, width, new):
    """Slide one row's window from ``start`` to ``s`` (:func:`_slid_start`) by the samples ``new``."""
    W = width
    n = new.shape[0]
    if n >= W:
        _copy(new[n - W:], row[:W])
    elif s == 0:
        for i in range(W - n):                       # forward copy: source behind destination
            row[i] = row[start + n + i]
        _copy(new, row[W - n:W])
    else:
        _copy(new, row[start + W:start + W + n])


@njit(cache=True, nogil=True, error_model="numpy")
def slide_window(buf, start, width, new):
    """Slide the window ``buf[:, start:start + width]`` (float64[N_OUT, M], M >= width) by
    one step's outputs ``new`` (float64[N_OUT, n]), as :func:`slide_and_features` does for
    a batch: the new samples go behind the window, which then starts ``n`` later; only when
    no room is left are its last ``width - n`` samples moved to the buffer's start.

    Returns the new window start, or -1 (``buf`` untouched) if ``new`` is not all finite.
    """
    C = new.shape[0]
    n = new.shape[1]
    for j in range(C):
        for i in range(n):
            if not np.isfinite(new[j, i]):
                return -1
    s = _slid_start(start, width, n, buf.shape[1])
    for j in range(C):
        _slide_row(buf[j], start, s, width, new[j])
    return s


def analysis_args(n: int, x02_rest: float, distance: float = 0.3, fs: float = FS) -> tuple:
    """The trailing arguments of :func:`window_features` for ``n``-sample windows."""
    w, nfft, lag_lo, lag_hi, nfft_ac = _analysis(int(n), float(fs))
    return float(x02_rest), float(distance), float(fs), w, nfft, lag_lo, lag_hi, nfft_ac


def _window_view(n_out: int, n: int) -> np.ndarray:
    """A writable strided ``n_out`` x ``n`` view (zeros), of the type an env's window has (a
    slice of its buffer): one compiled specialisation of :func:`window_features` serves both."""
    return np.zeros((n_out, n + 1))[:, :-1]


def window_call(n_out: int = L.N_OUT) -> tuple:
    """``(window_features, args)``: arguments of the types an env's window analysis passes
    (a strided window of its buffer, the analysis constants, a row of the episode core), to
    compile it ahead (e.g. in :mod:`larynx_env.vector.precompile`)."""
    n = 441
    return window_features, (_window_view(n_out, n), *analysis_args(n, 0.0), np.zeros(len(PHONATION_NAMES)))


def phonation_feature_array(sigs: np.ndarray, x02_rest: float, distance: float = 0.3, fs: float = FS,
                            out: np.ndarray | None = None) -> np.ndarray:
    """Phonation features of a batch of windows, float64[B, len(PHONATION_NAMES)] (unclipped).

    ``sigs`` is float64[B, N_OUT, W] (each signal of each window contiguous is fastest).
    A batch of one is computed serially; larger batches in parallel over windows (numba
    threads). Every row equals the result for that window alone.
    """
    sigs = np.asarray(sigs, dtype=np.float64)
    args = analysis_args(sigs.shape[2], x02_rest, distance, fs)
    if out is None:
        out = np.empty((sigs.shape[0], len(PHONATION_NAMES)))
    if sigs.shape[0] == 1:
        win = _window_view(sigs.shape[1], sigs.shape[2])
        win[:] = sigs[0]
        window_features(win, *args, out[0])
    else:
        _features_parallel(sigs, *args, out, feature_group(sigs.shape[0], numba.get_num_threads()))
    return out


def feature_group(num_windows: int, threads: int) -> int:
    """Windows per :func:`group_features` call when ``num_windows`` are computed on
    ``threads`` threads: up to :data:`FFT_GROUP`, at least one group per thread."""
    return max(1, min(FFT_GROUP, -(-int(num_windows) // max(1, int(threads)))))


def phonation_features(win: np.ndarray, x02_rest: float, distance: float = 0.3, fs: float = FS) -> dict:
    """Phonation features of an output window (rows = samples, columns ``layout.OUT_*``).

    Returns a dict name -> float in the units of :data:`PHONATION_FEATURES`, before clipping.
    """
    row = phonation_feature_array(np.asarray(win).T[None], x02_rest, distance, fs)[0]
    return dict(zip(PHONATION_NAMES, row.tolist()))


def posture_features(state: np.ndarray, x02_rest: float) -> dict:
    """Posture-only features of a simulator state."""
    return {
        "strain": 100.0 * float(state[L.STRAIN]),
        "vp_distance": 100.0 * float(state[L.X02]) / x02_rest,
        "a_pgo": 1e6 * float(state[L.A_PGO]),
        "x02": 1e3 * float(state[L.X02]),
        "y02": 1e3 * float(state[L.Y02]),
    }


class Readout(dict):
    """What a task reads of a step of ``n`` envs: feature name -> float64[n].

    The columns of a values array ``values[n, m]`` (``index``: name -> column), as views
    made once: they follow the array, which the env writes in place each step, and a
    lookup is a dict's. A single env is a batch of one (``n`` = 1).
    """

    __slots__ = ("values", "index")

    def __init__(self, values: np.ndarray, index: Mapping):
        super().__init__((k, values[:, j]) for k, j in index.items())
        self.values, self.index = values, index

    def __reduce__(self):
        # rebuilt from its array (a pickle or copy of the env keeps them one), not its views' copies
        return type(self), (self.values, self.index)

    @classmethod
    def of_one(cls, feats: Mapping) -> "Readout":
        """The readout of one env (``n`` = 1) from its features ``name -> float``."""
        return cls(np.array([list(feats.values())], dtype=np.float64), _index(tuple(feats)))


@lru_cache(maxsize=64)
def _index(names: tuple) -> dict:
    return {k: j for j, k in enumerate(names)}
