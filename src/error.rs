//! Errors of the library. Each error names the problem and where it is (file, line, column,
//! field), so a user can fix the input without reading the source.

use std::path::PathBuf;

/// Anything that can go wrong while loading a scenario or an experiment: reading files,
/// parsing the TOML, checking values, or parsing and checking the layout map.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// No scenario file by that name or path.
    #[error("scenario '{name}' not found (looked for {})", .searched.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "))]
    NotFound {
        name: String,
        searched: Vec<PathBuf>,
    },

    /// A file could not be read.
    #[error("cannot read {}", .path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    /// The scenario file is not valid TOML, or has unknown keys or wrong types.
    #[error("{}:{line}:{column}: {message}", .path.display())]
    Toml {
        path: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },

    /// A value is out of its allowed range.
    #[error("{}: `{field}` {message}", .path.display())]
    Invalid {
        path: PathBuf,
        field: String,
        message: String,
    },

    /// A value given on the command line or from Python (`origin`: the flag, or
    /// `--set KEY=VALUE`) is out of range or of the wrong type.
    #[error("{origin}: `{field}` {message}")]
    Override {
        origin: String,
        field: String,
        message: String,
    },

    /// The layout map is malformed or describes an impossible warehouse.
    #[error("{}:{line}:{column}: {message}", .path.display())]
    Layout {
        path: PathBuf,
        /// 1-based line in the layout file (0 when the problem is the map as a whole).
        line: usize,
        /// 1-based column in the layout file (0 when the problem is a whole line or the map).
        column: usize,
        message: String,
    },
}
