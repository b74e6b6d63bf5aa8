//! Same scenario and seed, same result; a cloned world is a faithful branch.

use crate::common;

use fleetcredit::env::{MultiAgentEnv, Transition, WarehouseEnv};
use fleetcredit::policy::{Decision, ScriptedKind, ScriptedPolicy};
use fleetcredit::rollout::{Observer, Rollout};
use fleetcredit::sim::Event;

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

/// Steps a clone of the world beside the episode loop with the same joint actions and
/// checks it stays identical.
struct Twin {
    branch: WarehouseEnv,
    events: Vec<Event>,
    compared: usize,
}

impl Observer<WarehouseEnv> for Twin {
    fn after_step(&mut self, env: &WarehouseEnv, d: &Decision, t: &Transition, events: &[Event]) {
        self.events.clear();
        let b = self.branch.step(&d.actions, &mut self.events).unwrap();
        assert_eq!(*t, b);
        assert_eq!(
            env.world().robots(),
            self.branch.world().robots(),
            "robots diverged"
        );
        assert_eq!(
            env.world().orders(),
            self.branch.world().orders(),
            "orders diverged"
        );
        assert_eq!(events, &self.events[..], "events diverged");
        self.compared += 1;
    }
}

#[test]
fn a_cloned_world_stepped_with_the_same_actions_stays_identical() {
    let statics = common::statics("warehouse8");
    let mut env = WarehouseEnv::new(statics, 3);
    let policy = ScriptedPolicy::new(ScriptedKind::Random, &common::heuristic("warehouse8"));
    // Branch mid-episode, with robots in motion and contacts warm.
    Rollout::new(&policy, 9).horizon(60).run(&mut env, &mut ());
    let mut twin = Twin {
        branch: env.clone(),
        events: Vec::new(),
        compared: 0,
    };
    Rollout::new(&policy, 9)
        .from_step(60)
        .run(&mut env, &mut twin);
    assert!(env.is_done() && twin.compared > 200);
}

#[test]
fn the_fields_baselines_train_the_same_fleets_on_one_thread_and_on_two() {
    // Replay sampling, PPO epochs, the mixer and learned Shapley credit: the same seed gives the
    // same fleets whatever the thread count.
    let dir = common::TempDir::new("determinism-baselines");
    let run = |threads: &str| {
        let path = dir.path().join(format!("{threads}.json"));
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_fleetcredit"))
            .args([
                "--scenario",
                "warehouse2",
                "--credit",
                "mappo,ippo,vdn,qmix,shapley-q",
                "--budgets",
                "4",
                "--eval-episodes",
                "1",
                "--json",
                path.to_str().unwrap(),
            ])
            .env("RAYON_NUM_THREADS", threads)
            .current_dir(common::checkout())
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", common::stderr(&out));
        let mut report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        for f in report["fleets"].as_array_mut().unwrap() {
            f["train_seconds"] = serde_json::Value::Null;
        }
        report
    };
    assert_eq!(run("1"), run("2"));
}
