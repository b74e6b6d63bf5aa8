//! The budget sweep: for each training budget, module and training seed, train and evaluate
//! on the same evaluation seeds; one row per run.

use super::evaluate;
use crate::credit::CreditKind;
use crate::interrupt::Interrupted;
use crate::plot::{Figure, Panel, PlotError, Series, svg};
use crate::scenario::TrainingConfig;
use crate::sim::Statics;
use crate::stats::mean_ci95;
use crate::train::{TrainError, TrainSettings, Trained, train_warehouse};
use serde::Serialize;
use std::sync::Arc;

/// One (module, budget, seed) run of a budget sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepRow {
    pub module: CreditKind,
    pub episodes: usize,
    pub seed: u64,
    pub freeloaders: usize,
    pub orders_per_hour: f64,
    #[serde(rename = "return")]
    pub team_return: f64,
    pub train_seconds: f64,
}

/// Trains `module` at `budget` episodes for training seed `seed` and evaluates it (without
/// knockout marginals).
pub fn sweep_cell(
    statics: &Arc<Statics>,
    t: &TrainingConfig,
    module: CreditKind,
    budget: usize,
    seed: u64,
    eval_seeds: &[u64],
) -> Result<(SweepRow, Trained), Interrupted> {
    let mut settings = TrainSettings::new(statics, t, seed);
    settings.episodes = budget;
    let (trained, _) = train_warehouse(statics, module, &settings, |_, _| {});
    if let Some(TrainError::Interrupted { .. }) = trained.error {
        return Err(Interrupted);
    }
    let report = evaluate(statics, &trained.fleet, eval_seeds, false)?;
    let row = SweepRow {
        module,
        episodes: budget,
        seed,
        freeloaders: report.freeloaders.len(),
        orders_per_hour: report.orders_per_hour,
        team_return: report.team_return,
        train_seconds: trained.seconds,
    };
    Ok((row, trained))
}

/// Every budget, then every module of `t.credit`, then training seeds `1..=seeds`. Runs
/// already in `done` (a resumed sweep) are taken as they are; `on_row` sees each new run as
/// it finishes (an error stops the sweep there); `on_cell` each (module, budget) once its
/// seeds are done. An interrupt stops the sweep between runs, before a half-trained run is
/// reported.
#[allow(clippy::too_many_arguments)]
pub fn run_sweep<Err: From<Interrupted>>(
    statics: &Arc<Statics>,
    t: &TrainingConfig,
    budgets: &[usize],
    seeds: u64,
    eval_seeds: &[u64],
    done: &[SweepRow],
    mut on_row: impl FnMut(&SweepRow, &Trained) -> Result<(), Err>,
    mut on_cell: impl FnMut(CreditKind, usize, &[SweepRow]),
) -> Result<(), Err> {
    for &budget in budgets {
        for &module in &t.credit {
            let mut cell = Vec::new();
            for s in 1..=seeds {
                let same = |r: &&SweepRow| (r.module, r.episodes, r.seed) == (module, budget, s);
                let row = match done.iter().find(same) {
                    Some(row) => row.clone(),
                    None => {
                        let (row, trained) = sweep_cell(statics, t, module, budget, s, eval_seeds)?;
                        on_row(&row, &trained)?;
                        row
                    }
                };
                cell.push(row);
            }
            on_cell(module, budget, &cell);
        }
    }
    Ok(())
}

/// The sweep's figure: freeloaders and orders/hour against the training budget, one line per
/// module with 95% bootstrap intervals over its training seeds (and the heuristic's
/// orders/hour as a reference line).
pub fn sweep_figure(
    scenario: &str,
    rows: &[SweepRow],
    heuristic_orders_per_hour: f64,
) -> Result<String, PlotError> {
    let mut modules: Vec<CreditKind> = Vec::new();
    let mut budgets: Vec<usize> = Vec::new();
    for r in rows {
        if !modules.contains(&r.module) {
            modules.push(r.module);
        }
        if !budgets.contains(&r.episodes) {
            budgets.push(r.episodes);
        }
    }
    budgets.sort_unstable();
    let panel = |title: &str, y_label: &str, value: fn(&SweepRow) -> f64| {
        let series = modules
            .iter()
            .map(|&m| Series {
                label: m.name().to_string(),
                points: budgets
                    .iter()
                    .filter_map(|&b| {
                        let xs: Vec<f64> = rows
                            .iter()
                            .filter(|r| r.module == m && r.episodes == b)
                            .map(value)
                            .collect();
                        (!xs.is_empty()).then(|| {
                            let (mean, lo, hi) = mean_ci95(&xs);
                            (b as f64, mean, lo, hi)
                        })
                    })
                    .collect(),
            })
            .collect();
        Panel {
            title: title.into(),
            y_label: y_label.into(),
            series,
        }
    };
    let mut throughput = panel("orders per hour", "orders / hour", |r| r.orders_per_hour);
    throughput.series.push(Series {
        label: "heuristic".into(),
        points: budgets
            .iter()
            .map(|&b| {
                let h = heuristic_orders_per_hour;
                (b as f64, h, h, h)
            })
            .collect(),
    });
    let seeds = rows
        .iter()
        .filter(|r| r.module == rows[0].module && r.episodes == rows[0].episodes)
        .count();
    svg(&Figure {
        title: format!("{scenario}: the budget sweep ({seeds} training seeds per point)"),
        x_label: "training episodes per module".into(),
        log_x: budgets.len() > 1,
        panels: vec![
            panel(
                "freeloaders left by training",
                "freeloaders (robots)",
                |r| r.freeloaders as f64,
            ),
            throughput,
        ],
    })
}

/// One fleet size of the team-size study: its sweep rows at one budget.
pub struct TeamSizePoint {
    pub robots: usize,
    pub heuristic_orders_per_hour: f64,
    pub rows: Vec<SweepRow>,
}

/// The team-size study's figure: freeloaders and orders/hour per robot against the fleet
/// size, one line per module with 95% bootstrap intervals over its training seeds, and the
/// heuristic's orders/hour per robot.
pub fn team_size_figure(points: &[TeamSizePoint]) -> Result<String, PlotError> {
    let mut modules: Vec<CreditKind> = Vec::new();
    for r in points.iter().flat_map(|p| &p.rows) {
        if !modules.contains(&r.module) {
            modules.push(r.module);
        }
    }
    let panel = |title: &str, y_label: &str, value: &dyn Fn(&SweepRow, usize) -> f64| Panel {
        title: title.into(),
        y_label: y_label.into(),
        series: modules
            .iter()
            .map(|&m| Series {
                label: m.name().to_string(),
                points: points
                    .iter()
                    .map(|p| {
                        let xs: Vec<f64> = p
                            .rows
                            .iter()
                            .filter(|r| r.module == m)
                            .map(|r| value(r, p.robots))
                            .collect();
                        let (mean, lo, hi) = mean_ci95(&xs);
                        (p.robots as f64, mean, lo, hi)
                    })
                    .collect(),
            })
            .collect(),
    };
    let mut throughput = panel(
        "orders per hour per robot",
        "orders / hour / robot",
        &|r, robots| r.orders_per_hour / robots as f64,
    );
    throughput.series.push(Series {
        label: "heuristic".into(),
        points: points
            .iter()
            .map(|p| {
                let h = p.heuristic_orders_per_hour / p.robots as f64;
                (p.robots as f64, h, h, h)
            })
            .collect(),
    });
    let budget = points
        .first()
        .and_then(|p| p.rows.first())
        .map_or(0, |r| r.episodes);
    svg(&Figure {
        title: format!("the warehouse team-size study ({budget} training episodes per module)"),
        x_label: "robots in the fleet".into(),
        log_x: true,
        panels: vec![
            panel(
                "freeloaders left by training",
                "freeloaders (robots)",
                &|r, _| r.freeloaders as f64,
            ),
            throughput,
        ],
    })
}
