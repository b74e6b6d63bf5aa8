//! Same scenario and seed, same result; a cloned world is a faithful branch.

mod common;

use fleetcredit::env::{MultiAgentEnv, WarehouseEnv};
use fleetcredit::policy::{FleetPolicy, ScriptedKind, ScriptedPolicy};

#[test]
fn same_seed_gives_an_identical_report_and_other_seeds_differ() {
    let dir = common::TempDir::new("determinism");
    let report = |seed: &str, name: &str| {
        let path = dir.path().join(name);
        let out = common::fleetcredit(&[
            "--scenario",
            "warehouse8",
            "--policy",
            "random",
            "--seed",
            seed,
            "--episodes",
            "2",
            "--json",
            path.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{}", common::stderr(&out));
        (common::stdout(&out), std::fs::read_to_string(path).unwrap())
    };
    let a = report("7", "a.json");
    let b = report("7", "b.json");
    let c = report("8", "c.json");
    assert_eq!(a, b, "same seed, different report");
    assert_ne!(a.1, c.1, "different seeds gave the same report");
}

#[test]
fn a_cloned_world_stepped_with_the_same_actions_stays_identical() {
    let statics = common::statics("warehouse8");
    let mut env = WarehouseEnv::new(statics, 3);
    let policy = ScriptedPolicy::new(ScriptedKind::Random);
    let mut actions = Vec::new();
    let mut events = Vec::new();
    // Branch mid-episode, with robots in motion and contacts warm.
    let mut step = 0;
    for _ in 0..60 {
        policy.act(&env, step, 9, &mut actions);
        step += 1;
        env.step(&actions, &mut events).unwrap();
    }
    events.clear();
    let mut branch = env.clone();
    let mut branch_events = Vec::new();
    let mut compared = 0;
    while !env.is_done() {
        policy.act(&env, step, 9, &mut actions);
        step += 1;
        let a = env.step(&actions, &mut events).unwrap();
        let b = branch.step(&actions, &mut branch_events).unwrap();
        assert_eq!(a, b);
        assert_eq!(env.world().robots, branch.world().robots, "robots diverged");
        assert_eq!(env.world().orders, branch.world().orders, "orders diverged");
        compared += 1;
    }
    assert_eq!(events, branch_events);
    assert!(compared > 200);
}
