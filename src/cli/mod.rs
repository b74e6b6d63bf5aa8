//! The command line: flags (clap derive), the outputs they name, what is printed, and the
//! errors. The jobs themselves are library calls ([`crate::jobs`], [`crate::effort`]);
//! `warehouse.rs` and `effort.rs` run them for each scenario kind. The binary only parses,
//! calls [`run`], and prints errors.

#[macro_use]
mod console;
mod effort;
mod fidelity;
mod reference;
mod warehouse;

use crate::credit::CreditKind;
use crate::env::WarehouseEnv;
use crate::error::ScenarioError;
use crate::experiment::{Experiment, Loaded, Reference, Request, Seeds};
use crate::files::{AtomicFile, resolved};
use crate::interrupt::Interrupted;
use crate::jobs::sweep_csv::SweepCsvError;
use crate::policy::ActorFleet;
use crate::policy::store::{PolicyFile, PolicyFileError};
use crate::record::{RecordError, Recorder};
use crate::scenario::{Override, Scenario};
use crate::sim::Statics;
use crate::train::TrainError;
use clap::{Args, Parser, Subcommand};
use effort::{effort_job, scaling_job};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use warehouse::{bench_job, main_job, scripted, sweep, team_size, tune_job};

/// The warehouse the main job, `train`, `sweep` and `fidelity` run without --scenario: a
/// regime in which the constant policies lose to the planner, so that its comparison is
/// between learners on a task that needs learning. `--scenario warehouse8` runs the original
/// rules (version 2).
const DEFAULT_WAREHOUSE: &str = "warehouse8-mixed";

/// fleetcredit: a warehouse robot fleet on rapier2d for testing multi-agent credit assignment.
///
/// Without a subcommand, runs the scenario: for a warehouse, trains a fleet with each credit
/// module of the experiment (`training.credit`, or --credit), evaluates every trained fleet
/// and the heuristic reference on the same evaluation seeds with the freeloader detector, and
/// prints one comparison (with --policy, runs that scripted fleet instead); for an effort game,
/// runs every method on it; for the team-size study, runs the study.
#[derive(Debug, Parser)]
#[command(name = "fleetcredit", version, args_conflicts_with_subcommands = true)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Debug, Subcommand)]
pub(crate) enum Command {
    /// Train a fleet with each credit module of a warehouse experiment and compare them with
    /// the heuristic (what `fleetcredit --scenario WAREHOUSE` runs); with --policy, run that
    /// scripted fleet instead.
    Train(RunArgs),
    /// Run every method on one of the source chapter's effort games (default scenario
    /// effort4).
    Effort(RunArgs),
    /// Run the source chapter's team-size study of the effort game (default scenario
    /// effort-scaling).
    EffortStudy(RunArgs),
    /// Sweep the training budget: for each module, budget and training seed, train and count
    /// freeloaders and orders/hour on the evaluation seeds; print mean and spread, write a CSV.
    Sweep(SweepArgs),
    /// Measure heuristic rollouts on one thread and on all threads (physics steps, simulated
    /// seconds and decisions per second), and per module one training iteration and one whole
    /// training run at the experiment's budget.
    Bench(BenchArgs),
    /// The team-size study in the warehouse: a budget sweep of each scenario (one CSV each,
    /// resumable), then freeloaders and orders/hour per robot against the fleet size (printed
    /// per budget, drawn at the largest) and, on a budget grid (one for every size), episodes
    /// to a good fleet against it.
    TeamSize(TeamSizeArgs),
    /// Train each module's fleet, then measure its credit against the simulator's ground
    /// truth (difference, aristocrat utility, Shapley; by re-simulation) at sampled decisions
    /// of evaluation episodes, during and after training; and the difference horizon's bias.
    Fidelity(FidelityArgs),
    /// Choose each credit module's own settings on tuning seeds: the same number of trials,
    /// seeds, training episodes and evaluation episodes for every module; write them to an
    /// experiment file (`[training.modules.NAME]` tables) that later runs pass to
    /// --experiment.
    Tune(TuneArgs),
    /// Print the command-line reference (docs/cli.md) as Markdown.
    #[command(hide = true)]
    HelpMarkdown,
}

/// `fleetcredit tune`.
#[derive(Debug, Args)]
pub(crate) struct TuneArgs {
    /// Scenario (the world): a NAME (scenarios/NAME.toml in the working folder, else the one built in), or a path.
    #[arg(long, default_value = DEFAULT_WAREHOUSE)]
    pub(crate) scenario: String,

    /// --seeds are the tuning seeds (never the seeds of a reported table), --budgets the one
    /// training budget of every trial, --eval-episodes the episodes each fleet is judged on.
    #[command(flatten)]
    pub(crate) experiment: ExperimentArgs,

    /// Settings tried per module (the first: the experiment's own), at most 1000.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u64).range(1..=1000))]
    pub(crate) trials: u64,

    /// Write the tuned experiment here: it extends the experiment tuned and gives each module
    /// its chosen settings.
    #[arg(long, value_name = "PATH")]
    pub(crate) out: PathBuf,

    /// Write every (module, trial, seed) run to this CSV file, each as it finishes; a CSV of
    /// the same experiment is resumed (its runs are not trained again).
    #[arg(long, value_name = "PATH")]
    pub(crate) csv: Option<PathBuf>,
}

/// `fleetcredit fidelity`.
#[derive(Debug, Args)]
pub(crate) struct FidelityArgs {
    /// Scenario (the world): a NAME (scenarios/NAME.toml in the working folder, else the one built in), or a path.
    #[arg(long, default_value = DEFAULT_WAREHOUSE)]
    pub(crate) scenario: String,

    #[command(flatten)]
    pub(crate) experiment: ExperimentArgs,

    /// Decisions sampled per evaluation episode after training (those with a chooser,
    /// evenly spread), at most 10000.
    #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub(crate) decisions: u64,

    /// Evaluation episodes the fidelity after training is measured on (the detector's
    /// first ones), at most 100.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..=100))]
    pub(crate) fidelity_episodes: u64,

    /// Measure fidelity during training every this many updates (0: only after training),
    /// on the first evaluation episode.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u64).range(0..=100_000))]
    pub(crate) every: u64,

    /// Decisions sampled at each measurement during training, at most 10000.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub(crate) train_decisions: u64,

    /// Write the report (every run, its curve and its fidelity) to this JSON file.
    #[arg(long, value_name = "PATH")]
    pub(crate) json: Option<PathBuf>,

    /// Write one row per (run, measurement, truth) to this CSV file.
    #[arg(long, value_name = "PATH")]
    pub(crate) csv: Option<PathBuf>,

    /// Draw fidelity against training episodes, per module and truth, to this SVG file.
    #[arg(long, value_name = "PATH")]
    pub(crate) svg: Option<PathBuf>,

    /// Write the fidelity curves to this rerun recording (`training/<module>/fidelity`).
    #[arg(long, value_name = "PATH")]
    pub(crate) record: Option<PathBuf>,

    /// Measure the fleets stored in DIR (MODULE.json, from --save-policy) instead of
    /// training: the actors stay as stored, and a module's critic learns on the fleet's own
    /// batches for the training budget.
    #[arg(long, value_name = "DIR")]
    pub(crate) load_policy: Option<PathBuf>,
}

/// The experiment every command that trains runs: the experiment file and the flags that
/// change it, the same in every command. Each flag is an override of an experiment key.
#[derive(Debug, Args, Default)]
pub(crate) struct ExperimentArgs {
    /// Experiment file: a NAME found as experiments/NAME.toml, or a path. Default:
    /// experiments/SCENARIO.toml where there is one, else the default of the scenario's kind
    /// (experiments/warehouse.toml for a warehouse).
    #[arg(long, value_name = "NAME|PATH")]
    pub(crate) experiment: Option<String>,

    /// Credit modules to train, comma-separated (shared, shared-td, difference, coma,
    /// aristocrat, shapley, mappo, ippo, vdn, qmix, shapley-q). Default: the experiment's
    /// `training.credit`.
    #[arg(long, value_delimiter = ',', value_name = "MODULES", value_parser = parse_credit)]
    pub(crate) credit: Vec<CreditKind>,

    /// Training seeds: N (seed N alone), A..B (B excluded) or A..=B; at most 10000 seeds,
    /// each at most 2^32 - 1. Default: the experiment's `seeds`, else the evaluation seed.
    #[arg(long, value_name = "SEEDS", value_parser = parse_seeds)]
    pub(crate) seeds: Option<Seeds>,

    /// Evaluation seed: every fleet is evaluated on episodes seed, seed + 1, ... Default:
    /// the experiment's `eval_seed`.
    #[arg(long, alias = "seed", value_name = "SEED", value_parser = clap::value_parser!(u64).range(..=u32::MAX as u64))]
    pub(crate) eval_seed: Option<u64>,

    /// Evaluation episodes per fleet (with --policy, the episodes run). Default: the
    /// experiment's `training.eval_episodes`.
    #[arg(long, alias = "episodes", value_name = "N", value_parser = parse_count)]
    pub(crate) eval_episodes: Option<u64>,

    /// Training budgets in episodes, comma-separated (a job that trains each module once
    /// takes one). Default: the experiment's `budgets`, else `training.episodes`.
    #[arg(long, value_delimiter = ',', value_name = "EPISODES", value_parser = parse_count)]
    pub(crate) budgets: Vec<u64>,

    /// Set any scenario or experiment key, VALUE read as TOML (or else as a string); may be
    /// repeated, e.g. --set training.lr_actor=0.01 --set orders.arrival_rate_per_s=0.5.
    /// Applied after the files; the flags above apply after it.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = Override::parse_assignment)]
    pub(crate) set: Vec<Override>,
}

fn parse_credit(text: &str) -> Result<CreditKind, String> {
    // clap names the value; the message says what it is not.
    text.parse()
        .map_err(|_: crate::scenario::UnknownCreditKind| {
            let known: Vec<&str> = CreditKind::ALL.iter().map(|k| k.name()).collect();
            format!("not a credit module (known: {})", known.join(", "))
        })
}

fn parse_seeds(text: &str) -> Result<Seeds, String> {
    text.parse()
}

/// A count of one or more (episodes), with a message that says so rather than a range to
/// 2^64.
fn parse_count(text: &str) -> Result<u64, String> {
    match text.trim().parse::<u64>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(format!("not a whole number of episodes ({e})")),
    }
}

impl ExperimentArgs {
    /// Every override these flags make, `--set` first.
    pub(crate) fn overrides(&self) -> Vec<Override> {
        let mut o = self.set.clone();
        let int = |n: u64| toml::Value::Integer(i64::try_from(n).unwrap_or(i64::MAX));
        if !self.credit.is_empty() {
            let names = self
                .credit
                .iter()
                .map(|k| toml::Value::String(k.name().into()))
                .collect();
            o.push(Override::new("training.credit", toml::Value::Array(names)).from("--credit"));
        }
        if let Some(seeds) = &self.seeds {
            o.push(Override::new("seeds", toml::Value::String(seeds.to_string())).from("--seeds"));
        }
        if let Some(seed) = self.eval_seed {
            o.push(Override::new("eval_seed", int(seed)).from("--eval-seed"));
        }
        if let Some(n) = self.eval_episodes {
            o.push(Override::new("training.eval_episodes", int(n)).from("--eval-episodes"));
        }
        if !self.budgets.is_empty() {
            let b = self.budgets.iter().map(|&n| int(n)).collect();
            o.push(Override::new("budgets", toml::Value::Array(b)).from("--budgets"));
        }
        o
    }

    /// The experiment in `scenario`, of any kind.
    pub(crate) fn load(&self, scenario: &str) -> Result<Loaded, CliError> {
        let overrides = self.overrides();
        Ok(crate::experiment::load(&Request {
            scenario,
            experiment: self.experiment.as_deref(),
            overrides: &overrides,
        })?)
    }

    /// The warehouse experiment in `scenario`; an effort game is an error.
    pub(crate) fn warehouse(&self, scenario: &str) -> Result<Experiment, CliError> {
        let overrides = self.overrides();
        Ok(crate::experiment::load_warehouse(&Request {
            scenario,
            experiment: self.experiment.as_deref(),
            overrides: &overrides,
        })?)
    }
}

/// `--jobs`, for the commands that train many runs (`sweep`, `team-size`).
#[derive(Debug, Args)]
pub(crate) struct RunsAtOnce {
    /// Runs trained at once, each on a thread of its own (its rollouts share the machine's
    /// threads). The rows are the same for any N; each run's training seconds are its wall
    /// time beside the others. At most 256.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=256))]
    pub(crate) jobs: u64,
}

/// `fleetcredit team-size`.
#[derive(Debug, Args)]
pub(crate) struct TeamSizeArgs {
    /// Warehouse scenarios, smallest fleet first, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "warehouse2,warehouse4,warehouse8,warehouse16"
    )]
    pub(crate) scenarios: Vec<String>,

    /// Each scenario runs this experiment (by default its own, as --scenario does).
    #[command(flatten)]
    pub(crate) experiment: ExperimentArgs,

    /// Folder of the per-scenario CSVs, `scaling_SCENARIO.csv` (created; existing rows are
    /// kept and skipped). Without it nothing is written but the figure.
    #[arg(long, value_name = "DIR")]
    pub(crate) out: Option<PathBuf>,

    /// Draw freeloaders and orders/hour per robot against the fleet size to this SVG file
    /// (and, on a budget grid, episodes to a good fleet).
    #[arg(long, value_name = "PATH")]
    pub(crate) svg: Option<PathBuf>,
    /// How many runs train at once.
    #[command(flatten)]
    pub(crate) runs: RunsAtOnce,
}

/// `fleetcredit bench`.
#[derive(Debug, Args)]
pub(crate) struct BenchArgs {
    /// Scenario to measure: a NAME (scenarios/NAME.toml in the working folder, else the one built in), or a path.
    #[arg(long, default_value = "warehouse8")]
    pub(crate) scenario: String,

    /// The experiment: its modules' training iteration and a whole training run at its
    /// budget are timed (seeds and evaluation flags do not apply).
    #[command(flatten)]
    pub(crate) experiment: ExperimentArgs,

    /// Repeats per measurement (the median is reported), at most 1000.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..=1000))]
    pub(crate) repeats: u64,

    /// Write the figures to this JSON file (checked before anything runs).
    #[arg(long, value_name = "PATH")]
    pub(crate) json: Option<PathBuf>,
}

/// The main job and scripted runs.
#[derive(Debug, Args)]
pub(crate) struct RunArgs {
    /// Scenario to run: a NAME (scenarios/NAME.toml in the working folder, else the one built in), or a path to a scenario file.
    /// Default: warehouse8-mixed (`effort`: effort4; `effort-study`: effort-scaling).
    #[arg(long)]
    pub(crate) scenario: Option<String>,

    #[command(flatten)]
    pub(crate) experiment: ExperimentArgs,

    /// Run this reference fleet instead of training: random, always-pick (the constant: pick
    /// whenever offered, else charge), pick-or-park (pick, else park, else charge),
    /// heuristic, or planner (multiagent rollout over the heuristic, branches to the
    /// episode's end; a clairvoyant reference).
    #[arg(long, value_parser = parse_reference)]
    pub(crate) policy: Option<Reference>,

    /// Also measure every robot's episode Shapley value (v(S): the team return with the robots
    /// outside S parked all episode), printed beside the knockout marginal: exact for 8
    /// robots or fewer (2^n coalitions per evaluation episode), else from sampled orderings.
    #[arg(long)]
    pub(crate) episode_shapley: bool,

    /// Orderings sampled per evaluation episode for the episode Shapley value when it is
    /// not exact (more than 8 robots), at most 10000.
    #[arg(long, default_value_t = 32, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub(crate) shapley_orderings: u64,

    /// Write a machine-readable report to this file (checked before anything runs).
    #[arg(long, value_name = "PATH")]
    pub(crate) json: Option<PathBuf>,

    /// With --policy: force these robots (comma-separated ids, e.g. 2,5) to loiter at the dock.
    #[arg(long, value_delimiter = ',', value_name = "IDS", requires = "policy")]
    pub(crate) loiter: Vec<usize>,

    /// Save each trained fleet as DIR/MODULE.json.
    #[arg(long, value_name = "DIR")]
    pub(crate) save_policy: Option<PathBuf>,

    /// Record the run for the rerun viewer: training curves and one evaluation episode per
    /// fleet (checked before anything runs).
    #[arg(long, value_name = "PATH.rrd")]
    pub(crate) record: Option<PathBuf>,

    /// Folder for the team-size study's CSV and SVG (scenarios of kind effort-scaling);
    /// without it they are not written.
    #[arg(long, value_name = "DIR")]
    pub(crate) out: Option<PathBuf>,

    /// Evaluate fleets stored in DIR (MODULE.json for each module) instead of training.
    #[arg(long, value_name = "DIR", conflicts_with = "save_policy")]
    pub(crate) load_policy: Option<PathBuf>,
}

fn parse_reference(text: &str) -> Result<Reference, String> {
    text.parse()
}

/// `fleetcredit sweep`.
#[derive(Debug, Args)]
pub(crate) struct SweepArgs {
    /// Scenario to run: a NAME (scenarios/NAME.toml in the working folder, else the one built in), or a path to a scenario file.
    #[arg(long, default_value = DEFAULT_WAREHOUSE)]
    pub(crate) scenario: String,

    /// Every (module, budget, training seed) is a run.
    #[command(flatten)]
    pub(crate) experiment: ExperimentArgs,

    /// Write one row per (module, budget, seed) to this CSV file; rerun with the same file to
    /// resume (runs already in it are skipped).
    #[arg(long, value_name = "PATH")]
    pub(crate) csv: Option<PathBuf>,

    /// Draw the distribution of every trained robot's idle fraction, per budget and module,
    /// to this SVG file.
    #[arg(long, value_name = "PATH")]
    pub(crate) idle_svg: Option<PathBuf>,

    /// Write one row per (module, budget) to this CSV file: means with 95% bootstrap
    /// intervals over the training seeds and one-sided permutation p-values against shared.
    #[arg(long, value_name = "PATH")]
    pub(crate) summary: Option<PathBuf>,

    /// Draw freeloaders and orders/hour against the budget, per module with 95% intervals
    /// over the training seeds, to this SVG file.
    #[arg(long, value_name = "PATH")]
    pub(crate) svg: Option<PathBuf>,

    /// Draw freeloaders and orders/hour against the simulation training saw (decisions
    /// played plus decisions re-simulated in counterfactual branches), per module, to this
    /// SVG file.
    #[arg(long, value_name = "PATH")]
    pub(crate) simulation_svg: Option<PathBuf>,

    /// Run only run INDEX of the sweep (0-based, in the order of `--list-cells`), print its
    /// row and append it to `--csv` unless it is there already: one task of a SLURM array.
    #[arg(long, value_name = "INDEX", conflicts_with_all = ["svg", "idle_svg", "simulation_svg", "summary", "list_cells"])]
    pub(crate) cell: Option<usize>,

    /// Print the sweep's runs (index, module, episodes, seed) and stop.
    #[arg(long)]
    pub(crate) list_cells: bool,
    /// How many runs train at once.
    #[command(flatten)]
    pub(crate) runs: RunsAtOnce,
}

/// Everything the command line can fail on. Each message says what is wrong once: the
/// causes it names are not repeated as sources.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The scenario or experiment could not be loaded.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// `--loiter` names a robot the scenario does not have.
    #[error("--loiter {id}: the scenario has robots 0..{count}")]
    NoSuchRobot {
        /// The robot named.
        id: usize,
        /// How many robots the scenario has.
        count: usize,
    },
    /// `--loiter` names the same robot twice.
    #[error("--loiter names robot {id} twice")]
    DuplicateLoiter {
        /// The robot named twice.
        id: usize,
    },
    /// A flag's value is out of range or does not apply to this job.
    #[error("--{flag}: {message}")]
    BadFlag {
        /// The flag, without its leading `--`.
        flag: &'static str,
        /// What is wrong with its value.
        message: String,
    },
    /// A warehouse-only flag is given with an effort-game scenario.
    #[error(
        "{scenario} is an effort game: --policy, --loiter, --episode-shapley, --record, --save-policy and --load-policy apply to warehouse scenarios"
    )]
    NotForEffortGame {
        /// The scenario's name.
        scenario: String,
    },
    /// The subcommand runs another kind of scenario than the one named.
    #[error(
        "{scenario} is {kind}: `fleetcredit {command}` runs another kind (`fleetcredit --scenario {scenario}` runs any)"
    )]
    WrongKind {
        /// The subcommand given (empty when none).
        command: String,
        /// The scenario's name.
        scenario: String,
        /// The scenario's kind, as a phrase ("a warehouse", "an effort game", ...).
        kind: &'static str,
    },
    /// An output path is also an input or another output.
    #[error("{what} {} is also {other}: refusing to overwrite it", .path.display())]
    Aliased {
        /// The output flag.
        what: String,
        /// The path as given.
        path: PathBuf,
        /// The input or output it clashes with.
        other: String,
    },
    /// An output file or directory cannot be created or written.
    #[error("cannot write {}", .path.display())]
    Output {
        /// The file or directory.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A sweep's or tune's CSV could not be read, resumed or written.
    #[error(transparent)]
    SweepCsv(#[from] SweepCsvError),
    /// A stored fleet could not be read or written.
    #[error(transparent)]
    Policy(#[from] PolicyFileError),
    /// A training run failed or stopped early; the results printed cover what was computed.
    #[error("training stopped early (the results above cover what was computed)")]
    Training(#[from] TrainError),
    /// Some trainings stopped early; the results cover the fleets as trained.
    #[error(
        "training stopped early for {} (the warnings above say why; the results cover the fleets as trained)",
        .which.join(", ")
    )]
    StoppedEarly {
        /// The modules or runs that stopped early.
        which: Vec<String>,
    },
    /// A stop was asked for (Ctrl-C) before the job finished.
    #[error(transparent)]
    Interrupted(#[from] Interrupted),
    /// stdout could not be written (a full disk, a closed descriptor; not a reader that
    /// left): the report files were still written.
    #[error("cannot write to stdout (the report files named were written)")]
    Stdout(#[source] std::io::Error),
    /// A rerun recording could not be made or finished.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// A figure could not be drawn or written.
    #[error(transparent)]
    Figure(#[from] crate::plot::PlotError),
    /// The fidelity job stopped on an error; the results printed cover what was computed.
    #[error("{0} (the results above cover what was computed)")]
    Fidelity(crate::jobs::fidelity::FidelityError),
}

/// Runs the job the flags ask for, printing the report to stdout.
pub fn run(cli: &Cli) -> Result<(), CliError> {
    handle_signals();
    let result = dispatch(cli);
    // The tables went to stdout as the job went; its files are committed by now.
    match (result, console::finish()) {
        (Err(e), _) => Err(e),
        (Ok(()), Some(source)) => Err(CliError::Stdout(source)),
        (Ok(()), None) => Ok(()),
    }
}

/// The job the flags ask for.
fn dispatch(cli: &Cli) -> Result<(), CliError> {
    match &cli.command {
        Some(Command::Sweep(args)) => sweep(args),
        Some(Command::Bench(args)) => bench_job(args),
        Some(Command::TeamSize(args)) => team_size(args),
        Some(Command::Fidelity(args)) => fidelity::fidelity_job(args),
        Some(Command::Tune(args)) => tune_job(args),
        Some(Command::HelpMarkdown) => {
            use clap::CommandFactory;
            say!("{}", reference::markdown(&Cli::command()));
            Ok(())
        }
        Some(Command::Train(args)) => run_scenario(args, Some("train"), DEFAULT_WAREHOUSE),
        Some(Command::Effort(args)) => run_scenario(args, Some("effort"), "effort4"),
        Some(Command::EffortStudy(args)) => {
            run_scenario(args, Some("effort-study"), "effort-scaling")
        }
        None => run_scenario(&cli.run, None, DEFAULT_WAREHOUSE),
    }
}

/// Runs the scenario's job by its kind; `command`, when given, is the subcommand that names
/// the kind it expects (another kind is an error).
fn run_scenario(args: &RunArgs, command: Option<&str>, default: &str) -> Result<(), CliError> {
    let name = args.scenario.as_deref().unwrap_or(default);
    let loaded = args.experiment.load(name)?;
    let (kind, fits) = match (&loaded, command) {
        (Loaded::Warehouse(_), c) => ("a warehouse", matches!(c, None | Some("train"))),
        (Loaded::Effort(_), c) => ("an effort game", matches!(c, None | Some("effort"))),
        (Loaded::EffortScaling(_), c) => (
            "the effort game's team-size study",
            matches!(c, None | Some("effort-study")),
        ),
    };
    if !fits {
        return Err(CliError::WrongKind {
            command: command.unwrap_or_default().to_string(),
            scenario: name.to_string(),
            kind,
        });
    }
    match loaded {
        Loaded::Warehouse(experiment) if args.policy.is_some() => scripted(args, *experiment),
        Loaded::Warehouse(experiment) => main_job(args, *experiment),
        Loaded::Effort(config) => effort_job(args, &config),
        Loaded::EffortScaling(config) => scaling_job(args, &config),
    }
}

/// SIGINT and SIGTERM ask the running job to stop at its next safe point (see
/// [`crate::interrupt`]); a second one exits at once, with status 130, after removing the
/// temporary files of outputs not yet written (the targets stay as they were). The signals
/// are handled on a thread of their own, where removing files is safe.
fn handle_signals() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
            return;
        };
        let flag = crate::interrupt::flag();
        std::thread::spawn(move || {
            for _ in signals.forever() {
                if flag.swap(true, std::sync::atomic::Ordering::SeqCst) {
                    crate::files::remove_temporaries();
                    std::process::exit(130);
                }
            }
        });
    });
}

/// An output a flag names, checked now (so a bad path fails before any work) and written
/// whole at the end: a kill in between leaves the file that was there.
struct Output {
    path: PathBuf,
    file: AtomicFile,
}

impl Output {
    fn create(path: &Path) -> Result<Output, CliError> {
        let file = AtomicFile::create(path).map_err(|source| CliError::Output {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(Output {
            path: path.to_path_buf(),
            file,
        })
    }

    /// An I/O error on this output.
    fn error(&self) -> impl FnOnce(std::io::Error) -> CliError + use<> {
        let path = self.path.clone();
        move |source| CliError::Output { path, source }
    }

    /// Writes the whole content and puts it in place.
    fn commit(mut self, bytes: &[u8]) -> Result<(), CliError> {
        let error = self.error();
        self.file
            .write_all(bytes)
            .and_then(|_| self.file.commit())
            .map_err(error)
    }

    /// Writes `report` as pretty JSON and puts it in place.
    fn commit_json(self, report: &impl serde::Serialize) -> Result<(), CliError> {
        let mut text = serde_json::to_vec_pretty(report).expect("reports serialise");
        text.push(b'\n');
        self.commit(&text)
    }
}

/// Every output a run names, each declared once: the files written whole at the end
/// ([`OutputPlan::file`], opened by [`OutputPlan::open`]) and the paths their own writers
/// open (a sweep CSV appended to, a recording, stored fleets: [`OutputPlan::other`]). `open`
/// checks them all, against the run's inputs and each other, before any work.
#[derive(Default)]
struct OutputPlan {
    /// (flag, path, written whole by the plan).
    entries: Vec<(String, PathBuf, bool)>,
}

/// A file output of a plan, once declared (`None`: the flag was not given).
type Slot = Option<usize>;

impl OutputPlan {
    /// A file the run writes whole at the end, if its flag names one.
    fn file(&mut self, flag: &str, path: Option<&PathBuf>) -> Slot {
        let path = path?;
        self.entries.push((flag.to_string(), path.clone(), true));
        Some(self.entries.len() - 1)
    }

    /// A path the run writes through its own writer, checked with the rest.
    fn other(&mut self, flag: &str, path: &Path) {
        self.entries
            .push((flag.to_string(), path.to_path_buf(), false));
    }

    /// Refuses outputs that name an input or each other, then opens every file output.
    fn open(self, inputs: &[(String, PathBuf)]) -> Result<Opened, CliError> {
        let named: Vec<(String, PathBuf)> = self
            .entries
            .iter()
            .map(|(flag, path, _)| (flag.clone(), path.clone()))
            .collect();
        check_no_aliases(inputs, &named)?;
        let files = self
            .entries
            .iter()
            .map(|(_, path, whole)| whole.then(|| Output::create(path)).transpose())
            .collect::<Result<_, _>>()?;
        Ok(Opened(files))
    }
}

/// The opened file outputs of a plan, taken by their slots.
struct Opened(Vec<Option<Output>>);

impl Opened {
    /// The output of `slot`, once.
    fn take(&mut self, slot: Slot) -> Option<Output> {
        slot.and_then(|k| self.0[k].take())
    }
}

/// Refuses a run whose outputs name one of its inputs or each other: the inputs a file
/// would overwrite (scenario, layout, stored fleets) and outputs that would clobber each
/// other. `inputs` and `outputs` are (what, path) pairs.
fn check_no_aliases(
    inputs: &[(String, PathBuf)],
    outputs: &[(String, PathBuf)],
) -> Result<(), CliError> {
    let resolved_inputs: Vec<PathBuf> = inputs.iter().map(|(_, p)| resolved(p)).collect();
    for (k, (what, path)) in outputs.iter().enumerate() {
        let r = resolved(path);
        let clash = inputs
            .iter()
            .zip(&resolved_inputs)
            .find(|(_, ri)| **ri == r)
            .map(|((other, _), _)| other.clone())
            .or_else(|| {
                outputs[..k]
                    .iter()
                    .find(|(_, p)| resolved(p) == r)
                    .map(|(other, _)| format!("the {other} output"))
            });
        if let Some(other) = clash {
            return Err(CliError::Aliased {
                what: what.clone(),
                path: path.clone(),
                other,
            });
        }
    }
    Ok(())
}

/// A flag's value checked against its bound, the error naming the flag.
fn flag_check(
    flag: &'static str,
    check: Result<(), crate::scenario::RangeViolation>,
) -> Result<(), CliError> {
    check.map_err(|v| CliError::BadFlag {
        flag,
        message: v.message,
    })
}

/// The stored fleets `--load-policy DIR` names (`DIR/MODULE.json`), as inputs an output must
/// not overwrite.
fn stored_fleet_inputs(dir: Option<&Path>, modules: &[CreditKind]) -> Vec<(String, PathBuf)> {
    dir.into_iter()
        .flat_map(|dir| {
            modules
                .iter()
                .map(move |&m| ("a --load-policy file".into(), PolicyFile::path(dir, m)))
        })
        .collect()
}

/// The fleets stored in `dir`, one per module (checked against the scenario), or `None`
/// without `--load-policy`.
fn read_stored_fleets(
    statics: &Arc<Statics>,
    dir: Option<&Path>,
    modules: &[CreditKind],
) -> Result<Option<Vec<ActorFleet>>, CliError> {
    let Some(dir) = dir else {
        return Ok(None);
    };
    let env = WarehouseEnv::new(Arc::clone(statics), 0);
    let name = &statics.config().name;
    let fleets = modules
        .iter()
        .map(|&m| PolicyFile::read(&PolicyFile::path(dir, m), m, name, &env).map(|f| f.fleet))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Some(fleets))
}

/// The experiment's files (scenario, layout, experiment files), as inputs an output must not
/// overwrite.
fn experiment_inputs(experiment: &Experiment) -> Vec<(String, PathBuf)> {
    let scenario: &Scenario = &experiment.scenario;
    let mut inputs = vec![
        ("the scenario file".into(), scenario.path.clone()),
        ("the layout file".into(), scenario.layout_path()),
    ];
    for f in &experiment.files {
        inputs.push(("an experiment file".into(), f.clone()));
    }
    inputs
}

fn open_recorder(args: &RunArgs) -> Result<Option<Recorder>, CliError> {
    Ok(args.record.as_deref().map(Recorder::to_file).transpose()?)
}

/// Finishes a recording after the results are out: its error, if any, is reported then.
fn finish_recorder(recorder: Option<Recorder>) -> Result<(), CliError> {
    Ok(recorder.map(Recorder::finish).transpose().map(|_| ())?)
}
