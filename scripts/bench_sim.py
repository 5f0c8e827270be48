#!/usr/bin/env python
"""Benchmark of the phonation simulator: warm-up, simulate(), Simulator.run, chunks.

    python scripts/bench_sim.py [--out outputs/bench_sim] [--json F] [--quick] [--repeats 5]
                                [--baseline DIR] [--rounds 15]

``--baseline DIR`` measures another checkout side by side (worker processes, interleaved
rounds, wall and CPU time). The logic is :mod:`larynx_env.tools.bench_sim` (also ``python
-m larynx_env.tools.bench_sim``).
"""
from larynx_env.tools.bench_sim import main

if __name__ == "__main__":
    raise SystemExit(main())
