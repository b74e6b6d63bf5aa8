//! Training on warehouse8 at the scenario's budget (the CI-sized budget), over three seeds:
//! counterfactual credit leaves no idle robots and keeps throughput near the heuristic's, the
//! shared reward leaves freeloaders, and training is deterministic.

mod common;

use fleetcredit::credit::CreditKind;
use fleetcredit::jobs::evaluate;
use fleetcredit::policy::{ScriptedKind, ScriptedPolicy};
use fleetcredit::sim::Statics;
use fleetcredit::train::{TrainSettings, train_warehouse};
use std::sync::Arc;

const SEEDS: [u64; 3] = [1, 2, 3];

/// Evaluation seeds of the main job for the scenario seed.
fn eval_seeds(statics: &Statics) -> Vec<u64> {
    let t = &statics.config().training;
    (0..t.eval_episodes as u64)
        .map(|k| statics.config().seed + k)
        .collect()
}

/// (freeloaders, orders/hour) of `module` trained with each seed.
fn train_and_evaluate(statics: &Arc<Statics>, module: CreditKind) -> Vec<(Vec<usize>, f64)> {
    let seeds = eval_seeds(statics);
    SEEDS
        .iter()
        .map(|&seed| {
            let settings = TrainSettings::new(statics, &statics.config().training, seed);
            let trained = train_warehouse(statics, module, &settings, |_, _| {}).0;
            assert!(
                trained.error.is_none(),
                "{module} seed {seed}: {:?}",
                trained.error
            );
            let report = evaluate(statics, &trained.fleet, &seeds, false);
            (report.freeloaders, report.orders_per_hour)
        })
        .collect()
}

fn heuristic_orders_per_hour(statics: &Arc<Statics>) -> f64 {
    evaluate(
        statics,
        &ScriptedPolicy::new(ScriptedKind::Heuristic),
        &eval_seeds(statics),
        false,
    )
    .orders_per_hour
}

fn assert_no_idle_robots(module: CreditKind) {
    let statics = common::statics("warehouse8");
    let heuristic = heuristic_orders_per_hour(&statics);
    let runs = train_and_evaluate(&statics, module);
    for (seed, (freeloaders, _)) in SEEDS.iter().zip(&runs) {
        assert!(
            freeloaders.is_empty(),
            "{module} seed {seed} left freeloaders {freeloaders:?}"
        );
    }
    let mean = runs.iter().map(|r| r.1).sum::<f64>() / runs.len() as f64;
    assert!(
        mean >= 0.9 * heuristic,
        "{module}: {mean:.1} orders/hour is below 90% of the heuristic's {heuristic:.1} ({runs:?})"
    );
}

#[test]
fn no_idle_robots_after_training_coma() {
    assert_no_idle_robots(CreditKind::Coma);
}

#[test]
fn no_idle_robots_after_training_difference() {
    assert_no_idle_robots(CreditKind::Difference);
}

#[test]
fn shared_reward_leaves_freeloaders() {
    let statics = common::statics("warehouse8");
    let runs = train_and_evaluate(&statics, CreditKind::Shared);
    let mean = runs.iter().map(|r| r.0.len()).sum::<usize>() as f64 / runs.len() as f64;
    assert!(
        mean >= 1.0,
        "shared reward left {mean:.2} freeloaders on average ({runs:?})"
    );
}

#[test]
fn training_twice_with_one_seed_gives_identical_weights() {
    let statics = common::statics("warehouse8");
    for module in [CreditKind::Shared, CreditKind::Coma] {
        let mut settings = TrainSettings::new(&statics, &statics.config().training, 7);
        settings.episodes = 12;
        let a = train_warehouse(&statics, module, &settings, |_, _| {}).0;
        let b = train_warehouse(&statics, module, &settings, |_, _| {}).0;
        assert_eq!(a.fleet, b.fleet, "{module}: two runs with one seed differ");
        assert!(
            a.fleet
                .actors
                .iter()
                .any(|x| x.net.params.iter().any(|&p| p != 0.0)),
            "{module}: training changed nothing"
        );
        settings.seed = 8;
        let c = train_warehouse(&statics, module, &settings, |_, _| {}).0;
        assert_ne!(
            a.fleet, c.fleet,
            "{module}: another seed gave the same weights"
        );
    }
}
