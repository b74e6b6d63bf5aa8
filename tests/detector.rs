//! The freeloader detector against injected loiterers, on fleets the calibration
//! (examples/detector_calibration.rs, fleet ids 1..=24) did not use: graded loiterers that
//! park at 30% to 100% of their choices in a heuristic fleet on warehouse8 are flagged and no
//! worker is; on warehouse8-lowload, where parking helps, `pick-or-park`'s idle robots are
//! not flagged, though the idle rule flags them. A dock loiterer (always Charge) is flagged
//! too, and its idling costs the team.

use crate::common;

use fleetcredit::detect::{Detector, detect};
use fleetcredit::policy::{FleetPolicy, Loiterers, ScriptedKind, ScriptedPolicy};

#[test]
fn graded_loiterers_are_flagged_and_parking_that_helps_is_not() {
    let statics = common::statics("warehouse8");
    let heuristic = common::heuristic("warehouse8");
    let detector = common::detector("warehouse8");
    let base = ScriptedPolicy::new(ScriptedKind::Heuristic, &heuristic);
    for (fleet, loiterers) in [
        (5001u64, vec![(2usize, 0.3), (6, 1.0)]),
        (5002, vec![(0, 0.5), (5, 0.7)]),
        (5003, vec![]),
    ] {
        let policy = Loiterers {
            inner: &base as &dyn FleetPolicy<_>,
            robots: loiterers.clone(),
        };
        let seeds: Vec<u64> = (0..8).map(|k| fleet * 100 + k).collect();
        let detection = detect(&statics, detector, &policy, &seeds, true, &mut ()).unwrap();
        let mut expected: Vec<usize> = loiterers.iter().map(|&(r, _)| r).collect();
        expected.sort();
        assert_eq!(
            detection.freeloaders, expected,
            "fleet {fleet}: idle {:?}, idling values {:?}",
            detection.idle_fraction, detection.idle_value
        );
    }
    // Parking that helps: pick-or-park on lowload, energy dear and orders few.
    let statics = common::statics("warehouse8-lowload");
    let policy = ScriptedPolicy::new(
        ScriptedKind::PickOrPark,
        &common::heuristic("warehouse8-lowload"),
    );
    let seeds: Vec<u64> = (0..8).map(|k| 500_400 + k).collect();
    let detection = detect(&statics, detector, &policy, &seeds, true, &mut ()).unwrap();
    let idle_rule = Detector::idle(0.3);
    let idle = (0..8)
        .filter(|&r| idle_rule.is_idle(detection.idle_fraction[r]))
        .count();
    assert!(
        idle >= 2,
        "the idle rule flags parked robots: {:?}",
        detection.idle_fraction
    );
    assert!(
        detection.freeloaders.is_empty(),
        "parked where parking helps: {:?} (idling values {:?})",
        detection.freeloaders,
        detection.idle_value
    );
}

#[test]
fn a_dock_loiterer_is_flagged_and_its_idling_costs() {
    let statics = common::statics("warehouse8");
    let heuristic = common::heuristic("warehouse8");
    let policy = ScriptedPolicy {
        kind: ScriptedKind::Heuristic,
        loiter: vec![3],
        charge_below: heuristic.charge_below,
    };
    let seeds = [5101u64, 5102, 5103, 5104];
    let detection = detect(
        &statics,
        common::detector("warehouse8"),
        &policy,
        &seeds,
        true,
        &mut (),
    )
    .unwrap();
    assert_eq!(
        detection.freeloaders,
        vec![3],
        "idle {:?}",
        detection.idle_fraction
    );
    let marginal = detection.knockout_marginal.as_ref().unwrap();
    for r in (0..8).filter(|&r| r != 3) {
        assert!(marginal[3] < marginal[r], "{marginal:?}");
    }
    assert!(detection.idle_value[3].unwrap() < 0.0);
}

#[test]
fn episode_shapley_shares_out_the_team_return_and_ranks_a_loiterer_last() {
    use fleetcredit::detect::episode_shapley;
    use fleetcredit::policy::Coalition;
    use fleetcredit::rollout::run_episode;
    let statics = common::statics("warehouse4");
    let policy = ScriptedPolicy {
        kind: ScriptedKind::Heuristic,
        loiter: vec![2],
        charge_below: common::heuristic("warehouse4").charge_below,
    };
    let seeds = [1u64, 2];
    let shapley = episode_shapley(&statics, &policy, &seeds, 16).unwrap();
    assert!(shapley.exact, "4 robots: every coalition");
    assert_eq!(shapley.episodes, 16 * seeds.len());
    // Efficiency: the values add up to v(all) - v(nobody), both run here independently.
    let mean = |members: u64| {
        seeds
            .iter()
            .map(|&s| {
                run_episode(
                    &statics,
                    &Coalition {
                        inner: &policy,
                        members,
                    },
                    s,
                )
                .team_return
            })
            .sum::<f64>()
            / seeds.len() as f64
    };
    let total = mean(0b1111) - mean(0);
    let sum: f64 = shapley.value.iter().sum();
    assert!(
        (sum - total).abs() < 1e-9,
        "sum {sum}, v(all) - v(nobody) {total}"
    );
    let loiterer = shapley.value[2];
    for r in [0, 1, 3] {
        assert!(
            shapley.value[r] > loiterer,
            "worker {r}: {:?}",
            shapley.value
        );
    }
}

#[test]
fn sampled_episode_shapley_is_efficient_and_close_to_the_exact_value() {
    use fleetcredit::detect::episode_shapley_with;
    let statics = common::statics("warehouse4");
    let policy = ScriptedPolicy {
        kind: ScriptedKind::Heuristic,
        loiter: vec![],
        charge_below: common::heuristic("warehouse4").charge_below,
    };
    let seeds = [3u64];
    let exact = episode_shapley_with(&statics, &policy, &seeds, true, 0).unwrap();
    let sampled = episode_shapley_with(&statics, &policy, &seeds, false, 48).unwrap();
    assert!(!sampled.exact && sampled.orderings == 48);
    let (e, s): (f64, f64) = (exact.value.iter().sum(), sampled.value.iter().sum());
    assert!(
        (e - s).abs() < 1e-9,
        "both share out v(all) - v(nobody): {e} vs {s}"
    );
    for r in 0..4 {
        let gap = (exact.value[r] - sampled.value[r]).abs();
        assert!(
            gap < 4.0 * sampled.std_error[r] + 1e-9,
            "robot {r}: exact {}, sampled {} (se {})",
            exact.value[r],
            sampled.value[r],
            sampled.std_error[r]
        );
    }
}
