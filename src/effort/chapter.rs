//! The source chapter's learner (its Code 30.8.1) exactly as written, an honest running-mean
//! baseline beside it, and the testbed's credit modules on the same game.
//!
//! The chapter's naive learner computes `advantage = np.full(n, r)` and then subtracts
//! `advantage.mean()`: every entry is the same number, so the advantage is identically zero,
//! its logits never move, and its P(effort) = 0.5 is an artifact, not the lazy-agent effect.

use super::game::{EFFORT, EffortGame, standard_normal};
use crate::credit::{self, CreditKind, CriticSettings};
use crate::env::ActionMask;
use crate::interrupt::Interrupted;
use crate::scenario::{CounterfactualScope, EffortConfig};
use crate::train::{TrainError, TrainSettings, train};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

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
    /// The method, as the report prints it.
    pub name: String,
    /// Each agent's probability of effort after training.
    pub p_effort: Vec<f64>,
}

/// The trainer's settings for a credit module on the game: one play per update, the actor
/// step of `[training]` (`lr_actor`, else the chapter's `lr`), no entropy bonus, the critic
/// of `[training]`.
pub fn module_settings(config: &EffortConfig, module: CreditKind, seed: u64) -> TrainSettings {
    let t = &config.training.for_module(module);
    // The game's file has no PPO keys: the PPO modules take the warehouse's defaults.
    let defaults = crate::experiment::TrainingConfig::default();
    TrainSettings {
        episodes: t.steps,
        batch_episodes: 1,
        lr_actor: t.actor_lr(),
        entropy: 0.0,
        grad_clip: 10.0,
        gamma: 0.99,
        lambda: 0.8,
        horizon: 1,
        scope: CounterfactualScope::Fleet,
        ppo_epochs: defaults.ppo_epochs,
        ppo_clip: defaults.ppo_clip,
        seed,
        actor_hidden: 0,
        share_actor: false,
        critic: CriticSettings {
            hidden: t.critic_hidden,
            steps: crate::credit::critic::CRITIC_STEPS,
            heads: t.critic_heads,
            lr: t.lr_critic,
            grad_clip: 10.0,
            value_clip: defaults.value_clip,
            q: crate::credit::QSettings::new(&defaults),
            seed,
        },
    }
}

/// Trains the testbed's credit module `module` on the game (the same trainer as the
/// warehouse, one play per update) and returns P(effort) per agent; an interrupt stops it
/// unfinished, and then nothing is returned.
pub fn module_learner(
    config: &EffortConfig,
    module: CreditKind,
    seed: u64,
) -> Result<Vec<f64>, Interrupted> {
    let game = EffortGame::from_config(&config.game);
    let settings = module_settings(config, module, seed);
    let mut credit = credit::build(module, &game, settings.critic);
    let trained = train(&game, credit.as_mut(), &settings, |_, _, _, _| {});
    if let Some(TrainError::Interrupted { .. }) = trained.error {
        return Err(Interrupted);
    }
    let mut logits = Vec::new();
    Ok((0..game.values.len())
        .map(|i| {
            let mut p = [0.0f32; 2];
            let mask = ActionMask::only(0).with(1);
            trained.fleet.probs(i, &[0.0], mask, &mut logits, &mut p);
            p[EFFORT] as f64
        })
        .collect())
}

/// Every method on the game: the chapter's learner as written, the honest shared baseline,
/// and the testbed's shared, difference and COMA modules.
///
/// An interrupt stops it between methods (or in a module's training): the methods finished
/// before it, and the interrupt.
pub fn run_all(config: &EffortConfig, seed: u64) -> (Vec<MethodResult>, Option<Interrupted>) {
    let game = EffortGame::from_config(&config.game);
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
    for module in [CreditKind::Shared, CreditKind::Difference, CreditKind::Coma] {
        let learned = crate::interrupt::check().and_then(|_| module_learner(config, module, seed));
        match learned {
            Ok(p_effort) => out.push(MethodResult {
                name: module.name().into(),
                p_effort,
            }),
            Err(i) => return (out, Some(i)),
        }
    }
    (out, None)
}
