//! The freeloader detector, calibrated on scripted fleets: with k robots forced to loiter at
//! the dock (k = 0..3, several seeds), it flags exactly the forced ones and never a heuristic
//! robot, a loiterer's knockout marginal is below every working robot's, and a loiterer's
//! idling costs the team (made to work, it adds to the return).

use crate::common;

use fleetcredit::detect::detect;
use fleetcredit::policy::{ScriptedKind, ScriptedPolicy};

#[test]
fn detector_flags_exactly_the_forced_loiterers() {
    let statics = common::statics("warehouse8");
    let heuristic = common::heuristic("warehouse8");
    let detector = common::detector("warehouse8");
    let forced_order = [5, 2, 7];
    for seed in [1u64, 2, 3] {
        for k in 0..=3 {
            let mut loiter: Vec<usize> = forced_order[..k].to_vec();
            let policy = ScriptedPolicy {
                kind: ScriptedKind::Heuristic,
                loiter: loiter.clone(),
                charge_below: heuristic.charge_below,
            };
            let detection = detect(
                &statics,
                detector,
                &policy,
                &[seed, seed + 100],
                true,
                &mut (),
            )
            .unwrap();
            loiter.sort();
            assert_eq!(
                detection.freeloaders, loiter,
                "seed {seed}, k {k}: idle {:?}",
                detection.idle_fraction
            );
            let marginal = detection.knockout_marginal.as_ref().unwrap();
            let worst_worker = (0..8)
                .filter(|r| !loiter.contains(r))
                .map(|r| marginal[r])
                .fold(f64::INFINITY, f64::min);
            for &r in &loiter {
                assert!(
                    marginal[r] < worst_worker,
                    "seed {seed}, k {k}: loiterer {r} is worth {} vs a worker's {worst_worker}",
                    marginal[r]
                );
                // A loiterer made to work adds to the team: its idling costs.
                let value = detection.idle_value[r].expect("measured for a flagged robot");
                assert!(
                    value < 0.0,
                    "seed {seed}, k {k}: loiterer {r}'s idling is worth {value}"
                );
            }
            for r in (0..8).filter(|r| !loiter.contains(r)) {
                assert_eq!(detection.idle_value[r], None, "robot {r} was not flagged");
            }
        }
    }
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
