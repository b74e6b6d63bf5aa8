//! `fleetcredit fidelity`: every module's credit against the simulator's ground truth, as the
//! command line runs it and prints it.

use super::{
    CliError, FidelityArgs, OutputPlan, experiment_inputs, read_stored_fleets, stored_fleet_inputs,
};
use crate::detect::Detector;
use crate::jobs::fidelity::{
    FidelityError, FidelityJob, FidelityRun, Truth, fidelity_figure, fidelity_predicts_freeloaders,
};
use crate::jobs::first_seen;
use crate::record::Recorder;
use crate::sim::Statics;
use crate::stats::mean_ci95;
use crate::train::TrainSettings;
use serde::Serialize;
use std::sync::Arc;

/// The JSON report.
#[derive(Serialize)]
struct FidelityReport<'a> {
    scenario: &'a str,
    version: u32,
    training_seeds: &'a [u64],
    eval_seeds: &'a [u64],
    horizon_decisions: usize,
    /// Spearman's correlation over runs of final fidelity (to each truth) with freeloaders.
    fidelity_predicts_freeloaders: Vec<(Truth, Option<f64>)>,
    runs: &'a [FidelityRun],
    partial: bool,
}

pub(super) fn fidelity_job(args: &FidelityArgs) -> Result<(), CliError> {
    let mut experiment = args.experiment.warehouse(&args.scenario)?;
    experiment.single_budget("fidelity")?;
    let t = experiment.training.clone();
    let mut plan = OutputPlan::default();
    let json = plan.file("--json", args.json.as_ref());
    let csv = plan.file("--csv", args.csv.as_ref());
    let figure = plan.file("--svg", args.svg.as_ref());
    if let Some(p) = &args.record {
        plan.other("--record", p);
    }
    let mut inputs = experiment_inputs(&experiment);
    inputs.extend(stored_fleet_inputs(args.load_policy.as_deref(), &t.credit));
    let mut outputs = plan.open(&inputs)?;
    let (json, csv, figure) = (outputs.take(json), outputs.take(csv), outputs.take(figure));
    let mut recorder = args.record.as_deref().map(Recorder::to_file).transpose()?;

    let statics = Arc::new(Statics::new(experiment.scenario.clone()));
    let name = statics.config().name.clone();
    let stored = read_stored_fleets(&statics, args.load_policy.as_deref(), &t.credit)?;
    let seed = experiment.eval_seed;
    let eval_seeds = experiment.eval_seeds();
    let seeds = experiment.seeds.to_vec();
    let horizon = TrainSettings::new(&statics, &t, seed).horizon;
    sayln!(
        "fidelity on {}: {} training seed(s) {}..={} ({} episodes each), detector on {} evaluation episodes from seed {seed}",
        experiment.world_name(),
        seeds.len(),
        seeds[0],
        seeds[seeds.len() - 1],
        t.episodes,
        eval_seeds.len(),
    );
    sayln!(
        "credit measured on {} evaluation episode(s), {} decisions each; ground truths re-simulate {horizon} decisions with common random numbers",
        (args.fidelity_episodes as usize).min(eval_seeds.len()),
        args.decisions
    );
    let job = FidelityJob {
        statics: &statics,
        training: &t,
        detector: Detector::new(&experiment.detector),
        modules: &t.credit,
        seeds: &seeds,
        eval_seeds: &eval_seeds,
        fidelity_episodes: args.fidelity_episodes as usize,
        decisions: args.decisions as usize,
        every: args.every as usize,
        train_decisions: args.train_decisions as usize,
        stored: stored.as_deref(),
    };
    if args.load_policy.is_some() {
        sayln!("stored fleets: actors as stored, critics fitted on their batches");
    }
    let (runs, error) = match job.run(|run| {
        note!(
            "{:>10} seed {}: trained in {:.1} s, fidelity measured in {:.1} s ({} decisions, {} choices, {} branches)",
            run.module.name(),
            run.seed,
            run.train_seconds,
            run.fidelity_seconds,
            run.decisions,
            run.samples,
            run.branches
        );
    }) {
        Ok(runs) => (runs, None),
        Err((runs, e)) => (runs, Some(e)),
    };
    say!("{}", fidelity_table(&runs));
    say!("{}", horizon_table(&runs));
    let predicts: Vec<(Truth, Option<f64>)> = Truth::ALL
        .into_iter()
        .map(|truth| (truth, fidelity_predicts_freeloaders(&runs, truth)))
        .collect();
    sayln!(
        "does fidelity predict freeloaders? Spearman's correlation over {} runs of final fidelity with freeloaders left: {}",
        runs.len(),
        predicts
            .iter()
            .map(|(t, r)| format!("{t} {}", fmt_option(*r)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some(rec) = recorder.as_mut() {
        for run in &runs {
            for point in &run.curve {
                let values: Vec<(&str, f64)> = point
                    .fidelity
                    .iter()
                    .filter_map(|f| Some((f.truth.name(), f.spearman?)))
                    .collect();
                let series = match seeds.len() {
                    1 => run.module.name().to_string(),
                    _ => format!("{}/seed{}", run.module.name(), run.seed),
                };
                rec.fidelity_point(&series, point.episodes, &values);
            }
        }
    }
    if let Some(out) = csv {
        out.commit(fidelity_csv(&runs).as_bytes())?;
    }
    if let Some(out) = figure.filter(|_| !runs.is_empty()) {
        let svg = fidelity_figure(&name, &runs)?;
        out.commit(svg.as_bytes())?;
    }
    if let Some(out) = json {
        out.commit_json(&FidelityReport {
            scenario: &name,
            version: statics.config().version,
            training_seeds: &seeds,
            eval_seeds: &eval_seeds,
            horizon_decisions: horizon,
            fidelity_predicts_freeloaders: predicts,
            runs: &runs,
            partial: error.is_some(),
        })?;
    }
    if let Some(rec) = recorder {
        rec.finish()?;
    }
    match error {
        None => Ok(()),
        Some(FidelityError::Interrupted(i)) => Err(CliError::Interrupted(i)),
        Some(e) => Err(CliError::Fidelity(e)),
    }
}

fn fmt_option(x: Option<f64>) -> String {
    x.map_or_else(|| "undefined".into(), |r| format!("{r:+.2}"))
}

/// Mean with its 95% interval over runs, or "undefined" with none.
fn fmt_mean(xs: &[f64]) -> String {
    if xs.is_empty() {
        return "undefined".into();
    }
    let (m, lo, hi) = mean_ci95(xs);
    if xs.len() == 1 {
        format!("{m:+.2}")
    } else {
        format!("{m:+.2} [{lo:+.2},{hi:+.2}]")
    }
}

/// Per module and truth, over the training seeds: correlations, sign and rank agreement
/// after training, and the freeloaders left.
fn fidelity_table(runs: &[FidelityRun]) -> String {
    let modules = first_seen(runs.iter().map(|r| r.module));
    let mut s = format!(
        "{:>10} {:>10} {:>8} {:>20} {:>20} {:>6} {:>22} {:>11}\n",
        "module",
        "truth",
        "choices",
        "pearson",
        "spearman",
        "sign%",
        "same order (decisions)",
        "freeloaders"
    );
    for &m in &modules {
        let of: Vec<&FidelityRun> = runs.iter().filter(|r| r.module == m).collect();
        for (k, truth) in Truth::ALL.iter().enumerate() {
            let fid: Vec<_> = of.iter().map(|r| &r.fidelity[k]).collect();
            let pearson: Vec<f64> = fid.iter().filter_map(|f| f.pearson).collect();
            let spearman: Vec<f64> = fid.iter().filter_map(|f| f.spearman).collect();
            let samples: usize = fid.iter().map(|f| f.samples).sum();
            let sign = fid.iter().map(|f| f.sign_agreement).sum::<f64>() / fid.len() as f64;
            let (decisions, pairs, tied) = fid.iter().fold((0, 0, 0), |(d, p, t), f| {
                (d + f.rank.decisions, p + f.rank.pairs, t + f.rank.tied)
            });
            let concordance: Vec<f64> = fid
                .iter()
                .filter(|f| f.rank.decisions > 0)
                .map(|f| f.rank.mean_concordance)
                .collect();
            let ranks = if pairs == 0 {
                "no pairs".to_string()
            } else if tied == pairs {
                format!("all tied ({decisions})")
            } else {
                format!(
                    "{:.0}% ({decisions})",
                    100.0 * concordance.iter().sum::<f64>() / concordance.len() as f64
                )
            };
            let freeloaders: Vec<f64> = of.iter().map(|r| r.freeloaders as f64).collect();
            s += &format!(
                "{:>10} {:>10} {:>8} {:>20} {:>20} {:>6.1} {:>22} {:>11}\n",
                if k == 0 { m.name() } else { "" },
                truth.name(),
                samples,
                fmt_mean(&pearson),
                fmt_mean(&spearman),
                100.0 * sign,
                ranks,
                if k == 0 {
                    fmt_mean(&freeloaders)
                } else {
                    String::new()
                },
            );
        }
    }
    s
}

/// The difference ground truth at the horizon against to the episode's end, per action.
fn horizon_table(runs: &[FidelityRun]) -> String {
    let mut s = "horizon bias: difference ground truth at the horizon vs to the episode's end\n"
        .to_string();
    s += &format!(
        "{:>10} {:>7} {:>8} {:>11} {:>11} {:>11}\n",
        "module", "action", "choices", "sign flips", "mean D(H)", "mean D(end)"
    );
    let modules = first_seen(runs.iter().map(|r| r.module));
    for &m in &modules {
        let samples: Vec<_> = runs
            .iter()
            .filter(|r| r.module == m)
            .flat_map(|r| r.credit_samples.iter().cloned())
            .collect();
        for b in crate::jobs::fidelity::HorizonBias::of(&samples) {
            let flips = if b.samples == 0 {
                "-".to_string()
            } else {
                format!(
                    "{} ({:.0}%)",
                    b.sign_flips,
                    100.0 * b.sign_flips as f64 / b.samples as f64
                )
            };
            s += &format!(
                "{:>10} {:>7} {:>8} {:>11} {:>11.3} {:>11.3}\n",
                m.name(),
                b.action,
                b.samples,
                flips,
                b.mean_at_horizon,
                b.mean_to_end
            );
        }
    }
    s
}

/// One row per run, measurement (during training, and `final`) and truth.
fn fidelity_csv(runs: &[FidelityRun]) -> String {
    let mut s = String::from(
        "module,seed,stage,episodes,truth,samples,pearson,spearman,sign_agreement,rank_decisions,rank_pairs,rank_concordant,rank_tied,rank_mean_concordance,freeloaders\n",
    );
    let opt = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v}"));
    for r in runs {
        let budget = r.episodes;
        let stages = r
            .curve
            .iter()
            .map(|p| ("training", p.episodes, &p.fidelity, String::new()))
            .chain(std::iter::once((
                "final",
                budget,
                &r.fidelity,
                r.freeloaders.to_string(),
            )));
        for (stage, episodes, fidelity, freeloaders) in stages {
            for f in fidelity {
                s += &format!(
                    "{},{},{stage},{episodes},{},{},{},{},{},{},{},{},{},{},{freeloaders}\n",
                    r.module.name(),
                    r.seed,
                    f.truth.name(),
                    f.samples,
                    opt(f.pearson),
                    opt(f.spearman),
                    f.sign_agreement,
                    f.rank.decisions,
                    f.rank.pairs,
                    f.rank.concordant,
                    f.rank.tied,
                    f.rank.mean_concordance,
                );
            }
        }
    }
    s
}
