//! The source chapter's effort game (its Code 30.8.1) as a [`MultiAgentEnv`]: each agent
//! chooses effort (action 0) or the no-op (action 1, the default of every counterfactual);
//! the one shared team reward is sum_i (value_i - cost) [a_i = effort] + N(0, noise_sd^2).
//! One decision per episode. The noise is drawn from the episode's seed alone, so a
//! counterfactual branch sees the same noise (common random numbers).

use crate::env::{ActionMask, EnvError, MultiAgentEnv, Transition};
use crate::scenario::GameConfig;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The effort game.
#[derive(Debug, Clone, PartialEq)]
pub struct EffortGame {
    /// Gross value of each agent's effort.
    pub values: Vec<f64>,
    /// Cost of one unit of effort, charged into the team reward.
    pub cost: f64,
    /// Standard deviation of the Gaussian noise added to the team reward.
    pub noise_sd: f64,
    noise: f64,
    done: bool,
}

/// Action index of effort.
pub const EFFORT: usize = 0;
/// Action index of the no-op.
pub const NOOP: usize = 1;

impl EffortGame {
    /// A game with these effort values, cost and noise, before its first play.
    pub fn new(values: Vec<f64>, cost: f64, noise_sd: f64) -> EffortGame {
        EffortGame {
            values,
            cost,
            noise_sd,
            noise: 0.0,
            done: false,
        }
    }

    /// The game a scenario's `[game]` table describes.
    pub fn from_config(game: &GameConfig) -> EffortGame {
        EffortGame::new(game.values.clone(), game.cost, game.noise_sd)
    }

    /// The team reward without noise of a joint action.
    pub fn base_reward(&self, actions: &[usize]) -> f64 {
        actions
            .iter()
            .zip(&self.values)
            .filter(|(a, _)| **a == EFFORT)
            .map(|(_, v)| v - self.cost)
            .sum()
    }
}

impl MultiAgentEnv for EffortGame {
    type Event = ();

    fn n_agents(&self) -> usize {
        self.values.len()
    }

    fn n_actions(&self) -> usize {
        2
    }

    /// A constant observation: each actor is a logit per action, as in the chapter.
    fn obs_dim(&self) -> usize {
        1
    }

    fn state_dim(&self) -> usize {
        1
    }

    fn noop_action(&self) -> usize {
        NOOP
    }

    fn action_name(&self, action: usize) -> &'static str {
        ["effort", "no-op"].get(action).copied().unwrap_or("?")
    }

    fn reset(&mut self, seed: u64) {
        self.noise = self.noise_sd * standard_normal(&mut ChaCha8Rng::seed_from_u64(seed));
        self.done = false;
    }

    fn observe(&self, _agent: usize, out: &mut [f32]) {
        out[0] = 0.0;
    }

    fn global_state(&self, out: &mut [f32]) {
        out[0] = 0.0;
    }

    fn available_actions(&self, _agent: usize) -> ActionMask {
        if self.done {
            ActionMask::only(NOOP)
        } else {
            ActionMask::only(EFFORT).with(NOOP)
        }
    }

    fn step(&mut self, actions: &[usize], _events: &mut Vec<()>) -> Result<Transition, EnvError> {
        if self.done {
            return Err(EnvError::EpisodeOver);
        }
        if actions.len() != self.n_agents() {
            return Err(EnvError::WrongActionCount {
                expected: self.n_agents(),
                got: actions.len(),
            });
        }
        if let Some((agent, &action)) = actions.iter().enumerate().find(|(_, a)| **a > NOOP) {
            return Err(EnvError::UnavailableAction { agent, action });
        }
        self.done = true;
        Ok(Transition {
            reward: self.base_reward(actions) + self.noise,
            done: true,
        })
    }

    fn is_done(&self) -> bool {
        self.done
    }
}

/// A standard normal draw (Box-Muller).
pub fn standard_normal(rng: &mut impl Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}
