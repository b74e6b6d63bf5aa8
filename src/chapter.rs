//! The source chapter's effort game, reproduced: its own learner exactly as written, and the
//! testbed's credit modules run unchanged on the same game.
//!
//! The chapter's naive learner computes `advantage = np.full(n, r)` and then subtracts
//! `advantage.mean()`: every entry is the same number, so the advantage is identically zero,
//! its logits never move, and its P(effort) = 0.5 is an artifact, not the lazy-agent effect.

use crate::credit::{self, CriticSettings, UnknownModule};
use crate::env::effort::{EFFORT, EffortGame, standard_normal};
use crate::learn::{TrainSettings, train};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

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
    pub fn from_toml(
        text: &str,
        path: &std::path::Path,
    ) -> Result<EffortConfig, crate::error::ScenarioError> {
        let config: EffortConfig = crate::scenario::parse_toml(text, path)?;
        config
            .validate()
            .map_err(|(field, message)| crate::error::ScenarioError::Invalid {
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

    pub fn game(&self) -> EffortGame {
        EffortGame::new(self.game.values.clone(), self.game.cost, self.game.noise_sd)
    }
}

/// The baseline of the chapter-style REINFORCE learner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Baseline {
    /// The chapter as written: `advantage - advantage.mean()` over agents of one shared
    /// number, identically zero.
    ChapterMeanOverAgents,
    /// An honest baseline: a running mean of the team reward.
    RunningMean,
}

/// The chapter's learner (Code 30.8.1): a logit per agent, REINFORCE with
/// grad log pi = a - p, plain SGD. Returns P(effort) per agent after `steps` plays.
pub fn chapter_learner(
    game: &EffortGame,
    steps: usize,
    lr: f64,
    baseline: Baseline,
    seed: u64,
) -> Vec<f64> {
    let n = game.values.len();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut theta = vec![0.0f64; n];
    let mut running = 0.0;
    let sigmoid = |x: f64| 1.0 / (1.0 + (-x).exp());
    for step in 0..steps {
        let p: Vec<f64> = theta.iter().map(|&t| sigmoid(t)).collect();
        let a: Vec<f64> = p
            .iter()
            .map(|&pi| (rng.random::<f64>() < pi) as u8 as f64)
            .collect();
        let actions: Vec<usize> = a
            .iter()
            .map(|&x| if x > 0.5 { EFFORT } else { 1 })
            .collect();
        let r = game.base_reward(&actions) + game.noise_sd * standard_normal(&mut rng);
        let advantage: Vec<f64> = match baseline {
            // advantage = np.full(n, r); advantage - advantage.mean()
            Baseline::ChapterMeanOverAgents => {
                let full = vec![r; n];
                let mean = full.iter().sum::<f64>() / n as f64;
                full.iter().map(|x| x - mean).collect()
            }
            Baseline::RunningMean => {
                let adv = vec![r - running; n];
                running += (r - running) / (step + 1).min(100) as f64;
                adv
            }
        };
        for i in 0..n {
            theta[i] += lr * advantage[i] * (a[i] - p[i]);
        }
    }
    theta.iter().map(|&t| sigmoid(t)).collect()
}

/// One method's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MethodResult {
    pub name: String,
    pub p_effort: Vec<f64>,
}

/// Trains the testbed's credit module `module` on the game (the same trainer as the
/// warehouse, one play per update) and returns P(effort) per agent.
pub fn module_learner(
    config: &EffortConfig,
    module: &str,
    seed: u64,
) -> Result<Vec<f64>, UnknownModule> {
    let game = config.game();
    let t = &config.training;
    let critic = CriticSettings {
        hidden: t.critic_hidden,
        lr: t.lr_critic,
        grad_clip: 10.0,
        seed,
    };
    let mut credit = credit::build(module, &game, critic)?;
    let settings = TrainSettings {
        episodes: t.steps,
        batch_episodes: 1,
        lr_actor: t.lr,
        entropy: 0.0,
        grad_clip: 10.0,
        gamma: 0.99,
        lambda: 0.8,
        horizon: 1,
        seed,
        actor_hidden: 0,
        share_actor: false,
        critic,
    };
    let trained = train(&game, credit.as_mut(), &settings, |_, _, _| {});
    let mut logits = Vec::new();
    let probs = (0..game.values.len())
        .map(|i| {
            let mut p = [0.0f32; 2];
            trained.fleet.actor(i).probs(
                &[0.0],
                crate::env::ActionMask::only(0).with(1),
                &mut logits,
                &mut p,
            );
            p[EFFORT] as f64
        })
        .collect();
    Ok(probs)
}

/// Every method on the game: the chapter's learner as written, the honest shared baseline,
/// and the testbed's shared, difference and COMA modules.
pub fn run_all(config: &EffortConfig, seed: u64) -> Result<Vec<MethodResult>, UnknownModule> {
    let game = config.game();
    let t = &config.training;
    let mut out = vec![
        MethodResult {
            name: "chapter (advantage minus its mean over agents)".into(),
            p_effort: chapter_learner(&game, t.steps, t.lr, Baseline::ChapterMeanOverAgents, seed),
        },
        MethodResult {
            name: "chapter learner, running-mean baseline".into(),
            p_effort: chapter_learner(&game, t.steps, t.lr, Baseline::RunningMean, seed),
        },
    ];
    for module in ["shared", "difference", "coma"] {
        out.push(MethodResult {
            name: module.into(),
            p_effort: module_learner(config, module, seed)?,
        });
    }
    Ok(out)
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
    /// Methods: any of "running-mean", "shared", "difference", "coma".
    pub methods: Vec<String>,
}

/// One cell of the team-size study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScalingRow {
    pub method: String,
    pub n: usize,
    pub steps: usize,
    pub seed: u64,
    pub p_agent0: f64,
    pub p_others: f64,
}

impl ScalingConfig {
    pub fn from_toml(
        text: &str,
        path: &std::path::Path,
    ) -> Result<ScalingConfig, crate::error::ScenarioError> {
        let c: ScalingConfig = crate::scenario::parse_toml(text, path)?;
        let bad = |field: &str, message: String| crate::error::ScenarioError::Invalid {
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
        if let Some(m) = c
            .methods
            .iter()
            .find(|m| !["running-mean", "shared", "difference", "coma"].contains(&m.as_str()))
        {
            return Err(bad(
                "methods",
                format!("unknown method '{m}' (known: running-mean, shared, difference, coma)"),
            ));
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

    /// The effort game of one cell.
    fn cell(&self, n: usize, steps: usize) -> EffortConfig {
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

/// Runs every (method, n, steps, seed) cell of the study.
pub fn scaling_study(
    c: &ScalingConfig,
    mut on_row: impl FnMut(&ScalingRow),
) -> Result<Vec<ScalingRow>, UnknownModule> {
    let mut rows = Vec::new();
    for &n in &c.agents {
        for &steps in &c.steps {
            let cell = c.cell(n, steps);
            for method in &c.methods {
                for seed in 0..c.seeds {
                    let p = match method.as_str() {
                        "running-mean" => {
                            chapter_learner(&cell.game(), steps, c.lr, Baseline::RunningMean, seed)
                        }
                        module => module_learner(&cell, module, seed)?,
                    };
                    let row = ScalingRow {
                        method: method.clone(),
                        n,
                        steps,
                        seed,
                        p_agent0: p[0],
                        p_others: p[1..].iter().sum::<f64>() / (n - 1) as f64,
                    };
                    on_row(&row);
                    rows.push(row);
                }
            }
        }
    }
    Ok(rows)
}

/// A line chart (SVG) of the freeloaders' mean P(effort) against team size, one line per
/// (method, budget), log-scaled team size.
pub fn scaling_svg(c: &ScalingConfig, rows: &[ScalingRow]) -> String {
    let (w, h, m) = (720.0, 420.0, 60.0);
    let ns: Vec<f64> = c.agents.iter().map(|&n| (n as f64).ln()).collect();
    let (lo, hi) = (
        ns.iter().cloned().fold(f64::MAX, f64::min),
        ns.iter().cloned().fold(f64::MIN, f64::max),
    );
    let x = |n: usize| m + ((n as f64).ln() - lo) / (hi - lo).max(1e-9) * (w - 2.0 * m - 140.0);
    let y = |p: f64| h - m - p * (h - 2.0 * m);
    let colors = [
        "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#7f7f7f",
    ];
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{m}\" y=\"24\" font-size=\"14\">Freeloaders' mean P(effort) against team size (mean over seeds)</text>\n\
         <line x1=\"{m}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\n<line x1=\"{m}\" y1=\"{m}\" x2=\"{m}\" y2=\"{}\" stroke=\"black\"/>\n",
        h - m,
        w - m - 140.0,
        h - m,
        h - m
    );
    for p in [0.0, 0.25, 0.5, 0.75, 1.0] {
        svg += &format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{p:.2}</text>\n",
            m - 6.0,
            y(p) + 4.0
        );
    }
    for &n in &c.agents {
        svg += &format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">n = {n}</text>\n",
            x(n),
            h - m + 18.0
        );
    }
    let mut k = 0;
    for method in &c.methods {
        for &steps in &c.steps {
            let color = colors[k % colors.len()];
            let points: Vec<String> = c
                .agents
                .iter()
                .map(|&n| {
                    let ps: Vec<f64> = rows
                        .iter()
                        .filter(|r| &r.method == method && r.n == n && r.steps == steps)
                        .map(|r| r.p_others)
                        .collect();
                    let mean = ps.iter().sum::<f64>() / ps.len().max(1) as f64;
                    format!("{:.1},{:.1}", x(n), y(mean))
                })
                .collect();
            let dash = if steps == c.steps[0] { "4,3" } else { "none" };
            svg += &format!(
                "<polyline fill=\"none\" stroke=\"{color}\" stroke-width=\"2\" stroke-dasharray=\"{dash}\" points=\"{}\"/>\n",
                points.join(" ")
            );
            svg += &format!(
                "<text x=\"{}\" y=\"{}\" fill=\"{color}\">{method}, {steps} steps</text>\n",
                w - m - 130.0,
                m + 16.0 * k as f64
            );
            k += 1;
        }
    }
    svg + "</svg>\n"
}
