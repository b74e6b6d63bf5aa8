//! `fleetcredit fidelity`: each module's credit against the simulator's ground truth.
//!
//! For a fleet (trained by a module, or loaded), an evaluation episode is recorded with its
//! snapshots. At a sample of its decisions with at least one chooser, the module gives its
//! credit for the choices made there (COMA's A_i from its critic, shared's G - V, the
//! difference reward's D_i, ...) and the ground truths of [`crate::credit::ground_truth`]
//! (difference, aristocrat utility, Shapley) are computed from the same states, continued by
//! the same fleet to the episode's end: the reference, whatever horizon a module trains at.
//! Per module and truth:
//!
//! - the primary figure, the per-decision concordance at decisions with two or more choosers:
//!   over the pairs of choosers the truth tells apart, the share the module orders the same
//!   way (a tie counts half), averaged over decisions, with a 95% bootstrap interval over
//!   decisions. Chance is 50%: a module that gives every chooser one number (the shared
//!   reward) or orders them at random scores it;
//! - Pearson's and Spearman's correlation over the choices at those decisions only (with one
//!   chooser, difference and Shapley credit are equal by definition), overall and per action;
//! - sign agreement over every choice.
//!
//! The truths' agreement with each other, on the same samples and by the same measures, is
//! the ceiling any module can reach. Where the training horizon H is shorter than the
//! episode, each truth at H is measured too (its agreement with itself to the end, and the
//! sign flips of D_i between the two, per action chosen).

use super::first_seen;
use crate::credit::ground_truth::{Branches, DecisionPoint, recorded_return};
use crate::credit::{self, CreditError, CreditKind};
use crate::credit::{CreditContext, CreditModule};
use crate::detect::{Detector, detect};
use crate::env::{WarehouseAction, WarehouseEnv};
use crate::experiment::TrainingConfig;
use crate::interrupt::{self, Interrupted};
use crate::plot::{Figure, Panel, PlotError, Series, svg};
use crate::policy::{ActorFleet, sample_seed};
use crate::rollout::{Batch, collect_episode};
use crate::sim::Statics;
use crate::stats::{mean_ci95, pearson, spearman};
use crate::train::{TrainError, TrainSettings, train_from};
use rayon::prelude::*;
use serde::Serialize;
use std::sync::Arc;
use std::time::Instant;

pub use crate::credit::ground_truth::Truth;

/// The sign of a credit, with credits within 1e-9 of zero counted as zero.
fn sign(x: f64) -> i8 {
    if x.abs() < 1e-9 { 0 } else { x.signum() as i8 }
}

/// One credited choice: a chooser at a sampled decision.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CreditSample {
    /// World seed of the evaluation episode.
    pub seed: u64,
    /// Index of the decision in the episode.
    pub step: usize,
    /// The chooser.
    pub robot: usize,
    /// The action it chose.
    pub action: &'static str,
    /// Robots with a choice at this decision.
    pub choosers: usize,
    /// The module's credit.
    pub module: f64,
    /// Difference, aristocrat and Shapley ground truth with the branches run to the episode's
    /// end (the reference), in [`Truth::ALL`] order.
    pub truth: [f64; 3],
    /// The same truths at the training horizon, where it is shorter than the episode and
    /// was measured.
    pub truth_at_horizon: Option<[f64; 3]>,
}

/// The per-decision concordance of a module that cannot tell two choosers apart, or orders
/// them at random.
pub const CHANCE_CONCORDANCE: f64 = 0.5;

/// How a module's ranking of the choosers at a decision agrees with the truth's, over the
/// decisions with two or more choosers.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct RankAgreement {
    /// Decisions with a pair of choosers the truth tells apart.
    pub decisions: usize,
    /// Such pairs, over all those decisions.
    pub pairs: usize,
    /// Of those, pairs the module orders as the truth does.
    pub concordant: usize,
    /// Pairs the module gives the same credit (it cannot tell them apart).
    pub tied: usize,
    /// The mean over decisions of each decision's share of concordant pairs, a tie counting
    /// half (every decision counts once, however many robots chose there); chance is
    /// [`CHANCE_CONCORDANCE`].
    pub mean_concordance: f64,
    /// The 95% bootstrap interval of `mean_concordance` over decisions.
    pub concordance_low: f64,
    /// Its upper end.
    pub concordance_high: f64,
}

/// Spearman's correlation over the choices of one action at decisions with two or more
/// choosers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActionCorrelation {
    /// The action chosen.
    pub action: &'static str,
    /// Such choices.
    pub samples: usize,
    /// `None` where undefined.
    pub spearman: Option<f64>,
}

/// One module's fidelity to one ground truth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fidelity {
    /// The ground truth compared with (to the episode's end).
    pub truth: Truth,
    /// Credited choices compared.
    pub samples: usize,
    /// Of those, the choices at decisions with two or more choosers (the correlations' own).
    pub multi_samples: usize,
    /// Pearson's correlation over the choices at decisions with two or more choosers
    /// (`None` where undefined: no spread in one of the two).
    pub pearson: Option<f64>,
    /// Spearman's, over the same choices (`None` where undefined).
    pub spearman: Option<f64>,
    /// Spearman's over the same choices, per action chosen (pick, charge, park).
    pub by_action: Vec<ActionCorrelation>,
    /// Share of all choices where the module's credit has the truth's sign.
    pub sign_agreement: f64,
    /// How the module ranks the choosers at each decision against the truth: the primary
    /// figure.
    pub rank: RankAgreement,
}

impl Fidelity {
    /// The fidelity of `samples`' module credit to `truth` (to the episode's end).
    pub fn of(samples: &[CreditSample], truth: Truth) -> Fidelity {
        let k = truth_index(truth);
        let module: Vec<f64> = samples.iter().map(|s| s.module).collect();
        let truths: Vec<f64> = samples.iter().map(|s| s.truth[k]).collect();
        Fidelity::between(samples, &module, &truths, truth)
    }

    /// The fidelity of the credits `module` to the credits `truths`, one of each per sample of
    /// `samples` (which say where the decisions are and what was chosen); `truth` names the
    /// reference.
    pub fn between(
        samples: &[CreditSample],
        module: &[f64],
        truths: &[f64],
        truth: Truth,
    ) -> Fidelity {
        let agree = module
            .iter()
            .zip(truths)
            .filter(|(m, t)| sign(**m) == sign(**t))
            .count();
        let mut rank = RankAgreement::default();
        let mut shares = Vec::new();
        let mut start = 0;
        while start < samples.len() {
            // One decision's choosers are consecutive samples.
            let decision = (samples[start].seed, samples[start].step);
            let end = start
                + samples[start..]
                    .iter()
                    .take_while(|s| (s.seed, s.step) == decision)
                    .count();
            let (mut pairs, mut concordant, mut tied) = (0, 0, 0);
            for a in start..end {
                for b in a + 1..end {
                    let t = sign(truths[a] - truths[b]);
                    if t == 0 {
                        continue;
                    }
                    pairs += 1;
                    match sign(module[a] - module[b]) {
                        0 => tied += 1,
                        m if m == t => concordant += 1,
                        _ => {}
                    }
                }
            }
            if pairs > 0 {
                rank.decisions += 1;
                rank.pairs += pairs;
                rank.concordant += concordant;
                rank.tied += tied;
                shares.push((concordant as f64 + 0.5 * tied as f64) / pairs as f64);
            }
            start = end;
        }
        if !shares.is_empty() {
            let (mean, low, high) = mean_ci95(&shares);
            rank.mean_concordance = mean;
            rank.concordance_low = low;
            rank.concordance_high = high;
        }
        let multi: Vec<usize> = (0..samples.len())
            .filter(|&j| samples[j].choosers >= 2)
            .collect();
        let pick = |xs: &[f64], of: &[usize]| -> Vec<f64> { of.iter().map(|&j| xs[j]).collect() };
        let by_action = WarehouseAction::NAMES
            .iter()
            .map(|&action| {
                let of: Vec<usize> = multi
                    .iter()
                    .copied()
                    .filter(|&j| samples[j].action == action)
                    .collect();
                ActionCorrelation {
                    action,
                    samples: of.len(),
                    spearman: spearman(&pick(module, &of), &pick(truths, &of)),
                }
            })
            .collect();
        Fidelity {
            truth,
            samples: samples.len(),
            multi_samples: multi.len(),
            pearson: pearson(&pick(module, &multi), &pick(truths, &multi)),
            spearman: spearman(&pick(module, &multi), &pick(truths, &multi)),
            by_action,
            sign_agreement: agree as f64 / samples.len().max(1) as f64,
            rank,
        }
    }
}

fn truth_index(truth: Truth) -> usize {
    Truth::ALL
        .iter()
        .position(|&t| t == truth)
        .expect("a truth")
}

/// How far two truths agree on the same samples, by the measures a module is judged by: the
/// ceiling any module's fidelity can reach.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TruthAgreement {
    /// What is compared with the reference: another truth (`shapley`), or a truth at the
    /// training horizon (`difference@H`).
    pub compared: String,
    /// The reference (to the episode's end), as [`Fidelity::truth`] names it.
    pub fidelity: Fidelity,
}

/// The truths against each other (difference against aristocrat and Shapley, aristocrat
/// against Shapley, all to the episode's end) and, where measured, each truth at the
/// training horizon against itself to the end.
pub fn truth_agreement(samples: &[CreditSample]) -> Vec<TruthAgreement> {
    let column = |k: usize| -> Vec<f64> { samples.iter().map(|s| s.truth[k]).collect() };
    let mut out = Vec::new();
    for (a, b) in [(0, 1), (0, 2), (1, 2)] {
        out.push(TruthAgreement {
            compared: Truth::ALL[b].name().to_string(),
            fidelity: Fidelity::between(samples, &column(b), &column(a), Truth::ALL[a]),
        });
    }
    if samples.iter().all(|s| s.truth_at_horizon.is_some()) && !samples.is_empty() {
        for (k, truth) in Truth::ALL.into_iter().enumerate() {
            let at_h: Vec<f64> = samples
                .iter()
                .map(|s| s.truth_at_horizon.expect("checked")[k])
                .collect();
            out.push(TruthAgreement {
                compared: format!("{truth}@H"),
                fidelity: Fidelity::between(samples, &at_h, &column(k), truth),
            });
        }
    }
    out
}

/// Sign flips of the difference ground truth between the horizon and the episode's end, for
/// choices of one action.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HorizonBias {
    /// The action chosen.
    pub action: &'static str,
    /// Choices of that action sampled.
    pub samples: usize,
    /// Choices whose D_i has another sign at the horizon than to the episode's end.
    pub sign_flips: usize,
    /// Mean D_i at the training horizon.
    pub mean_at_horizon: f64,
    /// Mean D_i with the branches run to the episode's end.
    pub mean_to_end: f64,
}

impl HorizonBias {
    /// Per action chosen (Park excluded: its D is 0 at every horizon), over the samples
    /// whose truth at the training horizon was measured (none: no rows).
    pub fn of(samples: &[CreditSample]) -> Vec<HorizonBias> {
        let at_h: Vec<(&CreditSample, f64)> = samples
            .iter()
            .filter_map(|s| Some((s, s.truth_at_horizon?[0])))
            .collect();
        if at_h.is_empty() {
            return Vec::new();
        }
        ["pick", "charge"]
            .into_iter()
            .map(|action| {
                let of: Vec<&(&CreditSample, f64)> =
                    at_h.iter().filter(|(s, _)| s.action == action).collect();
                let n = of.len().max(1) as f64;
                HorizonBias {
                    action,
                    samples: of.len(),
                    sign_flips: of
                        .iter()
                        .filter(|(s, h)| sign(*h) != sign(s.truth[0]))
                        .count(),
                    mean_at_horizon: of.iter().map(|(_, h)| h).sum::<f64>() / n,
                    mean_to_end: of.iter().map(|(s, _)| s.truth[0]).sum::<f64>() / n,
                }
            })
            .collect()
    }
}

/// What one measurement cost and found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Measurement {
    /// Every credited choice at the sampled decisions.
    pub samples: Vec<CreditSample>,
    /// Decisions sampled (with at least one chooser).
    pub decisions: usize,
    /// Branches the ground truths simulated.
    pub branches: u64,
}

impl Measurement {
    /// The fidelity of the samples to each ground truth, in [`Truth::ALL`] order.
    pub fn fidelity(&self) -> Vec<Fidelity> {
        Truth::ALL
            .into_iter()
            .map(|t| Fidelity::of(&self.samples, t))
            .collect()
    }
}

/// The decisions of an episode of `len` decisions to sample: `count` of those with a chooser
/// (`has_choice`), evenly spread (all of them when there are fewer).
pub fn sample_decisions(has_choice: &[bool], count: usize) -> Vec<usize> {
    let candidates: Vec<usize> = (0..has_choice.len()).filter(|&t| has_choice[t]).collect();
    if candidates.len() <= count {
        return candidates;
    }
    (0..count)
        .map(|j| candidates[j * candidates.len() / count])
        .collect()
}

/// Measures `module`'s credit for `fleet` against the ground truths on the evaluation
/// episodes `seeds`, at `decisions` sampled decisions of each, the truths' branches run to
/// the episode's end. `at_horizon` also computes the truths at the training horizon, where it
/// is shorter than the episode. The module only reads its critic.
pub fn measure(
    statics: &Arc<Statics>,
    module: &mut dyn CreditModule<WarehouseEnv>,
    fleet: &ActorFleet,
    settings: &TrainSettings,
    seeds: &[u64],
    decisions: usize,
    at_horizon: bool,
) -> Result<Measurement, crate::credit::CreditError> {
    let episode_decisions = statics.episode_ticks.div_ceil(statics.ticks_per_decision) as usize;
    let at_horizon = at_horizon && settings.horizon < episode_decisions;
    let template = WarehouseEnv::new(Arc::clone(statics), 0);
    let episodes: Vec<_> = seeds
        .par_iter()
        .map(|&seed| collect_episode(&template, fleet, seed, sample_seed(seed), true))
        .collect();
    let batch = Batch::new(&template, episodes);
    let ctx = CreditContext {
        fleet,
        gamma: settings.gamma,
        lambda: settings.lambda,
        horizon: settings.horizon,
        scope: settings.scope,
        update: 0,
        fit_critic: false,
    };
    let credit = module.advantages(&batch, &ctx)?;
    let n = batch.n_agents;
    let points: Vec<(usize, usize)> = batch
        .episodes
        .iter()
        .enumerate()
        .flat_map(|(e, ep)| {
            let has_choice: Vec<bool> = (0..ep.len)
                .map(|t| (0..n).any(|i| batch.mask(e, t, i).is_choice()))
                .collect();
            sample_decisions(&has_choice, decisions)
                .into_iter()
                .map(move |t| (e, t))
        })
        .collect();
    let per_point: Vec<(Vec<CreditSample>, u64)> = points
        .par_iter()
        .map(|&(e, t)| {
            let ep = &batch.episodes[e];
            let point = DecisionPoint::of(&batch, e, t).expect("snapshots at every choice");
            let branches = |h: Option<usize>| {
                Branches::new(point, fleet, h, settings.gamma).with_actual(recorded_return(
                    &ep.rewards,
                    t,
                    h,
                    settings.gamma,
                ))
            };
            let mut to_end = branches(None);
            let choosers = point.choosers();
            let phi = to_end.shapley(ep.sample_seed ^ t as u64);
            let mut at_h = at_horizon.then(|| branches(Some(settings.horizon)));
            let phi_h = at_h.as_mut().map(|b| b.shapley(ep.sample_seed ^ t as u64));
            let samples = choosers
                .iter()
                .enumerate()
                .map(|(j, &i)| CreditSample {
                    seed: ep.seed,
                    step: t,
                    robot: i,
                    action: WarehouseAction::NAMES[point.actions[i]],
                    choosers: choosers.len(),
                    module: credit[e][t * n + i] as f64,
                    truth: [to_end.difference(i), to_end.aristocrat(i), phi[j]],
                    truth_at_horizon: at_h
                        .as_mut()
                        .zip(phi_h.as_ref())
                        .map(|(b, phi_h)| [b.difference(i), b.aristocrat(i), phi_h[j]]),
                })
                .collect();
            let simulated = to_end.simulated + at_h.map_or(0, |b| b.simulated);
            (samples, simulated as u64)
        })
        .collect();
    let mut m = Measurement {
        samples: Vec::new(),
        decisions: points.len(),
        branches: 0,
    };
    for (samples, branches) in per_point {
        m.samples.extend(samples);
        m.branches += branches;
    }
    Ok(m)
}

/// A fidelity run could not finish.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FidelityError {
    /// The credit module failed while its signal was measured.
    #[error("module '{module}', seed {seed}: {cause}")]
    Credit {
        /// The module measured.
        module: CreditKind,
        /// The training seed of the run.
        seed: u64,
        /// What went wrong.
        cause: CreditError,
    },
    /// Training stopped early.
    #[error(transparent)]
    Training(#[from] TrainError),
    /// A stop was asked for (Ctrl-C) before the job finished.
    #[error(transparent)]
    Interrupted(#[from] Interrupted),
}

/// Fidelity measured during training, after `episodes` training episodes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CurvePoint {
    /// Training episodes rolled out when measured.
    pub episodes: usize,
    /// Fidelity to each ground truth, in [`Truth::ALL`] order.
    pub fidelity: Vec<Fidelity>,
}

/// One module trained on one seed: its fidelity during and after training, and what the
/// detector found of the fleet.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FidelityRun {
    /// The credit module trained.
    pub module: CreditKind,
    /// Training seed.
    pub seed: u64,
    /// Training episodes (the budget).
    pub episodes: usize,
    /// Fidelity measured during training, one point per measurement.
    pub curve: Vec<CurvePoint>,
    /// On the evaluation episodes, after training.
    pub fidelity: Vec<Fidelity>,
    /// The truths' agreement with each other (and at the horizon with themselves to the
    /// end) on the same samples: the ceiling of any module's fidelity.
    pub truth_agreement: Vec<TruthAgreement>,
    /// Sign flips of D_i between the training horizon and the episode's end, per action
    /// (Pick, Charge); empty when the module trains to the episode's end.
    pub horizon_bias: Vec<HorizonBias>,
    /// Decisions sampled after training (with at least one chooser).
    pub decisions: usize,
    /// Credited choices measured after training.
    pub samples: usize,
    /// Ground-truth branches simulated after training.
    pub branches: u64,
    /// Robots the detector flagged in the trained fleet.
    pub freeloaders: usize,
    /// Orders completed per simulated hour, mean over the evaluation episodes.
    pub orders_per_hour: f64,
    /// Undiscounted team return per episode, mean over the evaluation episodes.
    pub team_return: f64,
    /// Wall time of training, in seconds, without the measurements during training.
    pub train_seconds: f64,
    /// Wall time of the measurement after training, in seconds.
    pub fidelity_seconds: f64,
    /// Every credited choice after training.
    #[serde(skip)]
    pub credit_samples: Vec<CreditSample>,
}

/// The fidelity job: every module of `modules`, trained on every seed of `seeds`.
pub struct FidelityJob<'a> {
    /// The world.
    pub statics: &'a Arc<Statics>,
    /// How every module trains (`[training]`).
    pub training: &'a TrainingConfig,
    /// The freeloader rule applied to the trained fleets.
    pub detector: Detector,
    /// The credit modules.
    pub modules: &'a [CreditKind],
    /// Training seeds.
    pub seeds: &'a [u64],
    /// The detector's evaluation seeds; fidelity after training is measured on the first
    /// `fidelity_episodes` of them, during training on the first.
    pub eval_seeds: &'a [u64],
    /// Evaluation episodes fidelity after training is measured on (at least 1, at most every
    /// evaluation seed).
    pub fidelity_episodes: usize,
    /// Decisions sampled per evaluation episode after training.
    pub decisions: usize,
    /// Measure during training every this many updates (0: never), at `train_decisions`
    /// decisions of one episode.
    pub every: usize,
    /// Decisions sampled in the one episode of each measurement during training.
    pub train_decisions: usize,
    /// Stored fleets, one per module of `modules`, measured instead of trained: their
    /// actors stay as stored and only the module's critic (if any) learns, on the same
    /// budget of batches.
    pub stored: Option<&'a [ActorFleet]>,
}

impl FidelityJob<'_> {
    /// Trains and measures one module on one seed.
    pub fn run_one(&self, module: CreditKind, seed: u64) -> Result<FidelityRun, FidelityError> {
        let settings = TrainSettings::for_module(self.statics, self.training, module, seed);
        let env = WarehouseEnv::new(Arc::clone(self.statics), 0);
        let mut credit = credit::build(module, &env, settings.critic);
        let credit_error = |cause| FidelityError::Credit {
            module,
            seed,
            cause,
        };
        let mut curve = Vec::new();
        let mut curve_error = None;
        let mut measuring = 0.0;
        let updates = settings.episodes.div_ceil(settings.batch_episodes);
        let stored = self.stored.map(|fleets| {
            let k = self.modules.iter().position(|&m| m == module);
            fleets[k.expect("a stored fleet per module")].clone()
        });
        let trained = train_from(
            &env,
            credit.as_mut(),
            &settings,
            stored,
            |log, _, fleet, m| {
                let last = log.update + 1 == updates;
                if self.every == 0
                    || curve_error.is_some()
                    || !((log.update + 1) % self.every == 0 || last)
                {
                    return;
                }
                let started = Instant::now();
                match measure(
                    self.statics,
                    m,
                    fleet,
                    &settings,
                    &self.eval_seeds[..1],
                    self.train_decisions,
                    false,
                ) {
                    Ok(measured) => curve.push(CurvePoint {
                        episodes: log.episodes,
                        fidelity: measured.fidelity(),
                    }),
                    Err(e) => curve_error = Some(e),
                }
                measuring += started.elapsed().as_secs_f64();
            },
        );
        if let Some(e) = curve_error {
            return Err(credit_error(e));
        }
        if let Some(e) = trained.error {
            return Err(e.into());
        }
        interrupt::check()?;
        let started = Instant::now();
        let episodes = self.fidelity_episodes.clamp(1, self.eval_seeds.len());
        let measured = measure(
            self.statics,
            credit.as_mut(),
            &trained.fleet,
            &settings,
            &self.eval_seeds[..episodes],
            self.decisions,
            true,
        )
        .map_err(credit_error)?;
        let fidelity_seconds = started.elapsed().as_secs_f64();
        // With the knockout episodes the detector's contribution rule needs.
        let detection = detect(
            self.statics,
            self.detector,
            &trained.fleet,
            self.eval_seeds,
            true,
            &mut (),
        )?;
        let report = crate::report::FleetReport::new(module.name(), &detection);
        Ok(FidelityRun {
            module,
            seed,
            episodes: settings.episodes,
            curve,
            fidelity: measured.fidelity(),
            truth_agreement: truth_agreement(&measured.samples),
            horizon_bias: HorizonBias::of(&measured.samples),
            decisions: measured.decisions,
            samples: measured.samples.len(),
            branches: measured.branches,
            freeloaders: report.freeloaders.len(),
            orders_per_hour: report.orders_per_hour,
            team_return: report.team_return,
            train_seconds: trained.seconds - measuring,
            fidelity_seconds,
            credit_samples: measured.samples,
        })
    }

    /// Every (seed, module), seeds outermost; `on_run` sees each as it finishes.
    pub fn run(
        &self,
        mut on_run: impl FnMut(&FidelityRun),
    ) -> Result<Vec<FidelityRun>, (Vec<FidelityRun>, FidelityError)> {
        let mut runs = Vec::new();
        for &seed in self.seeds {
            for &module in self.modules {
                match self.run_one(module, seed) {
                    Ok(run) => {
                        on_run(&run);
                        runs.push(run);
                    }
                    Err(e) => return Err((runs, e)),
                }
            }
        }
        Ok(runs)
    }
}

/// Over runs: does a module's fidelity predict how many freeloaders its fleet leaves?
/// Spearman's correlation, across every run, of the final fidelity (Spearman's, to `truth`)
/// with the freeloader count; `None` where undefined.
pub fn fidelity_predicts_freeloaders(runs: &[FidelityRun], truth: Truth) -> Option<f64> {
    let k = Truth::ALL.iter().position(|&t| t == truth)?;
    let pairs: Vec<(f64, f64)> = runs
        .iter()
        .filter_map(|r| Some((r.fidelity[k].spearman?, r.freeloaders as f64)))
        .collect();
    let (x, y): (Vec<f64>, Vec<f64>) = pairs.into_iter().unzip();
    spearman(&x, &y)
}

/// Fidelity (Spearman's correlation with each ground truth) against training episodes, one
/// panel per truth, one line per module: means over the training seeds with 95% intervals.
pub fn fidelity_figure(scenario: &str, runs: &[FidelityRun]) -> Result<String, PlotError> {
    let modules = first_seen(runs.iter().map(|r| r.module));
    let seeds = runs.iter().filter(|r| r.module == modules[0]).count();
    let panels = Truth::ALL
        .iter()
        .enumerate()
        .map(|(k, truth)| Panel {
            title: format!("agreement with the {truth} ground truth"),
            y_label: "Spearman's correlation".into(),
            series: modules
                .iter()
                .map(|&m| {
                    let of: Vec<&FidelityRun> = runs.iter().filter(|r| r.module == m).collect();
                    let mut episodes: Vec<usize> = of
                        .iter()
                        .flat_map(|r| r.curve.iter().map(|p| p.episodes))
                        .collect();
                    episodes.sort_unstable();
                    episodes.dedup();
                    Series::fleet(
                        m.name(),
                        episodes
                            .iter()
                            .filter_map(|&e| {
                                let xs: Vec<f64> = of
                                    .iter()
                                    .flat_map(|r| r.curve.iter().filter(|p| p.episodes == e))
                                    .filter_map(|p| p.fidelity[k].spearman)
                                    .collect();
                                (!xs.is_empty()).then(|| {
                                    let (mean, lo, hi) = mean_ci95(&xs);
                                    (e as f64, mean, lo, hi)
                                })
                            })
                            .collect(),
                    )
                })
                .collect(),
            marks: Vec::new(),
        })
        .collect();
    svg(&Figure {
        title: format!(
            "{scenario}: each module's credit against the simulator's ground truth during training ({seeds} training seeds)"
        ),
        x_label: "training episodes".into(),
        log_x: false,
        ticks_at_data: true,
        interval: format!("means over {seeds} training seeds; error bars: 95% bootstrap intervals"),
        panels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(step: usize, robot: usize, module: f64, truth: f64) -> CreditSample {
        CreditSample {
            seed: 0,
            step,
            robot,
            action: "pick",
            choosers: 2,
            module,
            truth: [truth; 3],
            truth_at_horizon: Some([-truth; 3]),
        }
    }

    #[test]
    fn fidelity_metrics_by_hand() {
        // Decision 0: two choosers the module orders rightly; decision 1: wrongly.
        let samples = [
            sample(0, 0, 2.0, 1.0),
            sample(0, 1, 1.0, -1.0),
            sample(1, 0, -1.0, 0.5),
            sample(1, 1, 0.5, 0.0),
        ];
        let f = Fidelity::of(&samples, Truth::Aristocrat);
        assert_eq!((f.samples, f.multi_samples), (4, 4));
        // Signs: (+,+) (+,-) (-,+) (+,0): one agreement.
        assert_eq!(f.sign_agreement, 0.25);
        assert_eq!(
            (
                f.rank.decisions,
                f.rank.pairs,
                f.rank.concordant,
                f.rank.tied
            ),
            (2, 2, 1, 0)
        );
        assert_eq!(f.rank.mean_concordance, 0.5);
        assert!(f.rank.concordance_low <= 0.5 && 0.5 <= f.rank.concordance_high);
        let p = f.pearson.unwrap();
        let expected = pearson(&[2.0, 1.0, -1.0, 0.5], &[1.0, -1.0, 0.5, 0.0]).unwrap();
        assert_eq!(p, expected);
    }

    #[test]
    fn every_decision_counts_once_in_the_mean_concordance() {
        // Decision 0: three choosers, all three pairs ordered rightly; decision 1: one pair,
        // wrongly. Pairs: 3 of 4 concordant; decisions: (1 + 0) / 2.
        let samples = [
            sample(0, 0, 3.0, 3.0),
            sample(0, 1, 2.0, 2.0),
            sample(0, 2, 1.0, 1.0),
            sample(1, 0, 1.0, 0.0),
            sample(1, 1, 0.0, 1.0),
        ];
        let f = Fidelity::of(&samples, Truth::Difference);
        assert_eq!((f.rank.pairs, f.rank.concordant), (4, 3));
        assert_eq!(f.rank.mean_concordance, 0.5);
    }

    #[test]
    fn one_number_for_every_chooser_ties_every_pair() {
        let samples = [
            sample(0, 0, 3.0, 1.0),
            sample(0, 1, 3.0, -1.0),
            sample(1, 0, -2.0, 0.5),
            sample(1, 1, -2.0, 0.0),
        ];
        let f = Fidelity::of(&samples, Truth::Shapley);
        assert_eq!(f.rank.pairs, 2);
        assert_eq!(f.rank.tied, 2, "the shared reward cannot rank its choosers");
        assert_eq!(f.rank.concordant, 0);
        assert_eq!(
            f.rank.mean_concordance, CHANCE_CONCORDANCE,
            "a tie is chance"
        );
    }

    #[test]
    fn correlations_leave_out_decisions_with_one_chooser() {
        // Two lone choosers whose credit equals the truth, and one decision of two choosers
        // the module orders backwards: pooled, the correlation would be positive.
        let mut samples = vec![
            sample(0, 0, 5.0, 5.0),
            sample(1, 0, -5.0, -5.0),
            sample(2, 0, 1.0, 0.0),
            sample(2, 1, 0.0, 1.0),
        ];
        samples[0].choosers = 1;
        samples[1].choosers = 1;
        let f = Fidelity::of(&samples, Truth::Difference);
        let minus_one = |r: Option<f64>| (r.unwrap() + 1.0).abs() < 1e-12;
        assert_eq!(f.multi_samples, 2);
        assert!(minus_one(f.spearman), "{:?}", f.spearman);
        assert_eq!((f.by_action[0].action, f.by_action[0].samples), ("pick", 2));
        assert!(minus_one(f.by_action[0].spearman));
        assert_eq!(f.rank.mean_concordance, 0.0);
    }

    #[test]
    fn truths_agree_with_themselves_and_the_horizon_is_compared_to_the_end() {
        let samples = [
            sample(0, 0, 0.0, 1.0),
            sample(0, 1, 0.0, -1.0),
            sample(1, 0, 0.0, 0.5),
            sample(1, 1, 0.0, 2.0),
        ];
        let agreement = truth_agreement(&samples);
        // Three pairs of truths (all equal here), then each truth at H (negated here).
        assert_eq!(agreement.len(), 6);
        for a in &agreement[..3] {
            assert_eq!(a.fidelity.rank.mean_concordance, 1.0, "{}", a.compared);
        }
        assert_eq!(agreement[3].compared, "difference@H");
        assert_eq!(agreement[3].fidelity.rank.mean_concordance, 0.0);
    }

    #[test]
    fn no_spread_means_no_correlation_not_nan() {
        let samples = [sample(0, 0, 1.0, 1.0), sample(1, 0, 1.0, 2.0)];
        let f = Fidelity::of(&samples, Truth::Difference);
        assert_eq!(f.pearson, None);
        assert_eq!(f.spearman, None);
    }

    #[test]
    fn horizon_sign_flips_are_counted_per_action() {
        let mut samples = vec![sample(0, 0, 0.0, 1.0), sample(1, 0, 0.0, 0.0)];
        samples[1].action = "charge";
        samples[1].truth = [-0.2; 3];
        samples[1].truth_at_horizon = Some([-0.5; 3]);
        let bias = HorizonBias::of(&samples);
        assert_eq!(bias[0].action, "pick");
        assert_eq!((bias[0].samples, bias[0].sign_flips), (1, 1));
        assert_eq!((bias[1].samples, bias[1].sign_flips), (1, 0));
    }

    #[test]
    fn decisions_are_sampled_evenly_among_those_with_a_choice() {
        let has = [true, false, true, true, false, true, true, true];
        assert_eq!(sample_decisions(&has, 10), vec![0, 2, 3, 5, 6, 7]);
        assert_eq!(sample_decisions(&has, 3), vec![0, 3, 6]);
    }
}
