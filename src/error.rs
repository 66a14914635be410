//! One error type for the whole crate, wrapping a private kind so errors carry context
//! (which file, which field, which joint) and can grow without breaking users.

use std::fmt;

/// An arm8r error: what went wrong and where.
#[derive(Debug)]
pub struct Error {
    kind: ErrorKind,
}

#[derive(Debug)]
enum ErrorKind {
    /// The arm model is not one this planar model can represent.
    Model(String),
    /// A URDF could not be read or does not describe a planar serial arm.
    Urdf { source: String, message: String },
    /// A configuration value is missing, unknown, of the wrong type or out of range.
    Config { key: String, message: String },
    /// A configuration or data file could not be read or parsed.
    File { path: String, message: String },
    /// Bad numeric input (NaN, infinity, wrong length).
    Input { field: String, message: String },
    /// Anything from the middleware or the operating system.
    Runtime(String),
}

impl Error {
    pub(crate) fn model(message: impl Into<String>) -> Self {
        Self {
            kind: ErrorKind::Model(message.into()),
        }
    }
    pub(crate) fn urdf(source: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            kind: ErrorKind::Urdf {
                source: source.into(),
                message: message.into(),
            },
        }
    }
    /// A configuration error for `key`.
    pub fn config(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            kind: ErrorKind::Config {
                key: key.into(),
                message: message.into(),
            },
        }
    }
    /// A file that could not be read or parsed.
    pub fn file(path: impl Into<String>, message: impl fmt::Display) -> Self {
        Self {
            kind: ErrorKind::File {
                path: path.into(),
                message: message.to_string(),
            },
        }
    }
    /// Bad numeric input in `field`.
    pub fn input(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            kind: ErrorKind::Input {
                field: field.into(),
                message: message.into(),
            },
        }
    }
    /// A failure from the middleware or the system.
    pub fn runtime(message: impl fmt::Display) -> Self {
        Self {
            kind: ErrorKind::Runtime(message.to_string()),
        }
    }

    /// The configuration key, input field or file this error is about, if any.
    pub fn subject(&self) -> Option<&str> {
        match &self.kind {
            ErrorKind::Config { key, .. } => Some(key),
            ErrorKind::Input { field, .. } => Some(field),
            ErrorKind::File { path, .. } => Some(path),
            ErrorKind::Urdf { source, .. } => Some(source),
            ErrorKind::Model(_) | ErrorKind::Runtime(_) => None,
        }
    }

    /// Prefixes the message with a file name, keeping the kind (used when a config key
    /// error comes out of a parameter file).
    pub fn in_file(self, path: &str) -> Self {
        match self.kind {
            ErrorKind::File { .. } => self,
            _ => Self::file(path, self),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            ErrorKind::Model(m) => write!(f, "arm model: {m}"),
            ErrorKind::Urdf { source, message } => write!(f, "URDF {source}: {message}"),
            ErrorKind::Config { key, message } => write!(f, "parameter '{key}': {message}"),
            ErrorKind::File { path, message } => write!(f, "{path}: {message}"),
            ErrorKind::Input { field, message } => write!(f, "{field}: {message}"),
            ErrorKind::Runtime(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for Error {}
