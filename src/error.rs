//! One error type for the whole crate, wrapping a private kind so errors carry context
//! (which file, which field, which joint) and can grow without breaking users.
//!
//! Each message is complete on its own (the command line prints only `{error}`); where
//! another error caused it, that error is also kept, typed, as [`std::error::Error::source`].

use std::fmt;

/// The cause of an error, kept as the error it was.
type Cause = Box<dyn std::error::Error + Send + Sync + 'static>;

/// An arm8r error: what went wrong and where.
///
/// # Examples
/// ```
/// use std::error::Error as _;
/// let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
/// let err = arm8r::Error::file("arm.yaml", io);
/// assert_eq!(err.to_string(), "arm.yaml: no such file");
/// assert_eq!(err.subject(), Some("arm.yaml"));
/// assert!(err.source().unwrap().downcast_ref::<std::io::Error>().is_some());
/// ```
#[derive(Debug, thiserror::Error)]
#[error(transparent)]
pub struct Error(Box<ErrorKind>);

#[derive(Debug, thiserror::Error)]
enum ErrorKind {
    /// The arm model is not one this planar model can represent.
    #[error("arm model: {0}")]
    Model(String),
    /// A URDF could not be read or does not describe a planar serial arm.
    #[error("URDF {origin}: {message}")]
    Urdf {
        /// The file (or `"<string>"`) the URDF came from.
        origin: String,
        message: String,
        #[source]
        cause: Option<Cause>,
    },
    /// A configuration value is missing, unknown, of the wrong type or out of range.
    #[error("parameter '{key}': {message}")]
    Config { key: String, message: String },
    /// A configuration or data file could not be read, parsed or written.
    #[error("{path}: {cause}")]
    File {
        path: String,
        #[source]
        cause: Cause,
    },
    /// Bad numeric input (NaN, infinity, wrong length).
    #[error("{field}: {message}")]
    Input { field: String, message: String },
    /// Anything from the middleware or the operating system.
    #[error("{message}")]
    Runtime {
        message: String,
        #[source]
        cause: Option<Cause>,
    },
}

impl Error {
    fn new(kind: ErrorKind) -> Self {
        Self(Box::new(kind))
    }

    pub(crate) fn model(message: impl Into<String>) -> Self {
        Self::new(ErrorKind::Model(message.into()))
    }

    pub(crate) fn urdf(origin: impl Into<String>, message: impl Into<String>) -> Self {
        Self::new(ErrorKind::Urdf {
            origin: origin.into(),
            message: message.into(),
            cause: None,
        })
    }

    /// A URDF error caused by `cause` (kept as the source).
    pub(crate) fn urdf_caused(
        origin: impl Into<String>,
        message: impl Into<String>,
        cause: impl Into<Cause>,
    ) -> Self {
        Self::new(ErrorKind::Urdf {
            origin: origin.into(),
            message: message.into(),
            cause: Some(cause.into()),
        })
    }

    /// The same error about another URDF source (a file name instead of the robot's).
    pub(crate) fn with_urdf_origin(mut self, new: &str) -> Self {
        if let ErrorKind::Urdf { origin, .. } = &mut *self.0 {
            *origin = new.to_string();
        }
        self
    }

    /// A configuration error for `key`.
    ///
    /// # Examples
    /// ```
    /// let err = arm8r::Error::config("rate_hz", "must be > 0, got -1");
    /// assert_eq!(err.to_string(), "parameter 'rate_hz': must be > 0, got -1");
    /// assert_eq!(err.subject(), Some("rate_hz"));
    /// ```
    pub fn config(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self::new(ErrorKind::Config {
            key: key.into(),
            message: message.into(),
        })
    }

    /// A file that could not be read, parsed or written; `cause` is the error that says
    /// why (an I/O or parser error, kept as the source) or a message.
    ///
    /// # Examples
    /// ```
    /// let err = arm8r::Error::file("out.csv", "disk full");
    /// assert_eq!(err.to_string(), "out.csv: disk full");
    /// ```
    pub fn file(path: impl Into<String>, cause: impl Into<Cause>) -> Self {
        Self::new(ErrorKind::File {
            path: path.into(),
            cause: cause.into(),
        })
    }

    /// Bad numeric input in `field`.
    ///
    /// # Examples
    /// ```
    /// let err = arm8r::Error::input("goal", "must be finite, got [NaN, 1]");
    /// assert_eq!(err.subject(), Some("goal"));
    /// ```
    pub fn input(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::new(ErrorKind::Input {
            field: field.into(),
            message: message.into(),
        })
    }

    /// A failure from the middleware or the system, described by `message`.
    ///
    /// # Examples
    /// ```
    /// let err = arm8r::Error::runtime("cannot start the runtime");
    /// assert_eq!(err.subject(), None);
    /// ```
    pub fn runtime(message: impl fmt::Display) -> Self {
        Self::new(ErrorKind::Runtime {
            message: message.to_string(),
            cause: None,
        })
    }

    /// A failure from the middleware or the system: `what` failed because of `cause`
    /// (kept as the source).
    ///
    /// # Examples
    /// ```
    /// use std::error::Error as _;
    /// let io = std::io::Error::other("refused");
    /// let err = arm8r::Error::runtime_caused("publishing thread", io);
    /// assert_eq!(err.to_string(), "publishing thread: refused");
    /// assert!(err.source().is_some());
    /// ```
    pub fn runtime_caused(what: impl fmt::Display, cause: impl Into<Cause>) -> Self {
        let cause = cause.into();
        Self::new(ErrorKind::Runtime {
            message: format!("{what}: {cause}"),
            cause: Some(cause),
        })
    }

    /// The configuration key, input field or file this error is about, if any.
    pub fn subject(&self) -> Option<&str> {
        match &*self.0 {
            ErrorKind::Config { key, .. } => Some(key),
            ErrorKind::Input { field, .. } => Some(field),
            ErrorKind::File { path, .. } => Some(path),
            ErrorKind::Urdf { origin, .. } => Some(origin),
            ErrorKind::Model(_) | ErrorKind::Runtime { .. } => None,
        }
    }

    /// The same error as coming out of the file `path` (used when a key's error comes out
    /// of a parameter file); the original error stays its source. A file error is kept.
    ///
    /// # Examples
    /// ```
    /// let err = arm8r::Error::config("eps", "must be > 0").in_file("run.yaml");
    /// assert_eq!(err.to_string(), "run.yaml: parameter 'eps': must be > 0");
    /// assert_eq!(err.subject(), Some("run.yaml"));
    /// ```
    pub fn in_file(self, path: &str) -> Self {
        match &*self.0 {
            ErrorKind::File { .. } => self,
            _ => Self::file(path, self),
        }
    }
}

/// How an error message shows a string that came from outside: whole if it is short, else
/// its first 64 characters and its size, so a 40 MB value costs a short line, never 40 MB
/// of formatting and log.
pub(crate) fn quote(s: &str) -> String {
    const SHOWN: usize = 64;
    match s.char_indices().nth(SHOWN) {
        None => s.to_string(),
        Some((cut, _)) => format!("{}… ({} bytes)", &s[..cut], s.len()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error as _;

    #[test]
    fn causes_are_kept_as_sources_not_strings() {
        let io = std::io::Error::new(std::io::ErrorKind::PermissionDenied, "denied");
        let err = Error::file("a.yaml", io).in_file("b.yaml");
        assert_eq!(err.subject(), Some("a.yaml"));
        let wrapped = Error::config("k", "bad").in_file("c.yaml");
        let inner = wrapped.source().unwrap().downcast_ref::<Error>().unwrap();
        assert_eq!(inner.subject(), Some("k"));
        let urdf = Error::urdf_caused("x.urdf", "not a valid URDF: eof", Error::model("m"));
        assert_eq!(urdf.to_string(), "URDF x.urdf: not a valid URDF: eof");
        assert_eq!(urdf.with_urdf_origin("y.urdf").subject(), Some("y.urdf"));
        assert!(Error::config("k", "v").source().is_none());
        assert!(Error::runtime("r").source().is_none());
    }

    #[test]
    fn quote_keeps_short_strings_and_cuts_long_ones_at_a_char_boundary() {
        assert_eq!(quote("base_link"), "base_link");
        let long = "é".repeat(100);
        let q = quote(&long);
        assert_eq!(q, format!("{}… (200 bytes)", "é".repeat(64)));
        assert_eq!(quote(&"x".repeat(64)), "x".repeat(64));
    }

    #[test]
    fn error_is_small_and_thread_safe() {
        fn send_sync<T: Send + Sync + 'static>() {}
        send_sync::<Error>();
        assert_eq!(std::mem::size_of::<Error>(), std::mem::size_of::<usize>());
    }
}
