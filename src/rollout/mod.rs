//! Running episodes: the one episode loop everything drives ([`Rollout`] with an
//! [`Observer`]), training batches recorded through it, and the summary of a warehouse
//! episode.

mod batch;
mod episode;

pub use batch::{Batch, Episode, EpisodeRecorder, collect_batch, collect_episode};
pub use episode::{DiscountedReturn, Observer, Rollout};

use crate::env::{MultiAgentEnv, Transition, WarehouseEnv};
use crate::policy::{Decision, FleetPolicy, sample_seed};
use crate::sim::{OrderCounts, RobotTally, Statics, World, ZoneId};
use std::sync::Arc;

/// What one episode produced.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeSummary {
    /// The world seed of the episode.
    pub seed: u64,
    /// Simulated length of the episode, in seconds.
    pub episode_s: f64,
    /// Seconds during which some order waited unclaimed.
    pub pending_s: f64,
    /// Sum of the team rewards.
    pub team_return: f64,
    /// The order book's counts at the end of the episode.
    pub orders: OrderCounts,
    /// Per robot, its tallies.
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
            orders: world.orders().counts(),
            robots: world.robots().iter().map(|r| r.tally.clone()).collect(),
            longest_stuck_s: world.robots().iter().map(|r| r.longest_stuck_s).collect(),
            decisions,
        }
    }

    /// Orders completed per simulated hour.
    pub fn orders_per_hour(&self) -> f64 {
        self.orders.completed as f64 / self.episode_s * 3600.0
    }
}

/// The undiscounted team return of the steps it sees.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct TeamReturn(f64);

impl<E: MultiAgentEnv> Observer<E> for TeamReturn {
    fn after_step(&mut self, _: &E, _: &Decision, t: &Transition, _: &[E::Event]) {
        self.0 += t.reward;
    }
}

/// Runs warehouse episode `seed` of `policy` from its start, with `observer` watching.
pub fn run_episode_observed(
    statics: &Arc<Statics>,
    policy: &dyn FleetPolicy<WarehouseEnv>,
    seed: u64,
    observer: &mut impl Observer<WarehouseEnv>,
) -> EpisodeSummary {
    run_to_end(
        WarehouseEnv::new(Arc::clone(statics), seed),
        policy,
        seed,
        observer,
    )
}

/// Runs `env`, fresh from episode `seed`'s start, to its end under `policy`.
fn run_to_end(
    mut env: WarehouseEnv,
    policy: &dyn FleetPolicy<WarehouseEnv>,
    seed: u64,
    observer: &mut impl Observer<WarehouseEnv>,
) -> EpisodeSummary {
    let mut team_return = TeamReturn::default();
    let decisions =
        Rollout::new(policy, sample_seed(seed)).run(&mut env, &mut (&mut team_return, observer));
    EpisodeSummary::of_world(env.world(), seed, team_return.0, decisions)
}

/// Runs warehouse episode `seed` of `policy`; `on_tick` sees the world after every physics
/// tick.
pub fn run_episode_with(
    statics: &Arc<Statics>,
    policy: &dyn FleetPolicy<WarehouseEnv>,
    seed: u64,
    on_tick: impl FnMut(&World),
) -> EpisodeSummary {
    struct OnTick<F>(F);
    impl<F: FnMut(&World)> Observer<WarehouseEnv> for OnTick<F> {
        fn after_tick(&mut self, env: &WarehouseEnv) {
            (self.0)(env.world())
        }
    }
    run_episode_observed(statics, policy, seed, &mut OnTick(on_tick))
}

/// Runs warehouse episode `seed` of `policy` in `zone` alone: from the start, the robots of
/// the other zones taken out ([`World::keep_zone`], through the env's neighbourhood; on a
/// floor of one zone, the whole episode).
pub fn run_episode_in_zone(
    statics: &Arc<Statics>,
    policy: &dyn FleetPolicy<WarehouseEnv>,
    seed: u64,
    zone: ZoneId,
) -> EpisodeSummary {
    let mut env = WarehouseEnv::new(Arc::clone(statics), seed);
    env.keep_neighbourhood(zone.index());
    run_to_end(env, policy, seed, &mut ())
}

/// Runs warehouse episode `seed` of `policy`.
pub fn run_episode(
    statics: &Arc<Statics>,
    policy: &dyn FleetPolicy<WarehouseEnv>,
    seed: u64,
) -> EpisodeSummary {
    run_episode_observed(statics, policy, seed, &mut ())
}
