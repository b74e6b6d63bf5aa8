//! Property tests over random small layouts and random scenario values: whatever the input,
//! loading it is a clean error or a world whose invariants hold while a random fleet works in
//! it. Nothing panics, and every run ends within its bounds.

use crate::common;

use fleetcredit::env::{MultiAgentEnv, WarehouseEnv};
use fleetcredit::policy::{Decision, ScriptedKind, ScriptedPolicy};
use fleetcredit::rollout::{Observer, Rollout};
use fleetcredit::scenario::{Scenario, ScenarioConfig, parse_toml};
use fleetcredit::sim::Statics;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::sync::Arc;

/// warehouse8's values with a short episode, so each case runs in milliseconds.
fn base_config() -> ScenarioConfig {
    let text = common::warehouse8_toml().replace("episode_s = 300.0", "episode_s = 20.0");
    parse_toml(&text, Path::new("scenario.toml")).expect("warehouse8 parses")
}

/// A random map of 1-6 lines of 2-11 cells over the whole legend (and a stray character now
/// and then).
fn random_map(rng: &mut ChaCha8Rng) -> String {
    const CELLS: [char; 14] = [
        '#', '.', '.', '.', '.', 'R', 'P', 'P', '=', 'D', 'C', 'S', 'S', 'x',
    ];
    let (rows, cols) = (rng.random_range(1..7), rng.random_range(2..12));
    (0..rows)
        .map(|_| {
            (0..cols)
                .map(|_| CELLS[rng.random_range(0..CELLS.len())])
                .collect::<String>()
                + "\n"
        })
        .collect()
}

/// One of `values`, at random.
fn pick<T: Copy>(rng: &mut ChaCha8Rng, values: &[T]) -> T {
    values[rng.random_range(0..values.len())]
}

/// Checks the world after every tick: batteries in range, orders conserved, robots on the
/// map and at finite positions.
struct Invariants {
    ticks: usize,
}

impl Observer<WarehouseEnv> for Invariants {
    /// Every observation lies in [0, 1] (what the stored-fleet check relies on).
    fn before_decision(&mut self, env: &WarehouseEnv, _decision: &Decision) {
        let mut obs = vec![0.0; env.obs_dim()];
        for agent in 0..env.n_agents() {
            env.observe(agent, &mut obs);
            assert!(
                obs.iter().all(|v| (0.0..=1.0).contains(v)),
                "robot {agent} observes {obs:?}"
            );
        }
    }

    fn after_tick(&mut self, env: &WarehouseEnv) {
        let w = env.world();
        let layout = &w.statics().scenario.layout;
        for r in w.robots() {
            assert!(
                (0.0..=w.statics().class(r.id).capacity).contains(&r.battery),
                "battery {}",
                r.battery
            );
            let (x, y) = r.world_from_robot;
            assert!(x.is_finite() && y.is_finite());
            assert!(
                (-1.0..=layout.width as f32 + 1.0).contains(&x)
                    && (-1.0..=layout.height as f32 + 1.0).contains(&y),
                "robot {} at ({x}, {y}) left the map",
                r.id
            );
        }
        let c = w.orders().counts();
        assert_eq!(c.created, c.pending + c.in_progress + c.completed);
        self.ticks += 1;
    }
}

/// Loads `config` on `map` and, if it loads, runs a random fleet for one episode; returns
/// whether it loaded.
fn load_and_run(config: ScenarioConfig, map: &str) -> bool {
    let scenario = match Scenario::from_config_and_layout(config, map, Path::new("s.toml")) {
        Ok(s) => s,
        Err(e) => {
            // A clean error names where the problem is.
            let text = e.to_string();
            assert!(text.contains("s.toml") || text.contains("map"), "{text}");
            return false;
        }
    };
    let statics = Arc::new(Statics::new(scenario));
    let limit = statics.episode_ticks as usize;
    let mut env = WarehouseEnv::new(Arc::clone(&statics), 7);
    let mut check = Invariants { ticks: 0 };
    let policy = ScriptedPolicy::new(
        ScriptedKind::Random,
        &fleetcredit::experiment::HeuristicConfig::default(),
    );
    Rollout::new(&policy, 7).run(&mut env, &mut check);
    assert_eq!(
        check.ticks, limit,
        "the episode ran to its end and no further"
    );
    true
}

// The cases are drawn from fixed seeds, so a failure names the case that reproduces it.
// (proptest would turn on regex-syntax's default features and make the test build recompile
// arrow and rerun; these loops need no dependency.)

#[test]
fn any_small_map_loads_cleanly_or_runs() {
    let mut loaded = 0;
    for case in 0..400u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(case);
        let map = random_map(&mut rng);
        let mut config = base_config();
        config.layout = "map.txt".into();
        config.robots.count = rng.random_range(1..4);
        config.orders.max_pending = 1;
        config.orders.initial_pending = 0;
        loaded += load_and_run(config, &map) as usize;
    }
    assert!(
        loaded > 10,
        "only {loaded} random maps loaded: the property saw too few worlds"
    );
}

#[test]
fn any_values_load_cleanly_or_run() {
    let map =
        std::fs::read_to_string(common::checkout().join("assets/layouts/warehouse2.txt")).unwrap();
    let mut loaded = 0;
    for case in 0..200u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(1_000 + case);
        let mut config = base_config();
        config.robots.count = 2;
        config.decision_interval_s = 1.0;
        // Each value is one a scenario may hold (the bounds included) four times in five,
        // else one it may not.
        let mut draw = |ok: &[f64], bad: &[f64]| {
            let nasty = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0];
            match rng.random_range(0..5) {
                0 if rng.random::<bool>() => pick(&mut rng, bad),
                0 => pick(&mut rng, &nasty),
                _ => pick(&mut rng, ok),
            }
        };
        config.robots.max_speed_mps = draw(&[1e-9, 0.5, 1.5, 19.9, 20.0], &[0.0, 21.0, 1e30]);
        config.physics_dt_s = draw(&[1e-3, 0.05, 0.1, 0.25], &[0.0, 1e-5, 0.3]);
        config.orders.arrival_rate_per_s = draw(&[0.0, 0.35, 5.0, 1000.0], &[1e9, 1e17]);
        config.reward.order_value = draw(&[0.0, 1.0, 1e6], &[1e7, 1.7e308]);
        config.battery.capacity = draw(&[1.0, 100.0, 1e6], &[0.0, 1e300]);
        config.episode_s = draw(&[1.0, 20.0], &[0.0, 65536.0, 1e300]);
        let pending = pick(&mut rng, &[0usize, 1, 2, 3, 3, 3, 20, 21, usize::MAX]);
        config.orders.max_pending = pending.max(1);
        config.orders.initial_pending = pending;
        loaded += load_and_run(config, &map) as usize;
    }
    assert!(loaded > 10, "only {loaded} cases loaded");
}

/// Random overrides (real and made-up dotted keys, values of every TOML type, some out of
/// range) on warehouse8 and its experiment: each load is a clean error naming the override's
/// key, or an experiment whose value at that key (in the world or in `[training]`) is the
/// override's. Nothing panics.
#[test]
fn any_overrides_load_cleanly_or_take_effect() {
    use fleetcredit::experiment::{Request, load_warehouse};
    use fleetcredit::scenario::Override;
    const KEYS: [&str; 12] = [
        "episode_s",
        "decision_interval_s",
        "robots.count",
        "robots.max_speed_mps",
        "orders.arrival_rate_per_s",
        "orders.max_pending",
        "battery.capacity",
        "training.gamma",
        "training.episodes",
        "no_such_key",
        "orders.no_such_key",
        "episode_s.deeper",
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut loaded, mut refused) = (0, 0);
    for _ in 0..300 {
        let key = KEYS[rng.random_range(0..KEYS.len())];
        let value = match rng.random_range(0..6) {
            0 => toml::Value::Integer(rng.random_range(-5..40)),
            1 => toml::Value::Float(rng.random_range(-1.0..600.0)),
            2 => toml::Value::Float(f64::NAN),
            3 => toml::Value::Boolean(rng.random()),
            4 => toml::Value::String("fast".into()),
            _ => toml::Value::Array(vec![toml::Value::Integer(1)]),
        };
        let o = [Override::new(key, value.clone())];
        let request = Request {
            scenario: "warehouse8",
            experiment: None,
            overrides: &o,
        };
        match load_warehouse(&request) {
            Ok(e) => {
                loaded += 1;
                let mut table =
                    toml::Value::try_from(&e.scenario.config).expect("a config serialises");
                let training = toml::Value::try_from(&e.training).expect("settings serialise");
                table
                    .as_table_mut()
                    .unwrap()
                    .insert("training".into(), training);
                let mut at = &table;
                for part in key.split('.') {
                    at = &at[part];
                }
                let same = match (at, &value) {
                    (toml::Value::Float(a), toml::Value::Integer(b)) => *a == *b as f64,
                    (a, b) => a == b,
                };
                assert!(same, "{key} = {value} loaded as {at}");
            }
            Err(e) => {
                refused += 1;
                let text = e.to_string();
                let first = key.split('.').next().unwrap();
                assert!(
                    text.contains(first),
                    "the error for {key} = {value} names no key: {text}"
                );
            }
        }
    }
    assert!(
        loaded > 20 && refused > 20,
        "{loaded} loaded, {refused} refused"
    );
}
