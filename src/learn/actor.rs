//! Decentralized actors: one masked-softmax policy per robot over its own observation.

use super::mlp::Mlp;
use crate::env::{ActionMask, MultiAgentEnv};
use crate::policy::{FleetPolicy, sample_masked, uniform};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// One robot's policy: logits = net(observation), softmax over the available actions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Actor {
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
pub struct ActorFleet {
    pub actors: Vec<Actor>,
    pub shared: bool,
    pub n_agents: usize,
    pub obs_dim: usize,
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

    pub fn actor(&self, agent: usize) -> &Actor {
        &self.actors[self.actor_index(agent)]
    }

    /// Agent `agent`'s action at decision `step` given its mask, writing its pi into `probs`
    /// and, if it has a choice, its observation into `obs` (else zeros).
    #[allow(clippy::too_many_arguments)]
    fn choose<E: MultiAgentEnv>(
        &self,
        env: &E,
        agent: usize,
        mask: ActionMask,
        step: u32,
        sample_seed: u64,
        logits: &mut Vec<f32>,
        obs: &mut [f32],
        probs: &mut [f32],
    ) -> usize {
        if mask.is_choice() {
            env.observe(agent, obs);
            self.actor(agent).probs(obs, mask, logits, probs);
            sample_masked(probs, mask, uniform(sample_seed, step, agent))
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

    /// Actions for every agent at decision `step` given the agents' masks, also writing each
    /// agent's pi into `probs` (`n_agents x n_actions`) and, for agents with a choice, its
    /// observation into `obs` (zeros for the others).
    #[allow(clippy::too_many_arguments)]
    pub fn act_recording<E: MultiAgentEnv>(
        &self,
        env: &E,
        masks: &[ActionMask],
        step: u32,
        sample_seed: u64,
        actions: &mut Vec<usize>,
        obs: &mut [f32],
        probs: &mut [f32],
    ) {
        actions.clear();
        let mut logits = Vec::with_capacity(self.n_actions);
        for (agent, &mask) in masks.iter().enumerate() {
            let o = &mut obs[agent * self.obs_dim..(agent + 1) * self.obs_dim];
            let p = &mut probs[agent * self.n_actions..(agent + 1) * self.n_actions];
            actions.push(self.choose(env, agent, mask, step, sample_seed, &mut logits, o, p));
        }
    }
}

impl<E: MultiAgentEnv> FleetPolicy<E> for ActorFleet {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn act(&self, env: &E, step: u32, sample_seed: u64, actions: &mut Vec<usize>) {
        // One agent's buffers, reused: this runs at every decision of every re-simulation.
        let (mut logits, mut obs, mut probs) = (
            Vec::new(),
            vec![0.0; self.obs_dim],
            vec![0.0; self.n_actions],
        );
        actions.clear();
        for agent in 0..env.n_agents() {
            let mask = env.available_actions(agent);
            actions.push(self.choose(
                env,
                agent,
                mask,
                step,
                sample_seed,
                &mut logits,
                &mut obs,
                &mut probs,
            ));
        }
    }
}
