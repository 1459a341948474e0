//! The status every FMI function answers: `fmi2Status` and `fmi3Status` are one C enum with the
//! same values 0..4 (OK, Warning, Discard, Error, Fatal); FMI 2.0's Pending (5) is its own.

use std::os::raw::c_int;

/// `fmi2Status` / `fmi3Status` (a C enum, passed as int).
pub type Status = c_int;
pub const OK: Status = 0;
pub const WARNING: Status = 1;
pub const DISCARD: Status = 2;
pub const ERROR: Status = 3;
pub const FATAL: Status = 4;

/// The standard whose C ABI an instance was created through: it names the functions, the states
/// and the variable types in messages, and marks the FMU states it hands out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Standard {
    Fmi2,
    Fmi3,
}

impl Standard {
    /// "FMI 2.0" or "FMI 3.0", for messages.
    pub fn name(self) -> &'static str {
        match self {
            Standard::Fmi2 => "FMI 2.0",
            Standard::Fmi3 => "FMI 3.0",
        }
    }

    /// The name of the FMU-state argument in this standard's headers, for messages.
    pub fn fmu_state_argument(self) -> &'static str {
        match self {
            Standard::Fmi2 => "FMUstate",
            Standard::Fmi3 => "FMUState",
        }
    }
}

/// An FMI function of the shared core, by its name in each standard.
#[derive(Clone, Copy, Debug)]
pub struct Function {
    pub fmi2: &'static str,
    pub fmi3: &'static str,
}

impl Function {
    pub fn name(self, standard: Standard) -> &'static str {
        match standard {
            Standard::Fmi2 => self.fmi2,
            Standard::Fmi3 => self.fmi3,
        }
    }
}

macro_rules! functions {
    ($($id:ident = $fmi2:literal, $fmi3:literal;)*) => {
        /// The functions the core answers for, in both standards.
        pub mod function {
            use super::Function;
            $(pub const $id: Function = Function { fmi2: $fmi2, fmi3: $fmi3 };)*
        }
    };
}

functions! {
    SET_DEBUG_LOGGING = "fmi2SetDebugLogging", "fmi3SetDebugLogging";
    // FMI 3.0 has no fmi3SetupExperiment: fmi3EnterInitializationMode carries its arguments.
    SETUP_EXPERIMENT = "fmi2SetupExperiment", "fmi3EnterInitializationMode";
    ENTER_INITIALIZATION_MODE = "fmi2EnterInitializationMode", "fmi3EnterInitializationMode";
    EXIT_INITIALIZATION_MODE = "fmi2ExitInitializationMode", "fmi3ExitInitializationMode";
    TERMINATE = "fmi2Terminate", "fmi3Terminate";
    RESET = "fmi2Reset", "fmi3Reset";
    GET_REAL = "fmi2GetReal", "fmi3GetFloat64";
    SET_REAL = "fmi2SetReal", "fmi3SetFloat64";
    GET_STRING = "fmi2GetString", "fmi3GetString";
    SET_STRING = "fmi2SetString", "fmi3SetString";
    DO_STEP = "fmi2DoStep", "fmi3DoStep";
    ENTER_EVENT_MODE = "fmi2EnterEventMode", "fmi3EnterEventMode";
    NEW_DISCRETE_STATES = "fmi2NewDiscreteStates", "fmi3UpdateDiscreteStates";
    ENTER_CONTINUOUS_TIME_MODE = "fmi2EnterContinuousTimeMode", "fmi3EnterContinuousTimeMode";
    COMPLETED_INTEGRATOR_STEP = "fmi2CompletedIntegratorStep", "fmi3CompletedIntegratorStep";
    SET_TIME = "fmi2SetTime", "fmi3SetTime";
    SET_CONTINUOUS_STATES = "fmi2SetContinuousStates", "fmi3SetContinuousStates";
    GET_DERIVATIVES = "fmi2GetDerivatives", "fmi3GetContinuousStateDerivatives";
    GET_CONTINUOUS_STATES = "fmi2GetContinuousStates", "fmi3GetContinuousStates";
    GET_NOMINALS = "fmi2GetNominalsOfContinuousStates", "fmi3GetNominalsOfContinuousStates";
    GET_EVENT_INDICATORS = "fmi2GetEventIndicators", "fmi3GetEventIndicators";
    GET_DIRECTIONAL_DERIVATIVE = "fmi2GetDirectionalDerivative", "fmi3GetDirectionalDerivative";
    GET_ADJOINT_DERIVATIVE = "fmi2GetDirectionalDerivative", "fmi3GetAdjointDerivative";
    GET_FMU_STATE = "fmi2GetFMUstate", "fmi3GetFMUState";
    SET_FMU_STATE = "fmi2SetFMUstate", "fmi3SetFMUState";
    FREE_FMU_STATE = "fmi2FreeFMUstate", "fmi3FreeFMUState";
    SERIALIZED_FMU_STATE_SIZE = "fmi2SerializedFMUstateSize", "fmi3SerializedFMUStateSize";
    SERIALIZE_FMU_STATE = "fmi2SerializeFMUstate", "fmi3SerializeFMUState";
    DESERIALIZE_FMU_STATE = "fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState";
}
