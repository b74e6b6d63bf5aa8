//! `fleetcredit bench`: throughput of heuristic rollouts on one thread and on all threads,
//! and per credit module the wall time of one training iteration and of one whole training
//! run at the experiment's budget. Medians of repeats, all measured in one run so ratios
//! compare like with like.

use crate::credit::CreditKind;
use crate::experiment::{Experiment, HeuristicConfig};
use crate::interrupt::Interrupted;
use crate::policy::{ScriptedKind, ScriptedPolicy};
use crate::rollout::run_episode;
use crate::sim::Statics;
use crate::train::{TrainSettings, train_warehouse};
use rayon::prelude::*;
use serde::Serialize;
use std::sync::Arc;
use std::time::Instant;

/// What `bench` measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchReport {
    /// The scenario's name.
    pub scenario: String,
    /// Threads of the "all threads" measurements (rayon's pool).
    pub threads: usize,
    /// Episodes per rollout measurement.
    pub episodes: usize,
    /// Physics steps (ticks) simulated per wall second, on one thread.
    pub physics_steps_per_sec_1t: f64,
    /// Physics steps (ticks) simulated per wall second, on all threads.
    pub physics_steps_per_sec_all: f64,
    /// Simulated seconds per wall second.
    pub realtime_factor_1t: f64,
    /// Simulated seconds per wall second, on all threads.
    pub realtime_factor_all: f64,
    /// Decisions played per wall second, on one thread.
    pub decisions_per_sec_1t: f64,
    /// Decisions played per wall second, on all threads.
    pub decisions_per_sec_all: f64,
    /// physics_steps_per_sec_all / physics_steps_per_sec_1t.
    pub parallel_speedup: f64,
    /// Median wall time of one training iteration (one batch: rollouts, credit, actor step),
    /// the first of a run, from the untrained actors.
    pub train_iteration_seconds: Vec<(CreditKind, f64)>,
    /// The experiment's training budget (`training.episodes`, or its one budget).
    pub train_budget_episodes: usize,
    /// Median wall time of one whole training run at that budget. Later iterations cost
    /// more than the first for `difference`: trained robots park less, so more of their
    /// choices need a counterfactual branch.
    pub train_run_seconds: Vec<(CreditKind, f64)>,
    /// Per module that re-simulates (difference, aristocrat, shapley), over its whole
    /// training runs: counterfactual branches and re-simulated decisions per decision
    /// played. Its cost over `shared` is about the second ratio.
    pub resimulation: Vec<Resimulation>,
}

/// What a re-simulating module's training runs simulated beyond the episodes they played.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Resimulation {
    /// The module.
    pub module: CreditKind,
    /// Counterfactual branches simulated per decision played.
    pub branches_per_decision: f64,
    /// Decisions re-simulated in those branches per decision played.
    pub decisions_per_decision: f64,
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// Median of `repeats` runs of `episodes` heuristic episodes on `pool`: (seconds, ticks, decisions).
fn rollouts(
    statics: &Arc<Statics>,
    heuristic: &HeuristicConfig,
    pool: &rayon::ThreadPool,
    episodes: usize,
    repeats: usize,
) -> (f64, u64, u64) {
    let policy = ScriptedPolicy::new(ScriptedKind::Heuristic, heuristic);
    let ticks = statics.episode_ticks * episodes as u64;
    let mut decisions = 0;
    let times = (0..repeats)
        .map(|r| {
            let started = Instant::now();
            let done: usize = pool.install(|| {
                (0..episodes)
                    .into_par_iter()
                    .map(|k| {
                        run_episode(statics, &policy, 1000 + (r * episodes + k) as u64).decisions
                    })
                    .sum()
            });
            decisions = done as u64;
            started.elapsed().as_secs_f64()
        })
        .collect();
    (median(times), ticks, decisions)
}

/// Runs the benchmark on `statics` (the world of `experiment`) for the experiment's modules,
/// a whole training run at its budget. An interrupt stops it (a timing cut short by it is
/// never reported).
pub fn bench(
    statics: &Arc<Statics>,
    experiment: &Experiment,
    repeats: usize,
) -> Result<BenchReport, Interrupted> {
    let modules = &experiment.training.credit[..];
    let threads = rayon::current_num_threads();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a one-thread pool");
    let all = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a pool");
    let episodes = 8 * threads;
    let episode_s = statics.config().episode_s;
    let (t1, ticks, decisions) = rollouts(statics, &experiment.heuristic, &one, episodes, repeats);
    crate::interrupt::check()?;
    let (ta, _, _) = rollouts(statics, &experiment.heuristic, &all, episodes, repeats);
    crate::interrupt::check()?;
    let sim_s = episode_s * episodes as f64;
    let t = &experiment.training;
    // Decisions played and what each module re-simulated, over the timed whole runs.
    let mut resimulation = Vec::new();
    let mut time_training = |episodes: Option<usize>| -> Vec<(CreditKind, f64)> {
        modules
            .iter()
            .map(|&m| {
                let mut settings = TrainSettings::for_module(statics, t, m, 1);
                settings.episodes = episodes.unwrap_or(settings.batch_episodes);
                let (mut played, mut branches, mut decisions) = (0u64, 0u64, 0u64);
                let times = (0..repeats)
                    .map(|_| {
                        let started = Instant::now();
                        let (_, module) = train_warehouse(statics, m, &settings, |_, batch| {
                            played += batch.episodes.iter().map(|e| e.len as u64).sum::<u64>();
                        });
                        let elapsed = started.elapsed().as_secs_f64();
                        branches += module.simulated().branches;
                        decisions += module.simulated().decisions;
                        elapsed
                    })
                    .collect();
                if episodes.is_some() && branches > 0 {
                    resimulation.push(Resimulation {
                        module: m,
                        branches_per_decision: branches as f64 / played as f64,
                        decisions_per_decision: decisions as f64 / played as f64,
                    });
                }
                (m, median(times))
            })
            .collect()
    };
    let train_iteration_seconds = time_training(None);
    crate::interrupt::check()?;
    let train_run_seconds = time_training(Some(t.episodes));
    // Training stops at an interrupt: its timings would be of shorter runs.
    crate::interrupt::check()?;
    Ok(BenchReport {
        scenario: statics.config().name.clone(),
        threads,
        episodes,
        physics_steps_per_sec_1t: ticks as f64 / t1,
        physics_steps_per_sec_all: ticks as f64 / ta,
        realtime_factor_1t: sim_s / t1,
        realtime_factor_all: sim_s / ta,
        decisions_per_sec_1t: decisions as f64 / t1,
        decisions_per_sec_all: decisions as f64 / ta,
        parallel_speedup: t1 / ta,
        train_iteration_seconds,
        train_budget_episodes: t.episodes,
        train_run_seconds,
        resimulation,
    })
}

impl BenchReport {
    /// The printed report.
    pub fn table(&self) -> String {
        let mut s = format!(
            "bench {} ({} threads, {} heuristic episodes per measurement, medians)\n",
            self.scenario, self.threads, self.episodes
        );
        s += &format!(
            "{:>28} {:>14} {:>14}\n",
            "",
            "1 thread",
            format!("{} threads", self.threads)
        );
        s += &format!(
            "{:>28} {:>14.0} {:>14.0}\n",
            "physics steps / s", self.physics_steps_per_sec_1t, self.physics_steps_per_sec_all
        );
        s += &format!(
            "{:>28} {:>14.0} {:>14.0}\n",
            "simulated s / wall s", self.realtime_factor_1t, self.realtime_factor_all
        );
        s += &format!(
            "{:>28} {:>14.0} {:>14.0}\n",
            "decisions / s", self.decisions_per_sec_1t, self.decisions_per_sec_all
        );
        s += &format!("parallel speed-up: {:.2}x\n", self.parallel_speedup);
        let shared = |figures: &[(CreditKind, f64)]| {
            figures
                .iter()
                .find(|(m, _)| *m == CreditKind::Shared)
                .map(|&(_, secs)| secs)
        };
        for (what, figures) in [
            (
                "one training iteration".to_string(),
                &self.train_iteration_seconds,
            ),
            (
                format!("training run ({} episodes)", self.train_budget_episodes),
                &self.train_run_seconds,
            ),
        ] {
            let base = shared(figures);
            for (m, secs) in figures.iter() {
                s += &format!("{what:>28}, {m:>10}: {secs:7.3} s");
                if let Some(base) = base.filter(|_| *m != CreditKind::Shared) {
                    s += &format!("  ({:.1}x shared)", secs / base);
                }
                s += "\n";
            }
        }
        for r in &self.resimulation {
            s += &format!(
                "{:>10} re-simulates {:.2} branches and {:.2} decisions per decision played (its training runs)\n",
                r.module, r.branches_per_decision, r.decisions_per_decision
            );
        }
        s
    }
}
