"""Fuzzy-logic approximators W^T phi(x) with Gaussian memberships (Lemma 3, eqs. 17-19, D17).

Each rule l has a centre c_l in the normalised input space z = (x - centre)/half_width (so the
operating range maps to [-1, 1] per input) and the product of Gaussian memberships
mu_{F_j^l}(z_j) = exp(-((z_j - c_{lj})/w)^2). The fuzzy basis functions are (18)::

    phi_l(z) = prod_j mu_{F_j^l}(z_j) / sum_k prod_j mu_{F_j^k}(z_j),

computed in log space (subtracting the largest exponent) so that they stay a partition of unity far
outside the operating range. Rule layouts:

- ``"halton"`` (default): the origin plus the first p - 1 points of the Halton sequence mapped to
  [-1, 1]^m, a space-filling rule base that can represent functions of all inputs jointly;
- ``"diagonal"``: c_l = (c, ..., c) for c in linspace(-1, 1, p), common in the HFV literature; its
  basis depends on the inputs only through their sum, so it cannot approximate a general function of
  several inputs (Lemma 3's premise) and is offered for comparison.
"""

from __future__ import annotations

import math

import numpy as np
from numba.extending import register_jitable

RULE_LAYOUTS = ("halton", "diagonal")
_PRIMES = (2, 3, 5, 7, 11, 13, 17, 19)


def _radical_inverse(k: int, base: int) -> float:
    f, r = 1.0, 0.0
    while k > 0:
        f /= base
        r += f * (k % base)
        k //= base
    return r


def rule_centers(layout: str, n_inputs: int, n_rules: int) -> np.ndarray:
    """Rule centres in normalised coordinates, shape (n_rules, n_inputs).

    Parameters
    ----------
    layout : {"halton", "diagonal"}
        Placement of the centres (see the module docstring).
    n_inputs : int
        Inputs m per rule (1..8 for ``"halton"``).
    n_rules : int
        Rules p.

    Returns
    -------
    ndarray, shape (n_rules, n_inputs)
        Centres in [-1, 1]^m; with ``"halton"`` the first is the origin.

    Raises
    ------
    ValueError
        Unknown layout.
    """
    if layout == "diagonal":
        c = np.linspace(-1.0, 1.0, n_rules)
        return np.repeat(c[:, None], n_inputs, axis=1)
    if layout == "halton":
        out = np.zeros((n_rules, n_inputs))
        k = 0
        for l in range(1, n_rules):
            while True:  # skip a Halton point that falls on the origin rule (only with one input)
                k += 1
                point = [2.0 * _radical_inverse(k, _PRIMES[j]) - 1.0 for j in range(n_inputs)]
                if any(c != 0.0 for c in point):
                    break
            out[l] = point
        return out
    raise ValueError(f"unknown rule layout {layout!r}; accepted: {', '.join(RULE_LAYOUTS)}")


@register_jitable(inline="always")
def basis_at(
    x: np.ndarray, x0: int, m: int, scale: np.ndarray, c0: int, h0: int, rules: np.ndarray, p: int, width: float,
    out: np.ndarray,
) -> None:  # fmt: skip
    """Fuzzy basis vector phi(x) of eq. (18) into ``out[:p]``, reading its data at offsets (no array views).

    Reads the inputs ``x[x0:x0+m]``, normalisation centres ``scale[c0:c0+m]`` and *inverse*
    half-widths ``scale[h0:h0+m]``. The exponents are shifted by their maximum before ``exp``, so phi
    stays a partition of unity far outside the operating range.

    Parameters
    ----------
    x : ndarray
        Holds the m inputs (physical units) at ``x[x0:x0+m]``.
    x0 : int
        Offset of the inputs in ``x``.
    m : int
        Number of inputs.
    scale : ndarray
        Holds the centres at ``scale[c0:c0+m]`` and the inverse half-widths at ``scale[h0:h0+m]``.
    c0, h0 : int
        Offsets of the centres and inverse half-widths in ``scale``.
    rules : ndarray, shape (>= p, >= m)
        Rule centres in normalised coordinates (first m columns read).
    p : int
        Number of rules.
    width : float
        Gaussian width w in normalised units.
    out : ndarray, shape (>= p,)
        Receives phi(x) in ``out[:p]``: non-negative, summing to 1.

    References
    ----------
    Lv et al., eq. (18).
    """
    inv_w2 = 1.0 / (width * width)
    best = -math.inf
    for l in range(p):
        s = 0.0
        for j in range(m):
            d = (x[x0 + j] - scale[c0 + j]) * scale[h0 + j] - rules[l, j]
            s += d * d
        out[l] = -s * inv_w2
        if out[l] > best:
            best = out[l]
    total = 0.0
    for l in range(p):
        out[l] = math.exp(out[l] - best)
        total += out[l]
    inv = 1.0 / total
    for l in range(p):
        out[l] *= inv


@register_jitable
def basis_into(
    x: np.ndarray, center: np.ndarray, half_width: np.ndarray, rules: np.ndarray, width: float, out: np.ndarray
) -> None:
    """Fuzzy basis vector phi(x) of eq. (18), written into ``out`` (shape (p,)).

    Parameters
    ----------
    x : ndarray, shape (m,)
        Inputs in physical units.
    center, half_width : ndarray, shape (>= m,)
        Normalisation z = (x - center)/half_width (first m entries used).
    rules : ndarray, shape (p, >= m)
        Rule centres in normalised coordinates (only the first m columns are read).
    width : float
        Gaussian width w in normalised units.
    out : ndarray, shape (p,)
        Receives phi(x): non-negative, summing to 1.

    References
    ----------
    Lv et al., eq. (18).
    """
    m = x.shape[0]
    scale = np.concatenate((center[:m], 1.0 / half_width[:m]))
    basis_at(x, 0, m, scale, 0, m, rules, out.shape[0], width, out)


def basis(x: np.ndarray, center: np.ndarray, half_width: np.ndarray, rules: np.ndarray, width: float) -> np.ndarray:
    """Allocating form of :func:`basis_into`.

    Parameters
    ----------
    x : array_like, shape (m,)
        Inputs in physical units.
    center, half_width : array_like, shape (>= m,)
        Normalisation z = (x - center)/half_width (first m entries used).
    rules : ndarray, shape (p, >= m)
        Rule centres in normalised coordinates.
    width : float
        Gaussian width w in normalised units.

    Returns
    -------
    ndarray, shape (p,)
        The fuzzy basis vector phi(x) of eq. (18) (non-negative, summing to 1).

    References
    ----------
    Lv et al., eq. (18).
    """
    out = np.empty(rules.shape[0])
    basis_into(np.asarray(x, float), np.asarray(center, float), np.asarray(half_width, float), rules, width, out)
    return out
