//! `fleetcredit bench`, as a user runs it: the table, the JSON figures, and a bad output path.

use crate::common;

use common::{TempDir, fails, fleetcredit, stderr, stdout};

#[test]
fn bench_prints_and_writes_every_figure() {
    let dir = TempDir::new("bench");
    let json = dir.path().join("bench.json");
    let out = fleetcredit(&[
        "bench",
        "--scenario",
        "warehouse2",
        "--repeats",
        "1",
        "--credit",
        "shared,difference",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let table = stdout(&out);
    for line in [
        "physics steps / s",
        "parallel speed-up",
        "one training iteration,     shared",
        "training run (40 episodes), difference",
        "x shared)",
        "decisions per decision played",
    ] {
        assert!(table.contains(line), "missing {line:?} in\n{table}");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for key in [
        "physics_steps_per_sec_1t",
        "physics_steps_per_sec_all",
        "realtime_factor_1t",
        "parallel_speedup",
    ] {
        let x = v[key]
            .as_f64()
            .unwrap_or_else(|| panic!("{key} is a number"));
        assert!(x.is_finite() && x > 0.0, "{key} = {x}");
    }
    assert!(v["threads"].as_u64().unwrap() >= 1);
    let runs = v["train_run_seconds"].as_array().unwrap();
    let names: Vec<&str> = runs.iter().map(|r| r[0].as_str().unwrap()).collect();
    assert_eq!(names, ["shared", "difference"]);
    let resimulation = v["resimulation"].as_array().unwrap();
    assert_eq!(resimulation.len(), 1, "only difference re-simulates");
    assert_eq!(resimulation[0]["module"], "difference");
    for key in ["branches_per_decision", "decisions_per_decision"] {
        let x = resimulation[0][key].as_f64().unwrap();
        assert!(x.is_finite() && x > 0.0, "{key} = {x}");
    }
}

#[test]
fn bench_refuses_an_unwritable_json_path_before_measuring() {
    let err = fails(&[
        "bench",
        "--scenario",
        "warehouse2",
        "--json",
        "/nonexistent-dir/bench.json",
    ]);
    assert!(err.contains("/nonexistent-dir/bench.json"), "{err}");
}

#[test]
fn bench_refuses_the_flags_of_evaluation_and_a_second_budget() {
    for (flag, value) in [
        ("--seeds", "1..=2"),
        ("--eval-seed", "3"),
        ("--eval-episodes", "2"),
    ] {
        let err = fails(&["bench", "--scenario", "warehouse2", flag, value]);
        assert!(
            err.contains(flag) && err.contains("bench measures speed"),
            "{flag}: {err}"
        );
    }
    let err = fails(&["bench", "--scenario", "warehouse2", "--budgets", "2,4"]);
    assert!(err.contains("takes one budget"), "{err}");
}
