"""Input checking shared by the public API: clear errors naming the parameter and range."""
from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

MUSCLES = ("LCA", "IA", "PCA", "CT", "TA")


def _check_range(a: np.ndarray, name: str) -> np.ndarray:
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: activations must be finite numbers in [0, 1] (got NaN or inf)")
    if np.any(a < 0.0) or np.any(a > 1.0):
        bad = a[(a < 0.0) | (a > 1.0)].ravel()[0]
        raise ValueError(f"{name}: activations must lie in [0, 1] (got {bad:g})")
    return a


def activation_vector(value, name: str = "activation") -> np.ndarray:
    """One activation vector (5,) from 5 numbers in MUSCLES order or a mapping by muscle name."""
    if isinstance(value, Mapping):
        unknown = [k for k in value if k not in MUSCLES]
        if unknown:
            raise ValueError(f"{name}: unknown muscle name(s) {unknown}; valid: {', '.join(MUSCLES)}")
        try:
            a = np.array([float(value.get(m, 0.0)) for m in MUSCLES])
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name}: mapping values must be numbers in [0, 1], got {dict(value)!r}") from exc
    else:
        try:
            a = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name}: expected 5 numbers in [0, 1] in the order {MUSCLES}, a mapping, "
                             f"an (n, 5) array or a callable of time") from exc
        if a.shape != (5,):
            raise ValueError(f"{name}: expected 5 activations in the order {MUSCLES}, got shape {a.shape}")
    return _check_range(a, name)


def activation_schedule(activation, times: np.ndarray, name: str = "activation") -> np.ndarray:
    """Activation rows (len(times), 5), or a single held row (1, 5).

    ``activation`` is 5 numbers, a mapping by muscle name, an array (n, 5) already sampled
    at ``times`` (n == len(times)), or a callable ``f(t) -> 5 numbers or mapping``.
    """
    if callable(activation) and not isinstance(activation, (Mapping, np.ndarray)):
        rows = np.empty((len(times), 5))
        for i, t in enumerate(times):
            rows[i] = activation_vector(activation(float(t)), name=f"{name}(t={t:.6g} s)")
        return rows
    if isinstance(activation, Mapping):
        return activation_vector(activation, name)[None, :]
    try:
        a = np.asarray(activation, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected 5 numbers in [0, 1] in the order {MUSCLES}, a mapping by muscle "
                         f"name, an (n, 5) array or a callable of time; got {activation!r}") from exc
    if a.ndim == 2:
        if a.shape[1] != 5:
            raise ValueError(f"{name}: a time-varying activation must have shape (n, 5) in the order {MUSCLES}, got {a.shape}")
        if a.shape[0] != len(times):
            raise ValueError(f"{name}: expected {len(times)} rows (one per step of the requested duration), got {a.shape[0]}")
        return _check_range(a, name)
    return activation_vector(a, name)[None, :]


def positive_duration(duration, name: str = "duration") -> float:
    try:
        d = float(duration)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a number of seconds > 0, got {duration!r}") from exc
    if not np.isfinite(d) or d <= 0.0:
        raise ValueError(f"{name}: must be a finite number of seconds > 0, got {duration!r}")
    return d


def check_seed(seed, name: str = "seed"):
    """A valid noise seed: None, a non-negative integer, a ``numpy.random.SeedSequence`` or ``Generator``.

    Raises ``ValueError`` naming ``name`` otherwise (bools, floats, strings, negative numbers).
    """
    if seed is None or isinstance(seed, (np.random.Generator, np.random.SeedSequence)):
        return seed
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"{name}: expected None, a non-negative integer or a numpy.random.Generator, "
                         f"got {seed!r}")
    return int(seed)


def pressure_series(ps, times: np.ndarray, name: str = "ps", max_pa: float = 1.0e4) -> np.ndarray:
    """Lung pressure per sample (Pa) from a constant, an array over samples or a callable of time."""
    if callable(ps):
        p = np.array([float(ps(float(t))) for t in times])
    else:
        try:
            arr = np.asarray(ps, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name}: expected a lung pressure in Pa (number, array or callable), got {ps!r}") from exc
        if arr.ndim == 0:
            v = float(arr)
            if math.isfinite(v) and 0.0 <= v <= max_pa:       # a valid constant: no array scans
                return np.full(len(times), v)
            p = np.full(len(times), v)
        elif arr.ndim == 1 and arr.size == len(times):
            p = arr.copy()
        else:
            raise ValueError(f"{name}: expected a number, an array of {len(times)} samples or a callable of time; "
                             f"got shape {arr.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name}: lung pressure must be finite, in [0, {max_pa:g}] Pa")
    if np.any(p < 0.0) or np.any(p > max_pa):
        bad = p[(p < 0) | (p > max_pa)][0]
        raise ValueError(f"{name}: lung pressure must lie in [0, {max_pa:g}] Pa (got {bad:g})")
    return p


def _shape_text(shape) -> str:
    parts = [" or ".join(str(v) for v in d) if isinstance(d, tuple) else str(d) for d in shape]
    return "(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")"


_DTYPES = {t: np.dtype(t) for t in (np.float64, np.bool_, np.int64)}


def kernel_array(x, name: str, shape: tuple, dtype=np.float64, *, inplace: bool = False) -> np.ndarray:
    """``x`` as an array that compiled code may index without further checks.

    Compiled kernels read and write their arrays by index, unchecked: a row of 4 where 5
    are read, or too few rows, reads whatever memory follows. Every entry point passes its
    arrays through here first.

    Parameters
    ----------
    x : array_like
        The argument.
    name : str
        Its parameter name, for the error message.
    shape : tuple
        The expected shape; each entry a size (int), a tuple of allowed sizes, or a name
        (str) for a size that may be anything (e.g. ``("n", 5)``, ``((1, n), 5)``).
    dtype : numpy dtype
        float64 (real numbers: ints and floats are converted, copying only when needed;
        booleans, complex numbers, strings and objects are refused), bool or int64
        (exactly that dtype).
    inplace : bool
        An array the kernel writes into (state, outputs): nothing is converted, it must
        already be a writeable C-contiguous ndarray of ``dtype``.

    Returns
    -------
    numpy.ndarray
        C-contiguous, of ``dtype`` and ``shape`` (``x`` itself when it already is).

    Raises
    ------
    ValueError
        Naming ``name``, the expected shape and dtype, and what was given.
    """
    dtype = _DTYPES.get(dtype) or np.dtype(dtype)
    if type(x) is np.ndarray and x.dtype is dtype and x.ndim == len(shape):
        flags = x.flags
        if flags.c_contiguous and (flags.writeable or not inplace) and _fits(x.shape, shape):
            return x                                         # the common case: nothing to do
    want = f"{name}: expected a C-contiguous {dtype} array of shape {_shape_text(shape)}"
    if inplace:
        if not isinstance(x, np.ndarray):
            raise ValueError(f"{want} (written in place), got {type(x).__name__}")
        if x.dtype != dtype or not x.flags.c_contiguous:
            raise ValueError(f"{want} (written in place), got a{'' if x.flags.c_contiguous else ' non-contiguous'} "
                             f"{x.dtype} array")
        if not x.flags.writeable:
            raise ValueError(f"{want} (written in place), got a read-only array")
        a = x
    else:
        try:
            raw = np.asarray(x)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{want}, got {type(x).__name__}") from exc
        ok = raw.dtype.kind in "fiu" if dtype.kind == "f" else raw.dtype == dtype
        if not ok:
            raise ValueError(f"{want}, got {raw.dtype} values")
        a = np.ascontiguousarray(raw, dtype=dtype)
    if a.ndim != len(shape) or not _fits(a.shape, shape):
        raise ValueError(f"{want}, got shape {a.shape}")
    return a


def _fits(got: tuple, shape: tuple) -> bool:
    for g, d in zip(got, shape):
        if type(d) is int:
            if g != d:
                return False
        elif type(d) is tuple and g not in d:
            return False
    return True
