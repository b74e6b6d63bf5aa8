//! A sweep's CSV: one line per run, appended whole as each run finishes. An existing file with
//! the same header is resumed: its runs are kept, and a half line a killed run left at the end
//! is dropped. The command line's `sweep`, its `--cell` and the Python package's Ray driver
//! all write through it, so their files are the same row for row.

use super::sweep::SweepRow;
use crate::detect::Detector;
use crate::experiment::TrainingConfig;
use crate::scenario::ScenarioConfig;
use crate::scenario::{UnknownCreditKind, limits};
use std::io::Read;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The first line of every sweep CSV.
pub const SWEEP_HEADER: &str = "scenario,version,settings,module,episodes,seed,freeloaders,idle_robots,orders_per_hour,return,train_seconds,idle_fractions,knockout_marginals,decisions_played,decisions_simulated";

/// Why a sweep's or tune's CSV cannot be read or written.
#[derive(Debug, thiserror::Error)]
pub enum SweepCsvError {
    /// The file cannot be opened, read or written.
    #[error("cannot write {}", .path.display())]
    Io {
        /// The CSV file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// An existing file cannot be resumed: another header, another world, or a malformed line.
    #[error("{}: {message}", .path.display())]
    Resume {
        /// The CSV file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
}

/// What a sweep's runs were made under: the world, its version, and a fingerprint of every
/// setting that changes a run's figures besides its module, budget and training seed (the
/// world's values, the learner's settings, the detector's rule, the evaluation seed
/// and episodes). A resume takes only rows made under the same.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunsOf {
    /// The scenario's name.
    pub scenario: String,
    /// The scenario's version.
    pub version: u32,
    /// 16 hexadecimal digits (FNV-1a of the settings as JSON).
    pub settings: String,
}

impl RunsOf {
    /// What runs of `world` trained with `t` and evaluated by `detector` on `eval_seeds` are
    /// made under.
    pub fn new(
        world: &ScenarioConfig,
        t: &TrainingConfig,
        detector: Detector,
        eval_seeds: &[u64],
    ) -> RunsOf {
        // The modules and the budget are each row's own.
        let mut learner = t.clone();
        learner.credit.clear();
        learner.episodes = 0;
        learner.eval_episodes = eval_seeds.len();
        let mut judged = serde_json::json!({
            "rule": detector.rule,
            "idle_threshold": detector.idle_threshold,
            "contribution_threshold": detector.contribution_threshold,
        });
        // Zone-scoped knockouts can move a marginal (where zones meet); the whole world's
        // leave the fingerprints made before the setting existed as they were.
        if !detector.scope.is_fleet() {
            judged["scope"] = serde_json::json!(detector.scope);
        }
        let text = serde_json::json!({
            "world": world,
            "training": learner,
            "detector": judged,
            "eval_seed": eval_seeds.first(),
        })
        .to_string();
        // FNV-1a, 64 bits: stable across builds and machines, unlike std's hasher.
        let hash = text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        });
        RunsOf {
            scenario: world.name.clone(),
            version: world.version,
            settings: format!("{hash:016x}"),
        }
    }

    /// Refuses a row made under another world, version or settings than these (for a file
    /// of `job`'s runs), with the message that says which.
    pub fn admits(
        &self,
        scenario: &str,
        version: u32,
        settings: &str,
        job: &str,
    ) -> Result<(), String> {
        if (scenario, version) != (self.scenario.as_str(), self.version) {
            return Err(format!(
                "a run of {} version {version}, not of {} version {}; name another file",
                limits::excerpt(scenario),
                self.scenario,
                self.version
            ));
        }
        if settings != self.settings {
            return Err(format!(
                "a run made under other settings (fingerprint {}, this {job}'s is {}: another evaluation seed, evaluation episode count, learner setting, detector setting or world value); name another file",
                limits::excerpt(settings),
                self.settings
            ));
        }
        Ok(())
    }
}

/// A CSV of runs open for appending, a sweep's or a tune's: one writer holds its lock while it
/// is open, each run is one line appended whole and synced, and a half line a killed writer
/// left at the end is cut when it is opened.
pub struct RunsFile {
    path: PathBuf,
    file: std::fs::File,
}

impl RunsFile {
    /// Opens (or creates) the CSV at `path` whose first line is `header`, giving every whole
    /// line after it to `line` (its line number and its text without the newline; an error
    /// there refuses the file, naming the line). `what` names the job in messages ("sweep",
    /// "tune"). With `wait`, another holder's lock is waited for instead of refused.
    pub fn open(
        path: &Path,
        header: &str,
        what: &str,
        wait: bool,
        mut line: impl FnMut(usize, &str) -> Result<(), String>,
    ) -> Result<RunsFile, SweepCsvError> {
        let io = |source| SweepCsvError::Io {
            path: path.to_path_buf(),
            source,
        };
        let resume = |message: String| SweepCsvError::Resume {
            path: path.to_path_buf(),
            message,
        };
        // A FIFO, device or folder is refused before it is opened (opening a FIFO blocks);
        // a symbolic link is followed.
        if let Ok(meta) = std::fs::metadata(path)
            && !meta.is_file()
        {
            return Err(io(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "not a regular file",
            )));
        }
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .append(true)
            .create(true)
            .open(path)
            .map_err(io)?;
        // One writer at a time: the lock is held while the CSV is open, so two jobs on one
        // file neither run a run twice nor lose a row.
        let locked = match wait {
            true => file.lock().map_err(std::fs::TryLockError::Error),
            false => file.try_lock(),
        };
        match locked {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(resume(format!(
                    "another {what} has it open (it holds the file's lock); wait for it to finish or name another file"
                )));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io(e)),
        }
        if file.metadata().map_err(io)?.len() > limits::MAX_SWEEP_CSV_BYTES {
            return Err(resume(format!(
                "is larger than the {} bytes a {what} CSV may be",
                limits::MAX_SWEEP_CSV_BYTES
            )));
        }
        let mut text = String::new();
        file.read_to_string(&mut text).map_err(io)?;
        let opened = |file| RunsFile {
            path: path.to_path_buf(),
            file,
        };
        if text.is_empty() || text == header {
            // New, or a header a kill cut before its newline: the header, whole.
            let missing = &format!("{header}\n")[text.len()..];
            file.write_all(missing.as_bytes())
                .and_then(|_| file.sync_data())
                .map_err(io)?;
            return Ok(opened(file));
        }
        let mut lines = text.split_inclusive('\n');
        if lines.next() != Some(&format!("{header}\n")) {
            return Err(resume(format!(
                "exists but is not a {what} CSV (its first line is not `{header}`); \
                 name another file or remove it"
            )));
        }
        let mut whole = header.len() + 1;
        for (k, text) in lines.enumerate() {
            if !text.ends_with('\n') {
                break; // a half row from a killed run
            }
            let at = k + 2;
            line(at, text.trim_end()).map_err(|e| resume(format!("line {at}: {e}")))?;
            whole += text.len();
        }
        if whole < text.len() {
            // Cut the half row, in place (the lock stays on this file).
            file.set_len(whole as u64)
                .and_then(|_| file.sync_data())
                .map_err(io)?;
        }
        Ok(opened(file))
    }

    /// The file's path, as it was named.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one line (with its newline) as one write, synced.
    pub fn append(&mut self, line: &str) -> Result<(), SweepCsvError> {
        self.file
            .write_all(line.as_bytes())
            .and_then(|_| self.file.sync_data())
            .map_err(|source| SweepCsvError::Io {
                path: self.path.clone(),
                source,
            })
    }
}

/// A sweep CSV open for appending.
pub struct SweepCsv(RunsFile);

impl SweepCsv {
    /// Opens (or creates) the CSV for runs in world `scenario` at `version`, and returns the
    /// runs already in it; a run of another world is an error, and so is a CSV another sweep
    /// holds open (its lock): a sweep holds its CSV while it runs.
    pub fn open(path: &Path, of: &RunsOf) -> Result<(SweepCsv, Vec<SweepRow>), SweepCsvError> {
        Self::open_locked(path, of, false)
    }

    /// [`SweepCsv::open`], waiting for another holder's lock instead of refusing: for writers
    /// that hold the CSV only to read it or to append one row (a sweep's `--cell`, the Ray
    /// driver), so many of them share one file.
    pub fn open_waiting(
        path: &Path,
        of: &RunsOf,
    ) -> Result<(SweepCsv, Vec<SweepRow>), SweepCsvError> {
        Self::open_locked(path, of, true)
    }

    fn open_locked(
        path: &Path,
        of: &RunsOf,
        wait: bool,
    ) -> Result<(SweepCsv, Vec<SweepRow>), SweepCsvError> {
        let mut rows: Vec<SweepRow> = Vec::new();
        let mut seen: Vec<usize> = Vec::new();
        let file = RunsFile::open(path, SWEEP_HEADER, "sweep", wait, |at, line| {
            let row = parse_row(line)?;
            of.admits(&row.scenario, row.version, &row.settings, "sweep")?;
            let same_run = |r: &SweepRow| {
                (r.module, r.episodes, r.seed) == (row.module, row.episodes, row.seed)
            };
            match rows.iter().position(same_run) {
                Some(i) if !same_figures(&rows[i], &row) => {
                    return Err(format!(
                        "the same run as line {} ({} {} seed {}) with different figures; remove one",
                        seen[i], row.module, row.episodes, row.seed
                    ));
                }
                // The same row twice: one run, kept once.
                Some(_) => {}
                None => {
                    rows.push(row);
                    seen.push(at);
                }
            }
            Ok(())
        })?;
        Ok((SweepCsv(file), rows))
    }

    /// Appends one run as one write, synced.
    pub fn append(&mut self, row: &SweepRow) -> Result<(), SweepCsvError> {
        self.0.append(&row_line(row))
    }
}

/// One run as a CSV line (with its newline).
pub fn row_line(row: &SweepRow) -> String {
    let list = |xs: &[f64], digits: usize| {
        xs.iter()
            .map(|x| format!("{x:.digits$}"))
            .collect::<Vec<_>>()
            .join(";")
    };
    format!(
        "{},{},{},{},{},{},{},{},{:.2},{:.3},{:.3},{},{},{},{}\n",
        row.scenario,
        row.version,
        row.settings,
        row.module,
        row.episodes,
        row.seed,
        row.freeloaders,
        row.idle_robots,
        row.orders_per_hour,
        row.team_return,
        row.train_seconds,
        list(&row.idle_fractions, 4),
        row.knockout_marginals
            .iter()
            .map(|k| k.map_or(String::new(), |k| format!("{k:.3}")))
            .collect::<Vec<_>>()
            .join(";"),
        row.decisions_played,
        row.decisions_simulated
    )
}

/// A CSV line (without its newline) as a run.
pub fn parse_row(line: &str) -> Result<SweepRow, String> {
    let all: Vec<&str> = line.split(',').collect();
    if all.len() != 15 {
        return Err(format!("expected 15 fields, found {}", all.len()));
    }
    let bad = |what: &str| format!("`{}`: {what} is not a number", limits::excerpt(line));
    let list = |field: &str, what: &str| -> Result<Vec<f64>, String> {
        field
            .split(';')
            .map(|x| x.parse().map_err(|_| bad(what)))
            .collect()
    };
    let f = &all[3..];
    SweepRow {
        scenario: all[0].to_string(),
        version: all[1].parse().map_err(|_| bad("version"))?,
        settings: all[2].to_string(),
        module: f[0].parse().map_err(|e: UnknownCreditKind| e.to_string())?,
        episodes: f[1].parse().map_err(|_| bad("episodes"))?,
        seed: f[2].parse().map_err(|_| bad("seed"))?,
        freeloaders: f[3].parse().map_err(|_| bad("freeloaders"))?,
        idle_robots: f[4].parse().map_err(|_| bad("idle_robots"))?,
        orders_per_hour: f[5].parse().map_err(|_| bad("orders_per_hour"))?,
        team_return: f[6].parse().map_err(|_| bad("return"))?,
        train_seconds: f[7].parse().map_err(|_| bad("train_seconds"))?,
        idle_fractions: list(f[8], "idle_fractions")?,
        // An empty entry: a robot not knocked out (`[detector] knockouts = "candidates"`).
        knockout_marginals: f[9]
            .split(';')
            .map(|x| match x {
                "" => Ok(None),
                x => x.parse().map(Some).map_err(|_| bad("knockout_marginals")),
            })
            .collect::<Result<_, _>>()?,
        decisions_played: f[10].parse().map_err(|_| bad("decisions_played"))?,
        decisions_simulated: f[11].parse().map_err(|_| bad("decisions_simulated"))?,
    }
    .checked()
    .map_err(|what| format!("`{}`: {what}", limits::excerpt(line)))
}

impl SweepRow {
    /// The row, if its figures are possible: finite, not negative, idle fractions in [0, 1],
    /// counts of robots within the fleet.
    fn checked(self) -> Result<SweepRow, String> {
        let robots = self.idle_fractions.len();
        if !(self.orders_per_hour.is_finite() && self.orders_per_hour >= 0.0) {
            return Err(format!(
                "orders_per_hour {} is impossible",
                self.orders_per_hour
            ));
        }
        if !self.team_return.is_finite() {
            return Err(format!("return {} is not finite", self.team_return));
        }
        if !(self.train_seconds.is_finite() && self.train_seconds >= 0.0) {
            return Err(format!(
                "train_seconds {} is impossible",
                self.train_seconds
            ));
        }
        if let Some(f) = self
            .idle_fractions
            .iter()
            .find(|f| !(0.0..=1.0).contains(*f))
        {
            return Err(format!("an idle fraction of {f} is outside [0, 1]"));
        }
        if self.knockout_marginals.len() != robots {
            return Err(format!(
                "{} knockout marginals for {robots} robots",
                self.knockout_marginals.len()
            ));
        }
        if let Some(k) = self
            .knockout_marginals
            .iter()
            .flatten()
            .find(|k| !k.is_finite())
        {
            return Err(format!("a knockout marginal of {k} is not finite"));
        }
        for (what, n) in [
            ("freeloaders", self.freeloaders),
            ("idle_robots", self.idle_robots),
        ] {
            if n > robots {
                return Err(format!("{what} {n} is more than the {robots} robots"));
            }
        }
        if self.freeloaders > self.idle_robots {
            return Err(format!(
                "{} freeloaders but only {} idle robots",
                self.freeloaders, self.idle_robots
            ));
        }
        Ok(self)
    }
}

/// Whether two rows of one run hold the same figures (the wall time aside, which a rerun
/// changes).
fn same_figures(a: &SweepRow, b: &SweepRow) -> bool {
    let mut b = b.clone();
    b.train_seconds = a.train_seconds;
    *a == b
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::DetectorConfig;
    use crate::scenario::{CounterfactualScope, Scenario};

    /// The detector's settings are in the fingerprint, its scope when it is `zone` (a
    /// zone-scoped run is not resumed as a whole-world one).
    #[test]
    fn the_fingerprint_changes_with_the_detectors_threshold_and_zone_scope() {
        let world = Scenario::load("warehouse8").unwrap().config;
        let t = TrainingConfig::default();
        let fleet = Detector::new(&DetectorConfig::default());
        let zone = Detector {
            scope: CounterfactualScope::Zone,
            ..fleet
        };
        let of = |d: Detector| RunsOf::new(&world, &t, d, &[1, 2]).settings;
        assert_ne!(of(fleet), of(zone));
        // (That the whole world's is the fingerprint made before the scope existed is
        // checked by resuming a shipped leaderboard CSV: tests/sweep_command.rs.)
        let other = Detector {
            idle_threshold: 0.2,
            ..fleet
        };
        assert_ne!(of(fleet), of(other));
    }

    /// The critic's steps are in the fingerprint (the default's absence keeps the shipped
    /// CSVs' fingerprints: tests/sweep_command.rs).
    #[test]
    fn the_fingerprint_changes_with_the_critics_steps() {
        let world = Scenario::load("warehouse8").unwrap().config;
        let t = TrainingConfig::default();
        let more = TrainingConfig {
            critic_steps: 2 * t.critic_steps,
            ..t.clone()
        };
        let d = Detector::new(&DetectorConfig::default());
        let of = |t: &TrainingConfig| RunsOf::new(&world, t, d, &[1, 2]).settings;
        assert_ne!(of(&t), of(&more));
    }
}
