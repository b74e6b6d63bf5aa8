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

use crate::detect::Detector;
use crate::experiment::{Experiment, ModuleSettings};
use crate::interrupt::Interrupted;
use crate::scenario::CreditKind;
use crate::sim::Statics;
use crate::train::{TrainError, TrainSettings, train_warehouse};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::fmt::Write;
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

/// One (trial, tuning seed) of a method.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialRun {
    /// The method.
    pub module: CreditKind,
    /// The trial's index (0: the experiment's settings).
    pub trial: usize,
    /// The trial's settings.
    pub draw: Draw,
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
        &self.runs[self.chosen * self.runs.len() / self.objective.len()].draw
    }
}

/// Tunes `kind` on the experiment's training seeds: `trials` settings, each trained on every
/// seed at `training.episodes` and evaluated with `detector` on `eval_seeds`. Runs in
/// parallel; the result does not depend on the thread count.
pub fn tune(
    statics: &Arc<Statics>,
    experiment: &Experiment,
    detector: Detector,
    kind: CreditKind,
    trials: usize,
    eval_seeds: &[u64],
) -> Result<Tuned, Interrupted> {
    let seeds = experiment.seeds.to_vec();
    let draws = draws(kind, trials, experiment.eval_seed);
    let jobs: Vec<(usize, u64)> = (0..draws.len())
        .flat_map(|k| seeds.iter().map(move |&s| (k, s)))
        .collect();
    let runs: Vec<TrialRun> = jobs
        .par_iter()
        .map(|&(k, seed)| {
            let draw = &draws[k];
            let mut t = experiment.training.clone();
            t.modules.insert(kind, draw.settings(kind));
            let settings = TrainSettings::for_module(statics, &t, kind, seed);
            let (trained, module) = train_warehouse(statics, kind, &settings, |_, _| {});
            let mut run = TrialRun {
                module: kind,
                trial: k,
                draw: draw.clone(),
                seed,
                team_return: None,
                orders_per_hour: None,
                decisions_simulated: module.simulated().decisions,
                error: None,
            };
            match trained.error {
                Some(TrainError::Interrupted { .. }) => return Err(Interrupted),
                Some(e) => {
                    run.error = Some(e.to_string());
                    return Ok(run);
                }
                None => {}
            }
            let report = super::evaluate(statics, detector, &trained.fleet, eval_seeds, false)?;
            run.team_return = Some(report.team_return);
            run.orders_per_hour = Some(report.orders_per_hour);
            Ok(run)
        })
        .collect::<Result<_, _>>()?;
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
        for (k, o) in t.objective.iter().enumerate() {
            let draw = &t.runs[k * t.runs.len() / t.objective.len()].draw;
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

/// The trials as CSV rows (`module,trial,settings,seed,return,orders_per_hour,decisions_simulated,error`).
pub fn trials_csv(tuned: &[Tuned]) -> String {
    let mut out = String::from(
        "module,trial,settings,seed,return,orders_per_hour,decisions_simulated,error\n",
    );
    for t in tuned {
        for r in &t.runs {
            let _ = writeln!(
                out,
                "{},{},{},{},{},{},{},{}",
                r.module,
                r.trial,
                r.draw.describe(),
                r.seed,
                r.team_return.map_or(String::new(), |v| format!("{v:.3}")),
                r.orders_per_hour
                    .map_or(String::new(), |v| format!("{v:.2}")),
                r.decisions_simulated,
                r.error.as_deref().unwrap_or("").replace(',', ";")
            );
        }
    }
    out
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
