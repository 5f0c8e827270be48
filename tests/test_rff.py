"""RFF from the glottal area and from the sound on synthetic /VhV/ signals with known periods
(larynx_env.clinical.synthetic), and the RFF study and env hooks."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from larynx_env.clinical import rff
from larynx_env.clinical.synthetic import VOWEL_FORMANTS, synthetic_vhv
from larynx_env.studies.rff_accuracy import (ACOUSTIC_F0, ACOUSTIC_TOL, AREA_TOL, NOISE_DB, OFFSET, ONSET,
                                             acoustic_cases, area_cases, case_error)


def test_area_rff_exact_on_synthetic_vhv():
    """Every RFF value within 0.07 st of the truth; the slow re-adduction is never a cycle."""
    worst, n = 0.0, 0
    for kw in area_cases():
        s = synthetic_vhv(offset_st=OFFSET, onset_st=ONSET, **kw)
        r = rff(s.ag, s.fs)
        err = max(np.max(np.abs(r["offset"] - s.offset)), np.max(np.abs(r["onset"] - s.onset)))
        assert err <= AREA_TOL, (kw, r["offset"] - s.offset, r["onset"] - s.onset)
        worst = max(worst, err)
        n += 1
    assert n > 150 and worst > 0.0


@pytest.mark.parametrize("lead", [0.0, 0.005])
@pytest.mark.parametrize("f0", [110.0, 210.0])
def test_area_rff_readduction_is_not_onset_cycle_1(f0, lead):
    """The issue's case: equal onset periods after a raised-cosine plateau that falls back to
    closure at once, or 5 ms, before the first onset pulse: ON1 is 0 (it read 0.3-8 st low)."""
    s = synthetic_vhv(f0=f0, height=2.0, readduction_lead=lead, consonant=0.1, rise=0.03, fall=0.03)
    r = rff(s.ag, s.fs)
    np.testing.assert_allclose(r["onset"], 0.0, atol=0.01)
    np.testing.assert_allclose(r["offset"], 0.0, atol=0.01)
    assert abs(r["voiceless_end"] - s.onset_closures[0]) < 0.25 / f0      # the first onset pulse


# --------------------------------------------------------------------------- acoustic RFF
#: every ACOUSTIC_SAMPLE-th case of the acoustic grid (the whole grid:
#: ``python -m larynx_env.studies.rff_accuracy``); 7 is prime to the grid's axis lengths
ACOUSTIC_SAMPLE = 7


def test_acoustic_rff_on_synthetic_vhv():
    """The radiated pressure of /ihi/ and /ɑhɑ/ (glottal flow pulses, lip radiation, formants)
    over a sample of the grid (f0 110-210 Hz, both vowels, abduction shapes, amplitude ramps,
    aspiration noise in the /h/ up to 0 dB re the vowel): every RFF value within 0.12 st of
    the known periods, and the consonant found at the right cycles."""
    pytest.importorskip("parselmouth")
    seen = set()
    for kw in itertools.islice(acoustic_cases(), 0, None, ACOUSTIC_SAMPLE):
        r = case_error(kw, "acoustic")
        assert r["error"] is None, (kw, r["error"])
        assert r["err"] <= ACOUSTIC_TOL, (kw, r["offset_err"], r["onset_err"])
        assert r["boundary"] < 0.3, kw                  # periods from the true closures
        seen.add((kw["f0"], kw["vowel"], kw["noise"]))
    assert len(seen) == len(ACOUSTIC_F0) * len(VOWEL_FORMANTS) * len(NOISE_DB)


@pytest.mark.parametrize("vowel", ["a", "i"])
def test_acoustic_rff_high_f0_and_noisy_h(vowel):
    """The cases the first acoustic RFF missed: /ɑhɑ/ at 210 Hz (F1 near 3.5 f0; up to 0.28 st
    off when the marks were the excitation's minimum after a whole-signal LPC fit) and 0 dB
    aspiration noise in the /h/ (up to 0.2 st off at 110 Hz, or the consonant's end placed
    inside the noise at 210 Hz)."""
    pytest.importorskip("parselmouth")
    for f0, noise_db in ((210.0, None), (110.0, 0.0), (210.0, 0.0)):
        for kw in itertools.islice(acoustic_cases(f0s=(f0,), vowels=(vowel,), noise_db=(noise_db,)), 0, None, 5):
            r = case_error(kw, "acoustic")
            assert r["err"] <= ACOUSTIC_TOL, (kw, r["error"], r["offset_err"], r["onset_err"])


def test_acoustic_rff_noisy_ihi_all_cells():
    """Every /ihi/ signal of the grid with 0 dB aspiration noise at 160 and 185 Hz (60): the
    pitch track takes up to 59 ms of the noise after the vowel for voice, and the inverse
    filter fitted over it left the first onset cycles up to 0.16 st off (10 of them over
    0.12 st); refitted near the cycles found, every value is within 0.12 st."""
    pytest.importorskip("parselmouth")
    n = 0
    for kw in acoustic_cases(f0s=(160.0, 185.0), vowels=("i",), noise_db=(0.0,)):
        r = case_error(kw, "acoustic")
        assert r["err"] <= ACOUSTIC_TOL, (kw, r["error"], r["offset_err"], r["onset_err"])
        n += 1
    assert n == 60


def test_acoustic_rff_fit_leaves_out_noise_taken_for_voice():
    """/ihi/ at 160 Hz, 0 dB aspiration noise: Praat's voicing runs 9.5 periods into the
    noise after the last offset pulse; the inverse filter is refitted up to two periods after
    the last cycle found, and the marks keep one phase to the closures (within 0.007 period,
    about 0.12 st on a cycle; the fit over the noise let them drift by 0.011-0.012)."""
    pytest.importorskip("parselmouth")
    from larynx_env.clinical.acoustic_rff import acoustic_cycle_marks
    f0 = 160.0
    s = synthetic_vhv(f0=f0, offset_st=OFFSET, onset_st=ONSET, vowel="i", shape="critically_damped",
                      readduction_lead=-0.3 / f0, height=2.0, rise=0.035, fall=0.035, consonant=0.13, noise=1.0,
                      seed=0)
    m = acoustic_cycle_marks(s.po, s.fs)
    assert (m["unvoiced"][0] - s.offset_closures[-1]) * f0 > 5        # the pitch track's voicing runs on
    assert (m["fit"][0] - s.offset_closures[-1]) * f0 <= 2.0
    assert (s.onset_closures[0] - m["fit"][1]) * f0 <= 2.0
    for marks, truth in ((m["before"][-11:], s.offset_closures), (m["after"][:11], s.onset_closures)):
        phase = (marks - truth) * f0                                    # periods
        assert np.ptp(phase) < 0.007, phase


def test_acoustic_rff_errors():
    pytest.importorskip("parselmouth")
    t = np.arange(int(0.5 * 44100)) / 44100.0
    with pytest.raises(ValueError, match="no voiceless interval"):
        rff(np.sin(2 * np.pi * 150 * t) + 0.3 * np.sin(2 * np.pi * 300 * t), 44100.0, signal="acoustic")
    with pytest.raises(ValueError, match="signal must be"):
        rff(t, 44100.0, signal="flow")
    with pytest.raises(ValueError, match="x must"):
        rff(np.full(30000, np.nan), 44100.0, signal="acoustic")


# --------------------------------------------------------------------------- VoicingGesture
def test_voicing_gesture_rff_info():
    """Opt-in: info["rff"] at the episode's last step only, per vowel-/h/-vowel of the schedule;
    the registered env without the option reports nothing and is unchanged."""
    pytest.importorskip("parselmouth")
    import gymnasium as gym

    import larynx_env.envs  # noqa: F401
    opts = {"rff_info": True, "n_syllables": 2, "jitter": 0.0, "vowel_duration": 0.45, "h_duration": 0.15}
    env = gym.make("Larynx/VoicingGesture-v2", task_options=opts, vowel="i", max_episode_steps=120)
    plain = gym.make("Larynx/VoicingGesture-v2", task_options={k: v for k, v in opts.items() if k != "rff_info"},
                     vowel="i", max_episode_steps=120)
    o1, _ = env.reset(seed=3)
    o2, _ = plain.reset(seed=3)
    k = env.unwrapped.observation_names.index("target_voiced")
    for i in range(120):
        voiced = o1[k] > 0.5
        a = np.array([0.6, 0.6, 0.0, 0.1, 0.2] if voiced else [0.0, 0.0, 0.3, 0.1, 0.2], np.float32)
        o1, r1, t1, tr1, info = env.step(a)
        o2, r2, t2, tr2, info2 = plain.step(a)
        assert np.array_equal(o1, o2) and r1 == r2
        assert "rff" not in info2
        assert ("rff" in info) == (t1 or tr1)
    entries = info["rff"]
    assert len(entries) == 1 and entries[0]["h_start"] == pytest.approx(0.6)
    e = entries[0]
    assert e["area"]["error"] is None, e["area"]["error"]
    assert len(e["area"]["onset"]) == 10 and e["area"]["onset"][-1] == 0.0
    assert e["acoustic"]["error"] is None or "cycle" in e["acoustic"]["error"]
    from larynx_env.vector import LarynxVectorEnv
    with pytest.raises(ValueError, match="rff_info"):
        LarynxVectorEnv("Larynx/VoicingGesture-v2", 2, task_options={"rff_info": True})
    with pytest.raises(ValueError, match="rff_info"):
        gym.make("Larynx/VoicingGesture-v2", task_options={"rff_info": "yes"})
