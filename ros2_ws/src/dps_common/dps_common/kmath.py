"""Scalar arithmetic of the kernels: sine and cosine, the angle wrap, the saturation rule.

Compiled with dps_common.jit (interpreted under DPS_NO_JIT=1: the same operations, so the
same bits). The one place of the rules the kernels share:

- ``sincos(x)``: (sin x, cos x), rad. Cody-Waite reduction by pi/2 in three parts, then the
  Taylor polynomials of sin and cos on [-pi/4, pi/4] to degree 17/18 (truncation below
  1e-19), in plain IEEE multiply-adds: within about 1 ulp of libm, the same in every
  caller, and an elementwise loop of it (``sincos_into``) vectorises (libm's sin does not,
  and costs 20-70 times more here). Beyond |x| = REDUCE_LIMIT the reduction would lose
  accuracy and libm's math.sin/cos are used.
- ``wrap(a)``: angle to (-pi, pi], values inside returned as they are (dps_common.marine's
  wrap_angle is this rule).
- ``sat(v, lo, hi)``: clip to [lo, hi]; ``at_limit(v, lo, hi)``: v >= hi or v <= lo (the
  suite's saturation rule, eq. 4: a value exactly at a limit counts as saturated; the
  scalar form of dps_common.marine.saturate, whose min/max give the same bits).
"""
import math
from fractions import Fraction

from dps_common.jit import njit

__all__ = ["sincos", "sincos_into", "wrap", "sat", "at_limit", "REDUCE_LIMIT"]

# pi to 64 digits: the parts of pi/2 are cut from it exactly (fractions), 33 + 33 bits + rest
_PI = Fraction("3.141592653589793238462643383279502884197169399375105820974944592")


def _split(value, bits):
    """(head with `bits` significant bits, exact rest) of a positive Fraction."""
    e = math.floor(math.log2(value))
    scale = Fraction(2) ** (bits - 1 - e)
    head = Fraction(math.floor(value * scale)) / scale
    return head, value - head


_P1, _rest = _split(_PI / 2, 33)
_P2, _rest = _split(_rest, 33)
PIO2_1, PIO2_2, PIO2_3 = float(_P1), float(_P2), float(_rest)
TWO_OVER_PI = float(2 / _PI)
PI = float(_PI)
TWO_PI = float(2 * _PI)
#: |x| up to which n * PIO2_1 and n * PIO2_2 are exact (|n| < 2^20)
REDUCE_LIMIT = float(2 ** 19) * math.pi
_ROUND = 6755399441055744.0          # 1.5 * 2^52: (t + R) - R rounds t to an integer
# 1/n! for the Taylor polynomials
S1, S2, S3, S4 = -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0
S5, S6, S7, S8 = (-1.0 / 39916800.0, 1.0 / 6227020800.0, -1.0 / 1307674368000.0,
                  1.0 / 355687428096000.0)
C2, C3, C4, C5 = 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0, -1.0 / 3628800.0
C6, C7, C8, C9 = (1.0 / 479001600.0, -1.0 / 87178291200.0, 1.0 / 20922789888000.0,
                  -1.0 / 6402373705728000.0)


@njit
def _reduce(x):
    """(quadrant count n as a float, r) with x = n pi/2 + r, |r| <= pi/4 (|x| <= REDUCE_LIMIT)."""
    n = (x * TWO_OVER_PI + _ROUND) - _ROUND
    return n, ((x - n * PIO2_1) - n * PIO2_2) - n * PIO2_3


@njit
def _poly(r):
    """(sin r, cos r) for |r| <= pi/4: the Taylor polynomials to degree 17 and 18."""
    z = r * r
    s = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * (S6 + z * (
        S7 + z * S8)))))))
    c = 1.0 - (0.5 * z - z * z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * (C6 + z * (
        C7 + z * (C8 + z * C9))))))))
    return s, c


@njit
def _quadrant(n, s, c):
    """(sin x, cos x) from sin r, cos r and the quadrant of x = n pi/2 + r."""
    q = int(n) & 3
    sv = c if (q & 1) else s
    cv = s if (q & 1) else c
    return (-sv if (q & 2) else sv), (-cv if ((q + 1) & 2) else cv)


@njit
def sincos(x):
    """(sin x, cos x) of x (rad); see the module docstring."""
    if not abs(x) <= REDUCE_LIMIT:
        return math.sin(x), math.cos(x)
    n, r = _reduce(x)
    s, c = _poly(r)
    return _quadrant(n, s, c)


@njit
def sincos_into(x, n, sin_out, cos_out, tmp):
    """sin_out[i], cos_out[i] = sincos(x[i]) for i < n; tmp (n,) scratch.

    Three elementwise loops (reduce, polynomials, quadrant) that vectorise; the scalar
    sincos, element by element, where any argument is beyond REDUCE_LIMIT (or NaN).
    """
    far = 0
    for i in range(n):
        xi = x[i]
        tmp[i], sin_out[i] = _reduce(xi)
        far += 0 if abs(xi) <= REDUCE_LIMIT else 1
    if far:
        for i in range(n):
            sin_out[i], cos_out[i] = sincos(x[i])
        return
    for i in range(n):
        sin_out[i], cos_out[i] = _poly(sin_out[i])
    for i in range(n):
        sin_out[i], cos_out[i] = _quadrant(tmp[i], sin_out[i], cos_out[i])


@njit
def wrap(a):
    """Angle a (rad) wrapped to (-pi, pi]; a value already inside is returned as it is."""
    if -PI < a <= PI:
        return a
    if not math.isfinite(a):
        return math.nan
    w = (a + PI) % TWO_PI - PI           # Python's float modulo: in [0, 2 pi)
    return PI if w == -PI else w


@njit
def sat(v, lo, hi):
    """V clipped to [lo, hi]."""
    return min(max(v, lo), hi)


@njit
def at_limit(v, lo, hi):
    """Apply the saturation rule: is v at or beyond a limit."""
    return v >= hi or v <= lo
