//! The experiments the command line runs: train a fleet with a credit module, evaluate
//! fleets with the freeloader detector, and sweep training budgets over seeds.

use crate::credit::{
    self, CreditContext, CreditError, CreditModule, CriticSettings, UnknownModule,
};
use crate::detect::detect;
use crate::env::WarehouseEnv;
use crate::learn::{ActorFleet, Batch, TrainSettings, Trained, UpdateLog, collect_batch, train};
use crate::policy::FleetPolicy;
use crate::report::FleetReport;
use crate::rollout::{EpisodeSummary, sample_seed};
use crate::scenario::TrainingConfig;
use crate::sim::Statics;
use serde::Serialize;
use std::sync::Arc;

/// Learner settings from a scenario's `[training]` table and a training seed.
pub fn train_settings(statics: &Statics, t: &TrainingConfig, seed: u64) -> TrainSettings {
    let cfg = statics.config();
    TrainSettings {
        episodes: t.episodes,
        batch_episodes: t.batch_episodes,
        lr_actor: t.lr_actor,
        entropy: t.entropy,
        grad_clip: t.grad_clip,
        gamma: t.gamma,
        lambda: t.lambda,
        // Whole decisions, at least one, at most an episode's.
        horizon: (t.difference_horizon_s / cfg.decision_interval_s)
            .round()
            .clamp(
                1.0,
                statics.episode_ticks.div_ceil(statics.ticks_per_decision) as f64,
            ) as usize,
        seed,
        actor_hidden: t.actor_hidden,
        share_actor: t.share_actor,
        critic: CriticSettings {
            hidden: t.critic_hidden,
            lr: t.lr_critic,
            grad_clip: t.grad_clip,
            seed,
        },
    }
}

/// Trains a warehouse fleet with the credit module `module`; `on_update` sees every update's
/// log and batch. Returns the module too (its critic as trained).
pub fn train_module(
    statics: &Arc<Statics>,
    module: &str,
    settings: &TrainSettings,
    mut on_update: impl FnMut(&UpdateLog, &Batch<WarehouseEnv>),
) -> Result<(Trained, Box<dyn CreditModule<WarehouseEnv>>), UnknownModule> {
    let env = WarehouseEnv::new(Arc::clone(statics), 0);
    let mut credit = credit::build(module, &env, settings.critic)?;
    let trained = train(&env, credit.as_mut(), settings, |log, batch, _| {
        on_update(log, batch)
    });
    Ok((trained, credit))
}

/// Orders/hour and freeloader count of a batch of training episodes.
pub fn batch_figures(statics: &Statics, batch: &Batch<WarehouseEnv>) -> (f64, f64) {
    let summaries: Vec<EpisodeSummary> = batch
        .episodes
        .iter()
        .map(|ep| {
            EpisodeSummary::of_world(
                ep.final_env.world(),
                ep.seed,
                ep.rewards.iter().sum(),
                ep.len,
            )
        })
        .collect();
    let report = FleetReport::from_episodes("training", &summaries);
    let threshold = statics.config().detector.idle_threshold;
    let freeloaders = report
        .robots
        .iter()
        .filter(|r| r.idle_fraction > threshold)
        .count();
    (report.orders_per_hour, freeloaders as f64)
}

/// The credit signal `module` gives each robot at each decision of the episode `seed` of
/// `fleet` (`t * n + i`): the numbers a recording shows beside the robots.
pub fn credit_of_episode(
    statics: &Arc<Statics>,
    module: &mut dyn CreditModule<WarehouseEnv>,
    fleet: &ActorFleet,
    settings: &TrainSettings,
    seed: u64,
) -> Result<Vec<f32>, CreditError> {
    let env = WarehouseEnv::new(Arc::clone(statics), 0);
    let batch = collect_batch(
        &env,
        fleet,
        &[(seed, sample_seed(seed))],
        module.needs_snapshots(),
    );
    let ctx = CreditContext {
        fleet,
        gamma: settings.gamma,
        lambda: settings.lambda,
        horizon: settings.horizon,
        update: usize::MAX,
        fit_critic: false,
    };
    Ok(module.advantages(&batch, &ctx)?.remove(0))
}

/// Evaluates a fleet on `seeds` with the freeloader detector (knockout marginals included).
pub fn evaluate(
    statics: &Arc<Statics>,
    policy: &dyn FleetPolicy<WarehouseEnv>,
    seeds: &[u64],
    knockout: bool,
) -> FleetReport {
    detect(statics, policy, seeds, knockout).report(&policy.name())
}

/// One (module, budget, seed) cell of a budget sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepRow {
    pub module: String,
    pub episodes: usize,
    pub seed: u64,
    pub freeloaders: usize,
    pub orders_per_hour: f64,
    #[serde(rename = "return")]
    pub team_return: f64,
    pub train_seconds: f64,
}

/// Trains `module` at `budget` episodes for training seed `seed` and evaluates it.
pub fn sweep_cell(
    statics: &Arc<Statics>,
    t: &TrainingConfig,
    module: &str,
    budget: usize,
    seed: u64,
    eval_seeds: &[u64],
) -> Result<(SweepRow, Trained), UnknownModule> {
    let mut settings = train_settings(statics, t, seed);
    settings.episodes = budget;
    let (trained, _) = train_module(statics, module, &settings, |_, _| {})?;
    let report = evaluate(statics, &trained.fleet, eval_seeds, false);
    let row = SweepRow {
        module: module.to_string(),
        episodes: budget,
        seed,
        freeloaders: report.freeloaders.len(),
        orders_per_hour: report.orders_per_hour,
        team_return: report.team_return,
        train_seconds: trained.seconds,
    };
    Ok((row, trained))
}

/// Mean and sample standard deviation.
pub fn mean_sd(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = if xs.len() > 1 {
        xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (mean, var.sqrt())
}

/// A stored fleet: the actors and what they were trained for.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct PolicyFile {
    pub format: u32,
    pub scenario: String,
    pub module: String,
    pub fleet: ActorFleet,
}

/// Format version of [`PolicyFile`].
pub const POLICY_FORMAT: u32 = 1;
