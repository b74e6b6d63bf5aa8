//! The freeloader detector, and the one place its rule is written.
//!
//! Over evaluation episodes, per robot: the idle fraction (share of the time orders were
//! pending that the robot spent free, parked, or on a pad at full battery) and the knockout
//! marginal: the team return with the robot as it is minus the team return with the robot
//! parked all episode, on the same seeds (common random numbers: same order stream, same
//! dice for everyone else). A robot is a freeloader when its idle fraction is above
//! `[detector] idle_threshold`.

use crate::env::WarehouseEnv;
use crate::interrupt::{self, Interrupted};
use crate::policy::{FleetPolicy, Knockout};
use crate::rollout::{EpisodeSummary, Observer, run_episode, run_episode_observed};
use crate::sim::Statics;
use rayon::prelude::*;
use std::sync::Arc;

/// The detector's rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detector {
    /// A robot idle for more than this share of the time orders were pending is a freeloader.
    pub idle_threshold: f64,
}

impl Detector {
    /// The scenario's detector.
    pub fn of(statics: &Statics) -> Detector {
        Detector {
            idle_threshold: statics.config().detector.idle_threshold,
        }
    }

    /// Whether a robot with this idle fraction is a freeloader.
    pub fn is_freeloader(&self, idle_fraction: f64) -> bool {
        idle_fraction > self.idle_threshold
    }

    /// Judges a fleet from its episodes (and, if measured, its knockout marginals).
    pub fn judge(
        &self,
        episodes: Vec<EpisodeSummary>,
        knockout_marginal: Option<Vec<f64>>,
    ) -> Detection {
        let robots = episodes.first().map_or(0, |e| e.robots.len());
        let idle_fraction: Vec<f64> = (0..robots).map(|id| idle_fraction(&episodes, id)).collect();
        let freeloaders = (0..robots)
            .filter(|&id| self.is_freeloader(idle_fraction[id]))
            .collect();
        Detection {
            episodes,
            idle_fraction,
            knockout_marginal,
            freeloaders,
        }
    }
}

/// Robot `id`'s idle fraction, averaged over episodes (0 in an episode where no order ever
/// waited).
pub fn idle_fraction(episodes: &[EpisodeSummary], id: usize) -> f64 {
    episodes
        .iter()
        .map(|e| {
            if e.pending_s > 0.0 {
                e.robots[id].idle_s / e.pending_s
            } else {
                0.0
            }
        })
        .sum::<f64>()
        / episodes.len() as f64
}

/// A robot the detector flagged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flag {
    pub robot: usize,
    pub idle_fraction: f64,
    pub knockout_marginal: Option<f64>,
}

/// What the detector saw of one fleet.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// The evaluated episodes, as the fleet is.
    pub episodes: Vec<EpisodeSummary>,
    /// Per robot, averaged over the episodes.
    pub idle_fraction: Vec<f64>,
    /// Per robot: mean team return as is minus with that robot parked all episode.
    pub knockout_marginal: Option<Vec<f64>>,
    /// The robots above the threshold, by id.
    pub freeloaders: Vec<usize>,
}

impl Detection {
    /// The flagged robots with their idle fraction and knockout marginal.
    pub fn flags(&self) -> Vec<Flag> {
        self.freeloaders
            .iter()
            .map(|&robot| Flag {
                robot,
                idle_fraction: self.idle_fraction[robot],
                knockout_marginal: self.knockout_marginal.as_ref().map(|k| k[robot]),
            })
            .collect()
    }
}

/// Evaluates `policy` on `seeds` (at least one) and, if `knockout`, each robot's knockout
/// marginal; `first_episode` watches the episode of `seeds[0]` (the one a recording shows).
/// Stops between episodes when an interrupt is requested.
pub fn detect(
    statics: &Arc<Statics>,
    policy: &dyn FleetPolicy<WarehouseEnv>,
    seeds: &[u64],
    knockout: bool,
    first_episode: &mut (impl Observer<WarehouseEnv> + Send),
) -> Result<Detection, Interrupted> {
    detect_with_progress(statics, policy, seeds, knockout, first_episode, &|| {})
}

/// The episodes [`detect`] runs for `seeds`: one per seed, and one per robot and seed for the
/// knockout marginals.
pub fn episodes_to_run(robots: usize, seeds: usize, knockout: bool) -> usize {
    seeds * (1 + if knockout { robots } else { 0 })
}

/// [`detect`], calling `done` after every episode it runs (from any thread), for a progress
/// bar.
pub fn detect_with_progress(
    statics: &Arc<Statics>,
    policy: &dyn FleetPolicy<WarehouseEnv>,
    seeds: &[u64],
    knockout: bool,
    first_episode: &mut (impl Observer<WarehouseEnv> + Send),
    done: &(dyn Fn() + Sync),
) -> Result<Detection, Interrupted> {
    let episode = |policy: &dyn FleetPolicy<WarehouseEnv>, seed: u64| {
        interrupt::check()?;
        let summary = run_episode(statics, policy, seed);
        done();
        Ok(summary)
    };
    let (first, rest) = rayon::join(
        || {
            let summary = run_episode_observed(statics, policy, seeds[0], first_episode);
            done();
            summary
        },
        || {
            seeds[1..]
                .par_iter()
                .map(|&s| episode(policy, s))
                .collect::<Result<Vec<_>, _>>()
        },
    );
    let episodes: Vec<EpisodeSummary> = std::iter::once(first).chain(rest?).collect();
    interrupt::check()?;
    let knockout_marginal = if knockout {
        let robots = statics.config().robots.count;
        let jobs: Vec<(usize, usize)> = (0..robots)
            .flat_map(|r| (0..seeds.len()).map(move |k| (r, k)))
            .collect();
        let knocked: Vec<f64> = jobs
            .par_iter()
            .map(|&(robot, k)| {
                let knocked_out = Knockout {
                    inner: policy,
                    robot,
                };
                episode(&knocked_out, seeds[k]).map(|e| e.team_return)
            })
            .collect::<Result<_, _>>()?;
        Some(
            (0..robots)
                .map(|r| {
                    (0..seeds.len())
                        .map(|k| episodes[k].team_return - knocked[r * seeds.len() + k])
                        .sum::<f64>()
                        / seeds.len() as f64
                })
                .collect(),
        )
    } else {
        None
    };
    Ok(Detector::of(statics).judge(episodes, knockout_marginal))
}
