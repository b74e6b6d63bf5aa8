//! Scenarios: a TOML file read once into one of the scenario kinds ([`ScenarioKind`]): a
//! warehouse (parameters plus an ASCII layout, loaded and checked together) or one of the
//! effort game's kinds.

mod config;
mod effort;
mod layout;
pub mod limits;

pub use config::{
    BatteryConfig, CreditKind, DetectorConfig, HeuristicConfig, OrderConfig, RangeViolation,
    RewardConfig, RobotConfig, ScenarioConfig, TrainingConfig, UnknownCreditKind,
};
pub use effort::{EffortConfig, EffortTraining, GameConfig, ScalingConfig, StudyMethod};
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

/// A scenario file of any kind, by its `kind` key.
#[derive(Debug, Clone)]
pub enum ScenarioKind {
    /// `kind = "warehouse"`, or no `kind`: the robot fleet.
    Warehouse(Box<Scenario>),
    /// `kind = "effort"`: the source chapter's effort game.
    Effort(EffortConfig),
    /// `kind = "effort-scaling"`: the chapter's team-size study.
    EffortScaling(ScalingConfig),
}

/// The kinds a scenario file may name.
const KINDS: &str = "warehouse, effort, effort-scaling";

/// Loads `name_or_path` (an existing file path, or a name looked up as
/// `scenarios/NAME.toml` in the working directory and then in this crate's folder), reading
/// the file once, into the kind it names.
pub fn load(name_or_path: &str) -> Result<ScenarioKind, ScenarioError> {
    let (path, text) = find(name_or_path)?;
    let table: toml::Table = parse_toml(&text, &path)?;
    match table.get("kind") {
        None => Ok(ScenarioKind::Warehouse(Box::new(Scenario::from_toml(
            &text, &path,
        )?))),
        Some(toml::Value::String(k)) if k == "warehouse" => Ok(ScenarioKind::Warehouse(Box::new(
            Scenario::from_toml(&text, &path)?,
        ))),
        Some(toml::Value::String(k)) if k == "effort" => {
            Ok(ScenarioKind::Effort(EffortConfig::from_toml(&text, &path)?))
        }
        Some(toml::Value::String(k)) if k == "effort-scaling" => Ok(ScenarioKind::EffortScaling(
            ScalingConfig::from_toml(&text, &path)?,
        )),
        Some(other) => Err(ScenarioError::Invalid {
            path,
            field: "kind".into(),
            message: format!("must be one of {KINDS} (got {other})"),
        }),
    }
}

impl Scenario {
    /// Loads the warehouse scenario `name_or_path` (see [`load`]); a scenario of another kind
    /// is an error.
    pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
        match load(name_or_path)? {
            ScenarioKind::Warehouse(s) => Ok(*s),
            ScenarioKind::Effort(EffortConfig { name, .. })
            | ScenarioKind::EffortScaling(ScalingConfig { name, .. }) => {
                Err(ScenarioError::Invalid {
                    path: resolve(name_or_path)?,
                    field: "kind".into(),
                    message: format!("'{name}' is an effort game, not a warehouse"),
                })
            }
        }
    }

    /// Parses and checks scenario text; `path` locates the layout and names the file in errors.
    pub fn from_toml(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        Self::from_config(parse_toml(text, path)?, path)
    }

    /// Checks a configuration and loads its layout (relative to `path`'s folder).
    pub fn from_config(config: ScenarioConfig, path: &Path) -> Result<Scenario, ScenarioError> {
        // The values are checked before the layout is even read.
        config.validate().map_err(|v| v.in_file(path))?;
        let layout_text = read(&layout_path(path, &config))?;
        Self::from_config_and_layout(config, &layout_text, path)
    }

    /// Checks a configuration and the text of its layout (errors name the layout file the
    /// configuration points to, relative to `path`'s folder). Reads no file.
    pub fn from_config_and_layout(
        config: ScenarioConfig,
        layout_text: &str,
        path: &Path,
    ) -> Result<Scenario, ScenarioError> {
        let invalid = |v: RangeViolation| v.in_file(path);
        config.validate().map_err(invalid)?;
        let layout_path = layout_path(path, &config);
        let located = |p: LayoutProblem| ScenarioError::Layout {
            path: layout_path.clone(),
            line: p.line,
            column: p.column,
            message: p.message,
        };
        let layout = Layout::parse(layout_text).map_err(located)?;
        layout.check_usable(config.robots.count).map_err(located)?;
        config.validate_against(&layout).map_err(invalid)?;
        Ok(Scenario {
            config,
            layout,
            path: path.to_path_buf(),
        })
    }
}

impl Scenario {
    /// The layout file, relative to the scenario file's folder.
    pub fn layout_path(&self) -> PathBuf {
        layout_path(&self.path, &self.config)
    }
}

fn layout_path(scenario: &Path, config: &ScenarioConfig) -> PathBuf {
    scenario
        .parent()
        .unwrap_or_else(|| Path::new("."))
        .join(&config.layout)
}

/// Finds a scenario by name or path and reads it.
pub fn find(name_or_path: &str) -> Result<(PathBuf, String), ScenarioError> {
    let path = resolve(name_or_path)?;
    let text = read(&path)?;
    Ok((path, text))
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

/// Reads a scenario or layout file (at most [`limits::MAX_TEXT_FILE_BYTES`], a regular file).
fn read(path: &Path) -> Result<String, ScenarioError> {
    crate::files::read_bounded(path, limits::MAX_TEXT_FILE_BYTES).map_err(|source| {
        ScenarioError::Io {
            path: path.to_path_buf(),
            source,
        }
    })
}

fn resolve(name_or_path: &str) -> Result<PathBuf, ScenarioError> {
    let direct = PathBuf::from(name_or_path);
    // A path that exists is the scenario, or the reason it cannot be read (a folder, a FIFO).
    if direct.exists() {
        return Ok(direct);
    }
    let file = format!("{name_or_path}.toml");
    let mut searched = vec![direct];
    for candidate in [
        PathBuf::from("scenarios").join(&file),
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenarios")
            .join(&file),
    ] {
        if !searched.contains(&candidate) {
            searched.push(candidate);
        }
    }
    searched[1..]
        .iter()
        .find(|p| p.is_file())
        .cloned()
        .ok_or_else(|| ScenarioError::NotFound {
            name: name_or_path.to_string(),
            searched,
        })
}

/// 1-based line and column of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}
