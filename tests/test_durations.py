"""Durations: a stated upper bound, long runs streamed in chunks (bit for bit the one-call
result, bounded memory), seed validation, and ``larynx-sim``'s one-line errors and exit codes."""
from __future__ import annotations

import importlib
import tracemalloc

import numpy as np
import pytest

import larynx_env
from larynx_env import cli
from larynx_env.layout import N_OUT

S = importlib.import_module("larynx_env.simulate")      # the module (larynx_env.simulate is the function)
A = [0.5, 0.5, 0.0, 0.1, 0.25]
SIGNALS = ("t", "ag", "am", "a_pgo", "ug", "ug_clean", "po", "psub", "psup", "pl", "xu", "xl", "xb", "strain",
           "x02", "p_col", "u_lips")


@pytest.mark.parametrize("duration,memory", [(1e9, "5.33 PiB"), (3600, "20.1 GiB"), (600.5, "3.35 GiB")])
def test_duration_bound_names_duration_and_memory(duration, memory):
    with pytest.raises(ValueError, match=rf"^duration: .* maximum of 600 s; its result would need {memory}"):
        larynx_env.simulate(A, duration=duration)


@pytest.mark.parametrize("seed", ["x", -1, True, 1.5, [1, 2]])
def test_seed_is_validated(seed):
    with pytest.raises(ValueError, match="^seed: expected None, a non-negative integer"):
        larynx_env.simulate(A, duration=0.01, seed=seed)
    with pytest.raises(ValueError, match="^seed:"):
        larynx_env.Simulator(seed=seed)


def _activations(n):
    rows = np.tile(A, (n, 1))
    rows[:, 3] = np.linspace(0.1, 0.4, n)
    return [A, lambda t: [0.5, 0.5, 0.0, 0.1 + 0.5 * t, 0.25], rows]


@pytest.mark.parametrize("kind", [0, 1, 2], ids=["constant", "callable", "per-sample"])
def test_streamed_run_equals_the_one_call_run(monkeypatch, kind):
    d = 0.25
    act = _activations(int(round(d * S.FS)))[kind]
    ps = lambda t: 800.0 + 400.0 * t  # noqa: E731
    one = larynx_env.simulate(act, ps=ps, duration=d, seed=7)
    monkeypatch.setattr(S, "STREAM_CHUNK", 1003)     # not a multiple of the 5-sample posture step
    calls = []
    streamed = larynx_env.simulate(act, ps=ps, duration=d, seed=7, progress=lambda k, n: calls.append((k, n)))
    for name in SIGNALS:
        assert np.array_equal(getattr(one, name), getattr(streamed, name)), name
    assert np.array_equal(one.state, streamed.state)
    if kind:
        assert np.array_equal(one.activation, streamed.activation)
    n = one.t.size
    assert calls[-1] == (n, n) and len(calls) == -(-n // 1003)
    assert all(a[0] < b[0] for a, b in zip(calls, calls[1:]))


def test_streamed_memory_stays_at_the_result_plus_a_chunk(monkeypatch):
    monkeypatch.setattr(S, "STREAM_CHUNK", int(S.FS))           # 1 s chunks
    d = 20.0
    larynx_env.simulate(A, duration=0.01)                        # compile/load outside the measurement
    tracemalloc.start()
    r = larynx_env.simulate(A, ps=800.0, duration=d, seed=0)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    n = int(round(d * S.FS))
    result = S.result_bytes(n)                                   # 16 signals and t
    inputs = 3 * 8 * n                                           # the time axis, the pressure and its ramp
    chunk = S.STREAM_CHUNK * 8 * (N_OUT + 2)                     # one chunk's outputs and noise
    assert r.t.size == n and np.isfinite(r.po).all()
    assert peak <= result + inputs + 2 * chunk, (peak / 2**20, result / 2**20, chunk / 2**20)


@pytest.mark.parametrize("argv,option", [
    (["--duration", "1e9"], "--duration: 1e+09 s is longer than the maximum of 600 s"),
    (["--duration", "3600"], "would need 20.1 GiB"),
    (["--seed", "-3"], "--seed: expected None, a non-negative integer"),
    (["--vowel", "zz"], "--vowel: unknown vowel 'zz'"),
    (["--params", "nope"], "--params: unknown tissue parameter set"),
    (["--ps", "20000"], "--ps: lung pressure must lie in [0, 10000] Pa"),
])
def test_cli_value_errors_are_one_line_with_status_2(argv, option, capsys):
    with pytest.raises(SystemExit) as ei:
        cli.main(argv + ["--no-noise", "--quiet"])
    assert ei.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("larynx-sim: error: ") and option in err, err


def test_cli_any_value_error_and_memory_error(monkeypatch, capsys):
    def bad(*a, **k):
        raise ValueError("measures: something\nspread over lines")
    monkeypatch.setattr(larynx_env, "simulate", bad)
    with pytest.raises(SystemExit) as ei:
        cli.main(["--no-noise"])
    assert ei.value.code == 2 and capsys.readouterr().err == "larynx-sim: error: measures: something spread over lines\n"

    def oom(*a, **k):
        raise MemoryError()
    monkeypatch.setattr(larynx_env, "simulate", oom)
    assert cli.main(["--no-noise", "--duration", "500"]) == 1
    err = capsys.readouterr().err.splitlines()     # the progress start line, then the error
    assert err[-1].startswith("larynx-sim: error: not enough memory for a 500 s run") and len(err) == 2


def test_cli_long_run_reports_progress(monkeypatch, capsys):
    monkeypatch.setattr(S, "STREAM_CHUNK", int(0.1 * S.FS))     # a 0.3 s run counts as long here
    monkeypatch.setattr(cli, "STREAM_CHUNK", S.STREAM_CHUNK)     # (the CLI's own name of it)
    assert cli.main(["--no-noise", "--duration", "0.3", "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "[larynx-sim] start: 0/0 simulated s" in err and "[larynx-sim] done:" in err
