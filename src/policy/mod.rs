//! Fleet policies: anything that picks one action per agent at a decision.
//!
//! Stochastic policies draw their dice from [`uniform`], a pure function of (episode sample
//! seed, decision index, agent). A policy is then a pure function of the environment's state
//! and that index, so re-simulating a branch of an episode replays the same dice: the common
//! random numbers the difference reward and the knockout marginal rely on.

mod scripted;

pub use scripted::{ScriptedKind, ScriptedPolicy};

use crate::env::{ActionMask, MultiAgentEnv};

/// A policy for the whole fleet.
pub trait FleetPolicy<E: MultiAgentEnv>: Sync {
    /// A name for reports.
    fn name(&self) -> String;
    /// One available action per agent for decision `step` of the episode whose dice are
    /// `sample_seed`.
    fn act(&self, env: &E, step: u32, sample_seed: u64, actions: &mut Vec<usize>);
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
    pub inner: &'a dyn FleetPolicy<E>,
    pub robot: usize,
}

impl<E: MultiAgentEnv> FleetPolicy<E> for Knockout<'_, E> {
    fn name(&self) -> String {
        format!("{} with robot {} parked", self.inner.name(), self.robot)
    }

    fn act(&self, env: &E, step: u32, sample_seed: u64, actions: &mut Vec<usize>) {
        self.inner.act(env, step, sample_seed, actions);
        let noop = env.noop_action();
        if env.available_actions(self.robot).contains(noop) {
            actions[self.robot] = noop;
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
