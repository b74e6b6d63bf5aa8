//! Fleet policies: anything that picks one action per agent at a decision, and the dice they
//! draw from.
//!
//! Stochastic policies draw their dice from [`uniform`], a pure function of (episode sample
//! seed, decision index, agent). A policy is then a pure function of the environment's state
//! and that index, so re-simulating a branch of an episode replays the same dice: the common
//! random numbers the difference reward and the knockout marginal rely on.

mod actor;
mod scripted;
pub mod store;

pub use actor::{Actor, ActorFleet, PolicyHead, greedy, masked_softmax};
pub use scripted::{ScriptedKind, ScriptedPolicy};

use crate::env::{ActionMask, MultiAgentEnv};

/// One synchronous decision of the fleet, as the episode loop hands it to a policy: the
/// decision index, the dice, every agent's available actions, and the policy's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// Decision index within the episode.
    pub step: u32,
    /// The episode's dice (see [`uniform`]).
    pub sample_seed: u64,
    /// Each agent's available actions.
    pub masks: Vec<ActionMask>,
    /// The policy's answer: one available action per agent.
    pub actions: Vec<usize>,
    /// When present, policies with probabilities also write what a learner records.
    pub detail: Option<PolicyDetail>,
}

/// What a learned policy computed for a decision: a training batch records it.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyDetail {
    /// `n_agents x n_actions`: each agent's pi (one-hot where it had no choice).
    pub probs: Vec<f32>,
    /// `n_agents x obs_dim`: the observation each agent chose from (zeros where it had no
    /// choice).
    pub obs: Vec<f32>,
}

impl Decision {
    /// A decision buffer for episodes whose dice are `sample_seed`; `detail` asks policies for
    /// their probabilities and observations.
    pub fn new<E: MultiAgentEnv>(env: &E, sample_seed: u64, detail: bool) -> Decision {
        let n = env.n_agents();
        Decision {
            step: 0,
            sample_seed,
            masks: Vec::with_capacity(n),
            actions: Vec::with_capacity(n),
            detail: detail.then(|| PolicyDetail {
                probs: vec![0.0; n * env.n_actions()],
                obs: vec![0.0; n * env.obs_dim()],
            }),
        }
    }

    /// Sets the decision index and reads every agent's mask from `env`.
    pub fn begin<E: MultiAgentEnv>(&mut self, env: &E, step: u32) {
        self.step = step;
        self.masks.clear();
        self.masks
            .extend((0..env.n_agents()).map(|i| env.available_actions(i)));
        self.actions.clear();
    }

    /// The dice of `agent` at this decision.
    pub fn uniform(&self, agent: usize) -> f32 {
        uniform(self.sample_seed, self.step, agent)
    }
}

/// A policy for the whole fleet.
pub trait FleetPolicy<E: MultiAgentEnv>: Sync {
    /// A name for reports.
    fn name(&self) -> String;
    /// Pushes one available action per agent onto `decision.actions` (empty on entry), given
    /// `decision.masks`.
    fn act(&self, env: &E, decision: &mut Decision);
}

/// The seed of a policy's own dice for the episode of world seed `seed` (kept apart from the
/// world's order stream).
pub fn sample_seed(seed: u64) -> u64 {
    seed ^ 0x9E37_79B9_7F4A_7C15
}

/// A uniform number in [0, 1) for (seed, decision, agent): SplitMix64 of the three.
pub fn uniform(sample_seed: u64, step: u32, agent: usize) -> f32 {
    let mut z = sample_seed
        .wrapping_add((step as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add((agent as u64 + 1).wrapping_mul(0xD1B5_4A32_D192_ED03));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 40) as f32 / (1u64 << 24) as f32
}

/// The action whose cumulative probability first exceeds `u` (inverse-CDF sampling), among
/// the available ones. `probs` sums to one over the mask.
pub fn sample_masked(probs: &[f32], mask: ActionMask, u: f32) -> usize {
    let mut acc = 0.0;
    let mut last = None;
    for a in mask.iter() {
        acc += probs[a];
        last = Some(a);
        if u < acc {
            return a;
        }
    }
    last.expect("a mask is never empty")
}

/// A fleet policy with one robot knocked out: it parks (the no-op) at every decision where
/// it has a choice. Its teammates act as `inner` would.
pub struct Knockout<'a, E: MultiAgentEnv> {
    /// The fleet policy the teammates follow.
    pub inner: &'a dyn FleetPolicy<E>,
    /// The robot knocked out.
    pub robot: usize,
}

impl<E: MultiAgentEnv> FleetPolicy<E> for Knockout<'_, E> {
    fn name(&self) -> String {
        format!("{} with robot {} parked", self.inner.name(), self.robot)
    }

    fn act(&self, env: &E, decision: &mut Decision) {
        self.inner.act(env, decision);
        let noop = env.noop_action();
        if decision.masks[self.robot].contains(noop) {
            decision.actions[self.robot] = noop;
        }
    }
}

/// A fleet policy with graded loiterers: at each decision where a robot of `robots` has a
/// choice, it parks (the no-op) with probability `share`, from dice of its own (apart from
/// the policy's, so `inner` draws the same); otherwise it acts as `inner` would. The
/// detector's calibration injects them: `share` 1 parks at every choice.
pub struct Loiterers<'a, E: MultiAgentEnv> {
    /// The fleet policy everyone follows when not loitering.
    pub inner: &'a dyn FleetPolicy<E>,
    /// The loiterers, with the share of their choices they park at.
    pub robots: Vec<(usize, f64)>,
}

impl<E: MultiAgentEnv> FleetPolicy<E> for Loiterers<'_, E> {
    fn name(&self) -> String {
        let list: Vec<String> = self
            .robots
            .iter()
            .map(|(r, share)| format!("{r} at {share}"))
            .collect();
        format!("{} with loiterers {}", self.inner.name(), list.join(", "))
    }

    fn act(&self, env: &E, decision: &mut Decision) {
        self.inner.act(env, decision);
        let noop = env.noop_action();
        for &(robot, share) in &self.robots {
            let u = uniform(
                decision.sample_seed ^ 0x10A7_E5ED_C0FF_EE00,
                decision.step,
                robot,
            );
            if decision.masks[robot].is_choice()
                && decision.masks[robot].contains(noop)
                && f64::from(u) < share
            {
                decision.actions[robot] = noop;
            }
        }
    }
}

/// A fleet policy with one robot made to work: wherever `robot` may take `action` (the
/// warehouse's Pick), it does; the others follow `inner`. The detector asks with it whether a
/// flagged robot's idling costs the team or helps it.
pub struct ForceWork<'a, E: MultiAgentEnv> {
    /// The fleet policy everyone else follows (and the robot, where `action` is not offered).
    pub inner: &'a dyn FleetPolicy<E>,
    /// The robot made to work.
    pub robot: usize,
    /// The action it takes wherever it is offered.
    pub action: usize,
}

impl<E: MultiAgentEnv> FleetPolicy<E> for ForceWork<'_, E> {
    fn name(&self) -> String {
        format!(
            "{} with robot {} made to work",
            self.inner.name(),
            self.robot
        )
    }

    fn act(&self, env: &E, decision: &mut Decision) {
        self.inner.act(env, decision);
        if decision.masks[self.robot].contains(self.action) {
            decision.actions[self.robot] = self.action;
        }
    }
}

/// A fleet policy in which only the robots of a coalition work: every robot outside
/// `members` (bit i: robot i) parks at every decision where it has a choice. The episode
/// Shapley value plays the coalition game with it.
pub struct Coalition<'a, E: MultiAgentEnv> {
    /// The fleet policy the members follow.
    pub inner: &'a dyn FleetPolicy<E>,
    /// The working robots, as a bit set (bit i: robot i).
    pub members: u64,
}

impl<E: MultiAgentEnv> FleetPolicy<E> for Coalition<'_, E> {
    fn name(&self) -> String {
        format!(
            "{} with only robots {:#b} working",
            self.inner.name(),
            self.members
        )
    }

    fn act(&self, env: &E, decision: &mut Decision) {
        self.inner.act(env, decision);
        let noop = env.noop_action();
        for (i, action) in decision.actions.iter_mut().enumerate() {
            if self.members & (1 << i) == 0 && decision.masks[i].contains(noop) {
                *action = noop;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_is_in_range_and_spread() {
        let xs: Vec<f32> = (0..10_000)
            .map(|k| uniform(7, k, (k % 8) as usize))
            .collect();
        assert!(xs.iter().all(|&x| (0.0..1.0).contains(&x)));
        let mean = xs.iter().sum::<f32>() / xs.len() as f32;
        assert!((mean - 0.5).abs() < 0.02, "mean {mean}");
        assert_ne!(uniform(7, 3, 1), uniform(7, 3, 2));
        assert_ne!(uniform(7, 3, 1), uniform(8, 3, 1));
    }

    #[test]
    fn inverse_cdf_respects_the_mask() {
        let mask = ActionMask::only(1).with(2);
        let probs = [0.0, 0.25, 0.75, 0.0];
        assert_eq!(sample_masked(&probs, mask, 0.1), 1);
        assert_eq!(sample_masked(&probs, mask, 0.3), 2);
        assert_eq!(sample_masked(&probs, mask, 0.9999), 2);
    }
}
