//! The simulator's ground-truth credit: branches are deterministic, the aristocrat and Shapley
//! modules give what explicit re-simulation gives, exact Shapley credit is efficient on real
//! warehouse decisions, and the fidelity measurement holds its sanity check.

use crate::common;

use fleetcredit::credit::ground_truth::{Branches, DecisionPoint, recorded_return};
use fleetcredit::credit::{
    self, CreditContext, CreditKind, CriticHeads, CriticSettings, ground_truth::branch_return,
};
use fleetcredit::env::{MultiAgentEnv, WarehouseEnv};
use fleetcredit::experiment::evaluation_seeds;
use fleetcredit::jobs::fidelity::{FidelityJob, Truth};
use fleetcredit::policy::{ActorFleet, sample_seed};
use fleetcredit::rollout::{Batch, collect_batch};
use fleetcredit::scenario::CounterfactualScope;
use std::sync::Arc;

const GAMMA: f64 = 0.99;
const HORIZON: usize = 20;

fn critic() -> CriticSettings {
    CriticSettings {
        hidden: 8,
        steps: fleetcredit::credit::critic::CRITIC_STEPS,
        heads: CriticHeads::Shared,
        lr: 1e-3,
        grad_clip: 10.0,
        value_clip: 0.2,
        q: fleetcredit::credit::QSettings::default(),
        seed: 0,
    }
}

/// A uniform fleet's episode of warehouse8, with snapshots.
fn episode() -> (WarehouseEnv, ActorFleet, Batch<WarehouseEnv>) {
    let statics = common::statics("warehouse8");
    let env = WarehouseEnv::new(Arc::clone(&statics), 0);
    let fleet = ActorFleet::new(&env, 0, false, "uniform", 3);
    let batch = collect_batch(&env, &fleet, &[(11, sample_seed(11))], true);
    (env, fleet, batch)
}

fn point<'a>(batch: &'a Batch<WarehouseEnv>, t: usize) -> DecisionPoint<'a, WarehouseEnv> {
    let ep = &batch.episodes[0];
    let (n, a) = (batch.n_agents, batch.n_actions);
    DecisionPoint {
        env: ep.snapshots[t].as_ref().unwrap(),
        step: t as u32,
        sample_seed: ep.sample_seed,
        actions: &ep.actions[t * n..(t + 1) * n],
        masks: &ep.masks[t * n..(t + 1) * n],
        probs: &ep.probs[t * n * a..(t + 1) * n * a],
    }
}

/// Decisions of the episode with at least `k` choosers, spread over it.
fn decisions_with(batch: &Batch<WarehouseEnv>, k: usize, count: usize) -> Vec<usize> {
    let ep = &batch.episodes[0];
    let all: Vec<usize> = (0..ep.len)
        .filter(|&t| {
            (0..batch.n_agents)
                .filter(|&i| batch.mask(0, t, i).is_choice())
                .count()
                >= k
        })
        .collect();
    let stride = (all.len() / count).max(1);
    all.into_iter().step_by(stride).take(count).collect()
}

fn explicit(batch: &Batch<WarehouseEnv>, fleet: &ActorFleet, t: usize, joint: &[usize]) -> f64 {
    let ep = &batch.episodes[0];
    branch_return(
        ep.snapshots[t].clone().unwrap(),
        joint,
        fleet,
        t as u32,
        ep.sample_seed,
        HORIZON,
        GAMMA,
    )
}

#[test]
fn a_branch_is_deterministic_and_the_actual_branch_replays_the_recorded_rewards() {
    let (_, fleet, batch) = episode();
    let ep = &batch.episodes[0];
    for t in decisions_with(&batch, 1, 8) {
        let p = point(&batch, t);
        let mut b = Branches::new(p, &fleet, Some(HORIZON), GAMMA);
        let simulated = b.actual();
        let again = Branches::new(p, &fleet, Some(HORIZON), GAMMA).actual();
        assert_eq!(simulated, again, "decision {t}: the same branch twice");
        let recorded = recorded_return(&ep.rewards, t, Some(HORIZON), GAMMA);
        assert!(
            (simulated - recorded).abs() < 1e-9,
            "decision {t}: re-simulated {simulated}, recorded {recorded}"
        );
    }
}

#[test]
fn the_aristocrat_module_is_the_policy_weighted_re_simulation_of_every_action() {
    let (env, fleet, batch) = episode();
    let ctx = CreditContext {
        fleet: &fleet,
        gamma: GAMMA,
        lambda: 0.8,
        horizon: HORIZON,
        scope: CounterfactualScope::Fleet,
        update: 0,
        fit_critic: true,
    };
    let mut module = credit::build(CreditKind::Aristocrat, &env, critic());
    let adv = module.advantages(&batch, &ctx).unwrap();
    assert!(
        module.simulated().branches > 0,
        "the module counts its branches"
    );
    let (n, a) = (batch.n_agents, batch.n_actions);
    let ep = &batch.episodes[0];
    let mut checked = 0;
    for t in decisions_with(&batch, 1, 12) {
        for i in (0..n).filter(|&i| batch.mask(0, t, i).is_choice()) {
            let actual = &ep.actions[t * n..(t + 1) * n];
            let pi = &ep.probs[(t * n + i) * a..(t * n + i + 1) * a];
            let mask = batch.mask(0, t, i);
            let total: f64 = mask.iter().map(|x| pi[x] as f64).sum();
            let baseline: f64 = mask
                .iter()
                .map(|x| {
                    let mut joint = actual.to_vec();
                    joint[i] = x;
                    pi[x] as f64 / total * explicit(&batch, &fleet, t, &joint)
                })
                .sum();
            let expected = (explicit(&batch, &fleet, t, actual) - baseline) as f32;
            let got = adv[0][t * n + i];
            assert!(
                (got - expected).abs() < 1e-4,
                "t {t} robot {i}: module {got}, re-simulated {expected}"
            );
            checked += 1;
        }
    }
    assert!(checked >= 12, "checked {checked}");
}

#[test]
fn exact_shapley_credit_is_efficient_on_warehouse_decisions_and_the_module_gives_it() {
    let (env, fleet, batch) = episode();
    let ctx = CreditContext {
        fleet: &fleet,
        gamma: GAMMA,
        lambda: 0.8,
        horizon: HORIZON,
        scope: CounterfactualScope::Fleet,
        update: 0,
        fit_critic: true,
    };
    let mut module = credit::build(CreditKind::Shapley, &env, critic());
    let adv = module.advantages(&batch, &ctx).unwrap();
    let n = batch.n_agents;
    let noop = env.noop_action();
    let decisions = decisions_with(&batch, 2, 6);
    assert!(decisions.len() >= 3, "decisions with two or more choosers");
    for t in decisions {
        let p = point(&batch, t);
        let choosers = p.choosers();
        let mut b = Branches::new(p, &fleet, Some(HORIZON), GAMMA);
        let phi = b.shapley(0);
        let mut nobody = p.actions.to_vec();
        for &i in &choosers {
            nobody[i] = noop;
        }
        // v(C_t) - v(empty), both re-simulated explicitly.
        let total = explicit(&batch, &fleet, t, p.actions) - explicit(&batch, &fleet, t, &nobody);
        let sum: f64 = phi.iter().sum();
        assert!(
            (sum - total).abs() < 1e-9,
            "t {t}: sum of Shapley credit {sum}, v(C) - v(empty) {total}"
        );
        for (&i, &phi_i) in choosers.iter().zip(&phi) {
            assert!(
                (adv[0][t * n + i] - phi_i as f32).abs() < 1e-4,
                "t {t} robot {i}: module {}, truth {phi_i}",
                adv[0][t * n + i]
            );
            if p.actions[i] == noop {
                assert_eq!(phi_i, 0.0, "a robot that parked adds nothing");
            }
        }
    }
}

#[test]
fn the_difference_module_against_its_own_ground_truth_has_correlation_one() {
    let statics = common::statics("warehouse2");
    let mut t = common::training("warehouse2");
    t.episodes = 4;
    t.credit = vec![CreditKind::Difference, CreditKind::Shared];
    let eval_seeds = evaluation_seeds(1, 2);
    let job = FidelityJob {
        statics: &statics,
        training: &t,
        detector: common::detector("warehouse2"),
        modules: &t.credit,
        seeds: &[1],
        eval_seeds: &eval_seeds,
        fidelity_episodes: 2,
        decisions: 30,
        every: 1,
        train_decisions: 10,
        stored: None,
    };
    let runs = job.run(|_| {}).unwrap();
    let difference = &runs[0];
    let f = &difference.fidelity[0];
    assert_eq!(f.truth, Truth::Difference);
    assert!(f.samples >= 10, "{} samples", f.samples);
    assert!((f.pearson.unwrap() - 1.0).abs() < 1e-12, "{:?}", f.pearson);
    assert_eq!(f.sign_agreement, 1.0);
    assert_eq!(f.rank.concordant, f.rank.pairs);
    for s in &difference.credit_samples {
        assert_eq!(
            s.module as f32, s.truth[0] as f32,
            "the same number, not only correlated"
        );
    }
    assert!(!difference.curve.is_empty(), "fidelity during training");
    // The shared reward gives every chooser of a decision one number.
    let shared = &runs[1];
    assert_eq!(shared.module, CreditKind::Shared);
    for f in &shared.fidelity {
        assert_eq!(
            f.rank.tied, f.rank.pairs,
            "shared ties every pair it is shown"
        );
    }
}

/// Factoredness on the warehouse, at horizons 1, 20 and to the episode's end: changing only
/// robot i's action moves its difference credit exactly as it moves the team's return,
/// D_i(u with a) - D_i(u with a') = G(u with a) - G(u with a'). The two sides come from
/// separate branch sets (each re-simulates its own Park branch from the snapshot), so the
/// identity holds only if re-simulation from a clone with the same dice is exact.
#[test]
fn the_difference_reward_is_factored_on_the_warehouse_beyond_one_step() {
    let (_, fleet, batch) = episode();
    let mut checked = 0;
    for t in decisions_with(&batch, 1, 6) {
        let p = point(&batch, t);
        for i in p.choosers() {
            let actions: Vec<usize> = p.masks[i].iter().collect();
            if actions.len() < 2 {
                continue;
            }
            for horizon in [Some(1), Some(HORIZON), None] {
                let with = |a: usize| {
                    let mut joint = p.actions.to_vec();
                    joint[i] = a;
                    let q = DecisionPoint {
                        actions: &joint,
                        ..p
                    };
                    let mut b = Branches::new(q, &fleet, horizon, GAMMA);
                    (b.value(&joint), b.difference(i))
                };
                let (g_a, d_a) = with(actions[0]);
                let (g_b, d_b) = with(actions[1]);
                assert!(
                    ((d_a - d_b) - (g_a - g_b)).abs() < 1e-9,
                    "t {t}, robot {i}, horizon {horizon:?}: D moved {} but G {}",
                    d_a - d_b,
                    g_a - g_b
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 6, "{checked} checks");
}
