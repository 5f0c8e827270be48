#!/usr/bin/env python
"""Cold start: seconds from an empty numba cache to the first batched env step.

The command line is :mod:`larynx_env.tools.bench_cold` (also ``python -m
larynx_env.tools.bench_cold``)."""
from larynx_env.tools.bench_cold import main

if __name__ == "__main__":
    raise SystemExit(main())
