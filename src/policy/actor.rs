//! Decentralized actors: one policy per robot over its own observation, a masked softmax of
//! the net's outputs (the policy-gradient modules) or epsilon-greedy on them read as Q values
//! (the value-decomposition modules, `vdn` and `qmix`).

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

/// How a fleet reads its nets' outputs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum PolicyHead {
    /// The outputs are logits: pi = softmax over the available actions.
    #[default]
    Softmax,
    /// The outputs are Q values: the best available action (ties to the lowest index) with
    /// probability 1 - epsilon, and epsilon spread evenly over the available actions.
    Greedy {
        /// The exploration probability (0 when a trained fleet is evaluated).
        epsilon: f32,
    },
}

impl PolicyHead {
    fn is_softmax(&self) -> bool {
        *self == PolicyHead::Softmax
    }

    /// Writes the policy of net outputs `outputs` over the actions in `mask` into `probs`.
    pub fn probs(self, outputs: &[f32], mask: ActionMask, probs: &mut [f32]) {
        match self {
            PolicyHead::Softmax => masked_softmax(outputs, mask, probs),
            PolicyHead::Greedy { epsilon } => {
                let best = greedy(outputs, mask);
                let spread = epsilon / mask.count() as f32;
                for (a, p) in probs.iter_mut().enumerate() {
                    *p = match mask.contains(a) {
                        true => spread + (a == best) as u8 as f32 * (1.0 - epsilon),
                        false => 0.0,
                    };
                }
            }
        }
    }
}

/// The available action with the largest value (ties to the lowest index).
pub fn greedy(values: &[f32], mask: ActionMask) -> usize {
    let mut best = mask.iter().next().expect("a mask is never empty");
    for a in mask.iter() {
        if values[a] > values[best] {
            best = a;
        }
    }
    best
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
    /// How the nets' outputs become a policy (absent in a stored fleet: softmax).
    #[serde(default, skip_serializing_if = "PolicyHead::is_softmax")]
    pub head: PolicyHead,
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
            head: PolicyHead::Softmax,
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

    /// Writes agent `agent`'s policy at observation `obs` into `probs`, as the fleet's head
    /// reads its net.
    pub fn probs(
        &self,
        agent: usize,
        obs: &[f32],
        mask: ActionMask,
        outputs: &mut Vec<f32>,
        probs: &mut [f32],
    ) {
        self.actor(agent).net.forward_one(obs, outputs);
        self.head.probs(outputs, mask, probs);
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
            self.probs(agent, obs, mask, logits, probs);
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
