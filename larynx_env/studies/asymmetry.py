"""Studies of the bilateral larynx of the kind of Parra et al. (2024): one-sided TA and CT
sweeps and unilateral lesions, with f0, SPL, glottal closure and left-right asymmetry per
case. :mod:`.asymmetry_maps` (``scripts/asymmetry.py``) is the command line over this module.

A case is one bilateral :func:`larynx_env.simulate` run (noise off by default) analysed over
its last 200 ms by :func:`larynx_env.voice_measures` (which adds the asymmetry measures for
bilateral runs) plus the closure and posture of each side.
"""
from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from ..presets import ACTIVATION_SETS, get_lesion
from ..simulate import simulate
from ..simulator import SimulationError
from ..validation import MUSCLES

__all__ = ["AsymmetryCase", "CASE_COLUMNS", "run_case", "run_cases", "side_sweep", "lesion_cases", "case_table"]

#: measures of a case, in the order of the CSV columns after the case's parameters
CASE_COLUMNS = ("f0", "periodic", "spl", "dc_flow", "ac_flow", "oq", "closed_fraction", "am_min_mm2",
                "phase_lr", "amplitude_ratio_lr", "asp", "asa", "n_cycles_asym",
                "strain_left_pct", "strain_right_pct", "x02_left_mm", "x02_right_mm", "error")


@dataclass(frozen=True)
class AsymmetryCase:
    """One bilateral run: each side's activation (LCA, IA, PCA, CT, TA), an optional lesion
    (a name of :data:`larynx_env.presets.LESIONS`), lung pressure (Pa), vowel, duration (s)
    and model variant. ``label`` names the case in tables."""

    left: tuple
    right: tuple
    lesion: str | None = None
    ps: float = 800.0
    vowel: str = "A"
    duration: float = 0.6
    model: str = "tbcm"
    label: str = ""
    params: dict = field(default_factory=dict, compare=False)

    def row(self) -> dict:
        """The case's parameters as CSV columns."""
        d = {"label": self.label, "lesion": self.lesion or "", "ps": self.ps, "vowel": self.vowel,
             "duration": self.duration, "model": self.model}
        for side in ("left", "right"):
            for m, a in zip(MUSCLES, getattr(self, side)):
                d[f"{side}_{m}"] = float(a)
        d.update(self.params)
        return d


def run_case(case: AsymmetryCase) -> dict:
    """Simulate one case; returns its parameters and measures (:data:`CASE_COLUMNS`).

    A numerical blow-up is recorded in ``error`` (the measures are NaN), not raised."""
    row = case.row()
    try:
        r = simulate({"left": list(case.left), "right": list(case.right)}, ps=case.ps, vowel=case.vowel,
                     duration=case.duration, noise=False, model=case.model, lesion=case.lesion)
    except SimulationError as exc:
        row.update({k: math.nan for k in CASE_COLUMNS})
        row["error"] = str(exc)
        return row
    m = r.measures()
    seg = r.t > r.t[-1] - 0.2
    row.update({k: m[k] for k in ("f0", "periodic", "spl", "dc_flow", "ac_flow", "oq", "phase_lr",
                                  "amplitude_ratio_lr", "asp", "asa", "n_cycles_asym")})
    row["closed_fraction"] = float(np.mean(r.am[seg] <= 0.0))
    row["am_min_mm2"] = float(np.min(r.am[seg]) * 1e6)
    for side in ("left", "right"):
        row[f"strain_{side}_pct"] = float(100 * getattr(r, f"strain_{side}")[-1])
        row[f"x02_{side}_mm"] = float(1e3 * getattr(r, f"x02_{side}")[-1])
    row["error"] = ""
    return row


def run_cases(cases, workers: int = 1, progress=None) -> list[dict]:
    """Run ``cases`` (in worker processes when ``workers > 1``), in order.

    ``progress`` is an optional callable wrapping the iterator of results (e.g. ``tqdm``)."""
    cases = list(cases)
    wrap = progress or (lambda it, **kw: it)
    if workers > 1 and len(cases) > 1:
        with ProcessPoolExecutor(max_workers=workers) as ex:
            return list(wrap(ex.map(run_case, cases), total=len(cases)))
    return [run_case(c) for c in wrap(cases, total=len(cases))]


def _base(base) -> tuple:
    return tuple(float(x) for x in (ACTIVATION_SETS[base] if isinstance(base, str) else base))


def side_sweep(muscle: str, values, base="I", **kw) -> list[AsymmetryCase]:
    """Cases of ``muscle`` on the left against ``muscle`` on the right over ``values``
    (all pairs), the other muscles at ``base`` (an activation set name or 5 numbers)."""
    if muscle not in MUSCLES:
        raise ValueError(f"muscle: expected one of {MUSCLES}, got {muscle!r}")
    i = MUSCLES.index(muscle)
    b = _base(base)
    cases = []
    for vl in values:
        for vr in values:
            left, right = list(b), list(b)
            left[i], right[i] = float(vl), float(vr)
            cases.append(AsymmetryCase(tuple(left), tuple(right),
                                       label=f"{muscle} L={vl:g} R={vr:g}",
                                       params={"sweep": muscle, "value_left": float(vl), "value_right": float(vr)},
                                       **kw))
    return cases


def lesion_cases(names, base="I", **kw) -> list[AsymmetryCase]:
    """One case per lesion name (``None`` or ``"none"`` = intact), both sides at ``base``."""
    b = _base(base)
    out = []
    for name in names:
        les = None if name in (None, "none") else name
        get_lesion(les)                                  # validate early, naming the lesion
        out.append(AsymmetryCase(b, b, lesion=les, label=les or "intact", params={"sweep": "lesion"}, **kw))
    return out


def case_table(rows: list[dict]) -> list[dict]:
    """Rows with a stable column order: parameters first, then :data:`CASE_COLUMNS`."""
    first = [k for k in rows[0] if k not in CASE_COLUMNS] if rows else []
    return [{**{k: r.get(k, "") for k in first}, **{k: r.get(k, "") for k in CASE_COLUMNS}} for r in rows]
