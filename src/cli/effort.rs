//! The effort game's jobs as the command line runs them: one game with every method, and the
//! team-size study.

use super::{CliError, OutputPlan, RunArgs};
use crate::effort::{self, ScalingRow};
use crate::scenario::{EffortConfig, ScalingConfig};
use crate::stats::mean_ci95;
use indicatif::{ProgressBar, ProgressStyle};

/// The chapter's team-size study: CSV, SVG and a summary table.
pub(super) fn scaling_job(args: &RunArgs, config: &ScalingConfig) -> Result<(), CliError> {
    refuse_warehouse_flags(args, &config.name)?;
    let paths = args.out.as_ref().map(|out| {
        (
            out.join(format!("{}.csv", config.name)),
            out.join(format!("{}.svg", config.name)),
        )
    });
    let mut plan = OutputPlan::default();
    let csv = plan.file("--out", paths.as_ref().map(|p| &p.0));
    let svg = plan.file("--out", paths.as_ref().map(|p| &p.1));
    if let Some(out) = &args.out {
        std::fs::create_dir_all(out).map_err(|source| CliError::Output {
            path: out.clone(),
            source,
        })?;
    }
    let mut outputs = plan.open(&[("the scenario file".into(), config.path.clone())])?;
    let (csv, svg) = (outputs.take(csv), outputs.take(svg));
    let mut text = String::from("method,n,steps,seed,p_agent0,p_others\n");
    let cells = config.methods.len() * config.agents.len() * config.steps.len();
    let bar = ProgressBar::new((cells as u64) * config.seeds).with_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} cells, {elapsed}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(config.name.clone());
    let study = effort::scaling_study(config, |r: &ScalingRow| {
        bar.inc(1);
        text += &format!(
            "{},{},{},{},{:.6},{:.6}\n",
            r.method, r.n, r.steps, r.seed, r.p_agent0, r.p_others
        );
    });
    bar.finish_and_clear();
    // Interrupted: the cells finished so far are kept in the CSV.
    if let Some(csv) = csv {
        csv.commit(text.as_bytes())?;
    }
    let rows = study?;
    sayln!(
        "{} (mean [95% bootstrap interval] over {} seeds, {}..{})",
        config.name,
        config.seeds,
        config.first_seed,
        config.first_seed + config.seeds
    );
    sayln!(
        "{:>13} {:>5} {:>6} {:>24} {:>24}",
        "method",
        "n",
        "steps",
        "P(effort) agent 0",
        "P(effort) others"
    );
    for method in &config.methods {
        for &n in &config.agents {
            for &steps in &config.steps {
                let cell: Vec<_> = rows
                    .iter()
                    .filter(|r| r.method == *method && r.n == n && r.steps == steps)
                    .collect();
                let interval = |xs: Vec<f64>| {
                    let (mean, low, high) = mean_ci95(&xs);
                    format!("{mean:.3} [{low:.3}, {high:.3}]")
                };
                let a = interval(cell.iter().map(|r| r.p_agent0).collect());
                let o = interval(cell.iter().map(|r| r.p_others).collect());
                sayln!("{method:>13} {n:>5} {steps:>6} {a:>24} {o:>24}");
            }
        }
    }
    if let (Some(svg), Some((csv_path, svg_path))) = (svg, &paths) {
        svg.commit(effort::scaling_svg(config, &rows)?.as_bytes())?;
        sayln!("wrote {} and {}", csv_path.display(), svg_path.display());
    }
    Ok(())
}

/// Refuses the flags only a warehouse reads (the loader refuses their keys; these flags
/// make no key), which an effort game would ignore.
fn refuse_warehouse_flags(args: &RunArgs, scenario: &str) -> Result<(), CliError> {
    if args.policy.is_some()
        || args.record.is_some()
        || args.save_policy.is_some()
        || args.load_policy.is_some()
        || !args.loiter.is_empty()
        || args.episode_shapley
    {
        return Err(CliError::NotForEffortGame {
            scenario: scenario.to_string(),
        });
    }
    Ok(())
}

/// The source chapter's effort game: P(effort) per agent for every method.
pub(super) fn effort_job(args: &RunArgs, config: &EffortConfig) -> Result<(), CliError> {
    refuse_warehouse_flags(args, &config.name)?;
    let mut plan = OutputPlan::default();
    let json = plan.file("--json", args.json.as_ref());
    let json = plan
        .open(&[("the scenario file".into(), config.path.clone())])?
        .take(json);
    let seed = config.seed;
    let (methods, interrupted) = effort::run_all(config, seed);
    let net: Vec<String> = config
        .game
        .values
        .iter()
        .map(|v| format!("{:+.2}", v - config.game.cost))
        .collect();
    sayln!(
        "scenario {}, seed {seed}, {} plays per learner",
        config.name,
        config.training.steps
    );
    sayln!(
        "{:>56}  [{}]",
        "net marginal value of each agent's effort",
        net.join(", ")
    );
    for m in &methods {
        let p: Vec<String> = m.p_effort.iter().map(|p| format!("{p:.3}")).collect();
        sayln!(
            "{:>56}  [{}]",
            format!("{} -> P(effort)", m.name),
            p.join(", ")
        );
    }
    if interrupted.is_some() {
        sayln!("interrupted: the methods above finished before the interrupt");
    }
    sayln!(
        "note: the chapter's naive result is an artifact: its advantage is the shared reward minus its own mean \
         over agents, which is identically zero, so its logits never move from 0 (P = 0.5)."
    );
    if let Some(out) = json {
        #[derive(serde::Serialize)]
        struct EffortReport<'a> {
            scenario: &'a str,
            version: u32,
            seed: u64,
            methods: &'a [effort::MethodResult],
            /// An interrupt stopped the run: `methods` are those finished before it.
            #[serde(skip_serializing_if = "std::ops::Not::not")]
            partial: bool,
        }
        out.commit_json(&EffortReport {
            scenario: &config.name,
            version: config.version,
            seed,
            methods: &methods,
            partial: interrupted.is_some(),
        })?;
    }
    match interrupted {
        Some(i) => Err(i.into()),
        None => Ok(()),
    }
}
