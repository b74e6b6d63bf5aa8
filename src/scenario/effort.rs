//! The effort game's scenario kinds: `kind = "effort"` (one game, every method) and
//! `kind = "effort-scaling"` (the team-size study). Parsed and checked like the warehouse's.

use super::{CreditKind, parse_toml};
use crate::error::ScenarioError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// `scenarios/effort4.toml` and friends: `kind = "effort"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EffortConfig {
    pub kind: String,
    pub name: String,
    #[serde(default)]
    pub seed: u64,
    pub game: GameConfig,
    pub training: EffortTraining,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GameConfig {
    /// Gross value of each agent's effort (one entry per agent).
    pub values: Vec<f64>,
    pub cost: f64,
    pub noise_sd: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EffortTraining {
    /// Plays of the game (one decision each).
    pub steps: usize,
    /// Step size of the chapter's learner and of the actors.
    pub lr: f64,
    pub lr_critic: f64,
    pub critic_hidden: usize,
}

impl EffortConfig {
    /// Parses and checks an effort-game scenario.
    pub fn from_toml(text: &str, path: &Path) -> Result<EffortConfig, ScenarioError> {
        let config: EffortConfig = parse_toml(text, path)?;
        config
            .validate()
            .map_err(|(field, message)| ScenarioError::Invalid {
                path: path.to_path_buf(),
                field: field.to_string(),
                message,
            })?;
        Ok(config)
    }

    /// Checks ranges; returns (key, problem) of the first violation.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if self.game.values.is_empty() {
            return Err(("game.values", "must name at least one agent".into()));
        }
        if let Some(v) = self.game.values.iter().find(|v| !v.is_finite()) {
            return Err(("game.values", format!("must be finite (got {v})")));
        }
        for (key, v) in [
            ("game.cost", self.game.cost),
            ("game.noise_sd", self.game.noise_sd),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((key, format!("must be a finite number >= 0 (got {v})")));
            }
        }
        for (key, v) in [
            ("training.lr", self.training.lr),
            ("training.lr_critic", self.training.lr_critic),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err((key, format!("must be a finite number > 0 (got {v})")));
            }
        }
        if self.training.steps == 0 || self.training.critic_hidden == 0 {
            return Err((
                "training",
                "steps and critic_hidden must be at least 1".into(),
            ));
        }
        Ok(())
    }
}

/// A method of the team-size study: the chapter's learner with a running-mean baseline, or
/// one of the testbed's credit modules.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum StudyMethod {
    RunningMean,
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
    pub kind: String,
    pub name: String,
    /// Team sizes; agent 0 is the useful one.
    pub agents: Vec<usize>,
    /// Training budgets (plays).
    pub steps: Vec<usize>,
    /// Seeds 0..seeds for every cell.
    pub seeds: u64,
    pub useful_value: f64,
    pub freeloader_value: f64,
    pub cost: f64,
    pub noise_sd: f64,
    pub lr: f64,
    pub lr_critic: f64,
    pub critic_hidden: usize,
    /// Methods: "running-mean" or a credit module's name.
    pub methods: Vec<StudyMethod>,
}

impl ScalingConfig {
    /// Parses and checks a team-size study.
    pub fn from_toml(text: &str, path: &Path) -> Result<ScalingConfig, ScenarioError> {
        let c: ScalingConfig = parse_toml(text, path)?;
        let bad = |field: &str, message: String| ScenarioError::Invalid {
            path: path.to_path_buf(),
            field: field.to_string(),
            message,
        };
        if c.agents.iter().any(|&n| n < 2) || c.agents.is_empty() {
            return Err(bad("agents", "every team needs at least 2 agents".into()));
        }
        if c.steps.is_empty() || c.steps.contains(&0) || c.seeds == 0 {
            return Err(bad("steps", "budgets and seeds must be at least 1".into()));
        }
        let game = GameConfig {
            values: vec![c.useful_value],
            cost: c.cost,
            noise_sd: c.noise_sd,
        };
        let training = EffortTraining {
            steps: 1,
            lr: c.lr,
            lr_critic: c.lr_critic,
            critic_hidden: c.critic_hidden,
        };
        EffortConfig {
            kind: "effort".into(),
            name: c.name.clone(),
            seed: 0,
            game,
            training,
        }
        .validate()
        .map_err(|(f, m)| bad(f, m))?;
        Ok(c)
    }

    /// The effort game of one cell: agent 0 useful, the others freeloaders.
    pub fn cell(&self, n: usize, steps: usize) -> EffortConfig {
        let mut values = vec![self.freeloader_value; n];
        values[0] = self.useful_value;
        EffortConfig {
            kind: "effort".into(),
            name: format!("{}-n{n}", self.name),
            seed: 0,
            game: GameConfig {
                values,
                cost: self.cost,
                noise_sd: self.noise_sd,
            },
            training: EffortTraining {
                steps,
                lr: self.lr,
                lr_critic: self.lr_critic,
                critic_hidden: self.critic_hidden,
            },
        }
    }
}
