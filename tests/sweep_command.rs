//! `fleetcredit sweep` with seed ranges, statistics and the idle-fraction figure, as a user
//! runs it.

mod common;

use common::{TempDir, fails, fleetcredit, stderr, stdout};

#[test]
fn a_sweep_on_a_seed_range_prints_intervals_and_p_values_against_shared() {
    let dir = TempDir::new("sweep-stats");
    let (summary, idle) = (dir.path().join("summary.csv"), dir.path().join("idle.svg"));
    let out = fleetcredit(&[
        "sweep",
        "--scenario",
        "warehouse2",
        "--credit",
        "shared,difference",
        "--budgets",
        "2",
        "--seeds",
        "3..6",
        "--eval-seed",
        "7",
        "--summary",
        summary.to_str().unwrap(),
        "--idle-svg",
        idle.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(
        text.contains("training seeds 3..6, evaluation seeds 7..11"),
        "{text}"
    );
    assert!(
        text.contains("one-sided permutation test against shared"),
        "{text}"
    );
    let summary = std::fs::read_to_string(&summary).unwrap();
    let rows: Vec<Vec<&str>> = summary.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows[0][6], "p_fewer_freeloaders");
    assert_eq!(rows.len(), 3, "{summary}");
    assert_eq!(
        (rows[1][0], rows[1][2]),
        ("shared", "3"),
        "three seeds a cell"
    );
    assert_eq!(rows[1][6], "", "no p-value of shared against itself");
    let p: f64 = rows[2][6].parse().expect("a p-value for difference");
    assert!((0.0..=1.0).contains(&p), "{p}");
    let (mean, low, high): (f64, f64, f64) = (
        rows[2][3].parse().unwrap(),
        rows[2][4].parse().unwrap(),
        rows[2][5].parse().unwrap(),
    );
    assert!(low <= mean && mean <= high, "{low} {mean} {high}");
    let idle = std::fs::read_to_string(&idle).unwrap();
    assert!(idle.contains("<svg") && idle.contains("idle fraction"));
}

#[test]
fn a_sweep_refuses_an_empty_seed_range() {
    let err = fails(&["sweep", "--budgets", "2", "--seeds", "0"]);
    assert!(
        err.contains("--seeds") && err.contains("holds no seed"),
        "{err}"
    );
}
