"""Compiled QP solvers of the thrust allocation: primal active-set methods (dense, small).

Both minimise 1/2 x^T H x + g^T x for a symmetric positive definite H (n x n, n a few
dozen at most) and return a status (SOLVED, or ITERATION_LIMIT with x the last feasible
iterate, whose objective is below the start's):

- ``box_qp(H, g, lo, hi, n, x, work, state)``: lo <= x <= hi (finite). Start: the
  unconstrained minimum clipped into the box; each iteration solves for the free variables
  with the others at their bounds (Cholesky), steps as far as the box allows and fixes the
  blocking variable, or frees the bound variable whose multiplier has the wrong sign.
- ``ineq_qp(H, g, C, d, n, m, x, work, active)``: C x <= d (m rows, bounds written as rows);
  ``x`` must start feasible. Each iteration solves the equality-constrained step on the
  working set (the KKT system by Gaussian elimination with partial pivoting) and adds the
  blocking constraint or drops the one with the most negative multiplier.

A multiplier counts as of the wrong sign beyond TOL of the problem's scale (1 + max |H|,
|g|), and a step of ineq_qp below STEP_TOL as none: rounding cannot make the methods cycle.
The checks are quadprog's solution and the KKT conditions (tests/test_allocation_kernel.py,
tests/test_allocation.py).
"""
import math

from dps_common.jit import njit

SOLVED, ITERATION_LIMIT = 0, 1
TOL = 1e-11
#: ineq_qp: a step below this (relative to max(1, |x|)) is the working set's minimum
STEP_TOL = 1e-11


@njit
def _scale(H, g, n):
    s = 1.0
    for i in range(n):
        s = max(s, abs(g[i]))
        for j in range(n):
            s = max(s, abs(H[i, j]))
    return s


@njit
def _solve_free(H, g, x, state, n, L, r):
    """r[i] = the minimiser over the free variables (state 0) with the others held at x."""
    free = 0
    idx = L[n]                                   # the free indices, as floats
    for i in range(n):
        if state[i] == 0:
            idx[free] = i
            free += 1
    for a in range(free):
        i = int(idx[a])
        acc = -g[i]
        for j in range(n):
            if state[j] != 0:
                acc -= H[i, j] * x[j]
        r[i] = acc
    # Cholesky of H[free][:, free] in L (lower), then the two triangular solves
    for a in range(free):
        i = int(idx[a])
        for b in range(a + 1):
            j = int(idx[b])
            acc = H[i, j]
            for c in range(b):
                acc -= L[a, c] * L[b, c]
            L[a, b] = math.sqrt(acc) if a == b else acc / L[b, b]
    y = L[n + 1]
    for a in range(free):
        acc = r[int(idx[a])]
        for c in range(a):
            acc -= L[a, c] * y[c]
        y[a] = acc / L[a, a]
    for a in range(free - 1, -1, -1):
        acc = y[a]
        for c in range(a + 1, free):
            acc -= L[c, a] * r[int(idx[c])]
        r[int(idx[a])] = acc / L[a, a]


@njit
def box_qp(H, g, lo, hi, n, x, work, state):
    """Box-constrained QP (see the module docstring); work (n + 3, n + 1), state (n,) int."""
    L, r = work, work[n + 2]
    tol = TOL * _scale(H, g, n)
    for i in range(n):
        state[i] = 0
        x[i] = 0.0
    _solve_free(H, g, x, state, n, L, r)
    for i in range(n):
        if r[i] <= lo[i]:
            x[i], state[i] = lo[i], -1
        elif r[i] >= hi[i]:
            x[i], state[i] = hi[i], 1
        else:
            x[i] = r[i]
    for _ in range(10 * n + 20):
        _solve_free(H, g, x, state, n, L, r)
        alpha, block, side = 1.0, -1, 0
        for i in range(n):
            if state[i] != 0:
                continue
            p = r[i] - x[i]
            if r[i] < lo[i] and p < 0.0:
                a = (lo[i] - x[i]) / p
                if a < alpha:
                    alpha, block, side = a, i, -1
            elif r[i] > hi[i] and p > 0.0:
                a = (hi[i] - x[i]) / p
                if a < alpha:
                    alpha, block, side = a, i, 1
        if block >= 0:
            for i in range(n):
                if state[i] == 0:
                    x[i] = x[i] + alpha * (r[i] - x[i])
            x[block] = lo[block] if side < 0 else hi[block]
            state[block] = side
            continue
        for i in range(n):
            if state[i] == 0:
                x[i] = r[i]
        worst, j = tol, -1
        for i in range(n):
            if state[i] == 0:
                continue
            grad = g[i]
            for q in range(n):
                grad += H[i, q] * x[q]
            wrong = -grad if state[i] < 0 else grad    # lower: grad >= 0; upper: <= 0
            if wrong > worst:
                worst, j = wrong, i
        if j < 0:
            return SOLVED
        state[j] = 0
    return ITERATION_LIMIT


@njit
def _kkt_step(H, g, C, x, n, active, nw, K, sol):
    """Solve [H C_W^T; C_W 0] [p; lam] = [-(H x + g); 0] into sol (n + nw); False if singular."""
    size = n + nw
    for i in range(size):
        for j in range(size + 1):
            K[i, j] = 0.0
    for i in range(n):
        acc = g[i]
        for j in range(n):
            K[i, j] = H[i, j]
            acc += H[i, j] * x[j]
        K[i, size] = -acc
    for a in range(nw):
        c = active[a]
        for j in range(n):
            K[n + a, j] = C[c, j]
            K[j, n + a] = C[c, j]
    for col in range(size):                       # elimination with partial pivoting
        piv, best = col, abs(K[col, col])
        for i in range(col + 1, size):
            if abs(K[i, col]) > best:
                piv, best = i, abs(K[i, col])
        if best == 0.0:
            return False
        if piv != col:
            for j in range(size + 1):
                K[col, j], K[piv, j] = K[piv, j], K[col, j]
        for i in range(col + 1, size):
            f = K[i, col] / K[col, col]
            if f != 0.0:
                for j in range(col, size + 1):
                    K[i, j] -= f * K[col, j]
    for i in range(size - 1, -1, -1):
        acc = K[i, size]
        for j in range(i + 1, size):
            acc -= K[i, j] * sol[j]
        sol[i] = acc / K[i, i]
    return True


@njit
def ineq_qp(H, g, C, d, n, m, x, work, active):
    """QP with C x <= d from a feasible x (see the module docstring).

    work (n + m + 1, n + m + 2) scratch; active (m,) int: the working set.
    """
    K, sol = work, work[n + m]
    tol = TOL * _scale(H, g, n)
    nw = 0
    for _ in range(10 * (n + m) + 20):
        if not _kkt_step(H, g, C, x, n, active, nw, K, sol):
            return ITERATION_LIMIT
        step, size = 0.0, 1.0
        for i in range(n):
            step = max(step, abs(sol[i]))
            size = max(size, abs(x[i]))
        if nw == n or step <= STEP_TOL * size:          # at a vertex, or no move: a minimum
            worst, j = -tol, -1
            for a in range(nw):
                if sol[n + a] < worst:
                    worst, j = sol[n + a], a
            if j < 0:
                return SOLVED
            nw -= 1
            active[j] = active[nw]
            continue
        alpha, block = 1.0, -1
        for c in range(m):
            if _in(active, nw, c):
                continue
            cp, cx = 0.0, 0.0
            for i in range(n):
                cp += C[c, i] * sol[i]
                cx += C[c, i] * x[i]
            if cp > 0.0:
                a = max(d[c] - cx, 0.0) / cp
                if a < alpha:
                    alpha, block = a, c
        for i in range(n):
            x[i] = x[i] + alpha * sol[i]
        if block >= 0:
            active[nw] = block
            nw += 1
    return ITERATION_LIMIT


@njit
def _in(active, nw, c):
    for a in range(nw):
        if active[a] == c:
            return True
    return False
