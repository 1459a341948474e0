"""Sampled swing-up: SwingUpController + InvertedPendulum co-simulated with fmpy's FMU2Slave from
hanging at rest, for a grid of communication steps H and both stepping orders:

- Gauss-Seidel: the controller steps first on the plant's state at t, the plant then steps with
  the controller's force held over [t, t + H] (a zero-order hold without delay);
- Jacobi: both step from the values at t, then exchange (the force one step late, as libcosim).

A run comes up when the pendulum is balanced at the end (wrapped |theta| and |x| below 0.05 at
the last communication point up to 20 s, the sweeps' classification) with one switch to balancing. With --readme README.md the
result is written into the README's block <!-- swing_up_sampled -->.

    .venv/bin/python examples/swing_up_sampled.py [--fmu-dir target/fmu] [--readme README.md]
"""

import argparse
import math
import re
import shutil
import tempfile
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

STATE = ("x", "x_dot", "theta", "theta_dot")
STEPS_MS = (1, 2, 3, 4, 5, 6, 7, 8, 10, 15, 20)
STOP = 20.0
TOL = 0.05
ORDERS = ("Gauss-Seidel", "Jacobi")


class Slave:
    def __init__(self, fmu, name):
        self.dir = tempfile.mkdtemp(prefix=f"swing-{name}-")
        extract(fmu, self.dir)
        md = read_model_description(fmu)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.dir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def set(self, **values):
        self.fmu.setReal([self.vr[n] for n in values], list(values.values()))

    def free(self):
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def wrap(theta):
    return theta - 2 * math.pi * round(theta / (2 * math.pi))


def run(fmu_dir, H, order, theta0=math.pi):
    """One co-simulation from (0, 0, theta0, 0): (comes up, catch time or None, switches)."""
    plant = Slave(str(Path(fmu_dir) / "InvertedPendulum.fmu"), "plant")
    controller = Slave(str(Path(fmu_dir) / "SwingUpController.fmu"), "controller")
    try:
        n = int(STOP / H + 1e-9)  # whole steps up to STOP (20 s is not a multiple of 3 ms)
        for s in (plant, controller):
            s.fmu.setupExperiment(startTime=0.0)
        plant.set(x_start=0.0, x_dot_start=0.0, theta_start=theta0, theta_dot_start=0.0)
        controller.set(theta=theta0)
        for s in (plant, controller):
            s.fmu.enterInitializationMode()
            s.fmu.exitInitializationMode()
        mode_vr = [controller.vr["mode"]]
        modes, catch = [controller.fmu.getInteger(mode_vr)[0]], None
        force = controller.get("F")[0]
        for i in range(n):
            t = i * H
            controller.set(**dict(zip(STATE, plant.get(*STATE))))
            if order == "Gauss-Seidel":
                controller.fmu.doStep(t, H)
                plant.set(F=controller.get("F")[0])
                plant.fmu.doStep(t, H)
            else:
                plant.set(F=force)
                controller.fmu.doStep(t, H)
                plant.fmu.doStep(t, H)
                force = controller.get("F")[0]
            modes.append(controller.fmu.getInteger(mode_vr)[0])
            if catch is None and modes[-1] == 1:
                catch = t + H
        x, theta = plant.get("x", "theta")
    finally:
        plant.free()
        controller.free()
    switches = sum(a != b for a, b in zip(modes, modes[1:]))
    up = abs(wrap(theta)) < TOL and abs(x) < TOL and switches == 1
    return up, catch, switches


def sweep(fmu_dir):
    """{order: [(H in ms, comes up, catch, switches)]} over STEPS_MS."""
    return {order: [(h, *run(fmu_dir, h / 1000, order)) for h in STEPS_MS] for order in ORDERS}


def block(results):
    parts = []
    for order, rows in results.items():
        up = [h for h, ok, _, _ in rows if ok]
        largest = max((h for h in up if all(ok for g, ok, _, _ in rows if g <= h)), default=None)
        failed = [f"{h}" for h, ok, _, _ in rows if not ok]
        parts.append(f"{order}: it comes up for every H up to {largest} ms"
                     + (f" (not at H = {', '.join(failed)} ms)" if failed else "") + ".")
    steps = ", ".join(str(h) for h in STEPS_MS)
    return (f"Over H = {steps} ms (20 s from hanging at rest): " + " ".join(parts))


def wrap_text(text, width=100):
    lines, line = [], ""
    for word in text.split():
        if line and len(line) + 1 + len(word) > width:
            lines.append(line)
            line = word
        else:
            line = f"{line} {word}" if line else word
    return "\n".join(lines + [line])


def rewrite(readme, text):
    pattern = re.compile(r"(<!-- swing_up_sampled -->\n).*?(<!-- /swing_up_sampled -->)", re.S)
    assert pattern.search(readme), "the README has no block <!-- swing_up_sampled -->"
    return pattern.sub(lambda m: m[1] + wrap_text(text) + "\n" + m[2], readme)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fmu-dir", default="target/fmu")
    parser.add_argument("--readme")
    args = parser.parse_args()
    results = sweep(args.fmu_dir)
    for order, rows in results.items():
        for h, ok, catch, switches in rows:
            print(f"{order:12s} H = {h:2d} ms: {'up' if ok else 'not up'}, catch {catch}, switches {switches}")
    text = block(results)
    print(text)
    if args.readme:
        path = Path(args.readme)
        path.write_text(rewrite(path.read_text(), text))


if __name__ == "__main__":
    main()
