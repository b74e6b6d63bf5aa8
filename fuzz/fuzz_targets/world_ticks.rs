//! Any map, fleet size and seed: parse, build the world, and run a random fleet for a few
//! decisions; batteries stay in range and orders are conserved at every tick.
#![no_main]

use fleetcredit::env::WarehouseEnv;
use fleetcredit::experiment::HeuristicConfig;
use fleetcredit::policy::{ScriptedKind, ScriptedPolicy};
use fleetcredit::rollout::{Observer, Rollout};
use fleetcredit::scenario::{Scenario, ScenarioConfig, parse_toml};
use fleetcredit::sim::Statics;
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use std::sync::Arc;

const SCENARIO: &str = include_str!("../../scenarios/warehouse8.toml");

struct Invariants;

impl Observer<WarehouseEnv> for Invariants {
    fn after_tick(&mut self, env: &WarehouseEnv) {
        let w = env.world();
        for r in w.robots() {
            assert!((0.0..=w.config().battery.capacity).contains(&r.battery));
            assert!(r.world_from_robot.0.is_finite() && r.world_from_robot.1.is_finite());
        }
        let c = w.orders().counts();
        assert_eq!(c.created, c.pending + c.in_progress + c.completed);
    }
}

fuzz_target!(|data: &[u8]| {
    let [robots, seed, rest @ ..] = data else {
        return;
    };
    let Ok(map) = std::str::from_utf8(rest) else {
        return;
    };
    let path = Path::new("fuzz.toml");
    let mut config: ScenarioConfig = parse_toml(SCENARIO, path).expect("warehouse8 parses");
    config.robots.count = 1 + *robots as usize % 4;
    config.orders.max_pending = 1;
    config.orders.initial_pending = 0;
    let Ok(scenario) = Scenario::from_config_and_layout(config, map, path) else {
        return;
    };
    let statics = Arc::new(Statics::new(scenario));
    let mut env = WarehouseEnv::new(statics, *seed as u64);
    let policy = ScriptedPolicy::new(ScriptedKind::Random, &HeuristicConfig::default());
    Rollout::new(&policy, *seed as u64)
        .horizon(5)
        .run(&mut env, &mut Invariants);
});
