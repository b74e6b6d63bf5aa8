//! The warehouse jobs as the command line runs them: a scripted fleet, the main comparison,
//! the budget sweep and the benchmark.

use super::{
    BenchArgs, CliError, OutputPlan, RunArgs, Slot, SweepArgs, TeamSizeArgs, TuneArgs,
    experiment_inputs, finish_recorder, flag_check, open_recorder, read_stored_fleets,
    stored_fleet_inputs,
};
use crate::credit::CreditKind;
use crate::detect::{self, Detector, detect_with_progress};
use crate::env::WarehouseEnv;
use crate::experiment::Experiment;
use crate::interrupt::Interrupted;
use crate::jobs::bench::bench;
use crate::jobs::compare::{Compare, Progress, batch_figures};
use crate::jobs::sweep::{
    CellSummary, EpisodesToGood, GOOD_FLEET_SHARE, Interval, SweepAxis, SweepCell, SweepRow,
    TeamSizePoint, TimeToGood, episodes_to_good, find_run, idle_figure, run_sweep, summarize,
    sweep_cell, sweep_cells, sweep_figure, team_size_figure, time_to_good,
};
use crate::jobs::sweep_csv::{RunsOf, SWEEP_HEADER, SweepCsv, row_line};
use crate::jobs::{evaluate_heuristic, evaluate_references};
use crate::plan::ReferencePolicy;
use crate::policy::ScriptedPolicy;
use crate::policy::store::{POLICY_FORMAT, PolicyFile};
use crate::record::{EpisodeCapture, Recorder};
use crate::report::{FleetReport, RunReport, comparison_table, robot_table_legend, wrapped};
use crate::rollout::Batch;
use crate::scenario::limits;
use crate::sim::Statics;
use crate::stats::mean_sd;
use crate::train::{TrainError, Trained, UpdateLog};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The outputs of a main job or scripted run: the JSON report (its slot), the recording and
/// the stored fleets.
fn run_outputs(args: &RunArgs, modules: &[CreditKind]) -> (OutputPlan, Slot) {
    let mut plan = OutputPlan::default();
    let json = plan.file("--json", args.json.as_ref());
    if let Some(p) = &args.record {
        plan.other("--record", p);
    }
    if let Some(dir) = &args.save_policy {
        for &m in modules {
            plan.other("--save-policy", &PolicyFile::path(dir, m));
        }
    }
    (plan, json)
}

pub(super) fn scripted(args: &RunArgs, experiment: Experiment) -> Result<(), CliError> {
    let (plan, json) = run_outputs(args, &[]);
    let mut outputs = plan.open(&experiment_inputs(&experiment))?;
    let statics = Arc::new(Statics::new(experiment.scenario.clone()));
    let count = statics.config().robots.count;
    if let Some(&id) = args.loiter.iter().find(|&&id| id >= count) {
        return Err(CliError::NoSuchRobot { id, count });
    }
    if let Some((_, &id)) = args
        .loiter
        .iter()
        .enumerate()
        .find(|(k, id)| args.loiter[..*k].contains(id))
    {
        return Err(CliError::DuplicateLoiter { id });
    }
    let json = outputs.take(json);
    let seed = experiment.eval_seed;
    let seeds = experiment.eval_seeds();
    let episodes = seeds.len();
    let kind = args.policy.expect("reference runs have a policy");
    let built = match ReferencePolicy::new(kind, &experiment.heuristic) {
        ReferencePolicy::Scripted(scripted) => ReferencePolicy::Scripted(ScriptedPolicy {
            loiter: args.loiter.clone(),
            ..scripted
        }),
        ReferencePolicy::Planner(_) if !args.loiter.is_empty() => {
            return Err(CliError::BadFlag {
                flag: "loiter",
                message: "forces robots of a scripted fleet; the planner plans every robot".into(),
            });
        }
        planner => planner,
    };
    let policy = built.as_policy();
    let mut recorder = open_recorder(args)?;
    let env = WarehouseEnv::new(Arc::clone(&statics), seeds[0]);
    let mut capture = recorder.is_some().then(|| EpisodeCapture::new(&env));
    // A progress bar for runs long enough to want one.
    let bar = ProgressBar::new(0).with_style(
        ProgressStyle::with_template("evaluating [{bar:30}] {pos}/{len} episodes, {elapsed}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let detection = detect_with_progress(
        &statics,
        detector(&experiment),
        policy,
        &seeds,
        true,
        &mut capture,
        &|p| match p {
            detect::Progress::Planned(n) => bar.inc_length(n as u64),
            detect::Progress::Done => bar.inc(1),
        },
    );
    bar.finish_and_clear();
    let detection = detection?;
    let mut fleet = FleetReport::new(&policy.name(), &detection);
    fleet.simulated_decisions = built.cost().map(|c| c.decisions());
    let name = statics.config().name.clone();
    sayln!("scenario {}, seed {seed}", experiment.world_name());
    say!("{}{}", fleet.table(), robot_table_legend());
    if let (Some(d), Some(per)) = (
        fleet.simulated_decisions,
        fleet.simulated_per_decision(true),
    ) {
        sayln!(" planner: {d} decisions simulated in its branches, {per:.0} per decision played");
    }
    let report = RunReport {
        scenario: name,
        version: statics.config().version,
        seed,
        episodes,
        fleets: vec![fleet],
        partial: false,
    };
    if let Some(out) = json {
        out.commit_json(&report)?;
    }
    if let (Some(r), Some(capture)) = (recorder.as_mut(), &capture) {
        let root = kind.name();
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

/// The main job's progress: a bar per module and training curves into the recording.
struct MainProgress<'a> {
    detector: Detector,
    bar: Option<ProgressBar>,
    recorder: Option<&'a mut Recorder>,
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

    fn update(&mut self, module: CreditKind, log: &UpdateLog, batch: &Batch<WarehouseEnv>) {
        if let Some(bar) = &self.bar {
            bar.set_position(log.episodes as u64);
            bar.set_message(format!("return {:.1}", log.mean_return));
        }
        if let Some(r) = self.recorder.as_mut() {
            let (orders_per_hour, freeloaders) = batch_figures(self.detector, batch);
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
        // Said once, here; the job's error at the end names the module, not the cause again.
        match &trained.error {
            Some(TrainError::Interrupted { .. }) | None => {}
            Some(e) => warn!("{module}: {e}; evaluating the fleet as trained so far"),
        }
    }
}

pub(super) fn main_job(args: &RunArgs, mut experiment: Experiment) -> Result<(), CliError> {
    experiment.single_budget("the main job")?;
    experiment.single_seed("the main job")?;
    let t = experiment.training.clone();
    let mut inputs = experiment_inputs(&experiment);
    inputs.extend(stored_fleet_inputs(args.load_policy.as_deref(), &t.credit));
    let (plan, json) = run_outputs(args, &t.credit);
    let json = plan.open(&inputs)?.take(json);
    let statics = Arc::new(Statics::new(experiment.scenario.clone()));
    let name = statics.config().name.clone();
    // Every output and every stored fleet is checked before any work; the policy folder is
    // created last, so a failed check leaves nothing behind.
    let mut recorder = open_recorder(args)?;
    let stored = read_stored_fleets(&statics, args.load_policy.as_deref(), &t.credit)?;
    if let Some(dir) = &args.save_policy {
        std::fs::create_dir_all(dir).map_err(|source| CliError::Output {
            path: dir.clone(),
            source,
        })?;
    }
    let seed = experiment.eval_seed;
    let mut progress = MainProgress {
        detector: detector(&experiment),
        bar: None,
        recorder: recorder.as_mut(),
    };
    let comparison = Compare {
        statics: &statics,
        experiment: &experiment,
        stored,
        capture: args.record.is_some(),
        episode_shapley: args
            .episode_shapley
            .then_some(args.shapley_orderings as usize),
    }
    .run(&mut progress);
    drop(progress);
    let report = &comparison.report;
    sayln!(
        "scenario {}, seed {seed}, {} evaluation episodes per fleet",
        experiment.world_name(),
        report.episodes
    );
    for fleet in &report.fleets {
        say!("{}", fleet.table());
    }
    say!("{}", robot_table_legend());
    say!(
        "{}",
        comparison_table(&report.fleets, &Detector::new(&experiment.detector))
    );
    if comparison.interrupted {
        sayln!("interrupted: the report covers the fleets finished before the interrupt");
    }
    if let Some(out) = json {
        out.commit_json(report)?;
    }
    // The recording comes last: it shows the captured evaluation episodes.
    if let Some(r) = recorder.as_mut() {
        for c in &comparison.captured {
            let credit = match &c.credit {
                Some(Err(e)) => {
                    warn!("no credit signal recorded for {}: {e}", c.root);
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
    // The last step: each fleet trained to its budget is stored (one interrupted or stopped
    // early is not, so an earlier complete file stays).
    if let Some(dir) = &args.save_policy {
        for (module, fleet) in &comparison.trained {
            let file = PolicyFile {
                format: POLICY_FORMAT,
                scenario: name.clone(),
                module: *module,
                fleet: fleet.clone(),
            };
            file.write(&PolicyFile::path(dir, *module))?;
        }
    }
    if comparison.interrupted {
        return Err(Interrupted.into());
    }
    stopped_early(comparison.stopped.iter().map(|(m, _)| m.to_string()))
}

/// The job's error when some training stopped early: the modules or runs, each already
/// reported as a warning with its cause.
fn stopped_early(which: impl Iterator<Item = String>) -> Result<(), CliError> {
    let which: Vec<String> = which.collect();
    match which.is_empty() {
        true => Ok(()),
        false => Err(CliError::StoppedEarly { which }),
    }
}

pub(super) fn sweep(args: &SweepArgs) -> Result<(), CliError> {
    let experiment = args.experiment.warehouse(&args.scenario)?;
    let t = &experiment.training;
    let mut plan = OutputPlan::default();
    if let Some(csv) = &args.csv {
        plan.other("--csv", csv);
    }
    let figure = plan.file("--svg", args.svg.as_ref());
    let summary_csv = plan.file("--summary", args.summary.as_ref());
    let idle_figure_out = plan.file("--idle-svg", args.idle_svg.as_ref());
    let simulation_figure = plan.file("--simulation-svg", args.simulation_svg.as_ref());
    let mut outputs = plan.open(&experiment_inputs(&experiment))?;
    let cells = sweep_cells(&experiment.budgets, &t.credit, &experiment.seeds.to_vec());
    if args.list_cells {
        sayln!("index,module,episodes,seed");
        for (k, c) in cells.iter().enumerate() {
            sayln!("{k},{},{},{}", c.module, c.budget, c.seed);
        }
        return Ok(());
    }
    if let Some(index) = args.cell {
        return sweep_one_cell(args, &experiment, &cells, index);
    }
    let figure = outputs.take(figure);
    let simulation_figure = outputs.take(simulation_figure);
    let idle_figure_out = outputs.take(idle_figure_out);
    let summary_csv = outputs.take(summary_csv);
    let statics = Arc::new(Statics::new(experiment.scenario.clone()));
    let (mut csv, done) = open_sweep_csv(args.csv.as_deref(), &experiment)?;
    if !done.is_empty() {
        note!(
            "resuming: {} runs already in {}",
            done.len(),
            args.csv.as_ref().expect("rows come from a file").display()
        );
    }
    let eval_seeds = experiment.eval_seeds();
    let detector = detector(&experiment);
    let heuristic = evaluate_heuristic(&statics, detector, &experiment.heuristic, &eval_seeds)?;
    let seeds = experiment.seeds.to_vec();
    sayln!(
        "scenario {}, training seeds {}, evaluation seeds {}..{}",
        experiment.world_name(),
        experiment.seeds,
        eval_seeds[0],
        eval_seeds[eval_seeds.len() - 1] + 1,
    );
    sayln!(
        "heuristic: {:.1} orders/hour, return {:.2}, {} freeloaders",
        heuristic.orders_per_hour,
        heuristic.team_return,
        heuristic.freeloaders.len()
    );
    for r in evaluate_references(&statics, detector, &experiment, &eval_seeds)? {
        let cost = r
            .simulated_per_decision(false)
            .map_or(String::new(), |per| {
                format!(" ({per:.0} decisions simulated per decision played)")
            });
        say!(
            "{}",
            wrapped(
                &format!(
                    "reference {}: {:.1} orders/hour, return {:.2}, {} freeloaders{cost}",
                    r.name,
                    r.orders_per_hour,
                    r.team_return,
                    r.freeloaders.len()
                ),
                4
            )
        );
    }
    sayln!(
        "{:>10} {:>8} {:>18} {:>18} {:>9} {:>22}",
        "module",
        "episodes",
        "freeloaders (sd)",
        "orders/hour (sd)",
        "train s",
        "played + re-simulated"
    );
    // Progress over the sweep's runs on stderr (drawn only on a terminal); the tables go
    // round it.
    let to_run = cells
        .iter()
        .filter(|c| find_run(&done, c).is_none())
        .count();
    let bar = ProgressBar::new(to_run as u64).with_style(
        ProgressStyle::with_template("sweep [{bar:30}] {pos}/{len} runs, {elapsed}, eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let mut stopped = Vec::new();
    let mut all_rows = Vec::new();
    run_sweep(
        &statics,
        t,
        detector,
        &experiment.budgets,
        &seeds,
        &eval_seeds,
        &done,
        args.runs.jobs as usize,
        |row, trained| {
            if let Some(e) = &trained.error {
                let run = format!("{} {} seed {}", row.module, row.episodes, row.seed);
                warn!("{run}: {e}");
                stopped.push(run);
            }
            if let Some(csv) = csv.as_mut() {
                csv.append(row)?;
            }
            bar.inc(1);
            Ok::<(), CliError>(())
        },
        |module, budget, cell| {
            all_rows.extend_from_slice(cell);
            let (fl, fl_sd) = mean_sd(
                &cell
                    .iter()
                    .map(|r| r.freeloaders as f64)
                    .collect::<Vec<_>>(),
            );
            let (oph, oph_sd) =
                mean_sd(&cell.iter().map(|r| r.orders_per_hour).collect::<Vec<_>>());
            let (secs, _) = mean_sd(&cell.iter().map(|r| r.train_seconds).collect::<Vec<_>>());
            let mean_of = |f: fn(&SweepRow) -> u64| {
                cell.iter().map(|r| f(r) as f64).sum::<f64>() / cell.len().max(1) as f64
            };
            let (played, simulated) = (
                mean_of(|r| r.decisions_played),
                mean_of(|r| r.decisions_simulated),
            );
            bar.suspend(|| {
                sayln!(
                    "{module:>10} {budget:>8} {:>18} {:>18} {secs:>9.2} {:>22}",
                    format!("{fl:.2} ({fl_sd:.2})"),
                    format!("{oph:.1} ({oph_sd:.1})"),
                    format!("{played:.0} + {simulated:.0}")
                )
            });
        },
    )?;
    bar.finish_and_clear();
    let summary = summarize(&all_rows);
    say!("{}", summary_table(&summary));
    if let Some(out) = summary_csv {
        out.commit(summary_csv_text(&summary).as_bytes())?;
    }
    say!(
        "{}",
        time_to_good_table(&time_to_good(&all_rows, heuristic.orders_per_hour))
    );
    let name = &statics.config().name;
    if let Some(out) = figure {
        let reference = (heuristic.orders_per_hour, heuristic.team_return);
        let svg = sweep_figure(name, &all_rows, reference, SweepAxis::Episodes)?;
        out.commit(svg.as_bytes())?;
    }
    if let Some(out) = simulation_figure {
        let axis = SweepAxis::SimulatedDecisions;
        let reference = (heuristic.orders_per_hour, heuristic.team_return);
        let svg = sweep_figure(name, &all_rows, reference, axis)?;
        out.commit(svg.as_bytes())?;
    }
    if let Some(out) = idle_figure_out {
        let threshold = experiment.detector.idle_threshold;
        out.commit(idle_figure(&statics.config().name, &all_rows, threshold)?.as_bytes())?;
    }
    stopped_early(stopped.into_iter())
}

/// The warehouse team-size study: one budget sweep per scenario, each resumable from its CSV,
/// then the figure.
pub(super) fn team_size(args: &TeamSizeArgs) -> Result<(), CliError> {
    flag_check("scenarios", limits::distinct("scenarios", &args.scenarios))?;
    let mut experiments = Vec::new();
    let mut inputs = Vec::new();
    for name in &args.scenarios {
        let experiment = args.experiment.warehouse(name)?;
        inputs.extend(experiment_inputs(&experiment));
        experiments.push(experiment);
    }
    // A grid is one for every size (with one budget each, a scenario may keep its own).
    let grid = experiments.iter().any(|e| e.budgets.len() > 1);
    if let Some(other) = experiments
        .iter()
        .find(|e| grid && e.budgets != experiments[0].budgets)
    {
        let first = &experiments[0];
        return Err(CliError::BadFlag {
            flag: "budgets",
            message: format!(
                "a team-size study takes one budget grid for every size, but {} trains at {:?} and {} at {:?} (their experiments'; give --budgets)",
                first.scenario.config.name,
                first.budgets,
                other.scenario.config.name,
                other.budgets
            ),
        });
    }
    let mut plan = OutputPlan::default();
    let figure = plan.file("--svg", args.svg.as_ref());
    let csv_paths: Vec<Option<PathBuf>> = experiments
        .iter()
        .map(|e| {
            let name = &e.scenario.config.name;
            let path = args.out.as_ref()?.join(format!("scaling_{name}.csv"));
            plan.other("--out", &path);
            Some(path)
        })
        .collect();
    let figure = plan.open(&inputs)?.take(figure);
    if let Some(out) = &args.out {
        std::fs::create_dir_all(out).map_err(|source| CliError::Output {
            path: out.clone(),
            source,
        })?;
    }
    let mut points = Vec::new();
    for (experiment, csv_path) in experiments.iter().zip(&csv_paths) {
        let t = &experiment.training;
        let statics = Arc::new(Statics::new(experiment.scenario.clone()));
        let (mut csv, done) = open_sweep_csv(csv_path.as_deref(), experiment)?;
        let eval_seeds = experiment.eval_seeds();
        let detector = detector(experiment);
        let heuristic = evaluate_heuristic(&statics, detector, &experiment.heuristic, &eval_seeds)?;
        let mut rows = Vec::new();
        run_sweep(
            &statics,
            t,
            detector,
            &experiment.budgets,
            &experiment.seeds.to_vec(),
            &eval_seeds,
            &done,
            args.runs.jobs as usize,
            |row, _| match csv.as_mut() {
                Some(csv) => csv.append(row).map_err(CliError::from),
                None => Ok(()),
            },
            |_, _, cell| rows.extend_from_slice(cell),
        )?;
        let robots = statics.config().robots.count;
        sayln!(
            "{}: {robots} robots, heuristic {:.1} orders/hour per robot",
            statics.config().name,
            heuristic.orders_per_hour / robots as f64
        );
        if grid {
            // What a good fleet is measured against, unrounded (results/team_size_episodes.py
            // reads it).
            sayln!(
                "  a good fleet: no freeloaders and at least {:.0}% of the heuristic's {} orders/hour",
                GOOD_FLEET_SHARE * 100.0,
                heuristic.orders_per_hour
            );
        }
        // Means over the training seeds with 95% bootstrap intervals; p: one-sided
        // permutation test against shared, as in the sweep.
        let p = |p: Option<f64>| or_dash(p, 4);
        let per_robot = robots as f64;
        for c in summarize(&rows) {
            let (f, o) = (&c.freeloaders, &c.orders_per_hour);
            // On a budget grid each line names its budget; with one budget the lines are as
            // they have always been.
            let at = match grid {
                true => format!(" at {:>4} episodes", c.episodes),
                false => String::new(),
            };
            sayln!(
                "{:>12}{at}: freeloaders {:.2} [{:.2}, {:.2}] (p fewer {}), orders/hour per robot {:.1} [{:.1}, {:.1}] (p more {})",
                c.module.name(),
                f.mean,
                f.low,
                f.high,
                p(c.p_fewer_freeloaders),
                o.mean / per_robot,
                o.low / per_robot,
                o.high / per_robot,
                p(c.p_more_orders),
            );
        }
        points.push(TeamSizePoint {
            robots,
            heuristic_orders_per_hour: heuristic.orders_per_hour,
            rows,
        });
    }
    if grid {
        say!("{}", episodes_to_good_table(&points));
    }
    if let (Some(out), Some(path)) = (figure, &args.svg) {
        out.commit(team_size_figure(&points)?.as_bytes())?;
        sayln!("wrote {}", path.display());
    }
    Ok(())
}

/// Episodes to a good fleet against the fleet size, as printed: one row per module, one
/// column per size.
fn episodes_to_good_table(points: &[TeamSizePoint]) -> String {
    let grid_max = points
        .iter()
        .flat_map(|p| &p.rows)
        .map(|r| r.episodes)
        .max()
        .unwrap_or(0);
    let beyond = format!(">{grid_max}");
    let end = |b: Option<usize>| b.map_or(beyond.clone(), |b| b.to_string());
    let mut s = wrapped(
        &format!(
            "episodes to a good fleet (no freeloaders, at least {:.0}% of the heuristic's orders/hour) against team size: each training seed's smallest such budget, >{grid_max} for a seed with none; seeds reaching one, the median over every seed [order-statistic interval covering it with at least 95%, from 6 seeds]",
            GOOD_FLEET_SHARE * 100.0
        ),
        0,
    );
    let per_size: Vec<(usize, Vec<EpisodesToGood>)> = points
        .iter()
        .map(|p| {
            (
                p.robots,
                episodes_to_good(&p.rows, p.heuristic_orders_per_hour),
            )
        })
        .collect();
    s += &format!("{:>10}", "module");
    for (robots, _) in &per_size {
        s += &format!(" {:>22}", format!("{robots} robots"));
    }
    s += "\n";
    let modules = crate::jobs::first_seen(points.iter().flat_map(|p| &p.rows).map(|r| r.module));
    for m in modules {
        s += &format!("{:>10}", m.name());
        for (_, cells) in &per_size {
            let cell = match cells.iter().find(|e| e.module == m) {
                Some(e) => {
                    // A median of an even number of seeds may fall between two budgets.
                    let median = e.median.map_or(beyond.clone(), |m| match m.fract() {
                        0.0 => format!("{m:.0}"),
                        _ => format!("{m:.1}"),
                    });
                    let interval = e
                        .interval
                        .map_or(String::new(), |(l, h)| format!(" [{}, {}]", end(l), end(h)));
                    format!("{}/{} {median}{interval}", e.reached, e.seeds)
                }
                None => "-".to_string(),
            };
            s += &format!(" {cell:>22}");
        }
        s += "\n";
    }
    s
}

/// The sweep's `--csv`, if it names one, opened for appending, and the runs already in it.
fn open_sweep_csv(
    path: Option<&Path>,
    experiment: &Experiment,
) -> Result<(Option<SweepCsv>, Vec<SweepRow>), CliError> {
    match path {
        Some(path) => {
            let (csv, done) = SweepCsv::open(path, &runs_of(experiment))?;
            Ok((Some(csv), done))
        }
        None => Ok((None, Vec::new())),
    }
}

/// What the experiment's sweep runs are made under.
fn runs_of(experiment: &Experiment) -> RunsOf {
    RunsOf::new(
        &experiment.scenario.config,
        &experiment.training,
        detector(experiment),
        &experiment.eval_seeds(),
    )
}

/// `sweep --cell INDEX`: trains and evaluates run `index` of `cells` alone, prints its row and
/// appends it to `--csv` (a run already there is printed, not run again).
fn sweep_one_cell(
    args: &SweepArgs,
    experiment: &Experiment,
    cells: &[SweepCell],
    index: usize,
) -> Result<(), CliError> {
    let Some(cell) = cells.get(index) else {
        return Err(CliError::BadFlag {
            flag: "cell",
            message: format!(
                "this sweep has runs 0..{} (see --list-cells), not {index}",
                cells.len()
            ),
        });
    };
    let statics = Arc::new(Statics::new(experiment.scenario.clone()));
    // The CSV is held only to read it and, after training, to append the row: the tasks of
    // an array share the file, waiting for each other's brief hold.
    let of = runs_of(experiment);
    let open = |path: &Path| SweepCsv::open_waiting(path, &of);
    let done = match args.csv.as_deref() {
        Some(path) => open(path)?.1,
        None => Vec::new(),
    };
    let row = match find_run(&done, cell) {
        Some(row) => {
            note!("run {index} is already in the CSV; not run again");
            row.clone()
        }
        None => {
            let (row, trained) = sweep_cell(
                &statics,
                &experiment.training,
                detector(experiment),
                cell.module,
                cell.budget,
                cell.seed,
                &experiment.eval_seeds(),
            )?;
            if let Some(e) = &trained.error {
                return Err(CliError::Training(e.clone()));
            }
            if let Some(path) = args.csv.as_deref() {
                let (mut csv, now) = open(path)?;
                // Another task may have run the same run meanwhile.
                if find_run(&now, cell).is_none() {
                    csv.append(&row)?;
                }
            }
            row
        }
    };
    say!("{SWEEP_HEADER}\n{}", row_line(&row));
    Ok(())
}

/// `x` with `digits` decimals, or "-" where there is none (a p-value without a comparison, a
/// median over no seed).
fn or_dash(x: Option<f64>, digits: usize) -> String {
    x.map_or("-".to_string(), |v| format!("{v:.digits$}"))
}

/// How soon each module's seeds reach a good fleet, as printed.
fn time_to_good_table(rows: &[TimeToGood]) -> String {
    let f = or_dash;
    let mut s = wrapped(
        &format!(
            "time to a good fleet (no freeloaders, at least {:.0}% of the heuristic's orders/hour): each training seed's smallest such budget; medians over the seeds that reach one",
            GOOD_FLEET_SHARE * 100.0
        ),
        0,
    );
    s += &format!(
        "{:>10} {:>14} {:>16} {:>16} {:>30}\n",
        "module",
        "seeds reaching",
        "median episodes",
        "median train s",
        "median decisions simulated"
    );
    for r in rows {
        s += &format!(
            "{:>10} {:>14} {:>16} {:>16} {:>30}\n",
            r.module.name(),
            format!("{}/{}", r.reached, r.seeds),
            f(r.median_episodes, 0),
            f(r.median_seconds, 2),
            f(r.median_decisions, 0)
        );
    }
    s
}

/// The sweep's cells with intervals and p-values against shared, as printed: freeloaders in
/// one table, orders/hour and return in a second, so that each fits 100 columns.
fn summary_table(cells: &[CellSummary]) -> String {
    let p = |x: Option<f64>| or_dash(x, 4);
    let interval = |m: &Interval, digits: usize| {
        format!(
            "{:.digits$} [{:.digits$}, {:.digits$}]",
            m.mean, m.low, m.high
        )
    };
    let mut s = wrapped(
        "summary over training seeds: mean [95% bootstrap interval]; seeds with any freeloader [exact 95% interval]; p: one-sided permutation test against shared at the same budget, Holm-Bonferroni adjusted over both tables",
        0,
    );
    s += &format!(
        "{:>10} {:>8} {:>5} {:>20} {:>20} {:>8} {:>20}\n",
        "module", "episodes", "seeds", "freeloaders", "with any", "p fewer", "idle > 0.3"
    );
    for c in cells {
        let (lo, hi) = c.with_freeloaders_interval;
        s += &format!(
            "{:>10} {:>8} {:>5} {:>20} {:>20} {:>8} {:>20}\n",
            c.module.name(),
            c.episodes,
            c.seeds,
            interval(&c.freeloaders, 2),
            format!(
                "{}/{} [{lo:.2}, {hi:.2}]",
                c.seeds_with_freeloaders, c.seeds
            ),
            p(c.p_fewer_freeloaders),
            interval(&c.idle_robots, 2),
        );
    }
    s += &format!(
        "{:>10} {:>8} {:>24} {:>8} {:>24} {:>8}\n",
        "module", "episodes", "orders/hour", "p more", "return", "p more"
    );
    for c in cells {
        s += &format!(
            "{:>10} {:>8} {:>24} {:>8} {:>24} {:>8}\n",
            c.module.name(),
            c.episodes,
            interval(&c.orders_per_hour, 1),
            p(c.p_more_orders),
            interval(&c.team_return, 2),
            p(c.p_higher_return),
        );
    }
    s
}

fn summary_csv_text(cells: &[CellSummary]) -> String {
    let mut s = String::from(
        "module,episodes,seeds,freeloaders,freeloaders_low,freeloaders_high,seeds_with_freeloaders,with_freeloaders_low,with_freeloaders_high,p_fewer_freeloaders_holm,idle_above_0_3,idle_above_0_3_low,idle_above_0_3_high,orders_per_hour,orders_low,orders_high,p_more_orders_holm,return,return_low,return_high,p_higher_return_holm\n",
    );
    let p = |x: Option<f64>| x.map_or(String::new(), |p| format!("{p}"));
    for c in cells {
        let (lo, hi) = c.with_freeloaders_interval;
        s += &format!(
            "{},{},{},{},{},{},{},{lo},{hi},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            c.module.name(),
            c.episodes,
            c.seeds,
            c.freeloaders.mean,
            c.freeloaders.low,
            c.freeloaders.high,
            c.seeds_with_freeloaders,
            p(c.p_fewer_freeloaders),
            c.idle_robots.mean,
            c.idle_robots.low,
            c.idle_robots.high,
            c.orders_per_hour.mean,
            c.orders_per_hour.low,
            c.orders_per_hour.high,
            p(c.p_more_orders),
            c.team_return.mean,
            c.team_return.low,
            c.team_return.high,
            p(c.p_higher_return),
        );
    }
    s
}

pub(super) fn bench_job(args: &BenchArgs) -> Result<(), CliError> {
    let a = &args.experiment;
    if let Some(flag) = [
        (a.seeds.is_some(), "seeds"),
        (a.eval_seed.is_some(), "eval-seed"),
        (a.eval_episodes.is_some(), "eval-episodes"),
    ]
    .into_iter()
    .find_map(|(given, flag)| given.then_some(flag))
    {
        return Err(CliError::BadFlag {
            flag,
            message: "bench measures speed: it trains from a fixed seed and evaluates nothing"
                .into(),
        });
    }
    let mut experiment = a.warehouse(&args.scenario)?;
    experiment.single_budget("bench")?;
    let mut plan = OutputPlan::default();
    let json = plan.file("--json", args.json.as_ref());
    let json = plan.open(&experiment_inputs(&experiment))?.take(json);
    let statics = Arc::new(Statics::new(experiment.scenario.clone()));
    let report = bench(&statics, &experiment, args.repeats as usize)?;
    say!("{}", report.table());
    if let Some(out) = json {
        out.commit_json(&report)?;
    }
    Ok(())
}

/// The experiment's freeloader detector.
fn detector(experiment: &Experiment) -> Detector {
    Detector::new(&experiment.detector)
}

/// `fleetcredit tune`: each module of the experiment tuned on its seeds, one after the other
/// (each module's trials in parallel). Each run goes to the trials' CSV as it finishes (a CSV
/// of the same experiment is resumed); the tuned experiment is written once every module is
/// done, and the CSV then rewritten in the tune's order.
pub(super) fn tune_job(args: &TuneArgs) -> Result<(), CliError> {
    use crate::jobs::tune::{TuneCsv, tune, tuned_experiment};
    let mut experiment = args.experiment.warehouse(&args.scenario)?;
    experiment.single_budget("tune")?;
    let mut plan = OutputPlan::default();
    let out = plan.file("--out", Some(&args.out));
    if let Some(csv) = &args.csv {
        plan.other("--csv", csv);
    }
    let mut outputs = plan.open(&experiment_inputs(&experiment))?;
    let (csv, done) = match &args.csv {
        Some(path) => {
            let (csv, done) = TuneCsv::open(path, &runs_of(&experiment))?;
            if !done.is_empty() {
                note!(
                    "resuming: {} trial runs already in {}",
                    done.len(),
                    path.display()
                );
            }
            (Some(std::sync::Mutex::new(csv)), done)
        }
        None => (None, Vec::new()),
    };
    let statics = Arc::new(Statics::new(experiment.scenario.clone()));
    let eval_seeds = experiment.eval_seeds();
    let t = &experiment.training;
    sayln!(
        "tuning {} on seeds {}: {} trials per module, {} training episodes and {} evaluation episodes per trial and seed",
        experiment.world_name(),
        experiment.seeds,
        args.trials,
        t.episodes,
        eval_seeds.len()
    );
    let mut tuned = Vec::new();
    for &kind in &t.credit {
        let result = tune(
            &statics,
            &experiment,
            detector(&experiment),
            kind,
            args.trials as usize,
            &eval_seeds,
            &done,
            |run| {
                if let Some(csv) = &csv {
                    let mut csv = csv.lock().unwrap_or_else(|e| e.into_inner());
                    csv.append(run)?;
                }
                Ok::<(), CliError>(())
            },
        )?;
        let best = result.objective[result.chosen].map_or("failed".into(), |o| format!("{o:.2}"));
        let first = result.objective[0].map_or("failed".into(), |o| format!("{o:.2}"));
        sayln!(
            "{kind:>11}: return {best} at trial {} ({}); {first} at the experiment's settings",
            result.chosen,
            result.chosen_draw().describe()
        );
        tuned.push(result);
    }
    // `extends` names a file relative to the one that says it: the tuned experiment, wherever
    // it is written.
    let parent = experiment
        .files
        .first()
        .map(|f| relative_to(f, &args.out))
        .unwrap_or_else(|| "warehouse".into());
    // The command as a user types it (the binary by its name, not its path).
    let command: Vec<String> = std::iter::once("fleetcredit".to_string())
        .chain(std::env::args().skip(1))
        .collect();
    let text = tuned_experiment(&parent, &command.join(" "), &tuned);
    if let Some(o) = outputs.take(out) {
        o.commit(text.as_bytes())?;
    }
    if let Some(csv) = csv {
        csv.into_inner()
            .unwrap_or_else(|e| e.into_inner())
            .finish(&tuned)?;
    }
    Ok(())
}

/// `target` as a path from the directory of `file` (both made absolute first), with `/`
/// separators, as an experiment file's `extends` names it.
fn relative_to(target: &std::path::Path, file: &std::path::Path) -> String {
    let absolute = |p: &std::path::Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let (target, file) = (absolute(target), absolute(file));
    let from: Vec<_> = file
        .parent()
        .map(|d| d.components().collect())
        .unwrap_or_default();
    let to: Vec<_> = target.components().collect();
    let common = from.iter().zip(&to).take_while(|(a, b)| a == b).count();
    let mut parts: Vec<String> = vec!["..".into(); from.len() - common];
    parts.extend(
        to[common..]
            .iter()
            .map(|c| c.as_os_str().to_string_lossy().into_owned()),
    );
    parts.join("/")
}
