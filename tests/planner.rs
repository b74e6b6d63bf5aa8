//! The reference fleets: the planner is deterministic per seed on any thread count, and never
//! worse than the policy it plans over; the constant policy picks whenever it may.

use crate::common;

use fleetcredit::env::{MultiAgentEnv, WarehouseAction, WarehouseEnv};
use fleetcredit::plan::Planner;
use fleetcredit::policy::{Decision, FleetPolicy, ScriptedKind, ScriptedPolicy};
use fleetcredit::rollout::run_episode;

/// The tuning seeds of the reference checks (the evaluation seeds of reports start at 1000).
const TUNING_SEEDS: [u64; 3] = [1, 2, 3];

fn scripted(kind: ScriptedKind) -> ScriptedPolicy {
    ScriptedPolicy::new(kind, &common::heuristic("warehouse2"))
}

#[test]
fn the_planner_is_never_worse_than_its_base_and_deterministic_on_any_thread_count() {
    let statics = common::statics("warehouse2");
    for base in [ScriptedKind::Heuristic, ScriptedKind::AlwaysPick] {
        let planner = Planner::new(scripted(base));
        for seed in TUNING_SEEDS {
            let base_return = run_episode(&statics, &scripted(base), seed).team_return;
            let planned = run_episode(&statics, &planner, seed);
            assert!(
                planned.team_return >= base_return - 1e-9,
                "{base:?}, seed {seed}: planner {} < base {base_return}",
                planned.team_return
            );
            let one_thread = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .unwrap()
                .install(|| run_episode(&statics, &Planner::new(scripted(base)), seed));
            assert_eq!(
                one_thread, planned,
                "{base:?}, seed {seed}: thread count matters"
            );
        }
        assert!(planner.cost().branches() > 0 && planner.cost().decisions() > 0);
    }
}

#[test]
fn the_planner_improves_on_its_base_somewhere() {
    // A planner that only ever returns its base's actions passes the test above; this one
    // it does not: on the tuning seeds the planner beats the heuristic at least once.
    let statics = common::statics("warehouse2");
    let planner = Planner::new(scripted(ScriptedKind::Heuristic));
    let better = TUNING_SEEDS.iter().any(|&seed| {
        run_episode(&statics, &planner, seed).team_return
            > run_episode(&statics, &scripted(ScriptedKind::Heuristic), seed).team_return + 0.5
    });
    assert!(
        better,
        "the planner never beat the heuristic by half an order"
    );
}

#[test]
fn always_pick_picks_whenever_pick_is_offered_else_charges() {
    let statics = common::statics("warehouse8");
    let env = WarehouseEnv::new(statics, 4);
    let policy = scripted(ScriptedKind::AlwaysPick);
    let mut decision = Decision::new(&env, 0, false);
    decision.begin(&env, 0);
    policy.act(&env, &mut decision);
    for (agent, (&mask, &action)) in decision.masks.iter().zip(&decision.actions).enumerate() {
        let expected = if !mask.is_choice() {
            mask.iter().next().unwrap()
        } else if mask.contains(WarehouseAction::Pick as usize) {
            WarehouseAction::Pick as usize
        } else {
            WarehouseAction::Charge as usize
        };
        assert_eq!(
            action,
            expected,
            "robot {agent}: {}",
            env.action_name(action)
        );
    }
    assert!(
        decision.actions.contains(&(WarehouseAction::Pick as usize)),
        "no robot picked at the first decision"
    );
}

#[test]
fn the_main_job_lists_the_reference_fleets_the_experiment_names() {
    let out = common::fleetcredit(&[
        "--scenario",
        "warehouse2",
        "--credit",
        "shared",
        "--budgets",
        "2",
        "--eval-episodes",
        "1",
        "--set",
        r#"references=["always-pick","planner"]"#,
    ]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let text = common::stdout(&out);
    let rows: Vec<&str> = text
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    let at = |name: &str| {
        rows.iter()
            .position(|r| *r == name)
            .unwrap_or_else(|| panic!("no {name} row: {text}"))
    };
    assert!(
        at("heuristic") < at("always-pick") && at("always-pick") < at("planner"),
        "{text}"
    );
    assert!(at("planner") < at("shared"), "{text}");
    assert!(
        text.contains("planner: ") && text.contains("per decision played"),
        "{text}"
    );
    let err = common::fails(&["--set", r#"references=["heuristic"]"#]);
    assert!(
        err.contains("references") && err.contains("first anyway"),
        "{err}"
    );
    let err = common::fails(&["--set", r#"references=["oracle"]"#]);
    assert!(
        err.contains("oracle") && err.contains("always-pick"),
        "{err}"
    );
}

/// The margin a regime's scenario file states: "reference margin: ... by at least X".
fn stated_margin(name: &str) -> f64 {
    let path = common::checkout().join(format!("scenarios/{name}.toml"));
    let text = std::fs::read_to_string(path).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("# reference margin:"))
        .unwrap_or_else(|| panic!("{name} states no reference margin"));
    let after = line.split("by at least ").nth(1).expect("a margin");
    after
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .expect("a number")
}

#[test]
fn in_each_regime_the_planner_beats_the_best_constant_by_the_margin_its_file_states() {
    use rayon::prelude::*;
    let regimes = [
        "warehouse8-lowload",
        "warehouse8-battery",
        "warehouse8-rush",
        "warehouse8-mixed",
    ];
    // Two of the three tuning seeds the margins were measured on.
    let jobs: Vec<(&str, u64)> = regimes
        .iter()
        .flat_map(|&r| [1u64, 2].map(move |s| (r, s)))
        .collect();
    let gaps: Vec<(&str, u64, f64, f64)> = jobs
        .par_iter()
        .map(|&(name, seed)| {
            let statics = common::statics(name);
            let heuristic = common::heuristic(name);
            let constant = [
                ScriptedKind::AlwaysPick,
                ScriptedKind::PickOrPark,
                ScriptedKind::Random,
            ]
            .map(|k| run_episode(&statics, &ScriptedPolicy::new(k, &heuristic), seed).team_return)
            .into_iter()
            .fold(f64::NEG_INFINITY, f64::max);
            let planner = Planner::new(ScriptedPolicy::new(ScriptedKind::Heuristic, &heuristic));
            let planned = run_episode(&statics, &planner, seed).team_return;
            (name, seed, planned, constant)
        })
        .collect();
    for (name, seed, planned, constant) in gaps {
        let margin = stated_margin(name);
        assert!(margin > 0.0, "{name}: margin {margin}");
        assert!(
            planned - constant >= margin,
            "{name}, seed {seed}: planner {planned:.2}, best constant {constant:.2}, stated margin {margin}"
        );
    }
}
