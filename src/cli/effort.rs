//! The effort game's jobs as the command line runs them: one game with every method, and the
//! team-size study.

use super::{CliError, RunArgs, open_optional, open_output, write_json};
use crate::effort::{self, ScalingRow};
use crate::scenario::{EffortConfig, ScalingConfig};
use crate::stats::mean_sd;
use std::io::Write;
use std::path::Path;

/// The chapter's team-size study: CSV, SVG and a summary table.
pub(super) fn scaling_job(args: &RunArgs, config: &ScalingConfig) -> Result<(), CliError> {
    let csv_path = args.out.join(format!("{}.csv", config.name));
    let svg_path = args.out.join(format!("{}.svg", config.name));
    let mut csv = open_output(&csv_path)?;
    let mut svg = open_output(&svg_path)?;
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| CliError::Output { path, source }
    };
    writeln!(csv, "method,n,steps,seed,p_agent0,p_others").map_err(io(&csv_path))?;
    let rows = effort::scaling_study(config, |r: &ScalingRow| {
        let _ = writeln!(
            csv,
            "{},{},{},{},{:.6},{:.6}",
            r.method, r.n, r.steps, r.seed, r.p_agent0, r.p_others
        );
    });
    csv.flush().map_err(io(&csv_path))?;
    println!("{} (mean (sd) over {} seeds)", config.name, config.seeds);
    println!(
        "{:>13} {:>5} {:>6} {:>18} {:>18}",
        "method", "n", "steps", "P(effort) agent 0", "P(effort) others"
    );
    for method in &config.methods {
        for &n in &config.agents {
            for &steps in &config.steps {
                let cell: Vec<_> = rows
                    .iter()
                    .filter(|r| r.method == *method && r.n == n && r.steps == steps)
                    .collect();
                let (a, asd) = mean_sd(&cell.iter().map(|r| r.p_agent0).collect::<Vec<_>>());
                let (o, osd) = mean_sd(&cell.iter().map(|r| r.p_others).collect::<Vec<_>>());
                println!(
                    "{method:>13} {n:>5} {steps:>6} {a:>11.3} ({asd:.3}) {o:>11.3} ({osd:.3})"
                );
            }
        }
    }
    svg.write_all(effort::scaling_svg(config, &rows).as_bytes())
        .map_err(io(&svg_path))?;
    println!("wrote {} and {}", csv_path.display(), svg_path.display());
    Ok(())
}

/// The source chapter's effort game: P(effort) per agent for every method.
pub(super) fn effort_job(args: &RunArgs, config: &EffortConfig) -> Result<(), CliError> {
    if args.policy.is_some()
        || args.record.is_some()
        || args.save_policy.is_some()
        || args.load_policy.is_some()
    {
        return Err(CliError::NotForEffortGame {
            scenario: config.name.clone(),
        });
    }
    let mut json = open_optional(args.json.as_ref())?;
    let seed = args.seed.unwrap_or(config.seed);
    let methods = effort::run_all(config, seed);
    let net: Vec<String> = config
        .game
        .values
        .iter()
        .map(|v| format!("{:+.2}", v - config.game.cost))
        .collect();
    println!(
        "scenario {}, seed {seed}, {} plays per learner",
        config.name, config.training.steps
    );
    println!(
        "{:>56}  [{}]",
        "net marginal value of each agent's effort",
        net.join(", ")
    );
    for m in &methods {
        let p: Vec<String> = m.p_effort.iter().map(|p| format!("{p:.3}")).collect();
        println!(
            "{:>56}  [{}]",
            format!("{} -> P(effort)", m.name),
            p.join(", ")
        );
    }
    println!(
        "note: the chapter's naive result is an artifact: its advantage is the shared reward minus its own mean \
         over agents, which is identically zero, so its logits never move from 0 (P = 0.5)."
    );
    if let Some((path, file)) = json.as_mut() {
        #[derive(serde::Serialize)]
        struct EffortReport<'a> {
            scenario: &'a str,
            seed: u64,
            methods: &'a [effort::MethodResult],
        }
        write_json(
            file,
            path,
            &EffortReport {
                scenario: &config.name,
                seed,
                methods: &methods,
            },
        )?;
    }
    Ok(())
}
