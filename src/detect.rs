//! The freeloader detector, and the one place its rule is written.
//!
//! Over evaluation episodes, per robot: the idle fraction (share of the time orders were
//! pending that the robot spent free, parked, on a charging trip begun at full battery, or
//! stranded) and the knockout marginal: the team return with the robot as it is minus the
//! team return with the robot parked all episode, on the same seeds (common random numbers:
//! same order stream, same dice for everyone else). A robot is *idle* when its idle fraction
//! is above `[detector] idle_threshold`.
//!
//! Each idle robot's idling value is asked of the same seeds (with the knockout marginals):
//! the team return as is minus the team return with that robot made to take every order
//! offered to it (`ForceWork`), everything else the same. Negative: the team would do better
//! if it worked (idling that costs); positive or zero: its idling helps (a robot parked where
//! working would cost more than it adds).
//!
//! The `contribution` rule (the default) calls a robot a freeloader when it is idle and its
//! idling costs the team: its contribution against its teammates as they are, the return the
//! team gains when it works, is positive. With `contribution_threshold` set, its knockout
//! marginal must also be below that (an option the calibration rejects: a robot that parks
//! at 30% of its choices keeps a knockout marginal of about +4.5, against +5.7 for a worker;
//! `results/detector_calibration.txt`). Where the knockout marginals are not measured it
//! falls back to the `idle` rule, which flags every idle robot; [`Detection::rule`] says
//! which was applied.
//!
//! With `[detector] scope = "zone"` on a zoned floor, a robot's knockout and forced-work
//! episodes simulate its home zone alone (the other zones' robots taken out), and are
//! measured against that zone's episode as is on the same seed: exact where zones never meet,
//! at a cost per episode of one zone's robots instead of the fleet's.

use crate::credit::ground_truth::shapley_of_values;
use crate::env::WarehouseAction;
use crate::env::WarehouseEnv;
use crate::experiment::DetectorConfig;
pub use crate::experiment::{DetectorRule, Knockouts};
use crate::interrupt::{self, Interrupted};
use crate::policy::{Coalition, FleetPolicy, ForceWork, Knockout};
use crate::rollout::{
    EpisodeSummary, Observer, run_episode, run_episode_in_zone, run_episode_observed,
};
use crate::scenario::CounterfactualScope;
use crate::sim::{RobotId, Statics, ZoneId};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::Arc;

/// The idle rule at this threshold is what tables show beside the freeloaders: robots idle
/// more than 30% of the time orders wait, whatever their idling is worth.
pub const IDLE_RULE_THRESHOLD: f64 = 0.3;

/// The detector's rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detector {
    /// Which robots are freeloaders.
    pub rule: DetectorRule,
    /// A robot idle for more than this share of the time orders were pending is idle.
    pub idle_threshold: f64,
    /// Under the contribution rule, if given, a freeloader's knockout marginal is below this.
    pub contribution_threshold: Option<f64>,
    /// Which robots get knockout episodes.
    pub knockouts: Knockouts,
    /// What the knockout and forced-work episodes simulate: the fleet, or the robot's zone.
    pub scope: CounterfactualScope,
}

impl Detector {
    /// The experiment's detector.
    pub fn new(config: &DetectorConfig) -> Detector {
        Detector {
            rule: config.rule,
            idle_threshold: config.idle_threshold,
            contribution_threshold: config.contribution_threshold,
            knockouts: config.knockouts,
            scope: config.scope,
        }
    }

    /// The idle rule at `idle_threshold`.
    pub fn idle(idle_threshold: f64) -> Detector {
        Detector {
            rule: DetectorRule::Idle,
            idle_threshold,
            contribution_threshold: None,
            knockouts: Knockouts::All,
            scope: CounterfactualScope::Fleet,
        }
    }

    /// Whether a robot with this idle fraction is idle.
    pub fn is_idle(&self, idle_fraction: f64) -> bool {
        idle_fraction > self.idle_threshold
    }

    /// Whether a robot is a freeloader under the rule: from its idle fraction, and where
    /// measured its knockout marginal and idling value (`None`: not measured; the rule then
    /// goes by what is).
    pub fn is_freeloader(
        &self,
        idle_fraction: f64,
        knockout_marginal: Option<f64>,
        idle_value: Option<f64>,
    ) -> bool {
        self.is_idle(idle_fraction)
            && match self.rule {
                DetectorRule::Idle => true,
                DetectorRule::Contribution => {
                    let little = match (self.contribution_threshold, knockout_marginal) {
                        (Some(c), Some(k)) => k < c,
                        _ => true,
                    };
                    little && idle_value.is_none_or(|v| v < 0.0)
                }
            }
    }

    /// Whether a robot with this evidence is a freeloader under the rule.
    pub fn judges_freeloader(&self, e: &Evidence) -> bool {
        self.is_freeloader(
            e.idle_fraction,
            Some(e.knockout_marginal),
            Some(e.idle_value),
        )
    }

    /// Judges a fleet from its episodes and, if measured, its knockout marginals and each
    /// idle robot's idling value.
    pub fn judge(
        &self,
        episodes: Vec<EpisodeSummary>,
        knockout_marginal: Option<Vec<Option<f64>>>,
        idle_value: Option<Vec<Option<f64>>>,
    ) -> Detection {
        let robots = episodes.first().map_or(0, |e| e.robots.len());
        let idle_fraction: Vec<f64> = (0..robots).map(|id| idle_fraction(&episodes, id)).collect();
        let idle_value = idle_value.unwrap_or_else(|| vec![None; robots]);
        let idle = (0..robots)
            .filter(|&id| self.is_idle(idle_fraction[id]))
            .collect();
        let freeloaders = (0..robots)
            .filter(|&id| {
                self.is_freeloader(
                    idle_fraction[id],
                    knockout_marginal.as_ref().and_then(|k| k[id]),
                    idle_value[id],
                )
            })
            .collect();
        let rule = match (self.rule, &knockout_marginal) {
            (DetectorRule::Contribution, Some(_)) => DetectorRule::Contribution,
            _ => DetectorRule::Idle,
        };
        Detection {
            rule,
            idle,
            idle_value,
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
    /// The rule applied: the detector's, or `idle` where the knockout marginals the
    /// contribution rule needs were not measured.
    pub rule: DetectorRule,
    /// The robots above the idle threshold, by id (the idle rule's freeloaders).
    pub idle: Vec<usize>,
    /// The evaluated episodes, as the fleet is.
    pub episodes: Vec<EpisodeSummary>,
    /// Per robot, averaged over the episodes.
    pub idle_fraction: Vec<f64>,
    /// Per robot: mean team return as is minus with that robot parked all episode (`None`
    /// for a robot not knocked out: with `knockouts = "candidates"`, one not idle).
    pub knockout_marginal: Option<Vec<Option<f64>>>,
    /// The freeloaders under [`Detection::rule`], by id.
    pub freeloaders: Vec<usize>,
    /// Per robot: for an idle robot, measured with the knockout marginals, the mean team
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
                knockout_marginal: self.knockout_marginal.as_ref().and_then(|k| k[robot]),
                idle_value: self.idle_value[robot],
            })
            .collect()
    }
}

/// Evaluates `policy` on `seeds` (at least one) and, if `knockout`, the knockout marginals
/// and idling values the detector's rule reads; `first_episode` watches the episode of
/// `seeds[0]` (the one a recording shows). Stops between episodes when an interrupt is
/// requested.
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
        &|_| {},
    )
}

/// What [`detect_with_progress`] tells its progress bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// This many more episodes are to run (said before they start).
    Planned(usize),
    /// One episode finished.
    Done,
}

/// [`detect`], telling `progress` what it plans and each episode it finishes (from any
/// thread), for a progress bar: first the evaluation episodes, then with `scope = "zone"`
/// one episode per seed and zone with a robot to measure (the zone alone as is), then the
/// knockout episodes (one per seed and robot, or per seed and idle robot with `knockouts =
/// "candidates"`), then the idle robots' forced-work episodes (one per seed and idle robot).
pub fn detect_with_progress(
    statics: &Arc<Statics>,
    detector: Detector,
    policy: &dyn FleetPolicy<WarehouseEnv>,
    seeds: &[u64],
    knockout: bool,
    first_episode: &mut (impl Observer<WarehouseEnv> + Send),
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Detection, Interrupted> {
    let episode = |policy: &dyn FleetPolicy<WarehouseEnv>, seed: u64| {
        interrupt::check()?;
        let summary = run_episode(statics, policy, seed);
        progress(Progress::Done);
        Ok(summary)
    };
    progress(Progress::Planned(seeds.len()));
    let (first, rest) = rayon::join(
        || {
            let summary = run_episode_observed(statics, policy, seeds[0], first_episode);
            progress(Progress::Done);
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
    let robots = statics.config().robots.count;
    let idle: Vec<usize> = (0..robots)
        .filter(|&id| detector.is_idle(idle_fraction(&episodes, id)))
        .collect();
    if !knockout {
        return Ok(detector.judge(episodes, None, None));
    }
    let knocked: Vec<usize> = match detector.knockouts {
        Knockouts::All => (0..robots).collect(),
        Knockouts::Candidates => idle.clone(),
    };
    // One robot's variant episode: the whole world's, or its home zone's alone.
    let zones = &statics.zones;
    let by_zone = !detector.scope.is_fleet() && zones.count() > 1;
    let home = |robot: usize| zones.home(RobotId::new(robot));
    let run = |policy: &dyn FleetPolicy<WarehouseEnv>, robot: usize, seed: u64| match by_zone {
        true => run_episode_in_zone(statics, policy, seed, home(robot)),
        false => run_episode(statics, policy, seed),
    };
    // What the variants are measured against: the evaluation episodes, or each zone alone
    // as is on the same seeds (one episode per seed and zone with a robot to measure).
    let mut zone_returns: Vec<Option<Vec<f64>>> = vec![None; zones.count()];
    if by_zone {
        let mut needed: Vec<usize> = (knocked.iter().chain(&idle))
            .map(|&r| home(r).index())
            .collect();
        needed.sort_unstable();
        needed.dedup();
        let returns = team_returns(&needed, seeds, progress, &|z, seed| {
            run_episode_in_zone(statics, policy, seed, ZoneId::new(z)).team_return
        })?;
        for (k, &z) in needed.iter().enumerate() {
            zone_returns[z] = Some(returns[k * seeds.len()..(k + 1) * seeds.len()].to_vec());
        }
    }
    let as_is = |robot: usize, k: usize| match &zone_returns[home(robot).index()] {
        Some(zone) => zone[k],
        None => episodes[k].team_return,
    };
    let gaps = |who: &[usize], variant: &(dyn Fn(usize, u64) -> f64 + Sync)| {
        mean_gaps(&as_is, seeds, who, robots, variant, progress)
    };
    let knockout_marginal = gaps(&knocked, &|robot, seed| {
        let knocked_out = Knockout {
            inner: policy,
            robot,
        };
        run(&knocked_out, robot, seed).team_return
    })?;
    // Each idle robot made to work, on every seed.
    let idle_value = gaps(&idle, &|robot, seed| {
        let working = ForceWork {
            inner: policy,
            robot,
            action: WarehouseAction::Pick as usize,
        };
        run(&working, robot, seed).team_return
    })?;
    Ok(detector.judge(episodes, Some(knockout_marginal), Some(idle_value)))
}

/// `run(key, seed)` for every key and seed, in parallel, key by key: `out[j * seeds.len() + k]`
/// is `run(keys[j], seeds[k])`. Tells `progress` of each episode; stops at an interrupt.
fn team_returns(
    keys: &[usize],
    seeds: &[u64],
    progress: &(dyn Fn(Progress) + Sync),
    run: &(dyn Fn(usize, u64) -> f64 + Sync),
) -> Result<Vec<f64>, Interrupted> {
    progress(Progress::Planned(keys.len() * seeds.len()));
    let jobs: Vec<(usize, u64)> = (keys.iter())
        .flat_map(|&key| seeds.iter().map(move |&s| (key, s)))
        .collect();
    jobs.par_iter()
        .map(|&(key, seed)| {
            interrupt::check()?;
            let team_return = run(key, seed);
            progress(Progress::Done);
            Ok(team_return)
        })
        .collect()
}

/// Per robot of `who` (`None` for the others): the team return as is, `as_is(robot, k)` on
/// seed `k`, minus the team return `variant(robot, seed)` gives, averaged over the seeds
/// (common random numbers: the seeds of the episodes as is).
fn mean_gaps(
    as_is: &(dyn Fn(usize, usize) -> f64 + Sync),
    seeds: &[u64],
    who: &[usize],
    robots: usize,
    variant: &(dyn Fn(usize, u64) -> f64 + Sync),
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Vec<Option<f64>>, Interrupted> {
    let n = seeds.len();
    let returns = team_returns(who, seeds, progress, variant)?;
    let mut values = vec![None; robots];
    for (j, &robot) in who.iter().enumerate() {
        let gap: f64 = (0..n).map(|k| as_is(robot, k) - returns[j * n + k]).sum();
        values[robot] = Some(gap / n as f64);
    }
    Ok(values)
}

/// Everything the detector reads of one robot over a fleet's evaluation episodes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Evidence {
    /// Share of the time orders were pending that the robot spent idle.
    pub idle_fraction: f64,
    /// Mean team return as is minus with the robot parked all episode.
    pub knockout_marginal: f64,
    /// Mean team return as is minus with the robot made to take every order offered.
    pub idle_value: f64,
}

/// Every robot's [`Evidence`] for `policy` on `seeds`: the evaluation episodes, one knockout
/// episode and one forced-work episode per robot and seed (the detector measures the
/// idling value of idle robots only; this measures it for all, to calibrate the rule).
pub fn evidence(
    statics: &Arc<Statics>,
    policy: &dyn FleetPolicy<WarehouseEnv>,
    seeds: &[u64],
) -> Result<Vec<Evidence>, Interrupted> {
    let robots = statics.config().robots.count;
    // Job (variant, seed): variant 0 as is, 1 + r robot r parked, 1 + robots + r robot r working.
    let jobs: Vec<(usize, u64)> = (0..1 + 2 * robots)
        .flat_map(|v| seeds.iter().map(move |&s| (v, s)))
        .collect();
    let episodes: Vec<EpisodeSummary> = jobs
        .par_iter()
        .map(|&(variant, seed)| {
            interrupt::check()?;
            Ok(match variant {
                0 => run_episode(statics, policy, seed),
                v if v <= robots => run_episode(
                    statics,
                    &Knockout {
                        inner: policy,
                        robot: v - 1,
                    },
                    seed,
                ),
                v => run_episode(
                    statics,
                    &ForceWork {
                        inner: policy,
                        robot: v - 1 - robots,
                        action: WarehouseAction::Pick as usize,
                    },
                    seed,
                ),
            })
        })
        .collect::<Result<_, Interrupted>>()?;
    let n = seeds.len();
    let as_is = &episodes[..n];
    let mean_gap = |variant: usize| {
        (0..n)
            .map(|k| as_is[k].team_return - episodes[variant * n + k].team_return)
            .sum::<f64>()
            / n as f64
    };
    Ok((0..robots)
        .map(|r| Evidence {
            idle_fraction: idle_fraction(as_is, r),
            knockout_marginal: mean_gap(1 + r),
            idle_value: mean_gap(1 + robots + r),
        })
        .collect())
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
