//! The command line: flags (clap derive) and the jobs they run. The binary only parses,
//! calls [`run`], and prints errors.

use crate::credit::CreditKind;
use crate::effort::{self, ScalingRow};
use crate::error::ScenarioError;
use crate::jobs::bench::bench;
use crate::jobs::compare::{Compare, Progress, batch_figures};
use crate::jobs::sweep::run_sweep;
use crate::jobs::{evaluate, evaluation_seeds};
use crate::policy::store::{PolicyFile, PolicyFileError};
use crate::policy::{ScriptedKind, ScriptedPolicy};
use crate::record::{EpisodeCapture, RecordError, Recorder};
use crate::report::{RunReport, comparison_table};
use crate::rollout::Batch;
use crate::scenario::{EffortConfig, ScalingConfig, Scenario, ScenarioKind, TrainingConfig};
use crate::sim::Statics;
use crate::stats::mean_sd;
use crate::train::{TrainError, Trained, UpdateLog};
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
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "shared,coma,difference"
    )]
    pub credit: Vec<CreditKind>,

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
    #[arg(long, value_enum, value_delimiter = ',', value_name = "MODULES")]
    pub credit: Vec<CreditKind>,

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
    #[error("--{flag} {value}: must be a finite number > 0")]
    BadValue { flag: &'static str, value: f64 },
    #[error(
        "{scenario} is an effort game: --policy, --record, --save-policy and --load-policy apply to warehouse scenarios"
    )]
    NotForEffortGame { scenario: String },
    #[error("{scenario} is an effort game: sweep and bench run on warehouse scenarios")]
    NotAWarehouse { scenario: String },
    #[error("--budgets: a budget must be at least 1 episode")]
    ZeroBudget,
    #[error("cannot write {}", .path.display())]
    Output {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Policy(#[from] PolicyFileError),
    #[error("training stopped early (the results above cover what was computed): {0}")]
    Training(#[from] TrainError),
    #[error(transparent)]
    Record(#[from] RecordError),
}

/// Runs the job the flags ask for, printing the report to stdout.
pub fn run(cli: &Cli) -> Result<(), CliError> {
    match &cli.command {
        Some(Command::Sweep(args)) => sweep(args),
        Some(Command::Bench(args)) => bench_job(args),
        None => match crate::scenario::load(&cli.run.scenario.scenario)? {
            ScenarioKind::Warehouse(scenario) if cli.run.policy.is_some() => {
                scripted(&cli.run, *scenario)
            }
            ScenarioKind::Warehouse(scenario) => main_job(&cli.run, *scenario),
            ScenarioKind::Effort(config) => effort_job(&cli.run, &config),
            ScenarioKind::EffortScaling(config) => scaling_job(&cli.run, &config),
        },
    }
}

/// The warehouse scenario a sweep or bench names.
fn warehouse(name: &str) -> Result<Scenario, CliError> {
    match crate::scenario::load(name)? {
        ScenarioKind::Warehouse(scenario) => Ok(*scenario),
        ScenarioKind::Effort(c) => Err(CliError::NotAWarehouse { scenario: c.name }),
        ScenarioKind::EffortScaling(c) => Err(CliError::NotAWarehouse { scenario: c.name }),
    }
}

/// The scenario's `[training]` table with the command line's overrides.
fn training_config(scenario: &Scenario, args: &ScenarioArgs) -> Result<TrainingConfig, CliError> {
    let mut t = scenario.config.training.clone();
    if !args.credit.is_empty() {
        t.credit = args.credit.clone();
    }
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
    Ok(t)
}

/// Creates `path` now, so a bad path fails before any work.
fn open_output(path: &Path) -> Result<File, CliError> {
    File::create(path).map_err(|source| CliError::Output {
        path: path.to_path_buf(),
        source,
    })
}

/// Opens an optional output path now.
fn open_optional(path: Option<&PathBuf>) -> Result<Option<(PathBuf, File)>, CliError> {
    path.map(|p| open_output(p).map(|f| (p.clone(), f)))
        .transpose()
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

fn open_recorder(args: &RunArgs) -> Result<Option<Recorder>, CliError> {
    Ok(args.record.as_deref().map(Recorder::to_file).transpose()?)
}

/// Finishes a recording after the results are out: its error, if any, is reported then.
fn finish_recorder(recorder: Option<Recorder>) -> Result<(), CliError> {
    Ok(recorder.map(Recorder::finish).transpose().map(|_| ())?)
}

fn scripted(args: &RunArgs, scenario: Scenario) -> Result<(), CliError> {
    let statics = Arc::new(Statics::new(scenario));
    let count = statics.config().robots.count;
    if let Some(&id) = args.loiter.iter().find(|&&id| id >= count) {
        return Err(CliError::NoSuchRobot { id, count });
    }
    let mut json = open_optional(args.json.as_ref())?;
    let seed = args.seed.unwrap_or(statics.config().seed);
    let episodes = args.scenario.episodes.unwrap_or(1) as usize;
    let seeds = evaluation_seeds(seed, episodes);
    let kind = args.policy.expect("scripted runs have a policy");
    let policy = ScriptedPolicy {
        kind,
        loiter: args.loiter.clone(),
    };
    let mut recorder = open_recorder(args)?;
    let env = crate::env::WarehouseEnv::new(Arc::clone(&statics), seeds[0]);
    let mut capture = recorder.is_some().then(|| EpisodeCapture::new(&env));
    let detection = crate::detect::detect(&statics, &policy, &seeds, true, &mut capture);
    let fleet =
        crate::report::FleetReport::new(&crate::policy::FleetPolicy::name(&policy), &detection);
    let name = statics.config().name.clone();
    println!("scenario {name}, seed {seed}");
    print!("{}", fleet.table());
    let report = RunReport {
        scenario: name,
        seed,
        episodes,
        fleets: vec![fleet],
    };
    if let Some((path, file)) = json.as_mut() {
        write_json(file, path, &report)?;
    }
    if let (Some(r), Some(capture)) = (recorder.as_mut(), &capture) {
        let root = match kind {
            ScriptedKind::Heuristic => "heuristic",
            ScriptedKind::Random => "random",
        };
        r.episode(
            &statics.scenario.layout,
            root,
            capture,
            &detection.flags(),
            None,
        );
    }
    finish_recorder(recorder)
}

/// The main job's progress: a bar per module, training curves into the recording, and each
/// trained fleet stored as soon as it is trained.
struct MainProgress<'a> {
    statics: &'a Statics,
    scenario: String,
    bar: Option<ProgressBar>,
    recorder: Option<&'a mut Recorder>,
    save_dir: Option<&'a Path>,
    save_failed: Option<CliError>,
}

impl Progress for MainProgress<'_> {
    fn training_started(&mut self, module: CreditKind, episodes: usize) {
        let bar = ProgressBar::new(episodes as u64).with_style(
            ProgressStyle::with_template("{prefix:>10} [{bar:30}] {pos}/{len} episodes {msg}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        bar.set_prefix(module.name());
        self.bar = Some(bar);
    }

    fn update(
        &mut self,
        module: CreditKind,
        log: &UpdateLog,
        batch: &Batch<crate::env::WarehouseEnv>,
    ) {
        if let Some(bar) = &self.bar {
            bar.set_position(log.episodes as u64);
            bar.set_message(format!("return {:.1}", log.mean_return));
        }
        if let Some(r) = self.recorder.as_mut() {
            let (orders_per_hour, freeloaders) = batch_figures(self.statics, batch);
            r.training_point(
                module.name(),
                log.episodes,
                log.mean_return,
                orders_per_hour,
                freeloaders,
            );
        }
    }

    fn trained(&mut self, module: CreditKind, trained: &Trained) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
        if let Some(dir) = self.save_dir {
            let file = PolicyFile {
                format: crate::policy::store::POLICY_FORMAT,
                scenario: self.scenario.clone(),
                module,
                fleet: trained.fleet.clone(),
            };
            if let Err(e) = file.write(&PolicyFile::path(dir, module)) {
                // Keep going: the results are still worth reporting.
                let e = CliError::from(e);
                eprintln!("warning: {e}");
                self.save_failed.get_or_insert(e);
            }
        }
        if let Some(e) = &trained.error {
            eprintln!("warning: {e}; evaluating the fleet as trained so far");
        }
    }
}

fn main_job(args: &RunArgs, scenario: Scenario) -> Result<(), CliError> {
    let t = training_config(&scenario, &args.scenario)?;
    let statics = Arc::new(Statics::new(scenario));
    let name = statics.config().name.clone();
    let mut json = open_optional(args.json.as_ref())?;
    // Every output and every stored fleet is checked before any work; the policy folder is
    // created last, so a failed check leaves nothing behind.
    let mut recorder = open_recorder(args)?;
    let stored = match &args.load_policy {
        Some(dir) => {
            let env = crate::env::WarehouseEnv::new(Arc::clone(&statics), 0);
            Some(
                t.credit
                    .iter()
                    .map(|&m| PolicyFile::read(&PolicyFile::path(dir, m), &env).map(|f| f.fleet))
                    .collect::<Result<Vec<_>, _>>()?,
            )
        }
        None => None,
    };
    if let Some(dir) = &args.save_policy {
        std::fs::create_dir_all(dir).map_err(|source| CliError::Output {
            path: dir.clone(),
            source,
        })?;
    }
    let seed = args.seed.unwrap_or(statics.config().seed);
    let mut progress = MainProgress {
        statics: &statics,
        scenario: name.clone(),
        bar: None,
        recorder: recorder.as_mut(),
        save_dir: args.save_policy.as_deref(),
        save_failed: None,
    };
    let comparison = Compare {
        statics: &statics,
        training: &t,
        seed,
        stored,
        capture: args.record.is_some(),
    }
    .run(&mut progress);
    let save_failed = progress.save_failed.take();
    drop(progress);
    let report = &comparison.report;
    println!(
        "scenario {name}, seed {seed}, {} evaluation episodes per fleet",
        report.episodes
    );
    for fleet in &report.fleets {
        print!("{}", fleet.table());
    }
    print!(
        "{}",
        comparison_table(&report.fleets, statics.config().detector.idle_threshold)
    );
    if let Some((path, file)) = json.as_mut() {
        write_json(file, path, report)?;
    }
    // The recording comes last: it shows the captured evaluation episodes.
    if let Some(r) = recorder.as_mut() {
        for c in &comparison.captured {
            let credit = match &c.credit {
                Some(Err(e)) => {
                    eprintln!("warning: no credit signal recorded for {}: {e}", c.root);
                    None
                }
                Some(Ok(signal)) => Some(signal.as_slice()),
                None => None,
            };
            r.episode(
                &statics.scenario.layout,
                &c.root,
                &c.episode,
                &c.flags,
                credit,
            );
        }
    }
    finish_recorder(recorder)?;
    if let Some(e) = save_failed {
        return Err(e);
    }
    match comparison.stopped {
        Some(e) => Err(e.into()),
        None => Ok(()),
    }
}

fn sweep(args: &SweepArgs) -> Result<(), CliError> {
    let scenario = warehouse(&args.scenario.scenario)?;
    let t = training_config(&scenario, &args.scenario)?;
    let statics = Arc::new(Statics::new(scenario));
    if args.budgets.contains(&0) {
        return Err(CliError::ZeroBudget);
    }
    let mut csv = open_optional(args.csv.as_ref())?;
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
    let csv_error = |path: &Path| {
        let path = path.to_path_buf();
        move |source| CliError::Output { path, source }
    };
    if let Some((path, file)) = csv.as_mut() {
        writeln!(
            file,
            "module,episodes,seed,freeloaders,orders_per_hour,return,train_seconds"
        )
        .map_err(csv_error(path))?;
    }
    let mut stopped = None;
    run_sweep(
        &statics,
        &t,
        &args.budgets,
        args.seeds,
        &eval_seeds,
        |row, trained| {
            if let Some(e) = &trained.error {
                eprintln!("warning: {e}");
                stopped.get_or_insert(e.clone());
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
                .map_err(csv_error(path))?;
            }
            Ok::<(), CliError>(())
        },
        |module, budget, cell| {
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
        },
    )?;
    match stopped {
        Some(e) => Err(e.into()),
        None => Ok(()),
    }
}

fn bench_job(args: &BenchArgs) -> Result<(), CliError> {
    let scenario = warehouse(&args.scenario)?;
    let mut json = open_optional(args.json.as_ref())?;
    let statics = Arc::new(Statics::new(scenario));
    let report = bench(&statics, &args.credit, args.repeats as usize);
    print!("{}", report.table());
    if let Some((path, file)) = json.as_mut() {
        write_json(file, path, &report)?;
    }
    Ok(())
}

/// The chapter's team-size study: CSV, SVG and a summary table.
fn scaling_job(args: &RunArgs, config: &ScalingConfig) -> Result<(), CliError> {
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
fn effort_job(args: &RunArgs, config: &EffortConfig) -> Result<(), CliError> {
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
