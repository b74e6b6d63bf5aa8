//! The scripted heuristic fleet works: steady deliveries, no deadlock, nobody stranded.

use crate::common;

use fleetcredit::policy::{ScriptedKind, ScriptedPolicy};
use fleetcredit::rollout::run_episode_with;

#[test]
fn heuristic_fleet_delivers_steadily_without_deadlock() {
    let statics = common::statics("warehouse8");
    let episode_s = statics.config().episode_s;
    for seed in [1, 2, 3, 4] {
        // Completions in each quarter of the episode.
        let mut per_quarter = [0usize; 4];
        let mut last = 0;
        let summary = run_episode_with(
            &statics,
            &ScriptedPolicy::new(ScriptedKind::Heuristic, &common::heuristic("warehouse8")),
            seed,
            |w| {
                let done = w.orders().counts().completed;
                let q = ((w.time_s() / episode_s * 4.0) as usize).min(3);
                per_quarter[q] += done - last;
                last = done;
            },
        );
        for (q, n) in per_quarter.iter().enumerate() {
            assert!(
                *n >= 5,
                "seed {seed}: only {n} orders completed in quarter {q}: {per_quarter:?}"
            );
        }
        for (id, stuck) in summary.longest_stuck_s.iter().enumerate() {
            assert!(
                *stuck <= 30.0,
                "seed {seed}: robot {id} made no progress for {stuck:.1} s"
            );
        }
        for (id, r) in summary.robots.iter().enumerate() {
            assert!(
                r.stranded_at_s.is_none(),
                "seed {seed}: heuristic robot {id} ran out of battery"
            );
            assert!(
                r.deliveries > 0,
                "seed {seed}: heuristic robot {id} delivered nothing"
            );
        }
    }
}

#[test]
fn forced_loiterers_sit_at_the_dock_and_cost_the_team() {
    let statics = common::statics("warehouse8");
    let working = run_episode_with(
        &statics,
        &ScriptedPolicy::new(ScriptedKind::Heuristic, &common::heuristic("warehouse8")),
        1,
        |_| {},
    );
    let loitering = ScriptedPolicy {
        loiter: vec![2, 5],
        ..ScriptedPolicy::new(ScriptedKind::Heuristic, &common::heuristic("warehouse8"))
    };
    let lazy = run_episode_with(&statics, &loitering, 1, |_| {});
    for id in [2, 5] {
        assert_eq!(lazy.robots[id].deliveries, 0);
        assert!(
            lazy.robots[id].dock_s > 0.8 * lazy.episode_s,
            "robot {id} should sit on a pad"
        );
    }
    assert!(lazy.orders.completed < working.orders.completed);
}
