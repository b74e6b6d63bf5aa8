//! The battery reserve (`battery.pick_reserve`): a free robot is offered Pick only while its
//! charge covers the job a Pick would give it, and below that, while orders wait, it is sent
//! to charge (Park is not offered). Robots that never charge of their own accord stop taking
//! work instead of running flat in the middle of a job (on these seeds: the job's energy is an
//! estimate, so this is a measured property, not a guarantee). The exact-offer test checks the
//! rule against the job as documented, recomputed here from the navigation graph.

use crate::common;

use fleetcredit::experiment::HeuristicConfig;
use fleetcredit::policy::{ScriptedKind, ScriptedPolicy};
use fleetcredit::rollout::run_episode_with;
use fleetcredit::sim::{Statics, Task};
use std::sync::Arc;

const SEEDS: [u64; 4] = [1, 2, 3, 4];

/// A warehouse8 with this reserve and low starting batteries; [`strandings`] runs it with a
/// heuristic that never charges.
fn never_charging(reserve: f64) -> Arc<Statics> {
    let dir = common::TempDir::new(&format!("reserve-{reserve}"));
    let text = common::warehouse8_toml()
        .replacen(
            "pick_reserve = 1.25",
            &format!("pick_reserve = {reserve}"),
            1,
        )
        .replacen("initial_min = 0.5", "initial_min = 0.2", 1)
        .replacen("initial_max = 1.0", "initial_max = 0.4", 1);
    let path = dir.write("w.toml", &text);
    Arc::new(Statics::new(
        fleetcredit::scenario::Scenario::load(path.to_str().unwrap()).unwrap(),
    ))
}

/// Over the seeds: robots that ran flat in the middle of a job (on the way to an order,
/// picking, carrying or dropping it), and robots that ran flat at all, under a heuristic that
/// never charges (it picks whenever Pick is offered and parks otherwise).
fn strandings(statics: &Arc<Statics>) -> (usize, usize) {
    let never = HeuristicConfig { charge_below: 0.0 };
    let policy = ScriptedPolicy::new(ScriptedKind::Heuristic, &never);
    let (mut mid_job, mut all) = (0, 0);
    for seed in SEEDS {
        let mut before: Vec<Task> = Vec::new();
        run_episode_with(statics, &policy, seed, |w| {
            for (r, prev) in w.robots().iter().zip(&before) {
                if r.task == Task::Stranded && *prev != Task::Stranded {
                    all += 1;
                    mid_job += matches!(
                        prev,
                        Task::ToPick { .. }
                            | Task::Picking { .. }
                            | Task::ToDrop { .. }
                            | Task::Dropping { .. }
                    ) as usize;
                }
            }
            before = w.robots().iter().map(|r| r.task).collect();
        });
    }
    (mid_job, all)
}

#[test]
fn without_a_reserve_robots_that_never_charge_run_flat_mid_job() {
    let (mid_job, _) = strandings(&never_charging(0.0));
    assert!(
        mid_job >= 8,
        "only {mid_job} mid-job strandings over {} episodes: the fixture does not exercise \
         the reserve",
        SEEDS.len()
    );
}

#[test]
fn with_the_reserve_no_robot_runs_flat_mid_job() {
    let (mid_job, all) = strandings(&never_charging(1.25));
    assert_eq!(
        mid_job, 0,
        "{mid_job} of {all} strandings happened mid-job with a reserve of 1.25"
    );
}

#[test]
fn pick_and_park_are_offered_exactly_while_the_charge_covers_the_job() {
    // Drain one robot of the bundled scenario step by step: Pick (and Park) must stay offered
    // while the battery covers 1.25 x the job and vanish below it, leaving Charge, checked
    // against the job computed here from the navigation graph.
    let statics = common::statics("warehouse8");
    let cfg = statics.config().clone();
    let layout = &statics.scenario.layout;
    let grid = &statics.grid;
    let mut world = fleetcredit::sim::World::new(Arc::clone(&statics), 7);
    assert!(
        !world.orders().pending().is_empty(),
        "the fixture needs orders"
    );
    let first = fleetcredit::sim::RobotId::new(0);
    let from = world.robot_cell(first);
    let nearest = |from, to: &[fleetcredit::scenario::Cell]| {
        to.iter()
            .filter_map(|&c| Some((grid.distance_m(from, c)?, c)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap()
    };
    let faces: Vec<_> = world
        .orders()
        .pending()
        .iter()
        .map(|&o| world.orders().get(o).face)
        .collect();
    let (a, face) = nearest(from, &faces);
    let (b, drop) = nearest(face, &layout.drop_points);
    let (c, _) = nearest(drop, &layout.charging_pads);
    let metres = f64::from(a + b + c);
    let job = metres * cfg.battery.drain_per_m
        + (metres / cfg.robots.max_speed_mps + cfg.orders.pick_s + cfg.orders.drop_s)
            * cfg.battery.drain_per_s;
    let need = cfg.battery.pick_reserve * job;
    assert!(need > 1.0 && need < cfg.battery.capacity);
    for (battery, offered) in [(need + 0.01, true), (need - 0.01, false), (0.0, false)] {
        world.set_battery(first, battery);
        for cmd in [
            fleetcredit::sim::Command::Pick,
            fleetcredit::sim::Command::Park,
        ] {
            assert_eq!(
                world.can(first, cmd),
                offered,
                "{cmd:?}, battery {battery:.3} against a need of {need:.3}"
            );
        }
        assert!(world.can(first, fleetcredit::sim::Command::Charge));
    }
}
