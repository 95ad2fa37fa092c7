"""The kernels' own sine and cosine (dps_common.kmath) against libm and an exact oracle.

The oracle is the Taylor series of sin and cos summed in exact rationals (Fractions) of
the float argument, far beyond where it converges to double precision; the economization
is checked on an analytic case (z^2 on [0, 1] to degree 1 is z - 1/8).
"""
import math
from fractions import Fraction

import numpy as np
import pytest
import srcpath

srcpath.add_to_sys_path()
from dps_common import kmath  # noqa: E402


def exact_sin_cos(x):
    """(sin x, cos x) of the float x as Fractions: the series to x^41 (|x| <= pi/4)."""
    f = Fraction(x)
    s = sum(Fraction((-1) ** k, math.factorial(2 * k + 1)) * f ** (2 * k + 1) for k in range(21))
    c = sum(Fraction((-1) ** k, math.factorial(2 * k)) * f ** (2 * k) for k in range(21))
    return s, c


def ulps(value, exact):
    """|value - exact| in units of the last place of exact (a float and a Fraction)."""
    return float(abs(Fraction(value) - exact) / Fraction(np.spacing(abs(float(exact)))))


def test_economize_matches_the_analytic_case():
    # T*_2(z) = 8 z^2 - 8 z + 1 on [0, 1]: z^2 = z - 1/8 + T*_2 / 8
    assert kmath.economize([Fraction(0), Fraction(0), Fraction(1)], 1, Fraction(1)) == \
        [-0.125, 1.0]
    # a series already of the degree asked is returned as it is
    assert kmath.economize([Fraction(1, 3), Fraction(2)], 1, Fraction(5, 8)) == [1 / 3, 2.0]


def test_polynomials_are_within_one_ulp_of_the_exact_values_on_the_reduced_interval():
    rng = np.random.default_rng(7)
    r = np.concatenate([rng.uniform(-math.pi / 4, math.pi / 4, 300),
                        [math.pi / 4, -math.pi / 4, 1e-9, 0.5, 0.7853]])
    worst = 0.0
    for x in r:
        s, c = kmath.sincos(float(x))
        es, ec = exact_sin_cos(float(x))
        worst = max(worst, ulps(s, es), ulps(c, ec))
    assert worst <= 1.0, worst


def test_a_plain_taylor_cut_at_the_same_degree_would_fail_the_accuracy_check():
    # negative control of the test above: the series cut at x^13 without economizing
    x = math.pi / 4
    z = x * x
    taylor = x + x * z * sum((-1) ** (j + 1) / math.factorial(2 * j + 3) * z ** j
                             for j in range(6))
    assert ulps(taylor, exact_sin_cos(x)[0]) > 1.0


def test_sincos_is_within_two_ulps_of_libm_everywhere():
    # 2: libm's own error and the reduction's rounding of r, at large |x|, can add up
    rng = np.random.default_rng(11)
    x = np.concatenate([(rng.random(20000) - 0.5) * 10.0 ** rng.integers(-8, 7, 20000),
                        np.arange(-40, 41) * (math.pi / 4), [0.0, -0.0, 5e-324, 1e7, -3e9]])
    s, c = np.empty_like(x), np.empty_like(x)
    kmath.sincos_into(x, x.size, s, c, np.empty_like(x))
    ref_s, ref_c = np.sin(x), np.cos(x)
    tiny = np.abs(ref_s) < 1e-300
    err_s = np.where(tiny, np.abs(s - ref_s), np.abs(s - ref_s) / np.spacing(np.abs(ref_s)))
    err_c = np.abs(c - ref_c) / np.spacing(np.abs(ref_c))
    assert err_s.max() <= 2.0 and err_c.max() <= 2.0, (err_s.max(), err_c.max())
    assert np.mean(err_s > 0) < 0.1 and np.mean(err_c > 0) < 0.1
    assert np.array_equal(s, [kmath.sincos(float(v))[0] for v in x])
    assert np.array_equal(c, [kmath.sincos(float(v))[1] for v in x])


@pytest.mark.parametrize("x", [math.nan, math.inf, -math.inf])
def test_sincos_of_a_non_finite_argument_is_nan(x):
    s, c = kmath.sincos(x)
    assert math.isnan(s) and math.isnan(c)
