//! No file the user had is lost: outputs that would overwrite an input or each other are
//! refused up front, outputs appear whole or not at all, an interrupt keeps what was
//! finished, and a sweep resumes where it stopped.

use crate::common;

use common::{TempDir, fails, fleetcredit, stderr, warehouse8_toml};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Trains a `shared` fleet briefly and stores it in `dir`.
fn save_shared(dir: &std::path::Path) {
    let saved = fleetcredit(&[
        "--scenario",
        "warehouse8",
        "--credit",
        "shared",
        "--budgets",
        "2",
        "--eval-episodes",
        "1",
        "--save-policy",
        dir.to_str().unwrap(),
    ]);
    assert!(saved.status.success(), "{}", stderr(&saved));
}

/// warehouse8 as a file in `dir`, with its layout path made absolute.
fn scenario_file(dir: &TempDir) -> String {
    dir.write("scenario.toml", &warehouse8_toml())
        .display()
        .to_string()
}

#[test]
fn an_output_naming_an_input_or_another_output_is_refused_and_the_file_is_kept() {
    let dir = TempDir::new("aliases");
    let scenario = scenario_file(&dir);
    let before = std::fs::read_to_string(&scenario).unwrap();
    let err = fails(&["--scenario", &scenario, "--json", &scenario]);
    assert!(
        err.contains("--json") && err.contains("the scenario file"),
        "{err}"
    );
    let err = fails(&[
        "sweep",
        "--scenario",
        &scenario,
        "--budgets",
        "2",
        "--csv",
        &scenario,
    ]);
    assert!(err.contains("--csv"), "{err}");
    assert_eq!(std::fs::read_to_string(&scenario).unwrap(), before);

    // A --json that is a stored fleet being loaded, and one that a saved fleet would replace.
    let policies = dir.path().join("policies");
    save_shared(&policies);
    let stored = policies.join("shared.json");
    let fleet = std::fs::read_to_string(&stored).unwrap();
    let err = fails(&[
        "--scenario",
        "warehouse8",
        "--credit",
        "shared",
        "--load-policy",
        policies.to_str().unwrap(),
        "--json",
        stored.to_str().unwrap(),
    ]);
    assert!(err.contains("--load-policy"), "{err}");
    let err = fails(&[
        "--scenario",
        "warehouse8",
        "--credit",
        "shared",
        "--save-policy",
        policies.to_str().unwrap(),
        "--json",
        stored.to_str().unwrap(),
    ]);
    assert!(err.contains("--save-policy"), "{err}");
    assert_eq!(std::fs::read_to_string(&stored).unwrap(), fleet);
}

#[test]
fn stored_fleets_that_do_not_fit_are_refused() {
    let dir = TempDir::new("bad-fleets");
    let policies = dir.path().join("p");
    save_shared(&policies);
    let text = std::fs::read_to_string(policies.join("shared.json")).unwrap();
    let load = |module: &str| {
        fails(&[
            "--scenario",
            "warehouse8",
            "--credit",
            module,
            "--load-policy",
            policies.to_str().unwrap(),
        ])
    };
    // Another module's file under this module's name.
    std::fs::write(policies.join("coma.json"), &text).unwrap();
    assert!(load("coma").contains("trained with 'shared'"));
    // Another scenario's fleet.
    let other = text.replacen(
        "\"scenario\":\"warehouse8\"",
        "\"scenario\":\"elsewhere\"",
        1,
    );
    std::fs::write(policies.join("shared.json"), &other).unwrap();
    assert!(load("shared").contains("scenario 'elsewhere'"));
    // A key this build does not know.
    let extra = text.replacen("{\"format\":1,", "{\"format\":1,\"extra\":true,", 1);
    assert_ne!(extra, text);
    std::fs::write(policies.join("shared.json"), &extra).unwrap();
    assert!(load("shared").contains("extra"));
    // A weight beyond f32.
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["fleet"]["actors"][0]["net"]["params"][0] = serde_json::json!(1e39);
    std::fs::write(policies.join("shared.json"), v.to_string()).unwrap();
    assert!(load("shared").contains("finite"));
    // Finite weights whose logits overflow: every probability would be NaN.
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for w in v["fleet"]["actors"][3]["net"]["params"]
        .as_array_mut()
        .unwrap()
    {
        *w = serde_json::json!(3.4e38);
    }
    std::fs::write(policies.join("shared.json"), v.to_string()).unwrap();
    let err = load("shared");
    assert!(
        err.contains("robot 3's actor can reach a logit of") && err.contains("overflow"),
        "{err}"
    );
    // Weights that stay finite on the all-0 and all-1 observations (-3e38 + 3e38 + 3e38
    // ... cancels) but overflow on others, such as (0, 1, 1, ...).
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let net = &mut v["fleet"]["actors"][5]["net"];
    let actions = net["sizes"][1].as_u64().unwrap() as usize;
    let params = net["params"].as_array_mut().unwrap();
    for input in 0..3 {
        let w = if input == 0 { -3e38 } else { 3e38 };
        params[input * actions] = serde_json::json!(w);
    }
    std::fs::write(policies.join("shared.json"), v.to_string()).unwrap();
    let err = load("shared");
    assert!(err.contains("robot 5's actor can reach a logit"), "{err}");
}

/// Starts the binary with `args`, its output captured.
fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_fleetcredit"))
        .args(args)
        .current_dir(common::checkout())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts")
}

fn signal(child: &Child, name: &str) {
    let sent = Command::new("kill")
        .args([&format!("-{name}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
}

/// Waits at most `limit` for the child to exit.
fn wait(mut child: Child, limit: Duration) -> (std::process::ExitStatus, String, String) {
    let started = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let out = child.wait_with_output().unwrap();
            return (
                status,
                String::from_utf8_lossy(&out.stdout).into_owned(),
                String::from_utf8_lossy(&out.stderr).into_owned(),
            );
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            panic!("the run did not stop within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A main job long enough to interrupt: 3 modules with a large budget.
fn long_job(json: &std::path::Path) -> Vec<String> {
    [
        "--credit",
        "shared,coma,difference",
        "--budgets",
        "100000",
        "--json",
        json.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec()
}

#[test]
fn an_interrupt_keeps_what_was_finished_and_marks_the_report_partial() {
    let dir = TempDir::new("sigint");
    let json = dir.path().join("report.json");
    std::fs::write(&json, "the previous report").unwrap();
    // A fleet stored by an earlier run: the module interrupted in training must not replace it.
    let fleets = dir.path().join("fleets");
    std::fs::create_dir(&fleets).unwrap();
    std::fs::write(fleets.join("shared.json"), "an earlier complete fleet").unwrap();
    let mut args = long_job(&json);
    args.extend(["--save-policy".to_string(), fleets.display().to_string()]);
    let child = spawn(&args.iter().map(String::as_str).collect::<Vec<_>>());
    // Well after the heuristic's evaluation (a fraction of a second on an idle machine), well
    // before the first module's 100,000 training episodes end.
    std::thread::sleep(Duration::from_millis(5000));
    signal(&child, "INT");
    let (status, stdout, stderr) = wait(child, Duration::from_secs(60));
    assert!(!status.success(), "an interrupted run exits non-zero");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert!(
        stdout.contains("heuristic"),
        "the finished fleet is printed: {stdout}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["partial"], true);
    let names: Vec<&str> = report["fleets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap())
        .collect();
    // The reference fleets evaluated before the stop (all four unless the machine is slow
    // enough for the stop to come among them), and not the module being trained.
    let references = ["heuristic", "always-pick", "pick-or-park", "random"];
    assert!(
        !names.is_empty() && references.starts_with(&names),
        "only finished fleets are reported, the module being trained is not: {names:?}"
    );
    assert_eq!(
        std::fs::read_to_string(fleets.join("shared.json")).unwrap(),
        "an earlier complete fleet",
        "a fleet interrupted in training is not saved"
    );
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        2,
        "no temporary left (the report and the fleets' folder)"
    );
    assert_eq!(std::fs::read_dir(&fleets).unwrap().count(), 1);
}

#[test]
fn a_second_signal_exits_at_once_and_a_kill_leaves_the_previous_report() {
    let dir = TempDir::new("sigkill");
    let json = dir.path().join("report.json");
    std::fs::write(&json, "the previous report").unwrap();
    let args = long_job(&json);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let child = spawn(&args);
    std::thread::sleep(Duration::from_millis(800));
    signal(&child, "KILL");
    wait(child, Duration::from_secs(10));
    assert_eq!(
        std::fs::read_to_string(&json).unwrap(),
        "the previous report"
    );

    // One update of 64 episodes with re-simulated branches takes seconds: the first signal
    // waits for its end, the second does not.
    let slow_json = dir.path().join("slow.json");
    std::fs::write(&slow_json, "an earlier report").unwrap();
    let slow = [
        "--credit",
        "difference",
        "--set",
        "training.batch_episodes=64",
        // No reference fleets: training starts at once.
        "--set",
        "references=[]",
        "--budgets",
        "100000",
        "--json",
        slow_json.to_str().unwrap(),
    ];
    let child = spawn(&slow);
    std::thread::sleep(Duration::from_millis(2000));
    signal(&child, "TERM");
    std::thread::sleep(Duration::from_millis(100));
    signal(&child, "TERM");
    let (status, _, _) = wait(child, Duration::from_secs(5));
    assert_eq!(status.code(), Some(130), "{status:?}");
    assert_eq!(
        std::fs::read_to_string(&slow_json).unwrap(),
        "an earlier report"
    );
    // (A kill, which nothing can catch, leaves the first run's temporary; the second signal
    // leaves none of its own.)
    let left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|name| name.starts_with(".slow.json"))
        .collect();
    assert!(
        left.is_empty(),
        "the second signal leaves no temporary: {left:?}"
    );
}

#[test]
fn a_sweep_resumes_from_its_csv_and_never_keeps_a_half_row() {
    let dir = TempDir::new("resume");
    let csv = dir.path().join("sweep.csv");
    let sweep = |csv: &std::path::Path| {
        fleetcredit(&[
            "sweep",
            "--scenario",
            "warehouse8",
            "--credit",
            "shared",
            "--budgets",
            "2",
            "--seeds",
            "1..=2",
            "--eval-episodes",
            "1",
            "--csv",
            csv.to_str().unwrap(),
        ])
    };
    let first = sweep(&csv);
    assert!(first.status.success(), "{}", stderr(&first));
    let full = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = full.lines().collect();
    assert_eq!(lines.len(), 3, "{full}");
    assert_eq!(
        lines[0],
        "scenario,version,settings,module,episodes,seed,freeloaders,idle_robots,orders_per_hour,return,\
         train_seconds,idle_fractions,knockout_marginals,decisions_played,decisions_simulated"
    );
    for (line, seed) in [(lines[1], 1), (lines[2], 2)] {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!((f[0], f[1], f[2].len()), ("warehouse8", "2", 16), "{full}");
        assert_eq!(f[3..6], ["shared", "2", &seed.to_string()], "{full}");
    }
    // As a kill during the second run leaves it: the first row, and half of the second.
    let half = format!(
        "{}\n{}\n{}",
        lines[0],
        lines[1],
        &lines[2][..lines[2].len() / 2]
    );
    std::fs::write(&csv, &half).unwrap();
    let resumed = sweep(&csv);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    assert!(
        stderr(&resumed).contains("resuming: 1 runs"),
        "{}",
        stderr(&resumed)
    );
    let again = std::fs::read_to_string(&csv).unwrap();
    let strip = |t: &str| -> Vec<String> {
        // Every field but the eleventh, train_seconds.
        t.lines()
            .map(|l| {
                let mut f: Vec<&str> = l.split(',').collect();
                f.remove(10);
                f.join(",")
            })
            .collect()
    };
    assert_eq!(
        strip(&again),
        strip(&full),
        "the same rows, train seconds aside"
    );
    // Nothing left to do: the CSV is unchanged.
    let done = sweep(&csv);
    assert!(done.status.success());
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), again);
    // A file that is not a sweep CSV is not touched.
    let other = dir.write("notes.csv", "my notes\n");
    let err = {
        let out = sweep(&other);
        assert!(!out.status.success());
        stderr(&out)
    };
    assert!(err.contains("not a sweep CSV"), "{err}");
    assert_eq!(std::fs::read_to_string(&other).unwrap(), "my notes\n");
    // Runs of another version of the world, or of another world, are not resumed from.
    for (from, to, named) in [
        ("warehouse8,2,", "warehouse8,1,", "warehouse8 version 1"),
        ("warehouse8,2,", "warehouse4,2,", "warehouse4 version 2"),
    ] {
        let stale = format!("{}\n{}\n", lines[0], lines[1].replacen(from, to, 1));
        let old = dir.write("old.csv", &stale);
        let out = sweep(&old);
        assert!(!out.status.success());
        let err = stderr(&out);
        assert!(
            err.contains("line 2")
                && err.contains(named)
                && err.contains("not of warehouse8 version 2"),
            "{err}"
        );
        assert_eq!(
            std::fs::read_to_string(&old).unwrap(),
            stale,
            "the file is kept"
        );
    }
}

/// An output that is not a regular file is never replaced: a link is followed (the link
/// stays, the file it names is written), a FIFO and a device are written directly, and a
/// device that refuses the bytes is an error, not a success.
#[test]
fn an_output_that_is_a_link_a_fifo_or_a_device_is_written_not_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let dir = TempDir::new("special-outputs");
    let quick = ["--policy", "heuristic", "--eval-episodes", "1", "--json"];
    let run = |json: &std::path::Path| {
        let mut args = quick.to_vec();
        args.push(json.to_str().unwrap());
        fleetcredit(&args)
    };

    let (real, link) = (dir.path().join("real.json"), dir.path().join("link.json"));
    std::fs::write(&real, "old").unwrap();
    std::os::unix::fs::symlink(&real, &link).unwrap();
    assert!(run(&link).status.success());
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        std::fs::read_to_string(&real)
            .unwrap()
            .contains("\"fleets\"")
    );

    let null = dir.path().join("null");
    std::os::unix::fs::symlink("/dev/null", &null).unwrap();
    assert!(run(&null).status.success());
    assert!(
        std::fs::symlink_metadata(&null)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        std::fs::metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );

    let full = dir.path().join("full");
    std::os::unix::fs::symlink("/dev/full", &full).unwrap();
    let out = run(&full);
    assert!(!out.status.success(), "a full device is not a success");
    assert!(stderr(&out).contains("No space left"), "{}", stderr(&out));

    let fifo = dir.path().join("fifo");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    assert!(run(&fifo).status.success());
    assert!(reader.join().unwrap().contains("\"fleets\""));
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        5,
        "no temporary left"
    );
}

/// Whatever happens to stdout, the report file is written: a reader that leaves early (a
/// broken pipe) ends the run quietly with success, a full stdout is a clean error; a closed
/// stderr leaves the exit status, not a panic.
#[test]
fn stdout_and_stderr_faults_keep_the_report_and_never_panic() {
    let dir = TempDir::new("stdout-faults");
    let run = |json: &std::path::Path, stdout: Stdio| {
        Command::new(env!("CARGO_BIN_EXE_fleetcredit"))
            .args(["--policy", "heuristic", "--eval-episodes", "1", "--json"])
            .arg(json)
            .stdout(stdout)
            .stderr(Stdio::piped())
            .output()
            .unwrap()
    };

    // A reader that has gone: the pipe's read end is closed before the run prints.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let gone = dir.path().join("gone.json");
    let out = run(&gone, Stdio::from(writer));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        std::fs::read_to_string(&gone)
            .unwrap()
            .contains("\"fleets\"")
    );

    let full = dir.path().join("full.json");
    let out = run(
        &full,
        Stdio::from(std::fs::File::create("/dev/full").unwrap()),
    );
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cannot write to stdout"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        std::fs::read_to_string(&full)
            .unwrap()
            .contains("\"fleets\"")
    );

    let closed = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "exec 2>&-; '{}' --scenario no-such-scenario",
            env!("CARGO_BIN_EXE_fleetcredit")
        ))
        .status()
        .unwrap();
    assert_eq!(
        closed.code(),
        Some(1),
        "an ordinary error with stderr closed"
    );
}

/// A sweep CSV is resumed only from rows that could be: impossible figures, conflicting
/// duplicates and over-long fields are refused with their line (the file kept as it was), an
/// identical duplicate is one run, a header cut before its newline is repaired, a link is
/// followed, and a second sweep on a CSV another one holds is refused.
#[test]
fn a_sweep_csv_is_resumed_only_from_rows_that_could_be() {
    let dir = TempDir::new("csv-faults");
    let sweep = |csv: &std::path::Path| {
        fleetcredit(&[
            "sweep",
            "--scenario",
            "warehouse8",
            "--credit",
            "shared",
            "--budgets",
            "2",
            "--seeds",
            "1..=2",
            "--eval-episodes",
            "1",
            "--csv",
            csv.to_str().unwrap(),
        ])
    };
    let good = dir.path().join("good.csv");
    assert!(sweep(&good).status.success());
    let text = std::fs::read_to_string(&good).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let (header, row) = (lines[0], lines[1]);
    let fields: Vec<&str> = row.split(',').collect();
    let with = |k: usize, v: &str| {
        let mut f = fields.clone();
        f[k] = v;
        f.join(",")
    };
    let long = "x".repeat(100_000);
    for (bad, says) in [
        (with(8, "NaN"), "orders_per_hour NaN"),
        (with(8, "-5"), "orders_per_hour -5"),
        (with(9, "inf"), "return inf"),
        (with(7, "99"), "more than the 8 robots"),
        (with(11, "1.5;0;0;0;0;0;0;0"), "outside [0, 1]"),
        (with(12, "0;0"), "2 knockout marginals for 8 robots"),
        (with(12, "NaN;0;0;0;0;0;0;0"), "not finite"),
        (with(8, &long), "..."),
        (with(2, "0123456789abcdef"), "other settings"),
    ] {
        let csv = dir.path().join("bad.csv");
        let content = format!("{header}\n{bad}\n");
        std::fs::write(&csv, &content).unwrap();
        let out = sweep(&csv);
        let err = stderr(&out);
        assert!(
            !out.status.success() && err.contains("line 2") && err.contains(says),
            "{err}"
        );
        assert!(err.len() < 2000, "a bounded message: {} bytes", err.len());
        assert_eq!(
            std::fs::read_to_string(&csv).unwrap(),
            content,
            "kept as it was"
        );
    }
    // The same run twice with other figures; and twice the same.
    let csv = dir.path().join("dup.csv");
    std::fs::write(&csv, format!("{header}\n{row}\n{}\n", with(8, "1.00"))).unwrap();
    let err = stderr(&sweep(&csv));
    assert!(err.contains("line 3: the same run as line 2"), "{err}");
    std::fs::write(&csv, format!("{header}\n{row}\n{row}\n")).unwrap();
    assert!(sweep(&csv).status.success());
    // A header a kill cut before its newline.
    let csv = dir.path().join("cut.csv");
    std::fs::write(&csv, header).unwrap();
    assert!(sweep(&csv).status.success(), "the header is repaired");
    let repaired = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(repaired.lines().count(), 3, "{repaired}");
    assert_eq!(repaired.lines().next(), Some(header));
    // A link to the CSV stays a link.
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink(&good, &link).unwrap();
    assert!(sweep(&link).status.success());
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    // Two sweeps on one CSV: the second refuses while the first holds it.
    let shared = dir.path().join("shared.csv");
    let first = spawn(&[
        "sweep",
        "--credit",
        "shared",
        "--budgets",
        "100000",
        "--csv",
        shared.to_str().unwrap(),
    ]);
    std::thread::sleep(Duration::from_millis(1500));
    let second = sweep(&shared);
    let err = stderr(&second);
    signal(&first, "KILL");
    wait(first, Duration::from_secs(10));
    assert!(
        !second.status.success() && err.contains("another sweep has it open"),
        "{err}"
    );
}

/// With runs at once, an interrupt keeps every run that finished, those after a run still
/// under way too: the long runs come first here, the short ones finish behind them.
#[test]
fn a_sweep_of_runs_at_once_keeps_every_finished_run_at_an_interrupt() {
    let dir = TempDir::new("sigint-sweep-jobs");
    let csv = dir.path().join("sweep.csv");
    let child = spawn(&[
        "sweep",
        "--scenario",
        "warehouse2",
        "--credit",
        "shared",
        "--budgets",
        "100000,2",
        "--seeds",
        "1..=2",
        "--eval-episodes",
        "1",
        "--jobs",
        "3",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    std::thread::sleep(Duration::from_millis(4000));
    signal(&child, "INT");
    let (status, _, stderr) = wait(child, Duration::from_secs(60));
    assert!(!status.success(), "an interrupted sweep exits non-zero");
    assert!(stderr.contains("interrupted"), "{stderr}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let runs: Vec<(String, String)> = text
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[4].to_string(), f[5].to_string())
        })
        .collect();
    let mut sorted = runs.clone();
    sorted.sort();
    assert_eq!(
        sorted,
        [("2".into(), "1".into()), ("2".into(), "2".into())],
        "both short runs kept, no long one: {text}"
    );
}

/// An interrupted tune keeps every run that finished in its CSV, and a rerun resumes from
/// them: shared's quick runs are in the file when the difference reward's are stopped.
#[test]
fn an_interrupted_tune_keeps_its_finished_runs_for_the_next_to_resume() {
    let dir = TempDir::new("sigint-tune");
    let csv = dir.path().join("trials.csv");
    let out = dir.path().join("tuned.toml");
    let args = |credit: &'static str| {
        vec![
            "tune".to_string(),
            "--scenario".into(),
            "warehouse2".into(),
            "--credit".into(),
            credit.into(),
            "--trials".into(),
            "2".into(),
            "--seeds".into(),
            "1..=1".into(),
            "--budgets".into(),
            "30".into(),
            "--eval-episodes".into(),
            "1".into(),
            "--out".into(),
            out.display().to_string(),
            "--csv".into(),
            csv.display().to_string(),
        ]
    };
    let a = args("shared,difference");
    let mut child = spawn(&a.iter().map(String::as_str).collect::<Vec<_>>());
    // Shared's two runs are appended as they finish; the difference reward's take longer.
    let started = Instant::now();
    while std::fs::read_to_string(&csv).map_or(0, |t| t.lines().count()) < 3 {
        if started.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("shared's runs never came");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    signal(&child, "INT");
    let (status, _, stderr) = wait(child, Duration::from_secs(60));
    assert!(!status.success(), "an interrupted tune exits non-zero");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert!(!out.exists(), "no tuned experiment from half a tune");
    let text = std::fs::read_to_string(&csv).unwrap();
    let modules: Vec<&str> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(3).unwrap())
        .collect();
    assert_eq!(modules, ["shared", "shared"], "{text}");
    // The next tune of shared trains nothing and writes its choice.
    let a = args("shared");
    let again = fleetcredit(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(again.status.success(), "{}", common::stderr(&again));
    assert!(common::stderr(&again).contains("resuming: 2 trial runs"));
    assert!(out.exists());
}

/// Every long command notices Ctrl-C at its next safe point: it exits non-zero, writes only
/// what finished (no unfinished run as a row, no cut-short timing), and leaves no temporary.
#[test]
fn bench_team_size_and_fidelity_stop_at_an_interrupt_keeping_only_what_finished() {
    let dir = TempDir::new("sigint-jobs");
    let bench_json = dir.path().join("bench.json");
    let out = dir.path().join("team");
    let fidelity_json = dir.path().join("fidelity.json");
    let runs: [Vec<String>; 3] = [
        [
            "bench",
            "--credit",
            "shared",
            "--budgets",
            "100000",
            "--json",
        ]
        .map(String::from)
        .into_iter()
        .chain([bench_json.display().to_string()])
        .collect(),
        [
            "team-size",
            "--scenarios",
            "warehouse2",
            "--credit",
            "shared",
            "--budgets",
            "100000",
            "--out",
        ]
        .map(String::from)
        .into_iter()
        .chain([out.display().to_string()])
        .collect(),
        [
            "fidelity",
            "--scenario",
            "warehouse2",
            "--credit",
            "shared",
            "--budgets",
            "100000",
            "--json",
        ]
        .map(String::from)
        .into_iter()
        .chain([fidelity_json.display().to_string()])
        .collect(),
    ];
    for args in &runs {
        let child = spawn(&args.iter().map(String::as_str).collect::<Vec<_>>());
        std::thread::sleep(Duration::from_millis(2500));
        signal(&child, "INT");
        let (status, _, stderr) = wait(child, Duration::from_secs(60));
        assert!(
            !status.success(),
            "{}: an interrupted run exits non-zero",
            args[0]
        );
        assert!(stderr.contains("interrupted"), "{}: {stderr}", args[0]);
    }
    assert!(!bench_json.exists(), "no bench report of cut-short timings");
    let csv = std::fs::read_to_string(out.join("scaling_warehouse2.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        1,
        "the unfinished run is not a row: {csv}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&fidelity_json).unwrap()).unwrap();
    assert_eq!(report["partial"], true);
    assert_eq!(
        report["runs"].as_array().unwrap().len(),
        0,
        "no unfinished run"
    );
    let temporaries = std::fs::read_dir(dir.path())
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .starts_with('.')
        })
        .count();
    assert_eq!(temporaries, 0);
}
