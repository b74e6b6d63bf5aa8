//! What an ordinary user meets where permissions decide: run as an unprivileged user (the
//! `nobody` account through `setpriv` when the tests run as root, as CI does; as the user
//! itself otherwise), outputs it may not write are refused before anything trains, a
//! read-only sweep CSV is refused before a cell runs and kept, a stored fleet it may not
//! read is a clean error, and a character device is written in place.

use crate::common::{TempDir, stderr, stdout};
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The account the tests switch to when they run as root.
const NOBODY: &str = "65534";

/// A folder an unprivileged user can work in: the binary (hard-linked, or copied when the
/// build folder is on another file system), the warehouse2 world and the warehouse
/// experiment, a folder `ro` it may not write and a folder `out` it may.
struct Sandbox {
    dir: TempDir,
    binary: PathBuf,
    as_root: bool,
}

impl Sandbox {
    fn new(tag: &str) -> Sandbox {
        let dir = TempDir::new(tag);
        let root = crate::common::checkout();
        for (from, to) in [
            ("scenarios/warehouse2.toml", "scenarios/warehouse2.toml"),
            (
                "assets/layouts/warehouse2.txt",
                "assets/layouts/warehouse2.txt",
            ),
            ("experiments/warehouse.toml", "experiments/warehouse.toml"),
        ] {
            let to = dir.path().join(to);
            std::fs::create_dir_all(to.parent().unwrap()).unwrap();
            std::fs::copy(root.join(from), to).unwrap();
        }
        let binary = dir.path().join("fleetcredit");
        let built = Path::new(env!("CARGO_BIN_EXE_fleetcredit"));
        if std::fs::hard_link(built, &binary).is_err() {
            std::fs::copy(built, &binary).unwrap();
        }
        for (name, mode) in [("ro", 0o555), ("out", 0o777)] {
            let sub = dir.path().join(name);
            std::fs::create_dir(&sub).unwrap();
            std::fs::set_permissions(&sub, std::fs::Permissions::from_mode(mode)).unwrap();
        }
        std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o755)).unwrap();
        // Who the tests run as: the owner of a file they create.
        let probe = dir.write("probe", "");
        let as_root = std::fs::metadata(&probe).unwrap().uid() == 0;
        Sandbox {
            dir,
            binary,
            as_root,
        }
    }

    fn path(&self, name: &str) -> String {
        self.dir.path().join(name).display().to_string()
    }

    /// Runs the binary in the sandbox as an unprivileged user.
    fn run(&self, args: &[&str]) -> Output {
        let mut command = if self.as_root {
            let mut c = Command::new("setpriv");
            c.args([
                &format!("--reuid={NOBODY}"),
                &format!("--regid={NOBODY}"),
                "--clear-groups",
                "--",
            ])
            .arg(&self.binary);
            c
        } else {
            Command::new(&self.binary)
        };
        let out = command
            .args(args)
            .current_dir(self.dir.path())
            .output()
            .expect("setpriv (util-linux) runs the binary as an unprivileged user");
        let err = stderr(&out);
        assert!(!err.contains("setpriv:"), "setpriv failed: {err}");
        out
    }
}

/// A short warehouse2 training of the shared reward, then `extra`.
fn train_args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![
        "--scenario",
        "warehouse2",
        "--credit",
        "shared",
        "--budgets",
        "2",
        "--eval-episodes",
        "1",
    ];
    args.extend_from_slice(extra);
    args
}

/// Asserts a clean failure before any result: non-zero exit, no panic, nothing on stdout.
fn refused(out: &Output) -> String {
    let err = stderr(out);
    assert!(!out.status.success(), "ran: {}", stdout(out));
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        stdout(out).is_empty(),
        "trained before refusing: {}",
        stdout(out)
    );
    err
}

#[test]
fn outputs_the_user_may_not_write_are_refused_before_anything_trains() {
    let sandbox = Sandbox::new("unprivileged-outputs");
    for (flag, path) in [
        ("--json", "ro/report.json"),
        ("--save-policy", "ro/policies"),
        ("--record", "ro/run.rrd"),
    ] {
        let out = sandbox.run(&train_args(&[flag, path]));
        let err = refused(&out);
        assert!(
            err.contains(path) && err.contains("Permission denied"),
            "{flag}: {err}"
        );
    }
    let left: Vec<_> = std::fs::read_dir(sandbox.path("ro")).unwrap().collect();
    assert!(
        left.is_empty(),
        "files left in the read-only folder: {left:?}"
    );
    // The same outputs in a folder it may write are written.
    let out = sandbox.run(&train_args(&[
        "--json",
        "out/report.json",
        "--save-policy",
        "out/policies",
    ]));
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(Path::new(&sandbox.path("out/report.json")).is_file());
    assert!(Path::new(&sandbox.path("out/policies/shared.json")).is_file());
}

#[test]
fn a_read_only_sweep_csv_is_refused_before_a_cell_runs_and_kept() {
    let sandbox = Sandbox::new("unprivileged-sweep");
    let csv = sandbox.dir.path().join("out/rows.csv");
    let sweep = |budgets: &str| {
        sandbox.run(&[
            "sweep",
            "--scenario",
            "warehouse2",
            "--credit",
            "shared",
            "--budgets",
            budgets,
            "--seeds",
            "3..5",
            "--csv",
            "out/rows.csv",
        ])
    };
    let first = sweep("2");
    assert!(first.status.success(), "{}", stderr(&first));
    let before = std::fs::read(&csv).unwrap();
    std::fs::set_permissions(&csv, std::fs::Permissions::from_mode(0o444)).unwrap();
    // Another budget: a cell to run, refused before it runs.
    let out = sweep("2,3");
    let err = refused(&out);
    assert!(
        err.contains("out/rows.csv") && err.contains("Permission denied"),
        "{err}"
    );
    assert_eq!(std::fs::read(&csv).unwrap(), before, "the CSV is kept");
}

#[test]
fn a_stored_fleet_the_user_may_not_read_is_a_clean_error() {
    let sandbox = Sandbox::new("unprivileged-fleet");
    let saved = sandbox.run(&train_args(&["--save-policy", "out/policies"]));
    assert!(saved.status.success(), "{}", stderr(&saved));
    let file = sandbox.dir.path().join("out/policies/shared.json");
    std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o000)).unwrap();
    let out = sandbox.run(&[
        "--scenario",
        "warehouse2",
        "--credit",
        "shared",
        "--eval-episodes",
        "1",
        "--load-policy",
        "out/policies",
    ]);
    let err = refused(&out);
    assert!(
        err.contains("shared.json") && err.contains("Permission denied"),
        "{err}"
    );
}

#[test]
fn a_character_device_output_is_written_in_place() {
    let sandbox = Sandbox::new("unprivileged-device");
    let out = sandbox.run(&train_args(&["--json", "/dev/null"]));
    assert!(out.status.success(), "{}", stderr(&out));
    let meta = std::fs::metadata("/dev/null").unwrap();
    assert!(
        std::os::unix::fs::FileTypeExt::is_char_device(&meta.file_type()),
        "/dev/null is no longer a device"
    );
}
