//! The experiment file's tables as a user writes them (`experiments/NAME.toml`): what is
//! learned (`[training]`), how fleets are judged (`[detector]`), the scripted reference
//! (`[heuristic]`). Every table rejects unknown keys; every range is checked.

use crate::scenario::limits::{
    MAX_BATCH_EPISODES, MAX_CRITIC_STEPS, MAX_ENTROPY, MAX_EVAL_EPISODES, MAX_GRAD_CLIP,
    MAX_HIDDEN, MAX_LEARNING_RATE, MAX_MAGNITUDE, MAX_PPO_EPOCHS, MAX_TRAINING_EPISODES, count,
    distinct, positive, real,
};
use crate::scenario::{CounterfactualScope, CreditKind, CriticHeads, RangeViolation};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A reference fleet a table lists beside the learners (see `plan::ReferencePolicy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Reference {
    /// Uniform over the available actions.
    Random,
    /// The constant policy: Pick whenever it is offered, else Charge.
    AlwaysPick,
    /// The other constant: Pick whenever it is offered, else Park, else Charge.
    PickOrPark,
    /// The scripted heuristic (`[heuristic]`).
    Heuristic,
    /// Multiagent rollout over the heuristic, branches to the episode's end: a clairvoyant
    /// reference (one step of policy improvement, not an optimum).
    Planner,
}

impl Reference {
    /// Every reference, cheapest first.
    pub const ALL: [Reference; 5] = [
        Reference::Random,
        Reference::AlwaysPick,
        Reference::PickOrPark,
        Reference::Heuristic,
        Reference::Planner,
    ];

    /// The reference's name in flags, files and reports.
    pub fn name(self) -> &'static str {
        match self {
            Reference::Random => "random",
            Reference::AlwaysPick => "always-pick",
            Reference::PickOrPark => "pick-or-park",
            Reference::Heuristic => "heuristic",
            Reference::Planner => "planner",
        }
    }
}

impl std::fmt::Display for Reference {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Reference {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Reference::ALL
            .into_iter()
            .find(|r| r.name() == s)
            .ok_or_else(|| {
                let known: Vec<&str> = Reference::ALL.iter().map(|r| r.name()).collect();
                format!(
                    "unknown reference fleet '{s}' (known: {})",
                    known.join(", ")
                )
            })
    }
}

/// The scripted `heuristic` policy.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct HeuristicConfig {
    /// Charge when the battery fraction is below this, else pick.
    pub charge_below: f64,
}

impl Default for HeuristicConfig {
    fn default() -> Self {
        Self { charge_below: 0.4 }
    }
}

/// Hyperparameters of the learners (used by the training job).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TrainingConfig {
    /// Credit modules trained by the main job.
    pub credit: Vec<CreditKind>,
    /// Training episodes per module.
    pub episodes: usize,
    /// Episodes rolled out per update.
    pub batch_episodes: usize,
    /// Adam learning rate of the actors.
    pub lr_actor: f64,
    /// Adam learning rate of the critics.
    pub lr_critic: f64,
    /// Weight beta of the entropy bonus in the actor loss.
    pub entropy: f64,
    /// Discount factor per decision.
    pub gamma: f64,
    /// TD(lambda) mixing parameter of the critics' targets.
    pub lambda: f64,
    /// Largest gradient norm of an actor or critic step; larger gradients are scaled down to it.
    pub grad_clip: f64,
    /// Hidden width of the centralized critics.
    pub critic_hidden: usize,
    /// Output heads of COMA's critic: `shared` (default) or `per-agent`.
    pub critic_heads: CriticHeads,
    /// Adam steps of every critic per update, each on a minibatch of 256 samples: the critic
    /// budget, the same for every module, and the same whatever the fleet's size (16).
    #[serde(skip_serializing_if = "is_default_critic_steps")]
    pub critic_steps: usize,
    /// Hidden width of the actors (0 = linear policies).
    pub actor_hidden: usize,
    /// One actor shared by every robot instead of one each.
    pub share_actor: bool,
    /// A truncation of the re-simulating modules' branches (`difference`, `aristocrat`,
    /// `shapley`), in seconds. Absent (the default), their branches run to the episode's end,
    /// so that every module trains on one return: the discounted team return to the
    /// episode's end. Set, those modules optimise a truncated return the others do not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub difference_horizon_s: Option<f64>,
    /// What the re-simulating modules' branches simulate: `fleet` (the default), the whole
    /// world; `zone`, only the chooser's zone (`[zones]`), the other zones' robots taken
    /// out ([`CounterfactualScope`]).
    #[serde(skip_serializing_if = "CounterfactualScope::is_fleet")]
    pub counterfactual_scope: CounterfactualScope,
    /// Evaluation episodes per fleet.
    pub eval_episodes: usize,
    /// Passes of the PPO modules (`mappo`, `ippo`) over each batch: one Adam step of the
    /// clipped surrogate each (EPyMARL's `epochs`). Other modules take one plain step.
    #[serde(skip_serializing_if = "is_default_ppo_epochs")]
    pub ppo_epochs: usize,
    /// The PPO modules' ratio clip epsilon (EPyMARL's `eps_clip`).
    #[serde(skip_serializing_if = "is_default_clip")]
    pub ppo_clip: f64,
    /// The PPO modules' value clip, in the critic's standardised units (MAPPO's value
    /// clipping; 0 turns it off).
    #[serde(skip_serializing_if = "is_default_clip")]
    pub value_clip: f64,
    /// The value-decomposition modules' (`vdn`, `qmix`) exploration at the start of training
    /// (EPyMARL's `epsilon_start`).
    #[serde(skip_serializing_if = "is_default_epsilon_start")]
    pub epsilon_start: f64,
    /// Their exploration once annealed (EPyMARL's `epsilon_finish`); evaluation is greedy.
    #[serde(skip_serializing_if = "is_default_epsilon_finish")]
    pub epsilon_finish: f64,
    /// Training episodes over which their epsilon falls linearly from start to finish.
    #[serde(skip_serializing_if = "is_default_anneal")]
    pub epsilon_anneal_episodes: usize,
    /// Updates between copies of their online networks into the target networks.
    #[serde(skip_serializing_if = "is_default_target_period")]
    pub target_period: usize,
    /// Episodes their replay keeps (the newest; EPyMARL's `buffer_size`).
    #[serde(skip_serializing_if = "is_default_replay")]
    pub replay_episodes: usize,
    /// Width of QMIX's mixing layer (EPyMARL's `mixing_embed_dim`).
    #[serde(skip_serializing_if = "is_default_mixer_embed")]
    pub mixer_embed: usize,
    /// Hidden width of QMIX's hypernetworks (EPyMARL's `hypernet_embed`).
    #[serde(skip_serializing_if = "is_default_hypernet_embed")]
    pub hypernet_embed: usize,
    /// Per-module settings over the ones above (`[training.modules.mappo]`, ...): each
    /// method's own operating point, as `tune` writes it.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub modules: BTreeMap<CreditKind, ModuleSettings>,
}

// Keys added after sweeps were recorded are left out of the serialised table at their
// defaults, so a sweep CSV's settings fingerprint (`jobs::sweep_csv::RunsOf`) stays the same.
const DEFAULT_PPO_EPOCHS: usize = 4;
const DEFAULT_CLIP: f64 = 0.2;
fn is_default_critic_steps(v: &usize) -> bool {
    *v == crate::credit::critic::CRITIC_STEPS
}
fn is_default_ppo_epochs(v: &usize) -> bool {
    *v == DEFAULT_PPO_EPOCHS
}
fn is_default_clip(v: &f64) -> bool {
    *v == DEFAULT_CLIP
}
const DEFAULT_EPSILON_START: f64 = 1.0;
const DEFAULT_EPSILON_FINISH: f64 = 0.05;
const DEFAULT_ANNEAL: usize = 20;
const DEFAULT_TARGET_PERIOD: usize = 5;
const DEFAULT_REPLAY: usize = 200;
const DEFAULT_MIXER_EMBED: usize = 32;
const DEFAULT_HYPERNET_EMBED: usize = 64;
fn is_default_epsilon_start(v: &f64) -> bool {
    *v == DEFAULT_EPSILON_START
}
fn is_default_epsilon_finish(v: &f64) -> bool {
    *v == DEFAULT_EPSILON_FINISH
}
fn is_default_anneal(v: &usize) -> bool {
    *v == DEFAULT_ANNEAL
}
fn is_default_target_period(v: &usize) -> bool {
    *v == DEFAULT_TARGET_PERIOD
}
fn is_default_replay(v: &usize) -> bool {
    *v == DEFAULT_REPLAY
}
fn is_default_mixer_embed(v: &usize) -> bool {
    *v == DEFAULT_MIXER_EMBED
}
fn is_default_hypernet_embed(v: &usize) -> bool {
    *v == DEFAULT_HYPERNET_EMBED
}

impl Default for TrainingConfig {
    fn default() -> Self {
        Self {
            credit: vec![CreditKind::Shared, CreditKind::Coma],
            episodes: 200,
            batch_episodes: 8,
            lr_actor: 5e-3,
            lr_critic: 5e-4,
            entropy: 0.01,
            gamma: 0.99,
            lambda: 0.8,
            grad_clip: 10.0,
            critic_hidden: 64,
            critic_heads: CriticHeads::Shared,
            critic_steps: crate::credit::critic::CRITIC_STEPS,
            actor_hidden: 0,
            share_actor: false,
            difference_horizon_s: None,
            counterfactual_scope: CounterfactualScope::Fleet,
            eval_episodes: 4,
            ppo_epochs: DEFAULT_PPO_EPOCHS,
            ppo_clip: DEFAULT_CLIP,
            value_clip: DEFAULT_CLIP,
            epsilon_start: DEFAULT_EPSILON_START,
            epsilon_finish: DEFAULT_EPSILON_FINISH,
            epsilon_anneal_episodes: DEFAULT_ANNEAL,
            target_period: DEFAULT_TARGET_PERIOD,
            replay_episodes: DEFAULT_REPLAY,
            mixer_embed: DEFAULT_MIXER_EMBED,
            hypernet_embed: DEFAULT_HYPERNET_EMBED,
            modules: BTreeMap::new(),
        }
    }
}

/// One module's own learner settings (`[training.modules.NAME]`, e.g. what `tune` chose):
/// each key present replaces `[training]`'s for that module only. The budget (`episodes`),
/// the return (`gamma`, `difference_horizon_s`), the actors (`actor_hidden`, `share_actor`)
/// and the evaluation stay the experiment's, the same for every module.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ModuleSettings {
    /// Episodes rolled out per update.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub batch_episodes: Option<usize>,
    /// Adam learning rate of the actors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lr_actor: Option<f64>,
    /// Adam learning rate of the critics (and of the value-decomposition networks).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lr_critic: Option<f64>,
    /// Weight of the entropy bonus.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub entropy: Option<f64>,
    /// TD(lambda) mixing parameter.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lambda: Option<f64>,
    /// Largest gradient norm of a step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grad_clip: Option<f64>,
    /// Hidden width of the critics.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub critic_hidden: Option<usize>,
    /// Output heads of COMA's critic.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub critic_heads: Option<CriticHeads>,
    /// Adam steps of the critic per update.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub critic_steps: Option<usize>,
    /// PPO's clipped steps per batch.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ppo_epochs: Option<usize>,
    /// PPO's ratio clip.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ppo_clip: Option<f64>,
    /// PPO's value clip.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value_clip: Option<f64>,
    /// Value decomposition's first epsilon.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epsilon_start: Option<f64>,
    /// Value decomposition's last epsilon.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epsilon_finish: Option<f64>,
    /// Value decomposition's anneal, in episodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epsilon_anneal_episodes: Option<usize>,
    /// Updates between target-network copies.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_period: Option<usize>,
    /// Episodes the replay keeps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay_episodes: Option<usize>,
    /// QMIX's mixing width.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mixer_embed: Option<usize>,
    /// QMIX's hypernetwork width.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hypernet_embed: Option<usize>,
}

impl ModuleSettings {
    /// `base` with every key this table sets replaced.
    pub fn apply(&self, base: &TrainingConfig) -> TrainingConfig {
        let mut t = base.clone();
        t.modules.clear();
        if let Some(v) = self.batch_episodes {
            t.batch_episodes = v;
        }
        if let Some(v) = self.lr_actor {
            t.lr_actor = v;
        }
        if let Some(v) = self.lr_critic {
            t.lr_critic = v;
        }
        if let Some(v) = self.entropy {
            t.entropy = v;
        }
        if let Some(v) = self.lambda {
            t.lambda = v;
        }
        if let Some(v) = self.grad_clip {
            t.grad_clip = v;
        }
        if let Some(v) = self.critic_hidden {
            t.critic_hidden = v;
        }
        if let Some(v) = self.critic_heads {
            t.critic_heads = v;
        }
        if let Some(v) = self.critic_steps {
            t.critic_steps = v;
        }
        if let Some(v) = self.ppo_epochs {
            t.ppo_epochs = v;
        }
        if let Some(v) = self.ppo_clip {
            t.ppo_clip = v;
        }
        if let Some(v) = self.value_clip {
            t.value_clip = v;
        }
        if let Some(v) = self.epsilon_start {
            t.epsilon_start = v;
        }
        if let Some(v) = self.epsilon_finish {
            t.epsilon_finish = v;
        }
        if let Some(v) = self.epsilon_anneal_episodes {
            t.epsilon_anneal_episodes = v;
        }
        if let Some(v) = self.target_period {
            t.target_period = v;
        }
        if let Some(v) = self.replay_episodes {
            t.replay_episodes = v;
        }
        if let Some(v) = self.mixer_embed {
            t.mixer_embed = v;
        }
        if let Some(v) = self.hypernet_embed {
            t.hypernet_embed = v;
        }
        t
    }
}

/// Which robots the freeloader detector flags (see `detect`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DetectorRule {
    /// Idle while work waits, and idling that costs the team: made to take every order
    /// offered, the robot adds to the team's return (its contribution against its teammates
    /// as they are); with `contribution_threshold`, also a knockout marginal below it. Where
    /// the knockout marginals are not measured, the idle rule is applied.
    Contribution,
    /// Idle more than `idle_threshold` of the time orders wait, whatever the robot adds.
    Idle,
}

impl DetectorRule {
    /// The rule's name in experiment files and reports.
    pub fn name(self) -> &'static str {
        match self {
            DetectorRule::Contribution => "contribution",
            DetectorRule::Idle => "idle",
        }
    }
}

/// The freeloader detector.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorConfig {
    /// The rule: `contribution` (default) or `idle`.
    pub rule: DetectorRule,
    /// A robot is idle when idle for more than this fraction of the time orders were pending.
    pub idle_threshold: f64,
    /// Under the contribution rule, and only when given: a freeloader's knockout marginal
    /// (team return per episode as is, minus with it parked all episode) is also below this,
    /// in the reward's units (1 is one order's value in every bundled scenario).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contribution_threshold: Option<f64>,
    /// Which robots get knockout episodes: `all` (the default) or `candidates`, the idle
    /// robots only (the only ones the rule can flag, so the same freeloaders at a cost that
    /// follows the idle robots, not the fleet; the others' knockout marginals go unmeasured).
    #[serde(skip_serializing_if = "Knockouts::is_all")]
    pub knockouts: Knockouts,
    /// What the knockout and forced-work episodes simulate: `fleet` (the default), or `zone`,
    /// the robot's home zone alone, measured against that zone alone as is
    /// ([`CounterfactualScope`]): a cost per episode that follows the zone, not the fleet.
    #[serde(skip_serializing_if = "CounterfactualScope::is_fleet")]
    pub scope: CounterfactualScope,
}

/// Which robots the detector knocks out (`[detector] knockouts`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Knockouts {
    /// Every robot: every knockout marginal measured.
    #[default]
    All,
    /// The idle robots only.
    Candidates,
}

impl Knockouts {
    /// Whether every robot is knocked out.
    pub fn is_all(&self) -> bool {
        *self == Knockouts::All
    }
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            rule: DetectorRule::Contribution,
            idle_threshold: 0.1,
            contribution_threshold: None,
            knockouts: Knockouts::All,
            scope: CounterfactualScope::Fleet,
        }
    }
}

impl TrainingConfig {
    /// The settings module `kind` trains with: these, with its `[training.modules]` table's
    /// keys in place of theirs.
    pub fn for_module(&self, kind: CreditKind) -> TrainingConfig {
        match self.modules.get(&kind) {
            Some(own) => own.apply(self),
            None => {
                let mut t = self.clone();
                t.modules.clear();
                t
            }
        }
    }

    /// Checks every value against its bound (see [`crate::scenario::limits`]), and every
    /// module's own settings likewise (an error names the module's table).
    pub fn validate(&self) -> Result<(), RangeViolation> {
        self.validate_own()?;
        for (&kind, own) in &self.modules {
            own.apply(self).validate_own().map_err(|v| RangeViolation {
                message: format!("{} (in [training.modules.{kind}])", v.message),
                ..v
            })?;
        }
        Ok(())
    }

    fn validate_own(&self) -> Result<(), RangeViolation> {
        distinct("training.credit", &self.credit)?;
        count("training.episodes", self.episodes, 1, MAX_TRAINING_EPISODES)?;
        count(
            "training.batch_episodes",
            self.batch_episodes,
            1,
            MAX_BATCH_EPISODES,
        )?;
        count(
            "training.eval_episodes",
            self.eval_episodes,
            1,
            MAX_EVAL_EPISODES,
        )?;
        count("training.critic_hidden", self.critic_hidden, 1, MAX_HIDDEN)?;
        count(
            "training.critic_steps",
            self.critic_steps,
            1,
            MAX_CRITIC_STEPS,
        )?;
        count("training.actor_hidden", self.actor_hidden, 0, MAX_HIDDEN)?;
        real(
            "training.lr_actor",
            self.lr_actor,
            0.0,
            MAX_LEARNING_RATE,
            true,
        )?;
        real(
            "training.lr_critic",
            self.lr_critic,
            0.0,
            MAX_LEARNING_RATE,
            true,
        )?;
        real("training.entropy", self.entropy, 0.0, MAX_ENTROPY, false)?;
        real("training.gamma", self.gamma, 0.0, 1.0, false)?;
        real("training.lambda", self.lambda, 0.0, 1.0, false)?;
        real(
            "training.grad_clip",
            self.grad_clip,
            0.0,
            MAX_GRAD_CLIP,
            true,
        )?;
        count("training.ppo_epochs", self.ppo_epochs, 1, MAX_PPO_EPOCHS)?;
        real("training.ppo_clip", self.ppo_clip, 0.0, 1.0, true)?;
        real(
            "training.value_clip",
            self.value_clip,
            0.0,
            MAX_MAGNITUDE,
            false,
        )?;
        real(
            "training.epsilon_start",
            self.epsilon_start,
            0.0,
            1.0,
            false,
        )?;
        real(
            "training.epsilon_finish",
            self.epsilon_finish,
            0.0,
            1.0,
            false,
        )?;
        count(
            "training.epsilon_anneal_episodes",
            self.epsilon_anneal_episodes,
            0,
            MAX_TRAINING_EPISODES,
        )?;
        count(
            "training.target_period",
            self.target_period,
            1,
            MAX_TRAINING_EPISODES,
        )?;
        count(
            "training.replay_episodes",
            self.replay_episodes,
            1,
            MAX_TRAINING_EPISODES,
        )?;
        count("training.mixer_embed", self.mixer_embed, 1, MAX_HIDDEN)?;
        count(
            "training.hypernet_embed",
            self.hypernet_embed,
            1,
            MAX_HIDDEN,
        )?;
        // Clamped to one episode where it is used.
        match self.difference_horizon_s {
            Some(h) => positive("training.difference_horizon_s", h),
            None => Ok(()),
        }
    }
}
