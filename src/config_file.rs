//! Reading the validated TOML files of `profiles/` and `sessions/`, with errors a clinician can
//! act on: file, line, column, the field's path and the offending value.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

/// A problem in a TOML file (boxed: errors stay one pointer wide on the happy path).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConfigError(Box<ConfigErrorDetails>);

impl std::ops::Deref for ConfigError {
    type Target = ConfigErrorDetails;
    fn deref(&self) -> &ConfigErrorDetails {
        &self.0
    }
}

impl std::ops::DerefMut for ConfigError {
    fn deref_mut(&mut self) -> &mut ConfigErrorDetails {
        &mut self.0
    }
}

/// Where and what the problem is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConfigErrorDetails {
    pub path: PathBuf,
    /// 1-based line and column of the problem, when known.
    pub line: Option<usize>,
    pub column: Option<usize>,
    /// Dotted path of the field, e.g. `vocabulary.left[2]`; empty for the whole file.
    pub field: String,
    /// The offending value as written, when known.
    pub value: Option<String>,
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let (Some(l), Some(c)) = (self.line, self.column) {
            write!(f, ":{l}:{c}")?;
        }
        if !self.field.is_empty() {
            write!(f, ": field `{}`", self.field)?;
        }
        if let Some(v) = &self.value {
            write!(f, " = {v}")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ConfigError {}

/// 1-based line and column of byte `offset` in `text`.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

impl ConfigError {
    /// An error located at `span` of `text` (a value's byte range, as `toml::Spanned` gives).
    pub fn at(
        path: &Path,
        text: &str,
        span: Range<usize>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        let (line, column) = line_col(text, span.start);
        let value = text
            .get(span)
            .map(|v| v.trim().to_string())
            .filter(|v| !v.is_empty());
        ConfigError(Box::new(ConfigErrorDetails {
            path: path.to_path_buf(),
            line: Some(line),
            column: Some(column),
            field: field.into(),
            value,
            message: message.into(),
        }))
    }

    /// An error about the file as a whole or a field without a known position.
    pub fn general(path: &Path, field: impl Into<String>, message: impl Into<String>) -> Self {
        ConfigError(Box::new(ConfigErrorDetails {
            path: path.to_path_buf(),
            line: None,
            column: None,
            field: field.into(),
            value: None,
            message: message.into(),
        }))
    }
}

/// Reads `path` and deserialises it, turning parse and type errors into [`ConfigError`]s.
/// The span of `key`'s value on its `key = value` line in the table starting at `table` (the
/// span toml gives a table read whole as one `Spanned`), up to the next table header, so an
/// error about one of the table's fields points at that field's line.
pub fn value_span_in(text: &str, table: Range<usize>, key: &str) -> Option<Range<usize>> {
    let body = text.get(table.start..)?;
    let mut offset = table.start;
    for (i, line) in body.split_inclusive('\n').enumerate() {
        if i > 0 && line.trim_start().starts_with('[') {
            break;
        }
        if let Some(rest) = line.trim_start().strip_prefix(key)
            && let Some(value) = rest.trim_start().strip_prefix('=')
        {
            let value = value.trim_start();
            let start = offset + line.len() - value.len();
            return Some(start..start + value.trim_end().len());
        }
        offset += line.len();
    }
    None
}

pub fn read_toml<T: DeserializeOwned>(path: &Path) -> Result<(T, String), ConfigError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| ConfigError::general(path, "", format!("cannot read: {e}")))?;
    let value = parse_toml(path, &text)?;
    Ok((value, text))
}

/// Deserialises `text` (named `path` in errors).
pub fn parse_toml<T: DeserializeOwned>(path: &Path, text: &str) -> Result<T, ConfigError> {
    let de =
        toml::Deserializer::parse(text).map_err(|e| toml_error(path, text, &e, String::new()))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        // `toml::Spanned` wrappers show up as a private field name in the path: drop them.
        let field = e
            .path()
            .to_string()
            .replace(".$__serde_spanned_private_value", "");
        let field = if field == "." { String::new() } else { field };
        toml_error(path, text, e.inner(), field)
    })
}

fn toml_error(path: &Path, text: &str, e: &toml::de::Error, field: String) -> ConfigError {
    let message = e.message().trim().to_string();
    match e.span() {
        Some(span) => ConfigError::at(path, text, span, field, message),
        None => ConfigError::general(path, field, message),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct T {
        name: String,
        inner: Inner,
    }
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Inner {
        sets: u32,
        gestures: Vec<crate::gesture::Gesture>,
    }

    #[test]
    fn errors_name_line_column_field_and_value() {
        let p = Path::new("x.toml");
        let text = "name = \"a\"\n[inner]\nsets = 3\ngestures = [\"rest\", \"wave\"]\n";
        let e = parse_toml::<T>(p, text).unwrap_err();
        assert_eq!((e.line, e.column), (Some(4), Some(21)), "{e}");
        assert_eq!(e.field, "inner.gestures[1]");
        assert_eq!(e.value.as_deref(), Some("\"wave\""));
        assert!(
            e.to_string()
                .starts_with("x.toml:4:21: field `inner.gestures[1]` = \"wave\": "),
            "{e}"
        );
        let e =
            parse_toml::<T>(p, "name = \"a\"\n[inner]\nsets = -3\ngestures = []\n").unwrap_err();
        assert_eq!(e.field, "inner.sets");
        assert_eq!(e.line, Some(3));
        let e = parse_toml::<T>(p, "name = \n").unwrap_err();
        assert_eq!(e.line, Some(1));
    }
}
