//! The chapter's team-size study: agent 0 is useful, every other agent's effort costs the
//! team; for each method, team size, budget and seed, P(effort) of agent 0 and of the others.

use super::chapter::{Baseline, chapter_learner, module_learner};
use super::game::EffortGame;
use crate::interrupt::Interrupted;
use crate::scenario::{ScalingConfig, StudyMethod};
use serde::Serialize;

/// One cell of the team-size study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScalingRow {
    /// The learner.
    pub method: StudyMethod,
    /// Team size (agents).
    pub n: usize,
    /// Training budget, in plays (one decision each).
    pub steps: usize,
    /// Seed of the run.
    pub seed: u64,
    /// The useful agent 0's probability of effort after training.
    pub p_agent0: f64,
    /// The other agents' mean probability of effort after training.
    pub p_others: f64,
}

/// Runs every (method, n, steps, seed) cell of the study; an interrupt stops it between
/// cells (`on_row` has seen every finished one).
pub fn scaling_study(
    c: &ScalingConfig,
    mut on_row: impl FnMut(&ScalingRow),
) -> Result<Vec<ScalingRow>, Interrupted> {
    let mut rows = Vec::new();
    for &n in &c.agents {
        for &steps in &c.steps {
            let cell = c.cell(n, steps);
            for method in &c.methods {
                for seed in c.first_seed..c.first_seed + c.seeds {
                    crate::interrupt::check()?;
                    let p = match *method {
                        StudyMethod::RunningMean => chapter_learner(
                            &EffortGame::from_config(&cell.game),
                            steps,
                            c.lr,
                            Baseline::RunningMean,
                            seed,
                        ),
                        StudyMethod::Module(module) => module_learner(&cell, module, seed)?,
                    };
                    let row = ScalingRow {
                        method: *method,
                        n,
                        steps,
                        seed,
                        p_agent0: p[0],
                        p_others: p[1..].iter().sum::<f64>() / (n - 1) as f64,
                    };
                    on_row(&row);
                    rows.push(row);
                }
            }
        }
    }
    Ok(rows)
}
