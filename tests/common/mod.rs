//! Helpers shared by the integration tests.
#![allow(dead_code)]

use fleetcredit::credit::CreditContext;
use fleetcredit::detect::Detector;
use fleetcredit::experiment::{
    Experiment, HeuristicConfig, Request, TrainingConfig, load_warehouse,
};
use fleetcredit::policy::ActorFleet;
use fleetcredit::scenario::{CounterfactualScope, Scenario};
use fleetcredit::sim::Statics;
use fleetcredit::train::TrainSettings;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;

/// What a credit module is given at update `update` of a training run with `settings`, the
/// branches the whole world's: the learner's context, built by hand.
pub fn credit_context<'a>(
    fleet: &'a ActorFleet,
    settings: &TrainSettings,
    update: usize,
    fit_critic: bool,
) -> CreditContext<'a> {
    CreditContext {
        fleet,
        gamma: settings.gamma,
        lambda: settings.lambda,
        horizon: settings.horizon,
        scope: CounterfactualScope::Fleet,
        update,
        fit_critic,
    }
}

/// The static part of a bundled scenario (a name) or of a scenario file (a path).
pub fn statics(name: &str) -> Arc<Statics> {
    Arc::new(Statics::new(
        Scenario::load(name).expect("the scenario loads"),
    ))
}

/// The experiment a warehouse scenario (a name or a path) runs by default, as the command
/// line loads it without flags.
pub fn experiment(name: &str) -> Experiment {
    load_warehouse(&Request {
        scenario: name,
        experiment: None,
        overrides: &[],
    })
    .expect("the experiment loads")
}

/// The learner's settings of a warehouse scenario's default experiment.
pub fn training(name: &str) -> TrainingConfig {
    experiment(name).training
}

/// The freeloader detector of a warehouse scenario's default experiment.
pub fn detector(name: &str) -> Detector {
    Detector::new(&experiment(name).detector)
}

/// The scripted reference's settings of a warehouse scenario's default experiment.
pub fn heuristic(name: &str) -> HeuristicConfig {
    experiment(name).heuristic
}

/// The checkout the tests run in. Cargo sets `CARGO_MANIFEST_DIR` when it runs a test, so it
/// is read at run time: a test binary built in another clone of the same sources, and reused
/// by cargo, keeps the compile-time path of a folder that may be gone.
pub fn checkout() -> PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")))
}

/// The fleetcredit binary, run from the crate folder.
pub fn fleetcredit(args: &[&str]) -> Output {
    fleetcredit_in(&checkout(), args)
}

/// The fleetcredit binary, run from `dir`.
pub fn fleetcredit_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fleetcredit"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// Runs the binary and returns its stderr, asserting a clean failure: a non-zero exit, no
/// panic, and nothing on stdout.
pub fn fails(args: &[&str]) -> String {
    let out = fleetcredit(args);
    let err = stderr(&out);
    assert!(
        !out.status.success(),
        "expected failure for {args:?}, stdout:\n{}",
        stdout(&out)
    );
    assert!(!err.contains("panicked"), "panic for {args:?}:\n{err}");
    assert!(stdout(&out).is_empty(), "{args:?} printed results");
    err
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A scratch folder removed when dropped.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!("fleetcredit-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        TempDir(dir)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }

    /// Writes a file in the folder and returns its path.
    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.0.join(name);
        std::fs::write(&p, text).expect("write temp file");
        p
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The bundled warehouse8 scenario text, with its layout path made absolute.
pub fn warehouse8_toml() -> String {
    let dir = checkout();
    let text = std::fs::read_to_string(dir.join("scenarios/warehouse8.toml")).unwrap();
    let layout = dir.join("assets/layouts/warehouse8.txt");
    text.replace(
        "layout = \"../assets/layouts/warehouse8.txt\"",
        &format!("layout = {:?}", layout.display().to_string()),
    )
}

/// The bundled warehouse experiment file's text (experiments/warehouse.toml), to edit and
/// write to a temp folder for `--experiment PATH`.
pub fn warehouse_experiment_toml() -> String {
    let dir = checkout();
    std::fs::read_to_string(dir.join("experiments/warehouse.toml")).unwrap()
}

/// `text` with `from` replaced by `to`, asserting `from` is in it (so an edit to a bundled
/// file cannot silently stop applying).
pub fn replaced(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from:?} is not in the text");
    text.replace(from, to)
}

/// Whether the binary's error message (stderr after its `error: ` prefix) starts with
/// `start`: a flag's error names the flag first.
pub fn error_starts(stderr: &str, start: &str) -> bool {
    stderr
        .strip_prefix("error: ")
        .is_some_and(|message| message.starts_with(start))
}

/// warehouse8's floor twice side by side as two zones of eight robots, a wall between them
/// (robots of different zones never meet), written to `dir`.
pub fn walled_halves(dir: &TempDir) -> Arc<Statics> {
    let root = checkout();
    let template = std::fs::read_to_string(root.join("assets/layouts/warehouse8.txt")).unwrap();
    let rows: Vec<Vec<char>> = fleetcredit::scenario::zoned::zoned_layout(&template, 2, 1, &[])
        .lines()
        .map(|l| l.chars().collect())
        .collect();
    let boundary = (rows[0].len() - 2) / 2;
    let walled: String = rows
        .into_iter()
        .map(|mut row| {
            row[boundary] = '#';
            row.into_iter().chain(['\n']).collect::<String>()
        })
        .collect();
    let layout = dir.write("halves.txt", &walled);
    let scenario: Vec<String> = replaced(&warehouse8_toml(), "count = 8", "count = 16")
        .lines()
        .map(|l| match l.starts_with("layout = ") {
            true => format!("layout = {:?}", layout.display().to_string()),
            false => l.to_string(),
        })
        .collect();
    let text = format!("{}\n[zones]\ncolumns = 2\nrows = 1\n", scenario.join("\n"));
    statics(dir.write("halves.toml", &text).to_str().unwrap())
}
