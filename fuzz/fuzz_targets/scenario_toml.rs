//! Any text as a scenario file (every kind) or a warehouse experiment file: a clean error or
//! a checked value, never a panic. Warehouse scenarios are checked against warehouse8's
//! layout.
#![no_main]

use fleetcredit::experiment::ExperimentConfig;
use fleetcredit::scenario::{EffortConfig, ScalingConfig, Scenario, ScenarioConfig, parse_toml};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

const LAYOUT: &str = include_str!("../../assets/layouts/warehouse8.txt");

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz.toml");
    if let Ok(config) = parse_toml::<ScenarioConfig>(text, path) {
        let _ = Scenario::from_config_and_layout(config, LAYOUT, path).map(|s| s.to_string_check());
    }
    let _ = EffortConfig::from_toml(text, path);
    let _ = ScalingConfig::from_toml(text, path);
    if let Ok(experiment) = parse_toml::<ExperimentConfig>(text, path) {
        let _ = experiment
            .validate()
            .map_err(|v| v.in_file(path).to_string());
    }
});

/// Touches every error message and the loaded scenario's derived figures.
trait Check {
    fn to_string_check(&self) -> usize;
}

impl Check for Scenario {
    fn to_string_check(&self) -> usize {
        let statics = fleetcredit::sim::Statics::new(self.clone());
        statics.episode_ticks as usize + statics.ticks_per_decision as usize
    }
}
