//! `fleetcredit tune`: each module's own settings chosen on tuning seeds, written to an
//! experiment file a later run reads, as a user runs it.

use crate::common;

use common::{TempDir, fails, fleetcredit, stderr, stdout};

#[test]
fn tune_writes_each_modules_choice_to_an_experiment_a_run_then_uses() {
    let dir = TempDir::new("tune");
    let (tuned, csv) = (dir.path().join("tuned.toml"), dir.path().join("trials.csv"));
    let args = |out: &str| {
        vec![
            "tune".to_string(),
            "--scenario".into(),
            "warehouse2".into(),
            "--credit".into(),
            "shared,qmix".into(),
            "--trials".into(),
            "3".into(),
            "--seeds".into(),
            "1..=2".into(),
            "--budgets".into(),
            "2".into(),
            "--eval-episodes".into(),
            "1".into(),
            "--out".into(),
            out.into(),
            "--csv".into(),
            csv.to_str().unwrap().into(),
        ]
    };
    let run = |out: &str| {
        let a = args(out);
        fleetcredit(&a.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let out = run(tuned.to_str().unwrap());
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(
        text.contains("3 trials per module, 2 training episodes and 1 evaluation episodes"),
        "{text}"
    );
    // Every module: the same trials on the same seeds (2 modules x 3 trials x 2 seeds).
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(rows.lines().count(), 1 + 2 * 3 * 2, "{rows}");
    assert_eq!(rows.lines().filter(|l| l.starts_with("shared,")).count(), 6);
    let file = std::fs::read_to_string(&tuned).unwrap();
    assert!(file.contains("[training.modules.shared]"), "{file}");
    assert!(file.contains("[training.modules.qmix]"), "{file}");
    assert!(file.contains("<- chosen"), "{file}");
    // The same run again chooses the same (deterministic, whatever the thread count).
    let again = dir.path().join("again.toml");
    assert!(run(again.to_str().unwrap()).status.success());
    let strip = |t: &str| {
        t.lines()
            .filter(|l| !l.starts_with("# Made by"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(
        strip(&std::fs::read_to_string(&again).unwrap()),
        strip(&file)
    );
    // A later run reads it: its modules train with their tuned settings.
    let used = fleetcredit(&[
        "--scenario",
        "warehouse2",
        "--experiment",
        tuned.to_str().unwrap(),
        "--credit",
        "qmix",
        "--budgets",
        "2",
        "--eval-episodes",
        "1",
    ]);
    assert!(used.status.success(), "{}", stderr(&used));
    assert!(stdout(&used).contains("qmix"));
}

#[test]
fn tune_refuses_an_output_that_is_one_of_its_inputs() {
    let err = fails(&[
        "tune",
        "--scenario",
        "warehouse2",
        "--trials",
        "1",
        "--out",
        "scenarios/warehouse2.toml",
    ]);
    assert!(err.contains("scenario"), "{err}");
}
