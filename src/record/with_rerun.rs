//! The recorder, on the rerun SDK.

use super::FleetEpisode;
use crate::env::{MultiAgentEnv, WarehouseEnv};
use crate::rollout::sample_seed;
use crate::scenario::{CellKind, Layout};
use crate::sim::{Event, Phase, Statics, Task, World};
use rerun::log::TimeColumn;
use rerun::{Arrows2D, Boxes2D, Color, LineStrips2D, Points2D, RecordingStream, Scalars, TextLog};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The robot state as recorded in `<fleet>/robots/<id>/state` and shown by colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum StateCode {
    Idle = 0,
    ToPick = 1,
    Carrying = 2,
    Charging = 3,
    Parked = 4,
    Stranded = 5,
    /// Any state of a robot the detector flagged.
    Freeloader = 6,
}

impl StateCode {
    fn of(task: &Task, flagged: bool) -> StateCode {
        if flagged {
            return StateCode::Freeloader;
        }
        match task.phase() {
            Phase::Free => StateCode::Idle,
            Phase::ToPick => StateCode::ToPick,
            Phase::Carrying => StateCode::Carrying,
            Phase::Charging => StateCode::Charging,
            Phase::Parked => StateCode::Parked,
            Phase::Stranded => StateCode::Stranded,
        }
    }

    fn color(self) -> Color {
        match self {
            StateCode::Idle => Color::from_rgb(150, 150, 150),
            StateCode::ToPick => Color::from_rgb(60, 120, 230),
            StateCode::Carrying => Color::from_rgb(240, 150, 30),
            StateCode::Charging => Color::from_rgb(40, 180, 80),
            StateCode::Parked => Color::from_rgb(110, 110, 110),
            StateCode::Stranded => Color::from_rgb(30, 30, 30),
            StateCode::Freeloader => Color::from_rgb(230, 30, 40),
        }
    }
}

/// A recording could not be made or finished.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("cannot record to {}", .path.display())]
    Open {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("recording to {}: {message}", .path.display())]
    Write { path: PathBuf, message: String },
}

/// An open recording. The first logging error is kept and reported by [`Recorder::finish`];
/// recording never changes what is simulated.
pub struct Recorder {
    rec: RecordingStream,
    path: PathBuf,
    error: Option<String>,
}

impl Recorder {
    /// Opens `path` for writing (a missing folder or an unwritable path fails here, before
    /// any work) and starts the recording.
    pub fn to_file(path: &Path) -> Result<Recorder, RecordError> {
        std::fs::File::create(path).map_err(|source| RecordError::Open {
            path: path.to_path_buf(),
            source,
        })?;
        let rec = rerun::RecordingStreamBuilder::new("fleetcredit")
            .save(path)
            .map_err(|e| RecordError::Open {
                path: path.to_path_buf(),
                source: std::io::Error::other(e.to_string()),
            })?;
        Ok(Recorder {
            rec,
            path: path.to_path_buf(),
            error: None,
        })
    }

    /// A recording kept in memory (for tests); `take()` the storage after [`Recorder::finish`].
    pub fn in_memory() -> (Recorder, rerun::sink::MemorySinkStorage) {
        let (rec, storage) = rerun::RecordingStreamBuilder::new("fleetcredit")
            .memory()
            .expect("an in-memory recording always opens");
        (
            Recorder {
                rec,
                path: PathBuf::from("<memory>"),
                error: None,
            },
            storage,
        )
    }

    fn check(&mut self, r: rerun::RecordingStreamResult<()>) {
        if let (Err(e), None) = (r, &self.error) {
            self.error = Some(e.to_string());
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
        self.rec.set_time_sequence("episode", episodes as i64);
        for (name, v) in [
            ("return", mean_return),
            ("orders_per_hour", orders_per_hour),
            ("freeloaders", freeloaders),
        ] {
            let r = self
                .rec
                .log(format!("training/{module}/{name}"), &Scalars::single(v));
            self.check(r);
        }
    }

    /// The static layout under `<root>/world`.
    fn layout(&mut self, root: &str, layout: &Layout) {
        let kinds = [
            ("walls", CellKind::Wall, Color::from_rgb(70, 70, 80)),
            ("racks", CellKind::Rack, Color::from_rgb(140, 100, 60)),
            (
                "pack_station",
                CellKind::PackStation,
                Color::from_rgb(90, 60, 150),
            ),
            (
                "pick_faces",
                CellKind::PickFace,
                Color::from_rgb(200, 190, 150),
            ),
            (
                "drop_points",
                CellKind::DropPoint,
                Color::from_rgb(150, 110, 220),
            ),
            (
                "charging_pads",
                CellKind::ChargingPad,
                Color::from_rgb(60, 200, 120),
            ),
        ];
        for (name, kind, color) in kinds {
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

    /// Records one episode of a fleet under its root; the episode is re-simulated from its
    /// seed with the same dice as the evaluation, so it is the evaluated episode. Rows are
    /// gathered per entity and sent as columns at the end (one message per entity).
    pub fn episode(&mut self, statics: &Arc<Statics>, fleet: &FleetEpisode) {
        let root = fleet.root;
        self.layout(root, &statics.scenario.layout);
        let mut env = WarehouseEnv::new(Arc::clone(statics), fleet.seed);
        let dice = sample_seed(fleet.seed);
        let n = env.n_agents();
        let flagged: Vec<usize> = fleet.flagged.iter().map(|f| f.0).collect();
        let radius = statics.config().robots.radius_m as f32;
        let mut poses: Vec<PoseColumns> = (0..n).map(|_| PoseColumns::default()).collect();
        let mut robots: Vec<DecisionColumns> = (0..n).map(|_| DecisionColumns::default()).collect();
        let mut team = TeamColumns::default();
        let (mut actions, mut events) = (Vec::new(), Vec::new());
        let mut step = 0u32;
        let mut completed = 0usize;
        while !env.is_done() {
            let world = env.world();
            let now = world.time_s();
            for robot in &world.robots {
                let code = StateCode::of(&robot.task, flagged.contains(&robot.id));
                let r = &mut robots[robot.id];
                r.times.push(now);
                r.battery.push(robot.battery);
                r.state.push(code as u8 as f64);
                r.paths.push(
                    std::iter::once(robot.world_from_robot)
                        .chain(
                            robot
                                .nav
                                .path
                                .iter()
                                .skip(robot.nav.next)
                                .map(|c| c.center()),
                        )
                        .collect(),
                );
                r.path_colors.push(code.color());
                if let Some(credit) = &fleet.credit
                    && env.available_actions(robot.id).is_choice()
                {
                    r.credit_times.push(now);
                    r.credit.push(credit[step as usize * n + robot.id] as f64);
                }
            }
            team.times.push(now);
            team.pending.push(
                world
                    .orders
                    .pending
                    .iter()
                    .map(|&o| world.orders.orders[o].face.center())
                    .collect(),
            );
            fleet.policy.act(&env, step, dice, &mut actions);
            events.clear();
            let t = env
                .step_with(&actions, &mut events, |w| {
                    for robot in &w.robots {
                        poses[robot.id].push(w, robot, flagged.contains(&robot.id), radius);
                    }
                })
                .expect("fleet policies choose only available actions");
            let after = env.world().time_s();
            for e in &events {
                let text = match e {
                    Event::OrderCompleted { order, robot } => {
                        Some(format!("order {order} completed by robot {robot}"))
                    }
                    Event::RobotStranded { robot } => {
                        Some(format!("robot {robot} stranded: battery empty"))
                    }
                    _ => None,
                };
                if let Some(text) = text {
                    team.events.push((after, text, "INFO"));
                }
                completed += matches!(e, Event::OrderCompleted { .. }) as usize;
            }
            team.reward_times.push(after);
            team.reward.push(t.reward);
            team.completed.push(completed as f64);
            step += 1;
        }
        let end = env.world().time_s();
        for &(id, idle, knockout) in &fleet.flagged {
            let marginal =
                knockout.map_or(String::new(), |k| format!(", knockout marginal {k:+.2}"));
            let text = format!(
                "robot {id} flagged as a freeloader: idle {:.0}% of the time orders were pending{marginal}",
                100.0 * idle
            );
            team.events.push((end, text, "WARN"));
        }
        let result = self.send_episode(root, &poses, &robots, &team);
        self.check(result);
    }

    fn send_episode(
        &self,
        root: &str,
        poses: &[PoseColumns],
        robots: &[DecisionColumns],
        team: &TeamColumns,
    ) -> rerun::RecordingStreamResult<()> {
        let rec = &self.rec;
        let time = |t: &[f64]| [TimeColumn::new_duration_secs("sim_time", t.iter().copied())];
        for (id, (pose, r)) in poses.iter().zip(robots).enumerate() {
            let base = format!("{root}/robots/{id}");
            let labels = vec![id.to_string(); pose.times.len()];
            rec.send_columns(
                format!("{base}/footprint"),
                time(&pose.times),
                serialized(
                    LineStrips2D::update_fields()
                        .with_strips(pose.footprints.iter().map(|f| f.to_vec()))
                        .with_colors(pose.colors.iter().copied())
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
                        .with_colors(pose.colors.iter().copied())
                        .columns_of_unit_batches(),
                )?,
            )?;
            rec.send_columns(
                format!("{base}/path"),
                time(&r.times),
                serialized(
                    LineStrips2D::update_fields()
                        .with_strips(r.paths.iter().cloned())
                        .with_colors(r.path_colors.iter().copied())
                        .columns_of_unit_batches(),
                )?,
            )?;
            for (leaf, times, values) in [
                ("battery", &r.times, &r.battery),
                ("state", &r.times, &r.state),
                ("credit", &r.credit_times, &r.credit),
            ] {
                if !values.is_empty() {
                    rec.send_columns(
                        format!("{base}/{leaf}"),
                        time(times),
                        serialized(
                            Scalars::update_fields()
                                .with_scalars(values.iter().copied())
                                .columns_of_unit_batches(),
                        )?,
                    )?;
                }
            }
        }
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
            rec.send_columns(
                format!("{root}/team/{leaf}"),
                time(&team.reward_times),
                serialized(
                    Scalars::update_fields()
                        .with_scalars(values.iter().copied())
                        .columns_of_unit_batches(),
                )?,
            )?;
        }
        let event_times: Vec<f64> = team.events.iter().map(|e| e.0).collect();
        rec.send_columns(
            format!("{root}/events"),
            time(&event_times),
            serialized(
                TextLog::update_fields()
                    .with_many_text(team.events.iter().map(|e| e.1.clone()))
                    .with_many_level(team.events.iter().map(|e| e.2))
                    .columns_of_unit_batches(),
            )?,
        )?;
        Ok(())
    }

    /// Flushes the recording; reports the first error met while recording.
    pub fn finish(self) -> Result<(), RecordError> {
        let flushed = self.rec.flush_blocking().map_err(|e| e.to_string());
        match (self.error, flushed) {
            (Some(message), _) | (None, Err(message)) => Err(RecordError::Write {
                path: self.path,
                message,
            }),
            (None, Ok(())) => Ok(()),
        }
    }
}

/// Serialisation errors as recording errors.
fn serialized<T>(r: Result<T, rerun::SerializationError>) -> rerun::RecordingStreamResult<T> {
    r.map_err(rerun::RecordingStreamError::from)
}

/// Every physics tick of one robot: its footprint (a closed square turned by the heading)
/// and heading arrow, coloured by state.
#[derive(Default)]
struct PoseColumns {
    times: Vec<f64>,
    footprints: Vec<[(f32, f32); 5]>,
    headings: Vec<(f32, f32)>,
    origins: Vec<(f32, f32)>,
    colors: Vec<Color>,
}

impl PoseColumns {
    fn push(&mut self, world: &World, robot: &crate::sim::Robot, flagged: bool, radius: f32) {
        let (x, y) = robot.world_from_robot;
        let (c, s) = (robot.heading.cos(), robot.heading.sin());
        // world_from_robot applied to the footprint's corners in the robot frame.
        let corner = |u: f32, v: f32| (x + radius * (c * u - s * v), y + radius * (s * u + c * v));
        self.times.push(world.time_s());
        self.footprints.push([
            corner(1.0, 1.0),
            corner(-1.0, 1.0),
            corner(-1.0, -1.0),
            corner(1.0, -1.0),
            corner(1.0, 1.0),
        ]);
        self.headings.push((c * 0.5, s * 0.5));
        self.origins.push((x, y));
        self.colors
            .push(StateCode::of(&robot.task, flagged).color());
    }
}

/// Every decision of one robot.
#[derive(Default)]
struct DecisionColumns {
    times: Vec<f64>,
    battery: Vec<f64>,
    state: Vec<f64>,
    paths: Vec<Vec<(f32, f32)>>,
    path_colors: Vec<Color>,
    credit_times: Vec<f64>,
    credit: Vec<f64>,
}

/// The team's rows.
#[derive(Default)]
struct TeamColumns {
    times: Vec<f64>,
    pending: Vec<Vec<(f32, f32)>>,
    reward_times: Vec<f64>,
    reward: Vec<f64>,
    completed: Vec<f64>,
    events: Vec<(f64, String, &'static str)>,
}
