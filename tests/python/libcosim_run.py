"""Helper for test_libcosim.py: co-simulates with libcosim (libcosimpy) in its own process, since
libcosim aborts the whole process on an FMU error, and prints the result as JSON on the last line.

    python libcosim_run.py fmus FMU_DIR STEP STOP [THETA0]   # InvertedPendulum + LqrController,
                                                             # example 4 (or theta(0) = THETA0)
    python libcosim_run.py ssp SSP_PATH STEP STOP   # the exported SSP (plant at example 4)
    python libcosim_run.py swing FMU_DIR STEP STOP  # InvertedPendulum + SwingUpController,
                                                    # from hanging at rest

The result: {"mode", "step", "time": [...], "x": [...], "theta": [...], "F": [...]}, one sample per
communication point (the state after each step, libcosim's fixed-step algorithm). When a step
fails, the result up to there with "error" (libcosim's message), and exit status 1.
"""

import json
import sys

from libcosimpy import CosimConstants
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave
from libcosimpy._internal import get_last_error_message

NANOS = 1_000_000_000
STATE = ["x", "x_dot", "theta", "theta_dot"]
EXAMPLE4 = {"x": -2.0, "x_dot": 2.0, "theta": 1.0, "theta_dot": 0.0}


def references(execution, index):
    return {v.name.decode(): v.reference for v in execution.slave_variables(index)}


def build_from_fmus(fmu_dir, step, start, controller_fmu="LqrController"):
    execution = CosimExecution.from_step_size(step_size=int(round(step * NANOS)))
    plant = execution.add_local_slave(
        CosimLocalSlave(fmu_path=f"{fmu_dir}/InvertedPendulum.fmu", instance_name="plant")
    )
    controller = execution.add_local_slave(
        CosimLocalSlave(fmu_path=f"{fmu_dir}/{controller_fmu}.fmu", instance_name="controller")
    )
    for index in (plant, controller):
        if index < 0:
            raise RuntimeError("libcosim could not add an FMU")
    p, c = references(execution, plant), references(execution, controller)
    for name, value in start.items():
        if not execution.real_initial_value(plant, p[name], value):
            raise RuntimeError(f"cannot set plant.{name}")
    for name in ("q_x", "q_x_dot", "q_theta", "q_theta_dot", "r"):
        if not execution.real_initial_value(controller, c[name], 1.0):
            raise RuntimeError(f"cannot set controller.{name}")
    for name in STATE:
        if execution.connect_real_variables(plant, p[name], controller, c[name]) != CosimConstants.success:
            raise RuntimeError(f"cannot connect plant.{name} -> controller.{name}")
    if execution.connect_real_variables(controller, c["F"], plant, p["F"]) != CosimConstants.success:
        raise RuntimeError("cannot connect controller.F -> plant.F")
    return execution, plant, controller


def build_from_ssp(ssp, step):
    execution = CosimExecution.from_ssp_file(ssp_path=ssp, step_size=int(round(step * NANOS)))
    infos = {info.name.decode(): info.index for info in execution.slave_infos()}
    return execution, infos["plant"], infos["controller"]


def main():
    mode, path, step, stop = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
    # Warnings too (libcosim logs to stdout, before the JSON line): it would report there an SSP
    # parameter binding it does not apply (one to a variable that is not a parameter or input).
    log_output_level(CosimLogLevel.WARNING)
    if mode == "fmus":
        start = dict(EXAMPLE4)
        if len(sys.argv) > 5:
            start.update(x=0.0, x_dot=0.0, theta=float(sys.argv[5]))
        execution, plant, controller = build_from_fmus(path, step, start)
    elif mode == "swing":
        hanging = {"x": 0.0, "x_dot": 0.0, "theta": 3.141592653589793, "theta_dot": 0.0}
        execution, plant, controller = build_from_fmus(path, step, hanging, "SwingUpController")
    elif mode == "ssp":
        execution, plant, controller = build_from_ssp(path, step)
    else:
        raise SystemExit(f"unknown mode {mode}")
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    p, c = references(execution, plant), references(execution, controller)
    out = {"mode": mode, "step": step, "time": [], "x": [], "theta": [], "F": []}
    steps = int(round(stop / step))
    for n in range(1, steps + 1):
        if not execution.step():
            out["error"] = f"libcosim step {n} failed: {get_last_error_message()}"
            print(json.dumps(out))
            sys.exit(1)
        x, theta = observer.last_real_values(plant, [p["x"], p["theta"]])
        (force,) = observer.last_real_values(controller, [c["F"]])
        out["time"].append(n * step)
        out["x"].append(x)
        out["theta"].append(theta)
        out["F"].append(force)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
