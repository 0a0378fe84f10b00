//! What can go wrong with an FMU, from opening the file to a failed call mid-play: one
//! sentence each, naming the file, the variable or the FMI function.

use std::fmt;

/// Which list of the scenario names a variable: what it must be, and the scenario key to blame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// A drive channel: a real input.
    Input,
    /// A response channel: a real output.
    Output,
    /// A start value: a real parameter.
    Parameter,
}

impl Role {
    /// What a variable in this role must be, in words.
    pub fn wanted(self) -> &'static str {
        match self {
            Role::Input => "a Real (FMI 3.0: Float64) scalar of causality \"input\"",
            Role::Output => "a Real (FMI 3.0: Float64) scalar of causality \"output\"",
            Role::Parameter => "a Real (FMI 3.0: Float64) scalar of causality \"parameter\"",
        }
    }
}

/// An FMI status other than OK, as the FMU returned it (FMI 2.0 and 3.0 number them alike;
/// 3.0 has no Pending).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// `fmi2Warning` (1): accepted, never an error.
    Warning,
    /// `fmi2Discard` (2).
    Discard,
    /// `fmi2Error` (3).
    Error,
    /// `fmi2Fatal` (4): the instance is unusable.
    Fatal,
    /// `fmi2Pending` (5): asynchronous steps are not used by rigloop.
    Pending,
    /// A value outside the standard's enumeration.
    Other(i32),
}

impl Status {
    /// The status of a raw return value, `None` for `fmi2OK`.
    pub fn from_raw(raw: i32) -> Option<Status> {
        Some(match raw {
            0 => return None,
            1 => Status::Warning,
            2 => Status::Discard,
            3 => Status::Error,
            4 => Status::Fatal,
            5 => Status::Pending,
            x => Status::Other(x),
        })
    }
}

impl Status {
    /// The status named in the FMI version of `function` (`fmi3Error` for an `fmi3...` call,
    /// `fmi2Error` otherwise).
    pub fn named(self, function: &str) -> String {
        let text = self.to_string();
        if function.starts_with("fmi3") {
            match self {
                Status::Pending => "status 5 (not an FMI 3.0 status)".into(),
                Status::Other(x) => format!("status {x} (not an FMI 3.0 status)"),
                _ => text.replacen("fmi2", "fmi3", 1),
            }
        } else {
            text
        }
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Status::Warning => write!(f, "fmi2Warning"),
            Status::Discard => write!(f, "fmi2Discard"),
            Status::Error => write!(f, "fmi2Error"),
            Status::Fatal => write!(f, "fmi2Fatal"),
            Status::Pending => write!(f, "fmi2Pending"),
            Status::Other(x) => write!(f, "status {x} (not an FMI 2.0 status)"),
        }
    }
}

/// Why an FMU cannot be used, or why a call into it failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FmuError {
    /// The file does not exist.
    #[error("{path}: no such file")]
    Missing {
        /// The FMU's path as given.
        path: String,
    },
    /// The file could not be read or unpacked.
    #[error("{path}: cannot be read ({detail})")]
    Io {
        /// The FMU's path.
        path: String,
        /// The system's reason.
        detail: String,
    },
    /// The file is not a zip archive, so not an FMU.
    #[error("{path}: is not an FMU (not a zip archive: {detail})")]
    NotZip {
        /// The FMU's path.
        path: String,
        /// The zip reader's reason.
        detail: String,
    },
    /// The archive holds no `modelDescription.xml` at its root.
    #[error("{path}: is not an FMU (no modelDescription.xml at the root of the archive)")]
    NoDescription {
        /// The FMU's path.
        path: String,
    },
    /// `modelDescription.xml` is not what FMI 2.0 or 3.0 describes.
    #[error("{path}: modelDescription.xml is not valid ({detail})")]
    BadDescription {
        /// The FMU's path.
        path: String,
        /// What is wrong in it.
        detail: String,
    },
    /// The FMU is of an FMI version rigloop does not load.
    #[error("{path}: is an FMI {version} FMU; rigloop loads FMI 2.0 and FMI 3.0 FMUs only")]
    UnsupportedVersion {
        /// The FMU's path.
        path: String,
        /// Its `fmiVersion` attribute.
        version: String,
    },
    /// The interface asked for is not one the FMU offers.
    #[error("{path}: offers no {asked} interface (it offers {offered})")]
    InterfaceNotOffered {
        /// The FMU's path.
        path: String,
        /// The interface asked for.
        asked: &'static str,
        /// What it offers.
        offered: String,
    },
    /// The archive has no shared library for the platform rigloop runs on.
    #[error("{path}: has no binary for this platform ({expected} is not in the archive)")]
    NoBinary {
        /// The FMU's path.
        path: String,
        /// The archive entry rigloop looked for.
        expected: String,
    },
    /// The scenario names a variable the FMU does not have.
    #[error("the FMU {path} has no variable '{name}'")]
    UnknownVariable {
        /// The FMU's path.
        path: String,
        /// Where the scenario names it.
        role: Role,
        /// The variable's name.
        name: String,
    },
    /// The variable exists but cannot play the role the scenario gives it.
    #[error("variable '{name}' of the FMU {path} is {} of causality \"{causality}\", not {}", wrong_kind(kind), role.wanted())]
    WrongVariable {
        /// The FMU's path.
        path: String,
        /// Where the scenario names it.
        role: Role,
        /// The variable's name.
        name: String,
        /// Its type (`Real`, `Integer`, `Float64`, `Int32`, ...; `Float64[]` for an FMI 3.0
        /// array).
        kind: String,
        /// Its causality.
        causality: String,
    },
    /// The same variable is named twice.
    #[error("variable '{name}' is named twice")]
    Duplicate {
        /// Where the scenario names it.
        role: Role,
        /// The variable's name.
        name: String,
    },
    /// The shared library could not be loaded or lacks an FMI function.
    #[error("{path}: its binary cannot be loaded ({detail})")]
    Load {
        /// The FMU's path.
        path: String,
        /// The loader's reason.
        detail: String,
    },
    /// `fmi2Instantiate` returned no instance.
    #[error("the FMU '{model}' could not be instantiated ({function} returned NULL{message})")]
    Instantiate {
        /// The instantiate function (`fmi2Instantiate`, `fmi3InstantiateModelExchange`, ...).
        function: &'static str,
        /// The FMU's model name.
        model: String,
        /// What the FMU logged, as `": ..."`, or empty.
        message: String,
    },
    /// A call into the FMU returned an error status.
    #[error("the FMU '{model}' failed: {function} returned {} at t = {time} s{message}", status.named(function))]
    Call {
        /// The FMU's model name.
        model: String,
        /// The FMI function.
        function: &'static str,
        /// What it returned.
        status: Status,
        /// The simulation time of the call.
        time: f64,
        /// What the FMU logged, as `": ..."`, or empty.
        message: String,
    },
    /// The FMU asked to end the simulation (`terminateSimulation`).
    #[error("the FMU '{model}' asked to terminate the simulation at t = {time} s")]
    Terminated {
        /// The FMU's model name.
        model: String,
        /// The simulation time.
        time: f64,
    },
    /// The state or outputs became non-finite or unbounded (the specimen diverged: an outcome
    /// of the campaign, not a fault of the FMU).
    #[error("the FMU's state became non-finite or unbounded at sample {sample} of the play")]
    Diverged {
        /// Sample index since the start of the play.
        sample: u64,
    },
}

/// "a Real", "an Int32", "an array Float64[]": the article and the type.
fn wrong_kind(kind: &str) -> String {
    let article = if kind.starts_with(['A', 'E', 'I', 'U']) { "an" } else { "a" };
    format!("{article} {kind}")
}
