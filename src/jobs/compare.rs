//! The main job: train a fleet with each credit module, evaluate every trained fleet and the
//! scripted heuristic on the same evaluation seeds with the freeloader detector, compare.

use crate::credit::{CreditContext, CreditError, CreditKind, CreditModule};
use crate::detect::{Detection, Detector, Flag, detect, episode_shapley};
use crate::env::WarehouseEnv;
use crate::experiment::Experiment;
use crate::interrupt::Interrupted;
use crate::plan::ReferencePolicy;
use crate::policy::{ActorFleet, FleetPolicy, ScriptedKind, ScriptedPolicy, sample_seed};
use crate::record::EpisodeCapture;
use crate::report::{FleetReport, RunReport};
use crate::rollout::{Batch, EpisodeRecorder, EpisodeSummary};
use crate::sim::Statics;
use crate::train::{TrainError, TrainSettings, Trained, UpdateLog, train_warehouse};
use std::sync::Arc;

/// What to compare.
pub struct Compare<'a> {
    /// The world of `experiment.scenario`.
    pub statics: &'a Arc<Statics>,
    /// `training.credit` names the modules, each trained once with `training.episodes` from
    /// the first training seed; fleets are evaluated on the evaluation seeds.
    pub experiment: &'a Experiment,
    /// Stored fleets to evaluate instead of training, one per module of `training.credit`.
    pub stored: Option<Vec<ActorFleet>>,
    /// Capture every fleet's first evaluation episode (and trained fleets' credit signal on
    /// it) for a recording.
    pub capture: bool,
    /// Also measure every robot's episode Shapley value (`Some(orderings)`: sampled with
    /// that many orderings where it is not exact).
    pub episode_shapley: Option<usize>,
}

/// What the job tells its caller as it goes. Every hook defaults to nothing.
pub trait Progress {
    /// A module starts training for `episodes` episodes.
    fn training_started(&mut self, _module: CreditKind, _episodes: usize) {}
    /// A module finished one update: its log line and the batch it learned from.
    fn update(&mut self, _module: CreditKind, _log: &UpdateLog, _batch: &Batch<WarehouseEnv>) {}
    /// A module finished training, as far as it got (the place to store the fleet).
    fn trained(&mut self, _module: CreditKind, _trained: &Trained) {}
}

impl Progress for () {}

/// A fleet's first evaluation episode, as a recording shows it.
pub struct Captured {
    /// The fleet's root entity path.
    pub root: String,
    /// The evaluated episode.
    pub episode: EpisodeCapture,
    /// The robots the detector flagged in the fleet.
    pub flags: Vec<Flag>,
    /// The module's credit signal per decision and robot (trained fleets).
    pub credit: Option<Result<Vec<f32>, CreditError>>,
}

/// The job's result.
pub struct Comparison {
    /// The heuristic first, then the experiment's reference fleets, then each module's fleet.
    pub report: RunReport,
    /// Empty unless [`Compare::capture`].
    pub captured: Vec<Captured>,
    /// The modules whose training stopped early (their fleets were evaluated as trained so
    /// far).
    pub stopped: Vec<(CreditKind, TrainError)>,
    /// Each module's fleet trained to its budget without error (not the stored ones), the
    /// fleets worth saving.
    pub trained: Vec<(CreditKind, ActorFleet)>,
    /// An interrupt stopped the job: `report` has the fleets finished before it
    /// (`report.partial`).
    pub interrupted: bool,
}

impl Compare<'_> {
    /// Trains (or loads) every module's fleet, evaluates it and the heuristic, and compares them;
    /// an interrupt stops it between fleets.
    pub fn run(mut self, progress: &mut impl Progress) -> Comparison {
        let statics = self.statics;
        let experiment = self.experiment;
        let t = &experiment.training;
        let eval_seeds = experiment.eval_seeds();
        let mut captured = Vec::new();
        let mut stored = self.stored.take().map(Vec::into_iter);
        let seed = experiment.eval_seed;
        let heuristic = ScriptedPolicy::new(ScriptedKind::Heuristic, &experiment.heuristic);
        let mut fleets = Vec::new();
        let mut stopped = Vec::new();
        let mut complete = Vec::new();
        let finish = |fleets, captured, stopped, trained, interrupted| Comparison {
            report: RunReport {
                scenario: statics.config().name.clone(),
                version: statics.config().version,
                seed,
                episodes: eval_seeds.len(),
                fleets,
                partial: interrupted,
            },
            captured,
            stopped,
            trained,
            interrupted,
        };
        let Ok((report, capture)) = self.evaluate("heuristic", &heuristic, &eval_seeds) else {
            return finish(fleets, captured, stopped, complete, true);
        };
        captured.extend(capture);
        fleets.push(report);
        for &kind in &experiment.references {
            let reference = ReferencePolicy::new(kind, &experiment.heuristic);
            let Ok((mut report, capture)) =
                self.evaluate(kind.name(), reference.as_policy(), &eval_seeds)
            else {
                return finish(fleets, captured, stopped, complete, true);
            };
            report.simulated_decisions = reference.cost().map(|c| c.decisions());
            captured.extend(capture);
            fleets.push(report);
        }
        for &module in &t.credit {
            let settings = TrainSettings::for_module(statics, t, module, experiment.seeds.first());
            let (fleet, mut trained) = match stored.as_mut().and_then(Iterator::next) {
                Some(fleet) => (fleet, None),
                None => {
                    progress.training_started(module, settings.episodes);
                    let (trained, credit) =
                        train_warehouse(statics, module, &settings, |log, batch| {
                            progress.update(module, log, batch)
                        });
                    progress.trained(module, &trained);
                    match &trained.error {
                        // Interrupted: the module is not finished, so it is not reported.
                        Some(TrainError::Interrupted { .. }) => {
                            return finish(fleets, captured, stopped, complete, true);
                        }
                        Some(e) => stopped.push((module, e.clone())),
                        None => complete.push((module, trained.fleet.clone())),
                    }
                    (trained.fleet.clone(), Some((trained, credit)))
                }
            };
            let root = module.name();
            let evaluated = match &mut trained {
                Some((_, credit)) => {
                    self.evaluate_trained(root, &fleet, credit.as_mut(), &settings, &eval_seeds)
                }
                None => self.evaluate(root, &fleet, &eval_seeds),
            };
            let Ok((mut report, capture)) = evaluated else {
                complete.retain(|(m, _)| *m != module);
                return finish(fleets, captured, stopped, complete, true);
            };
            if let Some((trained, _)) = &trained {
                report.train_seconds = Some(trained.seconds);
                report.train_error = trained.error.as_ref().map(|e| e.to_string());
            }
            captured.extend(capture);
            fleets.push(report);
        }
        finish(fleets, captured, stopped, complete, false)
    }

    /// Measures the episode Shapley value into `detection` if asked.
    fn add_episode_shapley(
        &self,
        detection: &mut Detection,
        policy: &dyn FleetPolicy<WarehouseEnv>,
        seeds: &[u64],
    ) -> Result<(), Interrupted> {
        if let Some(orderings) = self.episode_shapley {
            detection.episode_shapley =
                Some(episode_shapley(self.statics, policy, seeds, orderings)?);
        }
        Ok(())
    }

    fn detector(&self) -> Detector {
        Detector::new(&self.experiment.detector)
    }

    /// A fleet's report (knockout marginals included) and, if capturing, its first episode
    /// under `root` with the detector's flags.
    fn evaluate(
        &self,
        root: &str,
        policy: &dyn FleetPolicy<WarehouseEnv>,
        seeds: &[u64],
    ) -> Result<(FleetReport, Option<Captured>), Interrupted> {
        let env = WarehouseEnv::new(Arc::clone(self.statics), seeds[0]);
        let mut capture = self.capture.then(|| EpisodeCapture::new(&env));
        let mut detection = detect(
            self.statics,
            self.detector(),
            policy,
            seeds,
            true,
            &mut capture,
        )?;
        self.add_episode_shapley(&mut detection, policy, seeds)?;
        let captured = capture.map(|episode| Captured {
            root: root.into(),
            flags: detection.flags(),
            episode,
            credit: None,
        });
        Ok((FleetReport::new(&policy.name(), &detection), captured))
    }

    /// As [`Compare::evaluate`], and when capturing, the module's credit signal on the
    /// captured episode, from the same run of it.
    fn evaluate_trained(
        &self,
        root: &str,
        fleet: &ActorFleet,
        module: &mut dyn CreditModule<WarehouseEnv>,
        settings: &TrainSettings,
        seeds: &[u64],
    ) -> Result<(FleetReport, Option<Captured>), Interrupted> {
        let env = WarehouseEnv::new(Arc::clone(self.statics), seeds[0]);
        let mut observers = self.capture.then(|| {
            (
                EpisodeCapture::new(&env),
                EpisodeRecorder::new(
                    &env,
                    seeds[0],
                    sample_seed(seeds[0]),
                    module.needs_snapshots(),
                ),
            )
        });
        let mut detection = detect(
            self.statics,
            self.detector(),
            fleet,
            seeds,
            true,
            &mut observers,
        )?;
        self.add_episode_shapley(&mut detection, fleet, seeds)?;
        let report = FleetReport::new(&fleet.name, &detection);
        let captured = observers.map(|(episode, recorder)| {
            let batch = Batch::new(&env, vec![recorder.finish()]);
            Captured {
                root: root.into(),
                flags: detection.flags(),
                episode,
                credit: Some(credit_signal(module, fleet, settings, &batch)),
            }
        });
        Ok((report, captured))
    }
}

/// The credit signal a trained module gives each robot at each decision of a one-episode
/// batch (`t * n + i`), its critic left as trained.
pub fn credit_signal(
    module: &mut dyn CreditModule<WarehouseEnv>,
    fleet: &ActorFleet,
    settings: &TrainSettings,
    batch: &Batch<WarehouseEnv>,
) -> Result<Vec<f32>, CreditError> {
    let ctx = CreditContext {
        fleet,
        gamma: settings.gamma,
        lambda: settings.lambda,
        horizon: settings.horizon,
        scope: settings.scope,
        update: usize::MAX,
        fit_critic: false,
    };
    Ok(module.advantages(batch, &ctx)?.remove(0))
}

/// Orders/hour and freeloader count of a batch of training episodes (training curves).
pub fn batch_figures(detector: Detector, batch: &Batch<WarehouseEnv>) -> (f64, f64) {
    let summaries: Vec<EpisodeSummary> = batch
        .episodes
        .iter()
        .map(|ep| {
            EpisodeSummary::of_world(
                ep.final_env.world(),
                ep.seed,
                ep.rewards.iter().sum(),
                ep.len,
            )
        })
        .collect();
    let detection = detector.judge(summaries, None, None);
    let report = FleetReport::new("training", &detection);
    (report.orders_per_hour, detection.freeloaders.len() as f64)
}
