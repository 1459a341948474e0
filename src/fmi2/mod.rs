#![allow(non_upper_case_globals)] // the FMI names of the C constants
//! The FMI 2.0 Co-Simulation layer: C types, the exported functions, the per-instance state
//! machine and logging. It serves any [`Model`]; it knows nothing about pendulums.

pub mod exports;
pub mod generated;
#[cfg(test)]
mod generic_tests;
pub mod instance;
pub mod logger;
pub mod model;
pub mod types;
pub mod variables;

pub use model::{Clock, EventUpdate, Model, ModelError, ModelFactory, StepOutcome, ValueArray};
pub use variables::{Causality, Initial, ModelInfo, Variability, VariableInfo, VariableKind};
