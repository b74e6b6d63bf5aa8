//! A sweep's CSV: one line per run, appended whole as each run finishes. An existing file with
//! the same header is resumed: its runs are kept, and a half line a killed run left at the end
//! is dropped. The command line's `sweep`, its `--cell` and the Python package's Ray driver
//! all write through it, so their files are the same row for row.

use super::sweep::SweepRow;
use crate::files::{read_bounded, write_atomic};
use crate::scenario::{UnknownCreditKind, limits};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The first line of every sweep CSV.
pub const SWEEP_HEADER: &str = "scenario,version,module,episodes,seed,freeloaders,orders_per_hour,return,train_seconds,freeloaders_at_0_2,freeloaders_at_0_4,idle_fractions,decisions_played,decisions_simulated";

/// Why a sweep CSV cannot be read or written.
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

/// A sweep CSV open for appending.
pub struct SweepCsv {
    path: PathBuf,
    file: std::fs::File,
}

impl SweepCsv {
    /// Opens (or creates) the CSV for runs in world `scenario` at `version`, and returns the
    /// runs already in it; a run of another world is an error.
    pub fn open(
        path: &Path,
        scenario: &str,
        version: u32,
    ) -> Result<(SweepCsv, Vec<SweepRow>), SweepCsvError> {
        let io = |source| SweepCsvError::Io {
            path: path.to_path_buf(),
            source,
        };
        let resume = |message: String| SweepCsvError::Resume {
            path: path.to_path_buf(),
            message,
        };
        let mut rows = Vec::new();
        match std::fs::metadata(path) {
            Ok(_) => {
                let text = read_bounded(path, limits::MAX_SWEEP_CSV_BYTES).map_err(io)?;
                let mut lines = text.split_inclusive('\n');
                if lines.next().map(str::trim_end) != Some(SWEEP_HEADER) {
                    return Err(resume(format!(
                        "exists but is not a sweep CSV (its first line is not `{SWEEP_HEADER}`); \
                         name another file or remove it"
                    )));
                }
                let mut complete = true;
                for (k, line) in lines.enumerate() {
                    if !line.ends_with('\n') {
                        complete = false; // a half row from a killed run
                        break;
                    }
                    let row = parse_row(line.trim_end())
                        .map_err(|e| resume(format!("line {}: {e}", k + 2)))?;
                    if (row.scenario.as_str(), row.version) != (scenario, version) {
                        return Err(resume(format!(
                            "line {}: a run of {} version {}, not of {scenario} version {version}; name another file",
                            k + 2,
                            row.scenario,
                            row.version
                        )));
                    }
                    rows.push(row);
                }
                if !complete {
                    let mut whole = format!("{SWEEP_HEADER}\n");
                    rows.iter().for_each(|r| whole += &row_line(r));
                    write_atomic(path, whole.as_bytes()).map_err(io)?;
                }
            }
            Err(_) => write_atomic(path, format!("{SWEEP_HEADER}\n").as_bytes()).map_err(io)?,
        }
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(io)?;
        Ok((
            SweepCsv {
                path: path.to_path_buf(),
                file,
            },
            rows,
        ))
    }

    /// Appends one run as one write, synced.
    pub fn append(&mut self, row: &SweepRow) -> Result<(), SweepCsvError> {
        self.file
            .write_all(row_line(row).as_bytes())
            .and_then(|_| self.file.sync_data())
            .map_err(|source| SweepCsvError::Io {
                path: self.path.clone(),
                source,
            })
    }
}

/// One run as a CSV line (with its newline).
pub fn row_line(row: &SweepRow) -> String {
    let idle: Vec<String> = row
        .idle_fractions
        .iter()
        .map(|f| format!("{f:.4}"))
        .collect();
    format!(
        "{},{},{},{},{},{},{:.2},{:.3},{:.3},{},{},{},{},{}\n",
        row.scenario,
        row.version,
        row.module,
        row.episodes,
        row.seed,
        row.freeloaders,
        row.orders_per_hour,
        row.team_return,
        row.train_seconds,
        row.freeloaders_at_0_2,
        row.freeloaders_at_0_4,
        idle.join(";"),
        row.decisions_played,
        row.decisions_simulated
    )
}

/// A CSV line (without its newline) as a run.
pub fn parse_row(line: &str) -> Result<SweepRow, String> {
    let all: Vec<&str> = line.split(',').collect();
    if all.len() != 14 {
        return Err(format!("expected 14 fields, found {}", all.len()));
    }
    let bad = |what: &str| format!("`{line}`: {what} is not a number");
    let f = &all[2..];
    Ok(SweepRow {
        scenario: all[0].to_string(),
        version: all[1].parse().map_err(|_| bad("version"))?,
        module: f[0].parse().map_err(|e: UnknownCreditKind| e.to_string())?,
        episodes: f[1].parse().map_err(|_| bad("episodes"))?,
        seed: f[2].parse().map_err(|_| bad("seed"))?,
        freeloaders: f[3].parse().map_err(|_| bad("freeloaders"))?,
        orders_per_hour: f[4].parse().map_err(|_| bad("orders_per_hour"))?,
        team_return: f[5].parse().map_err(|_| bad("return"))?,
        train_seconds: f[6].parse().map_err(|_| bad("train_seconds"))?,
        freeloaders_at_0_2: f[7].parse().map_err(|_| bad("freeloaders_at_0_2"))?,
        freeloaders_at_0_4: f[8].parse().map_err(|_| bad("freeloaders_at_0_4"))?,
        idle_fractions: f[9]
            .split(';')
            .map(|x| x.parse().map_err(|_| bad("idle_fractions")))
            .collect::<Result<_, _>>()?,
        decisions_played: f[10].parse().map_err(|_| bad("decisions_played"))?,
        decisions_simulated: f[11].parse().map_err(|_| bad("decisions_simulated"))?,
    })
}
