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
    assert_eq!(rows.lines().filter(|l| l.contains(",shared,")).count(), 6);
    let file = std::fs::read_to_string(&tuned).unwrap();
    assert!(file.contains("[training.modules.shared]"), "{file}");
    assert!(file.contains("[training.modules.qmix]"), "{file}");
    assert!(file.contains("<- chosen"), "{file}");
    // The same run again, on one thread and into a CSV of its own, chooses the same and
    // writes the same rows in the same order (whichever run finished first).
    let again = dir.path().join("again.toml");
    let again_csv = dir.path().join("again.csv");
    let mut a = args(again.to_str().unwrap());
    *a.last_mut().unwrap() = again_csv.to_str().unwrap().into();
    let one_thread = std::process::Command::new(env!("CARGO_BIN_EXE_fleetcredit"))
        .args(&a)
        .current_dir(common::checkout())
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .unwrap();
    assert!(one_thread.status.success(), "{}", stderr(&one_thread));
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
    assert_eq!(std::fs::read_to_string(&again_csv).unwrap(), rows);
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

/// A tune's CSV is its journal: a tune that stopped part way (here, a file holding some of the
/// runs in another order and a half line a kill left) resumes from it, trains only the runs
/// missing, and ends with the choice and the file an uninterrupted tune makes.
#[test]
fn a_tune_resumes_from_its_csv_and_ends_as_an_uninterrupted_one() {
    let dir = TempDir::new("tune-resume");
    let whole = dir.path().join("whole.csv");
    let tune = |csv: &std::path::Path, out: &str, credit: &str| {
        fleetcredit(&[
            "tune",
            "--scenario",
            "warehouse2",
            "--credit",
            credit,
            "--trials",
            "3",
            "--seeds",
            "1..=2",
            "--budgets",
            "2",
            "--eval-episodes",
            "1",
            "--out",
            dir.path().join(out).to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
        ])
    };
    let first = tune(&whole, "whole.toml", "shared,qmix");
    assert!(first.status.success(), "{}", stderr(&first));
    let rows = std::fs::read_to_string(&whole).unwrap();
    let lines: Vec<&str> = rows.lines().collect();
    assert_eq!(lines[0], fleetcredit::jobs::tune::TUNE_HEADER);
    // Seven of the twelve runs, the last first, and half of an eighth.
    let part = dir.path().join("part.csv");
    let mut kept: Vec<&str> = lines[1..8].to_vec();
    kept.reverse();
    let half = &lines[8][..lines[8].len() / 2];
    std::fs::write(&part, format!("{}\n{}\n{half}", lines[0], kept.join("\n"))).unwrap();
    let resumed = tune(&part, "part.toml", "shared,qmix");
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert!(
        stderr(&resumed).contains("resuming: 7 trial runs already in"),
        "{}",
        stderr(&resumed)
    );
    assert_eq!(std::fs::read_to_string(&part).unwrap(), rows);
    let strip = |name: &str| {
        std::fs::read_to_string(dir.path().join(name))
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with("# Made by"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(strip("part.toml"), strip("whole.toml"));
    // The stored runs are taken as they are, not trained again: a stored return the tune
    // would never measure moves the choice to its trial.
    let doctored = dir.path().join("doctored.csv");
    let line = lines
        .iter()
        .find(|l| l.contains(",shared,2,2,"))
        .expect("shared's trial 2 on seed 1");
    let mut f: Vec<String> = line.split(',').map(String::from).collect();
    f[8] = "1000000".into();
    std::fs::write(&doctored, format!("{}\n{}\n", lines[0], f.join(","))).unwrap();
    let out = tune(&doctored, "doctored.toml", "shared");
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stdout(&out).contains("at trial 2"), "{}", stdout(&out));
    // A file of another experiment, or not a tune's, is refused, named, and kept as it was.
    let other = dir.path().join("other.csv");
    let settings = lines[1].split(',').nth(2).unwrap();
    let moved = rows.replace(settings, "0123456789abcdef");
    std::fs::write(&other, &moved).unwrap();
    let err = stderr(&tune(&other, "other.toml", "shared"));
    assert!(
        err.contains("other.csv") && err.contains("line 2: a run made under other settings"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&other).unwrap(), moved);
    let old = dir.path().join("old.csv");
    let before = "module,trial,settings,seed,return,orders_per_hour,decisions_simulated,error\nshared,0,as the experiment,1,13.132,435.00,0,\n";
    std::fs::write(&old, before).unwrap();
    let err = stderr(&tune(&old, "old.toml", "shared"));
    assert!(
        err.contains("old.csv") && err.contains("is not a tune CSV"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&old).unwrap(), before);
    assert!(!dir.path().join("old.toml").exists());
}
