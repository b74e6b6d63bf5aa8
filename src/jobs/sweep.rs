//! The budget sweep: for each training budget, module and training seed, train and evaluate
//! on the same evaluation seeds; one row per run.

use super::evaluate;
use crate::credit::CreditKind;
use crate::interrupt::Interrupted;
use crate::scenario::TrainingConfig;
use crate::sim::Statics;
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
