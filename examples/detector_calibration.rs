//! The freeloader detector validated as a classifier (results/detector_calibration.txt).
//!
//! Positives are injected loiterers: on warehouse8 (where every robot should work), a
//! heuristic fleet with 0 to 3 robots that park at a share of their choices (0.3, 0.5, 0.7
//! or 1.0, drawn per robot). Negatives are every other robot: the heuristic's workers, and
//! the robots of `pick-or-park` fleets on warehouse8-lowload, which park where parking helps
//! the team (energy is dear and orders few). Each fleet is judged on 16 evaluation episodes,
//! with every robot's idle fraction, knockout marginal and idling value measured.
//!
//! The rule's thresholds are chosen on the calibration fleets (ids 1..=24 on warehouse8,
//! 1..=8 on lowload) by F1, and then measured once on validation fleets the choice never saw
//! (ids 1001..=1048 and 1001..=1016). Run:
//!
//!   cargo run --release --example detector_calibration > results/detector_calibration.txt

use fleetcredit::detect::{Detector, DetectorRule, Evidence, evidence};
use fleetcredit::experiment::HeuristicConfig;
use fleetcredit::policy::{FleetPolicy, Loiterers, ScriptedKind, ScriptedPolicy};
use fleetcredit::scenario::Scenario;
use fleetcredit::sim::Statics;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use std::sync::Arc;

/// The loiterers' shares of choices parked.
const SHARES: [f64; 4] = [0.3, 0.5, 0.7, 1.0];
/// Evaluation episodes per fleet, as the final tables use.
const EPISODES: u64 = 16;

/// One judged robot: its evidence, and its share of choices parked if injected.
struct Robot {
    world: &'static str,
    injected: Option<f64>,
    evidence: Evidence,
}

fn statics(name: &str) -> Arc<Statics> {
    Arc::new(Statics::new(
        Scenario::load(name).expect("a bundled scenario"),
    ))
}

/// The robots of fleet `id` of `world`.
fn fleet(world: &'static str, statics: &Arc<Statics>, id: u64) -> Vec<Robot> {
    let heuristic = HeuristicConfig::default();
    let robots = statics.config().robots.count;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(id);
    let (base, loiterers) = if world == "warehouse8" {
        let k = rng.random_range(0..=3usize);
        let mut ids: Vec<usize> = (0..robots).collect();
        ids.shuffle(&mut rng);
        let loiterers: Vec<(usize, f64)> = ids[..k]
            .iter()
            .map(|&r| (r, SHARES[rng.random_range(0..SHARES.len())]))
            .collect();
        (ScriptedKind::Heuristic, loiterers)
    } else {
        (ScriptedKind::PickOrPark, Vec::new())
    };
    let base = ScriptedPolicy::new(base, &heuristic);
    let policy = Loiterers {
        inner: &base as &dyn FleetPolicy<_>,
        robots: loiterers.clone(),
    };
    let seeds: Vec<u64> = (0..EPISODES).map(|k| id * 100 + k).collect();
    let evidence = evidence(statics, &policy, &seeds).expect("not interrupted");
    evidence
        .into_iter()
        .enumerate()
        .map(|(r, evidence)| Robot {
            world,
            injected: loiterers.iter().find(|(l, _)| *l == r).map(|&(_, s)| s),
            evidence,
        })
        .collect()
}

fn robots(
    ids_w8: std::ops::RangeInclusive<u64>,
    ids_low: std::ops::RangeInclusive<u64>,
) -> Vec<Robot> {
    let (w8, low) = (statics("warehouse8"), statics("warehouse8-lowload"));
    let mut all = Vec::new();
    for id in ids_w8 {
        all.extend(fleet("warehouse8", &w8, id));
    }
    for id in ids_low {
        all.extend(fleet("warehouse8-lowload", &low, id));
    }
    all
}

/// True and false positives, and the positives, of `detector` on `robots`.
fn counts(detector: &Detector, robots: &[Robot]) -> (usize, usize, usize) {
    let flagged = |r: &Robot| detector.judges_freeloader(&r.evidence);
    let tp = robots
        .iter()
        .filter(|r| r.injected.is_some() && flagged(r))
        .count();
    let fp = robots
        .iter()
        .filter(|r| r.injected.is_none() && flagged(r))
        .count();
    let positives = robots.iter().filter(|r| r.injected.is_some()).count();
    (tp, fp, positives)
}

fn scores(detector: &Detector, robots: &[Robot]) -> (f64, f64, f64) {
    let (tp, fp, positives) = counts(detector, robots);
    let precision = if tp + fp == 0 {
        1.0
    } else {
        tp as f64 / (tp + fp) as f64
    };
    let recall = tp as f64 / positives.max(1) as f64;
    let f1 = if precision + recall == 0.0 {
        0.0
    } else {
        2.0 * precision * recall / (precision + recall)
    };
    (precision, recall, f1)
}

fn describe(d: &Detector) -> String {
    match d.rule {
        DetectorRule::Idle => format!("idle > {:.2}", d.idle_threshold),
        DetectorRule::Contribution => match d.contribution_threshold {
            None => format!("idle > {:.2}, idling costs", d.idle_threshold),
            Some(c) => format!(
                "idle > {:.2}, marginal < {c:+.1}, idling costs",
                d.idle_threshold
            ),
        },
    }
}

fn main() {
    let idle_grid = [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5];
    let contribution_grid = [
        Some(-1.0),
        Some(0.0),
        Some(0.5),
        Some(1.0),
        Some(2.0),
        Some(3.0),
        Some(5.0),
        None,
    ];
    let mut rules = Vec::new();
    for &idle_threshold in &idle_grid {
        rules.push(Detector::idle(idle_threshold));
        for &contribution_threshold in &contribution_grid {
            rules.push(Detector {
                rule: DetectorRule::Contribution,
                idle_threshold,
                contribution_threshold,
                ..Detector::idle(idle_threshold)
            });
        }
    }
    let calibration = robots(1..=24, 1..=8);
    println!(
        "calibration fleets: warehouse8 ids 1..=24 (heuristic with 0-3 injected loiterers), warehouse8-lowload ids 1..=8 (pick-or-park); {EPISODES} episodes each; {} robots, {} injected",
        calibration.len(),
        calibration.iter().filter(|r| r.injected.is_some()).count()
    );
    println!(
        "{:>48} {:>9} {:>7} {:>6}",
        "rule", "precision", "recall", "F1"
    );
    for d in &rules {
        let (p, r, f1) = scores(d, &calibration);
        println!("{:>48} {p:>9.3} {r:>7.3} {f1:>6.3}", describe(d));
    }
    // The best of each kind by F1 on the calibration fleets (the first on ties).
    let best = |kind: DetectorRule| {
        rules
            .iter()
            .filter(|d| d.rule == kind)
            .fold(None::<(&Detector, f64)>, |acc, d| {
                let f1 = scores(d, &calibration).2;
                match acc {
                    Some((_, best)) if best >= f1 => acc,
                    _ => Some((d, f1)),
                }
            })
            .expect("a rule of each kind")
            .0
    };
    let chosen = *best(DetectorRule::Contribution);
    let idle_best = *best(DetectorRule::Idle);
    let old = Detector::idle(0.3);
    println!("\nchosen on the calibration fleets: {}", describe(&chosen));
    println!("best idle rule there: {}", describe(&idle_best));

    let validation = robots(1001..=1048, 1001..=1016);
    println!(
        "\nvalidation fleets (measured once): warehouse8 ids 1001..=1048, warehouse8-lowload ids 1001..=1016; {} robots, {} injected",
        validation.len(),
        validation.iter().filter(|r| r.injected.is_some()).count()
    );
    println!(
        "{:>48} {:>9} {:>7} {:>6} {:>9} {:>9}  recall at share parked 0.3 / 0.5 / 0.7 / 1.0",
        "rule", "precision", "recall", "F1", "FP w8", "FP low"
    );
    for d in [&chosen, &idle_best, &old] {
        let (p, r, f1) = scores(d, &validation);
        let fp = |world: &str| {
            validation
                .iter()
                .filter(|x| x.world == world && x.injected.is_none())
                .filter(|x| d.judges_freeloader(&x.evidence))
                .count()
        };
        let graded: Vec<String> = SHARES
            .iter()
            .map(|&share| {
                let at: Vec<&Robot> = validation
                    .iter()
                    .filter(|x| x.injected == Some(share))
                    .collect();
                let hit = at
                    .iter()
                    .filter(|x| d.judges_freeloader(&x.evidence))
                    .count();
                format!("{hit}/{}", at.len())
            })
            .collect();
        println!(
            "{:>48} {p:>9.3} {r:>7.3} {f1:>6.3} {:>9} {:>9}  {}",
            describe(d),
            fp("warehouse8"),
            fp("warehouse8-lowload"),
            graded.join(" / ")
        );
    }
    println!(
        "\nmean idle fraction of the validation robots by share parked (0: not injected, warehouse8):"
    );
    for share in std::iter::once(None).chain(SHARES.iter().map(|&s| Some(s))) {
        let at: Vec<&Robot> = validation
            .iter()
            .filter(|x| x.world == "warehouse8" && x.injected == share)
            .collect();
        let mean = |f: fn(&Evidence) -> f64| {
            at.iter().map(|x| f(&x.evidence)).sum::<f64>() / at.len().max(1) as f64
        };
        println!(
            "  {:>4}: {:>3} robots, idle {:.3}, knockout marginal {:+.2}, idling value {:+.2}",
            share.map_or("0".to_string(), |s| s.to_string()),
            at.len(),
            mean(|e| e.idle_fraction),
            mean(|e| e.knockout_marginal),
            mean(|e| e.idle_value)
        );
    }
    let low: Vec<&Robot> = validation
        .iter()
        .filter(|x| x.world == "warehouse8-lowload")
        .collect();
    let idle_low = low
        .iter()
        .filter(|x| old.judges_freeloader(&x.evidence))
        .count();
    let helps = low
        .iter()
        .filter(|x| old.judges_freeloader(&x.evidence) && x.evidence.idle_value >= 0.0)
        .count();
    println!(
        "  lowload pick-or-park: {} robots, {idle_low} idle above 0.3, of which {helps} help the team by idling",
        low.len()
    );
}
