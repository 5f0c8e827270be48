"""larynx-env: the muscle-controlled triangular body-cover model of phonation as RL environments.

Physics after Alzamendi et al., "Triangular body-cover model of the vocal folds with
coordinated activation of the five intrinsic laryngeal muscles", as specified in MODEL.md.
"""
from .validation import MUSCLES
from .vocal_tracts import VOWELS
from .posture import posture, PostureResult
from .simulator import SimulationError, Simulator
from .simulate import simulate, SimulationResult


def measures(result, start=None, end=None):
    """Voice measures of a :class:`SimulationResult` (see :func:`larynx_env.measures.measures`)."""
    from .measures import measures as _m
    return _m(result, start=start, end=end)


__version__ = "0.1.0"
__all__ = ["MUSCLES", "VOWELS", "posture", "PostureResult", "simulate", "SimulationResult",
           "Simulator", "SimulationError", "measures"]
