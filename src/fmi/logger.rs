//! Messages to the importer, only through its `logger` callback.
//!
//! The message is always passed as the argument of a `"%s"` format, so it is never interpreted as
//! printf directives, and every `#` is doubled, since both standards make `#` the escape
//! character of value-reference references: FMI 2.0's `#r12#`, FMI 3.0's `#12#` ("If the
//! character `#` shall be included in the message, it has to be prefixed with `#`, so `#` is an
//! escape character", FMI 3.0, 2.3.1, `logMessage`). The categories are the model description's
//! `LogCategories`; this layer logs under these names:
//! `logStatusWarning`, `logStatusDiscard`, `logStatusError`, `logStatusFatal` (on by default: an
//! importer should hear why a call failed) and `logCalls` (a trace of the calls, on when
//! `loggingOn` is true). `fmi2SetDebugLogging` switches any of them.

use super::status::*;
use std::ffi::{c_char, c_void, CString};

/// A printf-like logger: `(environment, instanceName, status, category, format, ...)`, the
/// shape of FMI 2.0's `fmi2CallbackLogger` (its layer names it so).
pub type PrintfLogger = Option<
    unsafe extern "C" fn(*mut c_void, *const c_char, Status, *const c_char, *const c_char, ...),
>;

/// A logger of one finished message: `(environment, status, category, message)`, no instance
/// name and no format, the shape of FMI 3.0's `fmi3LogMessageCallback` (its layer names it so).
pub type MessageLogger =
    Option<unsafe extern "C" fn(*mut c_void, Status, *const c_char, *const c_char)>;

/// Where messages go: the callback of the standard the instance was created through.
enum Sink {
    Printf {
        callback: PrintfLogger,
        environment: *mut c_void,
        instance_name: CString,
    },
    Message {
        callback: MessageLogger,
        environment: *mut c_void,
    },
}

pub const CATEGORY_CALLS: &str = "logCalls";

/// The category under which a message of this status is logged.
pub fn category_of(status: Status) -> &'static str {
    match status {
        WARNING => "logStatusWarning",
        DISCARD => "logStatusDiscard",
        ERROR => "logStatusError",
        FATAL => "logStatusFatal",
        _ => CATEGORY_CALLS,
    }
}

pub struct Logger {
    sink: Sink,
    categories: &'static [&'static str],
    enabled: Vec<bool>,
    /// `enabled` of `logCalls`, kept apart: the call trace is asked for on every call, so that
    /// with logging off it costs one load, not a search by name.
    calls_enabled: bool,
}

/// A C string of `text`, with interior NULs (which C cannot carry) replaced.
pub fn c_string(text: &str) -> CString {
    CString::new(text.replace('\0', "\u{FFFD}")).unwrap_or_default()
}

/// `message` as a C string in which a `#` is text, not the start of a variable reference.
fn escaped(message: &str) -> CString {
    c_string(&message.replace('#', "##"))
}

impl Logger {
    /// A logger calling a printf-like `callback` (FMI 2.0's) with `environment` and
    /// `instance_name`, as the importer gave them at instantiation.
    pub fn printf(
        callback: PrintfLogger,
        environment: *mut c_void,
        instance_name: &str,
        categories: &'static [&'static str],
        logging_on: bool,
    ) -> Self {
        let sink = Sink::Printf {
            callback,
            environment,
            instance_name: c_string(instance_name),
        };
        Self::with_sink(sink, categories, logging_on)
    }

    /// A logger calling a message `callback` (FMI 3.0's `logMessage`) with the
    /// `environment` it is given back, as `fmi3Instantiate*` received them.
    pub fn message(
        callback: MessageLogger,
        environment: *mut c_void,
        categories: &'static [&'static str],
        logging_on: bool,
    ) -> Self {
        Self::with_sink(
            Sink::Message {
                callback,
                environment,
            },
            categories,
            logging_on,
        )
    }

    fn with_sink(sink: Sink, categories: &'static [&'static str], logging_on: bool) -> Self {
        let enabled = categories
            .iter()
            .map(|c| *c != CATEGORY_CALLS || logging_on)
            .collect();
        Logger {
            sink,
            categories,
            calls_enabled: false,
            enabled,
        }
        .with_calls_cached()
    }

    fn with_calls_cached(mut self) -> Self {
        self.calls_enabled = self.enabled(CATEGORY_CALLS);
        self
    }

    /// Whether the call trace (`logCalls`) is on.
    pub fn calls_enabled(&self) -> bool {
        self.calls_enabled
    }

    pub fn enabled(&self, category: &str) -> bool {
        self.categories
            .iter()
            .position(|c| *c == category)
            .is_some_and(|i| self.enabled[i])
    }

    /// Logs `message` under the category of `status`, if that category is on.
    pub fn log(&self, status: Status, message: &str) {
        self.log_in(category_of(status), status, message);
    }

    pub fn log_in(&self, category: &str, status: Status, message: &str) {
        if !self.enabled(category) {
            return;
        }
        match &self.sink {
            Sink::Printf {
                callback: Some(callback),
                environment,
                instance_name,
            } => {
                let category = c_string(category);
                let message = escaped(message);
                // SAFETY: the importer gave us this logger and environment in fmi2Instantiate and
                // they stay valid for the instance's life (FMI 2.0, 2.1.5); every string passed is
                // a NUL-terminated CString alive for the call, and the format "%s" consumes
                // exactly the one string argument.
                unsafe {
                    callback(
                        *environment,
                        instance_name.as_ptr(),
                        status,
                        category.as_ptr(),
                        c"%s".as_ptr(),
                        message.as_ptr(),
                    );
                }
            }
            Sink::Message {
                callback: Some(callback),
                environment,
            } => {
                // FMI 3.0's message has no format, but the same `#` escape as FMI 2.0's.
                let (category, message) = (c_string(category), escaped(message));
                // SAFETY: the importer gave us logMessage and instanceEnvironment in
                // fmi3Instantiate* for the instance's life (FMI 3.0, 2.3.1); both strings are
                // NUL-terminated CStrings alive for the call.
                unsafe { callback(*environment, status, category.as_ptr(), message.as_ptr()) };
            }
            _ => {}
        }
    }

    /// `fmi2SetDebugLogging`: `names` empty means every category.
    pub fn set_debug_logging(&mut self, on: bool, names: &[&str]) -> Result<(), String> {
        if names.is_empty() {
            self.enabled.iter_mut().for_each(|e| *e = on);
            self.calls_enabled = self.enabled(CATEGORY_CALLS);
            return Ok(());
        }
        let mut indices = Vec::with_capacity(names.len());
        for name in names {
            match self.categories.iter().position(|c| c == name) {
                Some(i) => indices.push(i),
                None => {
                    return Err(format!(
                        "unknown log category \"{name}\"; the categories are: {}",
                        self.categories.join(", ")
                    ))
                }
            }
        }
        indices.into_iter().for_each(|i| self.enabled[i] = on);
        self.calls_enabled = self.enabled(CATEGORY_CALLS);
        Ok(())
    }
}
