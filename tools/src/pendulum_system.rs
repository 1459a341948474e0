//! The pendulum's plant + controller system, built from the exported FMUs for the master (which
//! knows no model): the `simulate --system pendulum-lqr` run, the figures' sampled-controller
//! runs, the sweeps of the system and `InvertedPendulumLqr.ssp`.

use crate::master::ssp::{self, read_model_description, SspComponent};
use crate::master::{Component, Connection, System};
use std::path::{Path, PathBuf};

/// The file name of the SSP the export writes.
pub const PENDULUM_LQR_SSP: &str = "InvertedPendulumLqr.ssp";

/// The plant's state, wired to the controller's inputs of the same names.
const STATE: [&str; 4] = ["x", "x_dot", "theta", "theta_dot"];

/// The plant + controller of this project, from the FMUs in `fmu_dir`: instances `controller`
/// (LqrController.fmu, stepped first) and `plant` (InvertedPendulum.fmu), the plant's state
/// `x, x_dot, theta, theta_dot` wired to the controller's inputs of the same names and the
/// controller's `F` to the plant's `F`.
pub fn pendulum_lqr(fmu_dir: &Path) -> System {
    let c = |from: (&str, &str), to: (&str, &str)| Connection {
        from: (from.0.into(), from.1.into()),
        to: (to.0.into(), to.1.into()),
    };
    let mut connections: Vec<Connection> = STATE
        .iter()
        .map(|v| c(("plant", v), ("controller", v)))
        .collect();
    connections.push(c(("controller", "F"), ("plant", "F")));
    System {
        components: vec![
            Component {
                name: "controller".into(),
                path: fmu_dir.join("LqrController.fmu"),
            },
            Component {
                name: "plant".into(),
                path: fmu_dir.join("InvertedPendulum.fmu"),
            },
        ],
        connections,
    }
}

/// Writes `<fmu_dir>/InvertedPendulumLqr.ssp` from the FMUs in `fmu_dir`: components `controller`
/// (LqrController.fmu, first: the Gauss–Seidel order) and `plant` (InvertedPendulum.fmu), wired as
/// [`pendulum_lqr`]; every parameter at its default (the paper's values) and the plant's
/// initial state (its parameters `x_start`, ..., `theta_dot_start`) at InvertedPendulumLqr's
/// defaults (the paper's example 4), so the SSP reproduces the closed-loop FMU's default run with
/// a sampled controller.
pub fn write_ssp(fmu_dir: &Path) -> Result<PathBuf, String> {
    let controller = read_model_description(&fmu_dir.join("LqrController.fmu"))?;
    let plant = read_model_description(&fmu_dir.join("InvertedPendulum.fmu"))?;
    let closed = read_model_description(&fmu_dir.join("InvertedPendulumLqr.fmu"))?;
    let mut plant = SspComponent::at_defaults("plant", "resources/InvertedPendulum.fmu", &plant);
    // The initial state through the start parameters (`theta_start` sets `theta`): importers
    // such as libcosim apply SSP bindings to parameters and inputs only, not to outputs.
    for name in STATE {
        let start = closed
            .variable(name)
            .and_then(|v| v.start.clone())
            .ok_or_else(|| format!("InvertedPendulumLqr has no start value for {name}"))?;
        let parameter = format!("{name}_start");
        let bound = plant
            .parameters
            .iter_mut()
            .find(|(p, _, _)| *p == parameter)
            .ok_or_else(|| format!("InvertedPendulum has no parameter {parameter}"))?;
        bound.2 = start;
    }
    let components = [
        SspComponent::at_defaults("controller", "resources/LqrController.fmu", &controller),
        plant,
    ];
    let de = closed.default_experiment;
    let xml = ssp::ssd_xml(
        "InvertedPendulumLqr",
        &components,
        &pendulum_lqr(fmu_dir).connections,
        de.start_time.unwrap_or(0.0),
        de.stop_time.unwrap_or(10.0),
    );
    let resources: Vec<(String, PathBuf)> = ["LqrController.fmu", "InvertedPendulum.fmu"]
        .iter()
        .map(|fmu| (format!("resources/{fmu}"), fmu_dir.join(fmu)))
        .collect();
    let path = fmu_dir.join(PENDULUM_LQR_SSP);
    ssp::write_archive(&path, &xml, &resources)?;
    Ok(path)
}
