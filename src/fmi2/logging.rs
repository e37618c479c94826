//! Logging of an instance: the log categories of `modelDescription.xml` ([`LogCategory`]),
//! where messages go ([`LogSink`]: the importer's logger callback, or a recorder in tests),
//! which debug categories pass ([`DebugLogging`]) and the plumbing an instance logs through
//! ([`Log`]).
//!
//! Messages of status `fmi2Warning`, `fmi2Discard`, `fmi2Error` and `fmi2Fatal` (categories
//! `logStatusWarning` and `logStatusError`) are always passed to the logger, whatever the
//! debug-logging settings: the standard (section 2.1.3) defines those statuses as "function
//! logger was called in the FMU" and leaves it to the logger not to show a discard message
//! when logging is off. The debug categories `logEvents` (what the model reports, state
//! transitions) and `logAll` (every FMI call with its arguments) pass only while enabled.
//!
//! The settings follow the standard's text on `fmi2SetDebugLogging` (FMI 2.0.4, section
//! 2.1.5): "If loggingOn = fmi2True, debug logging is enabled, otherwise it is switched off.
//! If loggingOn = fmi2True and nCategories = 0, then all debug messages shall be output. If
//! loggingOn = fmi2True and nCategories > 0, then only debug messages according to the
//! categories argument shall be output." So:
//!
//! | call                                   | enabled afterwards                        |
//! |----------------------------------------|-------------------------------------------|
//! | `fmi2Instantiate(loggingOn = true)`    | every category                            |
//! | `fmi2Instantiate(loggingOn = false)`   | none                                      |
//! | `SetDebugLogging(true, [])`            | every category                            |
//! | `SetDebugLogging(true, [a, b])`        | exactly `a` and `b`                        |
//! | `SetDebugLogging(false, [])`           | none                                      |
//! | `SetDebugLogging(false, [a, b])`       | as before, without `a` and `b`             |
//!
//! The standard says nothing on `loggingOn = fmi2False` with a list; switching off just the
//! named categories is what the Reference FMUs do. The two status categories may be named
//! too; they cannot be switched off.

use std::ffi::CStr;
use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use super::slave::Progress;
use super::types::fmi2Status;

/// Log categories, listed in `<LogCategories>` of `modelDescription.xml`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogCategory {
    StatusError = 0,
    StatusWarning = 1,
    Events = 2,
    All = 3,
}

impl LogCategory {
    pub const ALL: [LogCategory; 4] = [
        LogCategory::StatusError,
        LogCategory::StatusWarning,
        LogCategory::Events,
        LogCategory::All,
    ];

    /// The category name passed to the logger and to `fmi2SetDebugLogging`.
    pub fn name(self) -> &'static str {
        match self {
            LogCategory::StatusError => "logStatusError",
            LogCategory::StatusWarning => "logStatusWarning",
            LogCategory::Events => "logEvents",
            LogCategory::All => "logAll",
        }
    }

    /// The name as a C string, for the logger callback.
    pub fn c_name(self) -> &'static CStr {
        match self {
            LogCategory::StatusError => c"logStatusError",
            LogCategory::StatusWarning => c"logStatusWarning",
            LogCategory::Events => c"logEvents",
            LogCategory::All => c"logAll",
        }
    }

    /// The description written to `modelDescription.xml`.
    pub fn description(self) -> &'static str {
        match self {
            LogCategory::StatusError => {
                "Calls that return fmi2Error or fmi2Fatal, with the reason (always logged)"
            }
            LogCategory::StatusWarning => {
                "Calls that return fmi2Warning or fmi2Discard, with the reason (always logged)"
            }
            LogCategory::Events => "Messages of the model and state transitions of the instance",
            LogCategory::All => "Every FMI function call with its arguments",
        }
    }

    pub fn from_name(name: &str) -> Option<LogCategory> {
        LogCategory::ALL.into_iter().find(|c| c.name() == name)
    }
}

/// Where an instance's messages go: the importer's logger callback (`ffi.rs`), or a recorder
/// in tests. The sink knows the instance name and the component environment; it must pass
/// `message` as data, never as a format string. [`Log`] keeps it behind a lock that every
/// message passes, the instance's own and those of the [`Progress`] of a call under way.
pub trait LogSink: Send {
    fn log(&self, status: fmi2Status, category: LogCategory, message: &str);
}

/// Which log categories are enabled, indexed by `LogCategory as usize`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DebugLogging {
    enabled: [bool; 4],
}

impl DebugLogging {
    /// The settings after `fmi2Instantiate(loggingOn)`: every category or none.
    pub fn new(logging_on: bool) -> DebugLogging {
        DebugLogging {
            enabled: [logging_on; 4],
        }
    }

    /// `fmi2SetDebugLogging(loggingOn, categories)` (see the module documentation).
    pub fn set(&mut self, logging_on: bool, categories: &[LogCategory]) {
        match (logging_on, categories.is_empty()) {
            (_, true) => self.enabled = [logging_on; 4],
            (true, false) => {
                self.enabled = [false; 4];
                for &category in categories {
                    self.enabled[category as usize] = true;
                }
            }
            (false, false) => {
                for &category in categories {
                    self.enabled[category as usize] = false;
                }
            }
        }
    }

    /// Whether messages of `category` are enabled by the settings (`logStatusError` and
    /// `logStatusWarning` messages are passed regardless, see [`Log::status`]).
    pub fn is_enabled(&self, category: LogCategory) -> bool {
        self.enabled[category as usize]
    }
}

/// An instance's sink behind the lock every one of its messages passes: one at a time.
type SharedSink = Arc<Mutex<Box<dyn LogSink>>>;

/// `sink`'s lock, also after a panic while it was held (a sink holds no invariant).
fn locked(sink: &Mutex<Box<dyn LogSink>>) -> MutexGuard<'_, Box<dyn LogSink>> {
    sink.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The sink of an instance with its debug-logging settings.
pub struct Log {
    sink: SharedSink,
    /// The current settings.
    pub debug: DebugLogging,
}

impl Log {
    pub fn new(sink: Box<dyn LogSink>, logging_on: bool) -> Log {
        Log {
            sink: Arc::new(Mutex::new(sink)),
            debug: DebugLogging::new(logging_on),
        }
    }

    /// A message of a status other than `fmi2OK` (`logStatusError`, `logStatusWarning`):
    /// always passed.
    pub fn status(&self, status: fmi2Status, category: LogCategory, message: &str) {
        locked(&self.sink).log(status, category, message);
    }

    /// An FMI call with its arguments (`logAll`), if enabled: `"<function>(<arguments>)"`.
    pub fn trace(&self, function: &str, arguments: fmt::Arguments<'_>) {
        if self.debug.is_enabled(LogCategory::All) {
            locked(&self.sink).log(
                fmi2Status::fmi2OK,
                LogCategory::All,
                &format!("{function}({arguments})"),
            );
        }
    }

    /// A message of the model or a state transition (`logEvents`), if enabled.
    pub fn event(&self, message: &str) {
        if self.debug.is_enabled(LogCategory::Events) {
            locked(&self.sink).log(fmi2Status::fmi2OK, LogCategory::Events, message);
        }
    }

    /// Messages of the model during a long call (`logEvents`): each passed at once if the
    /// category is enabled when the call begins (no setting changes during a call), else
    /// dropped. The reporter reaches the sink only while the returned guard lives (the call
    /// under way), one message at a time: kept by a slave after the call, it does nothing.
    /// (No thread-local state: a foreign thread's exit must not run a destructor of this
    /// library, which the importer may have unloaded by then.)
    pub fn progress(&self) -> (Progress, ProgressGuard) {
        // Read and written under the sink's lock: the guard's drop waits for a message under
        // way.
        let live = Arc::new(AtomicBool::new(true));
        let guard = ProgressGuard {
            sink: Arc::clone(&self.sink),
            live: Arc::clone(&live),
        };
        if !self.debug.is_enabled(LogCategory::Events) {
            return (Arc::new(|_: &str| {}), guard);
        }
        let sink = Arc::clone(&self.sink);
        let progress: Progress = Arc::new(move |message: &str| {
            let sink = locked(&sink);
            if live.load(Ordering::Relaxed) {
                sink.log(fmi2Status::fmi2OK, LogCategory::Events, message);
            }
        });
        (progress, guard)
    }
}

/// The call a [`Log::progress`] reporter belongs to: dropped when the call returns, after
/// which the reporter does nothing.
pub struct ProgressGuard {
    sink: SharedSink,
    live: Arc<AtomicBool>,
}

impl Drop for ProgressGuard {
    fn drop(&mut self) {
        let _sink = locked(&self.sink);
        self.live.store(false, Ordering::Relaxed);
    }
}

/// A C string argument for the `logAll` trace: quoted, or `NULL`.
pub fn c_string_argument(text: Option<&CStr>) -> String {
    text.map_or_else(|| "NULL".to_owned(), |t| format!("{t:?}"))
}

/// C string arguments for the `logAll` trace, separated by commas.
pub fn c_string_list(list: &[Option<&CStr>]) -> String {
    list.iter()
        .map(|text| c_string_argument(*text))
        .collect::<Vec<_>>()
        .join(", ")
}

/// An optional Real argument for the `logAll` trace: the value, or `undefined`.
pub fn optional_real(value: Option<f64>) -> String {
    value.map_or_else(|| "undefined".to_owned(), |v| format!("{v:?}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use LogCategory::{All, Events, StatusError, StatusWarning};

    /// A sink that keeps the messages.
    #[derive(Default)]
    struct Kept(std::sync::Mutex<Vec<String>>);

    impl LogSink for Arc<Kept> {
        fn log(&self, _: fmi2Status, _: LogCategory, message: &str) {
            self.0.lock().unwrap().push(message.to_owned());
        }
    }

    /// A progress reporter logs while its call lasts, and nothing once the call's guard is
    /// gone (from any thread), nor with `logEvents` off.
    #[test]
    fn a_progress_reporter_logs_only_during_its_call() {
        let kept = Arc::new(Kept::default());
        let mut log = Log::new(Box::new(Arc::clone(&kept)), true);
        let (progress, call) = log.progress();
        progress("during the call");
        drop(call);
        progress("after the call");
        let elsewhere = Arc::clone(&progress);
        std::thread::spawn(move || elsewhere("from another thread after the call"))
            .join()
            .unwrap();
        log.debug.set(false, &[Events]);
        let (quiet, _call) = log.progress();
        quiet("with logEvents off");
        assert_eq!(*kept.0.lock().unwrap(), ["during the call"]);
    }

    fn enabled(settings: &DebugLogging) -> Vec<LogCategory> {
        LogCategory::ALL
            .into_iter()
            .filter(|&c| settings.is_enabled(c))
            .collect()
    }

    #[test]
    fn debug_logging_follows_the_standard() {
        let mut settings = DebugLogging::new(true);
        assert_eq!(enabled(&settings), LogCategory::ALL);
        // loggingOn with a list: exactly those.
        settings.set(true, &[Events, StatusError]);
        assert_eq!(enabled(&settings), [StatusError, Events]);
        settings.set(true, &[All]);
        assert_eq!(enabled(&settings), [All]);
        // loggingOn without a list: all.
        settings.set(true, &[]);
        assert_eq!(enabled(&settings), LogCategory::ALL);
        // Off with a list: those off, the others as they were.
        settings.set(false, &[All, StatusWarning]);
        assert_eq!(enabled(&settings), [StatusError, Events]);
        // Off without a list: none.
        settings.set(false, &[]);
        assert!(enabled(&settings).is_empty());
        assert!(enabled(&DebugLogging::new(false)).is_empty());
    }

    #[test]
    fn trace_arguments() {
        assert_eq!(c_string_list(&[Some(c"a%s"), None]), "\"a%s\", NULL");
        assert_eq!(optional_real(None), "undefined");
        assert_eq!(optional_real(Some(0.5)), "0.5");
    }
}
