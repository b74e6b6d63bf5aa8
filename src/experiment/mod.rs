//! Experiments: a world (a checked [`Scenario`]) and everything done in it: the credit
//! modules, the learner's settings, the detector, the heuristic reference, the training
//! seeds, the evaluation seed and episodes, the training budgets.
//!
//! An experiment is read from an experiment file (`experiments/NAME.toml`, which may
//! `extends` another, whose tables it then changes key by key), with overrides applied on
//! top: the command line's flags, `--set KEY=VALUE`, Python keyword arguments. Everything goes
//! through [`load`], which checks it once; a value of [`Experiment`] is valid.
//!
//! An override's key names a scenario key (`orders.arrival_rate_per_s`: the world changes)
//! or an experiment key (`training.lr_actor`, `eval_seed`); the first part of the dotted
//! key tells which.

mod config;
mod seeds;

pub use config::{
    DetectorConfig, DetectorRule, HeuristicConfig, Knockouts, ModuleSettings, Reference,
    TrainingConfig,
};
pub use seeds::Seeds;

use crate::error::ScenarioError;
use crate::scenario::bundled;
use crate::scenario::limits::{self, MAX_TRAINING_EPISODES};
use crate::scenario::{
    CreditKind, EffortConfig, Override, RangeViolation, ScalingConfig, Scenario, ScenarioConfig,
    Source, apply_override, find, parse_toml, read,
};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What to load: a scenario, the experiment file to run in it, and overrides.
#[derive(Debug, Clone, Default)]
pub struct Request<'a> {
    /// A scenario NAME (`scenarios/NAME.toml`) or a path to a scenario file.
    pub scenario: &'a str,
    /// An experiment NAME (`experiments/NAME.toml`) or a path; `None` for the scenario's
    /// default: `experiments/STEM.toml` for a scenario file `STEM.toml` if there is one,
    /// else the default of its kind (`warehouse`, `effort4`, `effort-scaling`).
    pub experiment: Option<&'a str>,
    /// Applied in order, after the files.
    pub overrides: &'a [Override],
}

/// A loaded experiment, by the kind of its scenario.
#[derive(Debug, Clone)]
pub enum Loaded {
    /// The robot fleet.
    Warehouse(Box<Experiment>),
    /// `kind = "effort"`: the source chapter's effort game, with its learners.
    Effort(EffortConfig),
    /// `kind = "effort-scaling"`: the chapter's team-size study.
    EffortScaling(ScalingConfig),
}

/// A checked warehouse experiment.
#[derive(Debug, Clone)]
pub struct Experiment {
    /// The world.
    pub scenario: Scenario,
    /// The experiment files read: the one named, then those it extends.
    pub files: Vec<PathBuf>,
    /// The learner's settings; `credit` lists the modules trained.
    pub training: TrainingConfig,
    /// The freeloader detector's rule.
    pub detector: DetectorConfig,
    /// The scripted reference.
    pub heuristic: HeuristicConfig,
    /// Reference fleets the main job evaluates after the heuristic.
    pub references: Vec<Reference>,
    /// Evaluation episode k uses seed `eval_seed + k`.
    pub eval_seed: u64,
    /// Training seeds (by default the evaluation seed alone).
    pub seeds: Seeds,
    /// Training budgets in episodes (by default `training.episodes` alone).
    pub budgets: Vec<usize>,
    /// The overrides applied, in order (reports list them).
    pub overrides: Vec<Override>,
}

impl Experiment {
    /// The one budget of a job that trains once per module: `budgets` must hold one, which
    /// `training.episodes` then is. `job` names the job in the error.
    pub fn single_budget(&mut self, job: &str) -> Result<(), ScenarioError> {
        match self.budgets[..] {
            [one] => {
                self.training.episodes = one;
                Ok(())
            }
            _ => Err(self.error(
                "budgets",
                format!(
                    "{job} trains each module once: it takes one budget, not {} (a sweep takes several)",
                    self.budgets.len()
                ),
            )),
        }
    }

    /// The one training seed of a job that trains once per module.
    pub fn single_seed(&self, job: &str) -> Result<u64, ScenarioError> {
        match self.seeds.len() {
            1 => Ok(self.seeds.first()),
            n => Err(self.error(
                "seeds",
                format!(
                    "{job} trains each module once: it takes one training seed, not {n} (a sweep takes several)"
                ),
            )),
        }
    }

    /// A zone critic (COMA's with `critic_heads = "zones"` or `"zones-local"`, `shared`'s and
    /// `shared-td`'s with `"zones-local"`) reads one zone's state, so every zone must hold as
    /// many robots and charging pads: refused at load, before any training, where a module
    /// trains with one on a floor whose zones differ.
    fn check_zone_critic(&self) -> Result<(), ScenarioError> {
        let t = &self.training;
        let Some(&kind) = (t.credit.iter()).find(|&&k| t.for_module(k).critic_heads.reads_zone(k))
        else {
            return Ok(());
        };
        let zones = crate::sim::Zones::new(&self.scenario);
        match zones.unlike_first() {
            None => Ok(()),
            Some(z) => {
                let (r0, p0) = zones.shape(crate::sim::ZoneId::new(0));
                let (r, p) = zones.shape(z);
                // The key that asked for the zone critic: the module's own table's, else the
                // one every module reads.
                let own = t.modules.get(&kind).and_then(|m| m.critic_heads);
                let field = match own {
                    Some(_) => format!("training.modules.{kind}.critic_heads"),
                    None => "training.critic_heads".to_string(),
                };
                let who = match kind {
                    CreditKind::Coma => "COMA's zone critic".to_string(),
                    _ => format!("{kind}'s zone critic"),
                };
                Err(self.error(
                    &field,
                    format!(
                        "{who} needs zones of one shape, but in {} zone 0 holds {r0} robots and {p0} charging pads and zone {z} holds {r} robots and {p} pads",
                        self.scenario.config.name
                    ),
                ))
            }
        }
    }

    /// Evaluation seeds `eval_seed, eval_seed + 1, ...`, `training.eval_episodes` of them.
    pub fn eval_seeds(&self) -> Vec<u64> {
        evaluation_seeds(self.eval_seed, self.training.eval_episodes)
    }

    /// The scenario's name and version, as reports print it: `warehouse8 v2`.
    pub fn world_name(&self) -> String {
        format!(
            "{} v{}",
            self.scenario.config.name, self.scenario.config.version
        )
    }

    /// An error about experiment key `field`, attributed to the override that set it (by its
    /// origin) or else to the experiment file.
    fn error(&self, field: &str, message: String) -> ScenarioError {
        attribute(
            field,
            message,
            &self.overrides,
            self.files.first().map_or(&self.scenario.path, |p| p),
        )
    }
}

/// Evaluation episode k uses seed `seed + k`: the seeds of `episodes` episodes.
pub fn evaluation_seeds(seed: u64, episodes: usize) -> Vec<u64> {
    (0..episodes as u64).map(|k| seed + k).collect()
}

/// An experiment file of a warehouse, as written.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ExperimentConfig {
    /// Another experiment file this one starts from (a name in the same folder, or a path
    /// relative to it); this file's keys replace its keys.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub extends: Option<String>,
    /// Evaluation episode k uses seed `eval_seed + k`.
    pub eval_seed: u64,
    /// Training seeds (`N`, `A..B`, `A..=B`); by default the evaluation seed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seeds: Option<Seeds>,
    /// Training budgets, episodes; by default `training.episodes`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub budgets: Option<Vec<usize>>,
    /// The `[training]` table: how every module learns.
    pub training: TrainingConfig,
    /// The `[detector]` table: the freeloader rule.
    pub detector: DetectorConfig,
    /// The `[heuristic]` table: the scripted fleet's settings.
    pub heuristic: HeuristicConfig,
    /// Reference fleets the main job evaluates beside the heuristic (always listed first)
    /// and the trained fleets.
    pub references: Vec<Reference>,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        Self {
            extends: None,
            eval_seed: 1,
            seeds: None,
            budgets: None,
            training: TrainingConfig::default(),
            detector: DetectorConfig::default(),
            heuristic: HeuristicConfig::default(),
            references: Vec::new(),
        }
    }
}

/// The top-level keys of a warehouse experiment file: an override whose key starts with one
/// of them changes the experiment; any other changes the world.
pub const EXPERIMENT_KEYS: [&str; 8] = [
    "extends",
    "eval_seed",
    "seeds",
    "budgets",
    "training",
    "detector",
    "heuristic",
    "references",
];

impl ExperimentConfig {
    /// Checks every value against its bound.
    pub fn validate(&self) -> Result<(), RangeViolation> {
        limits::count("eval_seed", self.eval_seed, 0, u32::MAX as u64)?;
        if let Some(budgets) = &self.budgets {
            limits::count("budgets", budgets.len(), 1, usize::MAX)?;
            for &b in budgets {
                limits::count("budgets", b, 1, MAX_TRAINING_EPISODES)?;
            }
            limits::distinct("budgets", budgets)?;
        }
        self.training.validate()?;
        limits::distinct("references", &self.references)?;
        if self.references.contains(&Reference::Heuristic) {
            return Err(RangeViolation {
                field: "references",
                message: "names heuristic, which every comparison lists first anyway".into(),
            });
        }
        limits::real(
            "heuristic.charge_below",
            self.heuristic.charge_below,
            0.0,
            1.0,
            false,
        )?;
        limits::real(
            "detector.idle_threshold",
            self.detector.idle_threshold,
            0.0,
            1.0,
            false,
        )?;
        match self.detector.contribution_threshold {
            Some(c) => limits::real(
                "detector.contribution_threshold",
                c,
                -limits::MAX_CONTRIBUTION_THRESHOLD,
                limits::MAX_CONTRIBUTION_THRESHOLD,
                false,
            ),
            None => Ok(()),
        }
    }
}

/// The scenario kinds, by a scenario file's `kind` key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Warehouse,
    Effort,
    EffortScaling,
}

impl Kind {
    const NAMES: &str = "warehouse, effort, effort-scaling";

    fn of(world: &toml::Table, path: &Path) -> Result<Kind, ScenarioError> {
        match world.get("kind") {
            None => Ok(Kind::Warehouse),
            Some(toml::Value::String(k)) if k == "warehouse" => Ok(Kind::Warehouse),
            Some(toml::Value::String(k)) if k == "effort" => Ok(Kind::Effort),
            Some(toml::Value::String(k)) if k == "effort-scaling" => Ok(Kind::EffortScaling),
            Some(other) => Err(ScenarioError::Invalid {
                path: path.to_path_buf(),
                field: "kind".into(),
                message: format!("must be one of {} (got {other})", Self::NAMES),
            }),
        }
    }

    /// The experiment a scenario of this kind runs when none is named.
    fn default_experiment(self) -> &'static str {
        match self {
            Kind::Warehouse => "warehouse",
            Kind::Effort => "effort4",
            Kind::EffortScaling => "effort-scaling",
        }
    }
}

/// The longest chain of `extends`.
const MAX_EXTENDS: usize = 8;

/// Loads a scenario and an experiment, applies the overrides and checks the result.
pub fn load(request: &Request) -> Result<Loaded, ScenarioError> {
    let (world_path, world_text) = find(request.scenario)?;
    let mut world: toml::Table = parse_toml(&world_text, &world_path)?;
    let kind = Kind::of(&world, &world_path)?;
    let (files, mut experiment) = experiment_table(request.experiment, &world_path, kind)?;
    let experiment_path = files[0].clone();
    let (mut world_keys, mut experiment_keys) = (Vec::new(), Vec::new());
    for o in request.overrides {
        let to_experiment = match kind {
            Kind::Warehouse => EXPERIMENT_KEYS.contains(&o.head()),
            _ => experiment.contains_key(o.head()) || !world.contains_key(o.head()),
        };
        let (table, path, keys) = if to_experiment {
            (&mut experiment, &experiment_path, &mut experiment_keys)
        } else {
            (&mut world, &world_path, &mut world_keys)
        };
        apply_override(table, o)
            .map_err(|message| attribute(&o.key, message, std::slice::from_ref(o), path))?;
        keys.push(o.key.clone());
    }
    match kind {
        Kind::Warehouse => {
            if let Some(key) = EXPERIMENT_KEYS.iter().find(|k| world.contains_key(**k)) {
                return Err(ScenarioError::Invalid {
                    path: world_path,
                    field: key.to_string(),
                    message: format!(
                        "belongs in an experiment file (experiments/*.toml), not in the scenario: a scenario describes the world only (this run's experiment is {})",
                        experiment_path.display()
                    ),
                });
            }
            let world_source = if world_keys.is_empty() {
                Source::Text(&world_text)
            } else {
                Source::Table(&world, world_keys.join(", "))
            };
            let config: ScenarioConfig = world_source
                .parse(&world_path)
                .map_err(|e| reattribute(e, request.overrides))?;
            let scenario = Scenario::from_config(config, &world_path)
                .map_err(|e| reattribute(e, request.overrides))?;
            let parsed: ExperimentConfig = Source::Table(&experiment, experiment_keys.join(", "))
                .parse(&experiment_path)
                .map_err(|e| reattribute(e, request.overrides))?;
            parsed
                .validate()
                .map_err(|v| attribute(v.field, v.message, request.overrides, &experiment_path))?;
            let budgets = parsed
                .budgets
                .clone()
                .unwrap_or_else(|| vec![parsed.training.episodes]);
            let seeds = match parsed.seeds {
                Some(s) => s,
                None => Seeds::one(parsed.eval_seed).expect("eval_seed is checked"),
            };
            let experiment = Experiment {
                scenario,
                files,
                training: parsed.training,
                detector: parsed.detector,
                heuristic: parsed.heuristic,
                references: parsed.references,
                eval_seed: parsed.eval_seed,
                seeds,
                budgets,
                overrides: request.overrides.to_vec(),
            };
            experiment.check_zone_critic()?;
            Ok(Loaded::Warehouse(Box::new(experiment)))
        }
        Kind::Effort | Kind::EffortScaling => {
            // Keys of a warehouse experiment an effort game has no use for, set by a flag.
            let mut warehouse_only = vec![
                "training.credit",
                "training.eval_episodes",
                "seeds",
                "budgets",
            ];
            if kind == Kind::EffortScaling {
                warehouse_only.push("eval_seed");
            }
            if let Some(o) = request
                .overrides
                .iter()
                .find(|o| o.origin.is_some() && warehouse_only.contains(&o.key.as_str()))
            {
                return Err(ScenarioError::Override {
                    origin: o.origin.clone().unwrap_or_default(),
                    field: o.key.clone(),
                    message: format!(
                        "does not apply to {}, an effort game: its settings are in {} (change them with --set)",
                        world_path.display(),
                        experiment_path.display()
                    ),
                });
            }
            // The game's world and its learners are read as one table.
            for (key, value) in experiment {
                if key == "extends" {
                    continue;
                }
                if world.contains_key(&key) {
                    return Err(ScenarioError::Invalid {
                        path: experiment_path,
                        field: key,
                        message: format!(
                            "is also set by the scenario {}: a key belongs to the world or to the experiment, not both",
                            world_path.display()
                        ),
                    });
                }
                world.insert(key, value);
            }
            let mut keys = world_keys;
            keys.extend(experiment_keys);
            let merged = Source::Table(&world, keys.join(", "));
            let fail = |e| reattribute(e, request.overrides);
            if kind == Kind::Effort {
                let c: EffortConfig = merged.parse(&world_path).map_err(fail)?;
                Ok(Loaded::Effort(
                    EffortConfig::from_config(c, &world_path).map_err(fail)?,
                ))
            } else {
                let c: ScalingConfig = merged.parse(&world_path).map_err(fail)?;
                Ok(Loaded::EffortScaling(
                    ScalingConfig::from_config(c, &world_path).map_err(fail)?,
                ))
            }
        }
    }
}

/// Loads a warehouse experiment; a scenario of another kind is an error.
pub fn load_warehouse(request: &Request) -> Result<Experiment, ScenarioError> {
    match load(request)? {
        Loaded::Warehouse(e) => Ok(*e),
        Loaded::Effort(EffortConfig { name, path, .. })
        | Loaded::EffortScaling(ScalingConfig { name, path, .. }) => Err(ScenarioError::Invalid {
            path,
            field: "kind".into(),
            message: format!("'{name}' is an effort game, not a warehouse"),
        }),
    }
}

/// The experiment's table: its file merged over those it extends. Each warehouse experiment
/// file is first parsed on its own, so its typos and wrong types are reported with their
/// line and column.
fn experiment_table(
    named: Option<&str>,
    world_path: &Path,
    kind: Kind,
) -> Result<(Vec<PathBuf>, toml::Table), ScenarioError> {
    let first = match named {
        Some(name) => resolve_experiment(name, None)?,
        None => {
            let stem = world_path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            resolve_experiment(&stem, None)
                .or_else(|_| resolve_experiment(kind.default_experiment(), None))?
        }
    };
    let mut files = vec![first];
    let mut tables = Vec::new();
    loop {
        let path = files.last().expect("one file at least").clone();
        let text = read(&path)?;
        let table: toml::Table = parse_toml(&text, &path)?;
        if kind == Kind::Warehouse {
            parse_toml::<ExperimentConfig>(&text, &path)?;
        }
        let parent = match table.get("extends") {
            None => None,
            Some(toml::Value::String(name)) => Some(name.clone()),
            Some(other) => {
                return Err(ScenarioError::Invalid {
                    path,
                    field: "extends".into(),
                    message: format!("must name an experiment file (got {other})"),
                });
            }
        };
        tables.push(table);
        let Some(parent) = parent else { break };
        let next = resolve_experiment(&parent, path.parent())?;
        let invalid = |message: String| ScenarioError::Invalid {
            path: path.clone(),
            field: "extends".into(),
            message,
        };
        if files
            .iter()
            .any(|f| crate::files::resolved(f) == crate::files::resolved(&next))
        {
            return Err(invalid(format!(
                "{} is already in the chain of extends (a cycle)",
                next.display()
            )));
        }
        if files.len() == MAX_EXTENDS {
            return Err(invalid(format!(
                "a chain of extends is at most {MAX_EXTENDS} files long"
            )));
        }
        files.push(next);
    }
    let mut merged = toml::Table::new();
    for table in tables.into_iter().rev() {
        merge(&mut merged, table);
    }
    merged.remove("extends");
    Ok((files, merged))
}

/// `over`'s keys replace `base`'s; tables are merged key by key.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

/// An experiment file by path (for an `extends`, relative to the extending file's `folder`),
/// else `NAME.toml` in that folder, then `experiments/NAME.toml` in the working directory and
/// then among the bundled files: a file of the user's own, anywhere, may extend `warehouse`.
fn resolve_experiment(name: &str, folder: Option<&Path>) -> Result<PathBuf, ScenarioError> {
    let direct = match folder {
        Some(dir) => dir.join(name),
        None => PathBuf::from(name),
    };
    if bundled::is_file(&direct) {
        return Ok(direct);
    }
    let file = format!("{name}.toml");
    let beside = folder.map(|dir| dir.join(&file));
    crate::scenario::first_file(
        "experiment",
        name,
        direct,
        beside.into_iter().chain([
            PathBuf::from("experiments").join(&file),
            bundled::path(&format!("experiments/{file}")),
        ]),
    )
}

/// An error about `field`: the override that set it (the last one whose key is `field` or a
/// table holding it) if it has an origin, else the file at `path`.
fn attribute(field: &str, message: String, overrides: &[Override], path: &Path) -> ScenarioError {
    let by = overrides
        .iter()
        .rev()
        .find(|o| o.key == field || field.starts_with(&format!("{}.", o.key)));
    match by.and_then(|o| o.origin.clone()) {
        Some(origin) => ScenarioError::Override {
            origin,
            field: field.to_string(),
            message,
        },
        None => ScenarioError::Invalid {
            path: path.to_path_buf(),
            field: field.to_string(),
            message,
        },
    }
}

/// An error of the files, attributed to an override where it names one's key.
fn reattribute(e: ScenarioError, overrides: &[Override]) -> ScenarioError {
    match e {
        ScenarioError::Invalid {
            path,
            field,
            message,
        } => attribute(&field, message, overrides, &path),
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::CreditKind;

    fn warehouse8(overrides: &[(&str, toml::Value)]) -> Result<Experiment, ScenarioError> {
        let o: Vec<Override> = overrides
            .iter()
            .map(|(k, v)| Override::new(*k, v.clone()))
            .collect();
        load_warehouse(&Request {
            scenario: "warehouse8",
            experiment: None,
            overrides: &o,
        })
    }

    #[test]
    fn overrides_replace_values_and_are_checked_like_the_file() {
        let e = warehouse8(&[
            ("episode_s", toml::Value::Float(60.0)),
            ("orders.arrival_rate_per_s", toml::Value::Float(0.3)),
            ("robots.count", toml::Value::Integer(4)),
            ("training.lr_actor", toml::Value::Float(0.5)),
            ("seeds", toml::Value::String("3..=5".into())),
        ])
        .unwrap();
        assert_eq!(e.scenario.config.episode_s, 60.0);
        assert_eq!(e.scenario.config.orders.arrival_rate_per_s, 0.3);
        assert_eq!(e.scenario.config.robots.count, 4);
        assert_eq!(e.training.lr_actor, 0.5);
        assert_eq!(e.seeds.to_vec(), vec![3, 4, 5]);
        let err = |o: &[(&str, toml::Value)]| warehouse8(o).unwrap_err().to_string();
        assert!(err(&[("episode_s", toml::Value::Float(-1.0))]).contains("`episode_s` must be"));
        let unknown = err(&[("orders.speed", toml::Value::Float(1.0))]);
        assert!(unknown.contains("`orders.speed`") && unknown.contains("unknown field `speed`"));
        assert!(
            err(&[("episode_s.x", toml::Value::Float(1.0))]).contains("is a value, not a table")
        );
        assert!(err(&[("orders", toml::Value::Float(1.0))]).contains("is a table"));
        assert!(err(&[("", toml::Value::Float(1.0))]).contains("dotted path"));
        let lr = err(&[("training.lr_actor", toml::Value::Float(2.0))]);
        assert!(
            lr.contains("experiments/warehouse.toml") && lr.contains("`training.lr_actor`"),
            "{lr}"
        );
        // No overrides: the files as they are.
        let plain = warehouse8(&[]).unwrap();
        assert_eq!((plain.eval_seed, plain.seeds.to_vec()), (1, vec![1]));
        assert_eq!(plain.budgets, vec![40]);
        assert_eq!(plain.scenario.config.version, 2);
    }

    #[test]
    fn a_modules_own_settings_apply_to_it_alone_and_are_checked() {
        let e = warehouse8(&[
            ("training.modules.mappo.ppo_epochs", toml::Value::Integer(8)),
            ("training.modules.mappo.lr_actor", toml::Value::Float(0.001)),
        ])
        .unwrap();
        let mappo = e.training.for_module(CreditKind::Mappo);
        assert_eq!((mappo.ppo_epochs, mappo.lr_actor), (8, 0.001));
        let coma = e.training.for_module(CreditKind::Coma);
        assert_eq!((coma.ppo_epochs, coma.lr_actor), (4, e.training.lr_actor));
        let err = |o: &[(&str, toml::Value)]| warehouse8(o).unwrap_err().to_string();
        let bad = err(&[("training.modules.qmix.lr_critic", toml::Value::Float(2.0))]);
        assert!(bad.contains("training.modules.qmix"), "{bad}");
        // The budget and the return are every module's: a module's table cannot change them.
        let budget = err(&[("training.modules.coma.episodes", toml::Value::Integer(9))]);
        assert!(budget.contains("unknown field `episodes`"), "{budget}");
        let unknown = err(&[("training.modules.nobody.lr_actor", toml::Value::Float(0.1))]);
        assert!(unknown.contains("nobody"), "{unknown}");
    }

    #[test]
    fn an_override_from_a_flag_is_named_by_the_flag() {
        let o = [Override::new("eval_seed", toml::Value::Integer(-1)).from("--eval-seed")];
        let err = load_warehouse(&Request {
            scenario: "warehouse8",
            experiment: None,
            overrides: &o,
        })
        .unwrap_err()
        .to_string();
        assert!(err.starts_with("--eval-seed: `eval_seed`"), "{err}");
    }

    #[test]
    fn warehouse32_extends_the_warehouse_experiment() {
        let e = load_warehouse(&Request {
            scenario: "warehouse32",
            ..Request::default()
        })
        .unwrap();
        assert_eq!(e.heuristic.charge_below, 0.5);
        assert_eq!(
            e.training.lr_actor, 0.02,
            "the rest comes from warehouse.toml"
        );
        assert!(e.files[0].ends_with("experiments/warehouse32.toml"));
        assert!(e.files[1].ends_with("experiments/warehouse.toml"));
        let w8 = load_warehouse(&Request {
            scenario: "warehouse8",
            ..Request::default()
        })
        .unwrap();
        assert_eq!(w8.heuristic.charge_below, 0.4);
    }

    #[test]
    fn set_assignments_read_toml_or_else_a_string() {
        let o = Override::parse_assignment("training.lr_actor=0.01").unwrap();
        assert_eq!(
            (o.key.as_str(), o.value.clone()),
            ("training.lr_actor", toml::Value::Float(0.01))
        );
        let o = Override::parse_assignment("training.critic_heads=per-agent").unwrap();
        assert_eq!(o.value, toml::Value::String("per-agent".into()));
        let o = Override::parse_assignment("training.credit=[\"coma\"]").unwrap();
        assert!(matches!(o.value, toml::Value::Array(_)));
        assert!(Override::parse_assignment("no-equals").is_err());
    }
}
