//! Scenarios: a TOML file of parameters plus an ASCII layout, loaded and checked together.

mod config;
mod layout;

pub use config::{
    BatteryConfig, DetectorConfig, HeuristicConfig, OrderConfig, RangeViolation, RewardConfig,
    RobotConfig, ScenarioConfig, TrainingConfig,
};
pub use layout::{Cell, CellKind, Layout, LayoutProblem};

use crate::error::ScenarioError;
use std::path::{Path, PathBuf};

/// A checked scenario: its configuration and its parsed layout.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub config: ScenarioConfig,
    pub layout: Layout,
    /// The file the scenario was loaded from.
    pub path: PathBuf,
}

impl Scenario {
    /// Loads `name_or_path`: an existing file path, or a name looked up as
    /// `scenarios/NAME.toml` in the working directory and then in this crate's folder.
    pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
        let (path, text) = find(name_or_path)?;
        Self::from_toml(&text, &path)
    }

    /// Parses and checks scenario text; `path` locates the layout and names the file in errors.
    pub fn from_toml(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        Self::from_config(parse_toml(text, path)?, path)
    }

    /// Checks a configuration and loads its layout (relative to `path`'s folder).
    pub fn from_config(config: ScenarioConfig, path: &Path) -> Result<Scenario, ScenarioError> {
        config.validate().map_err(|v| ScenarioError::Invalid {
            path: path.to_path_buf(),
            field: v.field.to_string(),
            message: v.message,
        })?;
        let layout_path = path
            .parent()
            .unwrap_or_else(|| Path::new("."))
            .join(&config.layout);
        let layout_text = read(&layout_path)?;
        let located = |p: LayoutProblem| ScenarioError::Layout {
            path: layout_path.clone(),
            line: p.line,
            column: p.column,
            message: p.message,
        };
        let layout = Layout::parse(&layout_text).map_err(located)?;
        layout.check_usable(config.robots.count).map_err(located)?;
        Ok(Scenario {
            config,
            layout,
            path: path.to_path_buf(),
        })
    }
}

/// Finds a scenario by name or path and reads it.
pub fn find(name_or_path: &str) -> Result<(PathBuf, String), ScenarioError> {
    let path = resolve(name_or_path)?;
    let text = read(&path)?;
    Ok((path, text))
}

/// The scenario's `kind` key (`warehouse` when absent or unreadable: the warehouse parser
/// then reports what is wrong).
pub fn kind_of(text: &str) -> String {
    toml::from_str::<toml::Table>(text)
        .ok()
        .and_then(|t| t.get("kind").and_then(|k| k.as_str()).map(str::to_string))
        .unwrap_or_else(|| "warehouse".to_string())
}

/// Deserialises TOML, locating errors by line and column in `path`.
pub fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    path: &Path,
) -> Result<T, ScenarioError> {
    toml::from_str(text).map_err(|e| {
        let (line, column) = e
            .span()
            .map(|s| line_column(text, s.start))
            .unwrap_or((0, 0));
        ScenarioError::Toml {
            path: path.to_path_buf(),
            line,
            column,
            message: e.message().to_string(),
        }
    })
}

fn read(path: &Path) -> Result<String, ScenarioError> {
    std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn resolve(name_or_path: &str) -> Result<PathBuf, ScenarioError> {
    let direct = PathBuf::from(name_or_path);
    if direct.is_file() {
        return Ok(direct);
    }
    let file = format!("{name_or_path}.toml");
    let searched = vec![
        PathBuf::from("scenarios").join(&file),
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenarios")
            .join(&file),
    ];
    searched
        .iter()
        .find(|p| p.is_file())
        .cloned()
        .ok_or_else(|| ScenarioError::NotFound {
            name: name_or_path.to_string(),
            searched: std::iter::once(direct).chain(searched).collect(),
        })
}

/// 1-based line and column of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}
