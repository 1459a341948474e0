//! One FMU as an importer sees it: the `.fmu` unpacked into a temporary directory, its
//! `modelDescription.xml` read, the binary of this platform (`binaries/linux64/<modelIdentifier>.so`
//! or `binaries/win64/<modelIdentifier>.dll`) loaded with `libloading`
//! and the FMI 2.0 functions the master needs resolved by name; and [`Instance`], one
//! Co-Simulation instance of it with a logger that records what the FMU says.
//!
//! The C types are written from the FMI 2.0 headers (`fmi2TypesPlatform.h`,
//! `fmi2FunctionTypes.h`), independently of the crate's own `fmi2` layer: this master runs any
//! FMI 2.0 Co-Simulation FMU, not only ours.
#![allow(non_camel_case_types, non_snake_case, non_upper_case_globals)]

use super::description::{ModelDescription, VarType, Variable};
use libloading::Library;
use std::collections::HashSet;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard, OnceLock};

type fmi2Component = *mut c_void;
type fmi2ComponentEnvironment = *mut c_void;
type fmi2ValueReference = u32;
type fmi2Real = f64;
type fmi2Integer = c_int;
type fmi2Boolean = c_int;
type fmi2String = *const c_char;
type fmi2Status = c_int;
type fmi2StatusKind = c_int;

const fmi2True: fmi2Boolean = 1;
const fmi2False: fmi2Boolean = 0;
const fmi2CoSimulation: c_int = 1;
const fmi2LastSuccessfulTime: fmi2StatusKind = 2;
const fmi2Terminated: fmi2StatusKind = 3;

/// `fmi2CallbackLogger`: `void (*)(env, instanceName, status, category, message, ...)`.
type fmi2CallbackLogger = unsafe extern "C" fn(
    fmi2ComponentEnvironment,
    fmi2String,
    fmi2Status,
    fmi2String,
    fmi2String,
    ...
);

#[repr(C)]
struct fmi2CallbackFunctions {
    logger: Option<fmi2CallbackLogger>,
    allocateMemory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    freeMemory: Option<unsafe extern "C" fn(*mut c_void)>,
    stepFinished: Option<unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2Status)>,
    componentEnvironment: fmi2ComponentEnvironment,
}

/// The status an FMI function returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    Ok,
    Warning,
    Discard,
    Error,
    Fatal,
    Pending,
    /// A value outside the enumeration.
    Unknown(i32),
}

impl Status {
    fn from_c(status: fmi2Status) -> Status {
        match status {
            0 => Status::Ok,
            1 => Status::Warning,
            2 => Status::Discard,
            3 => Status::Error,
            4 => Status::Fatal,
            5 => Status::Pending,
            other => Status::Unknown(other),
        }
    }

    pub fn name(self) -> String {
        match self {
            Status::Ok => "fmi2OK".into(),
            Status::Warning => "fmi2Warning".into(),
            Status::Discard => "fmi2Discard".into(),
            Status::Error => "fmi2Error".into(),
            Status::Fatal => "fmi2Fatal".into(),
            Status::Pending => "fmi2Pending".into(),
            Status::Unknown(s) => format!("an unknown status ({s})"),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// A temporary directory, removed on drop.

pub(crate) struct TempDir(PathBuf);

impl TempDir {
    pub(crate) fn path(&self) -> &Path {
        &self.0
    }

    pub(crate) fn new(stem: &str) -> Result<TempDir, String> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.subsec_nanos())
            .unwrap_or(0);
        let base = std::env::temp_dir();
        for _ in 0..16 {
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            let dir = base.join(format!(
                "pendulum-fmu-{stem}-{}-{n}-{nanos}",
                std::process::id()
            ));
            match std::fs::create_dir(&dir) {
                Ok(()) => return Ok(TempDir(dir)),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => {
                    return Err(format!(
                        "cannot create a temporary directory in {}: {e}",
                        base.display()
                    ))
                }
            }
        }
        Err(format!(
            "cannot create a unique temporary directory in {}",
            base.display()
        ))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

// ---------------------------------------------------------------------------------------------
// The functions.

/// The FMI functions the master calls. The first group is required; the others are resolved if
/// exported and needed only for Integer/Boolean variables and for the status after a discard.
struct Api {
    instantiate: unsafe extern "C" fn(
        fmi2String,
        c_int,
        fmi2String,
        fmi2String,
        *const fmi2CallbackFunctions,
        fmi2Boolean,
        fmi2Boolean,
    ) -> fmi2Component,
    free_instance: unsafe extern "C" fn(fmi2Component),
    setup_experiment: unsafe extern "C" fn(
        fmi2Component,
        fmi2Boolean,
        fmi2Real,
        fmi2Real,
        fmi2Boolean,
        fmi2Real,
    ) -> fmi2Status,
    enter_initialization_mode: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    exit_initialization_mode: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    terminate: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    do_step: unsafe extern "C" fn(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) -> fmi2Status,
    get_real: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *mut fmi2Real,
    ) -> fmi2Status,
    set_real: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *const fmi2Real,
    ) -> fmi2Status,
    get_integer: Option<
        unsafe extern "C" fn(
            fmi2Component,
            *const fmi2ValueReference,
            usize,
            *mut fmi2Integer,
        ) -> fmi2Status,
    >,
    set_integer: Option<
        unsafe extern "C" fn(
            fmi2Component,
            *const fmi2ValueReference,
            usize,
            *const fmi2Integer,
        ) -> fmi2Status,
    >,
    get_boolean: Option<
        unsafe extern "C" fn(
            fmi2Component,
            *const fmi2ValueReference,
            usize,
            *mut fmi2Boolean,
        ) -> fmi2Status,
    >,
    set_boolean: Option<
        unsafe extern "C" fn(
            fmi2Component,
            *const fmi2ValueReference,
            usize,
            *const fmi2Boolean,
        ) -> fmi2Status,
    >,
    set_string: Option<
        unsafe extern "C" fn(
            fmi2Component,
            *const fmi2ValueReference,
            usize,
            *const fmi2String,
        ) -> fmi2Status,
    >,
    get_real_status:
        Option<unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2Real) -> fmi2Status>,
    get_boolean_status:
        Option<unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2Boolean) -> fmi2Status>,
}

/// Looks up `name` as a function of type `T`.
///
/// # Safety
/// `T` must be the function-pointer type the FMI 2.0 headers give the symbol `name`, and the
/// pointer must only be called while `library` stays loaded.
unsafe fn symbol<T: Copy>(library: &Library, name: &str) -> Option<T> {
    let mut bytes = name.as_bytes().to_vec();
    bytes.push(0);
    // SAFETY: per this function's contract, `T` is the symbol's type.
    unsafe { library.get::<T>(&bytes) }.ok().map(|s| *s)
}

macro_rules! required {
    ($library:expr, $path:expr, $name:literal) => {
        // SAFETY: the field's type is the one fmi2FunctionTypes.h gives this function, and the
        // pointer lives in the `Fmu` next to the `Library`, which outlives every call.
        unsafe { symbol($library, $name) }.ok_or_else(|| {
            format!(
                "{} does not export {} (an FMI 2.0 Co-Simulation function the master needs)",
                $path.display(),
                $name
            )
        })?
    };
}

macro_rules! optional {
    ($library:expr, $name:literal) => {
        // SAFETY: as for `required!`.
        unsafe { symbol($library, $name) }
    };
}

// ---------------------------------------------------------------------------------------------
// The FMU.

/// An unpacked, loaded FMI 2.0 Co-Simulation FMU.
pub struct Fmu {
    // Field order is drop order: the function pointers and the library go before the directory.
    api: Api,
    _library: Library,
    pub description: ModelDescription,
    /// The `.fmu` file it came from.
    pub path: PathBuf,
    /// `file:///…/resources` of the unpacked FMU (given to `fmi2Instantiate`).
    resource_uri: CString,
    dir: TempDir,
}

impl Fmu {
    /// Unpacks `path`, reads its model description and loads the binary of the platform this
    /// process runs on (linux64 or win64).
    pub fn load(path: &Path) -> Result<Fmu, String> {
        let shown = path.display();
        if !path.exists() {
            return Err(format!("{shown} does not exist"));
        }
        if !path.is_file() {
            return Err(format!("{shown} is not a file"));
        }
        let file = File::open(path).map_err(|e| format!("cannot open {shown}: {e}"))?;
        let mut archive = zip::ZipArchive::new(file).map_err(|e| {
            format!("{shown} is not an FMU: it cannot be read as a ZIP archive ({e})")
        })?;
        if archive.index_for_name("modelDescription.xml").is_none() {
            return Err(format!(
                "{shown} is not an FMU: the archive has no modelDescription.xml at its root"
            ));
        }
        let stem = path
            .file_stem()
            .map(|s| {
                s.to_string_lossy()
                    .chars()
                    .filter(|c| c.is_ascii_alphanumeric())
                    .take(32)
                    .collect::<String>()
            })
            .unwrap_or_default();
        let dir = TempDir::new(&stem)?;
        archive
            .extract(&dir.0)
            .map_err(|e| format!("cannot unpack {shown}: {e}"))?;
        let xml_path = dir.0.join("modelDescription.xml");
        let xml = std::fs::read(&xml_path)
            .map_err(|e| format!("cannot read modelDescription.xml of {shown}: {e}"))?;
        let xml = String::from_utf8(xml)
            .map_err(|_| format!("{shown}: modelDescription.xml is not UTF-8"))?;
        let description = ModelDescription::parse(&xml).map_err(|e| format!("{shown}: {e}"))?;

        let (platform, binary) = binary_of_this_platform(&dir.0, &description.model_identifier)
            .map_err(|missing| format!("{shown} {missing}"))?;
        check_binary(&binary, &dir.0, &shown.to_string())?;
        // SAFETY: loading a shared library runs its initialisers; that is what every FMI importer
        // does with the binary of the FMU it was asked to run, and the user chose this FMU.
        let library = unsafe { Library::new(&binary) }.map_err(|e| {
            format!(
                "cannot load binaries/{platform}/{} of {shown}: {e}",
                file_name(&binary)
            )
        })?;
        let api = Api {
            instantiate: required!(&library, path, "fmi2Instantiate"),
            free_instance: required!(&library, path, "fmi2FreeInstance"),
            setup_experiment: required!(&library, path, "fmi2SetupExperiment"),
            enter_initialization_mode: required!(&library, path, "fmi2EnterInitializationMode"),
            exit_initialization_mode: required!(&library, path, "fmi2ExitInitializationMode"),
            terminate: required!(&library, path, "fmi2Terminate"),
            do_step: required!(&library, path, "fmi2DoStep"),
            get_real: required!(&library, path, "fmi2GetReal"),
            set_real: required!(&library, path, "fmi2SetReal"),
            get_integer: optional!(&library, "fmi2GetInteger"),
            set_integer: optional!(&library, "fmi2SetInteger"),
            get_boolean: optional!(&library, "fmi2GetBoolean"),
            set_boolean: optional!(&library, "fmi2SetBoolean"),
            set_string: optional!(&library, "fmi2SetString"),
            get_real_status: optional!(&library, "fmi2GetRealStatus"),
            get_boolean_status: optional!(&library, "fmi2GetBooleanStatus"),
        };
        let resources = dir.0.join("resources");
        let resource_uri = CString::new(file_uri(&resources))
            .map_err(|_| format!("the temporary path {} contains a NUL", resources.display()))?;
        Ok(Fmu {
            api,
            _library: library,
            description,
            path: path.to_path_buf(),
            resource_uri,
            dir,
        })
    }

    /// Where the FMU is unpacked.
    pub fn unpacked_dir(&self) -> &Path {
        &self.dir.0
    }

    /// The variable `name`, or an error naming the FMU.
    pub fn variable(&self, name: &str) -> Result<&Variable, String> {
        self.description.variable(name).ok_or_else(|| {
            format!(
                "{} has no variable called \"{name}\"",
                self.description.model_identifier
            )
        })
    }
}

/// Refuses a binary whose headers describe more than the file holds (see [`super::binary`]).
fn check_binary(so: &Path, unpacked: &Path, fmu: &str) -> Result<(), String> {
    let shown = so.strip_prefix(unpacked).unwrap_or(so).display();
    let bytes = std::fs::read(so).map_err(|e| format!("cannot read {shown} of {fmu}: {e}"))?;
    super::binary::check_complete(&bytes)
        .map_err(|e| format!("cannot load {shown} of {fmu}: {e}; the FMU is damaged"))
}

/// The FMI platform folder and file of the binary this process can load (`binaries/linux64/*.so`
/// on x86-64 Linux, `binaries/win64/*.dll` on x86-64 Windows); else an error naming the platforms
/// the FMU has.
fn binary_of_this_platform(
    unpacked: &Path,
    model_identifier: &str,
) -> Result<(&'static str, PathBuf), String> {
    let here = crate::package::Platform::current();
    let binary = here.map(|p| {
        let path = unpacked.join(p.binary_entry(model_identifier));
        (p.name(), path)
    });
    match binary {
        Some((name, path)) if path.is_file() => Ok((name, path)),
        _ => {
            let mut platforms: Vec<String> = std::fs::read_dir(unpacked.join("binaries"))
                .map(|entries| {
                    entries
                        .filter_map(|e| e.ok())
                        .map(|e| e.file_name().to_string_lossy().into_owned())
                        .collect()
                })
                .unwrap_or_default();
            platforms.sort();
            let wanted = match here {
                Some(p) => p.binary_entry(model_identifier),
                None => format!("binaries/{}", crate::package::Platform::current_name()),
            };
            Err(format!(
                "has no binary for this platform ({}): {wanted} is missing (platforms in the FMU: {})",
                crate::package::Platform::current_name(),
                if platforms.is_empty() { "none".to_string() } else { platforms.join(", ") }
            ))
        }
    }
}

fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// `file:///absolute/path` with the characters outside RFC 3986's unreserved set and `/`
/// percent-encoded.
fn file_uri(path: &Path) -> String {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut uri = String::from("file://");
    let mut text = absolute.to_string_lossy().into_owned();
    if cfg!(windows) {
        // C:\dir\resources -> file:///C:/dir/resources (RFC 8089, appendix E.2).
        text = format!("/{}", text.trim_start_matches(r"\\?\").replace('\\', "/"));
    }
    for byte in text.bytes() {
        if byte.is_ascii_alphanumeric()
            || b"/-._~".contains(&byte)
            || (cfg!(windows) && byte == b':')
        {
            uri.push(byte as char);
        } else {
            uri.push_str(&format!("%{byte:02X}"));
        }
    }
    uri
}

// ---------------------------------------------------------------------------------------------
// Logging.

/// One message the FMU logged.
#[derive(Clone, Debug, PartialEq)]
pub struct LogRecord {
    pub instance: String,
    pub status: Status,
    pub category: String,
    pub message: String,
}

/// The messages of one instance; its address is the `componentEnvironment`.
struct LogSink {
    records: Mutex<Vec<LogRecord>>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The addresses of the live sinks: the logger dereferences only those, so an FMU that hands back
/// a wrong `componentEnvironment` cannot make it read freed memory.
fn live_sinks() -> &'static Mutex<HashSet<usize>> {
    static LIVE: OnceLock<Mutex<HashSet<usize>>> = OnceLock::new();
    LIVE.get_or_init(|| Mutex::new(HashSet::new()))
}

/// A C string as an owned Rust string ("" for NULL).
///
/// # Safety
/// `s` is NULL or a NUL-terminated string alive for the call.
unsafe fn c_str(s: *const c_char) -> String {
    if s.is_null() {
        String::new()
    } else {
        // SAFETY: per this function's contract.
        unsafe { CStr::from_ptr(s) }.to_string_lossy().into_owned()
    }
}

extern "C" {
    /// The logger given to FMUs (src/master/logger.c): formats the message with its arguments
    /// (`vsnprintf`) and passes the finished string to [`fmi_master_log`].
    fn fmi_master_logger(
        env: fmi2ComponentEnvironment,
        instance_name: fmi2String,
        status: fmi2Status,
        category: fmi2String,
        format: fmi2String,
        ...
    );
}

/// Records one formatted message (called by the C shim `fmi_master_logger` only).
#[no_mangle]
extern "C" fn fmi_master_log(
    env: fmi2ComponentEnvironment,
    instance_name: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    message: fmi2String,
) {
    // Never unwind into the FMU.
    let _ = std::panic::catch_unwind(|| {
        // SAFETY: the FMI standard (2.1.5) passes NULL or NUL-terminated strings that live for
        // the call, and the shim passes its formatted message (alive until it returns).
        let (instance, category, message) =
            unsafe { (c_str(instance_name), c_str(category), c_str(message)) };
        let record = LogRecord {
            instance,
            status: Status::from_c(status),
            category,
            message,
        };
        let address = env as usize;
        let live = lock(live_sinks());
        if live.contains(&address) {
            // SAFETY: the address is registered, so it is the boxed `LogSink` of a live
            // `Instance`, which unregisters it (taking this lock) before freeing it.
            let sink = unsafe { &*(address as *const LogSink) };
            lock(&sink.records).push(record);
        } else {
            eprintln!(
                "[{}] {} (logged with an unknown componentEnvironment)",
                record.instance, record.message
            );
        }
    });
}

// ---------------------------------------------------------------------------------------------
// An instance.

/// A value to set or got: the FMI type decides which.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

impl Value {
    /// Parses `text` as a value of `variable`'s type.
    pub fn parse(variable: &Variable, text: &str) -> Result<Value, String> {
        let t = text.trim();
        let bad = || {
            format!(
                "\"{text}\" is not a valid {} value for {}",
                variable.var_type.name(),
                variable.name
            )
        };
        Ok(match variable.var_type {
            VarType::Real => Value::Real(t.parse::<f64>().map_err(|_| bad())?),
            VarType::Integer | VarType::Enumeration => {
                Value::Integer(t.parse::<i32>().map_err(|_| bad())?)
            }
            VarType::Boolean => Value::Boolean(match t {
                "1" | "true" => true,
                "0" | "false" => false,
                _ => return Err(bad()),
            }),
            VarType::String => Value::String(text.to_string()),
        })
    }

    /// The value as a number (Boolean: 0 or 1); `None` for a string.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Real(v) => Some(*v),
            Value::Integer(v) => Some(f64::from(*v)),
            Value::Boolean(b) => Some(if *b { 1.0 } else { 0.0 }),
            Value::String(_) => None,
        }
    }
}

/// An error of an FMI call: which call, its status and what the FMU logged.
pub fn call_error(instance: &str, call: &str, status: Status, log: &[LogRecord]) -> String {
    let mut message = format!("{instance}: {call} returned {}", status.name());
    let logged: Vec<&str> = log
        .iter()
        .filter(|r| r.status != Status::Ok)
        .map(|r| r.message.as_str())
        .collect();
    if !logged.is_empty() {
        message.push_str(": ");
        message.push_str(&logged.join("; "));
    }
    message
}

/// One Co-Simulation instance of an [`Fmu`].
pub struct Instance<'a> {
    fmu: &'a Fmu,
    component: fmi2Component,
    pub name: String,
    sink: Box<LogSink>,
    /// Set once a call answered fmi2Fatal: FMI 2.0 then allows no further call, not even
    /// fmi2FreeInstance, so the instance is leaked rather than freed.
    fatal: std::cell::Cell<bool>,
    // Kept alive as long as the instance: FMI 2.0 lets the FMU keep the pointer to the struct.
    _callbacks: Box<fmi2CallbackFunctions>,
    _name_c: CString,
    _guid_c: CString,
}

impl<'a> Instance<'a> {
    /// `fmi2Instantiate` as a Co-Simulation slave named `name` (not visible, logging off).
    pub fn new(fmu: &'a Fmu, name: &str) -> Result<Instance<'a>, String> {
        let name_c = CString::new(name).map_err(|_| format!("instance name {name:?} has a NUL"))?;
        let guid_c = CString::new(fmu.description.guid.clone())
            .map_err(|_| "the FMU's guid contains a NUL".to_string())?;
        let sink = Box::new(LogSink {
            records: Mutex::new(Vec::new()),
        });
        let env = &*sink as *const LogSink as *mut c_void;
        lock(live_sinks()).insert(env as usize);
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: Some(fmi_master_logger),
            allocateMemory: Some(calloc_cb),
            freeMemory: Some(free_cb),
            stepFinished: None,
            componentEnvironment: env,
        });
        // SAFETY: every pointer is valid for the call and beyond: NUL-terminated strings and a
        // callback struct owned by the returned `Instance`, which frees the component before
        // dropping them.
        let component = unsafe {
            (fmu.api.instantiate)(
                name_c.as_ptr(),
                fmi2CoSimulation,
                guid_c.as_ptr(),
                fmu.resource_uri.as_ptr(),
                &*callbacks,
                fmi2False,
                fmi2False,
            )
        };
        if component.is_null() {
            let records = std::mem::take(&mut *lock(&sink.records));
            lock(live_sinks()).remove(&(env as usize));
            let mut message = format!("{name}: fmi2Instantiate failed (returned NULL)");
            if !records.is_empty() {
                message.push_str(": ");
                message.push_str(
                    &records
                        .iter()
                        .map(|r| r.message.as_str())
                        .collect::<Vec<_>>()
                        .join("; "),
                );
            }
            return Err(message);
        }
        Ok(Instance {
            fmu,
            component,
            name: name.to_string(),
            sink,
            fatal: std::cell::Cell::new(false),
            _callbacks: callbacks,
            _name_c: name_c,
            _guid_c: guid_c,
        })
    }

    pub fn fmu(&self) -> &'a Fmu {
        self.fmu
    }

    /// Takes the messages logged since the last call.
    pub fn take_log(&self) -> Vec<LogRecord> {
        std::mem::take(&mut *lock(&self.sink.records))
    }

    /// `Ok` for fmi2OK and fmi2Warning (warnings are printed on stderr), else the error.
    fn check(&self, call: &str, status: fmi2Status) -> Result<(), String> {
        let status = Status::from_c(status);
        if status == Status::Fatal {
            self.fatal.set(true);
        }
        match status {
            Status::Ok | Status::Warning => {
                for r in self.take_log() {
                    if r.status != Status::Ok {
                        eprintln!("warning: {}: {}", self.name, r.message);
                    }
                }
                if status == Status::Warning {
                    eprintln!("warning: {}: {call} returned fmi2Warning", self.name);
                }
                Ok(())
            }
            _ => Err(call_error(&self.name, call, status, &self.take_log())),
        }
    }

    /// `fmi2SetupExperiment` without a tolerance, with the stop time.
    pub fn setup_experiment(&self, start: f64, stop: Option<f64>) -> Result<(), String> {
        // SAFETY: `component` is a live instance of this FMU.
        let s = unsafe {
            (self.fmu.api.setup_experiment)(
                self.component,
                fmi2False,
                0.0,
                start,
                if stop.is_some() { fmi2True } else { fmi2False },
                stop.unwrap_or(0.0),
            )
        };
        self.check("fmi2SetupExperiment", s)
    }

    pub fn enter_initialization_mode(&self) -> Result<(), String> {
        // SAFETY: `component` is a live instance of this FMU.
        let s = unsafe { (self.fmu.api.enter_initialization_mode)(self.component) };
        self.check("fmi2EnterInitializationMode", s)
    }

    pub fn exit_initialization_mode(&self) -> Result<(), String> {
        // SAFETY: `component` is a live instance of this FMU.
        let s = unsafe { (self.fmu.api.exit_initialization_mode)(self.component) };
        self.check("fmi2ExitInitializationMode", s)
    }

    pub fn terminate(&self) -> Result<(), String> {
        // SAFETY: `component` is a live instance of this FMU.
        let s = unsafe { (self.fmu.api.terminate)(self.component) };
        self.check("fmi2Terminate", s)
    }

    /// `fmi2DoStep(t, h, noSetFMUStatePriorToCurrentPoint = true)`; the raw status and the log.
    pub fn do_step(&self, t: f64, h: f64) -> (Status, Vec<LogRecord>) {
        // SAFETY: `component` is a live instance of this FMU.
        let s = unsafe { (self.fmu.api.do_step)(self.component, t, h, fmi2True) };
        let status = Status::from_c(s);
        if status == Status::Fatal {
            self.fatal.set(true);
        }
        (status, self.take_log())
    }

    /// After a discard: `(terminated, last successful time)` if the FMU tells.
    pub fn discard_status(&self) -> (Option<bool>, Option<f64>) {
        let mut terminated = None;
        if let Some(f) = self.fmu.api.get_boolean_status {
            let mut value: fmi2Boolean = fmi2False;
            // SAFETY: live instance; `value` is a valid out-pointer.
            if unsafe { f(self.component, fmi2Terminated, &mut value) } == 0 {
                terminated = Some(value != fmi2False);
            }
        }
        let mut time = None;
        if let Some(f) = self.fmu.api.get_real_status {
            let mut value: fmi2Real = f64::NAN;
            // SAFETY: live instance; `value` is a valid out-pointer.
            if unsafe { f(self.component, fmi2LastSuccessfulTime, &mut value) } == 0
                && value.is_finite()
            {
                time = Some(value);
            }
        }
        self.take_log();
        (terminated, time)
    }

    /// Sets one variable.
    pub fn set(&self, variable: &Variable, value: &Value) -> Result<(), String> {
        let vr = variable.value_reference;
        let what = |call: &str| format!("{call}({})", variable.name);
        let missing = |f: &str| format!("{}: the FMU does not export {f}", self.name);
        match (variable.var_type, value) {
            (VarType::Real, Value::Real(v)) => {
                // SAFETY: live instance; one value reference and one value.
                let s = unsafe { (self.fmu.api.set_real)(self.component, &vr, 1, v) };
                self.check(&what("fmi2SetReal"), s)
            }
            (VarType::Integer | VarType::Enumeration, Value::Integer(v)) => {
                let f = self
                    .fmu
                    .api
                    .set_integer
                    .ok_or_else(|| missing("fmi2SetInteger"))?;
                // SAFETY: live instance; one value reference and one value.
                let s = unsafe { f(self.component, &vr, 1, v) };
                self.check(&what("fmi2SetInteger"), s)
            }
            (VarType::Boolean, Value::Boolean(b)) => {
                let f = self
                    .fmu
                    .api
                    .set_boolean
                    .ok_or_else(|| missing("fmi2SetBoolean"))?;
                let v: fmi2Boolean = if *b { fmi2True } else { fmi2False };
                // SAFETY: live instance; one value reference and one value.
                let s = unsafe { f(self.component, &vr, 1, &v) };
                self.check(&what("fmi2SetBoolean"), s)
            }
            (VarType::String, Value::String(text)) => {
                let f = self
                    .fmu
                    .api
                    .set_string
                    .ok_or_else(|| missing("fmi2SetString"))?;
                let c = CString::new(text.as_str())
                    .map_err(|_| format!("the value of {} contains a NUL", variable.name))?;
                let p = c.as_ptr();
                // SAFETY: live instance; one value reference and one NUL-terminated string that
                // lives for the call (the FMU copies it, FMI 2.0 2.1.7).
                let s = unsafe { f(self.component, &vr, 1, &p) };
                self.check(&what("fmi2SetString"), s)
            }
            _ => Err(format!(
                "{}: {value:?} is not a {} value for {}",
                self.name,
                variable.var_type.name(),
                variable.name
            )),
        }
    }

    /// Sets a Real, Integer or Boolean variable from a number (an input connection or an input
    /// table): Integer rounds, Boolean is `value != 0`.
    pub fn set_number(&self, variable: &Variable, value: f64) -> Result<(), String> {
        let v = match variable.var_type {
            VarType::Real => Value::Real(value),
            VarType::Integer | VarType::Enumeration => Value::Integer(value.round() as i32),
            VarType::Boolean => Value::Boolean(value != 0.0),
            VarType::String => {
                return Err(format!(
                    "{}: {} is a String variable, which cannot take a number",
                    self.name, variable.name
                ))
            }
        };
        self.set(variable, &v)
    }

    /// Reads Real, Integer and Boolean variables (by value reference, grouped by type) as numbers.
    pub fn get_numbers(&self, variables: &[&Variable], out: &mut Vec<f64>) -> Result<(), String> {
        self.read(&mut Reading::new(variables), out)
    }

    /// Reads the variables of `reading` as numbers into `out` (Boolean: 0 or 1), without
    /// allocating once `out` has their number of elements.
    pub fn read(&self, reading: &mut Reading, out: &mut Vec<f64>) -> Result<(), String> {
        out.clear();
        out.resize(reading.len, f64::NAN);
        let missing = |f: &str| format!("{}: the FMU does not export {f}", self.name);
        let [real, integer, boolean] = &reading.groups;
        if !real.1.is_empty() {
            let values = &mut reading.reals;
            // SAFETY: live instance; `real.1` and `values` have the same length.
            let s = unsafe {
                (self.fmu.api.get_real)(
                    self.component,
                    real.1.as_ptr(),
                    real.1.len(),
                    values.as_mut_ptr(),
                )
            };
            self.check("fmi2GetReal", s)?;
            for (i, v) in real.0.iter().zip(values.iter()) {
                out[*i] = *v;
            }
        }
        for (group, call, get) in [
            (integer, "fmi2GetInteger", self.fmu.api.get_integer),
            (boolean, "fmi2GetBoolean", self.fmu.api.get_boolean),
        ] {
            if group.1.is_empty() {
                continue;
            }
            let f = get.ok_or_else(|| missing(call))?;
            let values = &mut reading.integers;
            // SAFETY: live instance; `group.1` and `values` have the same length, and
            // fmi2Integer and fmi2Boolean are both C ints (fmi2TypesPlatform.h).
            let s = unsafe {
                f(
                    self.component,
                    group.1.as_ptr(),
                    group.1.len(),
                    values.as_mut_ptr(),
                )
            };
            self.check(call, s)?;
            let boolean = call == "fmi2GetBoolean";
            for (i, v) in group.0.iter().zip(values.iter()) {
                out[*i] = match (boolean, *v) {
                    (false, v) => f64::from(v),
                    (true, fmi2False) => 0.0,
                    (true, _) => 1.0,
                };
            }
        }
        Ok(())
    }
}

/// Variables to read together, grouped by FMI type once (positions in the list and value
/// references): a run reads the same ones at every communication point.
pub struct Reading {
    len: usize,
    /// Real, Integer (and Enumeration), Boolean.
    groups: [(Vec<usize>, Vec<u32>); 3],
    reals: Vec<fmi2Real>,
    integers: Vec<fmi2Integer>,
}

impl Reading {
    /// The reading of `variables` (String variables are not read: their place stays NaN).
    pub fn new(variables: &[&Variable]) -> Reading {
        let mut groups: [(Vec<usize>, Vec<u32>); 3] = Default::default();
        for (i, v) in variables.iter().enumerate() {
            let k = match v.var_type {
                VarType::Real => 0,
                VarType::Integer | VarType::Enumeration => 1,
                VarType::Boolean => 2,
                VarType::String => continue,
            };
            groups[k].0.push(i);
            groups[k].1.push(v.value_reference);
        }
        let integers = groups[1].1.len().max(groups[2].1.len());
        Reading {
            len: variables.len(),
            reals: vec![0.0; groups[0].1.len()],
            integers: vec![0; integers],
            groups,
        }
    }
}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        if self.fatal.get() {
            // The FMU may still hold (and call) the logger with this environment: keep the sink
            // and the callbacks alive for the rest of the process.
            std::mem::forget(std::mem::replace(
                &mut self.sink,
                Box::new(LogSink {
                    records: Mutex::new(Vec::new()),
                }),
            ));
            std::mem::forget(std::mem::replace(
                &mut self._callbacks,
                Box::new(fmi2CallbackFunctions {
                    logger: None,
                    allocateMemory: None,
                    freeMemory: None,
                    stepFinished: None,
                    componentEnvironment: std::ptr::null_mut(),
                }),
            ));
            return;
        }
        // SAFETY: `component` is a live instance of this FMU; it is freed exactly once, here.
        // fmi2FreeInstance is allowed in every state but after fmi2Fatal (FMI 2.0, 4.2.4).
        unsafe { (self.fmu.api.free_instance)(self.component) };
        let address = &*self.sink as *const LogSink as usize;
        lock(live_sinks()).remove(&address);
    }
}

unsafe extern "C" fn calloc_cb(n: usize, size: usize) -> *mut c_void {
    // SAFETY: libc's calloc, as fmi2CallbackAllocateMemory requires (zeroed memory or NULL).
    unsafe { calloc(n, size) }
}

unsafe extern "C" fn free_cb(p: *mut c_void) {
    // SAFETY: `p` was returned by `calloc_cb` (or is NULL), as fmi2CallbackFreeMemory requires.
    unsafe { free(p) }
}

extern "C" {
    fn calloc(n: usize, size: usize) -> *mut c_void;
    fn free(p: *mut c_void);
}
