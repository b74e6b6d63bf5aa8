//! The recorder, on the rerun SDK.

use super::blueprint::{self, RecordedFleet};
use super::{EpisodeCapture, StateCode};
use crate::detect::Flag;
use crate::files::AtomicFile;
use crate::scenario::{CellKind, Layout};
use rerun::blueprint::BlueprintActivation;
use rerun::log::TimeColumn;
use rerun::{
    Arrows2D, Boxes2D, Color, LineStrips2D, Points2D, RecordingStream, Scalars, SeriesLines,
    SeriesPoints, StateChange, StateConfiguration, TextLog,
};
use std::path::{Path, PathBuf};

fn color(code: StateCode) -> Color {
    rgb(code.rgb())
}

fn rgb([r, g, b]: crate::palette::Rgb) -> Color {
    Color::from_rgb(r, g, b)
}

/// A recording could not be made or finished.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The recording file cannot be created or its stream started.
    #[error("cannot record to {}", .path.display())]
    Open {
        /// The recording file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Logging to the recording, flushing it or putting the file in place failed.
    #[error("recording to {}: {message}", .path.display())]
    Write {
        /// The recording file.
        path: PathBuf,
        /// The first error, as text.
        message: String,
    },
}

/// An open recording. The first logging error is kept and reported by [`Recorder::finish`];
/// recording never changes what is simulated.
pub struct Recorder {
    /// The episodes (application `fleetcredit`, timeline `sim_time`).
    rec: RecordingStream,
    /// The training curves, a recording of their own (application `fleetcredit-training`,
    /// timeline `episode`), kept in memory and written into the same file at the end.
    training: RecordingStream,
    training_storage: rerun::sink::MemorySinkStorage,
    /// What the blueprints lay out: the fleets recorded and the modules' curves.
    fleets: Vec<RecordedFleet>,
    modules: Vec<String>,
    /// The training metrics logged, in the order the blueprint stacks them.
    metrics: Vec<&'static str>,
    /// Entities whose series names are logged.
    named: Vec<String>,
    path: PathBuf,
    /// The file being written, renamed over `path` by [`Recorder::finish`] (none in memory).
    file: Option<AtomicFile>,
    error: Option<String>,
}

impl Recorder {
    /// Starts a recording for `path` (a missing folder or an unwritable path fails here,
    /// before any work). It is written beside `path` and replaces it only when finished, so an
    /// interrupted run leaves any earlier recording as it was.
    pub fn to_file(path: &Path) -> Result<Recorder, RecordError> {
        let file = AtomicFile::create(path).map_err(|source| RecordError::Open {
            path: path.to_path_buf(),
            source,
        })?;
        let Some(temp) = file.temp_path() else {
            return Err(RecordError::Open {
                path: path.to_path_buf(),
                source: std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "is a device or FIFO: a recording is written to a file",
                ),
            });
        };
        let rec = rerun::RecordingStreamBuilder::new("fleetcredit")
            .save(temp)
            .map_err(|e| RecordError::Open {
                path: path.to_path_buf(),
                source: std::io::Error::other(e.to_string()),
            })?;
        Ok(Recorder::with_streams(rec, path.to_path_buf(), Some(file)))
    }

    /// A recording kept in memory (for tests); `take()` the storage after [`Recorder::finish`].
    pub fn in_memory() -> (Recorder, rerun::sink::MemorySinkStorage) {
        let (rec, storage) = rerun::RecordingStreamBuilder::new("fleetcredit")
            .memory()
            .expect("an in-memory recording always opens");
        (
            Recorder::with_streams(rec, PathBuf::from("<memory>"), None),
            storage,
        )
    }

    fn with_streams(rec: RecordingStream, path: PathBuf, file: Option<AtomicFile>) -> Recorder {
        let (training, training_storage) =
            rerun::RecordingStreamBuilder::new("fleetcredit-training")
                .memory()
                .expect("an in-memory recording always opens");
        Recorder {
            rec,
            training,
            training_storage,
            fleets: Vec::new(),
            modules: Vec::new(),
            metrics: Vec::new(),
            named: Vec::new(),
            path,
            file,
            error: None,
        }
    }

    /// Writes what the training recording holds so far into the file.
    fn forward_training(&mut self) {
        if let (Err(e), None) = (self.training.flush_blocking(), &self.error) {
            self.error = Some(e.to_string());
        }
        for msg in self.training_storage.take() {
            self.rec.record_msg(msg);
        }
    }

    fn check(&mut self, r: rerun::RecordingStreamResult<()>) {
        if let (Err(e), None) = (r, &self.error) {
            self.error = Some(e.to_string());
        }
    }

    /// Names the series `entity` of `module`'s `metric` the first time it is logged.
    fn name_series(&mut self, module: &str, metric: &'static str, entity: &str, label: &str) {
        if !self.modules.iter().any(|m| m == module) {
            self.modules.push(module.to_string());
        }
        if !self.metrics.contains(&metric) {
            self.metrics.push(metric);
        }
        if !self.named.iter().any(|e| e == entity) {
            self.named.push(entity.to_string());
            // The module's colour, the same as in every figure.
            let lines = SeriesLines::new()
                .with_names([label])
                .with_colors([rgb(crate::palette::fleet(module))]);
            let r = self.training.log_static(entity, &lines);
            self.check(r);
        }
    }

    /// One point of a module's fidelity curve (Spearman's correlation of its credit with
    /// each ground truth) on the `episode` timeline: `training/<module>/fidelity/<truth>`.
    pub fn fidelity_point(&mut self, module: &str, episodes: usize, truths: &[(&str, f64)]) {
        self.training.set_time_sequence("episode", episodes as i64);
        for &(truth, value) in truths {
            let entity = format!("training/{module}/fidelity/{truth}");
            self.name_series(module, "fidelity", &entity, &format!("{module} vs {truth}"));
            let r = self.training.log(entity, &Scalars::single(value));
            self.check(r);
        }
    }

    /// One point of a module's training curves on the `episode` timeline.
    pub fn training_point(
        &mut self,
        module: &str,
        episodes: usize,
        mean_return: f64,
        orders_per_hour: f64,
        freeloaders: f64,
    ) {
        for name in ["return", "orders_per_hour", "freeloaders"] {
            self.name_series(module, name, &format!("training/{module}/{name}"), module);
        }
        self.training.set_time_sequence("episode", episodes as i64);
        for (name, v) in [
            ("return", mean_return),
            ("orders_per_hour", orders_per_hour),
            ("freeloaders", freeloaders),
        ] {
            let r = self
                .training
                .log(format!("training/{module}/{name}"), &Scalars::single(v));
            self.check(r);
        }
    }

    /// The static layout under `<root>/world`.
    fn layout(&mut self, root: &str, layout: &Layout) {
        let kinds = [
            ("walls", CellKind::Wall, [70, 70, 80]),
            ("racks", CellKind::Rack, [140, 100, 60]),
            ("pack_station", CellKind::PackStation, [90, 60, 150]),
            ("pick_faces", CellKind::PickFace, [200, 190, 150]),
            ("drop_points", CellKind::DropPoint, [150, 110, 220]),
            ("charging_pads", CellKind::ChargingPad, [60, 200, 120]),
        ];
        for (name, kind, [r, g, b]) in kinds {
            let color = Color::from_rgb(r, g, b);
            let cells: Vec<(f32, f32)> = (0..layout.height)
                .flat_map(|row| {
                    (0..layout.width).map(move |col| crate::scenario::Cell { col, row })
                })
                .filter(|c| layout.kind(*c) == kind)
                .map(|c| c.center())
                .collect();
            let labels: Vec<String> = match kind {
                CellKind::DropPoint => (0..cells.len()).map(|i| format!("drop {i}")).collect(),
                CellKind::ChargingPad => (0..cells.len()).map(|i| format!("pad {i}")).collect(),
                _ => vec![name.trim_end_matches('s').replace('_', " "); cells.len()],
            };
            let boxes = Boxes2D::from_centers_and_half_sizes(
                cells.iter().copied(),
                vec![(0.5, 0.5); cells.len()],
            )
            .with_colors(vec![color; cells.len()])
            .with_labels(labels)
            .with_show_labels(matches!(kind, CellKind::DropPoint | CellKind::ChargingPad));
            let r = self.rec.log_static(format!("{root}/world/{name}"), &boxes);
            self.check(r);
        }
    }

    /// Records one captured episode of a fleet under `root`, with the detector's flags and,
    /// for trained fleets, the module's credit signal per decision and robot (`t * n + i`).
    pub fn episode(
        &mut self,
        layout: &Layout,
        root: &str,
        capture: &EpisodeCapture,
        flags: &[Flag],
        credit: Option<&[f32]>,
    ) {
        // The training curves go first, so the file opens on the episodes.
        self.forward_training();
        self.layout(root, layout);
        let result = self.send_episode(root, capture, flags, credit);
        self.check(result);
        self.fleets.push(RecordedFleet {
            root: root.to_string(),
            robots: capture.robots.len(),
            credit: credit.is_some(),
        });
    }

    /// Rows are sent as columns, one message per entity.
    fn send_episode(
        &self,
        root: &str,
        capture: &EpisodeCapture,
        flags: &[Flag],
        credit: Option<&[f32]>,
    ) -> rerun::RecordingStreamResult<()> {
        let rec = &self.rec;
        let n = capture.robots.len();
        let time = |t: &[f64]| [TimeColumn::new_duration_secs("sim_time", t.iter().copied())];
        for (id, (pose, r)) in capture.poses.iter().zip(&capture.robots).enumerate() {
            let flagged = flags.iter().any(|f| f.robot == id);
            let shown = |codes: &[StateCode]| -> Vec<StateCode> {
                codes.iter().map(|c| c.shown(flagged)).collect()
            };
            let pose_states = shown(&pose.states);
            let decision_states = shown(&r.states);
            let base = format!("{root}/robots/{id}");
            // The map's label is the id alone: the view's title names the fleet.
            let labels = vec![format!("{id}"); pose.times.len()];
            // Each series is named once, by its robot, in the robot's colour (the same in
            // every fleet); credit exists only at the robot's choices, so it is points.
            let robot_color = rgb(crate::palette::robot(id));
            for leaf in ["battery", "state"] {
                rec.log_static(
                    format!("{base}/{leaf}"),
                    &SeriesLines::new()
                        .with_names([format!("robot {id}")])
                        .with_colors([robot_color]),
                )?;
            }
            rec.log_static(
                format!("{base}/credit"),
                &SeriesPoints::new()
                    .with_names([format!("robot {id}")])
                    .with_colors([robot_color]),
            )?;
            // The state lane in the map's colours.
            rec.log_static(
                format!("{base}/phase"),
                &StateConfiguration::new()
                    .with_values(StateCode::ALL.map(StateCode::name))
                    .with_colors(StateCode::ALL.map(color)),
            )?;
            // The robot's phase as a state lane: a row where it changes.
            let mut phase_times = Vec::new();
            let mut phases = Vec::new();
            for (&t, &code) in r.times.iter().zip(&r.states) {
                if phases.last() != Some(&code.name()) {
                    phase_times.push(t);
                    phases.push(code.name());
                }
            }
            rec.send_columns(
                format!("{base}/phase"),
                time(&phase_times),
                serialized(
                    StateChange::update_fields()
                        .with_state(phases)
                        .columns_of_unit_batches(),
                )?,
            )?;
            rec.send_columns(
                format!("{base}/footprint"),
                time(&pose.times),
                serialized(
                    LineStrips2D::update_fields()
                        .with_strips(pose.footprints.iter().map(|f| f.to_vec()))
                        .with_colors(pose_states.iter().map(|&c| color(c)))
                        .with_labels(labels)
                        .columns_of_unit_batches(),
                )?,
            )?;
            rec.send_columns(
                format!("{base}/heading"),
                time(&pose.times),
                serialized(
                    Arrows2D::update_fields()
                        .with_vectors(pose.headings.iter().copied())
                        .with_origins(pose.origins.iter().copied())
                        .with_colors(pose_states.iter().map(|&c| color(c)))
                        .columns_of_unit_batches(),
                )?,
            )?;
            rec.send_columns(
                format!("{base}/path"),
                time(&r.times),
                serialized(
                    LineStrips2D::update_fields()
                        .with_strips(r.paths.iter().cloned())
                        .with_colors(decision_states.iter().map(|&c| color(c)))
                        .columns_of_unit_batches(),
                )?,
            )?;
            let state: Vec<f64> = decision_states.iter().map(|&c| c as u8 as f64).collect();
            let (credit_times, credit_values): (Vec<f64>, Vec<f64>) = match credit {
                Some(credit) => r
                    .choices
                    .iter()
                    .map(|&(t, step)| (t, credit[step * n + id] as f64))
                    .unzip(),
                None => (Vec::new(), Vec::new()),
            };
            for (leaf, times, values) in [
                ("battery", &r.times, &r.battery),
                ("state", &r.times, &state),
                ("credit", &credit_times, &credit_values),
            ] {
                if !values.is_empty() {
                    send_scalars(rec, format!("{base}/{leaf}"), times, values)?;
                }
            }
        }
        let team = &capture.team;
        let lengths: Vec<usize> = team.pending.iter().map(Vec::len).collect();
        rec.send_columns(
            format!("{root}/orders/pending"),
            time(&team.times),
            serialized(
                Points2D::update_fields()
                    .with_positions(team.pending.iter().flatten().copied())
                    .columns(lengths),
            )?,
        )?;
        for (leaf, values) in [("reward", &team.reward), ("completed", &team.completed)] {
            send_scalars(
                rec,
                format!("{root}/team/{leaf}"),
                &team.reward_times,
                values,
            )?;
        }
        let mut events: Vec<(f64, String, &str)> = team
            .events
            .iter()
            .map(|(t, text)| (*t, text.clone(), "INFO"))
            .collect();
        for f in flags {
            let marginal = f
                .knockout_marginal
                .map_or(String::new(), |k| format!(", knockout marginal {k:+.2}"));
            let text = format!(
                "robot {} flagged as a freeloader: idle {:.0}% of the time orders were pending{marginal}",
                f.robot,
                100.0 * f.idle_fraction
            );
            events.push((capture.end_s, text, "WARN"));
        }
        let event_times: Vec<f64> = events.iter().map(|e| e.0).collect();
        rec.send_columns(
            format!("{root}/events"),
            time(&event_times),
            serialized(
                TextLog::update_fields()
                    .with_many_text(events.iter().map(|e| e.1.clone()))
                    .with_many_level(events.iter().map(|e| e.2))
                    .columns_of_unit_batches(),
            )?,
        )?;
        Ok(())
    }

    /// Flushes the recording; reports the first error met while recording.
    pub fn finish(mut self) -> Result<(), RecordError> {
        // The layouts the file opens with, then the training curves' own recording.
        let activation = BlueprintActivation {
            make_active: true,
            make_default: true,
        };
        // The training recording's layout first: the viewer opens on the last one sent.
        if !self.modules.is_empty() {
            let r =
                blueprint::training(&self.modules, &self.metrics).send(&self.training, activation);
            self.check(r);
        }
        self.forward_training();
        if !self.fleets.is_empty() {
            let r = blueprint::episodes(&self.fleets).send(&self.rec, activation);
            self.check(r);
        }
        let flushed = self.rec.flush_blocking().map_err(|e| e.to_string());
        // Closing the stream closes its file; then the whole file takes the target's place.
        drop(self.rec);
        let committed = match (self.error, flushed) {
            (Some(message), _) | (None, Err(message)) => Err(message),
            (None, Ok(())) => self
                .file
                .map_or(Ok(()), AtomicFile::commit)
                .map_err(|e| e.to_string()),
        };
        committed.map_err(|message| RecordError::Write {
            path: self.path,
            message,
        })
    }
}

/// One scalar series on `sim_time`, one message.
fn send_scalars(
    rec: &RecordingStream,
    path: String,
    times: &[f64],
    values: &[f64],
) -> rerun::RecordingStreamResult<()> {
    rec.send_columns(
        path,
        [TimeColumn::new_duration_secs(
            "sim_time",
            times.iter().copied(),
        )],
        serialized(
            Scalars::update_fields()
                .with_scalars(values.iter().copied())
                .columns_of_unit_batches(),
        )?,
    )
}

/// Serialisation errors as recording errors.
fn serialized<T>(r: Result<T, rerun::SerializationError>) -> rerun::RecordingStreamResult<T> {
    r.map_err(rerun::RecordingStreamError::from)
}
