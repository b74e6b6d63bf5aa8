//! `fleetcredit fidelity`: every module's credit against the simulator's ground truth, as the
//! command line runs it and prints it.

use super::{
    CliError, FidelityArgs, OutputPlan, experiment_inputs, read_stored_fleets, stored_fleet_inputs,
};
use crate::detect::Detector;
use crate::jobs::fidelity::{
    CHANCE_CONCORDANCE, Fidelity, FidelityError, FidelityJob, FidelityRun, Truth, fidelity_figure,
    fidelity_predicts_freeloaders,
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

/// Per module and truth, over the training seeds: the per-decision concordance (the primary
/// figure, chance 50%), correlations over the choices at decisions with two or more choosers
/// (overall and per action), sign agreement after training, and the freeloaders left; then
/// the truths' agreement with each other, the ceiling.
fn fidelity_table(runs: &[FidelityRun]) -> String {
    let modules = first_seen(runs.iter().map(|r| r.module));
    let mut s = format!(
        "fidelity to the truths to the episode's end: means over training seeds [95% interval]; concordance: share of chooser pairs at a decision ordered as the truth orders them (ties half; chance {:.0}%), at decisions with two or more choosers; correlations over the choices at those decisions; (own): the module's credit is that truth by definition\n",
        100.0 * CHANCE_CONCORDANCE
    );
    s += &header();
    for &m in &modules {
        let of: Vec<&FidelityRun> = runs.iter().filter(|r| r.module == m).collect();
        for (k, truth) in Truth::ALL.iter().enumerate() {
            let fid: Vec<&Fidelity> = of.iter().map(|r| &r.fidelity[k]).collect();
            let freeloaders: Vec<f64> = of.iter().map(|r| r.freeloaders as f64).collect();
            // A re-simulating module trained to the episode's end credits with this very truth.
            let own = m.name() == truth.name() && of.iter().all(|r| r.horizon_bias.is_empty());
            s += &row(
                if k == 0 { m.name() } else { "" },
                &if own {
                    format!("{truth} (own)")
                } else {
                    truth.name().to_string()
                },
                &fid,
                if k == 0 {
                    fmt_mean(&freeloaders)
                } else {
                    String::new()
                },
            );
        }
    }
    s += "the ceiling: the truths against each other on the same samples (reference <- compared)\n";
    s += &header();
    let compared = first_seen(runs.iter().flat_map(|r| {
        r.truth_agreement
            .iter()
            .map(|a| (a.fidelity.truth, a.compared.clone()))
    }));
    for (reference, name) in compared {
        let fid: Vec<&Fidelity> = runs
            .iter()
            .flat_map(|r| r.truth_agreement.iter())
            .filter(|a| a.fidelity.truth == reference && a.compared == name)
            .map(|a| &a.fidelity)
            .collect();
        s += &row(reference.name(), &format!("<- {name}"), &fid, String::new());
    }
    s
}

fn header() -> String {
    format!(
        "{:>10} {:>14} {:>9} {:>22} {:>20} {:>8} {:>8} {:>8} {:>6} {:>11}\n",
        "module",
        "truth",
        "decisions",
        "concordance",
        "spearman (2+)",
        "pick",
        "charge",
        "park",
        "sign%",
        "freeloaders"
    )
}

/// One table row: `fid` holds one fidelity per training seed.
fn row(first: &str, second: &str, fid: &[&Fidelity], last: String) -> String {
    let spearman: Vec<f64> = fid.iter().filter_map(|f| f.spearman).collect();
    let sign = fid.iter().map(|f| f.sign_agreement).sum::<f64>() / fid.len().max(1) as f64;
    let decisions: usize = fid.iter().map(|f| f.rank.decisions).sum();
    let concordance: Vec<f64> = fid
        .iter()
        .filter(|f| f.rank.decisions > 0)
        .map(|f| f.rank.mean_concordance)
        .collect();
    let concordance = if concordance.is_empty() {
        "no pairs".to_string()
    } else {
        let (m, lo, hi) = mean_ci95(&concordance);
        format!("{:.0}% [{:.0}, {:.0}]", 100.0 * m, 100.0 * lo, 100.0 * hi)
    };
    let action = |a: usize| {
        let xs: Vec<f64> = fid
            .iter()
            .filter_map(|f| f.by_action.get(a).and_then(|c| c.spearman))
            .collect();
        if xs.is_empty() {
            "-".to_string()
        } else {
            format!("{:+.2}", xs.iter().sum::<f64>() / xs.len() as f64)
        }
    };
    format!(
        "{:>10} {:>14} {:>9} {:>22} {:>20} {:>8} {:>8} {:>8} {:>6.1} {:>11}\n",
        first,
        second,
        decisions,
        concordance,
        fmt_mean(&spearman),
        action(0),
        action(1),
        action(2),
        100.0 * sign,
        last,
    )
}

/// The difference ground truth at the training horizon against to the episode's end, per
/// action (nothing when the modules train to the episode's end).
fn horizon_table(runs: &[FidelityRun]) -> String {
    if runs.iter().all(|r| r.horizon_bias.is_empty()) {
        return String::new();
    }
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
        "module,seed,stage,episodes,truth,compared,samples,multi_samples,pearson,spearman,spearman_pick,spearman_charge,spearman_park,sign_agreement,rank_decisions,rank_pairs,rank_concordant,rank_tied,concordance,concordance_low,concordance_high,freeloaders\n",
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
        let ceiling = r.truth_agreement.iter().map(|a| {
            (
                "ceiling",
                budget,
                &a.fidelity,
                a.compared.as_str(),
                String::new(),
            )
        });
        let stages = stages
            .flat_map(|(stage, episodes, fidelity, freeloaders)| {
                fidelity
                    .iter()
                    .map(move |f| (stage, episodes, f, "module", freeloaders.clone()))
            })
            .chain(ceiling);
        for (stage, episodes, f, compared, freeloaders) in stages {
            let action = |a: usize| opt(f.by_action.get(a).and_then(|c| c.spearman));
            s += &format!(
                "{},{},{stage},{episodes},{},{compared},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{freeloaders}\n",
                r.module.name(),
                r.seed,
                f.truth.name(),
                f.samples,
                f.multi_samples,
                opt(f.pearson),
                opt(f.spearman),
                action(0),
                action(1),
                action(2),
                f.sign_agreement,
                f.rank.decisions,
                f.rank.pairs,
                f.rank.concordant,
                f.rank.tied,
                f.rank.mean_concordance,
                f.rank.concordance_low,
                f.rank.concordance_high,
            );
        }
    }
    s
}
