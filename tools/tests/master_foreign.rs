//! The master on an FMU that is not ours: a small FMI 2.0 Co-Simulation FMU written here in C
//! (compiled with the system's C compiler, which Rust's linker needs anyway), with Integer and
//! Boolean variables, only the functions the master needs exported, and logger calls with printf
//! arguments (formatted by the master's C shim; one is longer than its first buffer). It checks
//! that the master resolves only what it needs, records Integer/Boolean outputs, applies
//! Integer/Boolean inputs, formats the FMU's messages, and turns fmi2Error and fmi2Fatal into
//! clear errors.

use pendulum_fmu_tools::master::{self, InputTable, Options};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const SOURCE: &str = r#"
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef int fmi2Status;
typedef void (*Logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
typedef struct {
    Logger logger;
    void *allocateMemory;
    void *freeMemory;
    void *stepFinished;
    void *componentEnvironment;
} Callbacks;

typedef struct {
    Callbacks cb;
    char name[64];
    double k, y, time;
    int n, fail_at, increment, even, hold, fatal;
} Counter;

/* Real: 0 k (parameter), 1 y (output) = k * time.
   Integer: 0 n (output, steps counted), 1 fail_at (parameter), 2 increment (input).
   Boolean: 0 even (output), 1 hold (input), 2 fatal (parameter). */

fmi2Component fmi2Instantiate(const char *name, int type, const char *guid, const char *res,
                              const Callbacks *cb, int visible, int loggingOn) {
    if (type != 1 || strcmp(guid, "{counter-1}") != 0) return NULL;
    Counter *c = calloc(1, sizeof(Counter));
    c->cb = *cb;
    strncpy(c->name, name, 63);
    c->k = 2.0; c->fail_at = -1; c->increment = 1; c->even = 1;
    return c;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, int tolDef, double tol, double start, int stopDef,
                               double stop) { ((Counter *)c)->time = start; return 0; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return 0; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Counter *s = c; s->y = s->k * s->time; return 0;
}
fmi2Status fmi2Terminate(fmi2Component c) { return 0; }
fmi2Status fmi2DoStep(fmi2Component c, double t, double h, int noSet) {
    Counter *s = c;
    if (s->n + s->increment == s->fail_at && !s->hold) {
        if (s->fatal)  /* longer than the logger's first buffer: 3000 spaces padding */
            s->cb.logger(s->cb.componentEnvironment, s->name, 4, "logStatusFatal",
                         "step %d is fatal:%*s end", s->fail_at, 3000, "");
        else
            s->cb.logger(s->cb.componentEnvironment, s->name, 3, "logStatusError",
                         "step %d of %s failed at t = %g (k = %.2f, %s)", s->fail_at, s->name, t,
                         s->k, "100%");
        return s->fatal ? 4 : 3;
    }
    if (!s->hold) s->n += s->increment;
    s->even = (s->n % 2) == 0;
    s->time = t + h;
    s->y = s->k * s->time;
    return 0;
}
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference *vr, size_t n, double *v) {
    Counter *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) v[i] = s->k; else if (vr[i] == 1) v[i] = s->y; else return 3;
    }
    return 0;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference *vr, size_t n, const double *v) {
    Counter *s = c;
    for (size_t i = 0; i < n; i++) { if (vr[i] == 0) s->k = v[i]; else return 3; }
    return 0;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference *vr, size_t n, int *v) {
    Counter *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) v[i] = s->n; else if (vr[i] == 1) v[i] = s->fail_at;
        else if (vr[i] == 2) v[i] = s->increment; else return 3;
    }
    return 0;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference *vr, size_t n, const int *v) {
    Counter *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 1) s->fail_at = v[i]; else if (vr[i] == 2) s->increment = v[i]; else return 3;
    }
    return 0;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference *vr, size_t n, int *v) {
    Counter *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) v[i] = s->even; else if (vr[i] == 1) v[i] = s->hold;
        else if (vr[i] == 2) v[i] = s->fatal; else return 3;
    }
    return 0;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference *vr, size_t n, const int *v) {
    Counter *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 1) s->hold = v[i] != 0; else if (vr[i] == 2) s->fatal = v[i] != 0; else return 3;
    }
    return 0;
}
"#;

const MODEL_DESCRIPTION: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Counter" guid="{counter-1}" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="Counter" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.25"/>
  <ModelVariables>
    <ScalarVariable name="k" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Real start="2"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="0" causality="output" variability="discrete" initial="exact"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="even" valueReference="0" causality="output" variability="discrete" initial="exact"><Boolean start="true"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="fail_at" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Integer start="-1"/></ScalarVariable>
    <ScalarVariable name="increment" valueReference="2" causality="input" variability="discrete"><Integer start="1"/></ScalarVariable>
    <ScalarVariable name="hold" valueReference="1" causality="input" variability="discrete"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="fatal" valueReference="2" causality="parameter" variability="fixed" initial="exact"><Boolean start="false"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2"/><Unknown index="3"/><Unknown index="4"/></Outputs>
  </ModelStructure>
</fmiModelDescription>
"#;

/// Compiles the C FMU and packages it as Counter.fmu (once per test process).
fn counter_fmu() -> &'static Path {
    static FMU: OnceLock<PathBuf> = OnceLock::new();
    FMU.get_or_init(|| {
        let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
        // Remove the directories of finished test processes.
        for entry in std::fs::read_dir(tmp).into_iter().flatten().flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if let Some(pid) = name.strip_prefix("master_foreign-") {
                if !Path::new("/proc").join(pid).exists() {
                    let _ = std::fs::remove_dir_all(entry.path());
                }
            }
        }
        let dir = tmp.join(format!("master_foreign-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch dir");
        let c = dir.join("counter.c");
        std::fs::write(&c, SOURCE).expect("write the C source");
        let so = dir.join("Counter.so");
        let status = Command::new("cc")
            .args(["-shared", "-fPIC", "-O1", "-o"])
            .arg(&so)
            .arg(&c)
            .status()
            .expect("run the C compiler (cc)");
        assert!(status.success(), "cc failed");
        let fmu = dir.join("Counter.fmu");
        let mut zip = zip::ZipWriter::new(std::fs::File::create(&fmu).expect("create"));
        let options = zip::write::SimpleFileOptions::default();
        zip.start_file("modelDescription.xml", options)
            .expect("entry");
        std::io::Write::write_all(&mut zip, MODEL_DESCRIPTION.as_bytes()).expect("write");
        zip.start_file("binaries/linux64/Counter.so", options)
            .expect("entry");
        std::io::Write::write_all(&mut zip, &std::fs::read(&so).expect("so")).expect("write");
        zip.finish().expect("finish");
        fmu
    })
}

fn set(pairs: &[(&str, &str)]) -> Options {
    Options {
        start_values: pairs
            .iter()
            .map(|(n, v)| (n.to_string(), v.to_string()))
            .collect(),
        ..Options::default()
    }
}

#[test]
fn integer_and_boolean_outputs_are_recorded_after_the_reals() {
    let table = master::simulate_fmu(counter_fmu(), &set(&[("k", "3")]))
        .unwrap_or_else(|f| panic!("{}", f.message));
    // As fmpy orders them: Real outputs, then Integer, then Boolean.
    assert_eq!(table.names, vec!["y", "n", "even"]);
    assert_eq!(table.times, vec![0.0, 0.25, 0.5, 0.75, 1.0]);
    for (i, row) in table.rows.iter().enumerate() {
        assert_eq!(row[0], 3.0 * table.times[i], "y = k t");
        assert_eq!(row[1], i as f64, "n counts the steps");
        assert_eq!(row[2], if i % 2 == 0 { 1.0 } else { 0.0 }, "even");
    }
    let csv = table.to_csv();
    assert_eq!(csv.lines().nth(2), Some("0.25,0.75,1,0"));
}

#[test]
fn integer_and_boolean_inputs_follow_the_table() {
    // increment 2 from t = 0.5 on; hold during [0.25, 0.5).
    let input =
        InputTable::parse("time,increment,hold\n0,1,0\n0.25,1,1\n0.5,2,0\n1,2,0\n").expect("table");
    let options = Options {
        input: Some(input),
        ..Options::default()
    };
    let table =
        master::simulate_fmu(counter_fmu(), &options).unwrap_or_else(|f| panic!("{}", f.message));
    let n = table.column("n").expect("n");
    // Steps from t = 0 (+1), 0.25 (held), 0.5 (+2), 0.75 (+2).
    assert_eq!(n, vec![0.0, 1.0, 1.0, 3.0, 5.0]);
}

#[test]
fn a_failing_step_reports_the_status_and_the_formatted_message() {
    let err = master::simulate_fmu(counter_fmu(), &set(&[("fail_at", "3")]))
        .expect_err("the third step fails");
    assert!(
        err.message.contains("fmi2DoStep(t = 0.5"),
        "{}",
        err.message
    );
    assert!(
        err.message.contains("returned fmi2Error"),
        "{}",
        err.message
    );
    // The message is formatted with its arguments (printf-style, as FMI 2.0 specifies).
    assert!(
        err.message
            .contains("step 3 of Counter failed at t = 0.5 (k = 2.00, 100%)"),
        "{}",
        err.message
    );
    let partial = err.partial.expect("the result up to the failure");
    assert_eq!(partial.times, vec![0.0, 0.25, 0.5]);
}

#[test]
fn a_fatal_step_is_an_error_not_a_crash() {
    let err = master::simulate_fmu(counter_fmu(), &set(&[("fail_at", "2"), ("fatal", "true")]))
        .expect_err("fatal");
    assert!(
        err.message.contains("returned fmi2Fatal"),
        "{}",
        err.message
    );
    // A message longer than the logger's first buffer arrives whole.
    let padded = format!("step 2 is fatal:{} end", " ".repeat(3000));
    assert!(err.message.contains(&padded), "{}", err.message);
}

#[test]
fn bad_values_for_integer_and_boolean_variables_are_refused() {
    let err = master::simulate_fmu(counter_fmu(), &set(&[("fail_at", "2.5")])).expect_err("int");
    assert!(
        err.message.contains("not a valid Integer value"),
        "{}",
        err.message
    );
    let err = master::simulate_fmu(counter_fmu(), &set(&[("fatal", "yes")])).expect_err("bool");
    assert!(
        err.message.contains("not a valid Boolean value"),
        "{}",
        err.message
    );
}
