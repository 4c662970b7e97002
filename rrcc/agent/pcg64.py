"""numpy's PCG64 uniforms drawn inside compiled code, bit for bit as numpy draws them.

``Generator.random(out=u)`` on a PCG64 fills ``u`` with ``next_double`` of the bit
generator: ``(next64 >> 11) · 2^-53``, next64 one step of the 128-bit LCG
(``state = state · MULTIPLIER + inc``) and its XSL-RR output (numpy's ``pcg64.h``).
``fill`` makes the same steps on the generator's own state, found through numpy's
public ``bit_generator.ctypes.state_address`` (a ``pcg64_state`` whose first member
points at the 128-bit state and increment), so the Generator goes on from where the
kernel left it, as if it had drawn the numbers itself: checkpoints, ``Agent.save`` and
every later draw see one stream.

The state's layout is numpy's C build's (native ``__uint128_t`` where the compiler has
one, low word first on x86-64 and arm64; a {high, low} struct otherwise), so it is not
assumed: ``address`` checks that the pointer points into the PCG64 object, reads the
state through it and compares with the Generator's
``bit_generator.state`` (public), then draws a few numbers both ways from a copy; on
any difference (another layout, another bit generator, a big-endian machine) it
returns 0 and the caller draws with numpy, the same numbers at numpy's speed.
Written against numpy 2.x (``_pcg64.pyx``, ``pcg64.h``).
"""

from __future__ import annotations

import copy
import sys

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

_MULTIPLIER = (2549297995355413924 << 64) + 4865540595714422341
"""PCG_DEFAULT_MULTIPLIER_128 of numpy's pcg64.h."""


@intrinsic
def _fill(typingctx, state, out):
    """out[:] = the next out.size doubles of the PCG64 at ``state`` (the address of the
    128-bit state, then the 128-bit increment, native integers); the new state stored.
    States k+1 and k+2 step two at a time (s -> s·M² + inc·(M + 1)), two independent
    chains of multiplications instead of one: the same states, twice as many per cycle."""
    if not (isinstance(out, types.Array) and out.ndim == 1 and out.layout == "C" and out.dtype == types.float64):
        return None
    sig = types.void(types.int64, out)

    def codegen(context, builder, signature, args):
        i64, i128, f64 = ir.IntType(64), ir.IntType(128), ir.DoubleType()

        def double(s):  # XSL-RR of state s, then next_double's 53 bits
            folded = builder.xor(builder.trunc(builder.lshr(s, ir.Constant(i128, 64)), i64), builder.trunc(s, i64))
            rotation = builder.trunc(builder.lshr(s, ir.Constant(i128, 122)), i64)
            back = builder.and_(builder.neg(rotation), ir.Constant(i64, 63))
            bits = builder.or_(builder.lshr(folded, rotation), builder.shl(folded, back))
            value = builder.sitofp(builder.lshr(bits, ir.Constant(i64, 11)), f64)  # < 2^53: exact
            return builder.fmul(value, ir.Constant(f64, 1.0 / 9007199254740992.0))

        at = builder.inttoptr(args[0], i128.as_pointer())
        array = context.make_array(signature.args[1])(context, builder, args[1])
        n, data = array.nitems, array.data
        inc = builder.load(builder.gep(at, [ir.Constant(i64, 1)]), align=8)
        twice = builder.mul(inc, ir.Constant(i128, (_MULTIPLIER + 1) % 2**128))
        square = ir.Constant(i128, _MULTIPLIER * _MULTIPLIER % 2**128)
        start = builder.load(at, align=8)
        first = builder.add(builder.mul(start, ir.Constant(i128, _MULTIPLIER)), inc)
        odd = cgutils.alloca_once_value(builder, first)  # states 1, 3, 5, ... (registers after mem2reg)
        even = cgutils.alloca_once_value(builder, builder.add(builder.mul(first, ir.Constant(i128, _MULTIPLIER)), inc))
        last = cgutils.alloca_once_value(builder, start)
        pairs = builder.lshr(n, ir.Constant(n.type, 1))
        with cgutils.for_range(builder, pairs) as loop:
            a, b = builder.load(odd), builder.load(even)
            index = builder.shl(loop.index, ir.Constant(loop.index.type, 1))
            builder.store(double(a), builder.gep(data, [index]))
            builder.store(double(b), builder.gep(data, [builder.add(index, ir.Constant(index.type, 1))]))
            builder.store(b, last)
            builder.store(builder.add(builder.mul(a, square), twice), odd)
            builder.store(builder.add(builder.mul(b, square), twice), even)
        with builder.if_then(builder.trunc(n, ir.IntType(1))):  # n odd: one more, from the odd chain
            a = builder.load(odd)
            builder.store(double(a), builder.gep(data, [builder.sub(n, ir.Constant(n.type, 1))]))
            builder.store(a, last)
        builder.store(builder.load(last), at, align=8)
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _word(typingctx, address):
    """The uint64 at ``address``."""
    sig = types.uint64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.load(builder.inttoptr(args[0], ir.IntType(64).as_pointer()), align=8)

    return sig, codegen


@numba.njit(cache=True)
def fill(state: int, out: np.ndarray) -> None:
    """out[:] = the next ``out.size`` doubles (``out`` float64, contiguous) of the PCG64
    whose 128-bit state is at ``state`` (from ``address``), as ``Generator.random(out=out)``
    gives them."""
    _fill(state, out)


@numba.njit(cache=True)
def _word_at(at: int) -> int:
    """The uint64 at ``at``."""
    return _word(at)


@numba.njit(cache=True)
def _words(at: int) -> tuple[int, int, int, int]:
    """The four uint64 words from ``at`` on."""
    return _word(at), _word(at + 8), _word(at + 16), _word(at + 24)


def _state_of(bits: np.random.PCG64) -> int:
    """The address that ``pcg64_state.pcg_state`` holds, 0 unless it and the pointer
    itself lie in the PCG64 object, where both structs live (_pcg64.pyx): an address
    outside it is another layout, and is not read."""
    start, end = id(bits), id(bits) + bits.__sizeof__()
    if not start <= bits.ctypes.state_address <= end - 8:
        return 0
    state = int(_word_at(bits.ctypes.state_address))
    return state if start <= state <= end - 32 else 0


def address(rng: np.random.Generator) -> int:
    """The address of ``rng``'s 128-bit PCG64 state for ``fill``, or 0 if ``fill``
    cannot draw its numbers (not a PCG64, or a layout other than the one ``fill``
    reads: see above). Reads memory only; the checked draws come from a copy."""
    bits = rng.bit_generator
    if type(bits) is not np.random.PCG64 or sys.byteorder != "little":
        return 0
    state = _state_of(bits)
    if state == 0:
        return 0
    expected = bits.state["state"]
    mask = (1 << 64) - 1
    words = [int(w) for w in _words(state)]
    if words != [expected["state"] & mask, expected["state"] >> 64, expected["inc"] & mask, expected["inc"] >> 64]:
        return 0
    twin = copy.deepcopy(rng)
    twin_state, drawn = _state_of(twin.bit_generator), np.empty(64)
    if twin_state == 0:
        return 0
    fill(twin_state, drawn)
    return state if drawn.tobytes() == copy.deepcopy(rng).random(64).tobytes() else 0
