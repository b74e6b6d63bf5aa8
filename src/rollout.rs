//! Running whole episodes and summarising what each robot did.

use crate::env::{MultiAgentEnv, WarehouseEnv};
use crate::policy::FleetPolicy;
use crate::sim::{Event, OrderCounts, RobotTally, Statics, World};
use std::sync::Arc;

/// What one episode produced.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeSummary {
    pub seed: u64,
    pub episode_s: f64,
    /// Seconds during which some order waited unclaimed.
    pub pending_s: f64,
    /// Sum of the team rewards.
    pub team_return: f64,
    pub orders: OrderCounts,
    pub robots: Vec<RobotTally>,
    /// Longest continuous stretch each robot spent unable to make progress on a drive.
    pub longest_stuck_s: Vec<f64>,
    /// Synchronous decisions taken.
    pub decisions: usize,
}

impl EpisodeSummary {
    /// Summarises a finished (or interrupted) world.
    pub fn of_world(world: &World, seed: u64, team_return: f64, decisions: usize) -> Self {
        Self {
            seed,
            episode_s: world.time_s(),
            pending_s: world.pending_s(),
            team_return,
            orders: world.orders.counts(),
            robots: world.robots.iter().map(|r| r.tally.clone()).collect(),
            longest_stuck_s: world.robots.iter().map(|r| r.longest_stuck_s).collect(),
            decisions,
        }
    }

    pub fn orders_per_hour(&self) -> f64 {
        self.orders.completed as f64 / self.episode_s * 3600.0
    }
}

/// The seed of a policy's own dice for the episode of world seed `seed` (kept apart from the
/// world's order stream).
pub fn sample_seed(seed: u64) -> u64 {
    seed ^ 0x9E37_79B9_7F4A_7C15
}

/// Runs one warehouse episode of `policy`; `on_tick` sees the world after every physics tick.
pub fn run_episode_with(
    statics: &Arc<Statics>,
    policy: &dyn FleetPolicy<WarehouseEnv>,
    seed: u64,
    mut on_tick: impl FnMut(&World),
) -> EpisodeSummary {
    let mut env = WarehouseEnv::new(Arc::clone(statics), seed);
    let dice = sample_seed(seed);
    let mut actions = Vec::with_capacity(env.n_agents());
    let mut events: Vec<Event> = Vec::new();
    let mut team_return = 0.0;
    let mut step = 0u32;
    while !env.is_done() {
        policy.act(&env, step, dice, &mut actions);
        events.clear();
        let t = env
            .step_with(&actions, &mut events, &mut on_tick)
            .expect("fleet policies choose only available actions");
        team_return += t.reward;
        step += 1;
    }
    EpisodeSummary::of_world(env.world(), seed, team_return, step as usize)
}

/// Runs one warehouse episode of `policy`.
pub fn run_episode(
    statics: &Arc<Statics>,
    policy: &dyn FleetPolicy<WarehouseEnv>,
    seed: u64,
) -> EpisodeSummary {
    run_episode_with(statics, policy, seed, |_| {})
}
