#!/usr/bin/python3
"""Golden data for tests/test_predictor_design.cpp, independent of the C++ closed form.

The gains are found by solving "characteristic polynomial of A(gains) = prod(gamma + gamma_k)"
as a linear system in the unknown gains (beta fixed by the trace, the free gains l_d given),
with the polynomial from Faddeev-LeVerrier on A - I; the solution is then checked to reproduce
the target polynomial. Responses are C (zI - A)^-1 L + D by a direct complex solve; peak, -3 dB
and f_v by scipy root finding on the same response. Run: /usr/bin/python3 predictor_gains.py
> ../data/predictor_gains.txt
"""
import numpy as np
from scipy.optimize import brentq, minimize_scalar

TICK_S = 100e-6
F_MAX = 0.5 / TICK_S
FREQUENCIES = [1.0, 10.0, 100.0, 186.0, 833.0, 2000.0, 4999.0]

DESIGNS = [  # name, complementary eigenvalues, free gains l_d
    ("paper", [0.4, 0.4, 0.04, 0.04], [0.0]),
    ("paper_ld", [0.4, 0.4, 0.04, 0.04], [-0.09]),
    ("order3", [0.5, 0.2, 0.1], []),
    ("order4_fast", [0.9, 0.5, 0.2, 0.1], [0.0]),
    ("order4_ld", [1.0, 0.3, 0.3, 0.05], [-0.2]),
    ("order5_ramp", [0.4, 0.4, 0.1, 0.04, 0.04], [0.0, 0.0]),
    ("order5_ld", [0.6, 0.4, 0.2, 0.1, 0.05], [-0.05, -0.01]),
    ("order6", [0.8, 0.6, 0.3, 0.2, 0.1, 0.05], [0.0, 0.0, 0.0]),
    ("order7", [0.9, 0.7, 0.5, 0.3, 0.2, 0.1, 0.06], [0.0, 0.0, 0.0, 0.0]),
    ("order8", [1.0, 0.9, 0.7, 0.5, 0.3, 0.2, 0.1, 0.05], [0.0] * 5),
]


def state_space(order, beta, l_a, m_a, l_d, m_d):
    """x(i+1) = A x + L y, outputs (x, v, a) = C x + D y; state (x, v, d_1..d_n, q)."""
    n = order - 3
    A = np.zeros((order, order))
    L = np.zeros(order)
    q = order - 1
    A[0, 0] = A[0, 1] = 1.0
    ls, ms = [l_a] + list(l_d), [m_a] + list(m_d)
    for j in range(n + 1):  # row 1 is v, rows 2.. are the drifts
        r = 1 + j
        A[r, r] = 1.0
        if j < n:
            A[r, r + 1] = 1.0
        A[r, 0] = -ls[j]
        A[r, q] += ms[j]
        L[r] = ls[j]
    A[q, 0], A[q, q], L[q] = -1.0, 1.0 - beta, 1.0
    C = np.zeros((3, order))
    C[0, 0] = C[1, 1] = 1.0
    C[2, :] = A[1, :] - A[0, :]  # a = v(i+1) - v(i), minus the direct term
    C[2, 0] += 1.0
    D = np.array([0.0, 0.0, l_a])
    return A, L, C, D


def charpoly(M):
    """Faddeev-LeVerrier: coefficients of det(tI - M), highest first."""
    n = M.shape[0]
    coeffs = [1.0]
    Mk = np.zeros_like(M)
    for k in range(1, n + 1):
        Mk = M @ Mk + coeffs[-1] * np.eye(n)
        coeffs.append(-np.trace(M @ Mk) / k)
    return np.array(coeffs)


def solve_gains(gamma, l_d):
    order = len(gamma)
    n = order - 3
    target = np.poly(-np.array(gamma))  # prod(t + gamma_k), highest first
    beta = target[1]

    def poly_of(theta):
        l_a, m_a, m_d = theta[0], theta[1], theta[2:]
        A, _, _, _ = state_space(order, beta, l_a, m_a, l_d, m_d)
        return charpoly(A - np.eye(order))

    p0 = poly_of(np.zeros(n + 2))
    J = np.column_stack([poly_of(np.eye(n + 2)[j]) - p0 for j in range(n + 2)])
    theta = np.linalg.solve(J[2:], target[2:] - p0[2:])
    assert np.allclose(poly_of(theta), target, rtol=0, atol=1e-14), "not affine in the gains"
    return target, beta, theta[0], theta[1], list(theta[2:])


def response(ss, f):
    A, L, C, D = ss
    z = np.exp(2j * np.pi * f * TICK_S)
    return C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, L.astype(complex)) + D


def main():
    for name, gamma, l_d in DESIGNS:
        order = len(gamma)
        target, beta, l_a, m_a, m_d = solve_gains(gamma, l_d)
        ss = state_space(order, beta, l_a, m_a, l_d, m_d)
        gain = lambda f: abs(response(ss, f)[0])
        grid = np.linspace(0.0, F_MAX, 20001)
        mags = np.array([gain(f) for f in grid])
        i = int(np.argmax(mags))
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
        peak = minimize_scalar(lambda f: -gain(f), bounds=(lo, hi), method="bounded",
                               options={"xatol": 1e-9})
        below = int(np.argmax(mags < 1 / np.sqrt(2)))  # 0 when it never falls to -3 dB
        f3 = brentq(lambda f: gain(f) - 1 / np.sqrt(2), grid[below - 1], grid[below], xtol=1e-10) \
            if below > 0 else float("nan")
        above = np.where(mags > 0.1)[0][-1]
        fv = brentq(lambda f: gain(f) - 0.1, grid[above], grid[above + 1], xtol=1e-10) \
            if above + 1 < len(grid) else float("nan")
        fmt = lambda xs: " ".join(f"{x:.17g}" for x in xs)
        print(f"design {name} {order}")
        print(f"gamma {fmt(gamma)}")
        print(f"free {fmt(l_d)}")
        print(f"c {fmt(target[1:][::-1])}")  # c_0 first, as the C++ array
        print(f"gains {fmt([beta, l_a, m_a] + list(l_d) + m_d)}")
        print(f"peak {fmt([-peak.fun, peak.x])}")
        print(f"bandwidth_3db {fmt([f3])}")
        print(f"attenuation_0.1 {fmt([fv])}")
        for f in FREQUENCIES:
            r = response(ss, f)
            print(f"response {fmt([f] + [v for x in r for v in (x.real, x.imag)])}")
        print("end")


if __name__ == "__main__":
    main()
