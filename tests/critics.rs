//! What the critics see and when: the global state holds what makes the task Markov, and
//! every module takes its advantages from its critic as it was before the batch, so the
//! batch's own returns never leak into its advantages.

use crate::common;

use fleetcredit::credit::{self, CreditKind, CriticHeads, CriticSettings};
use fleetcredit::env::{MultiAgentEnv, WarehouseEnv};
use fleetcredit::policy::{ActorFleet, sample_seed};
use fleetcredit::policy::{Decision, FleetPolicy, ScriptedKind, ScriptedPolicy};
use fleetcredit::rollout::collect_batch;
use fleetcredit::rollout::{Observer, Rollout};
use fleetcredit::sim::{Phase, Task};
use fleetcredit::train::TrainSettings;
use std::sync::Arc;

#[test]
fn every_module_reads_the_critic_from_before_the_batch() {
    let statics = common::statics("warehouse2");
    let settings = TrainSettings::new(&statics, &common::training("warehouse2"), 5);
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
    let ctx = |update, fit_critic| common::credit_context(&fleet, &settings, update, fit_critic);
    let zones = |heads| CriticSettings {
        heads,
        ..settings.critic
    };
    for (kind, critic) in [
        (CreditKind::Shared, settings.critic),
        (CreditKind::SharedTd, settings.critic),
        (CreditKind::Coma, settings.critic),
        (CreditKind::Coma, zones(CriticHeads::Zones)),
        (CreditKind::Coma, zones(CriticHeads::ZonesLocal)),
        (CreditKind::SharedTd, zones(CriticHeads::ZonesLocal)),
    ] {
        // Two identical modules fit the first batch; on the second, one fits and one only
        // reads. If the advantages came from a critic that had seen the second batch, they
        // would differ.
        let mut fitting = credit::build(kind, &env, critic);
        let mut reading = credit::build(kind, &env, critic);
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

/// At every decision of a heuristic episode, the state has every robot's task target and
/// timer, every pending order's pick face and every pad's claim, all in [0, 1].
#[test]
fn the_global_state_holds_orders_pads_targets_and_timers() {
    struct Check {
        decisions: usize,
        saw_orders: bool,
        saw_timer: bool,
    }
    impl Observer<WarehouseEnv> for Check {
        fn before_decision(&mut self, env: &WarehouseEnv, _: &Decision) {
            let w = env.world();
            let layout = &w.statics().scenario.layout;
            let (n, max_pending, pads) = (
                env.n_agents(),
                w.config().orders.max_pending,
                layout.charging_pads.len(),
            );
            let per_robot = 3 + Phase::ALL.len() + 3;
            assert_eq!(env.state_dim(), per_robot * n + 3 * max_pending + pads + 3);
            let mut s = vec![f32::NAN; env.state_dim()];
            env.global_state(&mut s);
            assert!(s.iter().all(|v| (0.0..=1.0).contains(v)), "{s:?}");
            let scaled = |(x, y): (f32, f32)| (x / layout.width as f32, y / layout.height as f32);
            for (i, robot) in w.robots().iter().enumerate() {
                let o = &s[i * per_robot..(i + 1) * per_robot];
                let k = 3 + Phase::ALL.len();
                if let Task::ToPick { order } | Task::Picking { order, .. } = robot.task {
                    assert_eq!(
                        (o[k], o[k + 1]),
                        scaled(w.orders().get(order).face.center())
                    );
                }
                let timed = matches!(
                    robot.task,
                    Task::Picking { .. }
                        | Task::Dropping { .. }
                        | Task::DockDwell { .. }
                        | Task::Parked { .. }
                );
                assert!(
                    timed || o[k + 2] == 0.0,
                    "robot {i} {:?}: timer {}",
                    robot.task,
                    o[k + 2]
                );
                self.saw_timer |= o[k + 2] > 0.0;
            }
            let orders = &s[per_robot * n..per_robot * n + 3 * max_pending];
            let present = orders.chunks(3).filter(|c| c[0] == 1.0).count();
            assert_eq!(present, w.orders().pending().len());
            for (slot, &order) in w.orders().pending().iter().enumerate() {
                let c = &orders[3 * slot..3 * slot + 3];
                assert_eq!((c[1], c[2]), scaled(w.orders().get(order).face.center()));
            }
            self.saw_orders |= present > 0;
            let claimed =
                &s[per_robot * n + 3 * max_pending..per_robot * n + 3 * max_pending + pads];
            let held = claimed.iter().filter(|&&c| c == 1.0).count();
            assert_eq!(held, pads - w.free_pad_count());
            self.decisions += 1;
        }
    }
    let statics = common::statics("warehouse8");
    let mut env = WarehouseEnv::new(Arc::clone(&statics), 3);
    let heuristic = ScriptedPolicy::new(ScriptedKind::Heuristic, &common::heuristic("warehouse8"));
    let policy: &dyn FleetPolicy<WarehouseEnv> = &heuristic;
    let mut check = Check {
        decisions: 0,
        saw_orders: false,
        saw_timer: false,
    };
    Rollout::new(policy, sample_seed(3)).run(&mut env, &mut check);
    assert_eq!(check.decisions, 300);
    assert!(check.saw_orders && check.saw_timer);
}
