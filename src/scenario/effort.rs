//! The effort game's scenario kinds: `kind = "effort"` (one game, every method) and
//! `kind = "effort-scaling"` (the team-size study). Parsed and checked like the warehouse's.

use super::limits::{
    MAX_AGENTS, MAX_HIDDEN, MAX_LEARNING_RATE, MAX_MAGNITUDE, MAX_PLAYS, MAX_SEEDS, count,
    distinct, file_name, real,
};
use super::{CreditKind, CriticHeads, RangeViolation, parse_toml};
use crate::error::ScenarioError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// `scenarios/effort4.toml` and friends: `kind = "effort"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EffortConfig {
    /// The file it was loaded from (not a key).
    #[serde(skip)]
    pub path: std::path::PathBuf,
    /// Always `"effort"`.
    pub kind: String,
    /// The game's name, as reports print it.
    pub name: String,
    /// The game's version (see [`super::ScenarioConfig::version`]).
    pub version: u32,
    /// Default seed (the experiment's `eval_seed`; overridden by `--eval-seed`).
    #[serde(default, rename = "eval_seed")]
    pub seed: u64,
    /// The `[game]` table: the game itself.
    pub game: GameConfig,
    /// The `[training]` table: how its learners train.
    pub training: EffortTraining,
}

/// The effort game's `[game]` table: each agent's value of effort, its cost and the reward noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GameConfig {
    /// Gross value of each agent's effort (one entry per agent).
    pub values: Vec<f64>,
    /// Cost of one agent's effort, charged into the team reward.
    pub cost: f64,
    /// Standard deviation of the Gaussian noise added to the team reward.
    pub noise_sd: f64,
}

/// The effort game's `[training]` table: budget and step sizes of its learners.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EffortTraining {
    /// Plays of the game (one decision each).
    pub steps: usize,
    /// Step size of the chapter's learner (plain SGD on one logit per agent), and of the
    /// credit modules' actors when `lr_actor` is left out.
    pub lr: f64,
    /// Adam step size of the credit modules' actors (every module the same), if not `lr`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lr_actor: Option<f64>,
    /// Adam step size of the credit modules' critics.
    pub lr_critic: f64,
    /// Units in each hidden layer of the credit modules' critics.
    pub critic_hidden: usize,
    /// Output heads of COMA's critic (default `shared`).
    #[serde(default)]
    pub critic_heads: CriticHeads,
    /// Per-module step sizes and critic over the ones above (`[training.modules.NAME]`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub modules: BTreeMap<CreditKind, EffortModuleSettings>,
}

/// One credit module's own settings on the effort game; each key present replaces
/// `[training]`'s for that module.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EffortModuleSettings {
    /// Adam step size of the module's actors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lr_actor: Option<f64>,
    /// Adam step size of its critic.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lr_critic: Option<f64>,
    /// Units in each hidden layer of its critic.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub critic_hidden: Option<usize>,
    /// Output heads of its critic (COMA).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub critic_heads: Option<CriticHeads>,
}

impl EffortConfig {
    /// Parses and checks an effort-game scenario.
    pub fn from_toml(text: &str, path: &Path) -> Result<EffortConfig, ScenarioError> {
        Self::from_config(parse_toml(text, path)?, path)
    }

    /// Checks a parsed effort game; `path` names the file in errors.
    pub fn from_config(
        mut config: EffortConfig,
        path: &Path,
    ) -> Result<EffortConfig, ScenarioError> {
        config.validate().map_err(|v| v.in_file(path))?;
        config.path = path.to_path_buf();
        Ok(config)
    }

    /// Checks every value against its bound (see [`super::limits`]).
    pub fn validate(&self) -> Result<(), RangeViolation> {
        count("version", self.version, 1, u32::MAX)?;
        file_name("name", &self.name)?;
        count("game.values", self.game.values.len(), 1, MAX_AGENTS)?;
        for &v in &self.game.values {
            real("game.values", v, -MAX_MAGNITUDE, MAX_MAGNITUDE, false)?;
        }
        real("game.cost", self.game.cost, 0.0, MAX_MAGNITUDE, false)?;
        real(
            "game.noise_sd",
            self.game.noise_sd,
            0.0,
            MAX_MAGNITUDE,
            false,
        )?;
        self.training.validate()
    }
}

impl EffortTraining {
    /// The settings module `kind` trains with: these, with its `[training.modules]` keys in
    /// place of theirs.
    pub fn for_module(&self, kind: CreditKind) -> EffortTraining {
        let mut t = self.clone();
        t.modules.clear();
        if let Some(own) = self.modules.get(&kind) {
            t.lr_actor = own.lr_actor.or(t.lr_actor);
            t.lr_critic = own.lr_critic.unwrap_or(t.lr_critic);
            t.critic_hidden = own.critic_hidden.unwrap_or(t.critic_hidden);
            t.critic_heads = own.critic_heads.unwrap_or(t.critic_heads);
        }
        t
    }

    /// Checks every value against its bound, every module's own settings too.
    pub fn validate(&self) -> Result<(), RangeViolation> {
        self.validate_own()?;
        for &kind in self.modules.keys() {
            self.for_module(kind)
                .validate_own()
                .map_err(|v| RangeViolation {
                    message: format!("{} (in [training.modules.{kind}])", v.message),
                    ..v
                })?;
        }
        Ok(())
    }

    fn validate_own(&self) -> Result<(), RangeViolation> {
        count("training.steps", self.steps, 1, MAX_PLAYS)?;
        real("training.lr", self.lr, 0.0, MAX_LEARNING_RATE, true)?;
        if let Some(lr) = self.lr_actor {
            real("training.lr_actor", lr, 0.0, MAX_LEARNING_RATE, true)?;
        }
        real(
            "training.lr_critic",
            self.lr_critic,
            0.0,
            MAX_LEARNING_RATE,
            true,
        )?;
        count("training.critic_hidden", self.critic_hidden, 1, MAX_HIDDEN)
    }

    /// The credit modules' actor step size: `lr_actor`, or `lr` without it.
    pub fn actor_lr(&self) -> f64 {
        self.lr_actor.unwrap_or(self.lr)
    }
}

/// A method of the team-size study: the chapter's learner with a running-mean baseline, or
/// one of the testbed's credit modules.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum StudyMethod {
    /// The chapter's learner with a running-mean baseline.
    RunningMean,
    /// The testbed's learner with this credit module.
    Module(CreditKind),
}

impl std::fmt::Display for StudyMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(match self {
            StudyMethod::RunningMean => "running-mean",
            StudyMethod::Module(kind) => kind.name(),
        })
    }
}

impl TryFrom<String> for StudyMethod {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        if s == "running-mean" {
            return Ok(StudyMethod::RunningMean);
        }
        s.parse().map(StudyMethod::Module).map_err(|_| {
            let known: Vec<&str> = CreditKind::ALL.iter().map(|k| k.name()).collect();
            format!(
                "unknown method '{s}' (known: running-mean, {})",
                known.join(", ")
            )
        })
    }
}

impl From<StudyMethod> for String {
    fn from(m: StudyMethod) -> String {
        m.to_string()
    }
}

/// `scenarios/effort-scaling.toml`: `kind = "effort-scaling"`, the chapter's team-size study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScalingConfig {
    /// The file it was loaded from (not a key).
    #[serde(skip)]
    pub path: std::path::PathBuf,
    /// Always `"effort-scaling"`.
    pub kind: String,
    /// The study's name, as reports print it.
    pub name: String,
    /// The study's version (see [`super::ScenarioConfig::version`]).
    pub version: u32,
    /// Team sizes; agent 0 is the useful one.
    pub agents: Vec<usize>,
    /// Training budgets (plays).
    pub steps: Vec<usize>,
    /// Seeds per cell.
    pub seeds: u64,
    /// Gross value of agent 0's effort.
    pub useful_value: f64,
    /// Gross value of every other agent's effort.
    pub freeloader_value: f64,
    /// Cost of one agent's effort, charged into the team reward.
    pub cost: f64,
    /// Standard deviation of the Gaussian noise added to the team reward.
    pub noise_sd: f64,
    /// Step size of the chapter's learner, and of the modules' actors without `lr_actor`.
    pub lr: f64,
    /// Adam step size of the credit modules' actors, if not `lr`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lr_actor: Option<f64>,
    /// Adam step size of the credit modules' critics.
    pub lr_critic: f64,
    /// Units in each hidden layer of the credit modules' critics.
    pub critic_hidden: usize,
    /// Output heads of COMA's critic (default `shared`).
    #[serde(default)]
    pub critic_heads: CriticHeads,
    /// The first seed of every cell (default 0): the cells run seeds
    /// `first_seed..first_seed + seeds`.
    #[serde(default)]
    pub first_seed: u64,
    /// Methods: "running-mean" or a credit module's name.
    pub methods: Vec<StudyMethod>,
}

impl ScalingConfig {
    /// Parses and checks a team-size study.
    pub fn from_toml(text: &str, path: &Path) -> Result<ScalingConfig, ScenarioError> {
        Self::from_config(parse_toml(text, path)?, path)
    }

    /// Checks a parsed study; `path` names the file in errors.
    pub fn from_config(mut c: ScalingConfig, path: &Path) -> Result<ScalingConfig, ScenarioError> {
        c.validate().map_err(|v| v.in_file(path))?;
        c.path = path.to_path_buf();
        Ok(c)
    }

    /// Checks every value against its bound (see [`super::limits`]).
    pub fn validate(&self) -> Result<(), RangeViolation> {
        count("version", self.version, 1, u32::MAX)?;
        file_name("name", &self.name)?;
        count("agents", self.agents.len(), 1, usize::MAX)?;
        for &n in &self.agents {
            count("agents", n, 2, MAX_AGENTS)?;
        }
        distinct("agents", &self.agents)?;
        count("steps", self.steps.len(), 1, usize::MAX)?;
        for &n in &self.steps {
            count("steps", n, 1, MAX_PLAYS)?;
        }
        distinct("steps", &self.steps)?;
        count("seeds", self.seeds, 1, MAX_SEEDS)?;
        // Seeds are at most 2^32 - 1 everywhere (a world seed keeps 32 bits of them).
        if self.first_seed.saturating_add(self.seeds) > 1 << 32 {
            return Err(RangeViolation {
                field: "first_seed",
                message: format!(
                    "the last seed, first_seed + seeds - 1, must be at most 2^32 - 1 (got {} + {} - 1)",
                    self.first_seed, self.seeds
                ),
            });
        }
        count("methods", self.methods.len(), 1, usize::MAX)?;
        distinct("methods", &self.methods)?;
        for (field, v) in [
            ("useful_value", self.useful_value),
            ("freeloader_value", self.freeloader_value),
        ] {
            real(field, v, -MAX_MAGNITUDE, MAX_MAGNITUDE, false)?;
        }
        real("cost", self.cost, 0.0, MAX_MAGNITUDE, false)?;
        real("noise_sd", self.noise_sd, 0.0, MAX_MAGNITUDE, false)?;
        real("lr", self.lr, 0.0, MAX_LEARNING_RATE, true)?;
        if let Some(lr) = self.lr_actor {
            real("lr_actor", lr, 0.0, MAX_LEARNING_RATE, true)?;
        }
        real("lr_critic", self.lr_critic, 0.0, MAX_LEARNING_RATE, true)?;
        count("critic_hidden", self.critic_hidden, 1, MAX_HIDDEN)
    }

    /// The effort game of one cell: agent 0 useful, the others freeloaders.
    pub fn cell(&self, n: usize, steps: usize) -> EffortConfig {
        let mut values = vec![self.freeloader_value; n];
        values[0] = self.useful_value;
        EffortConfig {
            path: self.path.clone(),
            kind: "effort".into(),
            name: format!("{}-n{n}", self.name),
            version: self.version,
            seed: 0,
            game: GameConfig {
                values,
                cost: self.cost,
                noise_sd: self.noise_sd,
            },
            training: EffortTraining {
                steps,
                lr: self.lr,
                lr_actor: self.lr_actor,
                lr_critic: self.lr_critic,
                critic_hidden: self.critic_hidden,
                critic_heads: self.critic_heads,
                modules: BTreeMap::new(),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GAME: &str = "kind = \"effort\"\nname = \"t\"\nversion = 1\n[game]\nvalues = [1.0, 0.1]\ncost = 0.25\nnoise_sd = 0.3\n[training]\nsteps = 10\nlr = 0.15\nlr_critic = 0.003\ncritic_hidden = 4\n";

    #[test]
    fn the_actors_take_lr_without_lr_actor_and_lr_actor_with_it() {
        let path = Path::new("t.toml");
        let plain = EffortConfig::from_toml(GAME, path).unwrap();
        assert_eq!(plain.training.actor_lr(), 0.15);
        let text = GAME.replace("lr = 0.15\n", "lr = 0.15\nlr_actor = 0.05\n");
        let with = EffortConfig::from_toml(&text, path).unwrap();
        assert_eq!(with.training.actor_lr(), 0.05);
        assert_eq!(with.training.lr, 0.15, "the chapter's learner keeps lr");
    }

    #[test]
    fn critic_heads_default_to_shared_and_an_unknown_layout_is_named() {
        let path = Path::new("t.toml");
        let plain = EffortConfig::from_toml(GAME, path).unwrap();
        assert_eq!(plain.training.critic_heads, CriticHeads::Shared);
        let text = GAME.replace(
            "critic_hidden = 4\n",
            "critic_hidden = 4\ncritic_heads = \"per-agent\"\n",
        );
        let with = EffortConfig::from_toml(&text, path).unwrap();
        assert_eq!(with.training.critic_heads, CriticHeads::PerAgent);
        let text = GAME.replace(
            "critic_hidden = 4\n",
            "critic_hidden = 4\ncritic_heads = \"per_agent\"\n",
        );
        let err = EffortConfig::from_toml(&text, path)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("per_agent") && err.contains("per-agent"),
            "{err}"
        );
    }

    #[test]
    fn an_out_of_range_lr_actor_is_named() {
        let text = GAME.replace("lr = 0.15\n", "lr = 0.15\nlr_actor = 0.0\n");
        let err = EffortConfig::from_toml(&text, Path::new("t.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("training.lr_actor") && err.contains("t.toml"),
            "{err}"
        );
    }
}
