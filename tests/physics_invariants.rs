//! Physical and bookkeeping invariants, checked after every physics tick of whole heuristic
//! episodes on several seeds.

use crate::common;

use fleetcredit::policy::{ScriptedKind, ScriptedPolicy};
use fleetcredit::rollout::run_episode_with;
use fleetcredit::sim::{Statics, Task};
use std::sync::Arc;

const SEEDS: [u64; 3] = [1, 2, 3];

#[test]
fn no_robot_ends_a_tick_inside_a_rack_or_wall() {
    let statics = common::statics("warehouse8");
    // 1.5 m/s x 0.1 s = 0.15 m a step, under the 0.3 m radius: rapier's CCD is off.
    assert!(!statics.initial_physics.ccd_enabled());
    assert_robots_stay_out_of_solids(&statics);
}

#[test]
fn fast_robots_keep_ccd_and_stay_out_of_solids() {
    // 4 m/s x 0.1 s = 0.4 m a step, more than the 0.3 m radius: CCD must stay on.
    let dir = common::TempDir::new("fast-robots");
    let text = common::warehouse8_toml().replace("max_speed_mps = 1.5", "max_speed_mps = 4.0");
    assert!(text.contains("max_speed_mps = 4.0"));
    let statics = common::statics(dir.write("fast.toml", &text).to_str().unwrap());
    assert!(statics.initial_physics.ccd_enabled());
    assert_robots_stay_out_of_solids(&statics);
}

/// Heuristic and random fleets (the random one drives into every corner) on several seeds.
fn assert_robots_stay_out_of_solids(statics: &Arc<Statics>) {
    let heuristic = common::heuristic("warehouse8");
    for kind in [ScriptedKind::Heuristic, ScriptedKind::Random] {
        for seed in SEEDS {
            let mut worst = 0.0f32;
            let mut ticks = 0;
            run_episode_with(statics, &ScriptedPolicy::new(kind, &heuristic), seed, |w| {
                ticks += 1;
                for r in w.robots() {
                    worst = worst.max(w.solid_penetration_m(r.id));
                }
            });
            assert!(ticks > 1000, "a whole episode was simulated");
            // rapier resolves contacts with a small allowed linear error; 2 cm is far below
            // a robot visibly inside a rack.
            assert!(
                worst < 0.02,
                "{kind:?} fleet, seed {seed}: a robot reached {worst:.3} m into a solid cell"
            );
        }
    }
}

#[test]
fn batteries_stay_in_range_and_charging_raises_them() {
    let statics = common::statics("warehouse8");
    let capacity = statics.config().battery.capacity;
    for seed in SEEDS {
        let mut before: Vec<(f64, Task)> = Vec::new();
        let mut charging_ticks = 0;
        run_episode_with(
            &statics,
            &ScriptedPolicy::new(ScriptedKind::Heuristic, &common::heuristic("warehouse8")),
            seed,
            |w| {
                for r in w.robots() {
                    assert!(
                        (0.0..=capacity).contains(&r.battery),
                        "seed {seed}: robot {} battery {} outside [0, {capacity}]",
                        r.id,
                        r.battery
                    );
                    let was_charging =
                        matches!(before.get(r.id.index()), Some((_, Task::Charging { .. })));
                    let still_on_pad =
                        matches!(r.task, Task::Charging { .. } | Task::DockDwell { .. });
                    if was_charging && still_on_pad {
                        charging_ticks += 1;
                        let prev = before[r.id.index()].0;
                        assert!(
                            r.battery > prev,
                            "seed {seed}: robot {} charged but its battery fell",
                            r.id
                        );
                    }
                }
                before = w.robots().iter().map(|r| (r.battery, r.task)).collect();
            },
        );
        assert!(
            charging_ticks > 0,
            "seed {seed}: no robot charged, so nothing was checked"
        );
    }
}

#[test]
fn orders_are_conserved_at_every_tick() {
    let statics = common::statics("warehouse8");
    for seed in SEEDS {
        let mut last_completed = 0;
        run_episode_with(
            &statics,
            &ScriptedPolicy::new(ScriptedKind::Heuristic, &common::heuristic("warehouse8")),
            seed,
            |w| {
                let c = w.orders().counts();
                assert_eq!(
                    c.created,
                    c.pending + c.in_progress + c.completed,
                    "seed {seed}: {c:?}"
                );
                // Recount from the orders themselves rather than trusting the counters.
                let recount_done = w
                    .orders()
                    .all()
                    .iter()
                    .filter(|o| o.completed_s.is_some())
                    .count();
                let recount_pending = w
                    .orders()
                    .all()
                    .iter()
                    .filter(|o| o.robot.is_none())
                    .count();
                assert_eq!((recount_done, recount_pending), (c.completed, c.pending));
                assert!(c.completed >= last_completed);
                last_completed = c.completed;
                for o in w.orders().all().iter().filter(|o| o.completed_s.is_some()) {
                    let (claimed, picked, done) = (
                        o.claimed_s.unwrap(),
                        o.picked_s.unwrap(),
                        o.completed_s.unwrap(),
                    );
                    assert!(
                        o.created_s <= claimed && claimed <= picked && picked <= done,
                        "{o:?}"
                    );
                }
            },
        );
        assert!(last_completed > 0);
    }
}

/// Orders held by robots, recounted from the robots' own tasks.
fn held_orders(w: &fleetcredit::sim::World) -> Vec<fleetcredit::sim::OrderId> {
    w.robots()
        .iter()
        .filter_map(|r| match r.task {
            Task::ToPick { order }
            | Task::Picking { order, .. }
            | Task::ToDrop { order, .. }
            | Task::Dropping { order, .. } => Some(order),
            _ => None,
        })
        .collect()
}

#[test]
fn stranded_robots_release_unpicked_orders_and_the_books_still_balance() {
    // Nearly flat batteries, long picks and a heuristic fleet that never charges: every robot
    // strands mid-task, some of them while picking.
    let dir = common::TempDir::new("strand");
    let text = common::warehouse8_toml()
        .replacen("initial_min = 0.5", "initial_min = 0.05", 1)
        .replacen("initial_max = 1.0", "initial_max = 0.15", 1)
        .replacen("pick_reserve = 1.25", "pick_reserve = 0.0", 1)
        .replacen("pick_s = 3.0", "pick_s = 20.0", 1)
        .replacen("drain_per_s = 0.03", "drain_per_s = 0.5", 1);
    let path = dir.write("low.toml", &text);
    let statics = std::sync::Arc::new(fleetcredit::sim::Statics::new(
        fleetcredit::scenario::Scenario::load(path.to_str().unwrap()).unwrap(),
    ));
    let mut before: Vec<Task> = Vec::new();
    let mut stranded_picking = 0;
    let summary = run_episode_with(
        &statics,
        &ScriptedPolicy::new(
            ScriptedKind::Heuristic,
            &fleetcredit::experiment::HeuristicConfig { charge_below: 0.0 },
        ),
        4,
        |w| {
            for (r, prev) in w.robots().iter().zip(&before) {
                stranded_picking +=
                    (r.task == Task::Stranded && matches!(prev, Task::Picking { .. })) as usize;
            }
            before = w.robots().iter().map(|r| r.task).collect();
            let held = held_orders(w);
            for o in w.orders().all() {
                match (o.robot, o.picked_s, o.completed_s) {
                    // Pending: nobody holds it.
                    (None, _, _) => {
                        assert!(!held.contains(&o.id), "pending order {} is held", o.id)
                    }
                    // Claimed, not picked: a live robot is on its way or picking.
                    (Some(r), None, None) => assert!(
                        held.contains(&o.id),
                        "order {} claimed by {r} but held by nobody",
                        o.id
                    ),
                    // Picked, not completed: carried, or lost with a stranded robot.
                    (Some(r), Some(_), None) => {
                        let lost = w.robot(r).task == Task::Stranded;
                        assert!(
                            held.contains(&o.id) || lost,
                            "order {} picked by {r} but carried by nobody",
                            o.id
                        );
                    }
                    (Some(_), _, Some(_)) => assert!(!held.contains(&o.id)),
                }
            }
        },
    );
    let stranded = summary
        .robots
        .iter()
        .filter(|r| r.stranded_at_s.is_some())
        .count();
    assert!(
        stranded >= 4,
        "only {stranded} robots stranded: the test did not exercise stranding"
    );
    assert!(
        stranded_picking >= 1,
        "no robot stranded while picking: that path was not exercised"
    );
}
