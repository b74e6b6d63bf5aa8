//! The budget sweep: for each training budget, module and training seed, train and evaluate
//! on the same evaluation seeds; one row per run.

use super::sweep_csv::RunsOf;
use super::{evaluate, first_seen};
use crate::credit::CreditKind;
use crate::detect::Detector;
use crate::experiment::TrainingConfig;
use crate::interrupt::Interrupted;
use crate::plot::{Figure, Mark, Panel, PlotError, Series, svg};
use crate::sim::Statics;
use crate::stats::{mean_ci95, permutation_p_greater};
use crate::train::{TrainError, TrainSettings, Trained, train_warehouse};
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, mpsc};

/// One (module, budget, seed) run of a budget sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepRow {
    /// The scenario's name and version.
    pub scenario: String,
    /// The scenario's version.
    pub version: u32,
    /// The fingerprint of the settings that change the run's figures (see [`RunsOf`]).
    pub settings: String,
    /// The credit module trained.
    pub module: CreditKind,
    /// Training budget, in episodes.
    pub episodes: usize,
    /// Training seed.
    pub seed: u64,
    /// Freeloaders under the experiment's detector rule (with the knockout marginals).
    pub freeloaders: usize,
    /// Robots above the detector's idle threshold (the idle rule's freeloaders).
    pub idle_robots: usize,
    /// Orders completed per simulated hour, mean over the evaluation episodes.
    pub orders_per_hour: f64,
    /// Undiscounted team return per episode, mean over the evaluation episodes.
    #[serde(rename = "return")]
    pub team_return: f64,
    /// Wall time of training, in seconds.
    pub train_seconds: f64,
    /// Every robot's idle fraction, by id.
    pub idle_fractions: Vec<f64>,
    /// Every robot's knockout marginal (team return as is minus with it parked), by id
    /// (`None` for a robot not knocked out).
    pub knockout_marginals: Vec<Option<f64>>,
    /// Decisions the training episodes played.
    pub decisions_played: u64,
    /// Decisions the module re-simulated in counterfactual branches besides (0 for the
    /// critic modules): the second budget axis.
    pub decisions_simulated: u64,
}

/// Trains `module` at `budget` episodes for training seed `seed` and evaluates it (with the
/// knockout marginals the detector's contribution rule needs); the row's figures are rounded as the sweep CSV writes them.
pub fn sweep_cell(
    statics: &Arc<Statics>,
    t: &TrainingConfig,
    detector: Detector,
    module: CreditKind,
    budget: usize,
    seed: u64,
    eval_seeds: &[u64],
) -> Result<(SweepRow, Trained), Interrupted> {
    let mut settings = TrainSettings::for_module(statics, t, module, seed);
    settings.episodes = budget;
    let mut played = 0u64;
    let (trained, credit) = train_warehouse(statics, module, &settings, |_, batch| {
        played += batch.episodes.iter().map(|e| e.len as u64).sum::<u64>();
    });
    if let Some(TrainError::Interrupted { .. }) = trained.error {
        return Err(Interrupted);
    }
    let report = evaluate(statics, detector, &trained.fleet, eval_seeds, true)?;
    let made_under = RunsOf::new(statics.config(), t, detector, eval_seeds);
    let row = SweepRow {
        scenario: made_under.scenario,
        version: made_under.version,
        settings: made_under.settings,
        idle_fractions: report.robots.iter().map(|r| r.idle_fraction).collect(),
        knockout_marginals: report.robots.iter().map(|r| r.knockout_marginal).collect(),
        idle_robots: report.idle.len(),
        module,
        episodes: budget,
        seed,
        freeloaders: report.freeloaders.len(),
        orders_per_hour: report.orders_per_hour,
        team_return: report.team_return,
        train_seconds: trained.seconds,
        decisions_played: played,
        decisions_simulated: credit.simulated().decisions,
    };
    // The row as its CSV line holds it (figures rounded as the file writes them), so a sweep
    // run afresh and one resumed from its CSV summarise the same numbers.
    let row =
        super::sweep_csv::parse_row(super::sweep_csv::row_line(&row).trim_end()).unwrap_or(row);
    Ok((row, trained))
}

/// One run of a sweep: `module` trained for `budget` episodes from training seed `seed`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SweepCell {
    /// The credit module.
    pub module: CreditKind,
    /// Training budget, in episodes.
    pub budget: usize,
    /// Training seed.
    pub seed: u64,
}

/// A sweep's runs in the order it runs and writes them: every budget, then every module, then
/// every training seed. `sweep --cell INDEX` and the Python package's Ray driver index this
/// list, so a run is named the same way everywhere.
pub fn sweep_cells(budgets: &[usize], modules: &[CreditKind], seeds: &[u64]) -> Vec<SweepCell> {
    let mut cells = Vec::with_capacity(budgets.len() * modules.len() * seeds.len());
    for &budget in budgets {
        for &module in modules {
            for &seed in seeds {
                cells.push(SweepCell {
                    module,
                    budget,
                    seed,
                });
            }
        }
    }
    cells
}

/// The run of `cell` among `rows` (a resumed sweep's), if there is one.
pub fn find_run<'a>(rows: &'a [SweepRow], cell: &SweepCell) -> Option<&'a SweepRow> {
    rows.iter()
        .find(|r| (r.module, r.episodes, r.seed) == (cell.module, cell.budget, cell.seed))
}

/// The runs of [`sweep_cells`]. Runs already in `done` (a resumed sweep) are taken as they
/// are; the others run `jobs` at a time (each on a thread of its own, its rollouts on the
/// shared rayon pool). `on_row` sees each new run in the sweep's order (an error stops the
/// sweep: no new run starts, and the runs under way are waited for); `on_cell` each (module,
/// budget) once its seeds are done. An interrupt stops the sweep between runs, before a
/// half-trained run is reported; the runs finished by then are reported, in order, first.
/// The rows do not depend on `jobs` (each run is deterministic per seed); each run's
/// `train_seconds` is its wall time beside the others under way.
#[allow(clippy::too_many_arguments)]
pub fn run_sweep<Err: From<Interrupted>>(
    statics: &Arc<Statics>,
    t: &TrainingConfig,
    detector: Detector,
    budgets: &[usize],
    seeds: &[u64],
    eval_seeds: &[u64],
    done: &[SweepRow],
    jobs: usize,
    mut on_row: impl FnMut(&SweepRow, &Trained) -> Result<(), Err>,
    mut on_cell: impl FnMut(CreditKind, usize, &[SweepRow]),
) -> Result<(), Err> {
    let cells = sweep_cells(budgets, &t.credit, seeds);
    let group_len = seeds.len().max(1);
    let mut rows: Vec<Option<SweepRow>> =
        cells.iter().map(|c| find_run(done, c).cloned()).collect();
    let todo: Vec<usize> = (0..cells.len()).filter(|&k| rows[k].is_none()).collect();
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let mut failure: Option<Err> = None;
    let mut interrupted = false;
    // The (module, budget) groups whose rows are all there, in order, go to `on_cell`.
    let mut groups_shown = 0;
    let mut show_groups = |rows: &[Option<SweepRow>]| {
        while let Some(group) = rows.chunks(group_len).nth(groups_shown)
            && group.iter().all(Option::is_some)
        {
            let group: Vec<SweepRow> = group.iter().flatten().cloned().collect();
            on_cell(group[0].module, group[0].episodes, &group);
            groups_shown += 1;
        }
    };
    show_groups(&rows);
    std::thread::scope(|scope| {
        let (send, receive) = mpsc::channel();
        for _ in 0..jobs.clamp(1, todo.len().max(1)) {
            let send = send.clone();
            let (next, stop, todo, cells) = (&next, &stop, &todo, &cells);
            scope.spawn(move || {
                while !stop.load(Ordering::SeqCst) {
                    let Some(&k) = todo.get(next.fetch_add(1, Ordering::SeqCst)) else {
                        break;
                    };
                    let c = cells[k];
                    let run =
                        sweep_cell(statics, t, detector, c.module, c.budget, c.seed, eval_seeds);
                    if send.send((k, run)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(send);
        // A finished run waits here until every run before it is reported; once the sweep
        // stops (an interrupt or an error of `on_row`), the runs finished after a gap are
        // reported too, so nothing computed is lost.
        let mut waiting: BTreeMap<usize, (SweepRow, Trained)> = BTreeMap::new();
        let mut reported = 0;
        let mut report = |rows: &mut [Option<SweepRow>],
                          k: usize,
                          (row, trained): (SweepRow, Trained),
                          failure: &mut Option<Err>| {
            if failure.is_none() {
                match on_row(&row, &trained) {
                    Ok(()) => rows[k] = Some(row),
                    Err(e) => {
                        stop.store(true, Ordering::SeqCst);
                        *failure = Some(e);
                    }
                }
            }
        };
        for (k, run) in receive {
            match run {
                Ok(run) => {
                    waiting.insert(k, run);
                }
                Err(Interrupted) => {
                    stop.store(true, Ordering::SeqCst);
                    interrupted = true;
                }
            }
            while let Some(run) = todo.get(reported).and_then(|k| waiting.remove(k)) {
                report(&mut rows, todo[reported], run, &mut failure);
                reported += 1;
            }
            if failure.is_none() && !interrupted {
                show_groups(&rows);
            }
        }
        for (k, run) in std::mem::take(&mut waiting) {
            report(&mut rows, k, run, &mut failure);
        }
    });
    match failure {
        Some(e) => Err(e),
        None if interrupted => Err(Err::from(Interrupted)),
        None => Ok(()),
    }
}

/// A fleet a user would take: no freeloaders, and at least this share of the heuristic's
/// orders/hour.
pub const GOOD_FLEET_SHARE: f64 = 0.95;

/// How soon a module's training seeds reach a good fleet on the sweep's budget grid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimeToGood {
    /// The credit module.
    pub module: CreditKind,
    /// Training seeds in the sweep, and how many reached a good fleet at some budget.
    pub seeds: usize,
    /// Seeds that reached a good fleet at some budget.
    pub reached: usize,
    /// Over the seeds that reached one, at the smallest such budget: the median budget, wall
    /// seconds of training and decisions simulated (played + re-simulated).
    pub median_episodes: Option<f64>,
    /// Median wall time of training to that budget, in seconds.
    pub median_seconds: Option<f64>,
    /// Median decisions simulated to that budget (played plus re-simulated).
    pub median_decisions: Option<f64>,
}

/// Each training seed of `module` in `rows`, in the order first seen, with its run at the
/// smallest budget whose fleet is good (no freeloaders and at least [`GOOD_FLEET_SHARE`] of
/// `heuristic_orders_per_hour`), or `None` where no budget's is.
fn first_good_runs(
    rows: &[SweepRow],
    module: CreditKind,
    heuristic_orders_per_hour: f64,
) -> Vec<Option<&SweepRow>> {
    let good = |r: &SweepRow| {
        r.freeloaders == 0 && r.orders_per_hour >= GOOD_FLEET_SHARE * heuristic_orders_per_hour
    };
    first_seen(rows.iter().filter(|r| r.module == module).map(|r| r.seed))
        .into_iter()
        .map(|s| {
            rows.iter()
                .filter(|r| r.module == module && r.seed == s && good(r))
                .min_by_key(|r| r.episodes)
        })
        .collect()
}

/// For every module of `rows`: each training seed's first good budget ([`first_good_runs`]),
/// and the medians over seeds of what that run cost. A run at budget B from seed s plays the
/// same first episodes as a shorter run from s, so the grid brackets the time to a good fleet.
pub fn time_to_good(rows: &[SweepRow], heuristic_orders_per_hour: f64) -> Vec<TimeToGood> {
    let median = |mut xs: Vec<f64>| -> Option<f64> {
        if xs.is_empty() {
            return None;
        }
        xs.sort_by(f64::total_cmp);
        let n = xs.len();
        Some(if n % 2 == 1 {
            xs[n / 2]
        } else {
            (xs[n / 2 - 1] + xs[n / 2]) / 2.0
        })
    };
    first_seen(rows.iter().map(|r| r.module))
        .into_iter()
        .map(|module| {
            let runs = first_good_runs(rows, module, heuristic_orders_per_hour);
            let firsts: Vec<&SweepRow> = runs.iter().flatten().copied().collect();
            TimeToGood {
                module,
                seeds: runs.len(),
                reached: firsts.len(),
                median_episodes: median(firsts.iter().map(|r| r.episodes as f64).collect()),
                median_seconds: median(firsts.iter().map(|r| r.train_seconds).collect()),
                median_decisions: median(
                    firsts
                        .iter()
                        .map(|r| (r.decisions_played + r.decisions_simulated) as f64)
                        .collect(),
                ),
            }
        })
        .collect()
}

/// Episodes to a good fleet over all of a module's training seeds at one fleet size (the
/// team-size study on a budget grid): seeds that reach none within the grid count as beyond
/// it, so the median and its interval are defined from the seeds that do not reach one too.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodesToGood {
    /// The credit module.
    pub module: CreditKind,
    /// Training seeds.
    pub seeds: usize,
    /// Seeds that reached a good fleet at some budget of the grid.
    pub reached: usize,
    /// The median over every seed of its first good budget; `None` where half the seeds or
    /// more reach none (the median lies beyond the grid).
    pub median: Option<f64>,
    /// The distribution-free interval of the median from order statistics, covering it
    /// with probability at least 95%: its ends, each `None` where it lies beyond the grid.
    /// `None` with fewer than 6 seeds, where no such interval exists.
    pub interval: Option<(Option<usize>, Option<usize>)>,
}

/// For every module of `rows` (one fleet size, several budgets): each training seed's first
/// budget with a good fleet ([`first_good_runs`]), `None` for a seed with none, and the
/// median over all seeds with its order-statistic 95% interval: for n seeds, the k-th
/// smallest and k-th largest values for the largest k with P(Binomial(n, 1/2) < k) <= 2.5%
/// (k = 2 for 10 seeds, coverage 97.9%).
pub fn episodes_to_good(rows: &[SweepRow], heuristic_orders_per_hour: f64) -> Vec<EpisodesToGood> {
    first_seen(rows.iter().map(|r| r.module))
        .into_iter()
        .map(|module| {
            // Sorted first good budgets, beyond-the-grid (None) last.
            let mut firsts: Vec<Option<usize>> =
                first_good_runs(rows, module, heuristic_orders_per_hour)
                    .into_iter()
                    .map(|r| r.map(|r| r.episodes))
                    .collect();
            firsts.sort_by_key(|f| f.unwrap_or(usize::MAX));
            let n = firsts.len();
            let median = match n {
                0 => None,
                _ if n % 2 == 1 => firsts[n / 2].map(|b| b as f64),
                _ => match (firsts[n / 2 - 1], firsts[n / 2]) {
                    (Some(a), Some(b)) => Some((a + b) as f64 / 2.0),
                    _ => None,
                },
            };
            let interval = median_rank(n).map(|k| (firsts[k - 1], firsts[n - k]));
            EpisodesToGood {
                module,
                seeds: n,
                reached: firsts.iter().filter(|f| f.is_some()).count(),
                median,
                interval,
            }
        })
        .collect()
}

/// The largest k (1-based) with P(Binomial(n, 1/2) < k) <= 0.025: the order statistics
/// x_(k) and x_(n+1-k) bound the median with probability at least 95%. `None` where no k
/// does (fewer than 6 values).
fn median_rank(n: usize) -> Option<usize> {
    let mut below = 0.0; // P(B < k), summed term by term
    // ln P(B = k), from ln P(B = 0) = n ln(1/2): in logarithms, since P(B = 0) alone
    // underflows from n = 1075.
    let mut ln_term = n as f64 * 0.5f64.ln();
    let mut best = None;
    for k in 1..=n / 2 {
        below += ln_term.exp();
        if below > 0.025 {
            break;
        }
        best = Some(k);
        ln_term += ((n - (k - 1)) as f64 / k as f64).ln(); // P(B = k) from P(B = k - 1)
    }
    best
}

/// A mean with its 95% bootstrap interval over training seeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// Mean over the training seeds.
    pub mean: f64,
    /// Lower end of the 95% interval.
    pub low: f64,
    /// Upper end of the 95% interval.
    pub high: f64,
}

impl Interval {
    /// The mean of `xs` with its 95% bootstrap interval.
    pub fn of(xs: &[f64]) -> Interval {
        let (mean, low, high) = mean_ci95(xs);
        Interval { mean, low, high }
    }
}

impl std::fmt::Display for Interval {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let p = f.precision().unwrap_or(2);
        write!(f, "{:.p$} [{:.p$}, {:.p$}]", self.mean, self.low, self.high)
    }
}

/// One (module, budget) cell of a sweep over its training seeds, and its comparison with
/// `shared` at the same budget: one-sided permutation p-values that the module leaves fewer
/// freeloaders, and reaches more orders/hour and a higher return.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CellSummary {
    /// The credit module.
    pub module: CreditKind,
    /// Training budget, in episodes.
    pub episodes: usize,
    /// Training seeds in the cell.
    pub seeds: usize,
    /// Freeloaders under the detector's rule.
    pub freeloaders: Interval,
    /// Training seeds whose fleet has any freeloader, and the exact (Clopper-Pearson) 95%
    /// interval of that fraction: the figure to read where every seed gives zero.
    pub seeds_with_freeloaders: usize,
    /// The Clopper-Pearson interval of `seeds_with_freeloaders / seeds`.
    pub with_freeloaders_interval: (f64, f64),
    /// Robots idle more than [`crate::detect::IDLE_RULE_THRESHOLD`] of the time orders wait
    /// (the idle rule's freeloaders at that threshold, for comparison).
    pub idle_robots: Interval,
    /// Orders completed per simulated hour.
    pub orders_per_hour: Interval,
    /// Undiscounted team return per episode.
    pub team_return: Interval,
    /// One-sided permutation p-value that the module leaves fewer freeloaders than `shared`,
    /// Holm-Bonferroni adjusted over every comparison of the summary (its family); `None`
    /// for `shared` itself, or where `shared` was not run at this budget.
    pub p_fewer_freeloaders: Option<f64>,
    /// That the module completes more orders per hour than `shared` (adjusted likewise).
    pub p_more_orders: Option<f64>,
    /// That the module reaches a higher team return than `shared` (adjusted likewise).
    pub p_higher_return: Option<f64>,
}

/// Every (module, budget) cell of `rows`, in the order they first appear, its p-values
/// Holm-Bonferroni adjusted over all of them (the summary is one family of comparisons).
pub fn summarize(rows: &[SweepRow]) -> Vec<CellSummary> {
    let mut cells = summarize_unadjusted(rows);
    let mut raw = Vec::new();
    for c in &cells {
        raw.extend(
            [c.p_fewer_freeloaders, c.p_more_orders, c.p_higher_return]
                .into_iter()
                .flatten(),
        );
    }
    let mut adjusted = crate::stats::holm(&raw).into_iter();
    for c in &mut cells {
        for p in [
            &mut c.p_fewer_freeloaders,
            &mut c.p_more_orders,
            &mut c.p_higher_return,
        ] {
            if p.is_some() {
                *p = adjusted.next();
            }
        }
    }
    cells
}

/// [`summarize`] before the adjustment: every p-value as its own test gives it.
fn summarize_unadjusted(rows: &[SweepRow]) -> Vec<CellSummary> {
    let cells = first_seen(rows.iter().map(|r| (r.module, r.episodes)));
    let values = |m: CreditKind, b: usize, f: fn(&SweepRow) -> f64| -> Vec<f64> {
        rows.iter()
            .filter(|r| r.module == m && r.episodes == b)
            .map(f)
            .collect()
    };
    let freeloaders = |r: &SweepRow| r.freeloaders as f64;
    let orders = |r: &SweepRow| r.orders_per_hour;
    let team_return = |r: &SweepRow| r.team_return;
    cells
        .into_iter()
        .map(|(m, b)| {
            let versus = |f: fn(&SweepRow) -> f64, fewer: bool| {
                let shared = values(CreditKind::Shared, b, f);
                if m == CreditKind::Shared || shared.is_empty() {
                    return None;
                }
                let mine = values(m, b, f);
                match fewer {
                    true => permutation_p_greater(&shared, &mine),
                    false => permutation_p_greater(&mine, &shared),
                }
            };
            let seeds = values(m, b, freeloaders).len();
            let with = rows
                .iter()
                .filter(|r| r.module == m && r.episodes == b && r.freeloaders > 0)
                .count();
            CellSummary {
                module: m,
                episodes: b,
                seeds,
                freeloaders: Interval::of(&values(m, b, freeloaders)),
                seeds_with_freeloaders: with,
                with_freeloaders_interval: crate::stats::clopper_pearson(with, seeds),
                idle_robots: Interval::of(&values(m, b, |r| {
                    r.idle_fractions
                        .iter()
                        .filter(|&&f| f > crate::detect::IDLE_RULE_THRESHOLD)
                        .count() as f64
                })),
                orders_per_hour: Interval::of(&values(m, b, orders)),
                team_return: Interval::of(&values(m, b, team_return)),
                p_fewer_freeloaders: versus(freeloaders, true),
                p_more_orders: versus(orders, false),
                p_higher_return: versus(team_return, false),
            }
        })
        .collect()
}

/// The distribution of idle fractions: per budget a panel, per module the empirical
/// cumulative distribution of every robot's idle fraction over its training seeds (the share
/// of robots at or below each idle fraction), to see how many robots sit near the detector's
/// threshold.
pub fn idle_figure(
    scenario: &str,
    rows: &[SweepRow],
    idle_threshold: f64,
) -> Result<String, PlotError> {
    let modules = first_seen(rows.iter().map(|r| r.module));
    let mut budgets = first_seen(rows.iter().map(|r| r.episodes));
    budgets.sort_unstable();
    let panels = budgets
        .iter()
        .map(|&b| Panel {
            title: format!("{b} training episodes"),
            y_label: "share of robots at or below".into(),
            series: modules
                .iter()
                .map(|&m| {
                    let mut idle: Vec<f64> = rows
                        .iter()
                        .filter(|r| r.module == m && r.episodes == b)
                        .flat_map(|r| r.idle_fractions.iter().copied())
                        .collect();
                    idle.sort_by(f64::total_cmp);
                    let n = idle.len() as f64;
                    Series::fleet(
                        m.name(),
                        idle.iter()
                            .enumerate()
                            .map(|(k, &x)| {
                                let y = (k + 1) as f64 / n;
                                (x, y, y, y)
                            })
                            .collect(),
                    )
                })
                .collect(),
            marks: vec![Mark::X {
                at: idle_threshold,
                label: format!(" detector's idle bar, {idle_threshold}"),
            }],
        })
        .collect();
    let seeds = first_seen(rows.iter().map(|r| r.seed)).len();
    svg(&Figure {
        title: format!("{scenario}: idle fraction of every trained robot, by budget"),
        x_label: "idle fraction (share of the time orders were pending)".into(),
        log_x: false,
        ticks_at_data: false,
        interval: format!(
            "empirical distribution over the robots of {seeds} training seeds' fleets; the dashed line is the detector's idle bar (robots above it are candidates)"
        ),
        panels,
    })
}

/// The x axis of a sweep figure: the training budget in real episodes, or the simulation the
/// training saw (decisions played plus decisions re-simulated in branches).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepAxis {
    /// The training budget, in episodes.
    Episodes,
    /// Decisions simulated in training: played plus re-simulated in counterfactual branches.
    SimulatedDecisions,
}

impl SweepAxis {
    fn x(self, r: &SweepRow) -> f64 {
        match self {
            SweepAxis::Episodes => r.episodes as f64,
            SweepAxis::SimulatedDecisions => (r.decisions_played + r.decisions_simulated) as f64,
        }
    }

    fn title(self) -> &'static str {
        match self {
            SweepAxis::Episodes => "the sweep against the training budget",
            SweepAxis::SimulatedDecisions => "the sweep against the simulation training saw",
        }
    }

    fn label(self) -> &'static str {
        match self {
            SweepAxis::Episodes => "training episodes per module",
            SweepAxis::SimulatedDecisions => {
                "decisions simulated in training (played + re-simulated in branches)"
            }
        }
    }
}

/// The sweep's figure as SVG: freeloaders, orders/hour and return against `axis`, one line per
/// module with 95% bootstrap intervals over its training seeds, and the heuristic's orders/hour
/// and return as reference lines.
pub fn sweep_figure(
    scenario: &str,
    rows: &[SweepRow],
    heuristic: (f64, f64),
    axis: SweepAxis,
) -> Result<String, PlotError> {
    let modules = first_seen(rows.iter().map(|r| r.module));
    let mut budgets = first_seen(rows.iter().map(|r| r.episodes));
    budgets.sort_unstable();
    let panel = |title: &str, y_label: &str, value: fn(&SweepRow) -> f64| {
        let series = modules
            .iter()
            .map(|&m| {
                Series::fleet(
                    m.name(),
                    budgets
                        .iter()
                        .filter_map(|&b| {
                            let cell: Vec<&SweepRow> = rows
                                .iter()
                                .filter(|r| r.module == m && r.episodes == b)
                                .collect();
                            let xs: Vec<f64> = cell.iter().map(|r| value(r)).collect();
                            (!xs.is_empty()).then(|| {
                                let (mean, lo, hi) = mean_ci95(&xs);
                                let x =
                                    cell.iter().map(|r| axis.x(r)).sum::<f64>() / xs.len() as f64;
                                (x, mean, lo, hi)
                            })
                        })
                        .collect(),
                )
            })
            .collect();
        Panel {
            title: title.into(),
            y_label: y_label.into(),
            series,
            marks: Vec::new(),
        }
    };
    let (heuristic_orders, heuristic_return) = heuristic;
    let mut throughput = panel("orders per hour", "orders / hour", |r| r.orders_per_hour);
    throughput.marks.push(Mark::Y {
        at: heuristic_orders,
        label: " heuristic".into(),
    });
    let mut returns = panel("team return per episode", "return (undiscounted)", |r| {
        r.team_return
    });
    returns.marks.push(Mark::Y {
        at: heuristic_return,
        label: " heuristic".into(),
    });
    let seeds = rows
        .iter()
        .filter(|r| r.module == rows[0].module && r.episodes == rows[0].episodes)
        .count();
    svg(&Figure {
        title: format!("{scenario}: {}", axis.title()),
        x_label: axis.label().into(),
        log_x: budgets.len() > 1,
        ticks_at_data: axis == SweepAxis::Episodes,
        interval: format!(
            "means over {seeds} training seeds; error bars: 95% bootstrap intervals; dashed: the heuristic"
        ),
        panels: vec![
            panel(
                "freeloaders left by training",
                "freeloaders (robots)",
                |r| r.freeloaders as f64,
            ),
            throughput,
            returns,
        ],
    })
}

/// One fleet size of the team-size study: its sweep rows, at one budget or at each of a grid.
pub struct TeamSizePoint {
    /// Robots in the fleet.
    pub robots: usize,
    /// The heuristic fleet's orders completed per simulated hour.
    pub heuristic_orders_per_hour: f64,
    /// The sweep rows of every module and seed at this fleet size.
    pub rows: Vec<SweepRow>,
}

/// The team-size study's figure: freeloaders and orders/hour per robot against the fleet
/// size (at each size's largest budget), one line per module with 95% bootstrap intervals over
/// its training seeds, and the heuristic's orders/hour per robot; on a budget grid, a third
/// panel of episodes to a good fleet ([`episodes_to_good`]).
pub fn team_size_figure(points: &[TeamSizePoint]) -> Result<String, PlotError> {
    let modules = first_seen(points.iter().flat_map(|p| &p.rows).map(|r| r.module));
    // Each size's largest budget (with one budget a size, each scenario's own), and whether
    // any size ran a grid.
    let largest = |p: &TeamSizePoint| p.rows.iter().map(|r| r.episodes).max().unwrap_or(0);
    let grid = points
        .iter()
        .any(|p| first_seen(p.rows.iter().map(|r| r.episodes)).len() > 1);
    let budget = points.first().map_or(0, largest);
    let panel = |title: &str, y_label: &str, value: &dyn Fn(&SweepRow, usize) -> f64| Panel {
        title: title.into(),
        y_label: y_label.into(),
        series: modules
            .iter()
            .map(|&m| {
                Series::fleet(
                    m.name(),
                    points
                        .iter()
                        .map(|p| {
                            let top = largest(p);
                            let xs: Vec<f64> = p
                                .rows
                                .iter()
                                .filter(|r| r.module == m && r.episodes == top)
                                .map(|r| value(r, p.robots))
                                .collect();
                            let (mean, lo, hi) = mean_ci95(&xs);
                            (p.robots as f64, mean, lo, hi)
                        })
                        .collect(),
                )
            })
            .collect(),
        marks: Vec::new(),
    };
    let mut throughput = panel(
        "orders per hour per robot",
        "orders / hour / robot",
        &|r, robots| r.orders_per_hour / robots as f64,
    );
    throughput.series.push(Series::fleet(
        "heuristic",
        points
            .iter()
            .map(|p| {
                let h = p.heuristic_orders_per_hour / p.robots as f64;
                (p.robots as f64, h, h, h)
            })
            .collect(),
    ));
    let seeds = points
        .first()
        .map_or(0, |p| first_seen(p.rows.iter().map(|r| r.seed)).len());
    let mut panels = vec![
        panel(
            "freeloaders left by training",
            "freeloaders (robots)",
            &|r, _| r.freeloaders as f64,
        ),
        throughput,
    ];
    if grid {
        panels.push(episodes_to_good_panel(points, &modules, budget));
    }
    svg(&Figure {
        title: match grid {
            false => {
                format!("the warehouse team-size study ({budget} training episodes per module)")
            }
            true => format!(
                "the warehouse team-size study (freeloaders and orders at {budget} training episodes)"
            ),
        },
        x_label: "robots in the fleet".into(),
        log_x: true,
        ticks_at_data: true,
        interval: match grid {
            false => format!(
                "means over {seeds} training seeds a size; error bars: 95% bootstrap intervals"
            ),
            true => format!(
                "means over {seeds} training seeds a size; error bars: 95% bootstrap intervals; episodes to a good fleet: the median, bars its order-statistic 95% interval from 6 seeds (a median or an end beyond the grid drawn at {budget})"
            ),
        },
        panels,
    })
}

/// The team-size figure's panel on a budget grid: each module's median episodes to a good
/// fleet against the fleet size with its order-statistic interval (a median or an end beyond
/// the grid drawn at its largest budget, where a line marks it).
fn episodes_to_good_panel(
    points: &[TeamSizePoint],
    modules: &[CreditKind],
    grid_max: usize,
) -> Panel {
    let series = modules
        .iter()
        .map(|&m| {
            let line = points
                .iter()
                .filter_map(|p| {
                    let e = episodes_to_good(&p.rows, p.heuristic_orders_per_hour)
                        .into_iter()
                        .find(|e| e.module == m)?;
                    // Beyond the grid: drawn on the largest budget's line.
                    let median = e.median.unwrap_or(grid_max as f64);
                    let end = |b: Option<usize>| b.unwrap_or(grid_max) as f64;
                    let (low, high) = e
                        .interval
                        .map_or((median, median), |(low, high)| (end(low), end(high)));
                    Some((p.robots as f64, median, low, high))
                })
                .collect();
            Series::fleet(m.name(), line)
        })
        .collect();
    Panel {
        title: "episodes to a good fleet (median over seeds)".into(),
        y_label: "training episodes".into(),
        series,
        marks: vec![Mark::Y {
            at: grid_max as f64,
            label: format!("largest budget, {grid_max}"),
        }],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(
        module: CreditKind,
        episodes: usize,
        seed: u64,
        fl: usize,
        oph: f64,
        secs: f64,
    ) -> SweepRow {
        SweepRow {
            scenario: "warehouse8".into(),
            version: 2,
            settings: "0".into(),
            module,
            episodes,
            seed,
            freeloaders: fl,
            orders_per_hour: oph,
            team_return: 0.0,
            train_seconds: secs,
            idle_robots: fl,
            idle_fractions: vec![],
            knockout_marginals: vec![],
            decisions_played: episodes as u64 * 300,
            decisions_simulated: 0,
        }
    }

    #[test]
    fn the_medians_order_statistic_interval_covers_it_with_95_percent() {
        // P(Binomial(10, 1/2) < 2) = 11/1024, < 3 = 56/1024: k = 2 for ten seeds.
        assert_eq!(median_rank(10), Some(2));
        // P(B(6) = 0) = 1/64 <= 2.5%, P(B(5) = 0) = 1/32 is not.
        assert_eq!((median_rank(6), median_rank(5)), (Some(1), None));
        // Twenty seeds: P(B < 6) = 0.0207, P(B < 7) = 0.0577.
        assert_eq!(median_rank(20), Some(6));
        // Past the underflow of 2^-n (n = 1075 and up): about n/2 - 0.98 sqrt(n), not n/2.
        let k = median_rank(10_000).unwrap();
        assert!((4900..4903).contains(&k), "{k}");
    }

    #[test]
    fn episodes_to_good_counts_seeds_without_one_as_beyond_the_grid() {
        let (s, c) = (CreditKind::Shared, CreditKind::Coma);
        let mut rows = Vec::new();
        // coma: seeds 0..10 good from budget 20 (seeds 0..4), 40 (4..8), never (8, 9).
        // shared: good at 80 on seeds 0..4 only.
        for seed in 0..10u64 {
            for b in [20, 40, 80] {
                let coma_good = (seed < 4) || (seed < 8 && b >= 40);
                rows.push(row(c, b, seed, usize::from(!coma_good), 800.0, 1.0));
                let shared_good = seed < 4 && b == 80;
                rows.push(row(s, b, seed, usize::from(!shared_good), 800.0, 1.0));
            }
        }
        // A fleet without freeloaders but too slow is not good.
        rows.push(row(c, 160, 9, 0, 700.0, 1.0));
        let e = episodes_to_good(&rows, 800.0);
        let coma = e.iter().find(|e| e.module == c).unwrap();
        // Sorted: 20 x4, 40 x4, beyond x2: median (40 + 40) / 2, interval x_(2) and x_(9).
        assert_eq!((coma.seeds, coma.reached), (10, 8));
        assert_eq!(coma.median, Some(40.0));
        assert_eq!(coma.interval, Some((Some(20), None)));
        let shared = e.iter().find(|e| e.module == s).unwrap();
        // Sorted: 80 x4, beyond x6: the median lies beyond the grid.
        assert_eq!((shared.reached, shared.median), (4, None));
        assert_eq!(shared.interval, Some((Some(80), None)));
        // Five seeds have no 95% interval of their median.
        let five: Vec<SweepRow> = rows.iter().filter(|r| r.seed < 5).cloned().collect();
        assert_eq!(episodes_to_good(&five, 800.0)[0].interval, None);
    }

    #[test]
    fn time_to_good_takes_each_seeds_first_good_budget() {
        let s = CreditKind::Shared;
        let rows = vec![
            row(s, 10, 1, 2, 700.0, 1.0),
            row(s, 20, 1, 0, 760.0, 2.0), // good: 760 >= 0.95 x 800
            row(s, 40, 1, 0, 790.0, 4.0),
            row(s, 10, 2, 0, 700.0, 1.0), // no freeloaders but too slow
            row(s, 20, 2, 1, 790.0, 2.0),
            row(s, 40, 2, 0, 780.0, 4.5), // good
            row(s, 10, 3, 3, 500.0, 1.0), // never good
            row(s, 20, 3, 3, 500.0, 2.0),
        ];
        let t = time_to_good(&rows, 800.0);
        assert_eq!(t.len(), 1);
        assert_eq!((t[0].seeds, t[0].reached), (3, 2));
        assert_eq!(t[0].median_episodes, Some(30.0));
        assert_eq!(t[0].median_seconds, Some(3.25));
        assert_eq!(t[0].median_decisions, Some(9000.0));
        let none = time_to_good(&rows[6..], 800.0);
        assert_eq!((none[0].reached, none[0].median_seconds), (0, None));
    }
}
