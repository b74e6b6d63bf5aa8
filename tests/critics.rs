//! Critics are read before they learn: every module takes its advantages from its critic as
//! it was before the batch, so the batch's own returns never leak into its advantages.

mod common;

use fleetcredit::credit::{self, CreditContext, CreditKind};
use fleetcredit::env::WarehouseEnv;
use fleetcredit::policy::{ActorFleet, sample_seed};
use fleetcredit::rollout::collect_batch;
use fleetcredit::train::TrainSettings;
use std::sync::Arc;

#[test]
fn every_module_reads_the_critic_from_before_the_batch() {
    let statics = common::statics("warehouse2");
    let settings = TrainSettings::new(&statics, &statics.config().training, 5);
    let env = WarehouseEnv::new(Arc::clone(&statics), 0);
    let fleet = ActorFleet::new(&env, 0, false, "uniform", 5);
    let first = collect_batch(
        &env,
        &fleet,
        &[(21, sample_seed(21)), (22, sample_seed(22))],
        true,
    );
    let second = collect_batch(
        &env,
        &fleet,
        &[(23, sample_seed(23)), (24, sample_seed(24))],
        true,
    );
    let ctx = |update, fit_critic| CreditContext {
        fleet: &fleet,
        gamma: settings.gamma,
        lambda: settings.lambda,
        horizon: settings.horizon,
        update,
        fit_critic,
    };
    for kind in [CreditKind::Shared, CreditKind::SharedTd, CreditKind::Coma] {
        // Two identical modules fit the first batch; on the second, one fits and one only
        // reads. If the advantages came from a critic that had seen the second batch, they
        // would differ.
        let mut fitting = credit::build(kind, &env, settings.critic);
        let mut reading = credit::build(kind, &env, settings.critic);
        fitting.advantages(&first, &ctx(0, true)).unwrap();
        reading.advantages(&first, &ctx(0, true)).unwrap();
        let fitted = fitting.advantages(&second, &ctx(1, true)).unwrap();
        let read = reading.advantages(&second, &ctx(1, false)).unwrap();
        assert!(
            fitted == read,
            "{kind}: the advantages saw the batch they train on"
        );
        assert!(
            fitted.iter().flatten().any(|&a| a != 0.0),
            "{kind}: a signal at all"
        );
        // And the fit did change the critic: the next batch reads differently.
        let after = fitting.advantages(&first, &ctx(2, false)).unwrap();
        let before = reading.advantages(&first, &ctx(2, false)).unwrap();
        assert!(
            after != before,
            "{kind}: the critic learned from the second batch"
        );
    }
}
