//! The figures the README and docs/results/ show come from the commands that make their numbers: a sweep's
//! SVG and the team-size study's, each with its titles, axes and one line per module.

use crate::common;

use common::{TempDir, fleetcredit, stderr, stdout};

fn assert_figure(path: &std::path::Path, texts: &[&str]) {
    let svg = std::fs::read_to_string(path).unwrap();
    assert!(svg.starts_with("<svg"), "an SVG document");
    for text in texts {
        assert!(
            svg.contains(text),
            "{text:?} missing from {}",
            path.display()
        );
    }
}

#[test]
fn a_sweep_draws_its_rows() {
    let dir = TempDir::new("sweep-figure");
    let (csv, svg) = (dir.path().join("s.csv"), dir.path().join("s.svg"));
    let out = fleetcredit(&[
        "sweep",
        "--scenario",
        "warehouse8",
        "--credit",
        "shared,difference",
        "--budgets",
        "2,4",
        "--seeds",
        "1..=2",
        "--eval-episodes",
        "1",
        "--csv",
        csv.to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_figure(
        &svg,
        &[
            "warehouse8: the sweep against the training",
            "means over 2 training seeds",
            "training episodes per module",
            "freeloaders (robots)",
            "orders / hour",
            "team return per episode",
            "shared",
            "difference",
            "heuristic",
            // The palette's colours: shared blue, difference green, in every figure.
            "stroke=\"#1F77B4\"",
            "stroke=\"#2CA02C\"",
            // Ticks at the budgets.
            ">\n2\n</text>",
            ">\n4\n</text>",
        ],
    );
}

/// `team-size` on warehouse2 and warehouse4 with `credit` and `budgets`, training seed 1,
/// its CSVs in `dir` and its figure at `svg`.
fn team_size_on_two_sizes(
    dir: &TempDir,
    svg: &std::path::Path,
    credit: &str,
    budgets: &str,
) -> std::process::Output {
    fleetcredit(&[
        "team-size",
        "--scenarios",
        "warehouse2,warehouse4",
        "--credit",
        credit,
        "--budgets",
        budgets,
        "--seeds",
        "1",
        "--out",
        dir.path().to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
    ])
}

#[test]
fn the_team_size_study_draws_every_fleet_and_resumes_from_its_csvs() {
    let dir = TempDir::new("team-size");
    let svg = dir.path().join("t.svg");
    let run = || team_size_on_two_sizes(&dir, &svg, "shared", "2");
    let first = run();
    assert!(first.status.success(), "{}", stderr(&first));
    assert_figure(
        &svg,
        &["robots in the fleet", "orders / hour / robot", "shared"],
    );
    let csv = dir.path().join("scaling_warehouse4.csv");
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(rows.lines().count(), 2, "{rows}");
    let again = run();
    assert!(again.status.success());
    assert_eq!(
        std::fs::read_to_string(&csv).unwrap(),
        rows,
        "the runs were reused"
    );
}

#[test]
fn the_team_size_study_on_a_budget_grid_reports_episodes_to_a_good_fleet_per_size() {
    let dir = TempDir::new("team-size-grid");
    let svg = dir.path().join("t.svg");
    let out = team_size_on_two_sizes(&dir, &svg, "shared,shared-td", "1,2");
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    // Each budget's line, then one table over the sizes.
    assert!(
        text.contains("shared-td at    2 episodes: freeloaders"),
        "{text}"
    );
    assert!(text.contains("episodes to a good fleet"), "{text}");
    // Each size names the unrounded figure a good fleet is measured against.
    assert_eq!(
        text.matches("  a good fleet: no freeloaders and at least 95% of the heuristic's ")
            .count(),
        2,
        "{text}"
    );
    let table = text
        .lines()
        .find(|l| l.contains("2 robots") && l.contains("4 robots"))
        .unwrap_or_else(|| panic!("no header over both sizes in\n{text}"));
    assert!(table.trim_start().starts_with("module"), "{table}");
    for module in ["shared", "shared-td"] {
        let line = text
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("{module} ")) && l.contains("/1"))
            .unwrap_or_else(|| panic!("no row for {module} in\n{text}"));
        assert_eq!(line.matches("/1 ").count(), 2, "one cell per size: {line}");
    }
    assert_figure(
        &svg,
        &[
            "episodes to a good fleet",
            "training episodes",
            "largest budget, 2",
        ],
    );
    // Both budgets of every module and seed are in each size's CSV.
    let rows = std::fs::read_to_string(dir.path().join("scaling_warehouse2.csv")).unwrap();
    assert_eq!(rows.lines().count(), 1 + 2 * 2, "{rows}");
}

#[test]
fn a_team_size_study_takes_one_budget_grid_for_every_size() {
    // warehouse4's experiment (in the working folder) asks for a grid of its own.
    let dir = TempDir::new("team-size-grids");
    std::fs::create_dir_all(dir.path().join("experiments")).unwrap();
    let root = common::checkout();
    std::fs::copy(
        root.join("experiments/warehouse.toml"),
        dir.path().join("experiments/warehouse.toml"),
    )
    .unwrap();
    std::fs::write(
        dir.path().join("experiments/warehouse4.toml"),
        "extends = \"warehouse\"\nbudgets = [1, 2]\n",
    )
    .unwrap();
    let out = common::fleetcredit_in(
        dir.path(),
        &[
            "team-size",
            "--scenarios",
            "warehouse2,warehouse4",
            "--credit",
            "shared",
            "--seeds",
            "1",
        ],
    );
    let err = stderr(&out);
    assert!(!out.status.success() && !err.contains("panicked"), "{err}");
    assert!(
        common::error_starts(&err, "--budgets")
            && err.contains("warehouse2 trains at [40]")
            && err.contains("warehouse4 at [1, 2]"),
        "{err}"
    );
}
