//! Rust errors as the Python package's exceptions (`cdsim.errors`: `Error` and its subclasses,
//! each also the builtin a user's `except` already catches). The classes live in Python; they
//! are looked up when raised, so the native module never imports the package at its own import.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

/// Which of the package's exceptions.
#[derive(Clone, Copy, Debug)]
pub enum Kind {
    /// A scenario, its overrides, or an argument that names a part of it (`ValueError`).
    Scenario,
    /// A command, or a controller's input such as K_des (`ValueError`).
    Command,
    /// A call at the wrong time: step before reset, after the end (`RuntimeError`).
    State,
    /// A run that stopped before its end (`RuntimeError`), with `.summary` and `.stop`.
    RunStopped,
    /// A file that could not be written: the recording, the summary (`ValueError`, as before).
    Output,
    /// A plant written in Python that failed or returned a malformed sample (`ValueError`).
    Plant,
}

impl Kind {
    fn class(self) -> &'static str {
        match self {
            Kind::Scenario => "ScenarioError",
            Kind::Command => "CommandError",
            Kind::State => "StateError",
            Kind::RunStopped => "RunStopped",
            Kind::Output => "OutputError",
            Kind::Plant => "PlantError",
        }
    }
}

/// The exception `kind` with `message`; the builtin it derives from if the package's classes
/// cannot be found (the native module used on its own).
pub fn raise(kind: Kind, message: impl std::fmt::Display) -> PyErr {
    let message = message.to_string();
    Python::attach(|py| {
        let class = py
            .import("cdsim.errors")
            .and_then(|m| m.getattr(kind.class()));
        match class {
            Ok(c) => match c.call1((message.clone(),)) {
                Ok(e) => PyErr::from_value(e),
                Err(e) => e,
            },
            Err(_) => match kind {
                Kind::Scenario | Kind::Command | Kind::Output | Kind::Plant => {
                    PyValueError::new_err(message)
                }
                Kind::State | Kind::RunStopped => PyRuntimeError::new_err(message),
            },
        }
    })
}

pub fn scenario(e: impl std::fmt::Display) -> PyErr {
    raise(Kind::Scenario, e)
}

pub fn command(e: impl std::fmt::Display) -> PyErr {
    raise(Kind::Command, e)
}

pub fn state(e: impl std::fmt::Display) -> PyErr {
    raise(Kind::State, e)
}

/// A library error by what it is about: writing a file is output, a refused command is the
/// command's, everything about loading and starting a scenario is the scenario's.
pub fn of(e: cdsim::Error) -> PyErr {
    use cdsim::Error as E;
    match &e {
        E::Record { .. } | E::Table { .. } | E::Plot { .. } | E::Serialise { .. } => {
            raise(Kind::Output, e)
        }
        E::Io { what, .. }
            if what.starts_with("cannot write") || what.starts_with("cannot create") =>
        {
            raise(Kind::Output, e)
        }
        E::Command(_) => raise(Kind::Command, e),
        E::Plant(_) => raise(Kind::Plant, e),
        _ => raise(Kind::Scenario, e),
    }
}
