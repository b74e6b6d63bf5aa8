//! Scenarios: the world a TOML file describes, and nothing else (what is learned in it is an
//! experiment, [`crate::experiment`]). A warehouse scenario is parameters plus an ASCII
//! layout, loaded and checked together; the effort game's kinds are in [`effort`].

pub mod bundled;
mod config;
mod effort;
mod layout;
pub mod limits;
pub mod zoned;

pub use config::{
    BatteryConfig, CounterfactualScope, CreditKind, CriticHeads, OrderConfig, RangeViolation,
    RewardConfig, RobotClass, RobotClassConfig, RobotConfig, ScenarioConfig, UnknownCreditKind,
    ZoneGrid,
};
pub use effort::{EffortConfig, EffortTraining, GameConfig, ScalingConfig, StudyMethod};
pub use layout::{Cell, CellKind, Layout, LayoutProblem};

use crate::error::ScenarioError;
use std::path::{Path, PathBuf};

/// A checked scenario: its configuration and its parsed layout.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The checked configuration.
    pub config: ScenarioConfig,
    /// The parsed layout map.
    pub layout: Layout,
    /// The file the scenario was loaded from.
    pub path: PathBuf,
}

/// One value of a scenario or experiment file replaced (or added) before the file is
/// checked: `key` is a dotted path such as `episode_s` or `training.lr_actor`, `value` the
/// TOML value.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The dotted key, such as `episode_s` or `training.lr_actor`.
    pub key: String,
    /// The value it is set to.
    pub value: toml::Value,
    /// Where the override comes from (a flag, `--set KEY=VALUE`, a keyword argument), named
    /// in its errors; `None` for a plain override.
    pub origin: Option<String>,
}

impl Override {
    /// `key` set to `value`.
    pub fn new(key: impl Into<String>, value: toml::Value) -> Override {
        Override {
            key: key.into(),
            value,
            origin: None,
        }
    }

    /// The same override, its errors naming `origin`.
    pub fn from(mut self, origin: impl Into<String>) -> Override {
        self.origin = Some(origin.into());
        self
    }

    /// `KEY=VALUE` (as `--set` takes it): VALUE is read as TOML, or as a string when it is
    /// not TOML (`--set training.critic_heads=per-agent`).
    pub fn parse_assignment(text: &str) -> Result<Override, String> {
        let (key, value) = text
            .split_once('=')
            .ok_or_else(|| format!("'{text}' is not KEY=VALUE"))?;
        let key = key.trim();
        let value = value.trim();
        let parsed = format!("v = {value}")
            .parse::<toml::Table>()
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(value.to_string()));
        Ok(Override::new(key, parsed).from(format!("--set {key}={value}")))
    }

    /// The first part of the dotted key (the table or top-level key it sets).
    pub fn head(&self) -> &str {
        self.key.split('.').next().unwrap_or("")
    }
}

/// A scenario or experiment file's contents: as written, or as overridden.
pub(crate) enum Source<'a> {
    Text(&'a str),
    /// The overridden table and the keys overridden (for errors).
    Table(&'a toml::Table, String),
}

impl Source<'_> {
    pub(crate) fn parse<T: serde::de::DeserializeOwned>(
        &self,
        path: &Path,
    ) -> Result<T, ScenarioError> {
        match self {
            Source::Text(text) => parse_toml(text, path),
            Source::Table(table, keys) => {
                toml::Value::Table((*table).clone())
                    .try_into()
                    .map_err(|e: toml::de::Error| ScenarioError::Invalid {
                        path: path.to_path_buf(),
                        field: keys.clone(),
                        message: format!("(as overridden): {}", e.message()),
                    })
            }
        }
    }
}

/// Sets `o.key` in `table`, creating the tables on its path that are missing.
pub(crate) fn apply_override(table: &mut toml::Table, o: &Override) -> Result<(), String> {
    let parts: Vec<&str> = o.key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err("an override's key is a dotted path of names, such as orders.pick_s".into());
    }
    let (last, tables) = parts.split_last().expect("split yields one part at least");
    let mut here = table;
    for (depth, part) in tables.iter().enumerate() {
        let entry = here
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        here = match entry {
            toml::Value::Table(t) => t,
            _ => {
                return Err(format!(
                    "{} is a value, not a table",
                    parts[..=depth].join(".")
                ));
            }
        };
    }
    if matches!(here.get(*last), Some(toml::Value::Table(_))) {
        return Err(format!(
            "{} is a table; override its keys one by one",
            o.key
        ));
    }
    here.insert(last.to_string(), o.value.clone());
    Ok(())
}

impl Scenario {
    /// Loads the warehouse world `name_or_path` (a path, or a name looked up as
    /// `scenarios/NAME.toml` in the working directory and then in this crate's folder); a
    /// scenario of another kind is an error.
    pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
        let (path, text) = find(name_or_path)?;
        Self::from_toml(&text, &path)
    }

    /// Parses and checks scenario text; `path` locates the layout and names the file in errors.
    pub fn from_toml(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        let table: toml::Table = parse_toml(text, path)?;
        if let Some(kind) = table
            .get("kind")
            .filter(|k| k.as_str() != Some("warehouse"))
        {
            return Err(ScenarioError::Invalid {
                path: path.to_path_buf(),
                field: "kind".into(),
                message: format!("is {kind}: an effort game, not a warehouse"),
            });
        }
        Self::from_config(parse_toml(text, path)?, path)
    }

    /// Checks a configuration and loads its layout (relative to `path`'s folder).
    pub fn from_config(config: ScenarioConfig, path: &Path) -> Result<Scenario, ScenarioError> {
        // The values are checked before the layout is even read.
        config.validate().map_err(|v| v.in_file(path))?;
        let layout_text = read(&layout_path(path, &config))?;
        Self::checked_with_layout(config, &layout_text, path)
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
        Self::checked_with_layout(config, layout_text, path)
    }

    /// [`Self::from_config_and_layout`] for a configuration already checked.
    fn checked_with_layout(
        config: ScenarioConfig,
        layout_text: &str,
        path: &Path,
    ) -> Result<Scenario, ScenarioError> {
        let invalid = |v: RangeViolation| v.in_file(path);
        let layout_path = layout_path(path, &config);
        let located = |p: LayoutProblem| ScenarioError::Layout {
            path: layout_path.clone(),
            line: p.line,
            column: p.column,
            message: p.message,
        };
        let layout = Layout::parse(layout_text).map_err(located)?;
        layout
            .check_usable(config.robots.count, &config.zones)
            .map_err(located)?;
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

/// Reads a scenario, experiment or layout file (at most [`limits::MAX_TEXT_FILE_BYTES`], a
/// regular file), or the bundled copy a [`bundled`] path names.
pub(crate) fn read(path: &Path) -> Result<String, ScenarioError> {
    if let Some(text) = bundled::text(path) {
        return Ok(text.to_string());
    }
    crate::files::read_bounded(path, limits::MAX_TEXT_FILE_BYTES).map_err(|source| {
        ScenarioError::Io {
            path: path.to_path_buf(),
            source,
        }
    })
}

pub(crate) fn resolve(name_or_path: &str) -> Result<PathBuf, ScenarioError> {
    let direct = PathBuf::from(name_or_path);
    // A path that exists is the scenario, or the reason it cannot be read (a folder, a FIFO).
    if direct.exists() || bundled::text(&direct).is_some() {
        return Ok(direct);
    }
    let file = format!("{name_or_path}.toml");
    first_file(
        "scenario",
        name_or_path,
        direct,
        [
            PathBuf::from("scenarios").join(&file),
            bundled::path(&format!("scenarios/{file}")),
        ],
    )
}

/// The first of `candidates` that is a file, on disk or bundled, where `direct` (the name as
/// given) was none; else [`ScenarioError::NotFound`] listing every place tried, once each.
pub(crate) fn first_file(
    what: &'static str,
    name: &str,
    direct: PathBuf,
    candidates: impl IntoIterator<Item = PathBuf>,
) -> Result<PathBuf, ScenarioError> {
    let mut searched = vec![direct];
    for candidate in candidates {
        if !searched.contains(&candidate) {
            searched.push(candidate);
        }
    }
    searched[1..]
        .iter()
        .find(|p| bundled::is_file(p))
        .cloned()
        .ok_or_else(|| ScenarioError::NotFound {
            what,
            name: name.to_string(),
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
