//! The experiments the command line runs, as library calls with progress callbacks, so tests
//! and bindings run the same code: the main comparison ([`compare`]), the budget sweep
//! ([`sweep`], its CSV in [`sweep_csv`]) and the benchmark ([`bench`]). The effort game's jobs are in
//! [`crate::effort`].

pub mod bench;
pub mod compare;
pub mod fidelity;
pub mod sweep;
pub mod sweep_csv;
pub mod tune;

use crate::detect::{Detector, detect};
use crate::env::WarehouseEnv;
use crate::experiment::HeuristicConfig;
use crate::interrupt::Interrupted;
use crate::policy::{FleetPolicy, ScriptedKind, ScriptedPolicy};
use crate::report::FleetReport;
use crate::sim::Statics;
use std::sync::Arc;

/// The distinct items of `items`, in the order they first appear (the modules, budgets or
/// cells of a set of runs, as tables and figures list them).
pub fn first_seen<T: PartialEq>(items: impl IntoIterator<Item = T>) -> Vec<T> {
    let mut seen = Vec::new();
    for item in items {
        if !seen.contains(&item) {
            seen.push(item);
        }
    }
    seen
}

/// Evaluates a fleet on `seeds` with the freeloader detector (knockout marginals included
/// if `knockout`).
pub fn evaluate(
    statics: &Arc<Statics>,
    detector: Detector,
    policy: &dyn FleetPolicy<WarehouseEnv>,
    seeds: &[u64],
    knockout: bool,
) -> Result<FleetReport, Interrupted> {
    let detection = detect(statics, detector, policy, seeds, knockout, &mut ())?;
    Ok(FleetReport::new(&policy.name(), &detection))
}

/// The scripted heuristic fleet on `seeds`, without knockout marginals: the reference a sweep
/// prints and plots.
pub fn evaluate_heuristic(
    statics: &Arc<Statics>,
    detector: Detector,
    heuristic: &HeuristicConfig,
    seeds: &[u64],
) -> Result<FleetReport, Interrupted> {
    let heuristic = ScriptedPolicy::new(ScriptedKind::Heuristic, heuristic);
    evaluate(statics, detector, &heuristic, seeds, false)
}

/// The experiment's reference fleets (`references`) on `seeds`, without knockout marginals,
/// in the order it names them: the rows a sweep prints beside the heuristic.
pub fn evaluate_references(
    statics: &Arc<Statics>,
    detector: Detector,
    experiment: &crate::experiment::Experiment,
    seeds: &[u64],
) -> Result<Vec<FleetReport>, Interrupted> {
    experiment
        .references
        .iter()
        .map(|&kind| {
            let reference = crate::plan::ReferencePolicy::new(kind, &experiment.heuristic);
            let mut report = evaluate(statics, detector, reference.as_policy(), seeds, false)?;
            report.simulated_decisions = reference.cost().map(|c| c.decisions());
            Ok(report)
        })
        .collect()
}
