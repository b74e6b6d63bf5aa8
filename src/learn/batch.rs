//! On-policy experience: whole episodes recorded decision by decision, rolled out in parallel.

use super::actor::ActorFleet;
use crate::env::{ActionMask, MultiAgentEnv};
use rayon::prelude::*;

/// One recorded episode. Per-decision arrays are flat, decision-major then agent-major.
#[derive(Clone)]
pub struct Episode<E> {
    /// World seed.
    pub seed: u64,
    /// Seed of the policies' dice (see [`crate::policy::uniform`]).
    pub sample_seed: u64,
    /// Decisions taken.
    pub len: usize,
    /// `len x n_agents x obs_dim`.
    pub obs: Vec<f32>,
    /// `(len + 1) x state_dim`: the state before each decision, and the final state.
    pub states: Vec<f32>,
    /// `len x n_agents`.
    pub actions: Vec<usize>,
    pub masks: Vec<ActionMask>,
    /// `len x n_agents x n_actions`: the behaviour policy's probabilities.
    pub probs: Vec<f32>,
    /// The shared team reward of each decision.
    pub rewards: Vec<f64>,
    /// The environment before each decision's actions, where a module asked for snapshots
    /// and some agent had a choice; `None` elsewhere.
    pub snapshots: Vec<Option<E>>,
    /// The environment at the end of the episode.
    pub final_env: E,
}

/// A batch of episodes and the dimensions needed to read them.
pub struct Batch<E> {
    pub episodes: Vec<Episode<E>>,
    pub n_agents: usize,
    pub n_actions: usize,
    pub obs_dim: usize,
    pub state_dim: usize,
}

impl<E> Batch<E> {
    pub fn obs(&self, e: usize, t: usize, agent: usize) -> &[f32] {
        let start = (t * self.n_agents + agent) * self.obs_dim;
        &self.episodes[e].obs[start..start + self.obs_dim]
    }

    pub fn state(&self, e: usize, t: usize) -> &[f32] {
        &self.episodes[e].states[t * self.state_dim..(t + 1) * self.state_dim]
    }

    pub fn action(&self, e: usize, t: usize, agent: usize) -> usize {
        self.episodes[e].actions[t * self.n_agents + agent]
    }

    pub fn mask(&self, e: usize, t: usize, agent: usize) -> ActionMask {
        self.episodes[e].masks[t * self.n_agents + agent]
    }

    pub fn probs(&self, e: usize, t: usize, agent: usize) -> &[f32] {
        let start = (t * self.n_agents + agent) * self.n_actions;
        &self.episodes[e].probs[start..start + self.n_actions]
    }

    /// Every (episode, decision, agent) of the batch.
    pub fn pairs(&self) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
        let n = self.n_agents;
        self.episodes
            .iter()
            .enumerate()
            .flat_map(move |(e, ep)| (0..ep.len).flat_map(move |t| (0..n).map(move |i| (e, t, i))))
    }

    /// The (episode, decision, agent) triples where the agent had a real choice.
    pub fn choices(&self) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
        self.pairs()
            .filter(|&(e, t, i)| self.mask(e, t, i).is_choice())
    }

    /// Number of (decision, agent) pairs where the agent had a real choice.
    pub fn choice_count(&self) -> usize {
        self.episodes
            .iter()
            .map(|ep| ep.masks.iter().filter(|m| m.is_choice()).count())
            .sum()
    }
}

/// Rolls out one episode of `fleet` from `template` reset to `seed`.
pub fn collect_episode<E: MultiAgentEnv>(
    template: &E,
    fleet: &ActorFleet,
    seed: u64,
    sample_seed: u64,
    keep_snapshots: bool,
) -> Episode<E> {
    let mut env = template.clone();
    env.reset(seed);
    let (n, obs_dim, n_actions, state_dim) = (
        env.n_agents(),
        env.obs_dim(),
        env.n_actions(),
        env.state_dim(),
    );
    let mut ep = Episode {
        seed,
        sample_seed,
        len: 0,
        obs: Vec::new(),
        states: Vec::new(),
        actions: Vec::new(),
        masks: Vec::new(),
        probs: Vec::new(),
        rewards: Vec::new(),
        snapshots: Vec::new(),
        final_env: template.clone(),
    };
    let mut actions = Vec::with_capacity(n);
    let mut events = Vec::new();
    let (mut obs, mut probs, mut state) = (
        vec![0.0; n * obs_dim],
        vec![0.0; n * n_actions],
        vec![0.0; state_dim],
    );
    let mut step = 0u32;
    while !env.is_done() {
        env.global_state(&mut state);
        ep.states.extend_from_slice(&state);
        let masks: Vec<ActionMask> = (0..n).map(|i| env.available_actions(i)).collect();
        let any_choice = masks.iter().any(|m| m.is_choice());
        ep.snapshots
            .push((keep_snapshots && any_choice).then(|| env.clone()));
        fleet.act_recording(
            &env,
            &masks,
            step,
            sample_seed,
            &mut actions,
            &mut obs,
            &mut probs,
        );
        ep.obs.extend_from_slice(&obs);
        ep.probs.extend_from_slice(&probs);
        ep.actions.extend_from_slice(&actions);
        ep.masks.extend_from_slice(&masks);
        events.clear();
        let t = env
            .step(&actions, &mut events)
            .expect("actors sample only available actions");
        ep.rewards.push(t.reward);
        step += 1;
    }
    env.global_state(&mut state);
    ep.states.extend_from_slice(&state);
    ep.len = step as usize;
    ep.final_env = env;
    ep
}

/// Rolls out one episode per seed in parallel; the result is in seed order whatever the
/// thread count.
pub fn collect_batch<E: MultiAgentEnv>(
    template: &E,
    fleet: &ActorFleet,
    seeds: &[(u64, u64)],
    keep_snapshots: bool,
) -> Batch<E> {
    let episodes = seeds
        .par_iter()
        .map(|&(seed, dice)| collect_episode(template, fleet, seed, dice, keep_snapshots))
        .collect();
    Batch {
        episodes,
        n_agents: template.n_agents(),
        n_actions: template.n_actions(),
        obs_dim: template.obs_dim(),
        state_dim: template.state_dim(),
    }
}
