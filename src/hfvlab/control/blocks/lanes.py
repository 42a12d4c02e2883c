"""A fuzzy approximator's output W^T phi(z) in SIMD lanes: the compiled simulator's form of (17)-(18).

:func:`hfvlab.control.blocks.fuzzy.basis_at` is the readable form of the fuzzy basis functions (18).
:func:`fuzzy_lanes` computes the same basis vector, and the approximator's output W^T phi, for the
compiled kernel, in blocks of :data:`LANES` rules. Each block is one vector of float64 built directly
in LLVM IR (Numba intrinsics): a loop over rules that calls the C library's ``exp`` cannot use SIMD
instructions, and Numba's auto-vectoriser leaves the loops of the readable form scalar (it cannot prove
that the arrays involved do not overlap).

Per block of rules l:

- the exponents e_l = -|z - c_l|^2 / w^2; the terms of the inputs 0..m-2 as in the readable form
  (the same operations in the same order), the last input's term added last in two fused
  multiply-adds, (x - centre)(h / w) - c_l / w and then its square (the last input is the previous
  backstepping step's filter rate, the one value the approximator waits for; rule bases of more
  than 2 LANES rules, and the underflow fallback, compute every term the readable way); padding
  rules get e = -inf;
- u_l = exp(e_l - s) with s an upper bound of max_k e_k, by a Cody-Waite reduction x = n ln 2 + r and
  the degree-13 Taylor polynomial of e^r evaluated by Estrin's scheme with fused multiply-adds
  (:mod:`hfvlab.simd`; short dependency chains: the kernel spends much of its time waiting for
  them); exponents below :data:`EXP_FLOOR` give 0;
- the sums of u_l and of W_l u_l, pairwise within the block; then phi = u / sum u and
  W^T phi = (sum W_l u_l) / sum u.

phi agrees with the readable form to ~2 eps (|e_l| + max |e|) relative (1e-15 for exponents of
order one; the bound is tested) and W^T phi to that and the rounding of a sum.

The vectors are portable LLVM IR: a machine with other vector widths gets them split or widened by the
compiler. Everything here runs in compiled code only.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic, register_jitable

from ...simd import (
    EXP_FLOOR,
    I32,
    I64,
    LANES,
    VB,
    VF,
    VI,
    const,
    element_ptr,
    exp_nonpositive_vector,
    exp_vector,
    fma,
    reduce_lanes,
    sincos_vector,
    splat,
    vector_ptr,
    vmax,
)

__all__ = ["EXP_FLOOR", "LANES", "LANE_INPUTS", "fuzzy_lanes", "lane_rules", "nussbaum_lanes", "padded_rules"]

LANE_INPUTS = 6
"""Most inputs of an approximator (rows of the table from :func:`lane_rules`)."""

_TINY = 1e-260  # below this sum of memberships, shift by the largest exponent instead of its bound


def _lane_valid(builder: Any, o: Any, p: Any) -> Any:
    """Mask of the lanes o + l < p (rules, not padding)."""
    idx = builder.add(splat(builder, o, VI), ir.Constant(VI, list(range(LANES))))
    return builder.icmp_signed("<", idx, splat(builder, p, VI))


def _centred_input(context: Any, builder: Any, ops: tuple[Any, ...], j: Any) -> tuple[Any, Any]:
    """(x_j - scale[c0 + j], scale[h0 + j]): input j minus its normalisation centre, and its inverse
    half-width (``ops`` = (xty, x, m, sty, scale, c0, h0, rtty, rt, c); j an i64 IR value)."""
    xty, x_, _, sty, scale_, c0_, h0_, _, _, _ = ops
    xj = builder.load(element_ptr(context, builder, xty, x_, [j]))
    cj = builder.load(element_ptr(context, builder, sty, scale_, [builder.add(c0_, j)]))
    hj = builder.load(element_ptr(context, builder, sty, scale_, [builder.add(h0_, j)]))
    return builder.fsub(xj, cj), hj


def _squared_term(context: Any, builder: Any, ops: tuple[Any, ...], o: Any, j: Any) -> Any:
    """(z_j - c_l,j)^2 of the rules o..o+LANES-1 for input j, z_j = (x_j - scale[c0 + j]) * scale[h0 + j]
    as in the readable form."""
    centred, hj = _centred_input(context, builder, ops, j)
    rtty, rt_, c_ = ops[7:]
    row = builder.load(vector_ptr(context, builder, rtty, rt_, [c_, j, o]), align=8)
    d = builder.fsub(splat(builder, builder.fmul(centred, hj), VF), row)
    return builder.fmul(d, d)


def _partial_distances(context: Any, builder: Any, ops: tuple[Any, ...], o: Any) -> Any:
    """Squared distances of the rules o..o+LANES-1 to the normalised inputs 0..m-2 (all but the last)."""
    s = const(VF, 0.0)
    last = builder.sub(ops[2], ir.Constant(I64, 1))
    for j in range(LANE_INPUTS - 1):  # s += d_j^2 for j < m - 1, in the order of the readable form
        jj = ir.Constant(I64, j)
        s = builder.select(
            builder.icmp_signed("<", jj, last), builder.fadd(s, _squared_term(context, builder, ops, o, jj)), s
        )
    return s


def _distances(context: Any, builder: Any, ops: tuple[Any, ...], o: Any) -> tuple[Any, Any]:
    """Squared distances |z - c_l|^2 of the rules o..o+LANES-1 to the normalised inputs, and the same
    without the last input's term, which does not wait for the last input (the readable form's order)."""
    partial = _partial_distances(context, builder, ops, o)
    last = builder.sub(ops[2], ir.Constant(I64, 1))
    return builder.fadd(partial, _squared_term(context, builder, ops, o, last)), partial


def _exponents(builder: Any, s: Any, inv_: Any, o: Any, p_: Any, shift: Any = None) -> Any:
    """-s inv_w2 - shift on the lanes of rules (o + l < p), -inf on the padding (shift: a vector or None)."""
    neg_inv = splat(builder, builder.fneg(inv_), VF)
    e = builder.fmul(s, neg_inv) if shift is None else fma(builder, s, neg_inv, builder.fneg(shift))
    return builder.select(_lane_valid(builder, o, p_), e, const(VF, -math.inf))


def _weights(context: Any, builder: Any, Wty: Any, W_: Any, w0_: Any, o_: Any, p_: Any) -> Any:
    """W[w0+o : w0+o+LANES], reading only the lanes of rules (the padding may lie past the array)."""
    wptr = vector_ptr(context, builder, Wty, W_, [builder.add(w0_, o_)])
    fnty = ir.FunctionType(VF, [VF.as_pointer(), I32, VB, VF])
    masked_load = cgutils.get_or_insert_function(builder.module, fnty, f"llvm.masked.load.v{LANES}f64.p0")
    return builder.call(masked_load, [wptr, ir.Constant(I32, 8), _lane_valid(builder, o_, p_), const(VF, 0.0)])


def _block_exponents_typer(typingctx, x, m, scale, c0, h0, rt, c, o, p, inv_w2, out):
    """out[o:o+LANES] = the exponents of rules o..o+LANES-1; returns the largest exponent without the last
    input's term (an upper bound of theirs)."""
    sig = types.float64(x, m, scale, c0, h0, rt, c, o, p, inv_w2, out)

    def codegen(context, builder, signature, args):
        x_, m_, scale_, c0_, h0_, rt_, c_, o_, p_, inv_, out_ = args
        xty, _, sty, _, _, rtty, _, _, _, _, outty = signature.args
        ops = (xty, x_, m_, sty, scale_, c0_, h0_, rtty, rt_, c_)
        s, partial = _distances(context, builder, ops, o_)
        builder.store(_exponents(builder, s, inv_, o_, p_), vector_ptr(context, builder, outty, out_, [o_]), align=8)
        return reduce_lanes(builder, _exponents(builder, partial, inv_, o_, p_), "max")

    return sig, codegen


_block_exponents: Any = intrinsic(_block_exponents_typer)


def _block_max_typer(typingctx, out, o):
    """max(out[o:o+LANES])."""
    sig = types.float64(out, o)

    def codegen(context, builder, signature, args):
        out_, o_ = args
        block = builder.load(vector_ptr(context, builder, signature.args[0], out_, [o_]), align=8)
        return reduce_lanes(builder, block, "max")

    return sig, codegen


_block_max: Any = intrinsic(_block_max_typer)


def _block_memberships_typer(typingctx, out, o, shift, p, W, w0):
    """out[o:o+LANES] = exp(out[o:o+LANES] - shift); returns (sum of them, sum of W[w0+o+l] times them)."""
    sig = types.UniTuple(types.float64, 2)(out, o, shift, p, W, w0)

    def codegen(context, builder, signature, args):
        out_, o_, s_, p_, W_, w0_ = args
        outty, _, _, _, Wty, _ = signature.args
        ptr = vector_ptr(context, builder, outty, out_, [o_])
        u = exp_nonpositive_vector(builder, builder.fsub(builder.load(ptr, align=8), splat(builder, s_, VF)))
        builder.store(u, ptr, align=8)
        w = _weights(context, builder, Wty, W_, w0_, o_, p_)
        sums = [reduce_lanes(builder, u, "sum"), reduce_lanes(builder, builder.fmul(w, u), "sum")]
        return context.make_tuple(builder, signature.return_type, sums)

    return sig, codegen


_block_memberships: Any = intrinsic(_block_memberships_typer)


def _two_blocks_typer(typingctx, x, m, scale, c0, h0, rt, c, p, inv_w, W, w0, out):
    """Rules 0..2 LANES-1 in registers: out[:2 LANES] = memberships exp(e_l - bound); returns their sum and
    the sum of W[w0+l] times them (the path of p <= 2 LANES: one pass instead of three).

    The last input arrives last (it is the previous backstepping step's filter rate), so its term is
    added last, in the fewest dependent operations: e_l = (e_rest_l - bound) - d_l^2 with
    d_l = (x_last - centre) (h / w) - c_l,last / w, two fused multiply-adds after the subtraction.
    """
    sig = types.UniTuple(types.float64, 2)(x, m, scale, c0, h0, rt, c, p, inv_w, W, w0, out)

    def codegen(context, builder, signature, args):
        x_, m_, scale_, c0_, h0_, rt_, c_, p_, inv_, W_, w0_, out_ = args
        xty, _, sty, _, _, rtty, _, _, _, Wty, _, outty = signature.args
        ops = (xty, x_, m_, sty, scale_, c0_, h0_, rtty, rt_, c_)
        zero, second = ir.Constant(I64, 0), ir.Constant(I64, LANES)
        inv2 = builder.fmul(inv_, inv_)
        ep0 = _exponents(builder, _partial_distances(context, builder, ops, zero), inv2, zero, p_)
        ep1 = _exponents(builder, _partial_distances(context, builder, ops, second), inv2, second, p_)
        shift = splat(builder, reduce_lanes(builder, vmax(builder, ep0, ep1), "max"), VF)
        last = builder.sub(m_, ir.Constant(I64, 1))
        centred, hl = _centred_input(context, builder, ops, last)
        gain = splat(builder, builder.fmul(hl, inv_), VF)
        zl = splat(builder, centred, VF)
        neg_inv = splat(builder, builder.fneg(inv_), VF)
        us = []
        for o, ep in ((zero, ep0), (second, ep1)):
            row = builder.load(vector_ptr(context, builder, rtty, rt_, [c_, last, o]), align=8)
            d = fma(builder, zl, gain, builder.fmul(row, neg_inv))
            e = fma(builder, builder.fneg(d), d, builder.fsub(ep, shift))  # -inf on the padding
            u = exp_nonpositive_vector(builder, e)
            builder.store(u, vector_ptr(context, builder, outty, out_, [o]), align=8)
            us.append(u)
        u0, u1 = us
        w0v = _weights(context, builder, Wty, W_, w0_, zero, p_)
        w1v = _weights(context, builder, Wty, W_, w0_, second, p_)
        total = reduce_lanes(builder, builder.fadd(u0, u1), "sum")
        weighted = reduce_lanes(builder, builder.fadd(builder.fmul(w0v, u0), builder.fmul(w1v, u1)), "sum")
        return context.make_tuple(builder, signature.return_type, [total, weighted])

    return sig, codegen


_two_blocks: Any = intrinsic(_two_blocks_typer)


def _block_scale_typer(typingctx, out, o, factor):
    """out[o:o+LANES] *= factor."""
    sig = types.void(out, o, factor)

    def codegen(context, builder, signature, args):
        out_, o_, f_ = args
        ptr = vector_ptr(context, builder, signature.args[0], out_, [o_])
        builder.store(builder.fmul(builder.load(ptr, align=8), splat(builder, f_, VF)), ptr, align=8)
        return context.get_dummy_value()

    return sig, codegen


_block_scale: Any = intrinsic(_block_scale_typer)


def lane_rules(rules: np.ndarray, inputs: tuple[int, ...]) -> np.ndarray:
    """Rule centres in the layout of :func:`fuzzy_lanes`, one table per approximator.

    Parameters
    ----------
    rules : ndarray, shape (p, >= max(inputs))
        Rule centres (one row per rule), as from :func:`hfvlab.control.blocks.fuzzy.rule_centers`.
    inputs : tuple of int
        Inputs m_c of each approximator c (1..LANE_INPUTS).

    Returns
    -------
    ndarray, shape (len(inputs), LANE_INPUTS, padded_rules(p)), C-contiguous
        ``out[c, j, l]`` is coordinate j of the centre of rule l for approximator c; zero for j >= m_c
        and in the padding columns l >= p.

    Raises
    ------
    ValueError
        An approximator with no input, more than LANE_INPUTS, or more than ``rules`` has columns.
    """
    p, n_cols = rules.shape
    top = min(LANE_INPUTS, n_cols)
    out = np.zeros((len(inputs), LANE_INPUTS, padded_rules(p)))
    for c, m in enumerate(inputs):
        if not 1 <= m <= top:
            raise ValueError(f"fuzzy approximator {c}: {m} inputs; accepted: 1..{top}")
        out[c, :m, :p] = rules[:, :m].T
    return out


def padded_rules(n_rules: int) -> int:
    """Length of the basis vector :func:`fuzzy_lanes` writes for ``n_rules`` rules: whole blocks, at least two."""
    return max(2, -(-n_rules // LANES)) * LANES


@register_jitable(inline="always")
def _memberships(out: np.ndarray, nb: int, shift: float, p: int, W: np.ndarray, w0: int) -> tuple[float, float]:
    """Blocks 0..nb-1 of ``out``: exponents -> exp(e - shift); returns the sums of u and of W u."""
    total = 0.0
    weighted = 0.0
    for b in range(nb):
        t, s = _block_memberships(out, b * LANES, shift, p, W, w0)
        total += t
        weighted += s
    return total, weighted


@register_jitable(inline="always")
def fuzzy_lanes(x: np.ndarray, m: int, scale: np.ndarray, c0: int, h0: int, rt: np.ndarray, c: int, p: int,
                inv_w: float, W: np.ndarray, w0: int, out: np.ndarray) -> float:  # fmt: skip
    """phi of eq. (18) into ``out`` and the approximator's output W^T phi (17), in blocks of LANES rules.

    Compiled code only (Numba); the readable form is :func:`hfvlab.control.blocks.fuzzy.basis_at`, whose
    arguments these follow.

    Parameters
    ----------
    x : ndarray, shape (>= LANE_INPUTS,)
        The inputs (physical units) in ``x[:m]`` (the rest is not used).
    m : int
        Number of inputs (1..LANE_INPUTS).
    scale : ndarray
        Normalisation centres at ``scale[c0:c0+m]`` and inverse half-widths at ``scale[h0:h0+m]``.
    c0, h0 : int
        Offsets of the centres and of the inverse half-widths in ``scale``.
    rt : ndarray, shape (n_approximators, LANE_INPUTS, padded_rules(p))
        Rule centres from :func:`lane_rules`.
    c : int
        Approximator (first index of ``rt``).
    p : int
        Number of rules.
    inv_w : float
        1 / w, w the Gaussian width in normalised units.
    W : ndarray
        Holds the weights W^ of the approximator at ``W[w0:w0+p]``.
    w0 : int
        Offset of the weights in ``W``.
    out : ndarray, shape (>= padded_rules(p),)
        Receives phi in ``out[:p]`` (non-negative, summing to 1) and zeros in the padding.

    Returns
    -------
    float
        W^T phi.

    References
    ----------
    Lv et al., eqs. (17), (18).
    """
    nb = (p + LANES - 1) // LANES
    inv_w2 = inv_w * inv_w
    # Any shift gives the same phi; the bound (>= the largest exponent) does not wait for the last
    # input, so the memberships need not wait for the maximum. Unless all memberships nearly underflow
    # (the last input far outside its range), lanes lost to the floor weigh < exp(-98) relative to the
    # largest.
    if nb <= 2:  # rules and memberships stay in registers (padded_rules(p) >= 2 LANES)
        total, weighted = _two_blocks(x, m, scale, c0, h0, rt, c, p, inv_w, W, w0, out)
        nb = 2
    else:
        bound = -math.inf
        for b in range(nb):
            bound = max(bound, _block_exponents(x, m, scale, c0, h0, rt, c, b * LANES, p, inv_w2, out))
        total, weighted = _memberships(out, nb, bound, p, W, w0)
    if not total >= _TINY:  # then shift by the maximum itself (also taken for NaN inputs)
        best = -math.inf
        for b in range(nb):
            _block_exponents(x, m, scale, c0, h0, rt, c, b * LANES, p, inv_w2, out)
            best = max(best, _block_max(out, b * LANES))
        total, weighted = _memberships(out, nb, best, p, W, w0)
    inv = 1.0 / total
    for b in range(nb):
        _block_scale(out, b * LANES, inv)
    return weighted / total


def _nussbaum_typer(typingctx, x, o, out, o_out):
    """out[o_out + i - 1] = N_i(x[o + i - 1]) of eq. (15) for i = 1..4, one lane per channel."""
    sig = types.void(x, o, out, o_out)

    def codegen(context, builder, signature, args):
        x_, o_, out_, oo_ = args
        xty, _, outty, _ = signature.args
        w = builder.load(vector_ptr(context, builder, xty, x_, [o_]), align=8)
        k = ir.Constant(VF, [2.0**i for i in range(1, LANES + 1)])
        kw = builder.fmul(k, w)
        sin_kw, cos_kw = sincos_vector(builder, kw)
        w2 = builder.fmul(w, w)
        mu = builder.fadd(builder.fmul(const(VF, 2.0), w2), const(VF, 1.0))
        n = builder.fmul(builder.fadd(builder.fmul(mu, sin_kw), builder.fmul(kw, cos_kw)), exp_vector(builder, w2))
        builder.store(n, vector_ptr(context, builder, outty, out_, [oo_]), align=8)
        return context.get_dummy_value()

    return sig, codegen


nussbaum_lanes: Any = intrinsic(_nussbaum_typer)
"""``nussbaum_lanes(x, o, out, o_out)``: the four proposed Nussbaum gains N_1..N_4 (15) at once.

Reads omega_1..omega_4 from ``x[o:o+4]`` and writes N_i(omega_i) to ``out[o_out:o_out+4]``, with the
lane forms of sin, cos and exp (a few ulp of libm's; tested against
:func:`hfvlab.control.blocks.nussbaum.proposed`). Compiled code only.
"""
