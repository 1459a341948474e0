//! A co-simulation of one FMU, or of several connected FMUs, with a fixed communication step.
//!
//! Algorithm (per communication step `[t, t + H]`): the instances are stepped in the order they
//! are listed (Gauss–Seidel); just before an instance steps, its inputs are set: from the input
//! table at `t`, and from the current outputs of the instances connected to it, so an instance
//! listed earlier hands its output at `t + H` to one listed later, and one listed later hands its
//! output at `t`. For a plant and its sampled controller this means: list the controller first, and
//! the plant gets the controller's output held over the step (zero-order hold, no delay).
//!
//! The time grid is `t_n = start + n H` (computed, not accumulated), the last step shortened to
//! end at the stop time when the FMUs accept variable steps, as `fmpy.simulate_fmu` does, so the
//! two give the same calls and the same numbers.

use super::csv::{isclose, InputTable, RowSink, Table};
use super::description::{Standard, VarType, Variable};
use super::fmu::{call_error, Fmu, Instance, Reading, Status, Value};
use super::progress::Progress;
use std::path::PathBuf;

/// One FMU of a system: an instance name and the `.fmu` file.
#[derive(Clone, Debug, PartialEq)]
pub struct Component {
    pub name: String,
    pub path: PathBuf,
}

/// `from` (an instance's output) feeds `to` (another instance's input); both `(instance, variable)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Connection {
    pub from: (String, String),
    pub to: (String, String),
}

impl Connection {
    /// Parses `from_instance.variable=to_instance.variable` (instance names cannot contain `.`).
    pub fn parse(text: &str) -> Result<Connection, String> {
        let bad = || {
            format!(
                "connection \"{text}\" is not of the form FROM_INSTANCE.OUTPUT=TO_INSTANCE.INPUT"
            )
        };
        let (from, to) = text.split_once('=').ok_or_else(bad)?;
        let side = |s: &str| -> Result<(String, String), String> {
            let (i, v) = s.trim().split_once('.').ok_or_else(bad)?;
            if i.is_empty() || v.is_empty() {
                return Err(bad());
            }
            Ok((i.to_string(), v.to_string()))
        };
        Ok(Connection {
            from: side(from)?,
            to: side(to)?,
        })
    }
}

/// Several FMUs and their connections; the order of `components` is the stepping order.
#[derive(Clone, Debug, PartialEq)]
pub struct System {
    pub components: Vec<Component>,
    pub connections: Vec<Connection>,
}

/// What to run: times, start values, inputs, recorded variables.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Default: the first FMU's DefaultExperiment, else 0.
    pub start_time: Option<f64>,
    /// Default: the first FMU's DefaultExperiment, else 1.
    pub stop_time: Option<f64>,
    /// Communication step. Default: the first FMU's DefaultExperiment stepSize, else
    /// (stop - start) / 500.
    pub step: Option<f64>,
    /// `(name, value)`: set after `fmi2SetupExperiment`, before `fmi2EnterInitializationMode`.
    /// Names are qualified (`instance.variable`) in a system.
    pub start_values: Vec<(String, String)>,
    pub input: Option<InputTable>,
    /// The recorded columns (default: every output of every FMU).
    pub outputs: Option<Vec<String>>,
    /// Draw a progress bar on stderr ...
    pub progress: bool,
    /// ... once the run has lasted this long (default 0.5 s).
    pub progress_after: Option<std::time::Duration>,
}

/// A failed run: why, and the result up to the failure when there is one.
#[derive(Clone, Debug)]
pub struct Failure {
    pub message: String,
    pub partial: Option<Table>,
}

impl From<String> for Failure {
    fn from(message: String) -> Failure {
        Failure {
            message,
            partial: None,
        }
    }
}

/// Runs one FMU (column names are the variable names).
pub fn simulate_fmu(path: &std::path::Path, options: &Options) -> Result<Table, Failure> {
    in_table(|table| simulate_fmu_to(path, options, table))
}

/// [`simulate_fmu`], each row handed to `sink` as it is computed.
pub fn simulate_fmu_to(
    path: &std::path::Path,
    options: &Options,
    sink: &mut dyn RowSink,
) -> Result<(), String> {
    let fmu = Fmu::load(path)?;
    let name = fmu.description.model_identifier.clone();
    run(&[(name, &fmu)], &[], options, false, sink)
}

/// The result of a run into a [`Table`]; on failure, the rows so far (if any) are its partial
/// result.
pub(crate) fn in_table(
    run: impl FnOnce(&mut Table) -> Result<(), String>,
) -> Result<Table, Failure> {
    let mut table = Table::default();
    match run(&mut table) {
        Ok(()) => Ok(table),
        Err(message) => Err(Failure {
            message,
            partial: (!table.times.is_empty()).then_some(table),
        }),
    }
}

/// Runs FMUs that are loaded already (a sweep runs thousands of simulations of one binary, and
/// unpacks it once). One FMU: column names are the variable names; several: `instance.variable`.
pub fn simulate_loaded(
    fmus: &[(String, &Fmu)],
    connections: &[Connection],
    options: &Options,
) -> Result<Table, Failure> {
    if fmus.is_empty() {
        return Err("no FMU to simulate".to_string().into());
    }
    in_table(|table| run(fmus, connections, options, fmus.len() > 1, table))
}

/// Runs a system (column names are `instance.variable`).
pub fn simulate_system(system: &System, options: &Options) -> Result<Table, Failure> {
    in_table(|table| simulate_system_to(system, options, table))
}

/// [`simulate_system`], each row handed to `sink` as it is computed.
pub fn simulate_system_to(
    system: &System,
    options: &Options,
    sink: &mut dyn RowSink,
) -> Result<(), String> {
    if system.components.is_empty() {
        return Err("the system has no FMU".to_string());
    }
    let mut fmus = Vec::new();
    for (i, c) in system.components.iter().enumerate() {
        if c.name.is_empty() || c.name.contains('.') {
            return Err(format!(
                "instance name \"{}\" must be non-empty and without '.'",
                c.name
            ));
        }
        if system.components[..i].iter().any(|o| o.name == c.name) {
            return Err(format!("two FMUs are named \"{}\"", c.name));
        }
        fmus.push(Fmu::load(&c.path)?);
    }
    let named: Vec<(String, &Fmu)> = system
        .components
        .iter()
        .zip(&fmus)
        .map(|(c, f)| (c.name.clone(), f))
        .collect();
    run(&named, &system.connections, options, true, sink)
}

/// A resolved connection: source (instance index, variable), destination variable.
struct Wire<'a> {
    from: usize,
    from_var: &'a Variable,
    to_var: &'a Variable,
}

/// A resolved input-table column.
struct TableInput<'a> {
    column: usize,
    variable: &'a Variable,
    continuous: bool,
}

/// The stepping time grid, as `fmpy.simulate_fmu` (fmpy/simulation.py, simulateCS) computes it.
fn next_point(start: f64, stop: f64, step: f64, n: u64, variable: bool) -> Option<f64> {
    let next = start + (n + 1) as f64 * step;
    if next > stop && !isclose(next, stop) {
        variable.then_some(stop)
    } else {
        Some(next)
    }
}

/// The communication grid of a run: its times and whether the last step may be shortened.
struct Grid {
    start: f64,
    stop: f64,
    step: f64,
    variable_steps: bool,
}

impl Grid {
    /// The times of `options`, else of the first FMU's DefaultExperiment, else [0, 1] in 500
    /// steps; a variable last step only when every FMU accepts variable steps.
    fn new(fmus: &[(String, &Fmu)], options: &Options) -> Result<Grid, String> {
        let first = &fmus[0].1.description;
        let de = first.default_experiment;
        let start = options.start_time.or(de.start_time).unwrap_or(0.0);
        let stop = options.stop_time.or(de.stop_time).unwrap_or(1.0);
        let step = options
            .step
            .or(de.step_size)
            .unwrap_or((stop - start) / 500.0);
        if !start.is_finite() || !stop.is_finite() || stop <= start {
            return Err(format!(
                "the stop time ({stop}) must be finite and after the start time ({start})"
            ));
        }
        if !(step.is_finite() && step > 0.0) {
            return Err(format!("the communication step ({step}) must be positive"));
        }
        let variable_steps = fmus
            .iter()
            .all(|(_, f)| f.description.can_handle_variable_step_size);
        Ok(Grid {
            start,
            stop,
            step,
            variable_steps,
        })
    }
}

/// The FMUs of a run by instance name, and how their variables are named: `name` (one FMU) or
/// `instance.name` (a system).
struct Names<'a> {
    fmus: &'a [(String, &'a Fmu)],
    qualified: bool,
}

impl<'a> Names<'a> {
    fn index_of(&self, instance: &str) -> Result<usize, String> {
        let fmus = self.fmus;
        fmus.iter().position(|(n, _)| n == instance).ok_or_else(|| {
            format!(
                "there is no FMU instance \"{instance}\" (instances: {})",
                fmus.iter()
                    .map(|(n, _)| n.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
    }

    /// "name" (one FMU) or "instance.name" (a system) -> (instance index, variable).
    fn resolve(&self, name: &str) -> Result<(usize, &'a Variable), String> {
        let fmus = self.fmus;
        if self.qualified {
            let (i, v) = name.split_once('.').ok_or_else(|| {
                format!("\"{name}\" must be qualified by its instance: INSTANCE.VARIABLE")
            })?;
            let k = self.index_of(i)?;
            Ok((k, fmus[k].1.variable(v)?))
        } else {
            Ok((0, fmus[0].1.variable(name)?))
        }
    }

    fn column_name(&self, k: usize, v: &Variable) -> String {
        if self.qualified {
            format!("{}.{}", self.fmus[k].0, v.name)
        } else {
            v.name.clone()
        }
    }

    /// One empty list per instance.
    fn per_instance<T>(&self) -> Vec<Vec<T>> {
        self.fmus.iter().map(|_| Vec::new()).collect()
    }
}

/// The connections, checked and grouped by destination instance.
fn wires<'a>(names: &Names<'a>, connections: &[Connection]) -> Result<Vec<Vec<Wire<'a>>>, String> {
    let fmus = names.fmus;
    let mut wires: Vec<Vec<Wire>> = names.per_instance();
    for c in connections {
        let from = names.index_of(&c.from.0)?;
        let to = names.index_of(&c.to.0)?;
        let from_var = fmus[from].1.variable(&c.from.1)?;
        let to_var = fmus[to].1.variable(&c.to.1)?;
        if from_var.causality != "output" {
            return Err(format!(
                "connection {}.{} -> {}.{}: the source is not an output of {} (causality {})",
                c.from.0, c.from.1, c.to.0, c.to.1, c.from.0, from_var.causality
            ));
        }
        if to_var.causality != "input" {
            return Err(format!(
                "connection {}.{} -> {}.{}: the destination is not an input (causality {})",
                c.from.0, c.from.1, c.to.0, c.to.1, to_var.causality
            ));
        }
        if from_var.var_type == VarType::String || to_var.var_type == VarType::String {
            return Err(format!(
                "connection {}.{} -> {}.{}: String connections are not supported",
                c.from.0, c.from.1, c.to.0, c.to.1
            ));
        }
        if wires[to].iter().any(|w| w.to_var.name == to_var.name) {
            return Err(format!("{}.{} is connected twice", c.to.0, c.to.1));
        }
        wires[to].push(Wire {
            from,
            from_var,
            to_var,
        });
    }
    Ok(wires)
}

/// The input table's columns, checked and grouped by instance.
fn table_inputs<'a>(
    names: &Names<'a>,
    input: Option<&InputTable>,
    wires: &[Vec<Wire>],
) -> Result<Vec<Vec<TableInput<'a>>>, String> {
    let mut table_inputs: Vec<Vec<TableInput>> = names.per_instance();
    if let Some(table) = input {
        for (column, name) in table.names.iter().enumerate() {
            let (k, variable) = names
                .resolve(name)
                .map_err(|e| format!("input column: {e}"))?;
            if variable.causality != "input" {
                return Err(format!(
                    "input column \"{name}\": the variable is not an input (causality {})",
                    variable.causality
                ));
            }
            if variable.var_type == VarType::String {
                return Err(format!(
                    "input column \"{name}\": String inputs are not supported"
                ));
            }
            if wires[k].iter().any(|w| w.to_var.name == variable.name) {
                return Err(format!(
                    "input column \"{name}\": the input is also connected"
                ));
            }
            table_inputs[k].push(TableInput {
                column,
                variable,
                continuous: variable.var_type == VarType::Real
                    && variable.variability == "continuous",
            });
        }
    }
    Ok(table_inputs)
}

/// The `--set` start values, checked and parsed: (instance index, variable, value).
fn start_values<'a>(
    names: &Names<'a>,
    options: &Options,
) -> Result<Vec<(usize, &'a Variable, Value)>, String> {
    let mut start_values = Vec::new();
    for (name, text) in &options.start_values {
        let (k, variable) = names
            .resolve(name)
            .map_err(|e| format!("--set {name}: {e}"))?;
        if variable.causality == "independent" {
            return Err(format!(
                "--set {name}: {} is the independent variable (causality independent), the simulation time: it cannot be set; use --start-time",
                variable.name
            ));
        }
        if variable.variability == "constant" {
            return Err(format!(
                "--set {name}: the variable cannot be set (causality {}, variability {})",
                variable.causality, variable.variability
            ));
        }
        start_values.push((k, variable, Value::parse(variable, text)?));
    }
    Ok(start_values)
}

/// The recorded variables: per instance, and the result's columns in order.
struct Recorded<'a> {
    recorded: Vec<Vec<&'a Variable>>,
    /// column -> (instance, index in `recorded`)
    order: Vec<(usize, usize)>,
}

impl<'a> Recorded<'a> {
    /// `outputs` (checked), or by default every output of every FMU.
    fn new(names: &Names<'a>, outputs: Option<&[String]>) -> Result<Recorded<'a>, String> {
        let fmus = names.fmus;
        let mut recorded: Vec<Vec<&Variable>> = names.per_instance();
        let mut order: Vec<(usize, usize)> = Vec::new();
        match outputs {
            Some(outputs) => {
                for name in outputs {
                    let (k, v) = names
                        .resolve(name)
                        .map_err(|e| format!("output variable: {e}"))?;
                    if v.var_type == VarType::String {
                        return Err(format!("output variable {name}: String is not recorded"));
                    }
                    if v.causality == "independent" {
                        return Err(format!(
                            "output variable {name}: the independent variable (the time) is not recorded as a column: the first column \"time\" is it"
                        ));
                    }
                    order.push((k, recorded[k].len()));
                    recorded[k].push(v);
                }
            }
            None => {
                // As fmpy: per FMU, the outputs by type (Real, Integer, Boolean), each in model order.
                for (k, (_, fmu)) in fmus.iter().enumerate() {
                    for kind in [VarType::Real, VarType::Integer, VarType::Boolean] {
                        for v in fmu.description.outputs().filter(|v| match kind {
                            VarType::Integer => {
                                matches!(v.var_type, VarType::Integer | VarType::Enumeration)
                            }
                            k => v.var_type == k,
                        }) {
                            order.push((k, recorded[k].len()));
                            recorded[k].push(v);
                        }
                    }
                }
            }
        }
        Ok(Recorded { recorded, order })
    }

    /// Declares the result's columns to `sink`.
    fn declare(&self, names: &Names, sink: &mut dyn RowSink) -> Result<(), String> {
        let (recorded, order) = (&self.recorded, &self.order);
        let columns = order
            .iter()
            .map(|&(k, i)| names.column_name(k, recorded[k][i]))
            .collect();
        let real = order
            .iter()
            .map(|&(k, i)| recorded[k][i].var_type == VarType::Real)
            .collect();
        sink.columns(columns, real)
    }
}

/// What moves between the instances and the result during a run: the recorded rows, the
/// connections' values and the input table's, with their reading buffers.
struct Exchange<'a> {
    order: Vec<(usize, usize)>,
    readings: Vec<Reading>,
    buffers: Vec<Vec<f64>>,
    row: Vec<f64>,
    input: Option<&'a InputTable>,
    table_inputs: Vec<Vec<TableInput<'a>>>,
    wires: Vec<Vec<Wire<'a>>>,
    wire_readings: Vec<Vec<Reading>>,
    value: Vec<f64>,
}

impl<'a> Exchange<'a> {
    fn new(
        recorded: Recorded<'a>,
        input: Option<&'a InputTable>,
        table_inputs: Vec<Vec<TableInput<'a>>>,
        wires: Vec<Vec<Wire<'a>>>,
    ) -> Exchange<'a> {
        let wire_readings = wires
            .iter()
            .map(|ws| ws.iter().map(|w| Reading::new(&[w.from_var])).collect())
            .collect();
        Exchange {
            readings: recorded.recorded.iter().map(|r| Reading::new(r)).collect(),
            buffers: recorded.recorded.iter().map(|_| Vec::new()).collect(),
            row: Vec::with_capacity(recorded.order.len()),
            order: recorded.order,
            input,
            table_inputs,
            wires,
            wire_readings,
            value: Vec::new(),
        }
    }

    /// Reads the recorded variables of every instance and hands the row at `t` to `sink`.
    fn record(
        &mut self,
        sink: &mut dyn RowSink,
        instances: &[Instance],
        t: f64,
    ) -> Result<(), String> {
        for (k, inst) in instances.iter().enumerate() {
            inst.read(&mut self.readings[k], &mut self.buffers[k])?;
        }
        self.row.clear();
        let buffers = &self.buffers;
        self.row
            .extend(self.order.iter().map(|&(k, i)| buffers[k][i]));
        sink.row(t, &self.row)
    }

    /// Sets instance k's inputs: from the table at t, then from its connections.
    fn set_inputs(&mut self, instances: &[Instance], k: usize, t: f64) -> Result<(), String> {
        if let Some(input) = self.input {
            for ti in &self.table_inputs[k] {
                instances[k].set_number(ti.variable, input.value(ti.column, t, ti.continuous))?;
            }
        }
        for (w, reading) in self.wires[k].iter().zip(&mut self.wire_readings[k]) {
            instances[w.from].read(reading, &mut self.value)?;
            instances[k].set_number(w.to_var, self.value[0])?;
        }
        Ok(())
    }
}

/// Why a run stops at a step: the message, and for an FMU that terminated the simulation, the
/// last successful time it reports.
struct StepFailure {
    message: String,
    terminated_at: Option<f64>,
}

/// `DoStep(t, h)` of one instance: its warnings go to stderr, anything worse stops the run, and
/// so does an FMU that terminates the simulation (FMI 2.0: fmi2Discard and fmi2Terminated; FMI
/// 3.0: `terminateSimulation`, whatever the status), at the last successful time it reports.
fn do_step(inst: &Instance, t: f64, h: f64) -> Result<(), StepFailure> {
    let failure = |message| StepFailure {
        message,
        terminated_at: None,
    };
    let outcome = inst.do_step(t, h);
    let standard = inst.standard();
    // The call's text only when something is said about it (formatting it every step cost a
    // quarter of the master's own time per step: BENCHMARKS.md, row 7).
    let said = || {
        let call = format!("{}DoStep(t = {t}, h = {h})", standard.prefix());
        call_error(&inst.name, &call, outcome.status, standard, &outcome.log)
    };
    if !matches!(
        outcome.status,
        Status::Ok | Status::Warning | Status::Discard
    ) {
        return Err(failure(said()));
    }
    if outcome.terminated == Some(true) {
        let until = outcome.last_successful_time.unwrap_or(t);
        let flag = match standard {
            Standard::Fmi2 => "",
            Standard::Fmi3 => " with terminateSimulation = true",
        };
        // The flag right after the status, before what the FMU logged.
        let returned = format!("returned {}", outcome.status.name_in(standard));
        let said = said().replacen(&returned, &format!("{returned}{flag}"), 1);
        return Err(StepFailure {
            message: format!(
                "{said}; the FMU terminated the simulation at t = {until} (last successful time); the result ends there"
            ),
            terminated_at: Some(until),
        });
    }
    if outcome.status == Status::Discard {
        return Err(failure(format!(
            "{}; the FMU did not terminate, but this master does not retry or shorten steps",
            said()
        )));
    }
    if outcome.early_return {
        return Err(failure(format!(
            "{}; the FMU returned early (earlyReturn = true, at t = {}), which this master did not allow",
            said(),
            outcome.last_successful_time.unwrap_or(f64::NAN)
        )));
    }
    if outcome.status == Status::Warning {
        for r in outcome.log.iter().filter(|r| r.status != Status::Ok) {
            eprintln!("warning: {}: {}", inst.name, r.message);
        }
    }
    Ok(())
}

/// Sets up and initializes every instance: the experiment, the start values, the inputs at the
/// start time; then records the first row.
fn initialize(
    instances: &[Instance],
    exchange: &mut Exchange,
    start_values: &[(usize, &Variable, Value)],
    grid: &Grid,
    sink: &mut dyn RowSink,
) -> Result<(), String> {
    for inst in instances {
        inst.setup_experiment(grid.start, Some(grid.stop))?;
    }
    for (k, variable, v) in start_values {
        instances[*k].set(variable, v)?;
    }
    for inst in instances {
        inst.enter_initialization_mode()?;
    }
    for k in 0..instances.len() {
        exchange.set_inputs(instances, k, grid.start)?;
    }
    for inst in instances {
        inst.exit_initialization_mode()?;
    }
    exchange.record(sink, instances, grid.start)
}

/// Steps every instance over the grid (Gauss–Seidel in list order), recording a row per
/// communication point.
fn step_to_stop(
    instances: &[Instance],
    exchange: &mut Exchange,
    grid: &Grid,
    options: &Options,
    sink: &mut dyn RowSink,
) -> Result<(), String> {
    let Grid {
        start,
        stop,
        step,
        variable_steps,
    } = *grid;
    let mut progress = Progress::new(
        options.progress,
        options
            .progress_after
            .unwrap_or(std::time::Duration::from_millis(500)),
        start,
        stop,
    );
    let mut t = start;
    let mut n: u64 = 0;
    while !(t > stop || isclose(t, stop)) {
        let Some(next) = next_point(start, stop, step, n, variable_steps) else {
            break;
        };
        let h = next - t;
        if let Some((_, signal)) = super::interrupt::received() {
            return Err(format!("interrupted by {signal} at t = {t}"));
        }
        for k in 0..instances.len() {
            exchange.set_inputs(instances, k, t)?;
            if let Err(failure) = do_step(&instances[k], t, h) {
                if let Some(until) = failure.terminated_at {
                    if instances.len() == 1 && until > t && !isclose(until, t) {
                        // The outputs hold the last successful state: record it.
                        let _ = exchange.record(sink, instances, until);
                    }
                }
                return Err(failure.message);
            }
        }
        t = next;
        if isclose(t, start + (n + 1) as f64 * step) {
            n += 1;
        }
        exchange.record(sink, instances, t)?;
        progress.update(t);
    }
    progress.finish();
    Ok(())
}

/// A run: everything named in `options` and `connections` is resolved and checked before the
/// first FMU is instantiated; then the instances are initialized, stepped and terminated.
fn run(
    fmus: &[(String, &Fmu)],
    connections: &[Connection],
    options: &Options,
    qualified: bool,
    sink: &mut dyn RowSink,
) -> Result<(), String> {
    let grid = Grid::new(fmus, options)?;
    let names = Names { fmus, qualified };
    let wires = wires(&names, connections)?;
    let table_inputs = table_inputs(&names, options.input.as_ref(), &wires)?;
    let start_values = start_values(&names, options)?;
    let recorded = Recorded::new(&names, options.outputs.as_deref())?;
    recorded.declare(&names, sink)?;

    let mut instances = Vec::new();
    for (name, fmu) in fmus {
        instances.push(Instance::new(fmu, name)?);
    }
    let mut exchange = Exchange::new(recorded, options.input.as_ref(), table_inputs, wires);
    initialize(&instances, &mut exchange, &start_values, &grid, sink)?;
    step_to_stop(&instances, &mut exchange, &grid, options, sink)?;
    for inst in &instances {
        inst.terminate()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_connections() {
        let c = Connection::parse("plant.x=controller.x").unwrap();
        assert_eq!(c.from, ("plant".to_string(), "x".to_string()));
        assert_eq!(c.to, ("controller".to_string(), "x".to_string()));
        let d = Connection::parse("a.b.c = d.e").unwrap();
        assert_eq!(d.from.1, "b.c");
        for bad in ["plant.x", "x=y", ".x=a.b", "a.=b.c"] {
            assert!(Connection::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_grid_is_computed_not_accumulated() {
        let pts: Vec<f64> = (0..1000)
            .map(|n| next_point(0.0, 10.0, 0.01, n, true).unwrap())
            .collect();
        assert_eq!(pts[999], 10.0);
        assert_eq!(pts[299], 3.0);
        assert_eq!(next_point(0.0, 1.0, 0.3, 3, true), Some(1.0));
        assert_eq!(next_point(0.0, 1.0, 0.3, 3, false), None);
    }
}
