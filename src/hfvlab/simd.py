"""Vector (SIMD) arithmetic for the compiled kernel, written as LLVM IR for Numba intrinsics.

The compiled closed loop spends most of its time in a few transcendental functions and short
reductions; a call to the C library cannot use SIMD instructions, and Numba's auto-vectoriser leaves
the readable loops scalar. This module builds vectors of :data:`LANES` float64 and the operations the
kernel needs on them: exp (Cody-Waite reduction, degree-13 Taylor polynomial by Estrin's scheme),
sin and cos (reduction by pi/2 in three parts, Taylor polynomials on |r| <= pi/4), pairwise sums and
maxima. Each is within a few ulp of the C library's (tested through the kernel's blocks in
:mod:`hfvlab.control.blocks.lanes`). Compiled code only.

The vectors are portable LLVM IR: a machine with other vector widths gets them split or widened by
the compiler.
"""

from __future__ import annotations

import math
from typing import Any

from llvmlite import ir
from numba.core import cgutils

LANES = 4
"""float64 per vector: 256 bits (AVX2; wider registers lower the clock of some CPUs)."""
EXP_FLOOR = -700.0
"""Below this exponent the vector exp returns 0 (exp(-700) < 1e-304)."""

_LOG2E = 1.4426950408889634  # 1 / ln 2
_LN2_HI = 6.93147180369123816490e-01  # ln 2 split as in fdlibm: n * _LN2_HI is exact for |n| < 2^21
_LN2_LO = 1.90821492927058770002e-10
_ROUND = 6755399441055744.0  # 1.5 * 2^52: (y + _ROUND) - _ROUND rounds y to the nearest integer
_TAYLOR = [1.0 / math.factorial(k) for k in range(14)]
_EXP_CAP = 1000.0  # exponents above are clamped (exp overflows to inf from 709.78 on anyway)
_TWO_OVER_PI = 0.6366197723675814
_PIO2 = (1.5707963267948966, 6.123233995736766e-17, -1.4973849048591698e-33)  # pi/2 = sum, each a double
_SIN = [(-1.0) ** k / math.factorial(2 * k + 1) for k in range(9)]  # sin r = r sum_k _SIN[k] r^2k
_COS = [(-1.0) ** k / math.factorial(2 * k) for k in range(9)]  # cos r = sum_k _COS[k] r^2k

I32 = ir.IntType(32)
I64 = ir.IntType(64)
VF = ir.VectorType(ir.DoubleType(), LANES)
VI = ir.VectorType(I64, LANES)
VB = ir.VectorType(ir.IntType(1), LANES)


def splat(builder: Any, value: Any, vty: Any) -> Any:
    """A vector of type ``vty`` with ``value`` in every lane."""
    undef = ir.Constant(vty, ir.Undefined)
    v = builder.insert_element(undef, value, ir.Constant(I32, 0))
    return builder.shuffle_vector(v, undef, ir.Constant(ir.VectorType(I32, LANES), [0] * LANES))


def const(vty: Any, value: float) -> Any:
    """A constant vector of type ``vty`` with ``value`` in every lane."""
    return ir.Constant(vty, [value] * LANES)


def fma(builder: Any, a: Any, b: Any, c: Any) -> Any:
    """a * b + c, rounded once."""
    fnty = ir.FunctionType(VF, [VF, VF, VF])
    return builder.call(cgutils.get_or_insert_function(builder.module, fnty, f"llvm.fma.v{LANES}f64"), [a, b, c])


def estrin(builder: Any, r: Any, coef: list[float]) -> Any:
    """sum_k coef[k] r^k by Estrin's scheme: pairs, then pairs of pairs with r^2, r^4, ..."""
    terms = [const(VF, c) for c in coef]
    power = r
    while len(terms) > 1:
        if len(terms) % 2:
            terms.append(const(VF, 0.0))
        terms = [fma(builder, terms[k + 1], power, terms[k]) for k in range(0, len(terms), 2)]
        if len(terms) > 1:
            power = builder.fmul(power, power)
    return terms[0]


def _halves(builder: Any, v: Any, width: int) -> tuple[Any, Any]:
    mask = ir.VectorType(I32, width)
    lo = builder.shuffle_vector(v, v, ir.Constant(mask, list(range(width))))
    hi = builder.shuffle_vector(v, v, ir.Constant(mask, list(range(width, 2 * width))))
    return lo, hi


def vmax(builder: Any, a: Any, b: Any) -> Any:
    """Lane-wise ``a if a > b else b`` (the readable forms' maximum)."""
    return builder.select(builder.fcmp_ordered(">", a, b), a, b)


def reduce_lanes(builder: Any, v: Any, op: str) -> Any:
    """Pairwise maximum (``op="max"``, :func:`vmax`) or sum of the lanes of ``v``."""
    width = LANES
    while width > 1:
        width //= 2
        a, b = _halves(builder, v, width)
        v = vmax(builder, a, b) if op == "max" else builder.fadd(a, b)
    return builder.extract_element(v, ir.Constant(I32, 0))


def element_ptr(context: Any, builder: Any, aryty: Any, aryval: Any, inds: list[Any]) -> Any:
    """Pointer to the element ``inds`` of a Numba array (no bounds check)."""
    ary = context.make_array(aryty)(context, builder, aryval)
    return cgutils.get_item_pointer(context, builder, aryty, ary, inds)


def vector_ptr(context: Any, builder: Any, aryty: Any, aryval: Any, inds: list[Any]) -> Any:
    """Pointer to LANES consecutive float64 from the element ``inds`` of a C-contiguous array."""
    return builder.bitcast(element_ptr(context, builder, aryty, aryval, inds), VF.as_pointer())


def _exp_reduced(builder: Any, x: Any) -> tuple[Any, Any]:
    """(n, e^r) with x = n ln 2 + r, |r| <= ln 2 / 2: Cody-Waite reduction, degree-13 Taylor polynomial."""
    n = builder.fsub(fma(builder, x, const(VF, _LOG2E), const(VF, _ROUND)), const(VF, _ROUND))
    r = fma(builder, builder.fneg(n), const(VF, _LN2_HI), x)
    r = fma(builder, builder.fneg(n), const(VF, _LN2_LO), r)
    return n, estrin(builder, r, _TAYLOR)


def exp_vector(builder: Any, x: Any) -> Any:
    """exp of every lane: 0 below EXP_FLOOR, inf above 709.78, NaN for NaN (Cody-Waite, degree-13 Taylor)."""
    ok = builder.fcmp_ordered(">=", x, const(VF, EXP_FLOOR))
    xc = builder.select(ok, x, const(VF, EXP_FLOOR))
    xc = builder.select(builder.fcmp_ordered(">", xc, const(VF, _EXP_CAP)), const(VF, _EXP_CAP), xc)
    n, q = _exp_reduced(builder, xc)
    ni = builder.fptosi(n, VI)
    half = builder.ashr(ni, const(VI, 1))  # 2^n as 2^half 2^(n - half): both normal for n in [-1010, 1443]
    bias = const(VI, 1023)
    s1 = builder.bitcast(builder.shl(builder.add(half, bias), const(VI, 52)), VF)
    s2 = builder.bitcast(builder.shl(builder.add(builder.sub(ni, half), bias), const(VI, 52)), VF)
    y = builder.select(ok, builder.fmul(builder.fmul(q, s1), s2), const(VF, 0.0))
    return builder.select(builder.fcmp_unordered("uno", x, x), x, y)


def sincos_vector(builder: Any, y: Any) -> tuple[Any, Any]:
    """(sin y, cos y) of every lane: y = n pi/2 + r (pi/2 in three parts), Taylor polynomials on |r| <= pi/4.

    Accurate to a few ulp for |y| up to ~1e5 (the kernel's arguments 2^i omega stay below 16 x 26).
    """
    n = builder.fsub(fma(builder, y, const(VF, _TWO_OVER_PI), const(VF, _ROUND)), const(VF, _ROUND))
    r = y
    for part in _PIO2:
        r = fma(builder, builder.fneg(n), const(VF, part), r)
    r2 = builder.fmul(r, r)
    sin_r = builder.fmul(r, estrin(builder, r2, _SIN))
    cos_r = estrin(builder, r2, _COS)
    quadrant = builder.fptosi(n, VI)
    one, two, zero = const(VI, 1), const(VI, 2), const(VI, 0)
    swap = builder.icmp_signed("!=", builder.and_(quadrant, one), zero)
    s = builder.select(swap, cos_r, sin_r)
    c = builder.select(swap, sin_r, cos_r)
    s = builder.select(builder.icmp_signed("!=", builder.and_(quadrant, two), zero), builder.fneg(s), s)
    c = builder.select(
        builder.icmp_signed("!=", builder.and_(builder.add(quadrant, one), two), zero), builder.fneg(c), c
    )
    return s, c


def exp_nonpositive_vector(builder: Any, x: Any) -> Any:
    """exp of every lane for x <= 0; 0 below EXP_FLOOR, for -inf and for NaN."""
    ok = builder.fcmp_ordered(">=", x, const(VF, EXP_FLOOR))
    # no clamp before the reduction: the lanes below EXP_FLOOR (whose 2^n would not be a normal
    # number) are replaced by 0 at the end, so the clamp would only lengthen the dependency chain
    n, q = _exp_reduced(builder, x)
    nf = builder.select(ok, n, const(VF, 0.0))  # a finite n for the conversion of every lane
    bits = builder.shl(builder.add(builder.fptosi(nf, VI), const(VI, 1023)), const(VI, 52))
    return builder.select(ok, builder.fmul(q, builder.bitcast(bits, VF)), const(VF, 0.0))
