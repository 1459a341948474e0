"""Independent reference computations for the Python test suite.

Everything here is written from docs/model.md (equations, linearisation, LQR, RK2) and uses
scipy / python-control as the numerical engines. Nothing in this file comes from running our own
FMUs: the tests compare the FMUs against these functions.
"""

import math

import control
import numpy as np
import scipy.linalg
from scipy.integrate import solve_ivp

# The paper's parameters (docs/model.md, "State, conventions, parameters").
PAPER = dict(M=0.5, m=0.2, l=0.3, I=0.006, g=10.0, c=0.0, b=0.0)

STATE = ("x", "x_dot", "theta", "theta_dot")
GAINS = ("K_x", "K_x_dot", "K_theta", "K_theta_dot")
WEIGHTS = ("q_x", "q_x_dot", "q_theta", "q_theta_dot")


def plant_params(**overrides):
    """The seven physical parameters, the paper's values unless overridden."""
    p = dict(PAPER)
    for k, v in overrides.items():
        if k in p:
            p[k] = float(v)
    return p


def rhs(w, F, p):
    """Nonlinear plant, docs/model.md eq. 5 solved for the accelerations."""
    M, m, l, I, g, c, b = (p[k] for k in ("M", "m", "l", "I", "g", "c", "b"))
    _, xd, th, thd = w
    J = I + m * l * l
    S = M + m
    s, co = math.sin(th), math.cos(th)
    D = J * S - (m * l * co) ** 2
    f1 = F - b * xd + m * l * thd * thd * s
    f2 = m * g * l * s - c * thd
    xdd = (J * f1 - m * l * co * f2) / D
    thdd = (S * f2 - m * l * co * f1) / D
    return np.array([xd, xdd, thd, thdd])


def energy(x_dot, theta, theta_dot, p):
    """E = 1/2 S x_d^2 + m l x_d th_d cos th + 1/2 J th_d^2 + m g l cos th (works on arrays)."""
    M, m, l, I, g = (p[k] for k in ("M", "m", "l", "I", "g"))
    J = I + m * l * l
    S = M + m
    return (0.5 * S * x_dot**2 + m * l * x_dot * theta_dot * np.cos(theta)
            + 0.5 * J * theta_dot**2 + m * g * l * np.cos(theta))


def horizontal_momentum(x_dot, theta, theta_dot, p):
    """S x_d + m l cos(th) th_d, conserved when F = b = 0."""
    return (p["M"] + p["m"]) * x_dot + p["m"] * p["l"] * np.cos(theta) * theta_dot


def linearization(p):
    """A, B of docs/model.md eq. 21-25 (upright equilibrium)."""
    M, m, l, I, g, c, b = (p[k] for k in ("M", "m", "l", "I", "g", "c", "b"))
    J = I + m * l * l
    S = M + m
    q = S * J - m * m * l * l
    A = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [0.0, -J * b / q, -m * m * l * l * g / q, m * l * c / q],
        [0.0, 0.0, 0.0, 1.0],
        [0.0, m * l * b / q, S * m * g * l / q, -S * c / q],
    ])
    B = np.array([[0.0], [J / q], [0.0], [-m * l / q]])
    return A, B


def lqr_gain(p, q_diag=(1.0, 1.0, 1.0, 1.0), r=1.0):
    """Infinite-horizon gain K (u = -K w) from python-control, cross-checked with scipy's CARE."""
    A, B = linearization(p)
    Q = np.diag(np.asarray(q_diag, dtype=float))
    R = np.array([[float(r)]])
    K, _, _ = control.lqr(A, B, Q, R)
    K = np.asarray(K, dtype=float).ravel()
    P = scipy.linalg.solve_continuous_are(A, B, Q, R)
    K2 = np.linalg.solve(R, B.T @ P).ravel()
    assert np.allclose(K, K2, rtol=1e-8, atol=1e-10), (K, K2)
    return K


class FiniteHorizonGain:
    """K(t) of the finite-horizon LQR on [t0, t0 + T], P(t0 + T) = terminal_weight * Q.

    The Riccati differential equation is integrated backward with scipy's DOP853 at tight
    tolerances (dP/dtau = A'P + PA - PBR^-1B'P + Q, tau = t0 + T - t)."""

    def __init__(self, p, q_diag=(1.0, 1.0, 1.0, 1.0), r=1.0, horizon=10.0, terminal_weight=0.0,
                 t0=0.0):
        A, B = linearization(p)
        Q = np.diag(np.asarray(q_diag, dtype=float))
        self.B, self.r, self.T, self.t0 = B, float(r), float(horizon), float(t0)

        def f(_tau, y):
            P = y.reshape(4, 4)
            d = A.T @ P + P @ A - (P @ B) @ (B.T @ P) / self.r + Q
            d = 0.5 * (d + d.T)
            return d.ravel()

        P_T = terminal_weight * Q
        self.sol = solve_ivp(f, (0.0, self.T), P_T.ravel(), method="DOP853",
                             rtol=1e-12, atol=1e-12, dense_output=True)
        assert self.sol.success, self.sol.message

    def __call__(self, t):
        tau = self.t0 + self.T - t
        tau = min(max(tau, 0.0), self.T)
        P = self.sol.sol(tau).reshape(4, 4)
        return (self.B.T @ P).ravel() / self.r


def closed_loop_reference(w0, p, K=None, t_span=(0.0, 10.0), x_ref=0.0, F_dist=0.0):
    """The continuous closed loop (F = -K (w - w_ref), or F = 0 for K=None) by DOP853, tight tolerances.

    Returns scipy's OdeResult with a dense output; sol.sol(t) is the state at t."""
    w_ref = np.array([x_ref, 0.0, 0.0, 0.0])
    if K is None:
        def f(_t, w):
            return rhs(w, F_dist, p)
    else:
        K = np.asarray(K, dtype=float)

        def f(_t, w):
            return rhs(w, -float(K @ (w - w_ref)) + F_dist, p)
    sol = solve_ivp(f, t_span, np.asarray(w0, dtype=float), method="DOP853",
                    rtol=1e-12, atol=1e-12, dense_output=True)
    assert sol.success, sol.message
    return sol


def rk2_open_loop(w0, F, p, H, h):
    """One communication step H of the plant as the contract defines it: n = ceil(H/h) equal explicit
    midpoint substeps (docs/model.md eq. 20) with the input F held. Used to check exact substep counts."""
    n = max(1, math.ceil(H / h - 1e-9))
    dt = H / n
    w = np.asarray(w0, dtype=float)
    for _ in range(n):
        k1 = rhs(w, F, p)
        w = w + dt * rhs(w + 0.5 * dt * k1, F, p)
    return w


def gain_error(K, K_ref):
    """||K - K_ref|| / ||K_ref|| (2-norm over the four gains)."""
    K, K_ref = np.asarray(K, dtype=float), np.asarray(K_ref, dtype=float)
    return float(np.linalg.norm(K - K_ref) / np.linalg.norm(K_ref))


def wrap_angle(a):
    """Map an angle to (-pi, pi]."""
    return -((-np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi)
