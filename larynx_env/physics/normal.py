"""The aspiration noise's standard-normal draws (N1), compiled: NumPy's stream, 3.5x faster.

The noise of every simulator is ``Generator.standard_normal`` of its own generator, and a
seed must keep giving the same stream. NumPy draws one normal in ~11 ns on the machines
of docs/performance.md; the compiled loop here draws the same numbers, bit for bit, in
~3 ns, and a batch of generators in parallel (one per vector env, numba threads).

It is NumPy's algorithm for the default bit generator, on the state that its public
C-level interface points at (``bit_generator.capsule``'s ``bitgen_t``, the address that
``bit_generator.ctypes.state_address`` also gives): the PCG64 step (the 128-bit LCG with
the XSL-RR output) and the 256-level ziggurat of ``random_standard_normal`` (its tables are
numba's copy of NumPy's). The state is read from and written back to the generator, so
the generator continues exactly as if NumPy had drawn. Other bit generators (a
``Generator(MT19937(...))`` passed as ``seed``) are drawn by NumPy. A self-check on first
use compares both on a few seeds (rare ziggurat branches included) and falls back to
NumPy for good if they differ (e.g. a future NumPy with another state layout, or a
build without 128-bit integers, MSVC's, which stores the state's halves high first).

:func:`standard_normal_into` holds the bit generator's lock while it draws, as NumPy
does. :func:`fill_rows` takes no locks: each generator there must not be drawn from by
another thread at the same time (the vector env's generators are its envs' own).
"""
from __future__ import annotations

import ctypes

import numpy as np
from llvmlite import ir
from numba import njit, prange, types
from numba.extending import intrinsic

try:                                     # numba's copy of NumPy's ziggurat_constants.h
    from numba.np.random._constants import fi_double, ki_double, wi_double, ziggurat_nor_inv_r, ziggurat_nor_r
except ImportError:                      # pragma: no cover - another numba layout: NumPy draws
    _TABLES = None
else:
    _TABLES = (np.asarray(ki_double, dtype=np.uint64), np.asarray(wi_double, dtype=np.float64),
               np.asarray(fi_double, dtype=np.float64))

__all__ = ["standard_normal_into", "state_address", "compiled_draws", "compile_calls",
           "fill_rows", "ROW_ZERO", "ROW_DRAW", "ROW_SKIP"]

# PCG_DEFAULT_MULTIPLIER_128 of NumPy's pcg64.h
_MULT = (2549297995355413924 << 64) | 4865540595714422341
_U53 = 1.0 / 9007199254740992.0          # next_double: (next_uint64 >> 11) * 2**-53
if _TABLES is not None:
    _KI, _WI, _FI = _TABLES
    _NOR_R, _NOR_INV_R = float(ziggurat_nor_r), float(ziggurat_nor_inv_r)
else:                                    # pragma: no cover
    _KI, _WI, _FI = np.zeros(256, np.uint64), np.zeros(256), np.zeros(256)
    _NOR_R = _NOR_INV_R = 0.0
_SIGN = np.array([1.0, -1.0])            # the sign bit as a factor (a branch here mispredicts half the time)


@intrinsic
def _u64_ptr(typingctx, addr):
    """The address ``addr`` (uint64) as a pointer to uint64."""
    sig = types.CPointer(types.uint64)(types.uint64)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.uint64)))
    return sig, codegen


@intrinsic
def _lcg128(typingctx, lo, hi, inc_lo, inc_hi):
    """One step of the 128-bit LCG: ``state * MULT + inc`` mod 2**128, as (lo, hi) halves."""
    sig = types.UniTuple(types.uint64, 2)(types.uint64, types.uint64, types.uint64, types.uint64)

    def codegen(context, builder, signature, args):
        i128, i64 = ir.IntType(128), ir.IntType(64)

        def join(low, high):
            return builder.or_(builder.shl(builder.zext(high, i128), ir.Constant(i128, 64)), builder.zext(low, i128))
        s = builder.add(builder.mul(join(args[0], args[1]), ir.Constant(i128, _MULT)), join(args[2], args[3]))
        new_lo = builder.trunc(s, i64)
        new_hi = builder.trunc(builder.lshr(s, ir.Constant(i128, 64)), i64)
        return context.make_tuple(builder, signature.return_type, (new_lo, new_hi))
    return sig, codegen


@njit(inline="always")
def _next64(lo, hi, inc_lo, inc_hi):
    """PCG64's next uint64 (step, then the XSL-RR output of the new state) and the new state."""
    lo, hi = _lcg128(lo, hi, inc_lo, inc_hi)
    x = hi ^ lo
    rot = hi >> np.uint64(58)
    return (x >> rot) | (x << ((np.uint64(64) - rot) & np.uint64(63))), lo, hi


@njit(cache=True, nogil=True, error_model="numpy")
def _ziggurat_edge(idx, x, rabs, lo, hi, inc_lo, inc_hi):
    """The ziggurat's rare branch (~0.7 % of draws): ``(accepted, x, lo, hi)``.

    Layer 0: a draw from the tail beyond ``r`` (two uniforms per try); other layers: the
    wedge test against exp(-x^2 / 2). As NumPy's ``random_standard_normal``.
    """
    if idx == 0:
        while True:
            r1, lo, hi = _next64(lo, hi, inc_lo, inc_hi)
            r2, lo, hi = _next64(lo, hi, inc_lo, inc_hi)
            xx = -_NOR_INV_R * np.log1p(-((r1 >> np.uint64(11)) * _U53))
            yy = -np.log1p(-((r2 >> np.uint64(11)) * _U53))
            if yy + yy > xx * xx:
                x = -(_NOR_R + xx) if (rabs >> np.uint64(8)) & np.uint64(1) else _NOR_R + xx
                return True, x, lo, hi
    r1, lo, hi = _next64(lo, hi, inc_lo, inc_hi)
    accepted = (_FI[idx - 1] - _FI[idx]) * ((r1 >> np.uint64(11)) * _U53) + _FI[idx] < np.exp(-0.5 * x * x)
    return accepted, x, lo, hi


@njit(cache=True, nogil=True, error_model="numpy")
def _fill(address, out):
    """``out[:]`` = the next ``len(out)`` standard normals of the PCG64 state at ``address``
    (NumPy's ``pcg64_state``: a pointer to the 128-bit state and increment), which advances."""
    sp = _u64_ptr(_u64_ptr(address)[0])          # state lo, hi, increment lo, hi
    lo, hi, inc_lo, inc_hi = sp[0], sp[1], sp[2], sp[3]
    for i in range(out.shape[0]):
        while True:
            r, lo, hi = _next64(lo, hi, inc_lo, inc_hi)
            idx = r & np.uint64(0xff)
            r >>= np.uint64(8)
            rabs = (r >> np.uint64(1)) & np.uint64(0x000fffffffffffff)
            x = np.float64(np.int64(rabs)) * _WI[idx] * _SIGN[r & np.uint64(1)]
            if rabs < _KI[idx]:                  # ~99.3 % of draws
                break
            accepted, x, lo, hi = _ziggurat_edge(idx, x, rabs, lo, hi, inc_lo, inc_hi)
            if accepted:
                break
        out[i] = x
    sp[0] = lo
    sp[1] = hi


#: what :func:`fill_rows` does with a row
ROW_ZERO, ROW_DRAW, ROW_SKIP = 0, 1, 2


@njit(cache=True, parallel=True, error_model="numpy")
def fill_rows(addresses, mode, out):
    """Rows of ``out`` in parallel: ``mode[b]`` ROW_DRAW: drawn from the state at
    ``addresses[b]``; ROW_ZERO: zeroed; ROW_SKIP: left alone."""
    for b in prange(out.shape[0]):
        if mode[b] == ROW_DRAW:
            _fill(addresses[b], out[b])
        elif mode[b] == ROW_ZERO:
            out[b, :] = 0.0


def compile_calls() -> list:
    """``(dispatcher, args)`` of :func:`fill_rows` and its single-generator form, with
    arguments of the types the envs pass (to compile them ahead, e.g. in
    :mod:`larynx_env.vector.precompile`)."""
    return [(_fill, (np.uint64(1), np.zeros(1))),
            (fill_rows, (np.zeros(1, dtype=np.uint64), np.zeros(1, dtype=np.int8), np.zeros((1, 1))))]


_checked: bool | None = None


def compiled_draws() -> bool:
    """Whether the compiled draws are in use (they match NumPy's on this installation)."""
    global _checked
    if _checked is None:
        _checked = _TABLES is not None and _self_check()
    return _checked


def _self_check() -> bool:
    """The compiled draws against NumPy's on a few seeds and lengths (tail draws included)."""
    for seed, n in ((0, 1), (1, 441), (2, 200_000), (2**63 - 5, 3)):
        g1, g2 = np.random.default_rng(seed), np.random.default_rng(seed)
        a = np.empty(n)
        _fill(np.uint64(_address(g1)), a)          # uint64, as fill_rows passes it: one specialisation
        b = g2.standard_normal(n)
        if not (np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b))
                and g1.bit_generator.state == g2.bit_generator.state):
            return False
    return True


_capsule_pointer = ctypes.pythonapi.PyCapsule_GetPointer
_capsule_pointer.restype = ctypes.c_void_p
_capsule_pointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
_from_capsule: bool | None = None


def _address(rng: np.random.Generator) -> int:
    """The bit generator's state address: the first field of its ``bitgen_t`` (read from the
    generator's capsule: ~1 us, where building ``bit_generator.ctypes`` the first time for a
    generator costs ~10 us), or ``ctypes.state_address`` if the two ever disagree."""
    global _from_capsule
    bg = rng.bit_generator
    if _from_capsule is None:
        try:
            probe = np.random.default_rng(0).bit_generator
            _from_capsule = _capsule_address(probe) == int(probe.ctypes.state_address)
        except (AttributeError, ValueError, TypeError, OSError):    # pragma: no cover
            _from_capsule = False
    if _from_capsule:
        return _capsule_address(bg)
    return int(bg.ctypes.state_address)                            # pragma: no cover


def _capsule_address(bg) -> int:
    return ctypes.c_void_p.from_address(_capsule_pointer(bg.capsule, b"BitGenerator")).value or 0


def state_address(rng: np.random.Generator) -> int:
    """The address of ``rng``'s PCG64 state for the compiled draws, or 0 when NumPy must draw
    (another bit generator, or the compiled draws are off). Valid while ``rng`` lives."""
    if type(rng.bit_generator) is not np.random.PCG64 or not compiled_draws():
        return 0
    return _address(rng)


def standard_normal_into(rng: np.random.Generator, out: np.ndarray) -> np.ndarray:
    """``out[...]`` = ``rng.standard_normal(out.shape)``, compiled where possible (a PCG64
    generator, a 1-D C-contiguous float64 ``out``). Returns ``out``."""
    address = state_address(rng)
    if address and out.ndim == 1 and out.dtype == np.float64 and out.flags.c_contiguous:
        with rng.bit_generator.lock:
            _fill(np.uint64(address), out)
    else:
        out[...] = rng.standard_normal(out.shape)
    return out
