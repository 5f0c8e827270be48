"""Observation features: compiled window analysis against known signals and direct formulas."""
from __future__ import annotations

import math

import numpy as np
import pytest

from larynx_env import layout as L
from larynx_env.constants import FS, RHO
from larynx_env.envs import features as F
from larynx_env.measures import f0_lag_range, f0_refined, fft_length

W = 1764                                   # the default 40 ms window
T = np.arange(W) / FS


def window(ag=None, ug=None, po=None, ulips=None, pcol=None) -> np.ndarray:
    """A (W, N_OUT) output window with the given signals (others 0; x02 = rest)."""
    win = np.zeros((W, L.N_OUT))
    for col, sig in ((L.OUT_AG, ag), (L.OUT_U, ug), (L.OUT_PO, po), (L.OUT_ULIPS, ulips),
                     (L.OUT_PCOL, pcol)):
        if sig is not None:
            win[:, col] = sig
    win[:, L.OUT_X02] = 1e-3
    return win


@pytest.mark.parametrize("n", [1, 2, 7, 100, 1000, 2648, 4097, 10_000])
def test_fft_length_is_a_fast_length_at_least_n(n):
    m = fft_length(n)
    assert m >= n
    k = m
    while k % 2 == 0:
        k //= 2
    assert k in (1, 3, 5, 9, 15, 45)
    assert m < 2 * n or n == 1               # never more than the next power of two


def test_f0_autocorrelation_length_is_alias_free():
    """The FFT length leaves the autocorrelation at every lag read equal to the linear one:
    f0_refined agrees with a direct-correlation implementation of the same definition."""
    lag_lo, lag_hi, nfft = f0_lag_range(W, FS, 50.0, 1000.0)
    assert nfft >= W + lag_hi + 2
    rng = np.random.default_rng(0)
    for f0 in (61.0, 133.3, 217.0, 480.0):
        x = np.sign(np.sin(2 * np.pi * f0 * T)) + 0.1 * rng.standard_normal(W)
        xc = x - x.mean()
        lags = np.arange(lag_lo - 1, lag_hi + 2)
        num = np.array([np.dot(xc[:W - k], xc[k:]) for k in lags])
        den = np.sqrt([np.dot(xc[:W - k], xc[:W - k]) * np.dot(xc[k:], xc[k:]) for k in lags])
        r = num / den
        mid = r[1:-1]
        pk = (mid >= r[:-2]) & (mid > r[2:])
        first = int(np.argmax(pk & (mid >= 0.9 * mid[pk].max()))) + 1
        ym, y0, yp = r[first - 1], r[first], r[first + 1]
        delta = float(np.clip(0.5 * (ym - yp) / (ym - 2 * y0 + yp), -0.5, 0.5))
        f_direct = FS / (lags[first] + delta)
        f_fft, strength = f0_refined(x, FS)
        assert f_fft == pytest.approx(f_direct, rel=1e-9)
        assert f_fft == pytest.approx(f0, rel=0.02)


def test_window_features_of_known_signals():
    f0 = 125.0
    ag = 10e-6 * (1.0 + np.sin(2 * np.pi * f0 * T))                    # 0-20 mm²
    a1, a2 = 300e-6, 120e-6                                            # m³/s
    ug = 200e-6 + a1 * np.sin(2 * np.pi * f0 * T) + a2 * np.sin(2 * np.pi * 2 * f0 * T)
    po = 2.0 * np.sin(2 * np.pi * 1000.0 * T) + 0.2 * np.sin(2 * np.pi * 6000.0 * T)
    ulips = 1e-4 * np.sin(2 * np.pi * 500.0 * T)
    pcol = np.where(T > 0.02, 3000.0, 0.0)
    f = F.phonation_features(window(ag, ug, po, ulips, pcol), x02_rest=1e-3, distance=0.3)
    assert f["f0"] == pytest.approx(f0, rel=1e-3)
    assert f["voicing"] > 0.99
    assert f["ag_max"] == pytest.approx(20.0, abs=0.01) and f["ag_min"] == pytest.approx(0.0, abs=0.01)
    assert f["ag_mean"] == pytest.approx(10.0, abs=0.05)
    assert f["dc_flow"] == pytest.approx(np.min(ug) * 1e6)
    assert f["ac_flow"] == pytest.approx(np.ptp(ug) * 1e6)
    assert f["mfdr"] == pytest.approx(np.max(-np.diff(ug)) * FS * 1e3)
    assert f["h1h2"] == pytest.approx(20 * math.log10(a1 / a2), abs=0.1)
    # L/H: a 1 kHz tone 20 dB above a 6 kHz one
    assert f["lh_ratio"] == pytest.approx(20.0, abs=0.2)
    p_far = RHO / (4 * math.pi * 0.3) * np.diff(ulips) * FS
    assert f["spl"] == pytest.approx(20 * math.log10(np.sqrt(np.mean(p_far ** 2)) / F.P_REF), abs=1e-9)
    assert f["contact_pressure"] == pytest.approx(3.0)
    assert f["vp_distance"] == pytest.approx(100.0)


def test_unvoiced_windows():
    rng = np.random.default_rng(1)
    # jitter below the A_g peak-to-peak gate: not voice, however periodic
    ag = 5e-6 + 0.2e-6 * np.sin(2 * np.pi * 150.0 * T)
    f = F.phonation_features(window(ag=ag, ug=rng.standard_normal(W) * 1e-6), 1e-3)
    assert f["f0"] == 0.0 and f["voicing"] < F.VOICING_THRESHOLD and f["h1h2"] == 0.0
    # silence: everything absent, nothing NaN
    f = F.phonation_features(window(), 1e-3)
    assert all(math.isfinite(v) for v in f.values())
    assert f["f0"] == 0.0 and f["spl"] == 0.0 and f["lh_ratio"] == 0.0


def test_batch_rows_equal_single_windows():
    rng = np.random.default_rng(2)
    wins = []
    for k in range(5):
        f0 = 90.0 + 40.0 * k
        ag = 8e-6 * (1.0 + np.sin(2 * np.pi * f0 * T)) + 1e-7 * rng.standard_normal(W)
        ug = 1e-4 * np.sin(2 * np.pi * f0 * T) ** 3
        wins.append(window(ag, ug, rng.standard_normal(W), rng.standard_normal(W) * 1e-5))
    batch = F.phonation_feature_array(np.stack(wins).transpose(0, 2, 1), 1e-3)
    for w, row in zip(wins, batch.tolist()):
        assert dict(zip(F.PHONATION_NAMES, row)) == F.phonation_features(w, 1e-3)


def _mixed_windows(k: int, seed: int) -> np.ndarray:
    """``k`` windows (float64[k, N_OUT, W]): voiced at several f0, unvoiced noise, silence."""
    rng = np.random.default_rng(seed)
    wins = []
    for j in range(k):
        kind = j % 4
        f0 = 95.0 + 37.0 * j
        if kind == 2:                          # jitter below the A_g gate: unvoiced
            ag = 5e-6 + 0.2e-6 * np.sin(2 * np.pi * f0 * T)
        elif kind == 3:                        # silence: f0 not searched at all
            ag = np.zeros(W)
        else:
            ag = 8e-6 * (1.0 + np.sin(2 * np.pi * f0 * T)) + 1e-7 * rng.standard_normal(W)
        ug = 1e-4 * np.sin(2 * np.pi * f0 * T) ** 3 if kind != 3 else np.zeros(W)
        wins.append(window(ag, ug, rng.standard_normal(W), rng.standard_normal(W) * 1e-5))
    return np.ascontiguousarray(np.stack(wins).transpose(0, 2, 1))


@pytest.mark.parametrize("group", [1, 2, 3, 5, 8])
def test_groups_of_windows_give_each_window_its_own_features(group):
    """group_features computes the FFTs of a group as 2-D transforms, with rows moved
    about (the searched windows first, the voiced flows after the pressures): every
    window's features are bit for bit those it gets alone, whatever group it is in."""
    sigs = _mixed_windows(11, seed=group)
    args = F.analysis_args(W, 1e-3)
    alone = np.zeros((sigs.shape[0], len(F.PHONATION_NAMES)))
    for b in range(sigs.shape[0]):
        F.window_features(sigs[b], *args, alone[b])
    assert (alone[:, 7] > 0).sum() >= 4 and (alone[:, 7] == 0).sum() >= 4     # voiced and unvoiced both
    grouped = np.full_like(alone, np.nan)
    for b0 in range(0, sigs.shape[0], group):
        F.group_features(sigs, b0, min(sigs.shape[0], b0 + group), 0, W, *args, grouped)
    assert np.array_equal(grouped, alone)


def test_feature_group_sizes():
    """Up to FFT_GROUP windows per group, and at least as many groups as threads."""
    assert F.feature_group(64, 2) == F.FFT_GROUP == 8
    assert F.feature_group(8, 2) == 4 and F.feature_group(3, 2) == 2
    assert F.feature_group(1, 2) == 1 and F.feature_group(5, 1) == 5 and F.feature_group(100, 1) == 8
    assert F.feature_group(4, 0) == 4                  # a thread count below 1 counts as 1


def test_fft_rows_do_not_depend_on_the_rows_beside_them():
    """What group_features relies on: numba's 2-D real FFTs (rocket-fft) give each row the
    same bits whatever the number of rows and the row's place among them."""
    from numba import njit

    @njit
    def rfft2(x, n):
        return np.fft.rfft(x, n)

    @njit
    def irfft2(x, n):
        return np.fft.irfft(x, n)

    rng = np.random.default_rng(5)
    x = rng.standard_normal((11, W))
    for nfft in (2048, fft_length(W + 884)):
        full = rfft2(x, nfft)
        inv = irfft2(np.abs(full) ** 2, nfft)
        for k in (1, 2, 3, 4, 7):
            for start in (0, 11 - k):
                part = rfft2(x[start:start + k], nfft)
                assert np.array_equal(part, full[start:start + k])
                assert np.array_equal(irfft2(np.abs(part) ** 2, nfft), inv[start:start + k])


def test_single_env_window_is_the_last_samples_as_it_slides_and_wraps():
    """The single env's analysis window slides inside a buffer (moved back to its start
    every LarynxEnv.WINDOW_STEPS steps): after every step it holds exactly the last
    window_n output samples, the warm-up window's included."""
    import gymnasium as gym
    env = gym.make("Larynx/PitchTarget-v0")
    env.reset(seed=0)
    u = env.unwrapped
    W = u.window_n
    hist = [u._win.copy()]
    rng = np.random.default_rng(2)
    starts = set()
    for _ in range(3 * u.WINDOW_STEPS + 2):
        env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        hist.append(u.last_output.copy())
        starts.add(u._win_start)
        assert np.array_equal(u._win, np.concatenate(hist)[-W:])
        assert u._win.shape == (W, u.n_out)
    assert 0 in starts and len(starts) == u.WINDOW_STEPS + 1        # every offset used, and the wrap
