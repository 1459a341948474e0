//! pendulum-fmu: the cart-pole inverted pendulum of X. Chen's paper, balanced by an LQR controller,
//! as FMI 2.0 Co-Simulation FMUs.
//!
//! Layers, each knowing nothing of the one above it:
//! - [`physics`]: the equations of motion, RK2, the Riccati equation and the LQR gain (pure maths);
//! - [`models`]: one small file per FMU, a handful of hooks over the physics and the variables that
//!   `build.rs` generates from `modelDescription/*.xml`;
//! - [`fmi2`]: the FMI 2.0 C ABI, the state machine and the logger, knowing no pendulum;
//! - [`package`]: writes the `.fmu` archives (used by the CLI);
//! - [`figures`]: the paper's figures, the co-simulation error study and the FMI cross-check
//!   files, computed by running the exported FMUs through [`master`] (used by the CLI).

pub mod figures;
pub mod fmi2;
pub mod master;
pub mod models;
pub mod package;
pub mod physics;
pub mod sweep;
pub mod text;

/// The models the exported FMI functions serve (the FMI layer asks for them by GUID); in the
/// library's own tests, the test models too.
pub(crate) fn registered_models() -> &'static [fmi2::ModelFactory] {
    #[cfg(test)]
    return models::test_models::REGISTRY_WITH_TEST_MODELS;
    #[cfg(not(test))]
    models::REGISTRY
}
