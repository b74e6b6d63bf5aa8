//! On-policy experience: whole episodes recorded decision by decision (an [`Observer`] of the
//! episode loop), rolled out in parallel.

use super::episode::{Observer, Rollout};
use crate::env::{ActionMask, MultiAgentEnv, Transition};
use crate::policy::{ActorFleet, Decision};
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
    /// `len x n_agents x obs_dim`: every agent's observation before each decision (the one
    /// an agent chose from, where it chose).
    pub obs: Vec<f32>,
    /// `(len + 1) x state_dim`: the state before each decision, and the final state.
    pub states: Vec<f32>,
    /// `len x n_agents`.
    pub actions: Vec<usize>,
    /// `len x n_agents`: every agent's available actions at each decision.
    pub masks: Vec<ActionMask>,
    /// `len x n_agents x n_actions`: the behaviour policy's probabilities.
    pub probs: Vec<f32>,
    /// The shared team reward of each decision.
    pub rewards: Vec<f64>,
    /// `len x neighbourhoods`: each neighbourhood's part of each decision's reward, where the
    /// environment has more than one and splits the reward between them
    /// ([`MultiAgentEnv::neighbourhood_earnings`]); empty elsewhere.
    pub zone_rewards: Vec<f64>,
    /// The environment before each decision's actions, where a module asked for snapshots
    /// and some agent had a choice; `None` elsewhere.
    pub snapshots: Vec<Option<E>>,
    /// The environment at the end of the episode.
    pub final_env: E,
}

/// A batch of episodes and the dimensions needed to read them.
pub struct Batch<E> {
    /// The recorded episodes.
    pub episodes: Vec<Episode<E>>,
    /// Agents per episode.
    pub n_agents: usize,
    /// Actions per agent.
    pub n_actions: usize,
    /// Length of one agent's observation.
    pub obs_dim: usize,
    /// Length of the global state.
    pub state_dim: usize,
}

impl<E> Batch<E> {
    /// A batch of `episodes` of environments shaped like `env`.
    pub fn new(env: &E, episodes: Vec<Episode<E>>) -> Batch<E>
    where
        E: MultiAgentEnv,
    {
        Batch {
            episodes,
            n_agents: env.n_agents(),
            n_actions: env.n_actions(),
            obs_dim: env.obs_dim(),
            state_dim: env.state_dim(),
        }
    }

    /// Agent `agent`'s observation before decision `t` of episode `e`.
    pub fn obs(&self, e: usize, t: usize, agent: usize) -> &[f32] {
        let start = (t * self.n_agents + agent) * self.obs_dim;
        &self.episodes[e].obs[start..start + self.obs_dim]
    }

    /// The global state before decision `t` of episode `e` (`t = len`: the final state).
    pub fn state(&self, e: usize, t: usize) -> &[f32] {
        &self.episodes[e].states[t * self.state_dim..(t + 1) * self.state_dim]
    }

    /// The action agent `agent` took at decision `t` of episode `e`.
    pub fn action(&self, e: usize, t: usize, agent: usize) -> usize {
        self.episodes[e].actions[t * self.n_agents + agent]
    }

    /// Agent `agent`'s available actions at decision `t` of episode `e`.
    pub fn mask(&self, e: usize, t: usize, agent: usize) -> ActionMask {
        self.episodes[e].masks[t * self.n_agents + agent]
    }

    /// Agent `agent`'s behaviour probabilities over every action at decision `t` of episode `e`.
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

    /// Neighbourhood `n`'s part of each decision's reward in episode `e`, where the episode
    /// recorded the split ([`Episode::zone_rewards`]).
    pub fn zone_rewards(&self, e: usize, n: usize) -> Option<Vec<f64>> {
        let ep = &self.episodes[e];
        if ep.zone_rewards.is_empty() || ep.len == 0 {
            return None;
        }
        let zones = ep.zone_rewards.len() / ep.len;
        (n < zones).then(|| {
            (0..ep.len)
                .map(|t| ep.zone_rewards[t * zones + n])
                .collect()
        })
    }

    /// Number of (decision, agent) pairs where the agent had a real choice.
    pub fn choice_count(&self) -> usize {
        self.episodes
            .iter()
            .map(|ep| ep.masks.iter().filter(|m| m.is_choice()).count())
            .sum()
    }
}

/// Records an episode decision by decision for the learner.
pub struct EpisodeRecorder<E> {
    episode: Episode<E>,
    keep_snapshots: bool,
    state: Vec<f32>,
    /// Each neighbourhood's earnings before the current decision and after its step, where
    /// the environment splits its reward between more than one; empty elsewhere.
    earned_before: Vec<f64>,
    earned_after: Vec<f64>,
    /// The observations of the agents without a choice at the current decision (the policy
    /// writes only the choosers').
    forced_obs: Vec<f32>,
}

impl<E: MultiAgentEnv> EpisodeRecorder<E> {
    /// A recorder for the episode of world seed `seed` and dice `sample_seed` of `env`;
    /// `keep_snapshots` keeps the environment before every decision where some agent chose.
    pub fn new(env: &E, seed: u64, sample_seed: u64, keep_snapshots: bool) -> Self {
        let mut earned = vec![0.0; env.neighbourhoods()];
        if earned.len() < 2 || !env.neighbourhood_earnings(&mut earned) {
            earned.clear();
        }
        Self {
            episode: Episode {
                seed,
                sample_seed,
                len: 0,
                obs: Vec::new(),
                states: Vec::new(),
                actions: Vec::new(),
                masks: Vec::new(),
                probs: Vec::new(),
                rewards: Vec::new(),
                zone_rewards: Vec::new(),
                snapshots: Vec::new(),
                final_env: env.clone(),
            },
            keep_snapshots,
            state: vec![0.0; env.state_dim()],
            earned_after: earned.clone(),
            earned_before: earned,
            forced_obs: vec![0.0; env.n_agents() * env.obs_dim()],
        }
    }

    /// The recorded episode (whole, when the loop ran to the episode's end).
    pub fn finish(self) -> Episode<E> {
        self.episode
    }
}

impl<E: MultiAgentEnv> Observer<E> for EpisodeRecorder<E> {
    fn wants_detail(&self) -> bool {
        true
    }

    fn before_decision(&mut self, env: &E, decision: &Decision) {
        env.global_state(&mut self.state);
        self.episode.states.extend_from_slice(&self.state);
        if !self.earned_before.is_empty() {
            env.neighbourhood_earnings(&mut self.earned_before);
        }
        let d = env.obs_dim();
        for (i, mask) in decision.masks.iter().enumerate() {
            if !mask.is_choice() {
                env.observe(i, &mut self.forced_obs[i * d..(i + 1) * d]);
            }
        }
        let any_choice = decision.masks.iter().any(|m| m.is_choice());
        self.episode
            .snapshots
            .push((self.keep_snapshots && any_choice).then(|| env.clone()));
    }

    fn after_step(&mut self, env: &E, decision: &Decision, t: &Transition, _: &[E::Event]) {
        let ep = &mut self.episode;
        let detail = decision
            .detail
            .as_ref()
            .expect("the recorder asks the policy for its detail");
        let start = ep.obs.len();
        ep.obs.extend_from_slice(&detail.obs);
        let d = self.forced_obs.len() / decision.masks.len().max(1);
        for (i, mask) in decision.masks.iter().enumerate() {
            if !mask.is_choice() {
                ep.obs[start + i * d..start + (i + 1) * d]
                    .copy_from_slice(&self.forced_obs[i * d..(i + 1) * d]);
            }
        }
        ep.probs.extend_from_slice(&detail.probs);
        ep.actions.extend_from_slice(&decision.actions);
        ep.masks.extend_from_slice(&decision.masks);
        ep.rewards.push(t.reward);
        if !self.earned_after.is_empty() {
            env.neighbourhood_earnings(&mut self.earned_after);
            let parts = self.earned_after.iter().zip(&self.earned_before);
            ep.zone_rewards
                .extend(parts.map(|(after, before)| after - before));
        }
        ep.len += 1;
        if env.is_done() {
            // The final state, for bootstrapping critics, and the environment at the end.
            env.global_state(&mut self.state);
            ep.states.extend_from_slice(&self.state);
            ep.final_env = env.clone();
        }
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
    let mut recorder = EpisodeRecorder::new(template, seed, sample_seed, keep_snapshots);
    Rollout::new(fleet, sample_seed).run(&mut env, &mut recorder);
    recorder.finish()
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
    Batch::new(template, episodes)
}
