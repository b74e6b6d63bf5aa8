//! `tune`: each method's own operating point, chosen on tuning seeds with the same budget for
//! every method.
//!
//! Every method gets `trials` settings to try: trial 0 is the experiment's settings as they
//! are, the others draws from the method's own search space ([`search_space`]). Each trial
//! trains the method on every tuning seed at the experiment's budget and evaluates each fleet
//! on the experiment's evaluation episodes; its objective is the mean evaluation return over
//! those fleets (the one return every module trains on). The best trial's settings become the
//! method's `[training.modules.NAME]` table ([`tuned_experiment`]). The same number of
//! trials, tuning seeds, training episodes and evaluation episodes for every method is the
//! equal tuning budget; the re-simulating modules see more simulation per trial, which the
//! trial rows report (`decisions_simulated`).
//!
//! A tune's CSV ([`TuneCsv`]) gets each (trial, seed) run as it finishes, and an existing one
//! made under the same world and settings is resumed: its runs are not trained again, so an
//! interrupted or killed tune loses only the runs under way, and the resumed tune chooses as
//! an uninterrupted one would (returns are kept to full precision).

use super::sweep_csv::{RunsFile, RunsOf, SweepCsvError};
use crate::detect::Detector;
use crate::experiment::{Experiment, ModuleSettings};
use crate::files::AtomicFile;
use crate::interrupt::Interrupted;
use crate::scenario::{CreditKind, UnknownCreditKind, limits};
use crate::sim::Statics;
use crate::train::{TrainError, TrainSettings, train_warehouse};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::fmt::Write;
use std::io::Write as _;
use std::path::Path;
use std::sync::Arc;

/// One hyperparameter of a search space and the values it may take.
pub struct Param {
    /// Its key in `[training]` (and in `[training.modules.NAME]`).
    pub key: &'static str,
    /// The values tried.
    pub values: &'static [f64],
    set: fn(&mut ModuleSettings, f64),
}

impl Param {
    /// Sets this key of `m` to `v`.
    pub fn set(&self, m: &mut ModuleSettings, v: f64) {
        (self.set)(m, v)
    }
}

const LR_ACTOR: Param = Param {
    key: "lr_actor",
    values: &[0.005, 0.01, 0.02, 0.05, 0.1],
    set: |m, v| m.lr_actor = Some(v),
};
const BATCH: Param = Param {
    key: "batch_episodes",
    values: &[1.0, 2.0, 4.0],
    set: |m, v| m.batch_episodes = Some(v as usize),
};
const ENTROPY: Param = Param {
    key: "entropy",
    values: &[0.001, 0.01, 0.03],
    set: |m, v| m.entropy = Some(v),
};
const LR_CRITIC: Param = Param {
    key: "lr_critic",
    values: &[0.0005, 0.002, 0.005],
    set: |m, v| m.lr_critic = Some(v),
};
const LAMBDA: Param = Param {
    key: "lambda",
    values: &[0.6, 0.8, 0.95],
    set: |m, v| m.lambda = Some(v),
};
const PPO_CLIP: Param = Param {
    key: "ppo_clip",
    values: &[0.1, 0.2, 0.3],
    set: |m, v| m.ppo_clip = Some(v),
};
const PPO_EPOCHS: Param = Param {
    key: "ppo_epochs",
    values: &[2.0, 4.0, 8.0],
    set: |m, v| m.ppo_epochs = Some(v as usize),
};
const ANNEAL: Param = Param {
    key: "epsilon_anneal_episodes",
    values: &[10.0, 20.0, 40.0],
    set: |m, v| m.epsilon_anneal_episodes = Some(v as usize),
};
const EPSILON_FINISH: Param = Param {
    key: "epsilon_finish",
    values: &[0.01, 0.05, 0.1],
    set: |m, v| m.epsilon_finish = Some(v),
};
const TARGET_PERIOD: Param = Param {
    key: "target_period",
    values: &[2.0, 5.0, 10.0],
    set: |m, v| m.target_period = Some(v as usize),
};
const MIXER_EMBED: Param = Param {
    key: "mixer_embed",
    values: &[16.0, 32.0, 64.0],
    set: |m, v| m.mixer_embed = Some(v as usize),
};

/// The hyperparameters `tune` searches for `kind`, and their values. Every policy-gradient
/// method: the actors' step, the batch and the entropy bonus; with a learned critic, its
/// step and (bootstrapping critics) lambda; PPO: its clip and epochs; the value-decomposition
/// methods: their networks' step, the batch, the epsilon schedule and the target period, and
/// QMIX its mixing width.
pub fn search_space(kind: CreditKind) -> Vec<&'static Param> {
    use CreditKind::*;
    match kind {
        Difference | Aristocrat | Shapley => vec![&LR_ACTOR, &BATCH, &ENTROPY],
        Shared => vec![&LR_ACTOR, &BATCH, &ENTROPY, &LR_CRITIC],
        SharedTd | Coma | ShapleyQ => vec![&LR_ACTOR, &BATCH, &ENTROPY, &LR_CRITIC, &LAMBDA],
        Mappo | Ippo => vec![
            &LR_ACTOR,
            &BATCH,
            &ENTROPY,
            &LR_CRITIC,
            &LAMBDA,
            &PPO_CLIP,
            &PPO_EPOCHS,
        ],
        Vdn => vec![&LR_CRITIC, &BATCH, &ANNEAL, &EPSILON_FINISH, &TARGET_PERIOD],
        Qmix => vec![
            &LR_CRITIC,
            &BATCH,
            &ANNEAL,
            &EPSILON_FINISH,
            &TARGET_PERIOD,
            &MIXER_EMBED,
        ],
    }
}

/// One trial's settings: the (key, value) pairs drawn, empty for trial 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Draw(pub Vec<(&'static str, f64)>);

impl Draw {
    /// The module table of this draw.
    pub fn settings(&self, kind: CreditKind) -> ModuleSettings {
        let mut m = ModuleSettings::default();
        for &(key, v) in &self.0 {
            let p = search_space(kind)
                .into_iter()
                .find(|p| p.key == key)
                .expect("a draw's keys are its space's");
            p.set(&mut m, v);
        }
        m
    }

    /// `key=value;...`, or `as the experiment` for trial 0.
    pub fn describe(&self) -> String {
        match self.0.is_empty() {
            true => "as the experiment".into(),
            false => self
                .0
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(";"),
        }
    }
}

/// The `trials` settings `kind` tries: the experiment's own, then draws (each key uniform over
/// its values, from `seed` and the method's name, so a method's draws do not depend on which
/// other methods are tuned).
pub fn draws(kind: CreditKind, trials: usize, seed: u64) -> Vec<Draw> {
    let name = kind.name().bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ name);
    let space = search_space(kind);
    let mut out = vec![Draw(Vec::new())];
    // Distinct draws while the space has them (a repeat would spend a trial twice), then
    // repeats.
    let mut attempts = 0;
    while out.len() < trials {
        let draw = Draw(
            space
                .iter()
                .map(|p| (p.key, p.values[rng.random_range(0..p.values.len())]))
                .collect(),
        );
        attempts += 1;
        if !out.contains(&draw) || attempts > 1000 * trials {
            out.push(draw);
        }
    }
    out.truncate(trials);
    out
}

/// One (trial, tuning seed) of a method, as a tune's CSV holds it.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialRun {
    /// The method.
    pub module: CreditKind,
    /// The training budget, episodes.
    pub episodes: usize,
    /// The trial's index (0: the experiment's settings).
    pub trial: usize,
    /// The trial's settings, as [`Draw::describe`] writes them.
    pub settings: String,
    /// The tuning seed.
    pub seed: u64,
    /// Mean evaluation return of the trained fleet (`None`: training failed, see `error`).
    pub team_return: Option<f64>,
    /// Mean orders per hour of the trained fleet.
    pub orders_per_hour: Option<f64>,
    /// Decisions the method re-simulated in counterfactual branches.
    pub decisions_simulated: u64,
    /// Why training stopped early, if it did.
    pub error: Option<String>,
}

/// A method's trials, and the one chosen.
#[derive(Debug, Clone, PartialEq)]
pub struct Tuned {
    /// The method.
    pub module: CreditKind,
    /// Each trial's settings.
    pub draws: Vec<Draw>,
    /// Every trial's runs, trial-major then seed.
    pub runs: Vec<TrialRun>,
    /// Each trial's objective: the mean return over its seeds (`None` if a run failed).
    pub objective: Vec<Option<f64>>,
    /// The index of the best trial (ties: the lower index, so the experiment's settings win
    /// a tie).
    pub chosen: usize,
}

impl Tuned {
    /// The chosen trial's settings.
    pub fn chosen_draw(&self) -> &Draw {
        &self.draws[self.chosen]
    }
}

/// Tunes `kind` on the experiment's training seeds: `trials` settings, each trained on every
/// seed at `training.episodes` and evaluated with `detector` on `eval_seeds`. A run in `done`
/// (the same method, budget, trial, settings and seed) is taken as it is; every other run is
/// given to `on_run` as it finishes. Runs in parallel; the result does not depend on the
/// thread count, nor on which runs came from `done`.
#[allow(clippy::too_many_arguments)] // the job's inputs, each one its own
pub fn tune<E: From<Interrupted> + Send>(
    statics: &Arc<Statics>,
    experiment: &Experiment,
    detector: Detector,
    kind: CreditKind,
    trials: usize,
    eval_seeds: &[u64],
    done: &[TrialRun],
    on_run: impl Fn(&TrialRun) -> Result<(), E> + Sync,
) -> Result<Tuned, E> {
    let seeds = experiment.seeds.to_vec();
    let episodes = experiment.training.episodes;
    let draws = draws(kind, trials, experiment.eval_seed);
    let jobs: Vec<(usize, u64)> = (0..draws.len())
        .flat_map(|k| seeds.iter().map(move |&s| (k, s)))
        .collect();
    let runs: Vec<TrialRun> = jobs
        .par_iter()
        .map(|&(k, seed)| {
            let draw = &draws[k];
            let described = draw.describe();
            let key = (kind, episodes, k, described.as_str(), seed);
            if let Some(r) = done.iter().find(|r| r.key() == key) {
                return Ok(r.clone());
            }
            let mut t = experiment.training.clone();
            t.modules.insert(kind, draw.settings(kind));
            let settings = TrainSettings::for_module(statics, &t, kind, seed);
            let (trained, module) = train_warehouse(statics, kind, &settings, |_, _| {});
            let mut run = TrialRun {
                module: kind,
                episodes,
                trial: k,
                settings: described,
                seed,
                team_return: None,
                orders_per_hour: None,
                decisions_simulated: module.simulated().decisions,
                error: None,
            };
            match trained.error {
                Some(TrainError::Interrupted { .. }) => return Err(Interrupted.into()),
                Some(e) => run.error = Some(e.to_string()),
                None => {
                    let report =
                        super::evaluate(statics, detector, &trained.fleet, eval_seeds, false)?;
                    run.team_return = Some(report.team_return);
                    run.orders_per_hour = Some(report.orders_per_hour);
                }
            }
            on_run(&run)?;
            Ok(run)
        })
        .collect::<Result<_, E>>()?;
    let objective: Vec<Option<f64>> = runs
        .chunks(seeds.len())
        .map(|trial| {
            let returns: Option<Vec<f64>> = trial.iter().map(|r| r.team_return).collect();
            returns.map(|r| r.iter().sum::<f64>() / r.len() as f64)
        })
        .collect();
    let mut chosen = 0;
    for (k, o) in objective.iter().enumerate() {
        if let (Some(o), best) = (o, objective[chosen])
            && best.is_none_or(|b| *o > b)
        {
            chosen = k;
        }
    }
    Ok(Tuned {
        module: kind,
        draws,
        runs,
        objective,
        chosen,
    })
}

/// The experiment file `tune` writes: it extends `parent` (the experiment tuned) and gives
/// each tuned method its chosen settings, with every trial's objective in comments.
pub fn tuned_experiment(parent: &str, command: &str, tuned: &[Tuned]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# Each method's own settings, chosen by `tune` on tuning seeds (the objective: mean\n\
         # evaluation return over the tuning seeds' fleets; trial 0 is the experiment's settings).\n\
         # Made by: {command}\n\
         extends = \"{parent}\""
    );
    for t in tuned {
        let _ = writeln!(out, "\n# {}: trials (objective, settings)", t.module);
        for (k, (o, draw)) in t.objective.iter().zip(&t.draws).enumerate() {
            let o = o.map_or("failed".into(), |o| format!("{o:.3}"));
            let mark = if k == t.chosen { "  <- chosen" } else { "" };
            let _ = writeln!(out, "#   {k}: {o}, {}{mark}", draw.describe());
        }
        let _ = writeln!(out, "[training.modules.{}]", t.module);
        for (key, v) in &t.chosen_draw().0 {
            let _ = writeln!(out, "{key} = {}", toml_number(*v));
        }
    }
    out
}

/// A value as TOML writes it: an integer where the key takes one.
fn toml_number(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() >= 1.0 {
        format!("{}", v as i64)
    } else {
        format!("{v}")
    }
}

/// The first line of a tune's CSV: what its runs were made under (the world, its version and
/// the settings' fingerprint, as a sweep CSV's), then the run: method, training episodes,
/// trial, the trial's settings, tuning seed, mean evaluation return (full precision), orders
/// per hour, decisions re-simulated, and why training stopped early if it did.
pub const TUNE_HEADER: &str = "scenario,version,settings,module,episodes,trial,trial_settings,seed,return,orders_per_hour,decisions_simulated,error";

impl TrialRun {
    fn key(&self) -> (CreditKind, usize, usize, &str, u64) {
        (
            self.module,
            self.episodes,
            self.trial,
            &self.settings,
            self.seed,
        )
    }

    /// The CSV line (without the world's columns or the newline).
    fn fields(&self) -> String {
        let error = self.error.as_deref().unwrap_or("");
        format!(
            "{},{},{},{},{},{},{},{},{}",
            self.module,
            self.episodes,
            self.trial,
            self.settings,
            self.seed,
            self.team_return.map_or(String::new(), |v| format!("{v}")),
            self.orders_per_hour
                .map_or(String::new(), |v| format!("{v:.2}")),
            self.decisions_simulated,
            error.replace([',', '\n', '\r'], ";")
        )
    }

    /// A CSV line's run columns (after the world's three) as a run.
    fn parse(f: &[&str]) -> Result<TrialRun, String> {
        let number = |x: &str, what: &str| -> Result<Option<f64>, String> {
            match x {
                "" => Ok(None),
                x => match x.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(Some(v)),
                    _ => Err(format!(
                        "{what} `{}` is not a finite number",
                        limits::excerpt(x)
                    )),
                },
            }
        };
        let count = |x: &str, what: &str| {
            x.parse()
                .map_err(|_| format!("{what} `{}` is not a count", limits::excerpt(x)))
        };
        let run = TrialRun {
            module: f[0].parse().map_err(|e: UnknownCreditKind| e.to_string())?,
            episodes: count(f[1], "episodes")?,
            trial: count(f[2], "trial")?,
            settings: f[3].to_string(),
            seed: f[4]
                .parse()
                .map_err(|_| format!("seed `{}` is not a seed", limits::excerpt(f[4])))?,
            team_return: number(f[5], "return")?,
            orders_per_hour: number(f[6], "orders_per_hour")?,
            decisions_simulated: f[7].parse().map_err(|_| {
                format!(
                    "decisions_simulated `{}` is not a count",
                    limits::excerpt(f[7])
                )
            })?,
            error: (!f[8].is_empty()).then(|| f[8].to_string()),
        };
        if run.orders_per_hour.is_some_and(|o| o < 0.0) {
            return Err("orders_per_hour is negative".into());
        }
        if run.team_return.is_some() == run.error.is_some() {
            return Err("a run has a return or an error, one of the two".into());
        }
        Ok(run)
    }
}

/// A tune's CSV open for appending: each (trial, seed) run is appended as it finishes; when
/// the tune is done the file is rewritten in the tune's order ([`TuneCsv::finish`]), so it
/// does not depend on which run finished first.
pub struct TuneCsv {
    file: RunsFile,
    of: RunsOf,
    /// The runs the file held when it was opened, in its order.
    earlier: Vec<TrialRun>,
}

impl TuneCsv {
    /// Opens (or creates) the CSV for runs made under `of`, and returns the runs already in
    /// it. A run of another world or under other settings is an error (naming the line), and
    /// so is a CSV another tune holds open.
    pub fn open(path: &Path, of: &RunsOf) -> Result<(TuneCsv, Vec<TrialRun>), SweepCsvError> {
        let mut earlier: Vec<TrialRun> = Vec::new();
        let mut seen: Vec<usize> = Vec::new();
        let file = RunsFile::open(path, TUNE_HEADER, "tune", false, |at, line| {
            let all: Vec<&str> = line.split(',').collect();
            if all.len() != 12 {
                return Err(format!("expected 12 fields, found {}", all.len()));
            }
            let version: u32 = all[1]
                .parse()
                .map_err(|_| format!("version `{}` is not a number", limits::excerpt(all[1])))?;
            of.admits(all[0], version, all[2], "tune")?;
            let run = TrialRun::parse(&all[3..])
                .map_err(|e| format!("`{}`: {e}", limits::excerpt(line)))?;
            match earlier.iter().position(|r| r.key() == run.key()) {
                Some(i) if earlier[i] != run => Err(format!(
                    "the same run as line {} ({} trial {} seed {}) with different figures; remove one",
                    seen[i], run.module, run.trial, run.seed
                )),
                Some(_) => Ok(()),
                None => {
                    earlier.push(run);
                    seen.push(at);
                    Ok(())
                }
            }
        })?;
        let done = earlier.clone();
        let csv = TuneCsv {
            file,
            of: of.clone(),
            earlier,
        };
        Ok((csv, done))
    }

    fn line(&self, run: &TrialRun) -> String {
        format!(
            "{},{},{},{}\n",
            self.of.scenario,
            self.of.version,
            self.of.settings,
            run.fields()
        )
    }

    /// Appends one finished run as one write, synced.
    pub fn append(&mut self, run: &TrialRun) -> Result<(), SweepCsvError> {
        let line = self.line(run);
        self.file.append(&line)
    }

    /// Rewrites the file whole (a temporary file renamed over it) in the tune's order: the
    /// tuned methods' runs, method by method, trial-major then seed, then any other runs the
    /// file held (other methods, budgets, settings or seeds) as they were.
    pub fn finish(self, tuned: &[Tuned]) -> Result<(), SweepCsvError> {
        let mut text = format!("{TUNE_HEADER}\n");
        let written: Vec<&TrialRun> = tuned.iter().flat_map(|t| &t.runs).collect();
        let others = (self.earlier.iter()).filter(|r| !written.iter().any(|w| w.key() == r.key()));
        for r in written.iter().copied().chain(others) {
            text.push_str(&self.line(r));
        }
        let io = |source| SweepCsvError::Io {
            path: self.file.path().to_path_buf(),
            source,
        };
        let mut out = AtomicFile::create(self.file.path()).map_err(io)?;
        out.write_all(text.as_bytes())
            .and_then(|_| out.commit())
            .map_err(io)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_method_gets_the_same_number_of_trials_and_the_first_is_the_experiments() {
        for kind in CreditKind::ALL {
            let d = draws(kind, 6, 1);
            assert_eq!(d.len(), 6, "{kind}");
            assert!(d[0].0.is_empty());
            for draw in &d[1..] {
                let keys: Vec<&str> = draw.0.iter().map(|(k, _)| *k).collect();
                let space: Vec<&str> = search_space(kind).iter().map(|p| p.key).collect();
                assert_eq!(keys, space, "{kind}");
                // Every value drawn is in its space, and sets the key it names.
                let m = draw.settings(kind);
                let base = crate::experiment::TrainingConfig::default();
                m.apply(&base).validate().unwrap();
            }
            // No trial repeats another (the spaces have more than 6 points).
            for (k, a) in d.iter().enumerate() {
                assert!(!d[k + 1..].contains(a), "{kind}: a repeated trial");
            }
            // A method's draws do not depend on the others'.
            assert_eq!(draws(kind, 6, 1), d);
            assert_ne!(draws(kind, 6, 2), d);
        }
    }
}
