"""Scalar arithmetic of the kernels: sine and cosine, the angle wrap, the saturation rule.

Compiled with dps_common.jit (interpreted under DPS_NO_JIT=1: the same operations, so the
same bits). The one place of the rules the kernels share:

- ``sincos(x)``: (sin x, cos x), rad. Cody-Waite reduction by pi/2 in three parts, then
  polynomials of degree 13 (sin) and 14 (cos) on [-pi/4, pi/4]: the Taylor series
  economized (Chebyshev) on z = r^2 in [0, 5/8], truncation below 2e-17 of the value
  (``economize``, exact in rationals at import), in plain IEEE multiply-adds: within 1 ulp
  of the exact value on [-pi/4, pi/4] and 2 ulp of libm beyond, the same in every caller,
  and an elementwise loop of it (``sincos_into``) vectorises (libm's sin does not, and
  costs 20-70 times more here). Beyond |x| = REDUCE_LIMIT the reduction would lose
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

__all__ = ["sincos", "sincos_into", "wrap", "sat", "at_limit", "economize", "REDUCE_LIMIT"]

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


def _shifted_chebyshev(m, z_max):
    """Power coefficients (Fractions, ascending) of T_m(2 z / z_max - 1), m >= 0."""
    x = [Fraction(-1), Fraction(2) / z_max]
    prev, cur = [Fraction(1)], x
    for _ in range(m - 1):
        nxt = [Fraction(0)] * (len(cur) + 1)
        for i, c in enumerate(cur):
            nxt[i] += 2 * c * x[0]
            nxt[i + 1] += 2 * c * x[1]
        for i, c in enumerate(prev):
            nxt[i] -= c
        prev, cur = cur, nxt
    return cur if m else prev


def economize(series, degree, z_max):
    """Chebyshev economization: the power series (Fractions, ascending in z) cut to `degree`.

    Each term above `degree`, from the highest down, is replaced by the lower terms of the
    shifted Chebyshev polynomial of its degree on [0, z_max]: the error added on [0, z_max]
    is at most the sum of the removed multiples' magnitudes. Returns floats.
    """
    p = list(series)
    for m in range(len(p) - 1, degree, -1):
        t = _shifted_chebyshev(m, z_max)
        f = p[m] / t[m]
        p = [c - f * tc for c, tc in zip(p, t)]
    return [float(c) for c in p[:degree + 1]]


#: z = r^2 <= (pi/4)^2 = 0.617 < Z_MAX on the reduced interval
Z_MAX = Fraction(5, 8)
#: sin r = r + r z P(z), cos r = 1 - (z/2 - z^2 Q(z)): the series to z^10, economized to z^5
S1, S2, S3, S4, S5, S6 = economize(
    [Fraction((-1) ** (j + 1), math.factorial(2 * j + 3)) for j in range(11)], 5, Z_MAX)
C2, C3, C4, C5, C6, C7 = economize(
    [Fraction((-1) ** j, math.factorial(2 * j + 4)) for j in range(11)], 5, Z_MAX)


@njit
def _reduce(x):
    """(quadrant count n as a float, r) with x = n pi/2 + r, |r| <= pi/4 (|x| <= REDUCE_LIMIT)."""
    n = (x * TWO_OVER_PI + _ROUND) - _ROUND
    return n, ((x - n * PIO2_1) - n * PIO2_2) - n * PIO2_3


@njit
def _poly(r):
    """(sin r, cos r) for |r| <= pi/4: the economized polynomials of degree 13 and 14."""
    z = r * r
    s = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))))
    c = 1.0 - (0.5 * z - z * z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * (C6 + z * C7))))))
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
