//! `fleetcredit sweep` with seed ranges, statistics and the idle-fraction figure, as a user
//! runs it.

use crate::common;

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
        text.contains("scenario warehouse2 v2, training seeds 3..=5, evaluation seeds 7..11"),
        "{text}"
    );
    assert!(
        text.contains(
            "one-sided permutation test against shared at the same budget, Holm-Bonferroni adjusted"
        ),
        "{text}"
    );
    let summary = std::fs::read_to_string(&summary).unwrap();
    let rows: Vec<Vec<&str>> = summary.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows[0][6], "seeds_with_freeloaders");
    assert_eq!(rows[0][9], "p_fewer_freeloaders_holm");
    assert_eq!(rows.len(), 3, "{summary}");
    assert_eq!(
        (rows[1][0], rows[1][2]),
        ("shared", "3"),
        "three seeds a cell"
    );
    assert_eq!(rows[1][9], "", "no p-value of shared against itself");
    let p: f64 = rows[2][9].parse().expect("a p-value for difference");
    assert!((0.0..=1.0).contains(&p), "{p}");
    // The share of seeds with a freeloader, with its exact interval.
    let (with, low, high): (usize, f64, f64) = (
        rows[2][6].parse().unwrap(),
        rows[2][7].parse().unwrap(),
        rows[2][8].parse().unwrap(),
    );
    assert!(
        with <= 3
            && 0.0 <= low
            && low <= with as f64 / 3.0
            && with as f64 / 3.0 <= high
            && high <= 1.0
    );
    assert!(
        high > 0.0,
        "an exact interval is never zero-width at 0 of 3"
    );
    let (mean, low, high): (f64, f64, f64) = (
        rows[2][3].parse().unwrap(),
        rows[2][4].parse().unwrap(),
        rows[2][5].parse().unwrap(),
    );
    assert!(low <= mean && mean <= high, "{low} {mean} {high}");
    let idle = std::fs::read_to_string(&idle).unwrap();
    assert!(idle.contains("<svg") && idle.contains("idle fraction"));
    assert!(text.contains("time to a good fleet"), "{text}");
    assert!(text.contains("played + re-simulated"), "{text}");
}

#[test]
fn the_csv_counts_the_simulation_and_a_figure_draws_against_it() {
    let dir = TempDir::new("sweep-simulation");
    let (csv, svg) = (dir.path().join("rows.csv"), dir.path().join("sim.svg"));
    let out = fleetcredit(&[
        "sweep",
        "--scenario",
        "warehouse2",
        "--credit",
        "shared,difference",
        "--budgets",
        "2",
        "--seeds",
        "3..5",
        "--csv",
        csv.to_str().unwrap(),
        "--simulation-svg",
        svg.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    assert_eq!(header.len(), 15, "{text}");
    assert_eq!(&header[..4], ["scenario", "version", "settings", "module"]);
    assert_eq!(&header[13..], ["decisions_played", "decisions_simulated"]);
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!((f[0], f[1]), ("warehouse2", "2"), "{line}");
        assert_eq!(f[2].len(), 16, "a settings fingerprint: {line}");
        let (played, simulated): (u64, u64) = (f[13].parse().unwrap(), f[14].parse().unwrap());
        assert!(played > 0, "{line}");
        // The shared reward re-simulates nothing; the difference reward a branch per choice.
        assert_eq!(simulated == 0, f[3] == "shared", "{line}");
    }
    let svg = std::fs::read_to_string(&svg).unwrap();
    assert!(svg.contains("<svg") && svg.contains("decisions simulated in training"));
}

#[test]
fn a_sweep_refuses_an_empty_seed_range() {
    let err = fails(&["sweep", "--budgets", "2", "--seeds", "3..3"]);
    assert!(
        err.contains("--seeds") && err.contains("holds no seed"),
        "{err}"
    );
    let err = fails(&["sweep", "--budgets", "2", "--seeds", "4..=3"]);
    assert!(
        err.contains("--seeds") && err.contains("holds no seed"),
        "{err}"
    );
}

/// The CSV's rows without `train_seconds` (column 10), the one field a rerun changes.
fn without_times(csv: &str) -> Vec<String> {
    csv.lines()
        .map(|l| {
            let mut f: Vec<&str> = l.split(',').collect();
            f.remove(10); // train_seconds
            f.join(",")
        })
        .collect()
}

#[test]
fn cells_run_one_by_one_make_the_sweeps_csv_row_for_row() {
    let dir = TempDir::new("sweep-cells");
    let args = |extra: &[&str]| {
        let mut a = vec![
            "sweep",
            "--scenario",
            "warehouse2",
            "--credit",
            "shared,difference",
            "--budgets",
            "1,2",
            "--seeds",
            "3..5",
            "--eval-seed",
            "7",
        ];
        a.extend_from_slice(extra);
        a.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let run = |a: Vec<String>| fleetcredit(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let list = run(args(&["--list-cells"]));
    assert!(list.status.success(), "{}", stderr(&list));
    let listed = stdout(&list);
    let lines: Vec<&str> = listed.lines().collect();
    assert_eq!(lines[0], "index,module,episodes,seed");
    assert_eq!(
        &lines[1..],
        [
            "0,shared,1,3",
            "1,shared,1,4",
            "2,difference,1,3",
            "3,difference,1,4",
            "4,shared,2,3",
            "5,shared,2,4",
            "6,difference,2,3",
            "7,difference,2,4"
        ]
    );
    let whole = dir.path().join("whole.csv");
    let out = run(args(&["--csv", whole.to_str().unwrap()]));
    assert!(out.status.success(), "{}", stderr(&out));
    // One cell at a time, out of order and one of them twice, into one file.
    let cells = dir.path().join("cells.csv");
    for index in ["0", "1", "2", "3", "4", "5", "6", "7", "3"] {
        let out = run(args(&["--cell", index, "--csv", cells.to_str().unwrap()]));
        assert!(out.status.success(), "{}", stderr(&out));
        assert!(stdout(&out).starts_with("scenario,version,settings,module,episodes,seed"));
    }
    let whole = std::fs::read_to_string(&whole).unwrap();
    let cells = std::fs::read_to_string(&cells).unwrap();
    assert_eq!(without_times(&cells), without_times(&whole));
    let a = args(&["--cell", "8"]);
    let err = fails(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        err.contains("this sweep has runs 0..8 (see --list-cells), not 8"),
        "{err}"
    );
}

#[test]
fn runs_at_once_make_the_same_csv_summary_and_tables_in_the_same_order() {
    let dir = TempDir::new("sweep-jobs");
    let run = |jobs: &str, name: &str| {
        let (csv, summary) = (
            dir.path().join(format!("{name}.csv")),
            dir.path().join(format!("{name}_summary.csv")),
        );
        let out = fleetcredit(&[
            "sweep",
            "--scenario",
            "warehouse2",
            "--credit",
            "shared,difference,coma",
            "--budgets",
            "1,2",
            "--seeds",
            "3..6",
            "--eval-seed",
            "7",
            "--jobs",
            jobs,
            "--csv",
            csv.to_str().unwrap(),
            "--summary",
            summary.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        // Each table row without its training seconds (the one figure that differs).
        let table: Vec<String> = stdout(&out)
            .lines()
            .map(|l| {
                let f: Vec<&str> = l.split_whitespace().collect();
                match f.as_slice() {
                    [
                        module,
                        episodes,
                        fl,
                        fl_sd,
                        oph,
                        oph_sd,
                        _seconds,
                        rest @ ..,
                    ] => {
                        format!("{module} {episodes} {fl} {fl_sd} {oph} {oph_sd} {rest:?}")
                    }
                    _ => l.to_string(),
                }
            })
            .collect();
        let read = |p: std::path::PathBuf| std::fs::read_to_string(p).unwrap();
        (without_times(&read(csv)), read(summary), table)
    };
    let one = run("1", "one");
    let three = run("3", "three");
    assert_eq!(one.0.len(), 1 + 3 * 2 * 3, "{:?}", one.0);
    assert_eq!(one.0, three.0, "the same rows in the same order");
    assert_eq!(one.1, three.1, "the same summary");
    assert_eq!(one.2, three.2, "the same tables");
    // --jobs 0 is refused, the flag and its range named.
    let err = fails(&["sweep", "--scenario", "warehouse2", "--jobs", "0"]);
    assert!(err.contains("--jobs") && err.contains("1..=256"), "{err}");
}

#[test]
fn one_number_is_one_seed_and_a_range_is_a_range() {
    // The runs a sweep of warehouse2 lists with these flags.
    let cells = |flags: &[&str]| {
        let mut args = vec![
            "sweep",
            "--scenario",
            "warehouse2",
            "--credit",
            "shared",
            "--budgets",
            "2",
            "--list-cells",
        ];
        args.extend_from_slice(flags);
        let out = fleetcredit(&args);
        assert!(out.status.success(), "{}", stderr(&out));
        stdout(&out)
            .lines()
            .skip(1)
            .map(String::from)
            .collect::<Vec<_>>()
    };
    assert_eq!(
        cells(&["--seeds", "5"]),
        ["0,shared,2,5"],
        "--seeds 5 is seed 5 alone"
    );
    assert_eq!(
        cells(&["--seeds", "1..=3"]),
        ["0,shared,2,1", "1,shared,2,2", "2,shared,2,3"]
    );
    assert_eq!(
        cells(&["--seeds", "1..3"]),
        ["0,shared,2,1", "1,shared,2,2"]
    );
    // Without --seeds, the evaluation seed alone.
    assert_eq!(cells(&["--eval-seed", "9"]), ["0,shared,2,9"]);
}

/// The shipped leaderboard CSVs resume: a run already there is printed, not trained again,
/// because the settings fingerprint the current code computes for the leaderboard's settings
/// is the one the rows carry (a change to what the fingerprint reads fails here).
#[test]
fn the_shipped_leaderboard_csv_resumes_under_the_current_fingerprint() {
    let dir = TempDir::new("leaderboard-resume");
    let root = common::checkout();
    let shipped = std::fs::read_to_string(root.join("results/leaderboard_warehouse8-lowload.csv"))
        .expect("the shipped leaderboard CSV");
    let csv = dir.write("leaderboard.csv", &shipped);
    let out = fleetcredit(&[
        "sweep",
        "--scenario",
        "warehouse8-lowload",
        "--experiment",
        "experiments/tuned-warehouse8-lowload.toml",
        "--credit",
        "shared",
        "--budgets",
        "80",
        "--seeds",
        "3000..3020",
        "--eval-seed",
        "3000",
        "--eval-episodes",
        "16",
        "--csv",
        csv.to_str().unwrap(),
        "--cell",
        "0",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), shipped);
    let row = shipped.lines().nth(1).unwrap();
    assert!(row.contains(",shared,80,3000,"), "{row}");
    assert!(stdout(&out).contains("3000"), "{}", stdout(&out));
}
