//! The on-policy actor-critic learner, the same for every credit module:
//!
//! 1. roll out `batch_episodes` episodes in parallel with the current actors;
//! 2. ask the credit module for A_i(t) at every decision where robot i had a choice (the
//!    module trains its own critic here);
//! 3. scale the advantages by their running root mean square, over every choice of every
//!    batch so far (the same rule for every module, so no module gets a larger effective step
//!    size; not per batch, which would blow a vanishing advantage up to unit size);
//! 4. per actor, descend L = -mean_t[ A_i(t) log pi_i(a_t) + beta H(pi_i) ] with Adam and
//!    gradient-norm clipping, the mean over the actor's choices only (a busy robot's forced
//!    `continue` is neither a sample nor counted in the mean).
//!
//! Only step 2 differs between modules, except for the PPO modules (`mappo`, `ippo`), whose
//! step 4 is PPO's as their authors define it: `ppo_epochs` full-batch Adam steps of the
//! clipped surrogate
//!   L = -mean_t[ min(rho A, clip(rho, 1 - eps, 1 + eps) A) + beta H(pi_i) ],
//!   rho = pi_i(a_t | o) / pi_old(a_t | o),
//! pi_old the behaviour policy that collected the batch. One epoch at rho = 1 is step 4.

use crate::credit::{
    self, CreditContext, CreditError, CreditKind, CreditModule, CriticSettings, QSettings,
};
use crate::env::{MultiAgentEnv, WarehouseEnv};
use crate::experiment::TrainingConfig;
use crate::nn::{Adam, clip_grad_norm};
use crate::policy::{ActorFleet, masked_softmax, sample_seed};
use crate::rollout::{Batch, collect_batch};
use crate::scenario::CounterfactualScope;
use crate::sim::Statics;
use nalgebra::DMatrix;
use std::sync::Arc;
use std::time::Instant;

/// Learner hyperparameters (every module trains with the same ones).
#[derive(Debug, Clone, PartialEq)]
pub struct TrainSettings {
    /// Training episodes (the budget).
    pub episodes: usize,
    /// Episodes rolled out per update.
    pub batch_episodes: usize,
    /// Adam learning rate of the actors.
    pub lr_actor: f64,
    /// Weight beta of the entropy bonus in the actor loss.
    pub entropy: f64,
    /// Largest gradient norm of an actor step; larger gradients are scaled down to it.
    pub grad_clip: f64,
    /// Discount factor per decision.
    pub gamma: f64,
    /// TD(lambda) mixing parameter of the critics' targets.
    pub lambda: f64,
    /// Difference-reward horizon in decisions.
    pub horizon: usize,
    /// What the re-simulating modules' branches simulate.
    pub scope: CounterfactualScope,
    /// Clipped-surrogate steps per batch of the PPO modules (others take one plain step).
    pub ppo_epochs: usize,
    /// The PPO modules' ratio clip epsilon.
    pub ppo_clip: f64,
    /// Training seed: actor init and the episodes' world seeds derive from it.
    pub seed: u64,
    /// Hidden width of the actors (0 = linear).
    pub actor_hidden: usize,
    /// One actor for all robots instead of one each.
    pub share_actor: bool,
    /// The credit module's critic settings.
    pub critic: CriticSettings,
}

impl TrainSettings {
    /// Learner settings from a warehouse experiment's `[training]` table and a training seed.
    pub fn new(statics: &Statics, t: &TrainingConfig, seed: u64) -> TrainSettings {
        let cfg = statics.config();
        TrainSettings {
            episodes: t.episodes,
            batch_episodes: t.batch_episodes,
            lr_actor: t.lr_actor,
            entropy: t.entropy,
            grad_clip: t.grad_clip,
            gamma: t.gamma,
            lambda: t.lambda,
            // Whole decisions, at least one, at most an episode's (the default: to its end).
            horizon: {
                let episode = statics.episode_ticks.div_ceil(statics.ticks_per_decision) as f64;
                t.difference_horizon_s
                    .map_or(episode, |h| (h / cfg.decision_interval_s).round())
                    .clamp(1.0, episode) as usize
            },
            scope: t.counterfactual_scope,
            ppo_epochs: t.ppo_epochs,
            ppo_clip: t.ppo_clip,
            seed,
            actor_hidden: t.actor_hidden,
            share_actor: t.share_actor,
            critic: CriticSettings {
                hidden: t.critic_hidden,
                steps: t.critic_steps,
                heads: t.critic_heads,
                lr: t.lr_critic,
                grad_clip: t.grad_clip,
                value_clip: t.value_clip,
                q: QSettings::new(t),
                seed,
            },
        }
    }
}

impl TrainSettings {
    /// The settings module `kind` trains with: [`TrainSettings::new`] over `t`'s settings
    /// with the module's own `[training.modules]` table applied.
    pub fn for_module(
        statics: &Statics,
        t: &TrainingConfig,
        kind: CreditKind,
        seed: u64,
    ) -> TrainSettings {
        TrainSettings::new(statics, &t.for_module(kind), seed)
    }
}

/// World seed of training episode `k` of training seed `seed`: at least 2^24, so it never
/// meets an evaluation seed (`seed + k` for small seeds).
pub fn training_episode_seed(seed: u64, k: usize) -> u64 {
    ((seed + 1) << 24) + k as u64
}

/// What one update did.
#[derive(Debug, Clone, PartialEq)]
pub struct UpdateLog {
    /// Index of the update, from 0.
    pub update: usize,
    /// Training episodes rolled out so far.
    pub episodes: usize,
    /// Mean team return of the update's episodes.
    pub mean_return: f64,
    /// Mean actor loss (before the step).
    pub actor_loss: f64,
}

/// Training stopped early.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrainError {
    /// The credit module could not compute its signal.
    #[error("module '{module}', update {update}: {cause}")]
    Credit {
        /// The module being trained.
        module: CreditKind,
        /// The update it failed at.
        update: usize,
        /// What went wrong.
        cause: CreditError,
    },
    /// The actor loss, a gradient or a weight came out NaN or infinite.
    #[error(
        "module '{module}', update {update}: the actor update is not finite (loss, gradient or weights)"
    )]
    ActorLoss {
        /// The module being trained.
        module: CreditKind,
        /// The update it failed at.
        update: usize,
    },
    /// A stop was asked for (Ctrl-C); the fleet is as trained so far.
    #[error("module '{module}', update {update}: interrupted")]
    Interrupted {
        /// The module being trained.
        module: CreditKind,
        /// The update it stopped at.
        update: usize,
    },
}

/// The result of training: the actors as far as training got, and why it stopped early.
pub struct Trained {
    /// The actors as trained so far.
    pub fleet: ActorFleet,
    /// One line per update done.
    pub log: Vec<UpdateLog>,
    /// Wall time of training, in seconds.
    pub seconds: f64,
    /// Why training stopped early, if it did.
    pub error: Option<TrainError>,
}

/// Trains a fleet of actors on `template`'s environment with `module`'s credit signal.
/// `on_update` sees each update's log, batch, the actors after the step and the module (to
/// read its critic, e.g. for the fidelity measured during training).
pub fn train<E: MultiAgentEnv>(
    template: &E,
    module: &mut dyn CreditModule<E>,
    s: &TrainSettings,
    on_update: impl FnMut(&UpdateLog, &Batch<E>, &ActorFleet, &mut dyn CreditModule<E>),
) -> Trained {
    train_from(template, module, s, None, on_update)
}

/// [`train`], starting from `frozen` actors if given: they are never updated, and only the
/// module's critic learns, on the same batches and budget as in training (a stored fleet's
/// critic, for measuring its credit). The log's actor loss is then 0.
pub fn train_from<E: MultiAgentEnv>(
    template: &E,
    module: &mut dyn CreditModule<E>,
    s: &TrainSettings,
    frozen: Option<ActorFleet>,
    mut on_update: impl FnMut(&UpdateLog, &Batch<E>, &ActorFleet, &mut dyn CreditModule<E>),
) -> Trained {
    let started = Instant::now();
    let freeze = frozen.is_some();
    let mut fleet = frozen.unwrap_or_else(|| {
        ActorFleet::new(
            template,
            s.actor_hidden,
            s.share_actor,
            module.kind().name(),
            s.seed,
        )
    });
    let mut optimizers: Vec<Adam> = fleet
        .actors
        .iter()
        .map(|a| Adam::new(a.net.params.len(), s.lr_actor as f32))
        .collect();
    let mut log = Vec::new();
    let mut scale = RunningScale::default();
    let mut done = 0;
    let mut update = 0;
    let mut error = None;
    while done < s.episodes {
        if crate::interrupt::requested() {
            error = Some(TrainError::Interrupted {
                module: module.kind(),
                update,
            });
            break;
        }
        let count = s.batch_episodes.min(s.episodes - done);
        let seeds: Vec<(u64, u64)> = (done..done + count)
            .map(|k| {
                let w = training_episode_seed(s.seed, k);
                (w, sample_seed(w))
            })
            .collect();
        if let Some(head) = module.policy_head(Some(done)).filter(|_| !freeze) {
            fleet.head = head;
        }
        // Frozen actors without a critic to fit: the credit signal would go unused.
        let ask_credit = !freeze || module.has_critic();
        let batch = collect_batch(
            template,
            &fleet,
            &seeds,
            ask_credit && module.needs_snapshots(),
        );
        done += count;
        // A value-decomposition module learns the actors' nets itself.
        if let Some(learned) = (!freeze)
            .then(|| module.learn_actors(&mut fleet, &batch, s.gamma, update))
            .flatten()
        {
            let actor_loss = match learned {
                Ok(loss) => loss,
                Err(cause) => {
                    error = Some(TrainError::Credit {
                        module: module.kind(),
                        update,
                        cause,
                    });
                    break;
                }
            };
            let entry = UpdateLog {
                update,
                episodes: done,
                mean_return: mean_return(&batch),
                actor_loss,
            };
            on_update(&entry, &batch, &fleet, &mut *module);
            log.push(entry);
            update += 1;
            continue;
        }
        let ctx = CreditContext {
            fleet: &fleet,
            gamma: s.gamma,
            lambda: s.lambda,
            horizon: s.horizon,
            scope: s.scope,
            update,
            fit_critic: true,
        };
        let credit = match ask_credit {
            true => module.advantages(&batch, &ctx),
            false => Ok(Vec::new()),
        };
        let advantages = match credit {
            Ok(a) => a,
            Err(cause) => {
                error = Some(TrainError::Credit {
                    module: module.kind(),
                    update,
                    cause,
                });
                break;
            }
        };
        // Nothing is kept unless every actor's loss, gradient and new weights are finite, so
        // a fleet that stops early is the last finite one.
        let stepped = match freeze {
            true => Some(0.0),
            false => step_actors(
                &mut fleet,
                &mut optimizers,
                &batch,
                &advantages,
                s,
                ActorStep::of(module.kind(), s),
                &mut scale,
            ),
        };
        let Some(actor_loss) = stepped else {
            error = Some(TrainError::ActorLoss {
                module: module.kind(),
                update,
            });
            break;
        };
        let entry = UpdateLog {
            update,
            episodes: done,
            mean_return: mean_return(&batch),
            actor_loss,
        };
        on_update(&entry, &batch, &fleet, &mut *module);
        log.push(entry);
        update += 1;
    }
    // Value-based fleets are evaluated greedily.
    if let Some(head) = module.policy_head(None).filter(|_| !freeze) {
        fleet.head = head;
    }
    Trained {
        fleet,
        log,
        seconds: started.elapsed().as_secs_f64(),
        error,
    }
}

/// Trains a warehouse fleet with the credit module `kind`; `on_update` sees every update's
/// log and batch. Returns the module too (its critic as trained).
pub fn train_warehouse(
    statics: &Arc<Statics>,
    kind: CreditKind,
    settings: &TrainSettings,
    mut on_update: impl FnMut(&UpdateLog, &Batch<WarehouseEnv>),
) -> (Trained, Box<dyn CreditModule<WarehouseEnv>>) {
    let env = WarehouseEnv::new(Arc::clone(statics), 0);
    let mut credit = credit::build(kind, &env, settings.critic);
    let trained = train(&env, credit.as_mut(), settings, |log, batch, _, _| {
        on_update(log, batch)
    });
    (trained, credit)
}

/// The mean team return of a batch's episodes.
fn mean_return<E>(batch: &Batch<E>) -> f64 {
    batch
        .episodes
        .iter()
        .map(|ep| ep.rewards.iter().sum::<f64>())
        .sum::<f64>()
        / batch.episodes.len() as f64
}

/// The running root mean square of every advantage the learner has seen so far.
#[derive(Debug, Clone, Copy, Default)]
struct RunningScale {
    sum_sq: f64,
    count: usize,
}

/// How the actors step on a batch: one plain policy-gradient step, or PPO's clipped ones.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ActorStep {
    /// Adam steps on the batch.
    epochs: usize,
    /// The ratio clip epsilon (PPO), or none: the plain step at rho = 1.
    clip: Option<f32>,
}

impl ActorStep {
    fn of(kind: CreditKind, s: &TrainSettings) -> ActorStep {
        match kind.is_ppo() {
            true => ActorStep {
                epochs: s.ppo_epochs,
                clip: Some(s.ppo_clip as f32),
            },
            false => ActorStep {
                epochs: 1,
                clip: None,
            },
        }
    }
}

/// The actors' step on a batch (`rule.epochs` Adam steps); returns the mean loss over actors
/// of the first, or `None` (and changes nothing) if any loss, gradient or weight is not finite.
fn step_actors<E>(
    fleet: &mut ActorFleet,
    optimizers: &mut [Adam],
    batch: &Batch<E>,
    advantages: &[Vec<f32>],
    s: &TrainSettings,
    rule: ActorStep,
    running: &mut RunningScale,
) -> Option<f64> {
    let n = batch.n_agents;
    // Scale by the root mean square over every choice of every batch so far (no mean is
    // subtracted: the sign of each module's signal is kept).
    for (e, t, i) in batch.choices() {
        running.sum_sq += (advantages[e][t * n + i] as f64).powi(2);
        running.count += 1;
    }
    let scale = 1.0 / ((running.sum_sq / running.count.max(1) as f64).sqrt() + 1e-8);
    // Every actor's samples: the (episode, decision, robot) it acted for with a choice.
    let mut samples_of: Vec<Vec<(usize, usize, usize)>> = vec![Vec::new(); fleet.actors.len()];
    for (e, t, i) in batch.choices() {
        samples_of[fleet.actor_index(i)].push((e, t, i));
    }
    // Training stops at a non-finite step, so only the actors need restoring.
    let before = fleet.clone();
    let mut first_loss = None;
    for _ in 0..rule.epochs {
        let Some(loss) = actor_epoch(
            fleet,
            optimizers,
            batch,
            advantages,
            &samples_of,
            scale,
            s,
            rule,
        ) else {
            *fleet = before;
            return None;
        };
        first_loss.get_or_insert(loss);
    }
    first_loss
}

/// One Adam step of every actor on its samples; `None` if anything is not finite (the caller
/// restores the actors).
#[allow(clippy::too_many_arguments)]
fn actor_epoch<E>(
    fleet: &mut ActorFleet,
    optimizers: &mut [Adam],
    batch: &Batch<E>,
    advantages: &[Vec<f32>],
    samples_of: &[Vec<(usize, usize, usize)>],
    scale: f64,
    s: &TrainSettings,
    rule: ActorStep,
) -> Option<f64> {
    let n = batch.n_agents;
    let beta = s.entropy as f32;
    let mut losses = 0.0;
    let mut grads: Vec<Option<Vec<f32>>> = Vec::with_capacity(fleet.actors.len());
    for (k, samples) in samples_of.iter().enumerate() {
        if samples.is_empty() {
            grads.push(None);
            continue;
        }
        let m = samples.len() as f32;
        let x = DMatrix::from_fn(batch.obs_dim, samples.len(), |r, c| {
            let (e, t, i) = samples[c];
            batch.obs(e, t, i)[r]
        });
        let net = &fleet.actors[k].net;
        let cache = net.forward(x);
        let logits = cache.output();
        let mut d_logits = DMatrix::zeros(logits.nrows(), logits.ncols());
        let mut probs = vec![0.0f32; logits.nrows()];
        let mut loss = 0.0f64;
        for (c, &(e, t, i)) in samples.iter().enumerate() {
            let mask = batch.mask(e, t, i);
            let action = batch.action(e, t, i);
            let a = (advantages[e][t * n + i] as f64 * scale) as f32;
            masked_softmax(logits.column(c).as_slice(), mask, &mut probs);
            let entropy: f32 = mask
                .iter()
                .map(|j| -probs[j] * probs[j].max(1e-12).ln())
                .sum();
            // The surrogate's weight on d log pi(a): A rho, or 0 where the clip holds rho
            // (rho above 1 + eps with A > 0, below 1 - eps with A < 0: the min is constant).
            let (surrogate, weight) = match rule.clip {
                None => (a * probs[action].max(1e-12).ln(), a),
                Some(eps) => {
                    let old = batch.probs(e, t, i)[action].max(1e-12);
                    let rho = probs[action] / old;
                    let clipped = rho.clamp(1.0 - eps, 1.0 + eps);
                    match (rho * a) <= (clipped * a) {
                        true => (rho * a, a * rho),
                        false => (clipped * a, 0.0),
                    }
                }
            };
            loss -= (surrogate + beta * entropy) as f64 / m as f64;
            // dL/dz_j = -(1/m) [ w (1[j = a] - p_j) - beta p_j (ln p_j + H) ], w the weight.
            for j in mask.iter() {
                let p = probs[j];
                let policy = weight * ((j == action) as u8 as f32 - p);
                let entropy_grad = -p * (p.max(1e-12).ln() + entropy);
                d_logits[(j, c)] = -(policy + beta * entropy_grad) / m;
            }
        }
        let mut grad = vec![0.0f32; net.params.len()];
        net.backward(&cache, d_logits, &mut grad);
        let norm = clip_grad_norm(&mut grad, s.grad_clip as f32);
        if !loss.is_finite() || !norm.is_finite() {
            return None;
        }
        grads.push(Some(grad));
        losses += loss;
    }
    for ((actor, optimizer), grad) in fleet.actors.iter_mut().zip(optimizers).zip(grads) {
        if let Some(grad) = grad {
            optimizer.step(&mut actor.net.params, &grad);
        }
    }
    if fleet
        .actors
        .iter()
        .any(|a| a.net.params.iter().any(|p| !p.is_finite()))
    {
        return None;
    }
    Some(losses / fleet.actors.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effort::EffortGame;

    /// One agent of the effort game, its actor moved to P(effort) = `p`, a batch of one play
    /// recorded under a behaviour policy with P(effort) = 0.5 where the agent made an effort.
    fn setup(p: f32) -> (ActorFleet, Batch<EffortGame>, Vec<Vec<f32>>, TrainSettings) {
        let game = EffortGame::new(vec![1.0], 0.0, 0.0);
        let mut fleet = ActorFleet::new(&game, 0, false, "test", 0);
        // The linear net's biases are its last two parameters, one per action.
        let biases = fleet.actors[0].net.params.len() - 2;
        fleet.actors[0].net.params[biases + crate::effort::EFFORT] = (p / (1.0 - p)).ln();
        let mut batch = collect_batch(&game, &fleet, &[(0, 0)], false);
        let ep = &mut batch.episodes[0];
        ep.actions[0] = crate::effort::EFFORT;
        ep.probs.iter_mut().for_each(|q| *q = 0.5);
        let advantages = vec![vec![1.0f32]];
        let settings = TrainSettings {
            episodes: 1,
            batch_episodes: 1,
            lr_actor: 0.1,
            entropy: 0.0,
            grad_clip: 10.0,
            gamma: 0.99,
            lambda: 0.8,
            horizon: 1,
            scope: CounterfactualScope::Fleet,
            ppo_epochs: 1,
            ppo_clip: 0.2,
            seed: 0,
            actor_hidden: 0,
            share_actor: false,
            critic: CriticSettings {
                hidden: 4,
                steps: crate::credit::critic::CRITIC_STEPS,
                heads: crate::credit::CriticHeads::Shared,
                lr: 1e-3,
                grad_clip: 10.0,
                value_clip: 0.2,
                q: crate::credit::QSettings::default(),
                seed: 0,
            },
        };
        (fleet, batch, advantages, settings)
    }

    fn stepped(p: f32, rule: ActorStep) -> bool {
        let (mut fleet, batch, advantages, s) = setup(p);
        let before = fleet.clone();
        let mut adam = vec![Adam::new(fleet.actors[0].net.params.len(), 0.1)];
        let mut scale = RunningScale::default();
        step_actors(
            &mut fleet,
            &mut adam,
            &batch,
            &advantages,
            &s,
            rule,
            &mut scale,
        )
        .unwrap();
        fleet != before
    }

    #[test]
    fn ppos_clip_stops_the_step_once_the_ratio_leaves_its_bound() {
        let ppo = ActorStep {
            epochs: 1,
            clip: Some(0.2),
        };
        let plain = ActorStep {
            epochs: 1,
            clip: None,
        };
        // rho = 0.9 / 0.5 = 1.8 > 1 + eps with a positive advantage: PPO does not move, the
        // plain policy gradient does.
        assert!(!stepped(0.9, ppo));
        assert!(stepped(0.9, plain));
        // Inside the bound (rho = 1.1), PPO steps too.
        assert!(stepped(0.55, ppo));
        // Epochs: from rho = 1, 50 clipped epochs stop pushing once rho passes 1 + eps (Adam's
        // momentum carries it on a few steps, at most about ten of its steps of 0.05 in the
        // logit); 50 unclipped ones push pi(effort) towards 1 (rho towards 2).
        let rho_after = |clip| {
            let (mut fleet, batch, advantages, s) = setup(0.5);
            let mut adam = vec![Adam::new(fleet.actors[0].net.params.len(), 0.05)];
            let rule = ActorStep { epochs: 50, clip };
            let mut scale = RunningScale::default();
            step_actors(
                &mut fleet,
                &mut adam,
                &batch,
                &advantages,
                &s,
                rule,
                &mut scale,
            )
            .unwrap();
            let mut probs = [0.0f32; 2];
            let mask = crate::env::ActionMask::only(0).with(1);
            fleet.probs(0, &[0.0], mask, &mut Vec::new(), &mut probs);
            probs[crate::effort::EFFORT] / 0.5
        };
        let (clipped, unclipped) = (rho_after(Some(0.2)), rho_after(None));
        assert!(clipped > 1.2 && clipped < 1.7, "clipped rho {clipped}");
        assert!(unclipped > 1.9, "unclipped rho {unclipped}");
    }
}
