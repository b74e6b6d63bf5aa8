//! Any file as a stored warehouse2 fleet: a clean error, or a fleet whose every robot has
//! finite probabilities summing to 1 on any observation in [0, 1]^obs_dim and that runs an
//! episode's first decisions; reading never changes the file.
#![no_main]

use fleetcredit::env::{MultiAgentEnv, WarehouseEnv};
use fleetcredit::policy::store::PolicyFile;
use fleetcredit::rollout::Rollout;
use fleetcredit::scenario::{CreditKind, Scenario, ScenarioConfig, parse_toml};
use fleetcredit::sim::Statics;
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use std::sync::{Arc, OnceLock};

const SCENARIO: &str = include_str!("../../scenarios/warehouse2.toml");
const LAYOUT: &str = include_str!("../../assets/layouts/warehouse2.txt");

fn statics() -> Arc<Statics> {
    static STATICS: OnceLock<Arc<Statics>> = OnceLock::new();
    STATICS
        .get_or_init(|| {
            let path = Path::new("warehouse2.toml");
            let config: ScenarioConfig = parse_toml(SCENARIO, path).expect("warehouse2 parses");
            let scenario =
                Scenario::from_config_and_layout(config, LAYOUT, path).expect("warehouse2 builds");
            Arc::new(Statics::new(scenario))
        })
        .clone()
}

fuzz_target!(|data: &[u8]| {
    let path = std::env::temp_dir().join(format!("fleetcredit-fuzz-{}.json", std::process::id()));
    std::fs::write(&path, data).expect("a temporary file");
    let mut env = WarehouseEnv::new(statics(), 7);
    let read = PolicyFile::read(&path, CreditKind::Coma, "warehouse2", &env);
    assert_eq!(
        std::fs::read(&path).expect("still there"),
        data,
        "reading keeps the file"
    );
    let _ = std::fs::remove_file(&path);
    let Ok(file) = read else {
        return;
    };
    // Observations in the box, from the input's bytes: every corner-free point the bytes
    // spell, and the extremes.
    let d = env.obs_dim();
    let mut observations = vec![vec![0.0f32; d], vec![1.0f32; d]];
    observations.extend(data.chunks(d).map(|c| {
        (0..d)
            .map(|i| c.get(i).map_or(0.5, |b| *b as f32 / 255.0))
            .collect()
    }));
    let (mut logits, mut probs) = (Vec::new(), vec![0.0f32; env.n_actions()]);
    for agent in 0..env.n_agents() {
        let mask = env.available_actions(agent);
        for obs in observations.iter().take(64) {
            file.fleet
                .actor(agent)
                .probs(obs, mask, &mut logits, &mut probs);
            assert!(
                probs.iter().all(|p| p.is_finite() && *p >= 0.0),
                "{probs:?}"
            );
            let sum: f32 = probs.iter().sum();
            assert!((sum - 1.0).abs() < 1e-3, "probabilities sum to {sum}");
        }
    }
    Rollout::new(&file.fleet, 7)
        .horizon(5)
        .run(&mut env, &mut ());
});
