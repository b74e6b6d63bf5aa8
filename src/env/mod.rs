//! The multi-agent environment interface the learners and credit modules see.
//!
//! Decisions are synchronous: every agent gets an action at every step, drawn from its
//! available actions (a mask, as PyMARL's `avail_actions`). The environment is `Clone`, so a
//! credit module can branch it at any decision and re-simulate a counterfactual.

mod warehouse;

pub use warehouse::{WarehouseAction, WarehouseEnv};

/// The set of actions an agent may take now, as a bit mask over action indices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ActionMask(pub u32);

impl ActionMask {
    /// A mask allowing exactly `action`.
    pub fn only(action: usize) -> Self {
        Self(1 << action)
    }

    /// This mask with `action` also allowed.
    pub fn with(self, action: usize) -> Self {
        Self(self.0 | (1 << action))
    }

    /// Whether `action` is available.
    pub fn contains(self, action: usize) -> bool {
        action < 32 && self.0 & (1 << action) != 0
    }

    /// Number of available actions.
    pub fn count(self) -> usize {
        self.0.count_ones() as usize
    }

    /// Whether the agent has a real choice (more than one action).
    pub fn is_choice(self) -> bool {
        self.count() > 1
    }

    /// Available action indices in increasing order.
    pub fn iter(self) -> impl Iterator<Item = usize> {
        (0..32).filter(move |&a| self.contains(a))
    }
}

/// The result of one synchronous step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// The one shared team reward of this step.
    pub reward: f64,
    /// The episode is over.
    pub done: bool,
}

/// A joint action the environment cannot take.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// The joint action does not have one action per agent.
    #[error("expected {expected} actions (one per agent), got {got}")]
    WrongActionCount {
        /// The number of agents.
        expected: usize,
        /// The number of actions given.
        got: usize,
    },
    /// An agent is given an action its mask does not allow.
    #[error("agent {agent} was given action {action}, which is not available to it")]
    UnavailableAction {
        /// The agent.
        agent: usize,
        /// The action it was given.
        action: usize,
    },
    /// A step is asked for after the episode ended.
    #[error("the episode is over; reset the environment")]
    EpisodeOver,
}

/// A cooperative multi-agent environment with one shared reward.
pub trait MultiAgentEnv: Clone + Send + Sync {
    /// Domain events a step can report (orders completed, robots stranded, ...).
    type Event: Clone + std::fmt::Debug;

    /// Number of agents.
    fn n_agents(&self) -> usize;
    /// Number of actions per agent (mask bits).
    fn n_actions(&self) -> usize;
    /// Length of one agent's observation vector.
    fn obs_dim(&self) -> usize;
    /// Length of the global state vector (for centralized critics).
    fn state_dim(&self) -> usize;
    /// The default action of every counterfactual (the no-op).
    fn noop_action(&self) -> usize;
    /// A human-readable name for an action index.
    fn action_name(&self, action: usize) -> &'static str;

    /// Starts a new episode.
    fn reset(&mut self, seed: u64);
    /// Writes agent `agent`'s observation into `out` (length [`MultiAgentEnv::obs_dim`]),
    /// every feature in [0, 1] (stored fleets are checked against that box).
    fn observe(&self, agent: usize, out: &mut [f32]);
    /// Writes the global state into `out` (length [`MultiAgentEnv::state_dim`]).
    fn global_state(&self, out: &mut [f32]);
    /// The actions agent `agent` may take at this decision.
    fn available_actions(&self, agent: usize) -> ActionMask;
    /// Applies one action per agent and advances to the next decision.
    fn step(
        &mut self,
        actions: &[usize],
        events: &mut Vec<Self::Event>,
    ) -> Result<Transition, EnvError>;
    /// Like [`MultiAgentEnv::step`], calling `on_tick` after every tick of the simulation
    /// inside the step (once, after the step, for environments without ticks).
    fn step_with(
        &mut self,
        actions: &[usize],
        events: &mut Vec<Self::Event>,
        mut on_tick: impl FnMut(&Self),
    ) -> Result<Transition, EnvError>
    where
        Self: Sized,
    {
        let t = self.step(actions, events)?;
        on_tick(self);
        Ok(t)
    }
    /// Whether the episode is over.
    fn is_done(&self) -> bool;

    /// The action of an agent busy with the one it took before (the warehouse's Continue), if
    /// agents can be busy across decisions: any other action is a new one, chosen or forced.
    fn continue_action(&self) -> Option<usize> {
        None
    }
    /// How many neighbourhoods the agents fall into: groups that interact only at their
    /// borders (the warehouse's zones). One by default: every agent with every other.
    fn neighbourhoods(&self) -> usize {
        1
    }
    /// The neighbourhood of agent `agent`, below [`MultiAgentEnv::neighbourhoods`].
    fn neighbourhood(&self, agent: usize) -> usize {
        let _ = agent;
        0
    }
    /// Length of a neighbourhood's state ([`MultiAgentEnv::neighbourhood_state`]) when every
    /// neighbourhood has the same shape (agents, and whatever else its state lists), so that
    /// one network can read any of them; `None` when they differ. By default, with one
    /// neighbourhood, the global state's length.
    fn neighbourhood_state_dim(&self) -> Option<usize> {
        (self.neighbourhoods() == 1).then(|| self.state_dim())
    }
    /// Writes neighbourhood `n`'s part of the global state `state` (as
    /// [`MultiAgentEnv::global_state`] wrote it) into `out` (length
    /// [`MultiAgentEnv::neighbourhood_state_dim`]), in the neighbourhood's own frame, its
    /// agents in increasing order. It reads only what every clone of the environment shares
    /// (its layout and neighbourhoods), so any environment of a batch can answer for any of its
    /// states. By default, with one neighbourhood, the state itself.
    fn neighbourhood_state(&self, state: &[f32], n: usize, out: &mut [f32]) {
        let _ = n;
        out.copy_from_slice(state);
    }
    /// Writes into `out` (length [`MultiAgentEnv::neighbourhoods`]) what each neighbourhood's
    /// agents have earned of the team reward since the episode began, and returns `true`,
    /// where the team reward is a sum of the agents' own parts (the warehouse's: each robot's
    /// deliveries, its energy and its stranding); the parts of a step then sum to its reward.
    /// `false`, and `out` untouched, where it is not: the default.
    fn neighbourhood_earnings(&self, out: &mut [f64]) -> bool {
        let _ = out;
        false
    }
    /// Takes every agent outside neighbourhood `n` out of the environment: they act no
    /// more and earn nothing, so the team reward from here on is the neighbourhood's (for
    /// a counterfactual branch that re-simulates one neighbourhood). A no-op with one
    /// neighbourhood.
    fn keep_neighbourhood(&mut self, n: usize) {
        let _ = n;
    }
}
