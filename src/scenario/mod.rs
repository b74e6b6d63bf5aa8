//! Scenarios: a TOML file read once into one of the scenario kinds ([`ScenarioKind`]): a
//! warehouse (parameters plus an ASCII layout, loaded and checked together) or one of the
//! effort game's kinds.

mod config;
mod effort;
mod layout;
pub mod limits;

pub use config::{
    BatteryConfig, CreditKind, CriticHeads, DetectorConfig, HeuristicConfig, OrderConfig,
    RangeViolation, RewardConfig, RobotConfig, ScenarioConfig, TrainingConfig, UnknownCreditKind,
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
    load_with(name_or_path, &[])
}

/// One value of a scenario file replaced (or added) before the file is checked: `key` is a
/// dotted path such as `episode_s` or `orders.arrival_rate_per_s`.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    pub key: String,
    pub value: toml::Value,
}

/// Like [`load`], with `overrides` applied to the file's tables first; the result is checked
/// as the file itself would be, and an error names the override it comes from where it can.
pub fn load_with(
    name_or_path: &str,
    overrides: &[Override],
) -> Result<ScenarioKind, ScenarioError> {
    let (path, text) = find(name_or_path)?;
    let mut table: toml::Table = parse_toml(&text, &path)?;
    for o in overrides {
        apply_override(&mut table, o).map_err(|message| ScenarioError::Invalid {
            path: path.clone(),
            field: if o.key.is_empty() {
                "(override)".into()
            } else {
                o.key.clone()
            },
            message,
        })?;
    }
    // Without overrides the text is parsed again, so errors keep their line and column.
    let keys: Vec<&str> = overrides.iter().map(|o| o.key.as_str()).collect();
    let source = if overrides.is_empty() {
        Source::Text(&text)
    } else {
        Source::Table(&table, keys.join(", "))
    };
    match table.get("kind") {
        None => Ok(ScenarioKind::Warehouse(Box::new(Scenario::from_config(
            source.parse(&path)?,
            &path,
        )?))),
        Some(toml::Value::String(k)) if k == "warehouse" => Ok(ScenarioKind::Warehouse(Box::new(
            Scenario::from_config(source.parse(&path)?, &path)?,
        ))),
        Some(toml::Value::String(k)) if k == "effort" => Ok(ScenarioKind::Effort(
            EffortConfig::from_config(source.parse(&path)?, &path)?,
        )),
        Some(toml::Value::String(k)) if k == "effort-scaling" => Ok(ScenarioKind::EffortScaling(
            ScalingConfig::from_config(source.parse(&path)?, &path)?,
        )),
        Some(other) => Err(ScenarioError::Invalid {
            path,
            field: "kind".into(),
            message: format!("must be one of {KINDS} (got {other})"),
        }),
    }
}

/// A scenario file's contents: as written, or as overridden.
enum Source<'a> {
    Text(&'a str),
    /// The overridden table and the keys overridden (for errors).
    Table(&'a toml::Table, String),
}

impl Source<'_> {
    fn parse<T: serde::de::DeserializeOwned>(&self, path: &Path) -> Result<T, ScenarioError> {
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
fn apply_override(table: &mut toml::Table, o: &Override) -> Result<(), String> {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn warehouse8(overrides: &[(&str, toml::Value)]) -> Result<ScenarioKind, ScenarioError> {
        let o: Vec<Override> = overrides
            .iter()
            .map(|(k, v)| Override {
                key: k.to_string(),
                value: v.clone(),
            })
            .collect();
        load_with("warehouse8", &o)
    }

    #[test]
    fn overrides_replace_values_and_are_checked_like_the_file() {
        let Ok(ScenarioKind::Warehouse(s)) = warehouse8(&[
            ("episode_s", toml::Value::Float(60.0)),
            ("orders.arrival_rate_per_s", toml::Value::Float(0.3)),
            ("robots.count", toml::Value::Integer(4)),
        ]) else {
            panic!("a warehouse");
        };
        assert_eq!(s.config.episode_s, 60.0);
        assert_eq!(s.config.orders.arrival_rate_per_s, 0.3);
        assert_eq!(s.config.robots.count, 4);
        let err = |o: &[(&str, toml::Value)]| warehouse8(o).unwrap_err().to_string();
        assert!(err(&[("episode_s", toml::Value::Float(-1.0))]).contains("`episode_s` must be"));
        let unknown = err(&[("orders.speed", toml::Value::Float(1.0))]);
        assert!(unknown.contains("`orders.speed`") && unknown.contains("unknown field `speed`"));
        assert!(
            err(&[("episode_s.x", toml::Value::Float(1.0))]).contains("is a value, not a table")
        );
        assert!(err(&[("orders", toml::Value::Float(1.0))]).contains("is a table"));
        assert!(err(&[("", toml::Value::Float(1.0))]).contains("dotted path"));
        // No overrides: the file as it is, errors with their line and column.
        assert!(warehouse8(&[]).is_ok());
    }
}
