//! An evaluated episode as a recording shows it, gathered by watching the episode loop.

use crate::env::{MultiAgentEnv, Transition, WarehouseEnv};
use crate::policy::Decision;
use crate::rollout::Observer;
use crate::sim::{Event, Phase, Robot, Task, World};

/// The robot state as recorded in `<fleet>/robots/<id>/state` and shown by colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum StateCode {
    /// Free, waiting for a decision.
    Idle = 0,
    /// Driving to a pick face or picking.
    ToPick = 1,
    /// Carrying an order to a drop point or dropping it.
    Carrying = 2,
    /// Waiting for, driving to, charging on or sitting on a charging pad.
    Charging = 3,
    /// Idle after a Park decision.
    Parked = 4,
    /// Out of battery for the rest of the episode.
    Stranded = 5,
    /// Any state of a robot the detector flagged.
    Freeloader = 6,
}

impl StateCode {
    /// Every code, in the order of their values.
    pub const ALL: [StateCode; 7] = [
        StateCode::Idle,
        StateCode::ToPick,
        StateCode::Carrying,
        StateCode::Charging,
        StateCode::Parked,
        StateCode::Stranded,
        StateCode::Freeloader,
    ];

    /// The code of a robot doing `task` (never [`StateCode::Freeloader`]).
    pub fn of(task: &Task) -> StateCode {
        match task.phase() {
            Phase::Free => StateCode::Idle,
            Phase::ToPick => StateCode::ToPick,
            Phase::Carrying => StateCode::Carrying,
            Phase::Charging => StateCode::Charging,
            Phase::Parked => StateCode::Parked,
            Phase::Stranded => StateCode::Stranded,
        }
    }

    /// The code shown for a robot: [`StateCode::Freeloader`] all episode if it was flagged.
    pub fn shown(self, flagged: bool) -> StateCode {
        if flagged { StateCode::Freeloader } else { self }
    }

    /// What the state lane shows.
    pub fn name(self) -> &'static str {
        match self {
            StateCode::Idle => "idle",
            StateCode::ToPick => "to pick",
            StateCode::Carrying => "carrying",
            StateCode::Charging => "charging",
            StateCode::Parked => "parked",
            StateCode::Stranded => "stranded",
            StateCode::Freeloader => "freeloader",
        }
    }

    /// Display colour (RGB).
    pub fn rgb(self) -> [u8; 3] {
        match self {
            StateCode::Idle => [150, 150, 150],
            StateCode::ToPick => [60, 120, 230],
            StateCode::Carrying => [240, 150, 30],
            StateCode::Charging => [40, 180, 80],
            StateCode::Parked => [110, 110, 110],
            StateCode::Stranded => [30, 30, 30],
            StateCode::Freeloader => [230, 30, 40],
        }
    }
}

/// Every physics tick of one robot: its footprint (a closed square turned by the heading)
/// and heading arrow, and its state.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PoseColumns {
    pub times: Vec<f64>,
    pub footprints: Vec<[(f32, f32); 5]>,
    pub headings: Vec<(f32, f32)>,
    pub origins: Vec<(f32, f32)>,
    pub states: Vec<StateCode>,
}

impl PoseColumns {
    fn push(&mut self, world: &World, robot: &Robot, radius: f32) {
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
        self.states.push(StateCode::of(&robot.task));
    }
}

/// Every decision of one robot.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DecisionColumns {
    pub times: Vec<f64>,
    pub battery: Vec<f64>,
    pub states: Vec<StateCode>,
    /// The planned path from where the robot stands.
    pub paths: Vec<Vec<(f32, f32)>>,
    /// Time and decision index of every decision where the robot had a choice (where a
    /// credit signal exists).
    pub choices: Vec<(f64, usize)>,
}

/// The team's rows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TeamColumns {
    /// Decision times, and the pending orders' positions then.
    pub times: Vec<f64>,
    pub pending: Vec<Vec<(f32, f32)>>,
    /// End of each step, its team reward and the orders completed so far.
    pub reward_times: Vec<f64>,
    pub reward: Vec<f64>,
    pub completed: Vec<f64>,
    /// Orders completed and robots stranded: time and text.
    pub events: Vec<(f64, String)>,
}

/// One warehouse episode as the recording shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeCapture {
    /// Per robot, its decisions.
    pub robots: Vec<DecisionColumns>,
    /// Per robot, its pose at every physics tick.
    pub poses: Vec<PoseColumns>,
    /// The team's rows.
    pub team: TeamColumns,
    /// Time at the end of the episode.
    pub end_s: f64,
    radius: f32,
    completed: usize,
}

impl EpisodeCapture {
    /// An empty capture for an episode of `env`, to be filled by watching it.
    pub fn new(env: &WarehouseEnv) -> EpisodeCapture {
        let n = env.n_agents();
        EpisodeCapture {
            robots: vec![DecisionColumns::default(); n],
            poses: vec![PoseColumns::default(); n],
            team: TeamColumns::default(),
            end_s: 0.0,
            radius: env.world().config().robots.radius_m as f32,
            completed: 0,
        }
    }
}

impl Observer<WarehouseEnv> for EpisodeCapture {
    fn before_decision(&mut self, env: &WarehouseEnv, decision: &Decision) {
        let world = env.world();
        let now = world.time_s();
        for robot in world.robots() {
            // The pose before the first tick too, so the recording shows the robots at 0 s.
            let pose = &mut self.poses[robot.id.index()];
            if pose.times.is_empty() {
                pose.push(world, robot, self.radius);
            }
            let r = &mut self.robots[robot.id.index()];
            r.times.push(now);
            r.battery.push(robot.battery);
            r.states.push(StateCode::of(&robot.task));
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
            if decision.masks[robot.id.index()].is_choice() {
                r.choices.push((now, decision.step as usize));
            }
        }
        self.team.times.push(now);
        self.team.pending.push(
            world
                .orders()
                .pending()
                .iter()
                .map(|&o| world.orders().get(o).face.center())
                .collect(),
        );
    }

    fn after_tick(&mut self, env: &WarehouseEnv) {
        let world = env.world();
        for robot in world.robots() {
            self.poses[robot.id.index()].push(world, robot, self.radius);
        }
    }

    fn after_step(&mut self, env: &WarehouseEnv, _: &Decision, t: &Transition, events: &[Event]) {
        let after = env.world().time_s();
        for e in events {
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
                self.team.events.push((after, text));
            }
            self.completed += matches!(e, Event::OrderCompleted { .. }) as usize;
        }
        self.team.reward_times.push(after);
        self.team.reward.push(t.reward);
        self.team.completed.push(self.completed as f64);
        self.end_s = after;
    }
}
