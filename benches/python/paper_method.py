"""The paper author's method (X. Chen, HKUST 2021), re-implemented here in Python/numpy from the
paper's algorithm, with docs/model.md's corrected equations (errata 1-4), for row 3 of BENCHMARKS.md:

1. the finite-horizon LQR gain by the backward explicit-midpoint RK2 sweep of the Riccati
   differential equation (paper eq. 26) with step h from P(T) = terminal_weight * Q, keeping P
   symmetric, K_i = R^-1 B' P(t_i) stored on the grid;
2. the nonlinear cart-pole simulated by explicit-midpoint RK2 (paper eq. 20) with the same step,
   the control law u = -K(t) w evaluated at both stages (K at the half step: the mean of the
   neighbouring grid gains).

Written as the paper's Python is: numpy arrays, one Python-level loop per sweep and simulation.
"""
import math

import numpy as np

PAPER = dict(M=0.5, m=0.2, l=0.3, I=0.006, g=10.0, c=0.0, b=0.0)


def linearise(M, m, l, I, g, c, b):
    J = I + m * l * l
    S = M + m
    p = S * J - m * m * l * l
    A = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [0.0, -J * b / p, -m * m * l * l * g / p, m * l * c / p],
        [0.0, 0.0, 0.0, 1.0],
        [0.0, m * l * b / p, S * m * g * l / p, -S * c / p],
    ])
    B = np.array([[0.0], [J / p], [0.0], [-m * l / p]])
    return A, B


def riccati_sweep(A, B, Q, R, horizon, h, terminal_weight=0.0):
    """Gains K_i (row i) at t_i = i h, i = 0..n, by the backward RK2 sweep (paper eq. 26)."""
    n = int(round(horizon / h))
    Rinv = 1.0 / R

    def f(P):
        return -(A.T @ P + P @ A - P @ B @ B.T @ P * Rinv + Q)

    P = terminal_weight * Q.copy()
    K = np.empty((n + 1, 4))
    K[n] = (B.T @ P).ravel() * Rinv
    for i in range(n, 0, -1):
        P_mid = P - 0.5 * h * f(P)
        P = P - h * f(P_mid)
        P = 0.5 * (P + P.T)
        K[i - 1] = (B.T @ P).ravel() * Rinv
    return K


def rhs(w, F, M, m, l, I, g, c, b):
    """docs/model.md's nonlinear plant solved for the accelerations (erratum 1: cos on the force)."""
    x_dot, theta, theta_dot = w[1], w[2], w[3]
    J = I + m * l * l
    S = M + m
    sn, cs = math.sin(theta), math.cos(theta)
    D = J * S - (m * l * cs) ** 2
    cart = F - b * x_dot + m * l * theta_dot ** 2 * sn
    pole = m * g * l * sn - c * theta_dot
    return np.array([x_dot, (J * cart - m * l * cs * pole) / D,
                     theta_dot, (S * pole - m * l * cs * cart) / D])


def simulate(w0, K, h, n, plant):
    """n RK2 steps of h with u = -K(t) w at both stages; returns the trajectory (n + 1 rows)."""
    w = np.array(w0, dtype=float)
    out = np.empty((n + 1, 4))
    out[0] = w
    last = len(K) - 1
    for i in range(n):
        k_now = K[min(i, last)]
        k_half = 0.5 * (K[min(i, last)] + K[min(i + 1, last)])
        k1 = rhs(w, -k_now @ w, **plant)
        mid = w + 0.5 * h * k1
        k2 = rhs(mid, -k_half @ mid, **plant)
        w = w + h * k2
        out[i + 1] = w
    return out


def example_4(h, horizon=10.0, plant=PAPER, sweep_split=1):
    """The paper's example 4: Q = I, R = 1, P(T) = 0, w0 = [-2, 2, 1, 0], 10 s; sweep included.
    `sweep_split` > 1 runs the sweep with step h / sweep_split (keeping every sweep_split-th gain),
    as our FMU does when h is coarse for the closed loop's rates: the same work and accuracy."""
    A, B = linearise(**plant)
    K = riccati_sweep(A, B, np.eye(4), 1.0, horizon, h / sweep_split)[::sweep_split]
    n = int(round(horizon / h))
    return simulate([-2.0, 2.0, 1.0, 0.0], K, h, n, plant)
