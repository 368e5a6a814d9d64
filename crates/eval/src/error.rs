//! Why an evaluation could not run: a corpus list or truth file that cannot be read or is
//! malformed, a log of a corpus that cannot be read, a figure that cannot be drawn.

use std::path::PathBuf;
use thiserror::Error;

/// An evaluation's error; [`std::error::Error::source`] gives the cause of a `Context`, and the
/// alternate form (`{:#}`) prints the whole chain joined by ": ".
#[derive(Debug, Error)]
pub enum EvalError {
    /// Malformed input, described.
    Invalid(String),
    /// What was being done when `source` happened.
    Context {
        what: String,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
    /// A figure that could not be drawn.
    Plot { path: PathBuf, what: String },
}

impl std::fmt::Display for EvalError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EvalError::Invalid(what) => f.write_str(what)?,
            EvalError::Context { what, .. } => f.write_str(what)?,
            EvalError::Plot { path, what } => write!(f, "cannot draw {}: {what}", path.display())?,
        }
        if f.alternate() {
            let mut cause = std::error::Error::source(self);
            while let Some(c) = cause {
                write!(f, ": {c}")?;
                cause = c.source();
            }
        }
        Ok(())
    }
}

/// Says what was being done when an error happened (or what is missing, for an `Option`).
pub(crate) trait Context<T> {
    fn with_context<F: FnOnce() -> String>(self, what: F) -> Result<T, EvalError>;
}

impl<T, E: std::error::Error + Send + Sync + 'static> Context<T> for Result<T, E> {
    fn with_context<F: FnOnce() -> String>(self, what: F) -> Result<T, EvalError> {
        self.map_err(|source| EvalError::Context {
            what: what(),
            source: Box::new(source),
        })
    }
}

impl<T> Context<T> for Option<T> {
    fn with_context<F: FnOnce() -> String>(self, what: F) -> Result<T, EvalError> {
        self.ok_or_else(|| EvalError::Invalid(what()))
    }
}

/// Returns an [`EvalError::Invalid`] with a formatted message.
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err($crate::error::EvalError::Invalid(format!($($arg)*)))
    };
}
pub(crate) use bail;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn context_keeps_the_cause_and_options_say_what_is_missing() {
        let r: Result<u8, _> = "x".parse::<u8>().with_context(|| "`n` = `x`".into());
        let e = r.unwrap_err();
        assert_eq!(e.to_string(), "`n` = `x`");
        assert_eq!(format!("{e:#}"), "`n` = `x`: invalid digit found in string");
        assert!(std::error::Error::source(&e).is_some());
        let o: Result<u8, _> = None.with_context(|| "empty file".into());
        assert_eq!(o.unwrap_err().to_string(), "empty file");
    }
}
