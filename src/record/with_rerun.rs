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
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// The radius (m) of the disc drawn at a robot's centre: most of a 1 m cell.
const BODY_RADIUS_M: f32 = 0.42;
/// The radius (m) of a pending order's dot at its pick face.
const ORDER_RADIUS_M: f32 = 0.22;
/// The margin (m) of the transparent frame around each fleet's map.
const FRAME_MARGIN_M: f32 = 1.5;
/// Every fleet's pending orders in one colour.
const ORDER_COLOR: crate::palette::Rgb = [255, 235, 90];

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
    rec_storage: rerun::sink::MemorySinkStorage,
    /// The training curves, a recording of their own (application `fleetcredit-training`,
    /// timeline `episode`).
    training: RecordingStream,
    training_storage: rerun::sink::MemorySinkStorage,
    /// What the blueprints lay out: the fleets recorded and the modules' curves.
    fleets: Vec<RecordedFleet>,
    modules: Vec<String>,
    /// The training metrics logged, in the order the blueprint stacks them.
    metrics: Vec<String>,
    /// Entities whose series names are logged.
    named: Vec<String>,
    path: PathBuf,
    /// Where [`Recorder::finish`] puts the recordings that hold something.
    target: Target,
    error: Option<String>,
}

/// Where a finished recording goes.
enum Target {
    /// The file being written, renamed over the recording's path when finished.
    File(AtomicFile),
    /// Messages for a test to decode.
    Memory(MemoryRecording),
}

/// The messages of a recording finished in memory ([`Recorder::in_memory`]).
#[derive(Clone, Default)]
pub struct MemoryRecording(Arc<Mutex<Vec<rerun::log::LogMsg>>>);

impl MemoryRecording {
    /// The messages, in the order a file would hold them (empty before the recording is
    /// finished).
    pub fn take(&self) -> Vec<rerun::log::LogMsg> {
        std::mem::take(&mut self.0.lock().expect("no thread panics holding it"))
    }
}

impl Recorder {
    /// Starts a recording for `path` (a missing folder or an unwritable path fails here,
    /// before any work). It is written beside `path` and replaces it only when finished, so an
    /// interrupted run leaves any earlier recording as it was. The recordings are kept in
    /// memory until then; the file holds only those with something in them (a scripted run
    /// has no training curves, the fidelity job no episodes).
    pub fn to_file(path: &Path) -> Result<Recorder, RecordError> {
        let file = AtomicFile::create(path).map_err(|source| RecordError::Open {
            path: path.to_path_buf(),
            source,
        })?;
        if file.temp_path().is_none() {
            return Err(RecordError::Open {
                path: path.to_path_buf(),
                source: std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "is a device or FIFO: a recording is written to a file",
                ),
            });
        }
        Ok(Recorder::with_target(
            path.to_path_buf(),
            Target::File(file),
        ))
    }

    /// A recording kept in memory (for tests): its messages, once [`Recorder::finish`]ed.
    pub fn in_memory() -> (Recorder, MemoryRecording) {
        let messages = MemoryRecording::default();
        (
            Recorder::with_target(PathBuf::from("<memory>"), Target::Memory(messages.clone())),
            messages,
        )
    }

    fn with_target(path: PathBuf, target: Target) -> Recorder {
        let memory = |app: &'static str| {
            rerun::RecordingStreamBuilder::new(app)
                .memory()
                .expect("an in-memory recording always opens")
        };
        let (rec, rec_storage) = memory("fleetcredit");
        let (training, training_storage) = memory("fleetcredit-training");
        Recorder {
            rec,
            rec_storage,
            training,
            training_storage,
            fleets: Vec::new(),
            modules: Vec::new(),
            metrics: Vec::new(),
            named: Vec::new(),
            path,
            target,
            error: None,
        }
    }

    fn check(&mut self, r: rerun::RecordingStreamResult<()>) {
        if let (Err(e), None) = (r, &self.error) {
            self.error = Some(e.to_string());
        }
    }

    /// Names the series `entity` of `module`'s `metric` the first time it is logged.
    fn name_series(&mut self, module: &str, metric: &str, entity: &str, label: &str) {
        if !self.modules.iter().any(|m| m == module) {
            self.modules.push(module.to_string());
        }
        if !self.metrics.iter().any(|m| m == metric) {
            self.metrics.push(metric.to_string());
        }
        if !self.named.iter().any(|e| e == entity) {
            self.named.push(entity.to_string());
            // The module's colour, the same as in every figure.
            let lines = SeriesLines::new()
                .with_names([label])
                .with_colors([rgb(crate::palette::on_dark(crate::palette::fleet(module)))]);
            let r = self.training.log_static(entity, &lines);
            self.check(r);
        }
    }

    /// One point of a module's fidelity curve (Spearman's correlation of its credit with
    /// each ground truth) on the `episode` timeline: `training/<module>/fidelity/<truth>`,
    /// one plot per truth.
    pub fn fidelity_point(&mut self, module: &str, episodes: usize, truths: &[(&str, f64)]) {
        self.training.set_time_sequence("episode", episodes as i64);
        for &(truth, value) in truths {
            let metric = format!("fidelity/{truth}");
            let entity = format!("training/{module}/{metric}");
            self.name_series(module, &metric, &entity, module);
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

    /// The static layout under `<root>/world`, and a transparent frame around it.
    fn layout(&mut self, root: &str, layout: &Layout) {
        // The view fits what it shows, labels included: a frame a margin larger than the map
        // keeps every fleet's map framed the same for the whole episode, wherever the robots'
        // labels are.
        let (w, h) = (layout.width as f32, layout.height as f32);
        let frame = Boxes2D::from_centers_and_half_sizes(
            [(w / 2.0, h / 2.0)],
            [(w / 2.0 + FRAME_MARGIN_M, h / 2.0 + FRAME_MARGIN_M)],
        )
        .with_colors([Color::from_unmultiplied_rgba(0, 0, 0, 0)]);
        let r = self.rec.log_static(format!("{root}/world/frame"), &frame);
        self.check(r);
        let kinds = [
            ("walls", CellKind::Wall, [25, 25, 30]),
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
            // Named on hover: shown, the pads' and drops' labels pile onto the robots there.
            .with_show_labels(false);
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
            // The body's label is the id alone: the view's title names the fleet.
            let labels = vec![format!("{id}"); pose.times.len()];
            let body_radius = BODY_RADIUS_M;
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
                        .columns_of_unit_batches(),
                )?,
            )?;
            // A disc at the robot's centre in its state's colour, big enough to see with
            // every fleet's map on screen, labelled with the robot's id.
            rec.send_columns(
                format!("{base}/body"),
                time(&pose.times),
                serialized(
                    Points2D::update_fields()
                        .with_positions(pose.origins.iter().copied())
                        .with_radii(vec![body_radius; pose.times.len()])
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
                    .with_radii(vec![ORDER_RADIUS_M; lengths.iter().sum()])
                    .with_colors(vec![rgb(ORDER_COLOR); lengths.iter().sum()])
                    .columns(lengths),
            )?,
        )?;
        // The team's series in the fleet's colour, the same in every plot and figure.
        let fleet_color = rgb(crate::palette::on_dark(crate::palette::fleet(root)));
        for (leaf, name) in [("reward", "team reward"), ("completed", "orders completed")] {
            rec.log_static(
                format!("{root}/team/{leaf}"),
                &SeriesLines::new()
                    .with_names([name])
                    .with_colors([fleet_color]),
            )?;
        }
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
            // Short, so it fits the events view with four fleets side by side.
            let marginal = f
                .knockout_marginal
                .map_or(String::new(), |k| format!(", knockout {k:+.2}"));
            let text = format!(
                "robot {} freeloader: idle {:.0}% while orders waited{marginal}",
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

    /// Writes the recordings that hold something (the training curves first: the viewer
    /// opens on the last, the episodes); reports the first error met while recording.
    pub fn finish(mut self) -> Result<(), RecordError> {
        let activation = BlueprintActivation {
            make_active: true,
            make_default: true,
        };
        let training = !self.modules.is_empty();
        let episodes = !self.fleets.is_empty();
        if training {
            let r =
                blueprint::training(&self.modules, &self.metrics).send(&self.training, activation);
            self.check(r);
        }
        if episodes {
            let r = blueprint::episodes(&self.fleets).send(&self.rec, activation);
            self.check(r);
        }
        for stream in [&self.training, &self.rec] {
            if let (Err(e), None) = (stream.flush_blocking(), &self.error) {
                self.error = Some(e.to_string());
            }
        }
        // The training curves first: the viewer opens on the last recording, the episodes.
        // Only the recordings with something in them (the episodes' if neither has).
        let mut messages = Vec::new();
        if training {
            messages.extend(self.training_storage.take());
        }
        if episodes || !training {
            // The episodes' plots over the whole episode, without legends over them: view
            // properties rerun 0.36.3's Rust blueprint API does not set.
            match blueprint::whole_episode_plots(self.rec_storage.take()) {
                Ok(episode_messages) => messages.extend(episode_messages),
                Err(e) => {
                    self.error.get_or_insert(e);
                }
            }
        }
        let written = match (self.error, self.target) {
            (Some(message), _) => Err(message),
            (None, Target::Memory(out)) => {
                *out.0.lock().expect("no thread panics holding it") = messages;
                Ok(())
            }
            (None, Target::File(mut file)) => {
                rerun::external::re_log_encoding::Encoder::encode(messages.into_iter().map(Ok))
                    .map_err(|e| e.to_string())
                    .and_then(|bytes| {
                        file.write_all(&bytes)
                            .and_then(|()| file.commit())
                            .map_err(|e| e.to_string())
                    })
            }
        };
        written.map_err(|message| RecordError::Write {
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
