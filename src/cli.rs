//! The command line: flags (clap derive) and the jobs they run. The binary only parses,
//! calls [`run`], and prints errors.

use crate::credit::{MODULES, UnknownModule};
use crate::error::ScenarioError;
use crate::experiment::{
    POLICY_FORMAT, PolicyFile, batch_figures, credit_of_episode, evaluate, mean_sd, sweep_cell,
    train_module, train_settings,
};
use crate::learn::TrainError;
use crate::policy::{ScriptedKind, ScriptedPolicy};
use crate::record::{FleetEpisode, RecordError, Recorder};
use crate::report::{FleetReport, RunReport, comparison_table};
use crate::scenario::{Scenario, TrainingConfig};
use crate::sim::Statics;
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// fleetcredit: a warehouse robot fleet on rapier2d for testing multi-agent credit assignment.
///
/// Without --policy, trains a fleet with each credit module (the scenario's `[training]
/// credit` list, or --credit), evaluates every trained fleet and the heuristic reference on the
/// same evaluation seeds with the freeloader detector, and prints one comparison. With
/// --policy, runs that scripted fleet instead.
#[derive(Debug, Parser)]
#[command(name = "fleetcredit", version, args_conflicts_with_subcommands = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    #[command(flatten)]
    pub run: RunArgs,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Sweep the training budget: for each module, budget and training seed, train and count
    /// freeloaders and orders/hour on the evaluation seeds; print mean and spread, write a CSV.
    Sweep(SweepArgs),
    /// Measure heuristic rollouts on one thread and on all threads (physics steps, simulated
    /// seconds and decisions per second), and per module one training iteration and one whole
    /// training run at the scenario's budget.
    Bench(BenchArgs),
}

/// `fleetcredit bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Scenario to measure: a NAME found as scenarios/NAME.toml, or a path.
    #[arg(long, default_value = "warehouse8")]
    pub scenario: String,

    /// Modules whose training iteration and training run are timed, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "shared,coma,difference")]
    pub credit: Vec<String>,

    /// Repeats per measurement (the median is reported).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..))]
    pub repeats: u64,

    /// Write the figures to this JSON file (checked before anything runs).
    #[arg(long, value_name = "PATH")]
    pub json: Option<PathBuf>,
}

/// Flags shared by every job.
#[derive(Debug, Args)]
pub struct ScenarioArgs {
    /// Scenario to run: a NAME found as scenarios/NAME.toml, or a path to a scenario file.
    #[arg(long, default_value = "warehouse8")]
    pub scenario: String,

    /// Credit modules to train, comma-separated (shared, shared-td, difference, coma);
    /// defaults to the scenario's `[training] credit`.
    #[arg(long, value_delimiter = ',', value_name = "MODULES")]
    pub credit: Vec<String>,

    /// Evaluation episodes per fleet (overrides `[training] eval_episodes`; with --policy,
    /// the episodes to run).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub episodes: Option<u64>,

    /// Training episodes per module (overrides `[training] episodes`).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub train_episodes: Option<u64>,

    /// Episodes rolled out per update (overrides `[training] batch_episodes`).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub batch_episodes: Option<u64>,

    /// Actor learning rate (overrides `[training] lr_actor`).
    #[arg(long)]
    pub lr_actor: Option<f64>,

    /// Critic learning rate (overrides `[training] lr_critic`).
    #[arg(long)]
    pub lr_critic: Option<f64>,

    /// Entropy bonus (overrides `[training] entropy`).
    #[arg(long)]
    pub entropy: Option<f64>,

    /// Re-simulation horizon of the difference reward, simulated seconds, rounded to whole
    /// decisions (at least one, at most an episode's); overrides
    /// `[training] difference_horizon_s`.
    #[arg(long, value_name = "SECONDS")]
    pub difference_horizon: Option<f64>,
}

/// The main job and scripted runs.
#[derive(Debug, Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,

    /// Run this scripted fleet instead of training.
    #[arg(long, value_enum)]
    pub policy: Option<ScriptedKind>,

    /// Seed: evaluation episode k uses seed + k, and training derives its own seeds from it.
    /// Defaults to the scenario's seed. At most 2^32 - 1.
    #[arg(long, value_parser = clap::value_parser!(u64).range(..=u32::MAX as u64))]
    pub seed: Option<u64>,

    /// Write a machine-readable report to this file (checked before anything runs).
    #[arg(long, value_name = "PATH")]
    pub json: Option<PathBuf>,

    /// With --policy: force these robots (comma-separated ids, e.g. 2,5) to loiter at the dock.
    #[arg(long, value_delimiter = ',', value_name = "IDS", requires = "policy")]
    pub loiter: Vec<usize>,

    /// Save each trained fleet as DIR/MODULE.json.
    #[arg(long, value_name = "DIR")]
    pub save_policy: Option<PathBuf>,

    /// Record the run for the rerun viewer: training curves and one evaluation episode per
    /// fleet (checked before anything runs).
    #[arg(long, value_name = "PATH.rrd")]
    pub record: Option<PathBuf>,

    /// Folder for the team-size study's CSV and SVG (scenarios of kind effort-scaling).
    #[arg(long, value_name = "DIR", default_value = "results")]
    pub out: PathBuf,

    /// Evaluate fleets stored in DIR (MODULE.json for each module) instead of training.
    #[arg(long, value_name = "DIR", conflicts_with = "save_policy")]
    pub load_policy: Option<PathBuf>,
}

/// `fleetcredit sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,

    /// Training budgets (episodes), comma-separated.
    #[arg(long, value_delimiter = ',', required = true, value_name = "EPISODES")]
    pub budgets: Vec<usize>,

    /// Training seeds 1..=N for every (module, budget).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
    pub seeds: u64,

    /// Write one row per (module, budget, seed) to this CSV file.
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,
}

/// Everything the command line can fail on.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("--loiter {id}: the scenario has robots 0..{count}")]
    NoSuchRobot { id: usize, count: usize },
    #[error("--credit: {0}")]
    UnknownModule(#[from] UnknownModule),
    #[error("--{flag} {value}: must be a finite number > 0")]
    BadValue { flag: &'static str, value: f64 },
    #[error(
        "{scenario} is an effort game: --policy, --record, --save-policy and --load-policy apply to warehouse scenarios"
    )]
    NotForEffortGame { scenario: String },
    #[error("--budgets: a budget must be at least 1 episode")]
    ZeroBudget,
    #[error("cannot write {}", .path.display())]
    Output {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot read the policy file {}", .path.display())]
    PolicyRead {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: not a fleetcredit policy file ({message})", .path.display())]
    PolicyCorrupt { path: PathBuf, message: String },
    #[error("{}: {message}", .path.display())]
    PolicyMismatch { path: PathBuf, message: String },
    #[error("training stopped early (the results above cover what was computed): {0}")]
    Training(#[from] TrainError),
    #[error(transparent)]
    Record(#[from] RecordError),
}

/// Runs the job the flags ask for, printing the report to stdout.
pub fn run(cli: &Cli) -> Result<(), CliError> {
    let kind = scenario_kind(&cli.run.scenario.scenario);
    match &cli.command {
        Some(Command::Sweep(args)) => sweep(args),
        Some(Command::Bench(args)) => bench(args),
        None if kind == "effort" => effort_job(&cli.run),
        None if kind == "effort-scaling" => scaling_job(&cli.run),
        None if cli.run.policy.is_some() => scripted(&cli.run),
        None => main_job(&cli.run),
    }
}

/// The scenario, its `[training]` table with the command line's overrides, and the modules.
fn load(args: &ScenarioArgs) -> Result<(Arc<Statics>, TrainingConfig), CliError> {
    let scenario = Scenario::load(&args.scenario)?;
    let mut t = scenario.config.training.clone();
    if !args.credit.is_empty() {
        t.credit = args.credit.clone();
    }
    check_modules(&t.credit)?;
    if let Some(n) = args.train_episodes {
        t.episodes = n as usize;
    }
    if let Some(n) = args.batch_episodes {
        t.batch_episodes = n as usize;
    }
    if let Some(n) = args.episodes {
        t.eval_episodes = n as usize;
    }
    for (flag, value, slot) in [
        ("lr-actor", args.lr_actor, &mut t.lr_actor),
        ("lr-critic", args.lr_critic, &mut t.lr_critic),
        ("entropy", args.entropy, &mut t.entropy),
        (
            "difference-horizon",
            args.difference_horizon,
            &mut t.difference_horizon_s,
        ),
    ] {
        if let Some(v) = value {
            let ok = v.is_finite() && (v > 0.0 || (flag == "entropy" && v == 0.0));
            if !ok {
                return Err(CliError::BadValue { flag, value: v });
            }
            *slot = v;
        }
    }
    Ok((Arc::new(Statics::new(scenario)), t))
}

/// Every name must be a known credit module.
fn check_modules(names: &[String]) -> Result<(), CliError> {
    match names.iter().find(|m| !MODULES.contains(&m.as_str())) {
        Some(name) => Err(UnknownModule(name.clone()).into()),
        None => Ok(()),
    }
}

/// Evaluation episode k uses seed + k.
fn evaluation_seeds(seed: u64, episodes: usize) -> Vec<u64> {
    (0..episodes as u64).map(|k| seed + k).collect()
}

/// Creates `path` now, so a bad path fails before any work.
fn open_output(path: &Path) -> Result<File, CliError> {
    File::create(path).map_err(|source| CliError::Output {
        path: path.to_path_buf(),
        source,
    })
}

fn write_json(
    file: &mut File,
    path: &Path,
    report: &impl serde::Serialize,
) -> Result<(), CliError> {
    serde_json::to_writer_pretty(&mut *file, report)
        .map_err(std::io::Error::from)
        .and_then(|_| file.write_all(b"\n"))
        .map_err(|source| CliError::Output {
            path: path.to_path_buf(),
            source,
        })
}

fn scripted(args: &RunArgs) -> Result<(), CliError> {
    let (statics, _) = load(&args.scenario)?;
    let count = statics.config().robots.count;
    if let Some(&id) = args.loiter.iter().find(|&&id| id >= count) {
        return Err(CliError::NoSuchRobot { id, count });
    }
    let mut json = args
        .json
        .as_ref()
        .map(|p| open_output(p).map(|f| (p.clone(), f)))
        .transpose()?;
    let seed = args.seed.unwrap_or(statics.config().seed);
    let episodes = args.scenario.episodes.unwrap_or(1) as usize;
    let seeds = evaluation_seeds(seed, episodes);
    let policy = ScriptedPolicy {
        kind: args.policy.expect("scripted runs have a policy"),
        loiter: args.loiter.clone(),
    };
    let mut recorder = open_recorder(args)?;
    let fleet = evaluate(&statics, &policy, &seeds, true);
    let name = statics.config().name.clone();
    println!("scenario {name}, seed {seed}");
    print!("{}", fleet.table());
    let flags = flagged(&fleet);
    let report = RunReport {
        scenario: name,
        seed,
        episodes,
        fleets: vec![fleet],
    };
    if let Some((path, file)) = json.as_mut() {
        write_json(file, path, &report)?;
    }
    if let Some(r) = recorder.as_mut() {
        let root = match policy.kind {
            ScriptedKind::Heuristic => "heuristic",
            ScriptedKind::Random => "random",
        };
        r.episode(
            &statics,
            &FleetEpisode {
                root,
                policy: &policy,
                seed,
                flagged: flags,
                credit: None,
            },
        );
    }
    finish_recorder(recorder)
}

fn policy_path(dir: &Path, module: &str) -> PathBuf {
    dir.join(format!("{module}.json"))
}

/// Reads a stored fleet and checks it fits the scenario.
fn load_policy(dir: &Path, module: &str, statics: &Arc<Statics>) -> Result<PolicyFile, CliError> {
    let path = policy_path(dir, module);
    let text = std::fs::read_to_string(&path).map_err(|source| CliError::PolicyRead {
        path: path.clone(),
        source,
    })?;
    let file: PolicyFile = serde_json::from_str(&text).map_err(|e| CliError::PolicyCorrupt {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let mismatch = |message: String| CliError::PolicyMismatch {
        path: path.clone(),
        message,
    };
    if file.format != POLICY_FORMAT {
        return Err(mismatch(format!(
            "format {} (this build reads {POLICY_FORMAT})",
            file.format
        )));
    }
    let robots = statics.config().robots.count;
    if file.fleet.n_agents != robots {
        return Err(mismatch(format!(
            "trained for {} robots, the scenario has {robots}",
            file.fleet.n_agents
        )));
    }
    let env = crate::env::WarehouseEnv::new(Arc::clone(statics), 0);
    use crate::env::MultiAgentEnv;
    let expected_actors = if file.fleet.shared { 1 } else { robots };
    let shapes_ok = file.fleet.obs_dim == env.obs_dim()
        && file.fleet.n_actions == env.n_actions()
        && file.fleet.actors.len() == expected_actors
        && file.fleet.actors.iter().all(|a| {
            let sizes = &a.net.sizes;
            let n: Option<usize> = sizes.windows(2).try_fold(0usize, |acc, w| {
                w[0].checked_mul(w[1])?.checked_add(w[1])?.checked_add(acc)
            });
            sizes.first() == Some(&env.obs_dim())
                && sizes.last() == Some(&env.n_actions())
                && n == Some(a.net.params.len())
        });
    if !shapes_ok {
        return Err(mismatch(
            "the actors' shapes do not match this scenario's observations and actions".into(),
        ));
    }
    Ok(file)
}

/// The detector's flags of a fleet report, for the recording.
fn flagged(report: &FleetReport) -> Vec<(usize, f64, Option<f64>)> {
    report
        .robots
        .iter()
        .filter(|r| r.freeloader)
        .map(|r| (r.id, r.idle_fraction, r.knockout_marginal))
        .collect()
}

fn open_recorder(args: &RunArgs) -> Result<Option<Recorder>, CliError> {
    Ok(args.record.as_deref().map(Recorder::to_file).transpose()?)
}

/// Finishes a recording after the results are out: its error, if any, is reported then.
fn finish_recorder(recorder: Option<Recorder>) -> Result<(), CliError> {
    Ok(recorder.map(Recorder::finish).transpose().map(|_| ())?)
}

fn main_job(args: &RunArgs) -> Result<(), CliError> {
    let (statics, t) = load(&args.scenario)?;
    let name = statics.config().name.clone();
    let mut json = args
        .json
        .as_ref()
        .map(|p| open_output(p).map(|f| (p.clone(), f)))
        .transpose()?;
    // Every output and every stored fleet is checked before any work; the policy folder is
    // created last, so a failed check leaves nothing behind.
    let mut recorder = open_recorder(args)?;
    let mut loaded = match &args.load_policy {
        Some(dir) => t
            .credit
            .iter()
            .map(|m| load_policy(dir, m, &statics).map(|f| Some(f.fleet)))
            .collect::<Result<Vec<_>, _>>()?,
        None => vec![None; t.credit.len()],
    };
    if let Some(dir) = &args.save_policy {
        std::fs::create_dir_all(dir).map_err(|source| CliError::Output {
            path: dir.clone(),
            source,
        })?;
    }
    let seed = args.seed.unwrap_or(statics.config().seed);
    let eval_seeds = evaluation_seeds(seed, t.eval_episodes);
    let heuristic = ScriptedPolicy::new(ScriptedKind::Heuristic);
    let mut fleets = vec![evaluate(&statics, &heuristic, &eval_seeds, true)];
    let mut trained_fleets = Vec::new();
    let mut stopped = None;
    let mut save_failed = None;
    let settings = train_settings(&statics, &t, seed);
    for (k, module) in t.credit.iter().enumerate() {
        let (fleet, seconds, credit) = match loaded[k].take() {
            Some(fleet) => (fleet, None, None),
            None => {
                let bar = ProgressBar::new(settings.episodes as u64).with_style(
                    ProgressStyle::with_template(
                        "{prefix:>10} [{bar:30}] {pos}/{len} episodes {msg}",
                    )
                    .expect("valid template")
                    .progress_chars("=> "),
                );
                bar.set_prefix(module.clone());
                let (trained, credit) = train_module(&statics, module, &settings, |log, batch| {
                    bar.set_position(log.episodes as u64);
                    bar.set_message(format!("return {:.1}", log.mean_return));
                    if let Some(r) = recorder.as_mut() {
                        let (orders_per_hour, freeloaders) = batch_figures(&statics, batch);
                        r.training_point(
                            module,
                            log.episodes,
                            log.mean_return,
                            orders_per_hour,
                            freeloaders,
                        );
                    }
                })?;
                bar.finish_and_clear();
                if let Some(dir) = &args.save_policy {
                    let path = policy_path(dir, module);
                    let file = PolicyFile {
                        format: POLICY_FORMAT,
                        scenario: name.clone(),
                        module: module.clone(),
                        fleet: trained.fleet.clone(),
                    };
                    let text = serde_json::to_string(&file).expect("a fleet serialises");
                    if let Err(source) = std::fs::write(&path, text) {
                        // Keep going: the results are still worth reporting.
                        let e = CliError::Output { path, source };
                        eprintln!("warning: {e}");
                        save_failed.get_or_insert(e);
                    }
                }
                if let Some(e) = &trained.error {
                    eprintln!("warning: {e}; evaluating the fleet as trained so far");
                    stopped.get_or_insert(e.clone());
                }
                (
                    trained.fleet,
                    Some((trained.seconds, trained.error)),
                    Some(credit),
                )
            }
        };
        let mut report = evaluate(&statics, &fleet, &eval_seeds, true);
        if let Some((secs, error)) = seconds {
            report.train_seconds = Some(secs);
            report.train_error = error.map(|e| e.to_string());
        }
        fleets.push(report);
        trained_fleets.push((fleet, credit));
    }
    println!(
        "scenario {name}, seed {seed}, {} evaluation episodes per fleet",
        eval_seeds.len()
    );
    for fleet in &fleets {
        print!("{}", fleet.table());
    }
    print!(
        "{}",
        comparison_table(&fleets, statics.config().detector.idle_threshold)
    );
    let report = RunReport {
        scenario: name,
        seed,
        episodes: eval_seeds.len(),
        fleets,
    };
    if let Some((path, file)) = json.as_mut() {
        write_json(file, path, &report)?;
    }
    // The recording comes last and re-simulates: it cannot change the results above.
    if let Some(r) = recorder.as_mut() {
        r.episode(
            &statics,
            &FleetEpisode {
                root: "heuristic",
                policy: &heuristic,
                seed: eval_seeds[0],
                flagged: flagged(&report.fleets[0]),
                credit: None,
            },
        );
        for (k, (fleet, credit)) in trained_fleets.iter_mut().enumerate() {
            let signal = credit.as_mut().and_then(|m| {
                credit_of_episode(&statics, m.as_mut(), fleet, &settings, eval_seeds[0])
                    .inspect_err(|e| {
                        eprintln!("warning: no credit signal recorded for {}: {e}", fleet.name)
                    })
                    .ok()
            });
            r.episode(
                &statics,
                &FleetEpisode {
                    root: &t.credit[k],
                    policy: fleet,
                    seed: eval_seeds[0],
                    flagged: flagged(&report.fleets[k + 1]),
                    credit: signal,
                },
            );
        }
    }
    finish_recorder(recorder)?;
    if let Some(e) = save_failed {
        return Err(e);
    }
    match stopped {
        Some(e) => Err(e.into()),
        None => Ok(()),
    }
}

fn sweep(args: &SweepArgs) -> Result<(), CliError> {
    let (statics, t) = load(&args.scenario)?;
    if args.budgets.contains(&0) {
        return Err(CliError::ZeroBudget);
    }
    let mut csv = args
        .csv
        .as_ref()
        .map(|p| open_output(p).map(|f| (p.clone(), f)))
        .transpose()?;
    let seed = statics.config().seed;
    let eval_seeds = evaluation_seeds(seed, t.eval_episodes);
    let heuristic = evaluate(
        &statics,
        &ScriptedPolicy::new(ScriptedKind::Heuristic),
        &eval_seeds,
        false,
    );
    println!(
        "scenario {}, {} evaluation episodes per fleet; heuristic: {:.1} orders/hour, {} freeloaders",
        statics.config().name,
        eval_seeds.len(),
        heuristic.orders_per_hour,
        heuristic.freeloaders.len()
    );
    println!(
        "{:>10} {:>8} {:>22} {:>24} {:>16}",
        "module", "episodes", "freeloaders mean (sd)", "orders/hour mean (sd)", "train s (mean)"
    );
    if let Some((path, file)) = csv.as_mut() {
        writeln!(
            file,
            "module,episodes,seed,freeloaders,orders_per_hour,return,train_seconds"
        )
        .map_err(|source| CliError::Output {
            path: path.clone(),
            source,
        })?;
    }
    let mut stopped = None;
    for &budget in &args.budgets {
        for module in &t.credit {
            let mut cell = Vec::new();
            for s in 1..=args.seeds {
                let (row, trained) = sweep_cell(&statics, &t, module, budget, s, &eval_seeds)?;
                if let Some(e) = trained.error {
                    eprintln!("warning: {e}");
                    stopped.get_or_insert(e);
                }
                if let Some((path, file)) = csv.as_mut() {
                    writeln!(
                        file,
                        "{},{},{},{},{:.2},{:.3},{:.3}",
                        row.module,
                        row.episodes,
                        row.seed,
                        row.freeloaders,
                        row.orders_per_hour,
                        row.team_return,
                        row.train_seconds
                    )
                    .and_then(|_| file.flush())
                    .map_err(|source| CliError::Output {
                        path: path.clone(),
                        source,
                    })?;
                }
                cell.push(row);
            }
            let (fl, fl_sd) = mean_sd(
                &cell
                    .iter()
                    .map(|r| r.freeloaders as f64)
                    .collect::<Vec<_>>(),
            );
            let (oph, oph_sd) =
                mean_sd(&cell.iter().map(|r| r.orders_per_hour).collect::<Vec<_>>());
            let (secs, _) = mean_sd(&cell.iter().map(|r| r.train_seconds).collect::<Vec<_>>());
            println!(
                "{module:>10} {budget:>8} {:>15.2} ({fl_sd:.2}) {:>17.1} ({oph_sd:>5.1}) {secs:>16.2}",
                fl, oph
            );
        }
    }
    match stopped {
        Some(e) => Err(e.into()),
        None => Ok(()),
    }
}

fn bench(args: &BenchArgs) -> Result<(), CliError> {
    let scenario = Scenario::load(&args.scenario)?;
    check_modules(&args.credit)?;
    let mut json = args
        .json
        .as_ref()
        .map(|p| open_output(p).map(|f| (p.clone(), f)))
        .transpose()?;
    let statics = Arc::new(Statics::new(scenario));
    let report = crate::bench::bench(&statics, &args.credit, args.repeats as usize);
    print!("{}", report.table());
    if let Some((path, file)) = json.as_mut() {
        write_json(file, path, &report)?;
    }
    Ok(())
}

/// The named scenario's `kind`; unreadable files count as warehouses, whose loader then
/// reports what is wrong.
fn scenario_kind(name: &str) -> String {
    crate::scenario::find(name).map_or_else(
        |_| "warehouse".into(),
        |(_, text)| crate::scenario::kind_of(&text),
    )
}

/// The chapter's team-size study: CSV, SVG and a summary table.
fn scaling_job(args: &RunArgs) -> Result<(), CliError> {
    let (path, text) = crate::scenario::find(&args.scenario.scenario)?;
    let config = crate::chapter::ScalingConfig::from_toml(&text, &path)?;
    let csv_path = args.out.join(format!("{}.csv", config.name));
    let svg_path = args.out.join(format!("{}.svg", config.name));
    let mut csv = open_output(&csv_path)?;
    let mut svg = open_output(&svg_path)?;
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| CliError::Output { path, source }
    };
    writeln!(csv, "method,n,steps,seed,p_agent0,p_others").map_err(io(&csv_path))?;
    let rows = crate::chapter::scaling_study(&config, |r| {
        let _ = writeln!(
            csv,
            "{},{},{},{},{:.6},{:.6}",
            r.method, r.n, r.steps, r.seed, r.p_agent0, r.p_others
        );
    })?;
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
                    .filter(|r| &r.method == method && r.n == n && r.steps == steps)
                    .collect();
                let (a, asd) = mean_sd(&cell.iter().map(|r| r.p_agent0).collect::<Vec<_>>());
                let (o, osd) = mean_sd(&cell.iter().map(|r| r.p_others).collect::<Vec<_>>());
                println!(
                    "{method:>13} {n:>5} {steps:>6} {a:>11.3} ({asd:.3}) {o:>11.3} ({osd:.3})"
                );
            }
        }
    }
    svg.write_all(crate::chapter::scaling_svg(&config, &rows).as_bytes())
        .map_err(io(&svg_path))?;
    println!("wrote {} and {}", csv_path.display(), svg_path.display());
    Ok(())
}

/// The source chapter's effort game: P(effort) per agent for every method.
fn effort_job(args: &RunArgs) -> Result<(), CliError> {
    let (path, text) = crate::scenario::find(&args.scenario.scenario)?;
    let config = crate::chapter::EffortConfig::from_toml(&text, &path)?;
    if args.policy.is_some()
        || args.record.is_some()
        || args.save_policy.is_some()
        || args.load_policy.is_some()
    {
        return Err(CliError::NotForEffortGame {
            scenario: config.name,
        });
    }
    let mut json = args
        .json
        .as_ref()
        .map(|p| open_output(p).map(|f| (p.clone(), f)))
        .transpose()?;
    let seed = args.seed.unwrap_or(config.seed);
    let methods = crate::chapter::run_all(&config, seed)?;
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
            methods: &'a [crate::chapter::MethodResult],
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
