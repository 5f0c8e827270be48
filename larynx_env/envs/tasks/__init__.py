"""Tasks of the larynx environments: targets, reward terms and episode end."""
from __future__ import annotations

from ...registration import split_versioned, version_options
from .base import RewardTerm, Task, TaskContext
from .hyperfunction import HyperfunctionTask
from .loudness import LoudnessTargetTask, PitchLoudnessTask
from .paralysis import ParalysisCompensationTask
from .pitch import PitchContourTask, PitchTargetTask
from .posture import PostureTask
from .voicing import VoicingGestureTask

#: name -> task class; registered as ``Larynx/<name>-v<N>`` (versions: :data:`larynx_env.registration.VERSIONS`)
TASKS = {t.name: t for t in (PostureTask, PitchTargetTask, LoudnessTargetTask, PitchLoudnessTask,
                             PitchContourTask, HyperfunctionTask, VoicingGestureTask, ParalysisCompensationTask)}


def make_task(name: str, **options) -> Task:
    """Instantiate a task by name with its options (``Config`` fields).

    ``name`` is a task (``"VoicingGesture"``: its ``Config`` defaults, i.e. version 0) or a
    registered version (``"VoicingGesture-v1"``): that version's options, with ``options``
    applied on top of them.
    """
    base, version = split_versioned(name)
    if base not in TASKS:
        raise ValueError(f"task: unknown task {name!r}; valid: {', '.join(TASKS)}")
    return TASKS[base](**{**version_options(base, version), **options})


__all__ = ["TASKS", "make_task", "Task", "TaskContext", "RewardTerm", "PostureTask", "PitchTargetTask",
           "LoudnessTargetTask", "PitchLoudnessTask", "PitchContourTask", "HyperfunctionTask",
           "VoicingGestureTask", "ParalysisCompensationTask"]
