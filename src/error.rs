//! Errors of the library. Each error names the problem and where it is (file, line, column,
//! field), so a user can fix the input without reading the source.

use std::path::PathBuf;

/// An error and its causes, as one line: each cause after a colon, unless the message
/// already says it (how the binary and the Python package print every error).
pub fn chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let s_text = s.to_string();
        if !text.contains(&s_text) {
            text += &format!(": {s_text}");
        }
        source = s.source();
    }
    text
}

/// Anything that can go wrong while loading a scenario or an experiment: reading files,
/// parsing the TOML, checking values, or parsing and checking the layout map.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// No scenario or experiment file by that name or path.
    #[error("{what} '{name}' not found (looked for {})", .searched.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "))]
    NotFound {
        /// What was looked for: `scenario` or `experiment`.
        what: &'static str,
        /// The name or path asked for.
        name: String,
        /// The paths tried, in order.
        searched: Vec<PathBuf>,
    },

    /// A file could not be read.
    #[error("cannot read {}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },

    /// The scenario file is not valid TOML, or has unknown keys or wrong types.
    #[error("{}:{line}:{column}: {message}", .path.display())]
    Toml {
        /// The file.
        path: PathBuf,
        /// 1-based line of the problem.
        line: usize,
        /// 1-based column of the problem.
        column: usize,
        /// What is wrong, as the TOML parser says it.
        message: String,
    },

    /// A value is out of its allowed range.
    #[error("{}: `{field}` {message}", .path.display())]
    Invalid {
        /// The file the value comes from.
        path: PathBuf,
        /// The value's dotted key.
        field: String,
        /// What is wrong with it (follows the key in the message).
        message: String,
    },

    /// A value given on the command line or from Python (`origin`: the flag, or
    /// `--set KEY=VALUE`) is out of range or of the wrong type.
    #[error("{origin}: `{field}` {message}")]
    Override {
        /// The flag or override that set the value.
        origin: String,
        /// The value's dotted key.
        field: String,
        /// What is wrong with it (follows the key in the message).
        message: String,
    },

    /// The layout map is malformed or describes an impossible warehouse.
    #[error("{}:{line}:{column}: {message}", .path.display())]
    Layout {
        /// The layout file.
        path: PathBuf,
        /// 1-based line in the layout file (0 when the problem is the map as a whole).
        line: usize,
        /// 1-based column in the layout file (0 when the problem is a whole line or the map).
        column: usize,
        /// What is wrong with the map.
        message: String,
    },
}
