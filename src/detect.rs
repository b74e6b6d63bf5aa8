//! The freeloader detector, and the one place its rule is written.
//!
//! Over evaluation episodes, per robot: the idle fraction (share of the time orders were
//! pending that the robot spent free, parked, or on a pad at full battery) and the knockout
//! marginal: the team return with the robot as it is minus the team return with the robot
//! parked all episode, on the same seeds (common random numbers: same order stream, same
//! dice for everyone else). A robot is a freeloader when its idle fraction is above
//! `[detector] idle_threshold`.
//!
//! Whether a flagged robot's idling costs the team or helps it is asked of the same seeds
//! (with the knockout marginals): its idling value is the team return as is minus the team
//! return with that robot made to take every order offered to it (`ForceWork`), everything
//! else the same. Negative: the team would do better if it worked (idling that costs, a
//! freeloader in the full sense); positive or zero: its idling helps (a robot parked where
//! working would cost more than it adds).

use crate::credit::ground_truth::shapley_of_values;
use crate::env::WarehouseAction;
use crate::env::WarehouseEnv;
use crate::experiment::DetectorConfig;
use crate::interrupt::{self, Interrupted};
use crate::policy::{Coalition, FleetPolicy, ForceWork, Knockout};
use crate::rollout::{EpisodeSummary, Observer, run_episode, run_episode_observed};
use crate::sim::Statics;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::Arc;

/// The detector's rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detector {
    /// A robot idle for more than this share of the time orders were pending is a freeloader.
    pub idle_threshold: f64,
}

impl Detector {
    /// The experiment's detector.
    pub fn new(config: &DetectorConfig) -> Detector {
        Detector {
            idle_threshold: config.idle_threshold,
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
            idle_value: vec![None; robots],
            episodes,
            idle_fraction,
            knockout_marginal,
            freeloaders,
            episode_shapley: None,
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
    /// The flagged robot's id.
    pub robot: usize,
    /// Share of the time orders were pending that the robot spent idle, averaged over the episodes.
    pub idle_fraction: f64,
    /// Mean team return as is minus with the robot parked all episode, where measured.
    pub knockout_marginal: Option<f64>,
    /// Mean team return as is minus with the robot made to work, where measured: negative
    /// when its idling costs the team.
    pub idle_value: Option<f64>,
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
    /// Per robot: for a flagged robot, measured with the knockout marginals, the mean team
    /// return as is minus with that robot made to take every order offered (negative: its
    /// idling costs the team); `None` elsewhere.
    pub idle_value: Vec<Option<f64>>,
    /// Each robot's episode Shapley value, where measured ([`episode_shapley`]).
    pub episode_shapley: Option<EpisodeShapley>,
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
                idle_value: self.idle_value[robot],
            })
            .collect()
    }
}

/// Evaluates `policy` on `seeds` (at least one) and, if `knockout`, each robot's knockout
/// marginal; `first_episode` watches the episode of `seeds[0]` (the one a recording shows).
/// Stops between episodes when an interrupt is requested.
pub fn detect(
    statics: &Arc<Statics>,
    detector: Detector,
    policy: &dyn FleetPolicy<WarehouseEnv>,
    seeds: &[u64],
    knockout: bool,
    first_episode: &mut (impl Observer<WarehouseEnv> + Send),
) -> Result<Detection, Interrupted> {
    detect_with_progress(
        statics,
        detector,
        policy,
        seeds,
        knockout,
        first_episode,
        &|| {},
    )
}

/// The episodes [`detect`] runs for `seeds` before the flagged robots' forced-work episodes
/// (one per flagged robot and seed, with the knockout marginals): one per seed, and one per
/// robot and seed for the knockout marginals.
pub fn episodes_to_run(robots: usize, seeds: usize, knockout: bool) -> usize {
    seeds * (1 + if knockout { robots } else { 0 })
}

/// [`detect`], calling `done` after every episode it runs (from any thread), for a progress
/// bar.
pub fn detect_with_progress(
    statics: &Arc<Statics>,
    detector: Detector,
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
    let mut detection = detector.judge(episodes, knockout_marginal);
    if knockout {
        // Each flagged robot made to work, on every seed.
        let jobs: Vec<(usize, usize)> = detection
            .freeloaders
            .iter()
            .flat_map(|&r| (0..seeds.len()).map(move |k| (r, k)))
            .collect();
        let worked: Vec<f64> = jobs
            .par_iter()
            .map(|&(robot, k)| {
                let working = ForceWork {
                    inner: policy,
                    robot,
                    action: WarehouseAction::Pick as usize,
                };
                episode(&working, seeds[k]).map(|e| e.team_return)
            })
            .collect::<Result<_, _>>()?;
        for (j, &robot) in detection.freeloaders.iter().enumerate() {
            let n = seeds.len();
            let value = (0..n)
                .map(|k| detection.episodes[k].team_return - worked[j * n + k])
                .sum::<f64>()
                / n as f64;
            detection.idle_value[robot] = Some(value);
        }
    }
    Ok(detection)
}

/// Robots up to which the episode Shapley value is exact (2^n coalitions per seed).
pub const EXACT_EPISODE_SHAPLEY_MAX: usize = 8;

/// Each robot's Shapley value in the episode game: v(S) = the team return of the evaluation
/// episodes with the robots outside S parked all episode (common random numbers across
/// coalitions). It shares v(all) - v(nobody) out among the robots, interactions included;
/// the knockout marginal v(all) - v(all but i) asks only what the team loses without robot
/// i, given everyone else.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeShapley {
    /// Per robot, the mean over the evaluation seeds.
    pub value: Vec<f64>,
    /// Per robot, its standard error: over seeds when exact, over (ordering, seed) samples
    /// when sampled.
    pub std_error: Vec<f64>,
    /// Exact (every coalition) or from `orderings` sampled orderings per seed.
    pub exact: bool,
    /// Orderings sampled per seed (0 when exact).
    pub orderings: usize,
    /// Episodes simulated (coalitions x seeds).
    pub episodes: usize,
}

/// The episode Shapley value of every robot of `policy` on `seeds`: exact for at most
/// [`EXACT_EPISODE_SHAPLEY_MAX`] robots, else from `orderings` random orderings (drawn from a
/// fixed seed). Stops between episodes when an interrupt is requested.
pub fn episode_shapley(
    statics: &Arc<Statics>,
    policy: &dyn FleetPolicy<WarehouseEnv>,
    seeds: &[u64],
    orderings: usize,
) -> Result<EpisodeShapley, Interrupted> {
    let exact = statics.config().robots.count <= EXACT_EPISODE_SHAPLEY_MAX;
    episode_shapley_with(statics, policy, seeds, exact, orderings)
}

/// [`episode_shapley`], exact or sampled as `exact` says (exact needs at most
/// [`EXACT_EPISODE_SHAPLEY_MAX`] robots).
pub fn episode_shapley_with(
    statics: &Arc<Statics>,
    policy: &dyn FleetPolicy<WarehouseEnv>,
    seeds: &[u64],
    exact: bool,
    orderings: usize,
) -> Result<EpisodeShapley, Interrupted> {
    let n = statics.config().robots.count;
    assert!(
        !exact || n <= EXACT_EPISODE_SHAPLEY_MAX,
        "exact for {n} robots"
    );
    let all = (1u64 << n) - 1;
    let orders: Vec<Vec<usize>> = if exact {
        Vec::new()
    } else {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x05AA_91E7);
        (0..orderings)
            .map(|_| {
                let mut o: Vec<usize> = (0..n).collect();
                o.shuffle(&mut rng);
                o
            })
            .collect()
    };
    let coalitions: Vec<u64> = if exact {
        (0..=all).collect()
    } else {
        let mut set: Vec<u64> = orders
            .iter()
            .flat_map(|o| {
                o.iter().scan(0u64, |members, &i| {
                    *members |= 1 << i;
                    Some(*members)
                })
            })
            .chain([0])
            .collect();
        set.sort_unstable();
        set.dedup();
        set
    };
    let jobs: Vec<(u64, u64)> = coalitions
        .iter()
        .flat_map(|&c| seeds.iter().map(move |&s| (c, s)))
        .collect();
    let returns: Vec<f64> = jobs
        .par_iter()
        .map(|&(members, seed)| {
            interrupt::check()?;
            let coalition = Coalition {
                inner: policy,
                members,
            };
            Ok(run_episode(statics, &coalition, seed).team_return)
        })
        .collect::<Result<_, Interrupted>>()?;
    let v: BTreeMap<(u64, u64), f64> = jobs.into_iter().zip(returns).collect();
    // Per robot, its samples: one per seed (exact) or per (ordering, seed).
    let mut samples: Vec<Vec<f64>> = vec![Vec::new(); n];
    for &seed in seeds {
        if exact {
            let values: Vec<f64> = (0..=all).map(|c| v[&(c, seed)]).collect();
            for (i, phi) in shapley_of_values(n, &values).into_iter().enumerate() {
                samples[i].push(phi);
            }
        } else {
            for o in &orders {
                let mut members = 0u64;
                for &i in o {
                    let before = v[&(members, seed)];
                    members |= 1 << i;
                    samples[i].push(v[&(members, seed)] - before);
                }
            }
        }
    }
    let (value, std_error) = samples
        .iter()
        .map(|xs| {
            let (mean, sd) = crate::stats::mean_sd(xs);
            (mean, sd / (xs.len() as f64).sqrt())
        })
        .unzip();
    Ok(EpisodeShapley {
        value,
        std_error,
        exact,
        orderings: if exact { 0 } else { orderings },
        episodes: coalitions.len() * seeds.len(),
    })
}
