//! `fleetcredit fidelity` as a user runs it: the table, its outputs, and its refusals.

use crate::common;

use common::{TempDir, fails, fleetcredit, stderr, stdout};

#[test]
fn fidelity_prints_its_table_and_writes_json_csv_svg() {
    let dir = TempDir::new("fidelity");
    let (json, csv, svg) = (
        dir.path().join("f.json"),
        dir.path().join("f.csv"),
        dir.path().join("f.svg"),
    );
    let out = fleetcredit(&[
        "fidelity",
        "--scenario",
        "warehouse2",
        "--credit",
        "shared,difference",
        "--budgets",
        "4",
        "--seeds",
        "1..=2",
        "--decisions",
        "12",
        "--every",
        "1",
        // A training horizon shorter than the episode: the truths at it are measured beside
        // the reference to the episode's end.
        "--set",
        "training.difference_horizon_s=30",
        "--json",
        json.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let table = stdout(&out);
    for line in [
        "fidelity on warehouse2 v2: 2 training seed(s) 1..=2",
        "horizon bias",
        "does fidelity predict freeloaders?",
        "chance 50%",
        "the ceiling: the truths against each other",
        "<- difference@H",
    ] {
        assert!(table.contains(line), "missing {line:?} in\n{table}");
    }
    // Trained at 30 s, the difference reward is not its own yardstick to the episode's end.
    let difference_row = table
        .lines()
        .find(|l| l.trim_start().starts_with("difference     difference"))
        .expect("a difference row");
    assert!(!difference_row.contains("(own)"), "{difference_row}");
    // Shared gives every chooser one number: its concordance is chance exactly.
    let shared_row = table
        .lines()
        .find(|l| l.trim_start().starts_with("shared     difference"))
        .expect("a shared row");
    assert!(shared_row.contains("50% [50, 50]"), "{shared_row}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(
        v["runs"].as_array().unwrap().len(),
        4,
        "2 seeds x 2 modules"
    );
    assert_eq!(v["partial"], false);
    let run = &v["runs"][0];
    assert_eq!(run["module"], "shared");
    assert_eq!(run["fidelity"].as_array().unwrap().len(), 3, "three truths");
    assert!(
        run["curve"].as_array().unwrap().len() >= 2,
        "measured during training"
    );
    let csv = std::fs::read_to_string(&csv).unwrap();
    assert!(csv.starts_with("module,seed,stage,episodes,truth,"));
    assert!(
        csv.lines()
            .any(|l| l.starts_with("difference,2,final,4,difference,"))
    );
    let svg = std::fs::read_to_string(&svg).unwrap();
    assert!(svg.contains("<svg") && svg.contains("agreement with the aristocrat ground truth"));
}

#[test]
fn fidelity_refuses_a_seed_range_with_no_seed_and_names_the_flag() {
    let err = fails(&["fidelity", "--scenario", "warehouse2", "--seeds", "5..5"]);
    assert!(
        err.contains("--seeds") && err.contains("holds no seed"),
        "{err}"
    );
    let err = fails(&["fidelity", "--scenario", "warehouse2", "--seeds", "1..x"]);
    assert!(err.contains("'x' is not a seed"), "{err}");
    let err = fails(&["fidelity", "--scenario", "warehouse2", "--budgets", "2,4"]);
    assert!(
        common::error_starts(&err, "--budgets") && err.contains("takes one budget"),
        "{err}"
    );
}

#[test]
fn fidelity_measures_stored_fleets_and_names_a_missing_one() {
    let dir = TempDir::new("fidelity-stored");
    let fleets = dir.path().join("fleets");
    let saved = fleetcredit(&[
        "--scenario",
        "warehouse2",
        "--credit",
        "coma",
        "--budgets",
        "4",
        "--save-policy",
        fleets.to_str().unwrap(),
    ]);
    assert!(saved.status.success(), "{}", stderr(&saved));
    let out = fleetcredit(&[
        "fidelity",
        "--scenario",
        "warehouse2",
        "--credit",
        "coma",
        "--budgets",
        "4",
        "--decisions",
        "8",
        "--load-policy",
        fleets.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stdout(&out).contains("stored fleets: actors as stored"));
    let err = fails(&[
        "fidelity",
        "--scenario",
        "warehouse2",
        "--credit",
        "shapley",
        "--load-policy",
        fleets.to_str().unwrap(),
    ]);
    assert!(err.contains("shapley.json"), "{err}");
}
