//! Decentralized actors: one masked-softmax policy per robot over its own observation.

use super::{Decision, FleetPolicy, sample_masked};
use crate::env::{ActionMask, MultiAgentEnv};
use crate::nn::Mlp;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// One robot's policy: logits = net(observation), softmax over the available actions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Actor {
    /// Maps an observation to one logit per action.
    pub net: Mlp,
}

impl Actor {
    /// Writes pi(.|obs) into `probs` (zero for unavailable actions).
    pub fn probs(&self, obs: &[f32], mask: ActionMask, logits: &mut Vec<f32>, probs: &mut [f32]) {
        self.net.forward_one(obs, logits);
        masked_softmax(logits, mask, probs);
    }
}

/// Softmax of `logits` over the actions in `mask`; zero elsewhere.
pub fn masked_softmax(logits: &[f32], mask: ActionMask, probs: &mut [f32]) {
    let max = mask
        .iter()
        .map(|a| logits[a])
        .fold(f32::NEG_INFINITY, f32::max);
    let mut sum = 0.0;
    for (a, p) in probs.iter_mut().enumerate() {
        *p = if mask.contains(a) {
            (logits[a] - max).exp()
        } else {
            0.0
        };
        sum += *p;
    }
    probs.iter_mut().for_each(|p| *p /= sum);
}

/// The fleet's actors: one per robot, or one shared by all (`shared`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActorFleet {
    /// The actors: one per robot, or the one shared by all.
    pub actors: Vec<Actor>,
    /// Whether one actor serves every robot.
    pub shared: bool,
    /// Robots in the fleet.
    pub n_agents: usize,
    /// Length of one robot's observation.
    pub obs_dim: usize,
    /// Actions per robot.
    pub n_actions: usize,
    /// Name shown in reports (the credit module that trained it).
    pub name: String,
}

impl ActorFleet {
    /// Fresh actors with zero output weights: every policy starts uniform over its mask.
    /// `hidden = 0` gives linear policies.
    pub fn new<E: MultiAgentEnv>(
        env: &E,
        hidden: usize,
        shared: bool,
        name: &str,
        seed: u64,
    ) -> ActorFleet {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let sizes: Vec<usize> = if hidden == 0 {
            vec![env.obs_dim(), env.n_actions()]
        } else {
            vec![env.obs_dim(), hidden, env.n_actions()]
        };
        let count = if shared { 1 } else { env.n_agents() };
        ActorFleet {
            actors: (0..count)
                .map(|_| Actor {
                    net: Mlp::new(&sizes, 0.0, &mut rng),
                })
                .collect(),
            shared,
            n_agents: env.n_agents(),
            obs_dim: env.obs_dim(),
            n_actions: env.n_actions(),
            name: name.to_string(),
        }
    }

    /// Index into `actors` of agent `agent`'s policy.
    pub fn actor_index(&self, agent: usize) -> usize {
        if self.shared { 0 } else { agent }
    }

    /// Agent `agent`'s policy.
    pub fn actor(&self, agent: usize) -> &Actor {
        &self.actors[self.actor_index(agent)]
    }

    /// Agent `agent`'s action given its mask and dice `u`, writing its pi into `probs` and, if
    /// it has a choice, its observation into `obs` (else zeros).
    #[allow(clippy::too_many_arguments)]
    fn choose<E: MultiAgentEnv>(
        &self,
        env: &E,
        agent: usize,
        mask: ActionMask,
        u: f32,
        logits: &mut Vec<f32>,
        obs: &mut [f32],
        probs: &mut [f32],
    ) -> usize {
        if mask.is_choice() {
            env.observe(agent, obs);
            self.actor(agent).probs(obs, mask, logits, probs);
            sample_masked(probs, mask, u)
        } else {
            // No choice: the observation is not needed (and left zero).
            obs.iter_mut().for_each(|v| *v = 0.0);
            let only = mask.iter().next().expect("a mask is never empty");
            probs
                .iter_mut()
                .enumerate()
                .for_each(|(a, v)| *v = (a == only) as u8 as f32);
            only
        }
    }
}

impl<E: MultiAgentEnv> FleetPolicy<E> for ActorFleet {
    fn name(&self) -> String {
        self.name.clone()
    }

    /// Samples every agent's action; with `decision.detail`, also writes every agent's pi and
    /// observation there.
    fn act(&self, env: &E, decision: &mut Decision) {
        let mut logits = Vec::with_capacity(self.n_actions);
        let (d, a) = (self.obs_dim, self.n_actions);
        match decision.detail.as_mut() {
            Some(detail) => {
                for (agent, &mask) in decision.masks.iter().enumerate() {
                    let u = super::uniform(decision.sample_seed, decision.step, agent);
                    let obs = &mut detail.obs[agent * d..(agent + 1) * d];
                    let probs = &mut detail.probs[agent * a..(agent + 1) * a];
                    let action = self.choose(env, agent, mask, u, &mut logits, obs, probs);
                    decision.actions.push(action);
                }
            }
            None => {
                // One agent's buffers, reused: this runs at every decision of every
                // re-simulation.
                let (mut obs, mut probs) = (vec![0.0; d], vec![0.0; a]);
                for (agent, &mask) in decision.masks.iter().enumerate() {
                    let u = super::uniform(decision.sample_seed, decision.step, agent);
                    let action =
                        self.choose(env, agent, mask, u, &mut logits, &mut obs, &mut probs);
                    decision.actions.push(action);
                }
            }
        }
    }
}
