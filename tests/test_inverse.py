"""larynx_env.inverse: features, bad input, the posterior's storage, the API, a calibration smoke test.

The tests that need sbi/torch are marked ``inverse`` and skipped when sbi is not installed.
A tiny posterior is trained here on a few hundred simulations (module fixture, ~1 min CPU).
"""
import json
import subprocess
import sys

import numpy as np
import pytest

import larynx_env as le
from larynx_env.constants import FS

sbi = pytest.importorskip("sbi")
pytestmark = pytest.mark.inverse

from larynx_env import inverse  # noqa: E402
from larynx_env.inverse import features as F  # noqa: E402
from larynx_env.inverse.inference import RecordingError  # noqa: E402
from larynx_env.inverse.posterior import DEFAULT_DIR, Posterior  # noqa: E402
from larynx_env.inverse.prior import HIGH, LOW, NAMES, cocontraction_terms  # noqa: E402
from larynx_env.inverse.simulation import simulate_dataset  # noqa: E402
from larynx_env.inverse.training import train_posterior  # noqa: E402

SET_I = [0.5, 0.5, 0.0, 0.1, 0.25]
TINY = {"model": "nsf", "hidden_features": 24, "num_transforms": 2, "num_bins": 6}


@pytest.fixture(scope="module")
def voice():
    return le.simulate(SET_I, ps=800.0, duration=0.6, variability="typical", seed=3)


@pytest.fixture(scope="module")
def data():
    """Phonating simulations of /A/ from 1800 box draws (~200 accepted), and a held-out set."""
    d = simulate_dataset(2000, vowels=("A",), seed=11, progress="off")
    assert len(d) > 150
    return d.select(np.arange(len(d)) < len(d) - 40), d.select(np.arange(len(d)) >= len(d) - 40)


@pytest.fixture(scope="module")
def tiny(data, tmp_path_factory):
    post = train_posterior(data[0], calibrated=True, seed=0, arch=TINY, max_epochs=80, log=lambda *a: None)
    stem = tmp_path_factory.mktemp("post") / "tiny"
    post.save(stem)
    return post, stem


def test_core_import_does_not_import_torch():
    code = "import sys, larynx_env; print('torch' in sys.modules, 'larynx_env.inverse' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]


def test_features_level_free_and_spl(voice):
    x, prob = F.voice_features(voice.po)
    assert prob is None and x.shape == (len(F.FEATURES),)
    for g in (1e-3, 7.0):
        y, _ = F.voice_features(voice.po * g)
        np.testing.assert_allclose(y[:-1], x[:-1], rtol=0, atol=1e-8)          # level-free
        assert y[-1] == pytest.approx(x[-1] + 20 * np.log10(g), abs=1e-9)      # spl follows the gain
    lf, _ = F.voice_features(voice.po, calibrated=False)
    assert lf.shape == (len(F.LEVEL_FREE),)


def test_f0_feature_of_a_pulse_train():
    # a decaying resonance excited at 150 Hz: f0 = 12 log2(150 / 100) st
    t = np.arange(int(0.3 * FS)) / FS
    x = np.zeros_like(t)
    x[(np.arange(0, t.size, FS / 150.0)).astype(int)] = 1.0
    h = np.exp(-np.arange(400) / 40.0) * np.sin(2 * np.pi * 700 * np.arange(400) / FS)
    y = np.convolve(x, h)[:t.size] + 1e-3 * np.random.default_rng(0).standard_normal(t.size)
    v, prob = F.voice_features(y)
    assert prob is None
    assert v[F.FEATURES.index("f0")] == pytest.approx(12 * np.log2(150 / 100), abs=0.05)


def test_cocontraction_terms_match_hyperfunction_task():
    from larynx_env.envs.tasks.hyperfunction import HyperfunctionTask
    task = HyperfunctionTask()
    rng = np.random.default_rng(0)
    for a in rng.random((5, 5)):
        pen = task.penalties({"contact_pressure": np.zeros(1), "dc_flow": np.zeros(1)}, a[None, :], np.zeros(1),
                             {"target_spl": np.array([80.0])})
        c = cocontraction_terms(np.append(a, 800.0))
        assert float(c["ct_ta"]) == pen["cocontraction_ct_ta"][0]
        assert float(c["pca_add"]) == pen["cocontraction_pca_add"][0]


@pytest.mark.parametrize("case, match", [
    ("silence", "silent"), ("nan", "NaN"), ("stereo", "stereo"), ("fs", "fs"), ("short", "at least"),
    ("noise", "unvoiced"), ("clipped", "clipped"),
])
def test_bad_input_is_named(case, match, voice, tiny):
    post, _ = tiny
    x, fs = voice.po.copy(), voice.fs
    if case == "silence":
        x = np.zeros(int(0.5 * FS))
    elif case == "nan":
        x[100] = np.nan
    elif case == "stereo":
        x = np.stack([x, x], axis=1)
    elif case == "fs":
        fs = 8000.0
    elif case == "short":
        x = x[:int(0.1 * FS)]
    elif case == "noise":
        x = np.random.default_rng(0).standard_normal(int(0.6 * FS))
    elif case == "clipped":
        x = np.clip(x, -0.5 * np.max(np.abs(x)), 0.5 * np.max(np.abs(x)))
    with pytest.raises(RecordingError, match=match):
        inverse.infer(x, fs, vowel="A", posterior=post, check=False)


def test_wrong_vowel_and_uncalibrated_needs_level_free(voice, tiny):
    post, _ = tiny
    with pytest.raises(ValueError, match="vowel"):
        inverse.infer(voice.po, voice.fs, vowel="i", posterior=post, check=False)
    with pytest.raises(RecordingError, match="calibrat"):
        inverse.infer(voice.po, voice.fs, vowel="A", posterior=post, calibration=None, check=False)


def test_posterior_roundtrip_is_pickle_free(tiny, data):
    post, stem = tiny
    meta = json.loads(stem.with_suffix(".json").read_text())
    assert meta["names"] == list(NAMES) and meta["vowels"] == ["A"]
    with np.load(stem.with_suffix(".npz"), allow_pickle=False) as z:
        assert all(z[k].dtype == np.float32 for k in z.files)
    back = Posterior.load(stem)
    x = data[1].x[:3]
    th = data[1].theta[:3]
    for i in range(3):
        np.testing.assert_allclose(back.log_prob(th[i], x[i], "A"), post.log_prob(th[i], x[i], "A"), rtol=1e-5)
    a = back.sample(x[0], "A", 50, seed=4)
    b = post.sample(x[0], "A", 50, seed=4)
    np.testing.assert_array_equal(a, b)                       # the same draws for the same seed


def test_infer_api(voice, tiny):
    post, _ = tiny
    res = inverse.infer(voice.po, voice.fs, vowel="A", n_samples=300, seed=1, posterior=post, n_check=30)
    assert res.names == ("LCA", "IA", "PCA", "CT", "TA", "ps")
    assert res.samples.shape == (300, 6)
    assert np.all(res.samples >= LOW) and np.all(res.samples <= HIGH)
    iv = res.interval(0.9)
    assert iv.shape == (2, 6) and np.all(iv[0] <= iv[1])
    assert np.all(res.interval(0.5)[0] >= iv[0] - 1e-12)
    text = res.summary()
    for n in res.names:
        assert n in text
    assert res.check is not None and res.check.n == 30
    d = res.to_dict()
    for k in ("cocontraction_ct_ta", "cocontraction_pca_add", "contact_pressure_peak_kpa", "mean_flow_ml_s"):
        assert k in d["derived"]
        assert d["derived"][k]["lower"] <= d["derived"][k]["mean"] <= d["derived"][k]["upper"]
    again = inverse.infer(voice.po, voice.fs, vowel="A", n_samples=300, seed=1, posterior=post, check=False)
    np.testing.assert_array_equal(again.samples, res.samples)


def test_predictive_check_flags_a_voice_the_model_cannot_make(tiny):
    post, _ = tiny
    t = np.arange(int(0.6 * FS)) / FS
    tone = 2.0 * np.sin(2 * np.pi * 150 * t) + 1e-3 * np.random.default_rng(0).standard_normal(t.size)
    res = inverse.infer(tone, FS, vowel="A", n_samples=200, seed=0, posterior=post, n_check=20)
    assert not res.check.ok
    assert res.check.message.startswith("OUTSIDE THE MODEL'S RANGE")
    assert "OUTSIDE THE MODEL'S RANGE" in res.summary()


def test_infer_track_shapes(tiny):
    post, _ = tiny
    r = le.simulate(lambda t: [0.5, 0.5, 0.0, 0.1 + 0.4 * t, 0.25], ps=900.0, duration=0.8,
                    variability="typical", seed=2)
    tr = inverse.infer_track(r.po, r.fs, vowel="A", window=0.25, hop=0.1, n_samples=100, seed=0, posterior=post)
    n = len(tr.times)
    assert n == 1 + int((0.8 - 0.25 + 1e-9) / 0.1)
    assert tr.mean.shape == tr.lower.shape == tr.upper.shape == (n, 6)
    ok = tr.voiced
    assert ok[-1] and np.all(tr.lower[ok] <= tr.mean[ok]) and np.all(tr.mean[ok] <= tr.upper[ok])
    assert tr.times[0] == pytest.approx(0.125, abs=1e-4)


def test_calibration_smoke(tiny, data):
    """Coverage of the tiny posterior's central 90 % intervals on 40 held-out voices (240
    pairs; a posterior trained on ~200 simulations is somewhat overconfident: measured 0.73)
    and learning: its posterior means of the held-out voices rank with the truth for the
    best-determined parameter (a posterior of shuffled features would give ~0)."""
    from scipy.stats import spearmanr
    post, _ = tiny
    test = data[1]
    draws = post.sample_batched(test.x, "A", 200, seed=0)              # (40, 200, 6)
    lo, hi = np.quantile(draws, [0.05, 0.95], axis=1)
    cover = np.mean((test.theta >= lo) & (test.theta <= hi))
    assert 0.6 <= cover <= 1.0
    mean = draws.mean(axis=1)
    rho = [spearmanr(mean[:, j], test.theta[:, j])[0] for j in range(6)]
    assert max(rho) > 0.45                      # measured 0.55; shuffled features: |rho| ~ 0.16


def test_posterior_draws_are_infers_truncated_flow(tiny, data):
    """``Posterior.sample_batched`` draws the flow restricted to the box with the same
    rejection as ``infer`` (``sampling.sample_in_box``): same seed, same draws, all inside
    the box, and no clipping for voices inside the training range."""
    from larynx_env.inverse.sampling import sample_in_box
    post, _ = tiny
    x = data[1].x[:5]
    d = post.sample_batched(x, "A", 300, seed=4)
    ref, clipped = sample_in_box(post.net, post.condition(x, "A"), 300, seed=4)
    np.testing.assert_array_equal(d, ref)
    assert d.shape == (5, 300, 6) and post.last_clipped == clipped == 0
    assert np.all((d >= LOW) & (d <= HIGH))
    one, _ = sample_in_box(post.net, post.condition(x[:1], "A"), 300, seed=4)
    np.testing.assert_array_equal(post.sample(x[0], "A", 300, seed=4), one[0])


def test_cli_writes_table_json_and_figure(tmp_path, voice, tiny, capsys):
    from larynx_env.inverse.cli import main
    _, stem = tiny
    wav = tmp_path / "voice.wav"
    voice.to_wav(wav)
    code = main([str(wav), "--vowel", "A", "--posterior", str(stem), "--samples", "200", "--calibration",
                 str(float(np.max(np.abs(voice.po - voice.po.mean()))) / 0.9)])
    out = capsys.readouterr().out
    assert code in (0, 3) and "ps [Pa]" in out
    d = json.loads((tmp_path / "voice.json").read_text())
    assert set(d["parameters"]) == set(NAMES)
    assert (tmp_path / "voice.png").stat().st_size > 1000
    stereo = tmp_path / "stereo.wav"
    from scipy.io import wavfile
    wavfile.write(stereo, 44100, np.zeros((4410, 2), dtype=np.int16))
    assert main([str(stereo), "--posterior", str(stem)]) == 2
    assert "stereo" in capsys.readouterr().err


def test_default_posterior_is_small_and_loads():
    for key in ("calibrated", "level_free"):
        stem = DEFAULT_DIR / f"default_{key}"
        size = stem.with_suffix(".npz").stat().st_size + stem.with_suffix(".json").stat().st_size
        assert size < 1_000_000
        post = Posterior.load(stem)
        assert set(post.vowels) >= {"A", "i"} and post.calibrated == (key == "calibrated")


def test_dataset_keeps_rejected_draws_and_roundtrips(data, tmp_path):
    """Every simulated draw is kept: the phonating ones as voices, the others in ``rejected``
    (they train the restriction); ``n_drawn`` counts both, and save/load keeps them."""
    from larynx_env.inverse.simulation import Dataset
    full = data[0]
    assert full.rejected is not None and len(full.rejected) + len(data[0]) + len(data[1]) == 2000
    assert full.n_drawn == {"A": 2000} and full.n_proposed == {"A": 2000}
    two = Dataset.concat([full, full])
    assert len(two.rejected) == 2 * len(full.rejected) and two.n_drawn == {"A": 4000}
    data[0].save(tmp_path / "d.npz")
    back = Dataset.load(tmp_path / "d.npz")
    np.testing.assert_array_equal(back.rejected, data[0].rejected)
    assert back.n_proposed == data[0].n_proposed and np.all(back.rejected_vowel == "A")


def test_simulation_tasks_use_one_blas_thread(monkeypatch):
    """The features' least-squares fit must not wake OpenBLAS's thread pool in a simulation
    task (it tripled the CPU cost of a voice on a loaded machine)."""
    from threadpoolctl import threadpool_info
    from larynx_env.inverse import simulation as S
    seen = []
    real = S.simulate_features

    def spy(*a, **k):
        seen.append([i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"])
        return real(*a, **k)
    monkeypatch.setattr(S, "simulate_features", spy)
    xs, ds, cpu = S._chunk((np.array([[0.5, 0.5, 0.0, 0.1, 0.25, 800.0]]), np.array([1]), "A", S.SimConfig(),
                            False, False))
    assert seen and all(n == 1 for n in seen[0]) and np.all(np.isfinite(xs)) and cpu > 0


def test_restriction_screens_the_box_and_keeps_phonating_draws(data):
    """A restriction trained on box draws (phonating and not) rejects most of the box but
    none of the held-out phonating draws of this small set, and a restricted dataset
    examines more box draws than it simulates."""
    from larynx_env.inverse.restriction import PhonationRestriction
    train, test = data
    r = PhonationRestriction.train(train, seed=0, max_epochs=60, log=lambda *a: None)
    acc = r.acceptance(20000)["A"]
    assert 0.05 < acc < 0.9                           # the box phonates ~11 %
    miss = r.miss_rate(test)["A"]
    assert miss["n_phonating"] == len(test) and miss["miss_rate"] <= 0.05
    d = simulate_dataset(40, vowels=("A",), seed=5, proposal=r, progress="off")
    assert d.n_drawn == {"A": 40} and d.n_proposed["A"] > 40
    assert np.all(r.accept(np.vstack([d.theta, d.rejected]), "A"))
    with pytest.raises(ValueError, match="vowel"):
        r.accept(d.theta, "i")


def test_merged_validation_json_keeps_the_cpu_time(tmp_path):
    """--merge sums the sections' validation_cpu_s (it was overwritten with ~0)."""
    from larynx_env.inverse.report import main
    for k, c in ((1, 12.5), (2, 30.0)):
        (tmp_path / f"p{k}.json").write_text(json.dumps({"validation_cpu_s": c, "blocks": {}, f"s{k}": k}))
    out = tmp_path / "all.json"
    assert main(["--merge", str(tmp_path / "p1.json"), str(tmp_path / "p2.json"), "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["validation_cpu_s"] == pytest.approx(42.5) and d["s1"] == 1 and d["s2"] == 2


@pytest.mark.ray
def test_simulate_dataset_on_a_local_ray_instance():
    """The Ray path gives the same voices as the process pool (same seed), and counts the
    Ray workers' CPU time."""
    pytest.importorskip("ray")
    lines = []
    a = simulate_dataset(60, vowels=("A", "i"), seed=4, chunk=20, progress="off", ray=True, log=lines.append)
    assert lines and lines[0].startswith("ray: local instance")
    b = simulate_dataset(60, vowels=("A", "i"), seed=4, chunk=20, progress="off")
    np.testing.assert_array_equal(a.theta, b.theta)
    np.testing.assert_allclose(a.x, b.x)
    np.testing.assert_array_equal(a.rejected, b.rejected)
    assert a.cpu_s > 0.05
