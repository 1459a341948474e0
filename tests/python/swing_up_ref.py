"""An independent implementation of the swing-up law (docs/model.md, "Swing-up"), numpy and scipy
only: the Co-Simulation scheme (explicit-midpoint RK2, the mode and the sign s updated at each
substep's start and held over its two stages) and an event-located solution (scipy's solve_ivp
with the three event indicators, the discrete part switched at each event). Nothing here calls
our code; the tests compare the FMUs against it."""

import math

import numpy as np
import scipy.linalg
from scipy.integrate import solve_ivp

PAPER = dict(M=0.5, m=0.2, l=0.3, I=0.006, g=10.0, c=0.0, b=0.0)
LAW = dict(k_energy=5.0, a_max=8.0, k_x=0.5, k_x_dot=1.0, theta_catch=0.3, theta_release=0.6, F_max=10.0)
SWINGING, BALANCING = 0, 1


def wrap(theta):
    """theta - 2 pi round(theta / (2 pi)), on scalars or arrays (|wrap| is what matters)."""
    return theta - 2 * np.pi * np.round(theta / (2 * np.pi))


def pump_sign(w):
    """-1 if theta_dot cos(theta) < 0, else +1 (0 and -0.0 give +1; numpy's sign would give 0)."""
    return -1.0 if w[3] * math.cos(w[2]) < 0 else 1.0


def swing_energy(theta, theta_dot, p=PAPER):
    J = p["I"] + p["m"] * p["l"] ** 2
    return 0.5 * J * theta_dot ** 2 + p["m"] * p["g"] * p["l"] * (np.cos(theta) - 1)


def balancing_gain(p=PAPER, q=(1.0, 1.0, 1.0, 1.0), r=1.0):
    """The infinite-horizon LQR gain (u = -K w) of the upright linearisation, by scipy's CARE."""
    M, m, l, I, g, c, b = (p[k] for k in ("M", "m", "l", "I", "g", "c", "b"))
    J, S = I + m * l * l, M + m
    d = S * J - (m * l) ** 2
    A = np.array([[0, 1, 0, 0],
                  [0, -J * b / d, -(m * l) ** 2 * g / d, m * l * c / d],
                  [0, 0, 0, 1],
                  [0, m * l * b / d, S * m * g * l / d, -S * c / d]])
    B = np.array([[0], [J / d], [0], [-m * l / d]])
    P = scipy.linalg.solve_continuous_are(A, B, np.diag(q), np.array([[r]]))
    return (B.T @ P / r).ravel()


def accelerations(w, F, p=PAPER):
    """The plant solved for (x_dd, theta_dd), written from the two equations of motion."""
    M, m, l, I, g, c, b = (p[k] for k in ("M", "m", "l", "I", "g", "c", "b"))
    _, xd, th, thd = w
    J, S, ml = I + m * l * l, M + m, m * l
    mass = np.array([[S, ml * math.cos(th)], [ml * math.cos(th), J]])
    rhs = np.array([F - b * xd + ml * thd ** 2 * math.sin(th), ml * g * math.sin(th) - c * thd])
    return np.linalg.solve(mass, rhs)


def force(w, mode, s, K, x_ref=0.0, p=PAPER, law=LAW):
    """The law's force for the held (mode, s), clamped to F_max."""
    if mode == BALANCING:
        F = -K @ (np.array([w[0] - x_ref, w[1], wrap(w[2]), w[3]]))
    else:
        m, l, J = p["m"], p["l"], p["I"] + p["m"] * p["l"] ** 2
        pump = np.clip(law["k_energy"] * swing_energy(w[2], w[3], p) * s, -law["a_max"], law["a_max"])
        a = pump - law["k_x"] * (w[0] - x_ref) - law["k_x_dot"] * w[1]
        # The force for x_dd = a: solve the cart's equation with theta_dd from the pendulum's.
        theta_dd = (m * l * p["g"] * math.sin(w[2]) - p["c"] * w[3] - m * l * math.cos(w[2]) * a) / J
        F = ((p["M"] + m) * a + m * l * math.cos(w[2]) * theta_dd + p["b"] * w[1]
             - m * l * w[3] ** 2 * math.sin(w[2]))
    return float(np.clip(F, -law["F_max"], law["F_max"]))


def next_mode(mode, theta, law=LAW):
    angle = abs(wrap(theta))
    if mode == SWINGING and angle < law["theta_catch"]:
        return BALANCING
    if mode == BALANCING and angle > law["theta_release"]:
        return SWINGING
    return mode


def start_mode(theta, law=LAW):
    return BALANCING if abs(wrap(theta)) < law["theta_catch"] else SWINGING


def cosim(w0, T, h=1e-3, p=PAPER, law=LAW, x_ref=0.0):
    """The Co-Simulation scheme: arrays t, w (n+1 x 4), mode and F at every substep's end, as
    the FMU reports them after a step (the force at the new state, the discrete part still the
    one held over the substep; at t = 0 the start's)."""
    K = balancing_gain(p)
    n = int(round(T / h))
    w = np.array(w0, dtype=float)
    mode = start_mode(w[2], law)
    ts, ws, modes = [0.0], [w.copy()], [mode]

    def f(w, mode, s):
        F = force(w, mode, s, K, x_ref, p, law)
        xdd, thdd = accelerations(w, F, p)
        return np.array([w[1], xdd, w[3], thdd]), F

    forces = [f(w, mode, pump_sign(w))[1]]
    for i in range(n):
        mode, s = next_mode(mode, w[2], law), pump_sign(w)
        k1, _ = f(w, mode, s)
        k2, _ = f(w + 0.5 * h * k1, mode, s)
        w = w + h * k2
        ts.append((i + 1) * h)
        ws.append(w.copy())
        modes.append(mode)
        forces.append(f(w, mode, s)[1])
    return np.array(ts), np.array(ws), np.array(modes), np.array(forces)


def event_located(w0, T, p=PAPER, law=LAW, x_ref=0.0, rtol=1e-10, atol=1e-12):
    """Model Exchange's solution: solve_ivp with the discrete part held between events, located
    on |wrap(theta)| - theta_catch, |wrap(theta)| - theta_release and (swinging) theta_dot
    cos(theta); at each event the mode and s are updated. Returns w(t) (a function of an array
    of times, from the dense output of each piece) and the event times with the mode after each."""
    K = balancing_gain(p)
    w = np.array(w0, dtype=float)
    mode, s = start_mode(w[2], law), pump_sign(w)
    t = 0.0
    pieces, events = [], []

    def rhs(_t, w):
        xdd, thdd = accelerations(w, force(w, mode, s, K, x_ref, p, law), p)
        return [w[1], xdd, w[3], thdd]

    def catch(_t, w):
        return abs(wrap(w[2])) - law["theta_catch"]

    def release(_t, w):
        return abs(wrap(w[2])) - law["theta_release"]

    def pump(_t, w):
        return w[3] * math.cos(w[2]) if mode == SWINGING else 1.0

    for e in (catch, release, pump):
        e.terminal = True
    while t < T:
        sol = solve_ivp(rhs, (t, T), w, method="DOP853", rtol=rtol, atol=atol,
                        events=(catch, release, pump), dense_output=True, max_step=0.01)
        pieces.append((sol.t[0], sol.sol))
        w, t = sol.y[:, -1].copy(), sol.t[-1]
        if sol.status == 1:
            # An event: step just past the root (so that it is on its far side, and not found
            # again at once), then update the discrete part there.
            w = w + 1e-9 * np.array(rhs(t, w))
            t += 1e-9
            mode, s = next_mode(mode, w[2], law), pump_sign(w)
            events.append((t, mode))
    starts = np.array([start for start, _ in pieces])

    def at(times):
        which = np.searchsorted(starts, times, side="right") - 1
        return np.array([pieces[max(i, 0)][1](t) for i, t in zip(which, times)])

    return at, events


def balanced_from(t, x, theta, x_ref=0.0, tol=0.01):
    """The first time from which |wrap(theta)| < tol and |x - x_ref| < tol to the end (None if
    not balanced at the end)."""
    ok = (np.abs(wrap(np.asarray(theta))) < tol) & (np.abs(np.asarray(x) - x_ref) < tol)
    if not ok[-1]:
        return None
    bad = np.nonzero(~ok)[0]
    return float(t[0] if len(bad) == 0 else t[bad[-1] + 1])
