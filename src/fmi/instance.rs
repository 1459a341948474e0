//! One FMU instance: the FMI state machines (Co-Simulation and Model Exchange, FMI 2.0 and
//! FMI 3.0) around a [`Model`], written once; the standard it was created through only names
//! the functions, states and types in its messages and marks its FMU states.
//!
//! Every method checks the call against the state table of the standard (FMI 2.0.4, 4.2.4;
//! FMI 3.0, 3.2 and 4.2) and its arguments, and answers with a status; the rule for faults is one
//! and simple: a call that is refused returns `fmi2Error`/`fmi3Error`, logs a message naming the
//! function and the reason, changes no variable, and puts the instance into the Error state (from
//! which Reset and FreeInstance lead out). A model whose state stops being finite ends the step:
//! FMI 2.0 with `fmi2Discard` (state StepFailed, `fmi2Terminated` true), FMI 3.0 as
//! [`Instance::do_step_fmi3`] explains. FMI 3.0's Step Mode is FMI 2.0's Step Complete.

use super::logger::{Logger, CATEGORY_CALLS};
use super::model::{sum_of_partials, Clock, EventUpdate, Model, StepOutcome};
use super::status::{function, Function, Standard, Status, DISCARD, ERROR, OK, WARNING};
use super::variables::{Causality, Initial, ModelInfo, Variability, VariableInfo, VariableKind};
use crate::text::Number;

/// The states of the FMI 2.0 state machines (Co-Simulation and Model Exchange) that this FMU can
/// be in (no asynchronous steps, so never Step In Progress or Step Canceled; nothing is fatal).
/// The discriminants are the codes of the serialized FMU state: keep them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    Instantiated = 0,
    InitializationMode = 1,
    StepComplete = 2,
    StepFailed = 3,
    Terminated = 4,
    Error = 5,
    EventMode = 6,
    ContinuousTimeMode = 7,
}

impl State {
    const fn bit(self) -> u8 {
        1 << self as u8
    }

    /// The state's name in `standard`'s state machine (FMI 3.0 calls Step Complete "Step Mode";
    /// Step Failed is its Step Mode after `terminateSimulation`, where no step follows; FMI 3.0
    /// has no Error state: "If any function called in super state FMU State Settable returns
    /// fmi3Error, the FMU enters state Terminated" (2.3), so every call allowed in Error is one
    /// Terminated allows, and the reverse).
    pub fn name_in(self, standard: Standard) -> &'static str {
        match (standard, self) {
            (Standard::Fmi3, State::StepComplete) => "Step Mode",
            (Standard::Fmi3, State::StepFailed) => "Step Mode after terminateSimulation",
            (Standard::Fmi3, State::Error) => "Terminated (after fmi3Error)",
            _ => self.name(),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            State::Instantiated => "Instantiated",
            State::InitializationMode => "Initialization Mode",
            State::StepComplete => "Step Complete",
            State::StepFailed => "Step Failed",
            State::Terminated => "Terminated",
            State::Error => "Error",
            State::EventMode => "Event Mode",
            State::ContinuousTimeMode => "Continuous-Time Mode",
        }
    }
}

/// What [`Instance::count`] counts.
#[derive(Clone, Copy, Debug)]
pub enum Count {
    EventIndicators,
    ContinuousStates,
}

/// Which interface an instance was instantiated for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interface {
    ModelExchange,
    CoSimulation,
}

/// The states in which a function may be called, as the standard's tables say (Co-Simulation
/// states are never reached by a Model Exchange instance and vice versa, so one mask serves both).
pub mod allowed {
    use super::State::*;
    pub const ANY: u8 = Instantiated.bit()
        | InitializationMode.bit()
        | StepComplete.bit()
        | StepFailed.bit()
        | Terminated.bit()
        | Error.bit()
        | EventMode.bit()
        | ContinuousTimeMode.bit();
    pub const SETUP_EXPERIMENT: u8 = Instantiated.bit();
    pub const ENTER_INITIALIZATION: u8 = Instantiated.bit();
    pub const EXIT_INITIALIZATION: u8 = InitializationMode.bit();
    pub const TERMINATE: u8 =
        StepComplete.bit() | StepFailed.bit() | EventMode.bit() | ContinuousTimeMode.bit();
    pub const GET: u8 = InitializationMode.bit()
        | StepComplete.bit()
        | StepFailed.bit()
        | Terminated.bit()
        | Error.bit()
        | EventMode.bit()
        | ContinuousTimeMode.bit();
    /// FMI 3.0 also allows `fmi3Get{VariableType}` in Instantiated: its table for that state
    /// has "Get variable start values as defined in modelDescription.xml | fmi3Get{VariableType}"
    /// (2.3, "State: Instantiated"); FMI 2.0's table does not allow fmi2GetXXX there.
    pub const GET_FMI3: u8 = Instantiated.bit() | GET;
    pub const SET: u8 = Instantiated.bit()
        | InitializationMode.bit()
        | StepComplete.bit()
        | EventMode.bit()
        | ContinuousTimeMode.bit();
    pub const DO_STEP: u8 = StepComplete.bit();
    pub const STATUS: u8 = StepComplete.bit() | StepFailed.bit() | Terminated.bit();
    pub const SET_INPUT_DERIVATIVES: u8 =
        Instantiated.bit() | InitializationMode.bit() | StepComplete.bit();
    pub const GET_OUTPUT_DERIVATIVES: u8 =
        StepComplete.bit() | StepFailed.bit() | Terminated.bit() | Error.bit();
    pub const DIRECTIONAL_DERIVATIVE: u8 = GET;
    // Model Exchange only.
    /// FMI 2.0's table (4.3.1) also lets Event Mode enter Event Mode again.
    pub const ENTER_EVENT_MODE: u8 = EventMode.bit() | ContinuousTimeMode.bit();
    /// FMI 3.0 lists `fmi3EnterEventMode` among the allowed calls of Continuous-Time Mode only
    /// (3.2.1, "State: Continuous-Time Mode"; Event Mode's list in 2.3 does not have it), and
    /// this FMU's Co-Simulation has no Event Mode (`hasEventMode = false`).
    pub const ENTER_EVENT_MODE_FMI3: u8 = ContinuousTimeMode.bit();
    pub const NEW_DISCRETE_STATES: u8 = EventMode.bit();
    pub const ENTER_CONTINUOUS_TIME_MODE: u8 = EventMode.bit();
    pub const COMPLETED_INTEGRATOR_STEP: u8 = ContinuousTimeMode.bit();
    pub const SET_TIME: u8 = EventMode.bit() | ContinuousTimeMode.bit();
    pub const SET_CONTINUOUS_STATES: u8 = ContinuousTimeMode.bit();
    pub const GET_EVENT_INDICATORS: u8 = InitializationMode.bit()
        | EventMode.bit()
        | ContinuousTimeMode.bit()
        | Terminated.bit()
        | Error.bit();
    pub const GET_CONTINUOUS_STATES: u8 = GET_EVENT_INDICATORS;
    pub const GET_DERIVATIVES: u8 =
        EventMode.bit() | ContinuousTimeMode.bit() | Terminated.bit() | Error.bit();
    /// FMI 3.0 also allows `fmi3GetContinuousStateDerivatives` in Initialization Mode (2.3,
    /// "State: Initialization Mode": "See fmi3GetContinuousStateDerivatives for Model Exchange
    /// only").
    pub const GET_DERIVATIVES_FMI3: u8 = InitializationMode.bit() | GET_DERIVATIVES;
    pub const GET_NOMINALS: u8 = Instantiated.bit()
        | EventMode.bit()
        | ContinuousTimeMode.bit()
        | Terminated.bit()
        | Error.bit();
    /// FMI 3.0 allows `fmi3GetNominalsOfContinuousStates` in Initialization Mode, in the super
    /// state Initialized (Event Mode, Continuous-Time Mode) and in Terminated, not in
    /// Instantiated (2.3, the allowed calls of each state), where FMI 2.0 allows it.
    pub const GET_NOMINALS_FMI3: u8 = InitializationMode.bit()
        | EventMode.bit()
        | ContinuousTimeMode.bit()
        | Terminated.bit()
        | Error.bit();
    /// `fmi3GetNumberOfContinuousStates` and `fmi3GetNumberOfEventIndicators` (FMI 3.0 only) are
    /// allowed calls of two states: Instantiated, where 2.3 ("State: Instantiated") defines them,
    /// and Event Mode, whose list has them ("Not allowed in Co-Simulation and Scheduled
    /// Execution"). No other state lists them: not Initialization Mode, Continuous-Time Mode or
    /// Terminated (so not after an error either, which leads to Terminated). The numbers are in
    /// modelDescription.xml, "alleviating the need to call this function" (2.3): fmpy 0.3.32's
    /// simulate_fmu never calls them.
    pub const COUNT: u8 = Instantiated.bit() | EventMode.bit();
}

/// What `fmi3DoStep` answers: its status and output arguments (`eventHandlingNeeded` is always
/// false: this FMU handles its events inside the step, `hasEventMode = false`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    pub status: Status,
    pub terminate_simulation: bool,
    pub early_return: bool,
    pub last_successful_time: f64,
}

/// How a communication step ended, before a standard words the answer.
enum Advance {
    Completed(Status),
    Diverged {
        last_successful_time: f64,
        reason: String,
    },
}

/// The refusal of a function of the other interface.
#[cold]
#[inline(never)]
fn wrong_interface(function: &str, interface: Interface) -> Refusal {
    let (wanted, have) = match interface {
        Interface::CoSimulation => ("Co-Simulation", "Model Exchange"),
        Interface::ModelExchange => ("Model Exchange", "Co-Simulation"),
    };
    Refusal::new(
        function,
        format!("a {wanted} function, but this instance was instantiated for {have}"),
    )
}

/// Tolerance for comparing times given by a master with our own: masters accumulate rounding
/// (3 x 0.1 != 0.3), so a relative 1e-9 of the time scale is accepted as equal.
pub fn time_tolerance(scale: f64) -> f64 {
    1e-9 * scale.abs().max(1.0)
}

const MAGIC: u64 = 0x7065_6e64_756c_756d; // "pendulum"

/// A call refused: the FMI function and why. It stays a value until the instance answers it
/// ([`Instance::refuse`]): logged as `function: message`, the Error state, `fmi2Error`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Refusal {
    pub function: String,
    pub message: String,
}

impl Refusal {
    pub fn new(function: &str, message: impl Into<String>) -> Self {
        Refusal {
            function: function.to_string(),
            message: message.into(),
        }
    }
}

/// The warnings for start-parameter pairs whose two sides were both set, to different values,
/// before initialization ended (`sets`: value reference and value, in the order set). The last
/// one set is the one used: setting `NAME_start` sets `NAME` too, setting `NAME` leaves
/// `NAME_start` alone.
fn start_pair_conflicts(info: &ModelInfo, sets: &[(u32, f64)]) -> Vec<String> {
    let last_set = |vr: u32| {
        sets.iter()
            .rposition(|(r, _)| *r == vr)
            .map(|k| (k, sets[k].1))
    };
    let name = |vr: u32| info.variable(vr).map_or("?", |v| v.name);
    info.start_parameters
        .iter()
        .filter_map(|&(p, v)| {
            let ((kp, start), (kv, direct)) = (last_set(p)?, last_set(v)?);
            if start == direct {
                return None;
            }
            let (used, used_name) = if kp > kv { (start, name(p)) } else { (direct, name(v)) };
            let (direct, start, used) = (Number(direct), Number(start), Number(used));
            Some(format!(
                "{} = {direct} and {} = {start} were both set before initialization; {} = {used} is used ({used_name} was set last)",
                name(v),
                name(p),
                name(v),
            ))
        })
        .collect()
}

/// Never report a non-finite value as OK: values set within range can still overflow what is
/// computed from them (the energy of a state of 1e200).
fn not_finite(name: &str, value: f64) -> String {
    let value = Number(value);
    format!("{name} = {value}: the value computed from the current values is not finite (they are too large)")
}

/// Why `variable` cannot be a known (`is_known`) or an unknown of `fmi2GetDirectionalDerivative`
/// now, if it cannot. Unknowns: outputs and state derivatives (in Initialization Mode also
/// calculated parameters). Knowns: inputs, continuous states and the independent variable (in
/// Initialization Mode also every initial="exact" variable: parameters, state outputs).
fn partial_role_refusal(
    info: &ModelInfo,
    variable: &VariableInfo,
    is_known: bool,
    initializing: bool,
    real: &str,
) -> Option<String> {
    if variable.kind != VariableKind::Real {
        return Some(format!(
            "{} is not a {real} variable ({}): directional derivatives are of and by {real} variables",
            variable.name,
            variable.kind.name()
        ));
    }
    let vr = variable.value_reference;
    let fits = if is_known {
        matches!(
            variable.causality,
            Causality::Input | Causality::Independent
        ) || info.continuous_states.contains(&vr)
            || (initializing && variable.initial == Some(Initial::Exact))
    } else {
        variable.causality == Causality::Output
            || info.derivatives.contains(&vr)
            || (initializing && variable.causality == Causality::CalculatedParameter)
    };
    if fits {
        None
    } else if is_known && variable.causality == Causality::Parameter {
        Some(format!(
            "{} is a parameter: parameters are knowns in Initialization Mode only (of the InitialUnknowns); after it they are fixed",
            variable.name
        ))
    } else {
        Some(format!(
            "{} cannot be {} (the unknowns are outputs and state derivatives; the knowns are inputs, continuous states and the independent variable, and in Initialization Mode also the parameters and other variables with initial=\"exact\")",
            variable.name,
            if is_known { "a known" } else { "an unknown" }
        ))
    }
}

/// `knowns` with each `NAME_start` parameter replaced by `NAME`, the variable it sets: a partial
/// with respect to one is the partial with respect to the other.
fn set_by_start_parameters(info: &ModelInfo, knowns: &[u32]) -> Vec<u32> {
    knowns
        .iter()
        .map(|&known| {
            info.start_parameters
                .iter()
                .find(|(start, _)| *start == known)
                .map_or(known, |&(_, set)| set)
        })
        .collect()
}

pub struct Instance {
    magic: u64,
    model: Box<dyn Model>,
    create: fn() -> Box<dyn Model>,
    info: &'static ModelInfo,
    pub logger: Logger,
    standard: Standard,
    interface: Interface,
    state: State,
    start_time: f64,
    stop_time: Option<f64>,
    time: f64,
    terminated: bool,
    /// The strings the last `fmi2GetString` handed out: they live until the next call.
    strings_out: Vec<std::ffi::CString>,
    /// FMI 3.0 Co-Simulation: the importer's `earlyReturnAllowed`.
    early_return_allowed: bool,
    /// Before initialization ends: the values set for either side of a start-parameter pair
    /// (`NAME`, `NAME_start`), in the order they were set, to warn when both disagree.
    start_pair_sets: Vec<(u32, f64)>,
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: `self.magic` is a valid, aligned field of a live value; the volatile write keeps
        // the store, so that a call on a freed instance is more likely to be recognised.
        unsafe { std::ptr::write_volatile(&mut self.magic, 0) };
    }
}

impl Instance {
    /// An FMI 2.0 instance.
    pub fn new(create: fn() -> Box<dyn Model>, logger: Logger, interface: Interface) -> Self {
        Self::of_standard(Standard::Fmi2, create, logger, interface)
    }

    /// An instance created through `standard`'s C ABI.
    pub fn of_standard(
        standard: Standard,
        create: fn() -> Box<dyn Model>,
        logger: Logger,
        interface: Interface,
    ) -> Self {
        let model = create();
        let info = model.info();
        Instance {
            magic: MAGIC,
            model,
            create,
            info,
            logger,
            standard,
            interface,
            state: State::Instantiated,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            terminated: false,
            strings_out: Vec::new(),
            early_return_allowed: false,
            start_pair_sets: Vec::new(),
        }
    }

    /// Whether this memory looks like a live instance (a cheap guard against foreign pointers).
    pub fn is_valid(&self) -> bool {
        self.magic == MAGIC
    }

    pub fn state(&self) -> State {
        self.state
    }

    /// Sets what `fmi3InstantiateCoSimulation` was told (an argument of the instantiation, so
    /// fmi3Reset keeps it).
    pub fn set_early_return_allowed(&mut self, allowed: bool) {
        self.early_return_allowed = allowed;
    }

    /// `fmi3GetNumberOfEventIndicators` and `fmi3GetNumberOfContinuousStates`.
    pub fn count(&mut self, function: &str, what: Count) -> Result<usize, Status> {
        match self.check_model_exchange(function, allowed::COUNT) {
            Ok(()) => Ok(match what {
                Count::EventIndicators => self.info.event_indicators,
                Count::ContinuousStates => self.info.continuous_states.len(),
            }),
            Err(refusal) => Err(self.refuse(refusal)),
        }
    }

    pub fn standard(&self) -> Standard {
        self.standard
    }

    pub fn interface(&self) -> Interface {
        self.interface
    }

    /// `function`'s name in this instance's standard.
    pub fn name(&self, function: Function) -> &'static str {
        function.name(self.standard)
    }

    /// The name of a variable type in this instance's standard (FMI 3.0's Float64 and Int32 are
    /// FMI 2.0's Real and Integer).
    pub fn type_name(&self, kind: VariableKind) -> &'static str {
        match (self.standard, kind) {
            (Standard::Fmi3, VariableKind::Real) => "Float64",
            (Standard::Fmi3, VariableKind::Integer) => "Int32",
            _ => kind.name(),
        }
    }

    /// The states a call is allowed in, where the two standards' state machines differ.
    fn by_standard(&self, fmi2: u8, fmi3: u8) -> u8 {
        match self.standard {
            Standard::Fmi2 => fmi2,
            Standard::Fmi3 => fmi3,
        }
    }

    /// The prefix of this instance's function names, `fmi2` or `fmi3`.
    fn prefix(&self) -> &'static str {
        match self.standard {
            Standard::Fmi2 => "fmi2",
            Standard::Fmi3 => "fmi3",
        }
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    /// The one clock, as the model's hooks are given it.
    fn clock(&self) -> Clock {
        Clock {
            start: self.start_time,
            now: self.time,
        }
    }

    pub fn info(&self) -> &'static ModelInfo {
        self.info
    }

    /// Logs a call trace under `logCalls`, formatting only when that category is on.
    #[inline(always)]
    pub fn trace(&self, message: impl FnOnce() -> String) {
        if self.logger.calls_enabled() {
            self.trace_now(message);
        }
    }

    /// The message of [`Instance::trace`], once the category is known to be on (out of line:
    /// the common call has the category off).
    #[cold]
    #[inline(never)]
    fn trace_now(&self, message: impl FnOnce() -> String) {
        self.logger.log_in(CATEGORY_CALLS, OK, &message());
    }

    /// `M (vr 0) = 0.5, m (vr 1) = 0.2`: the call trace's variables, each named beside its
    /// value reference (a reference the model lacks says so).
    pub fn assignments<T: std::fmt::Display>(
        &self,
        vrs: &[u32],
        values: impl IntoIterator<Item = T>,
    ) -> String {
        vrs.iter()
            .zip(values)
            .map(|(vr, value)| match self.info.variable(*vr) {
                Some(v) => format!("{} (vr {vr}) = {value}", v.name),
                None => format!("unknown (vr {vr}) = {value}"),
            })
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Refuses a call: logs why, enters the Error state, answers fmi2Error.
    pub fn fail(&mut self, function: &str, message: &str) -> Status {
        self.logger.log(ERROR, &format!("{function}: {message}"));
        self.state = State::Error;
        ERROR
    }

    /// Answers a refusal: [`Instance::fail`] with its function and message.
    pub fn refuse(&mut self, refusal: Refusal) -> Status {
        self.fail(&refusal.function, &refusal.message)
    }

    /// Runs `body`, whose every check may refuse the call with `?`; a refusal is logged and
    /// answered by [`Instance::refuse`], anything else is the body's status.
    #[inline(always)]
    fn answering(&mut self, body: impl FnOnce(&mut Self) -> Result<Status, Refusal>) -> Status {
        match body(self) {
            Ok(status) => status,
            Err(refusal) => self.refuse(refusal),
        }
    }

    /// Checks that `function` may be called in the current state.
    #[inline]
    pub fn check_state(&self, function: &str, allowed: u8) -> Result<(), Refusal> {
        if allowed & self.state.bit() != 0 {
            Ok(())
        } else {
            Err(self.not_allowed_in_state(function))
        }
    }

    #[cold]
    #[inline(never)]
    fn not_allowed_in_state(&self, function: &str) -> Refusal {
        Refusal::new(
            function,
            format!("not allowed in state {}", self.state.name_in(self.standard)),
        )
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Status {
        self.answering(|i| {
            i.check_state(i.name(function::SET_DEBUG_LOGGING), allowed::ANY)?;
            match i.logger.set_debug_logging(on, categories) {
                Ok(()) => Ok(OK),
                Err(message) => Err(Refusal::new(i.name(function::SET_DEBUG_LOGGING), message)),
            }
        })
    }

    pub fn setup_experiment(&mut self, start_time: f64, stop_time: Option<f64>) -> Status {
        self.answering(|i| {
            let f = i.name(function::SETUP_EXPERIMENT);
            i.check_state(f, allowed::SETUP_EXPERIMENT)?;
            i.set_experiment(f, start_time, stop_time)?;
            Ok(OK)
        })
    }

    /// The experiment's times (`fmi2SetupExperiment`, the arguments of
    /// `fmi3EnterInitializationMode`): a finite start, a finite stop not before it.
    fn set_experiment(
        &mut self,
        f: &str,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<(), Refusal> {
        if !start_time.is_finite() {
            return Err(Refusal::new(
                f,
                format!("startTime = {} must be finite", Number(start_time)),
            ));
        }
        if let Some(stop) = stop_time {
            if !stop.is_finite() || stop < start_time {
                return Err(Refusal::new(
                    f,
                    format!(
                        "stopTime = {} must be finite and >= startTime = {}",
                        Number(stop),
                        Number(start_time)
                    ),
                ));
            }
        }
        self.start_time = start_time;
        self.stop_time = stop_time;
        self.time = start_time;
        Ok(())
    }

    /// `fmi3EnterInitializationMode`: FMI 2.0's fmi2SetupExperiment and
    /// fmi2EnterInitializationMode in one call (the tolerance is ignored: this FMU integrates with
    /// a fixed step).
    pub fn enter_initialization_mode_at(
        &mut self,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Status {
        self.answering(|i| {
            let f = i.name(function::ENTER_INITIALIZATION_MODE);
            i.check_state(f, allowed::ENTER_INITIALIZATION)?;
            i.set_experiment(f, start_time, stop_time)?;
            i.state = State::InitializationMode;
            Ok(OK)
        })
    }

    pub fn enter_initialization_mode(&mut self) -> Status {
        self.answering(|i| {
            i.check_state(
                i.name(function::ENTER_INITIALIZATION_MODE),
                allowed::ENTER_INITIALIZATION,
            )?;
            i.state = State::InitializationMode;
            Ok(OK)
        })
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        self.answering(|i| {
            let f = i.name(function::EXIT_INITIALIZATION_MODE);
            i.check_state(f, allowed::EXIT_INITIALIZATION)?;
            let clock = Clock {
                start: i.start_time,
                now: i.start_time,
            };
            match i.model.exit_initialization(&clock) {
                Ok(()) => {
                    i.time = i.start_time;
                    i.state = match i.interface {
                        Interface::CoSimulation => State::StepComplete,
                        Interface::ModelExchange => State::EventMode,
                    };
                    let conflicts = start_pair_conflicts(i.info, &i.start_pair_sets);
                    i.start_pair_sets.clear();
                    for conflict in &conflicts {
                        i.logger.log(WARNING, &format!("{f}: {conflict}"));
                    }
                    Ok(if conflicts.is_empty() { OK } else { WARNING })
                }
                Err(message) => Err(Refusal::new(f, message.to_string())),
            }
        })
    }

    pub fn terminate(&mut self) -> Status {
        self.answering(|i| {
            i.check_state(i.name(function::TERMINATE), allowed::TERMINATE)?;
            i.state = State::Terminated;
            Ok(OK)
        })
    }

    /// Back to the state right after fmi2Instantiate, with every start value.
    pub fn reset(&mut self) -> Status {
        self.answering(|i| {
            i.check_state(i.name(function::RESET), allowed::ANY)?;
            i.model = (i.create)();
            i.state = State::Instantiated;
            i.start_time = 0.0;
            i.stop_time = None;
            i.time = 0.0;
            i.terminated = false;
            i.start_pair_sets.clear();
            Ok(OK)
        })
    }

    #[inline]
    fn variable(&mut self, function: &str, vr: u32) -> Result<&'static VariableInfo, Refusal> {
        match self.info.variable(vr) {
            Some(v) => Ok(v),
            None => Err(self.unknown_reference(function, vr)),
        }
    }

    #[cold]
    #[inline(never)]
    fn unknown_reference(&self, function: &str, vr: u32) -> Refusal {
        Refusal::new(
            function,
            format!(
                "unknown value reference {vr} (model {} has {}references 0 to {})",
                self.info.model_identifier,
                if self.info.has_kind(VariableKind::Integer)
                    || self.info.has_kind(VariableKind::Boolean)
                {
                    String::new()
                } else {
                    format!("{} ", self.type_name(VariableKind::Real))
                },
                self.info.variables.len().saturating_sub(1)
            ),
        )
    }

    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Status {
        self.answering(|i| {
            let f = i.name(function::GET_REAL);
            i.check_state(f, i.by_standard(allowed::GET, allowed::GET_FMI3))?;
            for (vr, value) in vrs.iter().zip(values.iter_mut()) {
                let variable = i.variable_of(f, *vr, VariableKind::Real)?;
                if variable.causality == Causality::Independent {
                    // The independent variable is the instance's time, kept here for both interfaces.
                    *value = i.time;
                    continue;
                }
                match i.model.get_real(*vr, &i.clock()) {
                    Ok(v) if v.is_finite() => *value = v,
                    Ok(v) => return Err(Refusal::new(f, not_finite(variable.name, v))),
                    Err(message) => {
                        return Err(Refusal::new(f, format!("{}: {message}", variable.name)))
                    }
                }
            }
            Ok(OK)
        })
    }

    /// Whether a variable may be set in the current state (FMI 2.0.4, 4.2.4 and 2.2.7).
    fn settable(&self, v: &VariableInfo) -> bool {
        let has_start = matches!(v.initial, Some(Initial::Exact) | Some(Initial::Approx));
        match self.state {
            State::Instantiated => {
                v.variability != Variability::Constant
                    && (has_start || v.causality == Causality::Input)
            }
            State::InitializationMode => {
                v.variability != Variability::Constant
                    && (v.initial == Some(Initial::Exact) || v.causality == Causality::Input)
            }
            State::StepComplete | State::EventMode => {
                v.causality == Causality::Input
                    || (v.causality == Causality::Parameter
                        && v.variability == Variability::Tunable)
            }
            State::ContinuousTimeMode => {
                v.causality == Causality::Input && v.variability == Variability::Continuous
            }
            _ => false,
        }
    }

    /// The variable `vr`, refused unless it is of `kind` (each type has its own functions).
    #[inline]
    fn variable_of(
        &mut self,
        function: &str,
        vr: u32,
        kind: VariableKind,
    ) -> Result<&'static VariableInfo, Refusal> {
        let variable = self.variable(function, vr)?;
        if variable.kind == kind {
            Ok(variable)
        } else {
            Err(self.wrong_kind(function, variable))
        }
    }

    #[cold]
    #[inline(never)]
    fn wrong_kind(&self, function: &str, variable: &VariableInfo) -> Refusal {
        Refusal::new(
            function,
            format!(
                "{} is a {} variable: use {prefix}Get{}/{prefix}Set{}",
                variable.name,
                self.type_name(variable.kind),
                self.type_name(variable.kind),
                self.type_name(variable.kind),
                prefix = self.prefix(),
            ),
        )
    }

    /// Refuses setting `vr` now unless it is a settable variable of `kind`.
    fn check_settable(
        &mut self,
        function: &str,
        vr: u32,
        kind: VariableKind,
    ) -> Result<&'static VariableInfo, Refusal> {
        let variable = self.variable_of(function, vr, kind)?;
        if variable.causality == Causality::Independent {
            let why = format!(
                "{} is the independent variable (causality independent): it cannot be set with {function}; its value is the instance's time, given by {}'s startTime, {} (Model Exchange) and {} (Co-Simulation)",
                variable.name,
                self.name(function::SETUP_EXPERIMENT),
                self.name(function::SET_TIME),
                self.name(function::DO_STEP),
            );
            return Err(Refusal::new(function, why));
        }
        if !self.settable(variable) {
            let why = format!(
                "{} ({:?}, {:?}) cannot be set in state {}",
                variable.name,
                variable.causality,
                variable.variability,
                self.state.name_in(self.standard)
            );
            return Err(Refusal::new(function, why));
        }
        Ok(variable)
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        self.answering(|i| {
            let f = i.name(function::SET_REAL);
            i.check_state(f, allowed::SET)?;
            // Check everything first, so that a refused call changes nothing.
            for (vr, value) in vrs.iter().zip(values) {
                let variable = i.check_settable(f, *vr, VariableKind::Real)?;
                if !value.is_finite() {
                    return Err(Refusal::new(
                        f,
                        format!(
                            "{} = {value} refused: every value must be finite",
                            variable.name
                        ),
                    ));
                }
            }
            let initializing = matches!(i.state, State::Instantiated | State::InitializationMode);
            for (vr, value) in vrs.iter().zip(values) {
                i.model.set_real(*vr, *value);
                let paired = i
                    .info
                    .start_parameters
                    .iter()
                    .any(|(p, v)| *p == *vr || *v == *vr);
                if initializing && paired {
                    // The last value of each reference, in the order set: bounded by the pairs.
                    i.start_pair_sets.retain(|(r, _)| r != vr);
                    i.start_pair_sets.push((*vr, *value));
                }
            }
            Ok(OK)
        })
    }

    /// The checks of an Integer or Boolean access: state, then (for a model without such
    /// variables, with the message it always had) the kind of every reference.
    fn check_typed_access(
        &mut self,
        function: &str,
        allowed: u8,
        kind: VariableKind,
        vrs: &[u32],
    ) -> Result<(), Refusal> {
        if !self.info.has_kind(kind) {
            return self.check_no_such_variables(function, allowed, vrs);
        }
        self.check_state(function, allowed)
    }

    /// `fmi2GetInteger` (as `i32`) and `fmi2GetBoolean` (0 or 1): the declared variables of that
    /// type, from the model's hooks.
    pub fn get_discrete(
        &mut self,
        function: &str,
        kind: VariableKind,
        vrs: &[u32],
        values: &mut [i32],
    ) -> Status {
        self.answering(|i| {
            let allowed = i.by_standard(allowed::GET, allowed::GET_FMI3);
            i.check_typed_access(function, allowed, kind, vrs)?;
            let clock = i.clock();
            for (vr, value) in vrs.iter().zip(values.iter_mut()) {
                let variable = i.variable_of(function, *vr, kind)?;
                let got = match kind {
                    VariableKind::Boolean => i.model.get_boolean(*vr, &clock).map(i32::from),
                    _ => i.model.get_integer(*vr, &clock),
                };
                match got {
                    Ok(v) => *value = v,
                    Err(message) => {
                        return Err(Refusal::new(
                            function,
                            format!("{}: {message}", variable.name),
                        ))
                    }
                }
            }
            Ok(OK)
        })
    }

    /// `fmi2SetInteger` and `fmi2SetBoolean` (any non-zero is true, as in C): all checked first,
    /// so that a refused call changes nothing.
    pub fn set_discrete(
        &mut self,
        function: &str,
        kind: VariableKind,
        vrs: &[u32],
        values: &[i32],
    ) -> Status {
        self.answering(|i| {
            i.check_typed_access(function, allowed::SET, kind, vrs)?;
            for vr in vrs {
                i.check_settable(function, *vr, kind)?;
            }
            for (vr, value) in vrs.iter().zip(values) {
                match kind {
                    VariableKind::Boolean => i.model.set_boolean(*vr, *value != 0),
                    _ => i.model.set_integer(*vr, *value),
                }
            }
            Ok(OK)
        })
    }

    /// The checks of an access to variables of a type the model has none of: any reference is
    /// unknown (and zero references are fine).
    fn check_no_such_variables(
        &self,
        function: &str,
        allowed: u8,
        vrs: &[u32],
    ) -> Result<(), Refusal> {
        self.check_state(function, allowed)?;
        match vrs.first() {
            None => Ok(()),
            Some(vr) => Err(Refusal::new(
                function,
                format!(
                    "unknown value reference {vr}: this model has only {} variables",
                    self.type_name(VariableKind::Real)
                ),
            )),
        }
    }

    /// `fmi2GetString`: the declared String variables, from the model's hooks. The pointers stay
    /// valid until the next call on this instance (FMI 2.0, 2.1.7).
    pub fn get_string(
        &mut self,
        vrs: &[u32],
        values: &mut [*const std::os::raw::c_char],
    ) -> Status {
        self.answering(|i| {
            let f = i.name(function::GET_STRING);
            let allowed = i.by_standard(allowed::GET, allowed::GET_FMI3);
            i.check_typed_access(f, allowed, VariableKind::String, vrs)?;
            let clock = i.clock();
            let mut texts = Vec::with_capacity(vrs.len());
            for vr in vrs {
                let variable = i.variable_of(f, *vr, VariableKind::String)?;
                let text = i
                    .model
                    .get_string(*vr, &clock)
                    .map_err(|m| Refusal::new(f, format!("{}: {m}", variable.name)))?;
                texts.push(super::logger::c_string(&text));
            }
            i.strings_out = texts;
            for (out, text) in values.iter_mut().zip(&i.strings_out) {
                *out = text.as_ptr();
            }
            Ok(OK)
        })
    }

    /// `fmi2SetString`: all checked first, so that a refused call changes nothing.
    pub fn set_string(&mut self, vrs: &[u32], values: &[String]) -> Status {
        self.answering(|i| {
            let f = i.name(function::SET_STRING);
            i.check_typed_access(f, allowed::SET, VariableKind::String, vrs)?;
            for vr in vrs {
                i.check_settable(f, *vr, VariableKind::String)?;
            }
            for (vr, value) in vrs.iter().zip(values) {
                i.model.set_string(*vr, value);
            }
            Ok(OK)
        })
    }

    /// Access to a variable type no model of this FMU has (FMI 3.0's Float32, Int8..UInt64 but
    /// Int32, Binary): any reference is unknown, zero references are fine.
    pub fn access_absent_type(
        &mut self,
        function: &str,
        allowed: u8,
        type_name: &str,
        vrs: &[u32],
    ) -> Status {
        self.answering(|i| {
            i.check_state(function, allowed)?;
            match vrs.first() {
                None => Ok(OK),
                Some(vr) => Err(Refusal::new(
                    function,
                    format!(
                        "unknown value reference {vr}: {} has no {type_name} variables",
                        i.info.model_identifier
                    ),
                )),
            }
        })
    }

    /// String access, and Integer or Boolean access to a model without such variables: any
    /// reference is unknown (and zero references are fine).
    pub fn access_non_real(&mut self, function: &str, allowed: u8, vrs: &[u32]) -> Status {
        self.answering(|i| {
            i.check_no_such_variables(function, allowed, vrs)?;
            Ok(OK)
        })
    }

    #[inline]
    pub fn do_step(&mut self, current_communication_point: f64, step: f64) -> Status {
        // A match rather than `answering`, as in do_step_fmi3: the two standards' steps cost
        // the same, and fmi3DoStep more only by its output arguments (BENCHMARKS.md, row 2).
        let f = self.name(function::DO_STEP);
        match self.advance(f, current_communication_point, step) {
            Ok(Advance::Completed(status)) => status,
            Ok(Advance::Diverged {
                last_successful_time,
                reason,
            }) => {
                self.logger.log(
                    DISCARD,
                    &format!("{f}: {reason}; the outputs hold the last finite state, at t = {}; the simulation cannot continue", Number(last_successful_time)),
                );
                DISCARD
            }
            Err(refusal) => self.refuse(refusal),
        }
    }

    /// `fmi3DoStep`: the step of [`Instance::do_step`], answered with FMI 3.0's output arguments.
    ///
    /// A model whose state stops being finite cannot go on and cannot go back. The standard's
    /// words decide the answer (FMI 3.0.2; 2.2.3 for the statuses, 4.2.1 for fmi3DoStep):
    /// - not fmi3Discard: "The call was not successful and the FMU is in the same state as before
    ///   the call", and fmi3DoStep "can return with fmi3Discard, if the FMU is in the same state
    ///   as before the call, i.e. the output argument values are undefined, but the computation
    ///   may continue". Neither holds: the instance holds its last finite state, within the
    ///   step, and cannot continue.
    /// - fmi3Warning: "A non-critical problem was detected, but the computation may continue. The
    ///   output argument values are defined." The outputs are defined (the last finite state)
    ///   and the message is logged first, as the status requires.
    /// - `terminateSimulation = true`: "When terminateSimulation = fmi3True, the FMU requests to
    ///   stop the simulation." No further step is accepted (the internal state Step Failed:
    ///   FMI 3.0's Step Mode after terminateSimulation); fmi3Terminate leads on.
    /// - `lastSuccessfulTime`: "represents the internal time t_{i+1} of the FMU when fmi3DoStep
    ///   returns, for any value of earlyReturn": the time of the last finite state.
    /// - `earlyReturn = true` only when the importer allowed it: "earlyReturn = fmi3True is only
    ///   allowed if earlyReturnAllowed = fmi3True in fmi3InstantiateCoSimulation", and one of its
    ///   reasons is "expressed by the return arguments eventHandlingNeeded or terminateSimulation
    ///   of fmi3DoStep". The step did end before `currentCommunicationPoint +
    ///   communicationStepSize`. The standard also says "earlyReturn = fmi3True must not be used
    ///   to signal that the requested step was not completed due to an error (e.g. integrator
    ///   encountered division by zero). Instead, the function must return with an error code":
    ///   the divergence is the model's own end (its state left the finite numbers), the request
    ///   to stop that terminateSimulation expresses, not a failure of the call (which would leave
    ///   the outputs undefined), so it is answered as that request.
    #[inline]
    pub fn do_step_fmi3(&mut self, current_communication_point: f64, step: f64) -> StepReport {
        // Written without `answering` and a captured report, and reading earlyReturnAllowed only
        // on divergence: the common case (a completed step) then costs fmi2DoStep's work and the
        // output arguments' stores (BENCHMARKS.md, row 2, instructions).
        let f = self.name(function::DO_STEP);
        let (status, terminate_simulation, early_return) = match self.advance(
            f,
            current_communication_point,
            step,
        ) {
            Ok(Advance::Completed(status)) => (status, false, false),
            Ok(Advance::Diverged {
                last_successful_time,
                reason,
            }) => {
                self.logger.log(
                        WARNING,
                        &format!("{f}: {reason}; the outputs hold the last finite state, at t = {}; the simulation cannot continue (terminateSimulation = true, lastSuccessfulTime = {})", Number(last_successful_time), Number(last_successful_time)),
                    );
                (WARNING, true, self.early_return_allowed)
            }
            Err(refusal) => (self.refuse(refusal), false, false),
        };
        StepReport {
            status,
            terminate_simulation,
            early_return,
            last_successful_time: self.time,
        }
    }

    /// The checks and the work of a communication step of either standard: the time reached,
    /// and on divergence the last finite one (state Step Failed, terminated).
    fn advance(&mut self, f: &str, t: f64, step: f64) -> Result<Advance, Refusal> {
        self.check_interface(f, Interface::CoSimulation)?;
        self.check_state(f, allowed::DO_STEP)?;
        if !t.is_finite() || (t - self.time).abs() > time_tolerance(self.time) {
            return Err(Refusal::new(
                f,
                format!(
                    "currentCommunicationPoint = {} differs from the instance's time {}",
                    Number(t),
                    Number(self.time)
                ),
            ));
        }
        if !(step.is_finite() && step > 0.0) {
            return Err(Refusal::new(
                f,
                format!(
                    "communicationStepSize = {} must be > 0 and finite",
                    Number(step)
                ),
            ));
        }
        if let Some(stop) = self.stop_time {
            if t + step > stop + time_tolerance(stop) {
                return Err(Refusal::new(
                    f,
                    format!(
                        "a step to t = {} goes past the stop time {}",
                        Number(t + step),
                        Number(stop)
                    ),
                ));
            }
        }
        let clock = Clock {
            start: self.start_time,
            now: t,
        };
        match self.model.do_step(&clock, step) {
            Ok(StepOutcome::Completed) => {
                self.time = t + step;
                Ok(Advance::Completed(OK))
            }
            Ok(StepOutcome::CompletedWithWarning(message)) => {
                self.time = t + step;
                self.logger.log(WARNING, &format!("{f}: {message}"));
                Ok(Advance::Completed(WARNING))
            }
            Ok(StepOutcome::Diverged {
                last_successful_time,
                reason,
            }) => {
                self.time = last_successful_time;
                self.terminated = true;
                self.state = State::StepFailed;
                Ok(Advance::Diverged {
                    last_successful_time,
                    reason,
                })
            }
            Err(message) => Err(Refusal::new(f, message.to_string())),
        }
    }

    /// A capability this FMU does not declare.
    pub fn unsupported(&mut self, function: &str, allowed: u8, why: &str) -> Status {
        self.answering(|i| {
            i.check_state(function, allowed)?;
            Err(Refusal::new(function, why))
        })
    }

    /// `fmi2Get*Status`: answers what this FMU knows, and fmi2Discard for a kind it cannot give.
    pub fn status_check(&mut self, function: &str) -> Result<(), Status> {
        self.check_interface(function, Interface::CoSimulation)
            .and_then(|()| self.check_state(function, allowed::STATUS))
            .map_err(|refusal| self.refuse(refusal))
    }

    /// Checks that `function` belongs to the interface this instance was instantiated for.
    #[inline]
    pub fn check_interface(&mut self, function: &str, interface: Interface) -> Result<(), Refusal> {
        if self.interface == interface {
            Ok(())
        } else {
            Err(wrong_interface(function, interface))
        }
    }

    /// The common checks of the Model Exchange functions: interface, then state.
    fn check_model_exchange(&mut self, function: &str, allowed: u8) -> Result<(), Refusal> {
        self.check_interface(function, Interface::ModelExchange)?;
        self.check_state(function, allowed)
    }

    /// `fmi2EnterEventMode`.
    pub fn enter_event_mode(&mut self) -> Status {
        self.answering(|i| {
            let allowed = i.by_standard(allowed::ENTER_EVENT_MODE, allowed::ENTER_EVENT_MODE_FMI3);
            i.check_model_exchange(i.name(function::ENTER_EVENT_MODE), allowed)?;
            i.state = State::EventMode;
            Ok(OK)
        })
    }

    /// `fmi2NewDiscreteStates`: the model updates its discrete states (by default it has none, no
    /// state events and no time events).
    pub fn new_discrete_states(&mut self) -> Result<EventUpdate, Status> {
        let f = self.name(function::NEW_DISCRETE_STATES);
        let clock = self.clock();
        self.check_model_exchange(f, allowed::NEW_DISCRETE_STATES)
            .and_then(|()| {
                self.model
                    .update_discrete_states(&clock)
                    .map_err(|message| Refusal::new(f, message.to_string()))
            })
            .map_err(|refusal| self.refuse(refusal))
    }

    /// `fmi2EnterContinuousTimeMode`.
    pub fn enter_continuous_time_mode(&mut self) -> Status {
        self.answering(|i| {
            i.check_model_exchange(
                i.name(function::ENTER_CONTINUOUS_TIME_MODE),
                allowed::ENTER_CONTINUOUS_TIME_MODE,
            )?;
            i.state = State::ContinuousTimeMode;
            Ok(OK)
        })
    }

    /// `fmi2CompletedIntegratorStep`: no step events; `terminate` when the state the solver
    /// reached is not finite.
    pub fn completed_integrator_step(&mut self) -> Result<bool, Status> {
        let f = self.name(function::COMPLETED_INTEGRATOR_STEP);
        self.check_model_exchange(f, allowed::COMPLETED_INTEGRATOR_STEP)
            .map(|()| false)
            .map_err(|refusal| self.refuse(refusal))
    }

    /// `fmi2SetTime`.
    pub fn set_time(&mut self, time: f64) -> Status {
        self.answering(|i| {
            let f = i.name(function::SET_TIME);
            i.check_model_exchange(f, allowed::SET_TIME)?;
            if !time.is_finite() {
                return Err(Refusal::new(
                    f,
                    format!("time = {} refused: it must be finite", Number(time)),
                ));
            }
            i.time = time;
            Ok(OK)
        })
    }

    fn check_state_count(&mut self, function: &str, n: usize) -> Result<(), Refusal> {
        let expected = self.info.continuous_states.len();
        if n == expected {
            return Ok(());
        }
        Err(Refusal::new(
            function,
            format!(
                "nx = {n}, but {} has {expected} continuous states",
                self.info.model_identifier
            ),
        ))
    }

    /// `fmi2SetContinuousStates`: all of them, all finite, or nothing changes.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> Status {
        self.answering(|i| {
            let f = i.name(function::SET_CONTINUOUS_STATES);
            i.check_model_exchange(f, allowed::SET_CONTINUOUS_STATES)?;
            i.check_state_count(f, x.len())?;
            if let Some(bad) = x.iter().find(|v| !v.is_finite()) {
                return Err(Refusal::new(
                    f,
                    format!("a state value {bad} refused: every value must be finite"),
                ));
            }
            for (vr, value) in i.info.continuous_states.iter().zip(x) {
                i.model.set_real(*vr, *value);
            }
            Ok(OK)
        })
    }

    /// Reads the variables `vrs` (states or their derivatives) into `out`.
    fn read_vector(
        &mut self,
        function: &str,
        allowed: u8,
        vrs: &'static [u32],
        out: &mut [f64],
    ) -> Status {
        self.answering(|i| {
            i.check_model_exchange(function, allowed)?;
            i.check_state_count(function, out.len())?;
            for (vr, value) in vrs.iter().zip(out.iter_mut()) {
                match i.model.get_real(*vr, &i.clock()) {
                    Ok(v) if v.is_finite() => *value = v,
                    Ok(v) => {
                        let name = i.info.variable(*vr).map_or("?", |v| v.name);
                        return Err(Refusal::new(function, not_finite(name, v)));
                    }
                    Err(message) => return Err(Refusal::new(function, message.to_string())),
                }
            }
            Ok(OK)
        })
    }

    /// `fmi2GetDerivatives`.
    pub fn get_derivatives(&mut self, dx: &mut [f64]) -> Status {
        self.read_vector(
            self.name(function::GET_DERIVATIVES),
            self.by_standard(allowed::GET_DERIVATIVES, allowed::GET_DERIVATIVES_FMI3),
            self.info.derivatives,
            dx,
        )
    }

    /// `fmi2GetContinuousStates`.
    pub fn get_continuous_states(&mut self, x: &mut [f64]) -> Status {
        self.read_vector(
            self.name(function::GET_CONTINUOUS_STATES),
            allowed::GET_CONTINUOUS_STATES,
            self.info.continuous_states,
            x,
        )
    }

    /// `fmi2GetNominalsOfContinuousStates`: the nominals the model description declares.
    pub fn get_nominals(&mut self, nominals: &mut [f64]) -> Status {
        self.answering(|i| {
            let f = i.name(function::GET_NOMINALS);
            let allowed = i.by_standard(allowed::GET_NOMINALS, allowed::GET_NOMINALS_FMI3);
            i.check_model_exchange(f, allowed)?;
            i.check_state_count(f, nominals.len())?;
            nominals.copy_from_slice(i.info.nominals);
            Ok(OK)
        })
    }

    /// `fmi2GetEventIndicators`: as many as the description declares, from the model's hook.
    pub fn get_event_indicators(&mut self, indicators: &mut [f64]) -> Status {
        self.answering(|i| {
            let f = i.name(function::GET_EVENT_INDICATORS);
            i.check_model_exchange(f, allowed::GET_EVENT_INDICATORS)?;
            let declared = i.info.event_indicators;
            if indicators.len() != declared {
                let why = if declared == 0 {
                    format!(
                        "ni = {}, but this model has no event indicators (numberOfEventIndicators = 0)",
                        indicators.len()
                    )
                } else {
                    format!(
                        "ni = {}, but {} has {declared} event indicators",
                        indicators.len(),
                        i.info.model_identifier
                    )
                };
                return Err(Refusal::new(f, why));
            }
            let clock = i.clock();
            if let Err(message) = i.model.event_indicators(&clock, indicators) {
                return Err(Refusal::new(f, message.to_string()));
            }
            if let Some(bad) = indicators.iter().find(|v| !v.is_finite()) {
                return Err(Refusal::new(f, not_finite("an event indicator", *bad)));
            }
            Ok(OK)
        })
    }

    pub fn status_not_available(&self, function: &str, kind: std::os::raw::c_int) -> Status {
        self.logger.log(
            DISCARD,
            &format!("{function}: status kind {kind} is not provided by this FMU (it has no asynchronous steps)"),
        );
        DISCARD
    }

    /// `fmi2GetDirectionalDerivative`: `dv_unknown = J dv_known` with `J` the partial
    /// derivatives of `unknowns` with respect to `knowns` in the current mode (FMI 2.0, 2.1.9
    /// and 2.2.8): after initialization, the outputs and state derivatives by the inputs, the
    /// continuous states and the independent variable (time); in Initialization Mode also by
    /// the knowns of the `InitialUnknowns`, the parameters and every other initial="exact"
    /// variable, with time the start time.
    pub fn directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> Status {
        self.answering(|i| {
            let f = i.name(function::GET_DIRECTIONAL_DERIVATIVE);
            let out = i.jacobian_product(f, unknowns, knowns, dv_known)?;
            dv_unknown.copy_from_slice(&out);
            Ok(OK)
        })
    }

    /// `fmi3GetAdjointDerivative`: `sensitivity = J^T seed`, with `J` the same analytic Jacobian
    /// as [`Instance::directional_derivative`]'s (`seed` by unknowns, `sensitivity` by knowns),
    /// built column by column from its directional derivatives along each known.
    pub fn adjoint_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        sensitivity: &mut [f64],
    ) -> Status {
        self.answering(|i| {
            let f = i.name(function::GET_ADJOINT_DERIVATIVE);
            if let Some(bad) = seed.iter().find(|v| !v.is_finite()) {
                return Err(Refusal::new(
                    f,
                    format!("seed = {bad} refused: every value must be finite"),
                ));
            }
            let mut out = vec![0.0; knowns.len()];
            let mut unit = vec![0.0; knowns.len()];
            for (j, value) in out.iter_mut().enumerate() {
                unit[j] = 1.0;
                let column = i.jacobian_product(f, unknowns, knowns, &unit)?;
                unit[j] = 0.0;
                *value = column.iter().zip(seed).map(|(d, s)| d * s).sum();
            }
            sensitivity.copy_from_slice(&out);
            Ok(OK)
        })
    }

    /// `J dv_known`, every argument checked (the roles of the references in the current mode,
    /// finite seeds, a finite answer).
    fn jacobian_product(
        &mut self,
        f: &str,
        unknowns: &[u32],
        knowns: &[u32],
        dv_known: &[f64],
    ) -> Result<Vec<f64>, Refusal> {
        let i = self;
        i.check_state(f, allowed::DIRECTIONAL_DERIVATIVE)?;
        let initializing = i.state == State::InitializationMode;
        for (vr, is_known) in unknowns
            .iter()
            .map(|vr| (vr, false))
            .chain(knowns.iter().map(|vr| (vr, true)))
        {
            let variable = i.variable(f, *vr)?;
            if let Some(why) = partial_role_refusal(
                i.info,
                variable,
                is_known,
                initializing,
                i.type_name(VariableKind::Real),
            ) {
                return Err(Refusal::new(f, why));
            }
        }
        if let Some(bad) = dv_known.iter().find(|v| !v.is_finite()) {
            return Err(Refusal::new(
                f,
                format!("dvKnown = {bad} refused: every value must be finite"),
            ));
        }
        let clock = i.clock();
        let mut out = vec![0.0; unknowns.len()];
        let answer = if initializing {
            let knowns = set_by_start_parameters(i.info, knowns);
            i.model
                .initial_directional_derivative(unknowns, &knowns, dv_known, &mut out, &clock)
        } else {
            sum_of_partials(&mut *i.model, unknowns, knowns, dv_known, &mut out, &clock)
        };
        answer.map_err(|message| Refusal::new(f, message.to_string()))?;
        if let Some((unknown, bad)) = unknowns.iter().zip(&out).find(|(_, v)| !v.is_finite()) {
            let name = i.info.variable(*unknown).map_or("?", |v| v.name);
            return Err(Refusal::new(
                f,
                not_finite(&format!("the derivative of {name}"), *bad),
            ));
        }
        Ok(out)
    }

    /// `fmi2GetFMUstate`: a copy of everything that determines the future of this instance,
    /// written into `slot` (reused when it already holds a state).
    pub fn get_fmu_state(&mut self, slot: &mut Option<Box<SavedState>>) -> Status {
        self.answering(|i| {
            i.check_state(i.name(function::GET_FMU_STATE), allowed::ANY)?;
            let saved = SavedState {
                magic: SAVED_MAGIC,
                standard: i.standard,
                guid: i.info.guid,
                interface: i.interface,
                state: i.state,
                start_time: i.start_time,
                stop_time: i.stop_time,
                time: i.time,
                terminated: i.terminated,
                model: i.model.save_state(),
                strings: i.model.values().strings(),
            };
            match slot {
                Some(existing) => **existing = saved,
                None => *slot = Some(Box::new(saved)),
            }
            Ok(OK)
        })
    }

    /// `fmi2SetFMUstate`: back to a state taken from an instance of the same model (or
    /// deserialized, and so checked, for it).
    pub fn set_fmu_state(&mut self, saved: &SavedState) -> Status {
        self.answering(|i| {
            let f = i.name(function::SET_FMU_STATE);
            i.check_state(f, allowed::ANY)?;
            if let Err(message) = i.check_belongs(saved) {
                return Err(Refusal::new(f, message.to_string()));
            }
            i.restore(saved);
            Ok(OK)
        })
    }

    fn check_belongs(&self, saved: &SavedState) -> Result<(), String> {
        if !saved.is_valid() {
            return Err(
                "the FMU state is not one of ours (freed, or not from fmi2GetFMUstate)".into(),
            );
        }
        if saved.standard != self.standard {
            return Err(format!(
                "the FMU state was taken by an {} instance; this one is {} (the standards' states are not interchangeable)",
                saved.standard.name(),
                self.standard.name()
            ));
        }
        if saved.guid != self.info.guid {
            return Err(format!(
                "the FMU state belongs to a model with GUID {}, not to {} ({})",
                saved.guid, self.info.model_identifier, self.info.guid
            ));
        }
        if saved.interface != self.interface {
            return Err(format!(
                "the FMU state was taken from a {:?} instance, this one is {:?}",
                saved.interface, self.interface
            ));
        }
        if saved.model.len() != self.model.state_len()
            || saved.strings.len() != self.model.values().strings().len()
        {
            return Err("the FMU state has the wrong size for this model".into());
        }
        Ok(())
    }

    fn restore(&mut self, saved: &SavedState) {
        self.state = saved.state;
        self.start_time = saved.start_time;
        self.stop_time = saved.stop_time;
        self.time = saved.time;
        self.terminated = saved.terminated;
        self.model.restore_state(&saved.model);
        self.model.values_mut().restore_strings(&saved.strings);
    }

    /// `fmi2DeSerializeFMUstate`: parses and checks a serialized state for this model, including
    /// its values (restored into a scratch model, which must accept them as an initialized
    /// instance would), so that a state from elsewhere is never trusted blindly.
    pub fn deserialize_fmu_state(&mut self, bytes: &[u8]) -> Result<SavedState, Status> {
        let f = self.name(function::DESERIALIZE_FMU_STATE);
        self.check_state(f, allowed::ANY)
            .map_err(|refusal| self.refuse(refusal))?;
        let checked = SavedState::from_bytes(
            bytes,
            self.standard,
            self.info.guid,
            self.interface,
            self.model.state_len(),
            self.model.values().strings().len(),
        )
        .and_then(|saved| {
            let computed = self.computed_values();
            let not_finite = saved.model.iter().enumerate().any(|(k, v)| {
                !v.is_finite() && !computed.get(k).copied().unwrap_or(false)
            });
            if not_finite {
                return Err("the FMU state holds a value that is not finite".into());
            }
            let mut scratch = (self.create)();
            scratch.restore_state(&saved.model);
            scratch.values_mut().restore_strings(&saved.strings);
            // Bit for bit, so that a NaN an Error state holds compares equal to itself.
            let bits = |values: &[f64]| values.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            if bits(&scratch.save_state()) != bits(&saved.model) {
                return Err(
                    "the serialized state holds a value its variable cannot take (an Integer that is not an integer, a Boolean that is not 0 or 1)".into(),
                );
            }
            // In the Error state the values are those a refused call left (a refused
            // exit from Initialization Mode leaves a parameter its rule forbids), which
            // fmi2GetFMUstate/fmi3GetFMUState hand out: such a state is ours and must come back,
            // and restored it is no worse than the instance it was taken from (in Error, nothing
            // steps; a getter still refuses a value that is not finite).
            let checked_as_initialized = !matches!(
                saved.state,
                State::Instantiated | State::InitializationMode | State::Error
            );
            if checked_as_initialized {
                let clock = Clock {
                    start: saved.start_time,
                    now: saved.time,
                };
                scratch
                    .exit_initialization(&clock)
                    .map_err(|e| format!("the serialized state holds invalid values: {e}"))?;
            }
            Ok(saved)
        });
        checked.map_err(|message| self.refuse(Refusal::new(f, message)))
    }

    /// For each number of the model's saved state, whether it is a value the model computes
    /// (`initial = calculated`: E, the derivatives), which it stores when read, so that a state
    /// taken after reading one too large to be finite holds it (the getter refused it, and
    /// refuses it again after a restore). The numbers are the stored variables in
    /// value-reference order, then the model's extra state (never computed).
    fn computed_values(&self) -> Vec<bool> {
        let mut stored: Vec<&VariableInfo> = (self.info.variables.iter())
            .filter(|v| v.kind != VariableKind::String && v.causality != Causality::Independent)
            .collect();
        if stored.len() != self.model.values().count() {
            return Vec::new(); // not the layout assumed here: every value is checked
        }
        stored.sort_by_key(|v| v.value_reference);
        stored
            .iter()
            .map(|v| v.initial == Some(Initial::Calculated))
            .collect()
    }

    pub fn last_successful_time(&self) -> f64 {
        self.time
    }

    pub fn terminated(&self) -> bool {
        self.terminated
    }
}

const SAVED_MAGIC: u64 = 0x7374_6174_6570_6e64; // "pendstat"

/// An FMU state: the instance's place in the state machine, its times, and the model's numbers.
pub struct SavedState {
    magic: u64,
    /// The standard of the instance it was taken from: only that standard's instances take it.
    standard: Standard,
    guid: &'static str,
    interface: Interface,
    state: State,
    start_time: f64,
    stop_time: Option<f64>,
    time: f64,
    terminated: bool,
    model: Vec<f64>,
    /// The model's String values (none for a model without String variables).
    strings: Vec<String>,
}

impl Drop for SavedState {
    fn drop(&mut self) {
        // SAFETY: a valid, aligned field of a live value; volatile so that the store stays and a
        // freed state handed back to us is more likely to be recognised.
        unsafe { std::ptr::write_volatile(&mut self.magic, 0) };
    }
}

/// The serialized form: our own versioned, checked format, never a memory dump.
///
/// ```text
/// "PFMUSTAT"  8 bytes   magic ("PFMU3STA" for a state of an FMI 3.0 instance)
/// version     u32       SERIAL_VERSION
/// guid        u32 n + n bytes of UTF-8 (the model's identity)
/// interface   u8        0 Model Exchange, 1 Co-Simulation
/// state       u8        the FMI state (the codes of [`State`])
/// start_time  f64
/// stop        u8 + f64  defined?, stop time
/// time        f64
/// terminated  u8
/// model       u32 n + n f64
/// strings     u32 n + n (u32 m + m bytes of UTF-8), only for a model with String variables
/// checksum    u64       FNV-1a of every byte before it
/// ```
/// All numbers little-endian.
const SERIAL_MAGIC: &[u8; 8] = b"PFMUSTAT";
/// The magic of a state serialized by an FMI 3.0 instance: otherwise the same format, so that
/// each standard recognises, and refuses by name, the other's states.
const SERIAL_MAGIC_FMI3: &[u8; 8] = b"PFMU3STA";

fn serial_magic(standard: Standard) -> &'static [u8; 8] {
    match standard {
        Standard::Fmi2 => SERIAL_MAGIC,
        Standard::Fmi3 => SERIAL_MAGIC_FMI3,
    }
}
const SERIAL_VERSION: u32 = 1;

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |hash, b| {
        (hash ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

const STATES: [State; 8] = [
    State::Instantiated,
    State::InitializationMode,
    State::StepComplete,
    State::StepFailed,
    State::Terminated,
    State::Error,
    State::EventMode,
    State::ContinuousTimeMode,
];

impl SavedState {
    pub fn is_valid(&self) -> bool {
        self.magic == SAVED_MAGIC
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.serialized_size());
        out.extend_from_slice(serial_magic(self.standard));
        out.extend_from_slice(&SERIAL_VERSION.to_le_bytes());
        out.extend_from_slice(&(self.guid.len() as u32).to_le_bytes());
        out.extend_from_slice(self.guid.as_bytes());
        out.push(match self.interface {
            Interface::ModelExchange => 0,
            Interface::CoSimulation => 1,
        });
        out.push(self.state as u8);
        out.extend_from_slice(&self.start_time.to_le_bytes());
        out.push(u8::from(self.stop_time.is_some()));
        out.extend_from_slice(&self.stop_time.unwrap_or(0.0).to_le_bytes());
        out.extend_from_slice(&self.time.to_le_bytes());
        out.push(u8::from(self.terminated));
        out.extend_from_slice(&(self.model.len() as u32).to_le_bytes());
        for v in &self.model {
            out.extend_from_slice(&v.to_le_bytes());
        }
        if !self.strings.is_empty() {
            out.extend_from_slice(&(self.strings.len() as u32).to_le_bytes());
            for text in &self.strings {
                out.extend_from_slice(&(text.len() as u32).to_le_bytes());
                out.extend_from_slice(text.as_bytes());
            }
        }
        let checksum = fnv1a(&out);
        out.extend_from_slice(&checksum.to_le_bytes());
        out
    }

    pub fn serialized_size(&self) -> usize {
        let strings: usize = match self.strings.len() {
            0 => 0,
            _ => 4 + self.strings.iter().map(|t| 4 + t.len()).sum::<usize>(),
        };
        8 + 4
            + 4
            + self.guid.len()
            + 1
            + 1
            + 8
            + 1
            + 8
            + 8
            + 1
            + 4
            + 8 * self.model.len()
            + strings
            + 8
    }

    /// Parses a serialized state meant for an instance of the model with `guid`, of
    /// `interface`, whose model state has `model_len` numbers.
    pub fn from_bytes(
        bytes: &[u8],
        standard: Standard,
        guid: &'static str,
        interface: Interface,
        model_len: usize,
        string_count: usize,
    ) -> Result<SavedState, String> {
        let mut reader = Reader { bytes, at: 0 };
        let magic = reader.take(8)?;
        if magic != serial_magic(standard) {
            let other = match standard {
                Standard::Fmi2 => Standard::Fmi3,
                Standard::Fmi3 => Standard::Fmi2,
            };
            if magic == serial_magic(other) {
                return Err(format!(
                    "the FMU state was serialized by an {} instance; this one is {} (the standards' states are not interchangeable)",
                    other.name(),
                    standard.name()
                ));
            }
            return Err("not a pendulum-fmu FMU state (wrong magic bytes)".into());
        }
        let version = reader.u32()?;
        if version != SERIAL_VERSION {
            return Err(format!(
                "FMU state format version {version}; this binary reads version {SERIAL_VERSION}"
            ));
        }
        let guid_len = reader.u32()? as usize;
        let their_guid = reader.take(guid_len)?;
        if their_guid != guid.as_bytes() {
            return Err(format!(
                "the FMU state belongs to the model with GUID {}, not to this one ({guid})",
                String::from_utf8_lossy(their_guid)
            ));
        }
        let their_interface = match reader.u8()? {
            0 => Interface::ModelExchange,
            1 => Interface::CoSimulation,
            _ => return Err("invalid interface code in the FMU state".into()),
        };
        if their_interface != interface {
            return Err(format!("the FMU state was taken from a {their_interface:?} instance, this one is {interface:?}"));
        }
        let state = *STATES
            .get(reader.u8()? as usize)
            .ok_or("invalid FMI state code")?;
        let belongs = match interface {
            Interface::CoSimulation => {
                !matches!(state, State::EventMode | State::ContinuousTimeMode)
            }
            Interface::ModelExchange => !matches!(state, State::StepComplete | State::StepFailed),
        };
        if !belongs {
            return Err(format!(
                "the FMU state is in {}, which a {interface:?} instance never is",
                state.name()
            ));
        }
        let start_time = reader.f64()?;
        let stop_defined = reader.u8()?;
        let stop = reader.f64()?;
        let time = reader.f64()?;
        let terminated = reader.u8()?;
        let n = reader.u32()? as usize;
        if n != model_len {
            return Err(format!(
                "the FMU state holds {n} model values, this model has {model_len}"
            ));
        }
        let mut model = Vec::with_capacity(n);
        for _ in 0..n {
            model.push(reader.f64()?);
        }
        let mut strings = Vec::with_capacity(string_count);
        if string_count > 0 {
            let n = reader.u32()? as usize;
            if n != string_count {
                return Err(format!(
                    "the FMU state holds {n} String values, this model has {string_count}"
                ));
            }
            for _ in 0..n {
                let len = reader.u32()? as usize;
                let text = std::str::from_utf8(reader.take(len)?)
                    .map_err(|_| "a String value of the FMU state is not UTF-8".to_string())?;
                strings.push(text.to_string());
            }
        }
        let body = reader.at;
        let checksum = u64::from_le_bytes(reader.array()?);
        if reader.at != bytes.len() {
            return Err(format!(
                "{} bytes after the end of the FMU state",
                bytes.len() - reader.at
            ));
        }
        if checksum != fnv1a(&bytes[..body]) {
            return Err("the FMU state is corrupted (checksum mismatch)".into());
        }
        if stop_defined > 1 || terminated > 1 {
            return Err("invalid flag in the FMU state".into());
        }
        // The model's values are checked by `Instance::deserialize_fmu_state`, which knows
        // which of them are computed (and may then be too large to be finite).
        let numbers_finite = [start_time, stop, time].iter().all(|v| v.is_finite());
        if !numbers_finite {
            return Err("the FMU state holds a value that is not finite".into());
        }
        Ok(SavedState {
            magic: SAVED_MAGIC,
            standard,
            guid,
            interface,
            state,
            start_time,
            stop_time: (stop_defined == 1).then_some(stop),
            time,
            terminated: terminated == 1,
            model,
            strings,
        })
    }
}

/// Reads a byte slice front to back, failing cleanly at its end.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self
            .at
            .checked_add(n)
            .filter(|end| *end <= self.bytes.len());
        let end =
            end.ok_or_else(|| format!("the FMU state is truncated ({} bytes)", self.bytes.len()))?;
        let slice = &self.bytes[self.at..end];
        self.at = end;
        Ok(slice)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let mut a = [0; N];
        a.copy_from_slice(self.take(N)?);
        Ok(a)
    }

    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.array::<1>()?[0])
    }

    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.array()?))
    }

    fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.array()?))
    }
}
