//! The command line: flags (clap derive), the outputs they name, what is printed, and the
//! errors. The jobs themselves are library calls ([`crate::jobs`], [`crate::effort`]);
//! `warehouse.rs` and `effort.rs` run them for each scenario kind. The binary only parses,
//! calls [`run`], and prints errors.

mod effort;
mod fidelity;
mod warehouse;

use crate::credit::CreditKind;
use crate::env::WarehouseEnv;
use crate::error::ScenarioError;
use crate::files::{AtomicFile, resolved};
use crate::interrupt::Interrupted;
use crate::jobs::sweep_csv::SweepCsvError;
use crate::policy::ActorFleet;
use crate::policy::ScriptedKind;
use crate::policy::store::{PolicyFile, PolicyFileError};
use crate::record::{RecordError, Recorder};
use crate::scenario::limits::{MAX_SEEDS, MAX_TRAINING_EPISODES};
use crate::scenario::{Scenario, ScenarioKind, TrainingConfig};
use crate::sim::Statics;
use crate::train::TrainError;
use clap::{Args, Parser, Subcommand};
use effort::{effort_job, scaling_job};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use warehouse::{bench_job, main_job, scripted, sweep, team_size};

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
    /// The team-size study in the warehouse: a budget sweep of each scenario (one CSV each,
    /// resumable), then freeloaders and orders/hour per robot against the fleet size.
    TeamSize(TeamSizeArgs),
    /// Train each module's fleet, then measure its credit against the simulator's ground
    /// truth (difference, aristocrat utility, Shapley; by re-simulation) at sampled decisions
    /// of evaluation episodes, during and after training; and the difference horizon's bias.
    Fidelity(FidelityArgs),
}

/// `fleetcredit fidelity`.
#[derive(Debug, Args)]
pub struct FidelityArgs {
    /// The scenario, its training overrides and --credit (default here: shared, coma,
    /// difference, aristocrat, shapley). --episodes sets the detector's evaluation episodes.
    #[command(flatten)]
    pub scenario: ScenarioArgs,

    /// Evaluation seed: the detector's episode k uses seed + k. Defaults to the scenario's.
    #[arg(long, value_parser = clap::value_parser!(u64).range(..=u32::MAX as u64))]
    pub seed: Option<u64>,

    /// Training seeds: A..B (B excluded), A..=B, or one seed. Defaults to the evaluation
    /// seed.
    #[arg(long, value_name = "RANGE", value_parser = parse_seed_range)]
    pub seeds: Option<SeedRange>,

    /// Decisions sampled per evaluation episode after training (those with a chooser,
    /// evenly spread), at most 10000.
    #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub decisions: u64,

    /// Evaluation episodes the fidelity after training is measured on (the detector's
    /// first ones), at most 100.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..=100))]
    pub fidelity_episodes: u64,

    /// Measure fidelity during training every this many updates (0: only after training),
    /// on the first evaluation episode.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u64).range(0..=100_000))]
    pub every: u64,

    /// Decisions sampled at each measurement during training, at most 10000.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub train_decisions: u64,

    /// Write the report (every run, its curve and its fidelity) to this JSON file.
    #[arg(long, value_name = "PATH")]
    pub json: Option<PathBuf>,

    /// Write one row per (run, measurement, truth) to this CSV file.
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,

    /// Draw fidelity against training episodes, per module and truth, to this SVG file.
    #[arg(long, value_name = "PATH")]
    pub svg: Option<PathBuf>,

    /// Write the fidelity curves to this rerun recording (`training/<module>/fidelity`).
    #[arg(long, value_name = "PATH")]
    pub record: Option<PathBuf>,

    /// Measure the fleets stored in DIR (MODULE.json, from --save-policy) instead of
    /// training: the actors stay as stored, and a module's critic learns on the fleet's own
    /// batches for the training budget.
    #[arg(long, value_name = "DIR")]
    pub load_policy: Option<PathBuf>,
}

/// Seeds `start..end` (end excluded).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SeedRange {
    pub start: u64,
    pub end: u64,
}

impl SeedRange {
    pub fn seeds(&self) -> Vec<u64> {
        (self.start..self.end).collect()
    }
}

impl std::fmt::Display for SeedRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}..{}", self.start, self.end)
    }
}

/// A sweep's `--seeds`: `N` is seeds 1..=N (as before ranges), else a range as
/// [`parse_seed_range`].
pub fn parse_sweep_seeds(text: &str) -> Result<SeedRange, String> {
    if text.contains("..") {
        return parse_seed_range(text);
    }
    let n: u64 = text
        .trim()
        .parse()
        .map_err(|_| format!("'{text}' is neither a seed count nor a range A..B"))?;
    parse_seed_range(&format!("1..={n}"))
}

/// `A..B` (B excluded), `A..=B` or `A`: at least one and at most [`MAX_SEEDS`] seeds, each
/// at most 2^32 - 1.
pub fn parse_seed_range(text: &str) -> Result<SeedRange, String> {
    let number = |part: &str| -> Result<u64, String> {
        let n: u64 = part
            .trim()
            .parse()
            .map_err(|_| format!("'{part}' is not a seed (a whole number)"))?;
        if n > u32::MAX as u64 {
            return Err(format!("seed {n} is above 2^32 - 1"));
        }
        Ok(n)
    };
    let (start, end) = if let Some((a, b)) = text.split_once("..=") {
        (number(a)?, number(b)?.saturating_add(1))
    } else if let Some((a, b)) = text.split_once("..") {
        (number(a)?, number(b)?)
    } else {
        let a = number(text)?;
        (a, a + 1)
    };
    if end <= start {
        return Err(format!("'{text}' holds no seed"));
    }
    if end - start > MAX_SEEDS {
        return Err(format!(
            "'{text}' holds {} seeds, at most {MAX_SEEDS}",
            end - start
        ));
    }
    Ok(SeedRange { start, end })
}

/// The modules a benchmark or a study measures.
#[derive(Debug, Args)]
pub struct ModuleArgs {
    /// Credit modules, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "shared,coma,difference"
    )]
    pub credit: Vec<CreditKind>,
}

/// `fleetcredit team-size`.
#[derive(Debug, Args)]
pub struct TeamSizeArgs {
    /// Warehouse scenarios, smallest fleet first, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "warehouse2,warehouse4,warehouse8,warehouse16"
    )]
    pub scenarios: Vec<String>,

    #[command(flatten)]
    pub modules: ModuleArgs,

    /// Training episodes per module (the same for every fleet size).
    #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(u64).range(1..=MAX_TRAINING_EPISODES as u64))]
    pub budget: u64,

    /// Training seeds per (scenario, module): N (seeds 1..=N), A..B (B excluded) or A..=B.
    #[arg(long, default_value = "5", value_name = "N|RANGE", value_parser = parse_sweep_seeds)]
    pub seeds: SeedRange,

    /// Evaluation seed: every fleet is evaluated on episodes seed, seed + 1, ... Defaults to
    /// each scenario's seed.
    #[arg(long, value_parser = clap::value_parser!(u64).range(..=u32::MAX as u64))]
    pub eval_seed: Option<u64>,

    /// Folder of the per-scenario CSVs, `scaling_SCENARIO.csv` (created; existing rows are
    /// kept and skipped).
    #[arg(long, value_name = "DIR", default_value = "results")]
    pub out: PathBuf,

    /// The figure, SVG.
    #[arg(
        long,
        value_name = "PATH",
        default_value = "results/scaling_warehouse.svg"
    )]
    pub svg: PathBuf,
}

/// `fleetcredit bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Scenario to measure: a NAME found as scenarios/NAME.toml, or a path.
    #[arg(long, default_value = "warehouse8")]
    pub scenario: String,

    /// The modules whose training iteration and training run are timed.
    #[command(flatten)]
    pub modules: ModuleArgs,

    /// Repeats per measurement (the median is reported), at most 1000.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..=1000))]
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

    /// Credit modules to train, comma-separated (shared, shared-td, difference, coma,
    /// aristocrat, shapley);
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

impl ScenarioArgs {
    /// The first flag given that only a warehouse reads (the module list and `[training]`
    /// overrides), if any: an effort game would silently ignore it.
    pub fn warehouse_flag(&self) -> Option<&'static str> {
        [
            (!self.credit.is_empty(), "--credit"),
            (self.episodes.is_some(), "--episodes"),
            (self.train_episodes.is_some(), "--train-episodes"),
            (self.batch_episodes.is_some(), "--batch-episodes"),
            (self.lr_actor.is_some(), "--lr-actor"),
            (self.lr_critic.is_some(), "--lr-critic"),
            (self.entropy.is_some(), "--entropy"),
            (self.difference_horizon.is_some(), "--difference-horizon"),
        ]
        .into_iter()
        .find_map(|(given, flag)| given.then_some(flag))
    }
}

/// The main job and scripted runs.
#[derive(Debug, Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,

    /// Run this scripted fleet instead of training.
    #[arg(long, value_enum)]
    pub policy: Option<ScriptedKind>,

    /// Also measure every robot's episode Shapley value (v(S): the team return with the robots
    /// outside S parked all episode), printed beside the knockout marginal: exact for 8
    /// robots or fewer (2^n coalitions per evaluation episode), else from sampled orderings.
    #[arg(long)]
    pub episode_shapley: bool,

    /// Orderings sampled per evaluation episode for the episode Shapley value when it is
    /// not exact (more than 8 robots), at most 10000.
    #[arg(long, default_value_t = 32, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub shapley_orderings: u64,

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

    /// Training seeds for every (module, budget): N (seeds 1..=N), A..B (B excluded) or
    /// A..=B; at most 10000.
    #[arg(long, default_value = "5", value_name = "N|RANGE", value_parser = parse_sweep_seeds)]
    pub seeds: SeedRange,

    /// Evaluation seed: every fleet is evaluated on episodes seed, seed + 1, ...
    /// (`[training] eval_episodes` of them). Defaults to the scenario's seed.
    #[arg(long, value_parser = clap::value_parser!(u64).range(..=u32::MAX as u64))]
    pub eval_seed: Option<u64>,

    /// Write one row per (module, budget, seed) to this CSV file; rerun with the same file to
    /// resume (runs already in it are skipped).
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,

    /// Draw the distribution of every trained robot's idle fraction, per budget and module,
    /// to this SVG file.
    #[arg(long, value_name = "PATH")]
    pub idle_svg: Option<PathBuf>,

    /// Write one row per (module, budget) to this CSV file: means with 95% bootstrap
    /// intervals over the training seeds and one-sided permutation p-values against shared.
    #[arg(long, value_name = "PATH")]
    pub summary: Option<PathBuf>,

    /// Draw freeloaders and orders/hour against the budget, per module with 95% intervals
    /// over the training seeds, to this SVG file.
    #[arg(long, value_name = "PATH")]
    pub svg: Option<PathBuf>,

    /// Draw freeloaders and orders/hour against the simulation training saw (decisions
    /// played plus decisions re-simulated in counterfactual branches), per module, to this
    /// SVG file.
    #[arg(long, value_name = "PATH")]
    pub simulation_svg: Option<PathBuf>,

    /// Run only run INDEX of the sweep (0-based, in the order of `--list-cells`), print its
    /// row and append it to `--csv` unless it is there already: one task of a SLURM array.
    #[arg(long, value_name = "INDEX", conflicts_with_all = ["svg", "idle_svg", "simulation_svg", "summary", "list_cells"])]
    pub cell: Option<usize>,

    /// Print the sweep's runs (index, module, episodes, seed) and stop.
    #[arg(long)]
    pub list_cells: bool,
}

/// Everything the command line can fail on. Each message says what is wrong once: the
/// causes it names are not repeated as sources.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("--loiter {id}: the scenario has robots 0..{count}")]
    NoSuchRobot { id: usize, count: usize },
    #[error("--loiter names robot {id} twice")]
    DuplicateLoiter { id: usize },
    #[error("--{flag}: {message}")]
    BadFlag { flag: &'static str, message: String },
    #[error(
        "{scenario} is an effort game: --policy, --record, --save-policy and --load-policy apply to warehouse scenarios"
    )]
    NotForEffortGame { scenario: String },
    #[error(
        "{scenario} is an effort game: {flag} applies to warehouse scenarios (an effort game takes its settings from its file's [training] table, or the study's keys)"
    )]
    WarehouseFlag {
        scenario: String,
        flag: &'static str,
    },
    #[error("{scenario} is an effort game: sweep and bench run on warehouse scenarios")]
    NotAWarehouse { scenario: String },
    #[error("{what} {} is also {other}: refusing to overwrite it", .path.display())]
    Aliased {
        what: String,
        path: PathBuf,
        other: String,
    },
    #[error("cannot write {}", .path.display())]
    Output {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    SweepCsv(#[from] SweepCsvError),
    #[error(transparent)]
    Policy(#[from] PolicyFileError),
    #[error("training stopped early (the results above cover what was computed)")]
    Training(#[from] TrainError),
    #[error(transparent)]
    Interrupted(#[from] Interrupted),
    #[error(transparent)]
    Record(#[from] RecordError),
    #[error(transparent)]
    Figure(#[from] crate::plot::PlotError),
    #[error("{0} (the results above cover what was computed)")]
    Fidelity(crate::jobs::fidelity::FidelityError),
}

/// Runs the job the flags ask for, printing the report to stdout.
pub fn run(cli: &Cli) -> Result<(), CliError> {
    handle_signals();
    match &cli.command {
        Some(Command::Sweep(args)) => sweep(args),
        Some(Command::Bench(args)) => bench_job(args),
        Some(Command::TeamSize(args)) => team_size(args),
        Some(Command::Fidelity(args)) => fidelity::fidelity_job(args),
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

/// SIGINT and SIGTERM ask the running job to stop at its next safe point (see
/// [`crate::interrupt`]); a second one exits at once, with status 130.
fn handle_signals() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let flag = crate::interrupt::flag();
        for signal in [SIGINT, SIGTERM] {
            // Registered first, so it sees the flag as it was before this signal.
            let _ = signal_hook::flag::register_conditional_shutdown(signal, 130, flag.clone());
            let _ = signal_hook::flag::register(signal, flag.clone());
        }
    });
}

/// The warehouse scenario a sweep or bench names.
fn warehouse(name: &str) -> Result<Scenario, CliError> {
    match crate::scenario::load(name)? {
        ScenarioKind::Warehouse(scenario) => Ok(*scenario),
        ScenarioKind::Effort(c) => Err(CliError::NotAWarehouse { scenario: c.name }),
        ScenarioKind::EffortScaling(c) => Err(CliError::NotAWarehouse { scenario: c.name }),
    }
}

/// The scenario's `[training]` table with the command line's overrides, each checked
/// against the same bound as in a scenario file and reported by its flag.
fn training_config(scenario: &Scenario, args: &ScenarioArgs) -> Result<TrainingConfig, CliError> {
    let mut t = scenario.config.training.clone();
    if !args.credit.is_empty() {
        t.credit = args.credit.clone();
    }
    let mut flags = vec![("credit", "training.credit")];
    let mut set_count = |flag, field, value: Option<u64>, slot: &mut usize| {
        if let Some(n) = value {
            *slot = usize::try_from(n).unwrap_or(usize::MAX);
            flags.push((flag, field));
        }
    };
    set_count(
        "train-episodes",
        "training.episodes",
        args.train_episodes,
        &mut t.episodes,
    );
    set_count(
        "batch-episodes",
        "training.batch_episodes",
        args.batch_episodes,
        &mut t.batch_episodes,
    );
    set_count(
        "episodes",
        "training.eval_episodes",
        args.episodes,
        &mut t.eval_episodes,
    );
    for (flag, field, value, slot) in [
        (
            "lr-actor",
            "training.lr_actor",
            args.lr_actor,
            &mut t.lr_actor,
        ),
        (
            "lr-critic",
            "training.lr_critic",
            args.lr_critic,
            &mut t.lr_critic,
        ),
        ("entropy", "training.entropy", args.entropy, &mut t.entropy),
        (
            "difference-horizon",
            "training.difference_horizon_s",
            args.difference_horizon,
            &mut t.difference_horizon_s,
        ),
    ] {
        if let Some(v) = value {
            *slot = v;
            flags.push((flag, field));
        }
    }
    t.validate().map_err(|v| {
        match flags.iter().find(|(_, field)| *field == v.field) {
            Some(&(flag, _)) => CliError::BadFlag {
                flag,
                message: v.message,
            },
            // Not a flag's value: the scenario file's, which was checked when it loaded.
            None => CliError::Scenario(v.in_file(&scenario.path)),
        }
    })?;
    Ok(t)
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

/// Opens an optional output now.
fn open_optional(path: Option<&PathBuf>) -> Result<Option<Output>, CliError> {
    path.map(|p| Output::create(p)).transpose()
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

/// An optional output flag's (what, path) pair, for [`check_no_aliases`].
fn named(flag: &str, path: Option<&PathBuf>) -> Vec<(String, PathBuf)> {
    path.map(|p| (flag.to_string(), p.clone()))
        .into_iter()
        .collect()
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

/// The scenario's files, as inputs an output must not overwrite.
fn scenario_inputs(scenario: &Scenario) -> Vec<(String, PathBuf)> {
    vec![
        ("the scenario file".into(), scenario.path.clone()),
        ("the layout file".into(), scenario.layout_path()),
    ]
}

fn open_recorder(args: &RunArgs) -> Result<Option<Recorder>, CliError> {
    Ok(args.record.as_deref().map(Recorder::to_file).transpose()?)
}

/// Finishes a recording after the results are out: its error, if any, is reported then.
fn finish_recorder(recorder: Option<Recorder>) -> Result<(), CliError> {
    Ok(recorder.map(Recorder::finish).transpose().map(|_| ())?)
}
