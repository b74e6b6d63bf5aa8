//! The freeloader detector.
//!
//! Over evaluation episodes, per robot: deliveries, the idle fraction (share of the time
//! orders were pending that the robot spent free, parked, or on a pad at full battery), the
//! dock dwell at full battery, and the knockout marginal: the team return with the robot as
//! it is minus the team return with the robot parked all episode, on the same seeds (common
//! random numbers: same order stream, same dice for everyone else). A robot is a freeloader
//! when its idle fraction is above `[detector] idle_threshold`.

use crate::env::WarehouseEnv;
use crate::policy::{FleetPolicy, Knockout};
use crate::report::FleetReport;
use crate::rollout::{EpisodeSummary, run_episode};
use crate::sim::Statics;
use rayon::prelude::*;
use std::sync::Arc;

/// What the detector saw of one fleet.
pub struct Detection {
    /// The evaluated episodes, as the fleet is.
    pub episodes: Vec<EpisodeSummary>,
    /// Per robot: mean team return as is minus with that robot parked all episode.
    pub knockout_marginal: Option<Vec<f64>>,
    pub threshold: f64,
}

/// Evaluates `policy` on `seeds` and, if `knockout`, each robot's knockout marginal.
pub fn detect(
    statics: &Arc<Statics>,
    policy: &dyn FleetPolicy<WarehouseEnv>,
    seeds: &[u64],
    knockout: bool,
) -> Detection {
    let episodes: Vec<EpisodeSummary> = seeds
        .par_iter()
        .map(|&s| run_episode(statics, policy, s))
        .collect();
    let knockout_marginal = knockout.then(|| {
        let robots = statics.config().robots.count;
        let jobs: Vec<(usize, usize)> = (0..robots)
            .flat_map(|r| (0..seeds.len()).map(move |k| (r, k)))
            .collect();
        let knocked: Vec<f64> = jobs
            .par_iter()
            .map(|&(robot, k)| {
                run_episode(
                    statics,
                    &Knockout {
                        inner: policy,
                        robot,
                    },
                    seeds[k],
                )
                .team_return
            })
            .collect();
        (0..robots)
            .map(|r| {
                (0..seeds.len())
                    .map(|k| episodes[k].team_return - knocked[r * seeds.len() + k])
                    .sum::<f64>()
                    / seeds.len() as f64
            })
            .collect()
    });
    Detection {
        episodes,
        knockout_marginal,
        threshold: statics.config().detector.idle_threshold,
    }
}

impl Detection {
    /// The fleet's report with each robot's flag and knockout marginal.
    pub fn report(&self, name: &str) -> FleetReport {
        let mut report = FleetReport::from_episodes(name, &self.episodes);
        for r in &mut report.robots {
            r.freeloader = r.idle_fraction > self.threshold;
            r.knockout_marginal = self.knockout_marginal.as_ref().map(|k| k[r.id]);
        }
        report.freeloaders = report
            .robots
            .iter()
            .filter(|r| r.freeloader)
            .map(|r| r.id)
            .collect();
        report
    }
}
