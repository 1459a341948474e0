//! The tools beside the pendulum-fmu FMUs; the FMU runtime (`pendulum_fmu`: physics, models, the
//! FMI layer) knows nothing of them.
//!
//! - [`package`]: writes the `.fmu` archives (used by the CLI's `export`);
//! - [`master`]: a fixed-step FMI 2.0 Co-Simulation master for any FMU (the CLI's `simulate`);
//! - [`figures`]: the paper's figures, the co-simulation error study and the FMI cross-check
//!   files, computed by running the exported FMUs through [`master`];
//! - [`pendulum_system`]: the plant + controller system of our FMUs (the master knows no model);
//! - [`sweep`]: parameter sweeps over an FMU, run by the master on every core.

pub mod figures;
pub mod master;
pub mod package;
pub mod pendulum_system;
pub mod sweep;
