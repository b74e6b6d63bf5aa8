//! The freeloader detector, calibrated on scripted fleets: with k robots forced to loiter at
//! the dock (k = 0..3, several seeds), it flags exactly the forced ones and never a heuristic
//! robot, and a loiterer's knockout marginal is below every working robot's.

mod common;

use fleetcredit::detect::detect;
use fleetcredit::policy::{ScriptedKind, ScriptedPolicy};

#[test]
fn detector_flags_exactly_the_forced_loiterers() {
    let statics = common::statics("warehouse8");
    let forced_order = [5, 2, 7];
    for seed in [1u64, 2, 3] {
        for k in 0..=3 {
            let mut loiter: Vec<usize> = forced_order[..k].to_vec();
            let policy = ScriptedPolicy {
                kind: ScriptedKind::Heuristic,
                loiter: loiter.clone(),
            };
            let detection = detect(&statics, &policy, &[seed, seed + 100], true, &mut ()).unwrap();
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
            }
        }
    }
}
