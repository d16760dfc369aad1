//! Logging through the master's `fmi2CallbackLogger` or `fmi3LogMessageCallback` only (never
//! stdout/stderr), with the categories declared in the model description.
//!
//! Messages are formatted in Rust, `%` is escaped to `%%` (the master treats the message as a
//! printf format) and `#` to `##` (FMIL-based masters expand `#r12#` references), interior NULs
//! are dropped and the text is kept under 2000 bytes (fmpy formats into 2048 bytes). The
//! logger is called without variadic arguments, with the instance name and the
//! `componentEnvironment` pointer exactly as given to `fmi2Instantiate`.

use super::machine::fmi3_text;
use super::types::*;
use super::types3::{fmi3InstanceEnvironment, fmi3LogMessageCallback};
use std::ffi::CString;

/// Log categories: name and description, in `<LogCategories>` order. The index is the bit in
/// the enabled mask.
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    ("logEvents", "life-cycle events: instantiation, initialization, termination, reset"),
    ("logStatusWarning", "calls that return a warning status"),
    ("logStatusDiscard", "calls that return a discard status (e.g. a step that could not be completed)"),
    ("logStatusError", "calls that return an error status (misuse, invalid values, solver failure)"),
    ("logStatusFatal", "calls that return a fatal status"),
    ("logAll", "every message of every category"),
    ("logSolver", "solver statistics of each communication step (internal steps, Newton iterations, cut-backs)"),
    ("logFmiCalls", "every FMI function call with its arguments"),
];

/// A category (index into `LOG_CATEGORIES`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cat {
    Events = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
    All = 5,
    Solver = 6,
    Calls = 7,
}

/// Enabled when debug logging is off: the status categories (a master must hear why a call
/// failed). `fmi2SetDebugLogging` can still switch them off by name.
const DEFAULT_MASK: u32 =
    (1 << Cat::Warning as u32) | (1 << Cat::Discard as u32) | (1 << Cat::Error as u32) | (1 << Cat::Fatal as u32);
const ALL_MASK: u32 = (1 << LOG_CATEGORIES.len()) - 1;

/// A Rust message receiver: (status, category, message).
pub type RustSink = Box<dyn Fn(fmi2Status, &str, &str) + Send>;

/// Where messages go.
pub enum Sink {
    /// The master's C logger (may be NULL: then nothing is logged).
    C { logger: fmi2CallbackLogger, env: fmi2ComponentEnvironment },
    /// The FMI 3.0 master's logger (may be NULL): messages in FMI 3.0 words, plain text.
    C3 { logger: fmi3LogMessageCallback, env: fmi3InstanceEnvironment },
    /// A Rust closure (status, category, message), for in-process Rust users and tests.
    #[cfg_attr(not(feature = "internals"), allow(dead_code))]
    Rust(RustSink),
}

/// The logger of one instance.
pub struct Logger {
    sink: Sink,
    name: CString,
    enabled: u32,
}

impl Logger {
    pub fn new(sink: Sink, instance_name: &str, logging_on: bool) -> Logger {
        let name = CString::new(instance_name.replace('\0', "")).unwrap_or_default();
        Logger { sink, name, enabled: if logging_on { ALL_MASK } else { DEFAULT_MASK } }
    }

    /// Whether messages of `cat` are sent.
    pub fn enabled(&self, cat: Cat) -> bool {
        self.enabled & (1 << cat as u32) != 0
    }

    /// `fmi2SetDebugLogging`: with no categories, all on (`on`) or back to the status categories
    /// only; otherwise switches the named ones. Unknown names give an error message.
    pub(crate) fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Result<(), String> {
        if categories.is_empty() {
            self.enabled = if on { ALL_MASK } else { DEFAULT_MASK };
            return Ok(());
        }
        let mut mask = 0;
        for c in categories {
            match LOG_CATEGORIES.iter().position(|(n, _)| n == c) {
                Some(i) if i == Cat::All as usize => mask |= ALL_MASK,
                Some(i) => mask |= 1 << i,
                None => {
                    let names: Vec<&str> = LOG_CATEGORIES.iter().map(|(n, _)| *n).collect();
                    return Err(format!("unknown log category '{c}' (declared: {})", names.join(", ")));
                }
            }
        }
        if on {
            self.enabled |= mask;
        } else {
            self.enabled &= !mask;
        }
        Ok(())
    }

    /// Sends `msg` if `cat` is enabled.
    pub(crate) fn log(&self, status: fmi2Status, cat: Cat, msg: &str) {
        if !self.enabled(cat) {
            return;
        }
        let cat_name = LOG_CATEGORIES[cat as usize].0;
        match &self.sink {
            Sink::C { logger: Some(f), env } => {
                let text = escape(msg);
                let (Ok(m), Ok(c)) = (CString::new(text), CString::new(cat_name)) else { return };
                // SAFETY: the master's logger, called with NUL-terminated strings that live for
                // the call, and no variadic arguments (the message contains no conversion).
                unsafe { f(*env, self.name.as_ptr(), status, c.as_ptr(), m.as_ptr()) };
            }
            Sink::C { logger: None, .. } | Sink::C3 { logger: None, .. } => {}
            Sink::C3 { logger: Some(f), env } => {
                let text = limit(&fmi3_text(msg));
                let (Ok(m), Ok(c)) = (CString::new(text), CString::new(cat_name)) else { return };
                // SAFETY: the master's logger, called with NUL-terminated strings that live for
                // the call.
                unsafe { f(*env, status, c.as_ptr(), m.as_ptr()) };
            }
            Sink::Rust(f) => f(status, cat_name, msg),
        }
    }
}

/// Escapes a message for a printf-formatting master: `%` -> `%%`, `#` -> `##`, no NULs,
/// at most ~2000 bytes (cut at a character boundary).
fn escape(msg: &str) -> String {
    let mut o = String::with_capacity(msg.len() + 8);
    for c in msg.chars() {
        if o.len() > 1990 {
            o.push_str(" ...");
            break;
        }
        match c {
            '%' => o.push_str("%%"),
            '#' => o.push_str("##"),
            '\0' => {}
            c => o.push(c),
        }
    }
    o
}

/// A plain-text message: no NULs, at most ~2000 bytes (cut at a character boundary).
fn limit(msg: &str) -> String {
    let mut o: String = msg.chars().filter(|&c| c != '\0').collect();
    if o.len() > 1990 {
        let mut end = 1990;
        while !o.is_char_boundary(end) {
            end -= 1;
        }
        o.truncate(end);
        o.push_str(" ...");
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn escaping() {
        assert_eq!(escape("100% #r1# a\0b"), "100%% ##r1## ab");
        let long = "x".repeat(5000);
        assert!(escape(&long).len() < 2000);
        let mut l = Logger::new(Sink::C { logger: None, env: std::ptr::null_mut() }, "a", false);
        assert!(l.enabled(Cat::Error) && !l.enabled(Cat::Events));
        l.set_debug_logging(true, &["logEvents"]).unwrap();
        assert!(l.enabled(Cat::Events) && !l.enabled(Cat::Calls));
        l.set_debug_logging(true, &["logAll"]).unwrap();
        assert!(l.enabled(Cat::Calls));
        l.set_debug_logging(false, &[]).unwrap();
        assert!(!l.enabled(Cat::Calls) && l.enabled(Cat::Error));
        assert!(l.set_debug_logging(true, &["nope"]).is_err());
    }
}
