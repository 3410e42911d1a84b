//! [`ConfigError`]: why a config was refused, naming the key, the value and the fix.

use std::fmt;
use std::path::{Path, PathBuf};

/// What kind of problem a [`ConfigError`] reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConfigErrorKind {
    /// The file could not be read.
    Io,
    /// The text is not valid TOML.
    Syntax,
    /// Valid TOML that does not fit the schema: a missing, unknown or mistyped key.
    Schema,
    /// A value out of its range, or a combination of values the model refuses.
    Value,
}

/// Why a config was refused.
///
/// [`Display`](fmt::Display) gives one line (a syntax error adds the offending
/// source line and a caret): the file and position where known, the dotted
/// key, the value, why it is refused and the fix where there is one, e.g.
/// `configs/a.toml: line 27, column 8: simulation.dt_s = 2e-5 is unstable for RK4: ...`.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError(Box<Inner>);

#[derive(Clone, Debug, PartialEq)]
struct Inner {
    kind: ConfigErrorKind,
    key: Option<String>,
    message: String,
    /// 1-based line and column.
    position: Option<(usize, usize)>,
    /// The source line of a syntax error, shown with a caret.
    source_line: Option<String>,
    file: Option<PathBuf>,
}

impl ConfigError {
    fn new(kind: ConfigErrorKind, key: Option<String>, message: String) -> Self {
        ConfigError(Box::new(Inner {
            kind,
            key,
            message,
            position: None,
            source_line: None,
            file: None,
        }))
    }

    /// A value or combination refused by validation; `message` names `key` itself.
    pub(super) fn value(key: &str, message: String) -> Self {
        Self::new(ConfigErrorKind::Value, Some(key.to_owned()), message)
    }

    /// A schema error (missing, unknown or mistyped key); `key` empty when unknown.
    pub(super) fn schema(key: String, message: String) -> Self {
        let key = (!key.is_empty()).then_some(key);
        Self::new(ConfigErrorKind::Schema, key, message)
    }

    /// A TOML syntax error at `position`, with its source line.
    pub(super) fn syntax(
        message: String,
        position: Option<(usize, usize)>,
        source_line: Option<String>,
    ) -> Self {
        let mut error = Self::new(ConfigErrorKind::Syntax, None, message);
        error.0.position = position;
        error.0.source_line = source_line;
        error
    }

    /// The file `path` could not be read.
    pub(super) fn io(path: &Path, error: &std::io::Error) -> Self {
        let message = format!("cannot read the config file: {error}");
        Self::new(ConfigErrorKind::Io, None, message).in_file(path)
    }

    /// The same error, at 1-based `(line, column)` unless it already has a position.
    pub(super) fn at(mut self, position: Option<(usize, usize)>) -> Self {
        self.0.position = self.0.position.or(position);
        self
    }

    /// The same error, reported for the file `path`.
    pub fn in_file(mut self, path: &Path) -> Self {
        self.0.file = Some(path.to_owned());
        self
    }

    /// The dotted key the error is about (`simulation.dt_s`; `gears` for the
    /// geometry as a whole), when there is one.
    pub fn key(&self) -> Option<&str> {
        self.0.key.as_deref()
    }

    /// What kind of problem this is.
    pub fn kind(&self) -> ConfigErrorKind {
        self.0.kind
    }

    /// The explanation, without file or position.
    pub fn message(&self) -> &str {
        &self.0.message
    }

    /// 1-based line and column in the config text, where known.
    pub fn position(&self) -> Option<(usize, usize)> {
        self.0.position
    }

    /// The config file, for errors from [`Config::load`](super::Config::load).
    pub fn file(&self) -> Option<&Path> {
        self.0.file.as_deref()
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let e = &self.0;
        if let Some(file) = &e.file {
            write!(f, "{}: ", file.display())?;
        }
        if let Some((line, column)) = e.position {
            write!(f, "line {line}, column {column}: ")?;
        }
        f.write_str(&e.message)?;
        if let (Some(text), Some((_, column))) = (&e.source_line, e.position) {
            write!(f, "\n    {text}\n    {:>column$}", "^")?;
        }
        Ok(())
    }
}

impl std::error::Error for ConfigError {}
