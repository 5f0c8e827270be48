"""What the kernels compile: one specialisation of each, the parallel one only when used.

The cold start (``scripts/bench_cold.py``) pays for every specialisation a first use
compiles; these tests pin the ones the entry points need, in fresh processes (the
specialisations a dispatcher holds are those compiled or loaded from the cache in that
process).
"""
from __future__ import annotations

import json
import subprocess
import sys

import numba
import numpy as np
import pytest

from larynx_env import layout as L
from larynx_env.physics.record import output_buffer

PROBE = r"""
import json
import numpy as np
import larynx_env
from larynx_env.simulator import Simulator
from larynx_env.physics import kernel, bilateral_kernel
from larynx_env.vector import kernel as vk
from larynx_env.vector import LarynxVectorEnv
act = [0.5, 0.5, 0.0, 0.1, 0.25]
larynx_env.simulate(act, duration=0.02, seed=0)
sim = Simulator("i", seed=0)
sim.reset(act)
sim.run(np.array([act]), np.full(50, 800.0), record=False)
sim.run(np.array([act]), np.full(1, 800.0), record=False)
sim.run(np.array([act]), np.full(1, 800.0), record=True)
larynx_env.simulate({"left": act, "right": act}, duration=0.02, seed=0)
b = Simulator("i", seed=0, bilateral=True)
b.reset(act)
b.run(np.array([act + act]), np.full(30, 800.0), record=False)
v = LarynxVectorEnv("Larynx/PitchTarget-v0", 5, threads=1)
v.reset(seed=0)
for _ in range(3):
    v.step(v.action_space.sample())
print(json.dumps({name: len(f.signatures) for name, f in (
    ("advance", kernel.advance), ("advance_bilateral", bilateral_kernel.advance_bilateral),
    ("advance_block", vk.advance_block), ("parallel", vk._advance_blocks_parallel))}))
"""


def test_output_buffers_have_one_layout():
    """The simulator's output buffers, recording or not, of any length (0, 1, 2, many
    samples), have one numba type (column-major, 'F': one specialisation of each kernel),
    with each signal contiguous and at least the run's samples when recording, fewer
    (the kernels skip them) when not."""
    for n in (0, 1, 2, 441):
        for record in (True, False):
            o = output_buffer(n, L.N_OUT, record)
            assert numba.typeof(o) == numba.typeof(output_buffer(441)), (n, record)
            assert o.strides[0] == o.itemsize                  # each signal contiguous
            assert o.shape[0] >= n if record else o.shape[0] < n or n <= 2


@pytest.mark.slow
def test_each_kernel_compiles_once_and_the_parallel_one_only_when_used():
    """simulate(), Simulator.run with and without recording (1 and many samples), the
    bilateral model and a 5-env vector env on one thread: one specialisation each of the
    symmetric kernel, the bilateral kernel and the block kernel; none of the parallel
    block driver (a process on one thread never compiles it)."""
    res = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True, timeout=1800)
    counts = json.loads(res.stdout.strip().splitlines()[-1])
    assert counts == {"advance": 1, "advance_bilateral": 1, "advance_block": 1, "parallel": 0}


def test_blocks_on_one_thread_equal_the_parallel_blocks():
    """advance_blocks on one numba thread (the blocks run one after the other, no parallel
    driver) and on two (the parallel driver) give the same states, outputs and statuses
    bit for bit, with a block of one env (a lane group of one) among them."""
    from larynx_env.simulator import Simulator
    from larynx_env.vector.kernel import advance_blocks
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 numba threads")
    B, n = 5, 441
    sims = [Simulator("i", seed=b) for b in range(B)]
    rng = np.random.default_rng(0)
    acts = rng.uniform(0.05, 0.9, (B, 5))
    acts[0] = (1.0, 1.0, 0.0, 0.3, 0.3)                    # collides
    for sim, a in zip(sims, acts):
        sim.reset(a)
        sim.run(a[None], np.full(2 * n + 2 * len(sims), 800.0))
    states = np.array([s.state for s in sims])
    states[1, L.N_SAMPLE] += 1                             # another posture phase
    args = (np.array([s.tissue for s in sims]), np.array([s.vf for s in sims]), np.array([s.sub for s in sims]),
            np.array([s.sup for s in sims]), acts[:, None, :], np.full((B, n), 900.0), rng.standard_normal((B, n)),
            np.ones(B, dtype=np.bool_))
    active = np.ones(B, dtype=np.bool_)
    results = []
    prev = numba.get_num_threads()
    try:
        for threads in (1, 2):
            numba.set_num_threads(threads)
            st, out, status = states.copy(), np.zeros((B, L.N_OUT, n)), np.zeros(B, dtype=np.int64)
            advance_blocks(st, *args, out.transpose(0, 2, 1), status, active, 2)   # blocks of 2, 2, 1
            results.append((st, out, status))
    finally:
        numba.set_num_threads(prev)
    (s1, o1, r1), (s2, o2, r2) = results
    assert (r1 == -1).all() and np.array_equal(r1, r2)
    assert np.array_equal(s1, s2) and np.array_equal(o1, o2)
    assert np.isfinite(o1).all() and np.ptp(o1[:, L.OUT_U]) > 0
