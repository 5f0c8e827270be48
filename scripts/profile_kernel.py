#!/usr/bin/env python
"""Profile of the per-sample loop of the phonation kernel, by ablation, with a floor estimate.

    python scripts/profile_kernel.py [--rounds 20] [--seconds 0.1] [--json F] [--markdown F]
                                     [--update docs/performance.md]

The logic is :mod:`larynx_env.tools.kernel_profile` (also ``python -m
larynx_env.tools.kernel_profile``); ``--update`` replaces the table of docs/performance.md.
"""
from larynx_env.tools.kernel_profile import main

if __name__ == "__main__":
    raise SystemExit(main())
