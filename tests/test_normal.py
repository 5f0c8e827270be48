"""The compiled standard-normal draws (larynx_env.physics.normal) against NumPy's, bit for bit."""
import numpy as np
import pytest

from larynx_env.physics import normal as N


def _same_state(g1, g2):
    a, b = g1.bit_generator.state, g2.bit_generator.state
    return a["bit_generator"] == b["bit_generator"] and all(
        np.array_equal(np.asarray(a["state"][k]), np.asarray(b["state"][k])) for k in a["state"])


def _pair(seed):
    return np.random.default_rng(seed), np.random.default_rng(seed)


def test_compiled_draws_active():
    # the default installation (NumPy's PCG64 layout) must pass the self-check; were it to
    # fail, every draw would still be NumPy's, but the speed-up of docs/performance.md gone
    assert N.compiled_draws()


@pytest.mark.parametrize("seed, n", [(0, 1), (1, 2), (3, 441), (12345, 10_000), (2**40 + 7, 300_000)])
def test_bit_exact_and_state(seed, n):
    g1, g2 = _pair(seed)
    a = N.standard_normal_into(g1, np.empty(n))
    b = g2.standard_normal(n)
    assert np.array_equal(a, b)
    assert np.array_equal(np.signbit(a), np.signbit(b))
    # the generator continues as if NumPy had drawn: the same state, the same next numbers
    assert g1.bit_generator.state == g2.bit_generator.state
    assert np.array_equal(g1.standard_normal(5), g2.standard_normal(5))
    assert g1.random() == g2.random()


def test_tails_covered():
    # 300k draws visit the ziggurat's rare branches: the tail beyond r = 3.6541 (layer 0)
    # and the wedges; the draws above must then have included values past r
    g1, g2 = _pair(99)
    a = N.standard_normal_into(g1, np.empty(400_000))
    assert np.abs(a).max() > N._NOR_R
    assert np.array_equal(a, g2.standard_normal(400_000))


def test_interleaved_with_numpy():
    # compiled and NumPy draws from one generator, in turn: the same stream as NumPy alone
    g1, g2 = _pair(5)
    parts = []
    for k in (7, 441, 1, 33):
        parts.append(N.standard_normal_into(g1, np.empty(k)))
        parts.append(g1.standard_normal(k))
        parts.append(g1.uniform(size=3))
    ref = []
    for k in (7, 441, 1, 33):
        ref.append(g2.standard_normal(k))
        ref.append(g2.standard_normal(k))
        ref.append(g2.uniform(size=3))
    assert all(np.array_equal(x, y) for x, y in zip(parts, ref))


def test_other_bit_generator_by_numpy():
    g1 = np.random.Generator(np.random.MT19937(4))
    g2 = np.random.Generator(np.random.MT19937(4))
    assert N.state_address(g1) == 0
    assert np.array_equal(N.standard_normal_into(g1, np.empty(100)), g2.standard_normal(100))


def test_non_contiguous_out_by_numpy():
    g1, g2 = _pair(8)
    out = np.zeros((50, 2))[:, 0]
    N.standard_normal_into(g1, out)
    assert np.array_equal(out, g2.standard_normal(50))


def test_rows_modes():
    # fill_rows, what the vector env draws its rows with: ROW_DRAW rows from each state,
    # ROW_ZERO rows zeroed, ROW_SKIP rows (the vector env's NumPy rows) left alone
    B, n = 6, 441
    rngs = [np.random.default_rng(i) for i in range(B)]
    ref = [np.random.default_rng(i) for i in range(B)]
    addresses = np.array([N.state_address(g) for g in rngs], dtype=np.uint64)
    assert np.all(addresses != 0)
    mode = np.array([N.ROW_DRAW, N.ROW_ZERO, N.ROW_SKIP, N.ROW_DRAW, N.ROW_SKIP, N.ROW_DRAW], dtype=np.int8)
    out = np.full((B, n), 7.0)
    N.fill_rows(addresses, mode, out)
    for b in range(B):
        if mode[b] == N.ROW_DRAW:
            assert np.array_equal(out[b], ref[b].standard_normal(n)), b
        elif mode[b] == N.ROW_ZERO:
            assert np.all(out[b] == 0.0)
        else:
            assert np.all(out[b] == 7.0)
        # rows not drawn leave their generators alone
        assert _same_state(rngs[b], ref[b]), b


def test_fallback_when_check_fails(monkeypatch):
    # a NumPy whose state layout differs fails the self-check: every draw is then NumPy's
    monkeypatch.setattr(N, "_checked", False)
    g1, g2 = _pair(3)
    assert N.state_address(g1) == 0
    assert np.array_equal(N.standard_normal_into(g1, np.empty(64)), g2.standard_normal(64))


def test_self_check_detects_a_wrong_stream(monkeypatch):
    # the self-check is what guards the fallback: a compiled stream that differs from
    # NumPy's (here: the wedge test's table shifted) must make it fail
    monkeypatch.setattr(N, "_fill", lambda address, out: out.__setitem__(slice(None), 0.0))
    assert not N._self_check()


def test_compiled_loop_itself():
    # the compiled loop directly (standard_normal_into would fall back to NumPy were it wrong)
    g1, g2 = _pair(2026)
    a = np.empty(250_000)
    N._fill(N._address(g1), a)
    assert np.array_equal(a, g2.standard_normal(a.size))
    assert _same_state(g1, g2)


def test_shared_generator_across_threads():
    # one generator drawn from by several threads at once: each call's draws are one
    # contiguous piece of the generator's stream (the bit generator's lock is held, as
    # NumPy holds it), and together the pieces are the stream's first k * n draws
    import threading
    n, calls, nthreads = 100_000, 8, 4
    g = np.random.default_rng(31)
    pieces = [[] for _ in range(nthreads)]

    def work(j):
        for _ in range(calls):
            pieces[j].append(N.standard_normal_into(g, np.empty(n)).copy())
    threads = [threading.Thread(target=work, args=(j,)) for j in range(nthreads)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    stream = np.random.default_rng(31).standard_normal(n * calls * nthreads).reshape(-1, n)
    index = {row[:4].tobytes(): k for k, row in enumerate(stream)}
    found = sorted(index[p[:4].tobytes()] for ps in pieces for p in ps)
    assert found == list(range(calls * nthreads))
    for ps in pieces:
        for p in ps:
            assert np.array_equal(p, stream[index[p[:4].tobytes()]])


def test_state_address_from_capsule():
    # the state address read from the generator's capsule is the one NumPy's ctypes interface gives
    for seed in (0, 5, 2**50):
        g = np.random.default_rng(seed)
        assert N._capsule_address(g.bit_generator) == int(g.bit_generator.ctypes.state_address)
        assert N.state_address(g) == int(g.bit_generator.ctypes.state_address)
