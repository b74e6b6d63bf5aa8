//! Heterogeneous fleets (`[[robots.classes]]`): each robot drives, drains and charges by its
//! own class; classes equal to the fleet's values change nothing; bad classes are refused
//! naming the class.

use crate::common;

use fleetcredit::policy::{ScriptedKind, ScriptedPolicy};
use fleetcredit::rollout::{run_episode, run_episode_with};
use fleetcredit::scenario::Scenario;
use fleetcredit::sim::{RobotId, Statics};
use std::sync::Arc;

/// warehouse8 with `classes` (TOML of `[[robots.classes]]` tables) appended.
fn with_classes(tag: &str, classes: &str) -> Result<Arc<Statics>, String> {
    let dir = common::TempDir::new(&format!("classes-{tag}"));
    let text = common::replaced(
        &common::warehouse8_toml(),
        "replan_after_s = 2.0\n",
        &format!("replan_after_s = 2.0\n{classes}"),
    );
    let path = dir.write("w.toml", &text);
    Scenario::load(path.to_str().unwrap())
        .map(|s| Arc::new(Statics::new(s)))
        .map_err(|e| fleetcredit::error::chain(&e))
}

/// The error a bad class gives.
fn refused(tag: &str, classes: &str) -> String {
    match with_classes(tag, classes) {
        Ok(_) => panic!("{classes} was accepted"),
        Err(e) => e,
    }
}

fn heuristic() -> ScriptedPolicy {
    ScriptedPolicy::new(ScriptedKind::Heuristic, &common::heuristic("warehouse8"))
}

#[test]
fn classes_equal_to_the_fleet_change_nothing() {
    let plain = common::statics("warehouse8");
    let same = with_classes(
        "same",
        "[[robots.classes]]\ncount = 3\nmax_speed_mps = 1.5\n\
         [[robots.classes]]\ncount = 5\nbattery_capacity = 100.0\ndrain_per_m = 0.25\n",
    )
    .unwrap();
    for seed in [1, 2] {
        assert_eq!(
            run_episode(&plain, &heuristic(), seed),
            run_episode(&same, &heuristic(), seed),
            "seed {seed}"
        );
    }
}

#[test]
fn each_robot_drives_drains_and_charges_by_its_class() {
    // Robots 0..4 small, slow and thirsty; 4..8 the fleet's values.
    let statics = with_classes(
        "mixed",
        "[[robots.classes]]\ncount = 4\nmax_speed_mps = 0.5\nbattery_capacity = 40.0\n\
         drain_per_m = 0.75\n[[robots.classes]]\ncount = 4\n",
    )
    .unwrap();
    assert_eq!(statics.class(RobotId::new(0)).capacity, 40.0);
    assert_eq!(statics.class(RobotId::new(7)).capacity, 100.0);
    let mut fastest = [0.0f64; 8];
    let mut last: Option<Vec<(f32, f32)>> = None;
    let dt = statics.config().physics_dt_s;
    let summary = run_episode_with(&statics, &heuristic(), 3, |w| {
        let now: Vec<(f32, f32)> = w.robots().iter().map(|r| r.world_from_robot).collect();
        for r in w.robots() {
            let capacity = w.statics().class(r.id).capacity;
            assert!(
                (0.0..=capacity + 1e-9).contains(&r.battery),
                "robot {} battery {} outside [0, {capacity}]",
                r.id,
                r.battery
            );
        }
        if let Some(before) = &last {
            for (k, (a, b)) in before.iter().zip(&now).enumerate() {
                let v = (((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt() as f64) / dt;
                fastest[k] = fastest[k].max(v);
            }
        }
        last = Some(now);
    });
    // A slow robot can be pushed, but it never drives at a fast robot's speed.
    let slow = fastest[..4].iter().copied().fold(0.0, f64::max);
    let fast = fastest[4..].iter().copied().fold(0.0, f64::max);
    assert!(
        slow < 1.0 && fast > 1.2,
        "top speeds: slow {slow:.2}, fast {fast:.2}"
    );
    // Per metre, the slow class drains three times as much.
    let per_m = |k: usize| summary.robots[k].energy / summary.robots[k].metres.max(1e-9);
    let (thirsty, plain): (f64, f64) = (
        (0..4).map(per_m).sum::<f64>() / 4.0,
        (4..8).map(per_m).sum::<f64>() / 4.0,
    );
    assert!(
        thirsty > 1.5 * plain,
        "energy per metre: {thirsty:.3} vs {plain:.3}"
    );
}

#[test]
fn bad_classes_are_refused_naming_the_class() {
    let err = refused("sum", "[[robots.classes]]\ncount = 3\n");
    assert!(
        err.contains("robots.classes") && err.contains("add up to 3") && err.contains("8"),
        "{err}"
    );
    let err = refused(
        "speed",
        "[[robots.classes]]\ncount = 4\n[[robots.classes]]\ncount = 4\nmax_speed_mps = -1.0\n",
    );
    assert!(
        err.contains("robots.classes.max_speed_mps") && err.contains("class 1"),
        "{err}"
    );
    let err = refused(
        "zero",
        "[[robots.classes]]\ncount = 0\n[[robots.classes]]\ncount = 8\n",
    );
    assert!(
        err.contains("class 0") && err.contains("at least 1"),
        "{err}"
    );
    let err = refused("key", "[[robots.classes]]\ncount = 8\nspeed = 2.0\n");
    assert!(err.contains("speed"), "{err}");
}
