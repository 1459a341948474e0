"""Row 4's peer: the closed loop of InvertedPendulumLqr (nonlinear cart-pole of docs/model.md, LQR law
u = -K (w - w_ref) at both stages of the explicit midpoint rule, ceil(H/h) substeps per
communication step) written in plain Python and exported as an FMI 2.0 Co-Simulation FMU with
pythonfmu (`pythonfmu build -f InvertedPendulumLqrPy.py`). The gain is a parameter (default: the
paper's example 4, Q = I, R = 1, docs/model.md's K), since row 4 measures the step, not the design.
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class InvertedPendulumLqrPy(Fmi2Slave):
    author = "pendulum-fmu benches"
    description = "Cart-pole + LQR closed loop in pure Python (benchmark peer)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.M, self.m, self.l, self.I, self.g = 0.5, 0.2, 0.3, 0.006, 10.0
        self.c, self.b, self.h = 0.0, 0.0, 0.001
        self.K_x, self.K_x_dot, self.K_theta, self.K_theta_dot = (
            -1.0, -1.9332623, -20.687509, -3.9492311)
        self.x_ref = 0.0
        self.x, self.x_dot, self.theta, self.theta_dot = -2.0, 2.0, 1.0, 0.0
        self.F = 0.0
        for name in ("M", "m", "l", "I", "g", "c", "b", "h",
                     "K_x", "K_x_dot", "K_theta", "K_theta_dot"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self.register_variable(Real("x_ref", causality=Fmi2Causality.input))
        for name in ("x", "x_dot", "theta", "theta_dot", "F"):
            self.register_variable(Real(name, causality=Fmi2Causality.output))

    def _force(self, w):
        return -(self.K_x * (w[0] - self.x_ref) + self.K_x_dot * w[1]
                 + self.K_theta * w[2] + self.K_theta_dot * w[3])

    def _rhs(self, w, force):
        m, l = self.m, self.l
        j = self.I + m * l * l
        s = self.M + m
        sn, cs = math.sin(w[2]), math.cos(w[2])
        ml = m * l
        det = j * s - ml * ml * cs * cs
        cart = force - self.b * w[1] + ml * w[3] * w[3] * sn
        pole = ml * self.g * sn - self.c * w[3]
        return (w[1], (j * cart - ml * cs * pole) / det, w[3], (s * pole - ml * cs * cart) / det)

    def do_step(self, current_time, step_size):
        n = max(1, math.ceil(step_size / self.h * (1.0 - 1e-9)))
        dt = step_size / n
        w = (self.x, self.x_dot, self.theta, self.theta_dot)
        for _ in range(n):
            k1 = self._rhs(w, self._force(w))
            mid = tuple(w[i] + 0.5 * dt * k1[i] for i in range(4))
            k2 = self._rhs(mid, self._force(mid))
            w = tuple(w[i] + dt * k2[i] for i in range(4))
        self.x, self.x_dot, self.theta, self.theta_dot = w
        self.F = self._force(w)
        return True
