"""Fuzzy basis of the RAFC family of controllers (spec section 4, paper eq. 8-11).

Pure core: numpy only. Per input five triangular membership functions (MFs) with centres
``CENTRES = (-1, -0.5, 0, 0.5, 1)`` and half-width 0.5; the outer two are shoulders (they
stay at 1 beyond their centre because the input is clipped to [-1, 1]). With two inputs
(normalised error e_n and error rate edot_n) the rule base has 5 x 5 = 25 rules; together with
the 5 output sets (the consequent centres c_j + c_k, clipped) that is 15 MFs per DOF, 45 for the
three DOFs: the paper's "45 membership functions".

Inference: singleton fuzzifier, product t-norm, centre-average defuzzifier::

    xi_jk = mu_j(e_n) mu_k(edot_n) / sum_jk mu_j(e_n) mu_k(edot_n)      (paper eq. 10)
    tau   = theta^T xi                                                  (paper eq. 11)

Rule (j, k) is index ``5 j + k`` of the flattened 25-vector (j over e_n, k over edot_n).
Everything is vectorised over arbitrary leading batch dimensions.
"""
from __future__ import annotations

import numpy as np

__all__ = ["CENTRES", "HALF_WIDTH", "N_SETS", "N_RULES", "memberships", "basis",
           "consequent_table", "defuzzify"]

#: Centres of the five input MFs (and of the output singleton grid).
CENTRES = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
#: Half-width of each triangle (distance from its centre to where it reaches 0).
HALF_WIDTH = 0.5
N_SETS = 5
N_RULES = N_SETS * N_SETS


def memberships(x):
    """Membership grades of ``x`` in the five triangular sets.

    ``x`` may have any shape; it is clipped to [-1, 1] first (so the outer sets act as
    shoulders). Returns an array of shape ``x.shape + (5,)``. The grades of any input sum to 1
    (a Ruspini partition) and at most two are non-zero.
    """
    x = np.minimum(np.maximum(np.asarray(x, dtype=float), -1.0), 1.0)
    mu = np.abs(x[..., None] - CENTRES)
    mu *= -1.0 / HALF_WIDTH
    mu += 1.0
    return np.maximum(mu, 0.0, out=mu)


def basis(e_n, edot_n):
    """Normalised fuzzy basis vector xi (paper eq. 10).

    ``e_n`` and ``edot_n`` are normalised inputs of the same (broadcastable) shape S; returns
    shape ``S + (25,)`` with ``xi[..., 5*j + k] = mu_j(e_n) mu_k(edot_n) / sum``. The
    normalising sum is 1 for this partition, but it is divided out explicitly so that the
    function is the centre-average defuzzifier of eq. 8 even for inputs outside [-1, 1] or
    future MF shapes.
    """
    mu_e = memberships(e_n)
    mu_d = memberships(edot_n)
    w = mu_e[..., :, None] * mu_d[..., None, :]
    w = w.reshape(w.shape[:-2] + (N_RULES,))
    w /= w.sum(axis=-1, keepdims=True)
    return w


def consequent_table():
    """Normalised rule consequents o (25,): ``o[5 j + k] = clip(c_j + c_k, -1, 1)``.

    The fixed fuzzy controller uses ``theta(0) = -U o`` (a saturating fuzzy PD); the adaptive
    controllers start from it. o is antisymmetric: ``o[j, k] = -o[4 - j, 4 - k]``.
    """
    return np.clip(CENTRES[:, None] + CENTRES[None, :], -1.0, 1.0).reshape(N_RULES)


def defuzzify(theta, xi):
    """Centre-average output ``theta^T xi`` over the last axis (broadcasting batch dims)."""
    return np.einsum("...r,...r->...", theta, xi)
