//! Credit modules: each turns the one shared team reward of a batch into a per-robot,
//! per-decision advantage for the actor update. A module owns its critic, if it has one.
//!
//! Adding a module is one file implementing [`CreditModule`] and one variant of
//! [`CreditKind`]; the compiler then asks for its arm in [`build`] and wherever else a module
//! must be known. The learner does not change. A module that uses a ground truth as its
//! advantage is a variant of [`ground_truth::Truth`] instead, served by [`Resimulated`].

mod coma;
pub mod critic;
pub mod ground_truth;
mod ppo;
mod resimulated;
mod shapley_q;
mod shared;
mod value;
mod zones;

pub use crate::scenario::{CreditKind, CriticHeads};
pub use coma::Coma;
pub use ppo::{Ppo, semi_markov_returns};
pub use resimulated::Resimulated;
pub use shapley_q::ShapleyQ;
pub use shared::Shared;
pub use value::{Mixer, ValueDecomposition};

use ground_truth::Truth;

use crate::env::MultiAgentEnv;
use crate::policy::{ActorFleet, PolicyHead};
use crate::rollout::Batch;
use crate::scenario::CounterfactualScope;

/// What a module may need besides the batch.
pub struct CreditContext<'a> {
    /// The policies that collected the batch (the difference reward re-simulates with them).
    pub fleet: &'a ActorFleet,
    /// Discount factor per decision.
    pub gamma: f64,
    /// TD(lambda) mixing parameter for bootstrapped returns.
    pub lambda: f64,
    /// The difference reward's re-simulation horizon, in decisions.
    pub horizon: usize,
    /// What the re-simulating modules' branches simulate.
    pub scope: CounterfactualScope,
    /// Index of the update, for seeding a module's own minibatch order.
    pub update: usize,
    /// Whether the module may fit its critic on this batch (false: read the signal only,
    /// e.g. for a recording after training).
    pub fit_critic: bool,
}

/// A credit signal could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CreditError {
    /// A return, target, loss or advantage came out NaN or infinite.
    #[error("{what} is not finite")]
    NonFinite {
        /// What was not finite.
        what: String,
    },
    /// The module cannot work with this environment's shape.
    #[error("{what}")]
    Unsupported {
        /// What the module needs and the environment lacks.
        what: String,
    },
}

/// Per-robot advantages: `advantages[e][t * n_agents + i]`, zero where robot i had no choice.
pub type Advantages = Vec<Vec<f32>>;

/// What a module re-simulated beyond the episodes it was given: counterfactual branches and
/// the decisions they ran (cumulative over its calls).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Simulated {
    /// Counterfactual branches simulated.
    pub branches: u64,
    /// Decisions run in those branches.
    pub decisions: u64,
}

impl Simulated {
    /// Adds `other`'s counts to these.
    pub fn add(&mut self, other: Simulated) {
        self.branches += other.branches;
        self.decisions += other.decisions;
    }
}

/// A way of assigning the team's credit to its members.
pub trait CreditModule<E: MultiAgentEnv>: Send {
    /// Which module this is.
    fn kind(&self) -> CreditKind;

    /// Whether episodes must carry environment snapshots (modules that re-simulate).
    fn needs_snapshots(&self) -> bool {
        false
    }

    /// Whether the module has a critic that learns from the batches it is given.
    fn has_critic(&self) -> bool {
        false
    }

    /// Branches and decisions re-simulated so far (zero for modules that do not).
    fn simulated(&self) -> Simulated {
        Simulated::default()
    }

    /// The critic's Q of every action of `agent` at decision `t` of episode `e` of `batch`,
    /// the other agents' actions as taken (modules with an action-value critic; a diagnostic,
    /// for logging what the critic believes).
    fn critic_q(&self, _batch: &Batch<E>, _e: usize, _t: usize, _agent: usize) -> Option<Vec<f32>> {
        None
    }

    /// Per hidden layer of the critic, the units alive (positive) on some input the critic
    /// reads from `batch` (a diagnostic, as `critic_q`; modules with an MLP critic).
    fn critic_live_units(&self, _batch: &Batch<E>) -> Option<Vec<usize>> {
        None
    }

    /// How the actors' nets become their policy after `episodes` training episodes, or for
    /// evaluation (`None`). `None` back: their softmax (every policy-gradient module); the
    /// value-decomposition modules read the nets as Q values, epsilon-greedy in training and
    /// greedy in evaluation.
    fn policy_head(&self, _episodes: Option<usize>) -> Option<PolicyHead> {
        None
    }

    /// Value-decomposition modules learn the actors' nets themselves, as per-robot Q
    /// functions under their mixer: this stores the batch in their replay, takes their steps
    /// and returns the mean TD loss. `None` (every other module): the learner steps the
    /// actors on [`CreditModule::advantages`].
    /// `gamma` discounts per decision; `update` indexes the update (seeding the minibatches).
    fn learn_actors(
        &mut self,
        _fleet: &mut ActorFleet,
        _batch: &Batch<E>,
        _gamma: f64,
        _update: usize,
    ) -> Option<Result<f64, CreditError>> {
        None
    }

    /// Trains the module's critic on the batch (if it has one and `ctx.fit_critic`) and
    /// returns the advantages.
    fn advantages(
        &mut self,
        batch: &Batch<E>,
        ctx: &CreditContext,
    ) -> Result<Advantages, CreditError>;
}

/// Hyperparameters a module's critic takes from the `[training]` table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CriticSettings {
    /// Units in each of the critic's two hidden layers.
    pub hidden: usize,
    /// Adam steps of the critic per update, each on a minibatch of
    /// [`critic::MINIBATCH`] samples (`training.critic_steps`; the default
    /// [`critic::CRITIC_STEPS`]): the critic budget, the same for every module.
    pub steps: usize,
    /// Output heads of COMA's Q (shared's V has one output whatever this says).
    pub heads: CriticHeads,
    /// The critic's Adam learning rate.
    pub lr: f64,
    /// Largest gradient norm of a critic step; larger gradients are scaled down to it.
    pub grad_clip: f64,
    /// The PPO modules' value clip, in the critic's standardised units (0: none; the other
    /// modules' critics do not clip).
    pub value_clip: f64,
    /// The value-decomposition modules' exploration, targets, replay and mixer.
    pub q: QSettings,
    /// Seed of the critic's initial weights and minibatch order.
    pub seed: u64,
}

/// What the value-decomposition modules (`vdn`, `qmix`) take from `[training]` besides the
/// critic's settings (their networks learn at `lr` with the critics' step budget).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QSettings {
    /// Exploration at the start of training.
    pub epsilon_start: f64,
    /// Exploration once annealed.
    pub epsilon_finish: f64,
    /// Training episodes of the linear anneal.
    pub anneal_episodes: usize,
    /// Updates between target-network copies.
    pub target_period: usize,
    /// Episodes the replay keeps.
    pub replay_episodes: usize,
    /// QMIX's mixing width.
    pub mixer_embed: usize,
    /// QMIX's hypernetworks' hidden width.
    pub hypernet_embed: usize,
}

impl QSettings {
    /// The settings of a `[training]` table.
    pub fn new(t: &crate::experiment::TrainingConfig) -> QSettings {
        QSettings {
            epsilon_start: t.epsilon_start,
            epsilon_finish: t.epsilon_finish,
            anneal_episodes: t.epsilon_anneal_episodes,
            target_period: t.target_period,
            replay_episodes: t.replay_episodes,
            mixer_embed: t.mixer_embed,
            hypernet_embed: t.hypernet_embed,
        }
    }

    /// Epsilon after `episodes` training episodes: linear from start to finish over the anneal.
    pub fn epsilon(&self, episodes: usize) -> f64 {
        let f = match self.anneal_episodes {
            0 => 1.0,
            a => (episodes as f64 / a as f64).min(1.0),
        };
        self.epsilon_start + f * (self.epsilon_finish - self.epsilon_start)
    }
}

impl Default for QSettings {
    /// The defaults of `[training]`.
    fn default() -> Self {
        QSettings::new(&crate::experiment::TrainingConfig::default())
    }
}

/// Builds the module `kind` for environments shaped like `env`.
pub fn build<E: MultiAgentEnv + 'static>(
    kind: CreditKind,
    env: &E,
    critic: CriticSettings,
) -> Box<dyn CreditModule<E>> {
    match kind {
        CreditKind::Shared => Box::new(Shared::new(env, critic, false)),
        CreditKind::SharedTd => Box::new(Shared::new(env, critic, true)),
        CreditKind::Difference => Box::new(Resimulated::new(Truth::Difference)),
        CreditKind::Coma => Box::new(Coma::new(env, critic)),
        CreditKind::Aristocrat => Box::new(Resimulated::new(Truth::Aristocrat)),
        CreditKind::Shapley => Box::new(Resimulated::new(Truth::Shapley)),
        CreditKind::Mappo => Box::new(Ppo::new(env, critic, true)),
        CreditKind::Ippo => Box::new(Ppo::new(env, critic, false)),
        CreditKind::Vdn => Box::new(ValueDecomposition::new(env, critic, false)),
        CreditKind::Qmix => Box::new(ValueDecomposition::new(env, critic, true)),
        CreditKind::ShapleyQ => Box::new(ShapleyQ::new(env, critic)),
    }
}
