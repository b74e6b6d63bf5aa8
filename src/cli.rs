//! The command line: flags (clap derive) and the jobs they run. The binary only parses,
//! calls [`run`], and prints errors.

use crate::error::ScenarioError;
use crate::policy::{ScriptedKind, ScriptedPolicy};
use crate::report::{FleetReport, RunReport};
use crate::rollout::run_scripted_episode;
use crate::scenario::Scenario;
use crate::sim::Statics;
use clap::Parser;
use std::fs::File;
use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;

/// fleetcredit: a warehouse robot fleet on rapier2d for testing multi-agent credit assignment.
///
/// Runs one scenario headless and prints a per-robot table (orders delivered, metres driven,
/// energy, % time idle, % time at the dock, stranded) and the team line (orders/hour, return).
#[derive(Debug, Parser)]
#[command(name = "fleetcredit", version)]
pub struct Cli {
    /// Scenario to run: a NAME found as scenarios/NAME.toml, or a path to a scenario file.
    #[arg(long, default_value = "warehouse8")]
    pub scenario: String,

    /// Scripted policy that drives the fleet.
    #[arg(long, value_enum, default_value = "heuristic")]
    pub policy: ScriptedKind,

    /// Seed of the first episode (episode k uses seed + k); defaults to the scenario's seed.
    #[arg(long)]
    pub seed: Option<u64>,

    /// Number of episodes to run and average.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub episodes: u64,

    /// Write a machine-readable report to this file (checked before anything runs).
    #[arg(long, value_name = "PATH")]
    pub json: Option<PathBuf>,

    /// Force these robots (comma-separated ids, e.g. 2,5) to loiter at the charging dock.
    #[arg(long, value_delimiter = ',', value_name = "IDS")]
    pub loiter: Vec<usize>,
}

/// Everything the command line can fail on.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("--loiter {id}: the scenario has robots 0..{count}")]
    NoSuchRobot { id: usize, count: usize },
    #[error("cannot write the report to {}", .path.display())]
    Output {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// Runs the job the flags ask for, printing the report to stdout.
pub fn run(cli: &Cli) -> Result<(), CliError> {
    let scenario = Scenario::load(&cli.scenario)?;
    let count = scenario.config.robots.count;
    if let Some(&id) = cli.loiter.iter().find(|&&id| id >= count) {
        return Err(CliError::NoSuchRobot { id, count });
    }
    // Open the output first: a bad path fails now, not after the work is done.
    let mut json_out = cli
        .json
        .as_ref()
        .map(|path| {
            File::create(path)
                .map(|f| (path.clone(), f))
                .map_err(|source| CliError::Output {
                    path: path.clone(),
                    source,
                })
        })
        .transpose()?;
    let seed = cli.seed.unwrap_or(scenario.config.seed);
    let name = scenario.config.name.clone();
    let statics = Arc::new(Statics::new(scenario));
    let policy = ScriptedPolicy {
        kind: cli.policy,
        loiter: cli.loiter.clone(),
    };
    let episodes: Vec<_> = (0..cli.episodes)
        .map(|k| run_scripted_episode(&statics, &policy, seed + k))
        .collect();
    let fleet = FleetReport::from_episodes(&policy.name(), &episodes);
    println!("scenario {name}, seed {seed}");
    print!("{}", fleet.table());
    let report = RunReport {
        scenario: name,
        seed,
        episodes: episodes.len(),
        fleets: vec![fleet],
    };
    if let Some((path, file)) = json_out.as_mut() {
        let write = serde_json::to_writer_pretty(&mut *file, &report)
            .map_err(std::io::Error::from)
            .and_then(|_| file.write_all(b"\n"));
        write.map_err(|source| CliError::Output {
            path: path.clone(),
            source,
        })?;
    }
    Ok(())
}
