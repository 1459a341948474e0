"""Simulate the closed-loop FMU with your own start values and parameters (fmpy.simulate_fmu).

The paper's example 3: the cart position is not weighted (q_x = 0), the pendulum starts at
theta = 0.5 rad; the controller balances it and the cart drifts to a stop.

    python examples/simulate_start_values.py
"""

from pathlib import Path

from fmpy import simulate_fmu

FMU = Path(__file__).resolve().parents[1] / "target" / "fmu" / "InvertedPendulumLqr.fmu"

result = simulate_fmu(
    str(FMU),
    start_values={"x": 0.0, "x_dot": 0.0, "theta": 0.5, "theta_dot": 0.0, "q_x": 0.0},
    stop_time=10.0,
    output_interval=0.01,
    output=["x", "x_dot", "theta", "F", "K_theta"],
)

final = result[-1]
print(f"K_theta = {final['K_theta']:.5f} (docs/model.md: -17.86601)")
print(f"peak |F| = {abs(result['F']).max():.3f} N")
print(f"final: t={final['time']:.2f} x={final['x']:.6f} x_dot={final['x_dot']:.3e} theta={final['theta']:.3e}")
