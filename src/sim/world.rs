//! The warehouse world: physics, robots, batteries, orders and claims, advanced one physics
//! tick at a time. `World` is the whole state (Clone = a branch for counterfactuals); the
//! parts that never change during an episode live in the shared [`Statics`].

use super::grid::NavGrid;
use super::nav::{Nav, Steer};
use super::orders::OrderBook;
use super::physics::{PhysicsScratch, PhysicsState};
use super::robot::{Phase, Robot, RobotTally, Task};
use crate::scenario::{Cell, CellKind, Scenario, ScenarioConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::sync::Arc;

/// What never changes during an episode: the scenario, the navigation graph and the
/// physics of an empty-handed start. Shared by every clone of a world.
#[derive(Clone)]
pub struct Statics {
    pub scenario: Scenario,
    pub grid: NavGrid,
    /// Physics at the start of an episode (robots at their starts).
    pub initial_physics: PhysicsState,
    /// Physics ticks per decision.
    pub ticks_per_decision: u64,
    /// Physics ticks per episode.
    pub episode_ticks: u64,
}

impl Statics {
    pub fn new(scenario: Scenario) -> Statics {
        let cfg = &scenario.config;
        let grid = NavGrid::new(&scenario.layout);
        let starts = &scenario.layout.robot_starts[..cfg.robots.count];
        let initial_physics = PhysicsState::new(
            &scenario.layout,
            starts,
            cfg.robots.radius_m as f32,
            cfg.robots.max_speed_mps as f32,
            cfg.physics_dt_s as f32,
        );
        let ticks_per_decision = (cfg.decision_interval_s / cfg.physics_dt_s)
            .round()
            .max(1.0) as u64;
        let episode_ticks = (cfg.episode_s / cfg.physics_dt_s).round().max(1.0) as u64;
        Statics {
            scenario,
            grid,
            initial_physics,
            ticks_per_decision,
            episode_ticks,
        }
    }

    pub fn config(&self) -> &ScenarioConfig {
        &self.scenario.config
    }
}

/// A fleet-level macro-action given to a free robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Command {
    /// Claim the nearest unclaimed pending order and deliver it.
    Pick,
    /// Go to the nearest free pad (waiting where it stands until one frees up), charge to
    /// full, then sit for the park period.
    Charge,
    /// Stay idle where it stands for the park period (the no-op).
    Park,
}

/// Something that happened during a tick.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Event {
    OrderCreated { order: usize, face: Cell },
    OrderRejected,
    OrderCompleted { order: usize, robot: usize },
    RobotStranded { robot: usize },
}

/// What one tick added to the team's account.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TickOutcome {
    pub completed: usize,
    pub energy: f64,
    pub stranded: usize,
}

impl TickOutcome {
    pub fn add(&mut self, other: TickOutcome) {
        self.completed += other.completed;
        self.energy += other.energy;
        self.stranded += other.stranded;
    }
}

/// The whole simulated warehouse.
#[derive(Clone)]
pub struct World {
    statics: Arc<Statics>,
    physics: PhysicsState,
    scratch: PhysicsScratch,
    pub robots: Vec<Robot>,
    pub orders: OrderBook,
    /// Robot holding each charging pad.
    pad_claims: Vec<Option<usize>>,
    /// Robots heading to or dropping at each drop point.
    drop_claims: Vec<u32>,
    /// Drives order arrivals only, so a counterfactual branch sees the same stream.
    order_rng: ChaCha8Rng,
    tick: u64,
    /// Seconds during which at least one order waited unclaimed.
    pending_s: f64,
    /// Scratch: each robot's velocity command of the current tick.
    commanded: Vec<(f32, f32)>,
}

impl World {
    /// A fresh episode: robots at their starts with random initial charge, no orders yet.
    pub fn new(statics: Arc<Statics>, seed: u64) -> World {
        let mut order_rng = ChaCha8Rng::seed_from_u64(seed);
        let cfg = statics.config();
        let layout = &statics.scenario.layout;
        let robots = (0..cfg.robots.count)
            .map(|id| {
                let frac =
                    order_rng.random_range(cfg.battery.initial_min..=cfg.battery.initial_max);
                Robot {
                    id,
                    battery: frac * cfg.battery.capacity,
                    task: Task::Free,
                    heading: 0.0,
                    nav: Nav::default(),
                    tally: RobotTally::default(),
                    stuck_s: 0.0,
                    longest_stuck_s: 0.0,
                    stalled_s: 0.0,
                    world_from_robot: layout.robot_starts[id].center(),
                }
            })
            .collect();
        let first_arrival = exponential(&mut order_rng, cfg.orders.arrival_rate_per_s);
        let mut world = World {
            physics: statics.initial_physics.clone(),
            scratch: PhysicsScratch::new(),
            robots,
            orders: OrderBook::new(first_arrival),
            pad_claims: vec![None; layout.charging_pads.len()],
            drop_claims: vec![0; layout.drop_points.len()],
            order_rng,
            tick: 0,
            pending_s: 0.0,
            commanded: Vec::new(),
            statics,
        };
        let mut events = Vec::new();
        for _ in 0..world.config().orders.initial_pending {
            world.place_order(0.0, &mut events);
        }
        world
    }

    pub fn statics(&self) -> &Arc<Statics> {
        &self.statics
    }

    pub fn config(&self) -> &ScenarioConfig {
        self.statics.config()
    }

    /// The rapier state (for benchmarks and diagnostics).
    pub fn physics(&self) -> &PhysicsState {
        &self.physics
    }

    /// Simulated seconds since the episode started.
    pub fn time_s(&self) -> f64 {
        self.tick as f64 * self.config().physics_dt_s
    }

    /// Physics ticks since the episode started.
    pub fn tick_count(&self) -> u64 {
        self.tick
    }

    /// Seconds so far during which at least one order waited unclaimed.
    pub fn pending_s(&self) -> f64 {
        self.pending_s
    }

    /// Whether the episode's time is up.
    pub fn is_over(&self) -> bool {
        self.tick >= self.statics.episode_ticks
    }

    /// The walkable cell a robot stands in (its centre's cell, or the nearest walkable one).
    pub fn robot_cell(&self, id: usize) -> Cell {
        let layout = &self.statics.scenario.layout;
        let (x, y) = self.robots[id].world_from_robot;
        let here = layout.cell_at(x, y);
        if let Some(c) = here.filter(|c| layout.kind(*c).is_walkable()) {
            return c;
        }
        let mut best = layout.robot_starts[id];
        let mut best_d = f32::MAX;
        let (col, row) = (x.floor() as isize, y.floor() as isize);
        for dr in -1..=1 {
            for dc in -1..=1 {
                if layout.is_walkable(col + dc, row + dr) {
                    let c = Cell {
                        col: (col + dc) as usize,
                        row: (row + dr) as usize,
                    };
                    let (cx, cy) = c.center();
                    let d = (cx - x).powi(2) + (cy - y).powi(2);
                    if d < best_d {
                        (best, best_d) = (c, d);
                    }
                }
            }
        }
        best
    }

    fn occupied_by_other(&self, cell: Cell, me: usize) -> bool {
        (0..self.robots.len()).any(|j| j != me && self.robot_cell(j) == cell)
    }

    /// The nearest pad nobody holds or stands on, by path length from robot `id`.
    fn free_pad(&self, id: usize) -> Option<usize> {
        let pads = &self.statics.scenario.layout.charging_pads;
        let from = self.robot_cell(id);
        (0..pads.len())
            .filter(|&p| self.pad_claims[p].is_none() && !self.occupied_by_other(pads[p], id))
            .filter_map(|p| Some((self.statics.grid.distance_m(from, pads[p])?, p)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, p)| p)
    }

    /// Whether robot `id` may be given `cmd` now.
    pub fn can(&self, id: usize, cmd: Command) -> bool {
        let robot = &self.robots[id];
        if robot.task != Task::Free {
            return false;
        }
        match cmd {
            Command::Pick => !self.orders.pending.is_empty(),
            Command::Charge => true,
            Command::Park => true,
        }
    }

    /// Gives a free robot a macro-action. Returns false (and changes nothing) if it is not
    /// available; see [`World::can`].
    pub fn command(&mut self, id: usize, cmd: Command) -> bool {
        if !self.can(id, cmd) {
            return false;
        }
        let now = self.time_s();
        let from = self.robot_cell(id);
        match cmd {
            Command::Pick => {
                let grid = &self.statics.grid;
                let order = self
                    .orders
                    .pending
                    .iter()
                    .filter_map(|&o| Some((grid.distance_m(from, self.orders.orders[o].face)?, o)))
                    .min_by(|a, b| a.0.total_cmp(&b.0))
                    .map(|(_, o)| o);
                let Some(order) = order else { return false };
                self.orders.claim(order, id, now);
                let face = self.orders.orders[order].face;
                let robot = &mut self.robots[id];
                robot.task = Task::ToPick { order };
                robot.nav.set_goal(face);
            }
            Command::Charge => match self.free_pad(id) {
                Some(pad) => self.head_to_pad(id, pad),
                // Every pad taken: wait where it stands for the first one to free up.
                None => self.robots[id].task = Task::AwaitPad,
            },
            Command::Park => {
                let robot = &mut self.robots[id];
                robot.task = Task::Parked {
                    until_s: now + self.statics.config().robots.park_s,
                };
                robot.nav.clear();
            }
        }
        true
    }

    fn head_to_pad(&mut self, id: usize, pad: usize) {
        self.pad_claims[pad] = Some(id);
        let cell = self.statics.scenario.layout.charging_pads[pad];
        let robot = &mut self.robots[id];
        robot.task = Task::ToPad { pad };
        robot.nav.set_goal(cell);
    }

    /// Advances the world by one physics tick.
    pub fn tick(&mut self, events: &mut Vec<Event>) -> TickOutcome {
        // One reference count per tick, lent to the helpers below: clones of the shared
        // `Arc` in every robot's helper contended on one cache line across rollout threads.
        let statics = Arc::clone(&self.statics);
        let statics = &*statics;
        let cfg = statics.config();
        let dt = cfg.physics_dt_s;
        let now = self.time_s();
        while self.orders.next_arrival_s <= now {
            self.arrive_order(now, events);
        }
        // Robots waiting for a pad take free ones in id order.
        for id in 0..self.robots.len() {
            if self.robots[id].task == Task::AwaitPad
                && let Some(pad) = self.free_pad(id)
            {
                self.head_to_pad(id, pad);
            }
        }

        let mut commanded = std::mem::take(&mut self.commanded);
        commanded.clear();
        for id in 0..self.robots.len() {
            // The navigation's wish; the safety field may slow the wheels below it, and the
            // shortfall is what counts as being blocked.
            let (vx, vy) = self.steer(statics, id, now);
            let slow = self.safety_factor(id, vx, vy);
            self.physics.command_velocity(id, vx * slow, vy * slow);
            commanded.push((vx, vy));
        }
        self.physics.step(&mut self.scratch);
        self.tick += 1;
        let after = self.time_s();

        let mut out = TickOutcome::default();
        let orders_waiting = !self.orders.pending.is_empty();
        if orders_waiting {
            self.pending_s += dt;
        }
        for (id, &(vx, vy)) in commanded.iter().enumerate() {
            let previous = self.robots[id].world_from_robot;
            let world_from_robot = self.physics.robot_position(id);
            let robot = &mut self.robots[id];
            robot.world_from_robot = world_from_robot;
            if robot.task == Task::Stranded {
                continue;
            }
            let (dx, dy) = (
                world_from_robot.0 - previous.0,
                world_from_robot.1 - previous.1,
            );
            let moved = ((dx * dx + dy * dy) as f64).sqrt();
            robot.tally.metres += moved;
            let drain =
                (moved * cfg.battery.drain_per_m + dt * cfg.battery.drain_per_s).min(robot.battery);
            robot.battery -= drain;
            robot.tally.energy += drain;
            out.energy += drain;

            let speed = (vx * vx + vy * vy).sqrt();
            if speed > 1e-3 {
                let progress = (dx * vx + dy * vy) / speed;
                if progress < 0.25 * speed * dt as f32 {
                    robot.stuck_s += dt;
                    robot.stalled_s += dt;
                    robot.tally.blocked_s += dt;
                    robot.longest_stuck_s = robot.longest_stuck_s.max(robot.stuck_s);
                } else {
                    robot.stuck_s = 0.0;
                    robot.stalled_s = 0.0;
                }
            } else if robot.nav.goal.is_none() {
                robot.stuck_s = 0.0;
            }

            if robot.battery <= 1e-9 {
                robot.battery = 0.0;
                self.strand(id, after);
                out.stranded += 1;
                events.push(Event::RobotStranded { robot: id });
                continue;
            }
            self.advance_task(statics, id, after, &mut out, events);
            self.tally_time(id, orders_waiting, dt);
        }
        self.commanded = commanded;
        out
    }

    fn tally_time(&mut self, id: usize, orders_waiting: bool, dt: f64) {
        let cell = self.robot_cell(id);
        let on_pad = self.statics.scenario.layout.kind(cell) == CellKind::ChargingPad;
        let full = self.robots[id].battery >= self.config().battery.capacity - 1e-9;
        let robot = &mut self.robots[id];
        // Waiting for a pad below full battery is part of charging, not idleness.
        let idle = match robot.task {
            Task::Free | Task::Parked { .. } | Task::DockDwell { .. } => true,
            Task::AwaitPad => full,
            _ => false,
        };
        if idle && orders_waiting {
            robot.tally.idle_s += dt;
        }
        if on_pad {
            robot.tally.dock_s += dt;
            if full {
                robot.tally.dock_full_s += dt;
            }
        }
    }

    /// One Poisson arrival: at a random pick face (the next free face if that one has an open
    /// order or a robot on it), unless the queue is full. The RNG is drawn the same way
    /// either way, so branches of a world share their order stream.
    fn arrive_order(&mut self, now: f64, events: &mut Vec<Event>) {
        let rate = self.config().orders.arrival_rate_per_s;
        self.orders.next_arrival_s += exponential(&mut self.order_rng, rate);
        self.place_order(now, events);
    }

    fn place_order(&mut self, now: f64, events: &mut Vec<Event>) {
        let faces = &self.statics.scenario.layout.pick_faces;
        let start = self.order_rng.random_range(0..faces.len());
        if self.orders.pending.len() >= self.config().orders.max_pending {
            self.orders.rejected += 1;
            events.push(Event::OrderRejected);
            return;
        }
        let free_face = (0..faces.len())
            .map(|k| faces[(start + k) % faces.len()])
            .find(|&f| {
                !self.orders.face_has_open_order(f)
                    && !(0..self.robots.len()).any(|j| self.robot_cell(j) == f)
            });
        match free_face {
            Some(face) => {
                let order = self.orders.create(face, now);
                events.push(Event::OrderCreated { order, face });
            }
            None => {
                self.orders.rejected += 1;
                events.push(Event::OrderRejected);
            }
        }
    }

    /// The velocity command of robot `id` for this tick; handles arrivals and re-planning.
    fn steer(&mut self, statics: &Statics, id: usize, now: f64) -> (f32, f32) {
        let cfg = statics.config();
        let dt = cfg.physics_dt_s as f32;
        let max_speed = cfg.robots.max_speed_mps as f32;
        if self.robots[id].nav.goal.is_none() {
            return (0.0, 0.0);
        }
        // Blocked for a while: get out of each other's way. Blocked near an occupied goal for
        // longer: work from where it stands (the goal's occupant may never leave).
        if self.robots[id].stalled_s > cfg.robots.replan_after_s {
            self.resolve_blockage(id);
        }
        if self.robots[id].stuck_s > 2.0 * cfg.robots.replan_after_s {
            let goal = self.robots[id].nav.goal.expect("checked above");
            let (gx, gy) = goal.center();
            let (x, y) = self.robots[id].world_from_robot;
            if ((gx - x).powi(2) + (gy - y).powi(2)).sqrt() < 1.6
                && self.occupied_by_other(goal, id)
            {
                self.arrive(id, now);
                return (0.0, 0.0);
            }
        }
        for _attempt in 0..2 {
            let world_from_robot = self.robots[id].world_from_robot;
            match self.robots[id].nav.steer(world_from_robot, max_speed, dt) {
                Steer::Drive { vx, vy } => {
                    self.robots[id].heading = vy.atan2(vx);
                    return (vx, vy);
                }
                Steer::Arrived => {
                    self.arrive(id, now);
                    return (0.0, 0.0);
                }
                Steer::Hold => return (0.0, 0.0),
                Steer::NeedPlan => self.plan(id),
            }
        }
        (0.0, 0.0)
    }

    /// Robot `id` has made no progress for a while. If another driving robot is in its way,
    /// the one with the higher id steps aside (the lower id keeps its path and waits); a
    /// robot blocked for three times as long steps aside whatever its id. A robot blocked by
    /// one that is not driving (picking, parked, stranded) re-plans around it.
    fn resolve_blockage(&mut self, id: usize) {
        let replan_after = self.config().robots.replan_after_s;
        self.robots[id].stalled_s = 0.0;
        let heading = self.robots[id].heading;
        let blocker = self.robot_ahead(id, heading.cos(), heading.sin(), 1.2);
        let blocker_drives = blocker.is_some_and(|j| self.robots[j].nav.goal.is_some());
        let long_stuck = self.robots[id].stuck_s > 3.0 * replan_after;
        match blocker {
            Some(j) if blocker_drives && (j < id || long_stuck) => {
                if let Some(side) = self.side_step_cell(id, j) {
                    self.robots[id].nav.detour_via(side);
                } else {
                    self.robots[id].nav.replan_avoiding_others();
                }
            }
            Some(_) if blocker_drives => {}
            _ => self.robots[id].nav.replan_avoiding_others(),
        }
    }

    /// The nearest other robot within `range` metres ahead of robot `id` (within 37 degrees
    /// of the direction `(dx, dy)`, a unit vector).
    fn robot_ahead(&self, id: usize, dx: f32, dy: f32, range: f32) -> Option<usize> {
        let (x, y) = self.robots[id].world_from_robot;
        self.robots
            .iter()
            .filter(|r| r.id != id)
            .filter_map(|r| {
                let (ox, oy) = (r.world_from_robot.0 - x, r.world_from_robot.1 - y);
                let dist = (ox * ox + oy * oy).sqrt();
                (dist < range && ox * dx + oy * dy >= 0.8 * dist).then_some((dist, r.id))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, j)| j)
    }

    /// A neighbouring cell of robot `id` clear of every other robot, as far as possible from
    /// `blocker`.
    fn side_step_cell(&self, id: usize, blocker: usize) -> Option<Cell> {
        let clearance = 3.0 * self.config().robots.radius_m as f32;
        let (bx, by) = self.robots[blocker].world_from_robot;
        self.statics
            .grid
            .neighbours(self.robot_cell(id))
            .filter(|c| {
                let (cx, cy) = c.center();
                self.robots.iter().filter(|r| r.id != id).all(|r| {
                    (cx - r.world_from_robot.0).powi(2) + (cy - r.world_from_robot.1).powi(2)
                        >= clearance * clearance
                })
            })
            .map(|c| {
                let (cx, cy) = c.center();
                ((cx - bx).powi(2) + (cy - by).powi(2), c)
            })
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, c)| c)
    }

    /// Speed factor in [0, 1] from the robot's safety field: it slows for, and stops short
    /// of, a robot ahead of it (within 37 degrees of its heading), as real fleets do, so
    /// robots queue instead of ramming. A stop shows as no progress, which leads to a re-plan.
    fn safety_factor(&self, id: usize, vx: f32, vy: f32) -> f32 {
        let diameter = 2.0 * self.config().robots.radius_m as f32;
        let (stop_at, slow_from) = (diameter + 0.05, diameter + 0.45);
        let speed = (vx * vx + vy * vy).sqrt();
        if speed < 1e-6 {
            return 1.0;
        }
        let Some(j) = self.robot_ahead(id, vx / speed, vy / speed, slow_from) else {
            return 1.0;
        };
        let (x, y) = self.robots[id].world_from_robot;
        let (ox, oy) = self.robots[j].world_from_robot;
        let dist = ((ox - x).powi(2) + (oy - y).powi(2)).sqrt();
        ((dist - stop_at) / (slow_from - stop_at)).clamp(0.0, 1.0)
    }

    fn plan(&mut self, id: usize) {
        let goal = self.robots[id].nav.goal.expect("planning needs a goal");
        let from = self.robot_cell(id);
        let avoid = self.robots[id].nav.avoid_others;
        // Routing around the others: a cell is blocked if standing on its centre would
        // overlap another robot (with a margin), except the cell the robot is in.
        let others: Vec<(f32, f32)> = if avoid {
            (0..self.robots.len())
                .filter(|&j| j != id)
                .map(|j| self.robots[j].world_from_robot)
                .collect()
        } else {
            Vec::new()
        };
        let clearance = 3.0 * self.config().robots.radius_m as f32;
        let blocked = |c: Cell| {
            let (cx, cy) = c.center();
            c != from
                && others
                    .iter()
                    .any(|&(x, y)| (cx - x).powi(2) + (cy - y).powi(2) < clearance * clearance)
        };
        let planned = self.statics.grid.plan(from, goal, blocked);
        let robot = &mut self.robots[id];
        robot.tally.replans += 1;
        match planned {
            Some(path) if path.is_empty() => robot.nav.set_path(vec![goal]),
            Some(path) => robot.nav.set_path(path),
            None if avoid => {
                // Boxed in: wait a moment (staggered by id so two robots do not mirror each
                // other), then take the ordinary path.
                robot.nav.avoid_others = false;
                robot.nav.wait_s = 0.5 + 0.25 * (id % 4) as f64;
            }
            None => robot.nav.wait_s = 1.0,
        }
    }

    /// Robot `id` reached its drive's goal.
    fn arrive(&mut self, id: usize, now: f64) {
        let cfg = self.statics.config();
        let robot = &mut self.robots[id];
        robot.nav.clear();
        robot.stuck_s = 0.0;
        robot.stalled_s = 0.0;
        robot.task = match robot.task {
            Task::ToPick { order } => Task::Picking {
                order,
                until_s: now + cfg.orders.pick_s,
            },
            Task::ToDrop { order, drop } => Task::Dropping {
                order,
                drop,
                until_s: now + cfg.orders.drop_s,
            },
            Task::ToPad { pad } => Task::Charging { pad },
            other => other,
        };
    }

    /// Timers and charging after a physics tick.
    fn advance_task(
        &mut self,
        statics: &Statics,
        id: usize,
        now: f64,
        out: &mut TickOutcome,
        events: &mut Vec<Event>,
    ) {
        let cfg = statics.config();
        let layout = &statics.scenario.layout;
        match self.robots[id].task {
            Task::Picking { order, until_s } if now >= until_s - 1e-9 => {
                self.orders.orders[order].picked_s = Some(now);
                let from = self.robot_cell(id);
                let drop = (0..layout.drop_points.len())
                    .filter_map(|d| {
                        let busy = self.drop_claims[d] > 0
                            || self.occupied_by_other(layout.drop_points[d], id);
                        Some((
                            busy,
                            statics.grid.distance_m(from, layout.drop_points[d])?,
                            d,
                        ))
                    })
                    .min_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)))
                    .map(|(_, _, d)| d)
                    .expect("check_usable guarantees a reachable drop point");
                self.drop_claims[drop] += 1;
                let robot = &mut self.robots[id];
                robot.task = Task::ToDrop { order, drop };
                robot.nav.set_goal(layout.drop_points[drop]);
            }
            Task::Dropping {
                order,
                drop,
                until_s,
            } if now >= until_s - 1e-9 => {
                self.orders.complete(order, now);
                self.drop_claims[drop] -= 1;
                let robot = &mut self.robots[id];
                robot.tally.deliveries += 1;
                robot.task = Task::Free;
                out.completed += 1;
                events.push(Event::OrderCompleted { order, robot: id });
            }
            Task::Charging { pad } => {
                let robot = &mut self.robots[id];
                robot.battery = (robot.battery + cfg.battery.charge_per_s * cfg.physics_dt_s)
                    .min(cfg.battery.capacity);
                if robot.battery >= cfg.battery.capacity {
                    robot.task = Task::DockDwell {
                        pad,
                        until_s: now + cfg.robots.park_s,
                    };
                }
            }
            Task::DockDwell { pad, until_s } if now >= until_s - 1e-9 => {
                self.pad_claims[pad] = None;
                self.robots[id].task = Task::Free;
            }
            Task::Parked { until_s } if now >= until_s - 1e-9 => self.robots[id].task = Task::Free,
            _ => {}
        }
    }

    /// Robot `id` ran out of battery: it releases what it held and stays where it is.
    fn strand(&mut self, id: usize, now: f64) {
        let task = self.robots[id].task;
        if let Some(pad) = task.pad() {
            self.pad_claims[pad] = None;
        }
        match task {
            // Not yet picked: the order goes back to the queue.
            Task::ToPick { order } | Task::Picking { order, .. } => self.orders.unclaim(order),
            Task::ToDrop { drop, .. } | Task::Dropping { drop, .. } => self.drop_claims[drop] -= 1,
            _ => {}
        }
        let robot = &mut self.robots[id];
        robot.task = Task::Stranded;
        robot.nav.clear();
        robot.tally.stranded_at_s = Some(now);
    }

    /// How far robot `id`'s footprint reaches into walls, racks or the pack station (metres,
    /// 0 when clear), measured against the map, not against rapier's own contacts.
    pub fn solid_penetration_m(&self, id: usize) -> f32 {
        let layout = &self.statics.scenario.layout;
        let radius = self.config().robots.radius_m as f32;
        let (x, y) = self.robots[id].world_from_robot;
        let (col, row) = (x.floor() as isize, y.floor() as isize);
        let mut worst = 0.0f32;
        for dr in -1..=1 {
            for dc in -1..=1 {
                let (c, r) = (col + dc, row + dr);
                if layout.is_walkable(c, r) {
                    continue;
                }
                // Distance from the robot centre to the solid cell's box.
                let nx = x.clamp(c as f32, c as f32 + 1.0);
                let ny = y.clamp(r as f32, r as f32 + 1.0);
                let d = ((x - nx).powi(2) + (y - ny).powi(2)).sqrt();
                worst = worst.max(radius - d);
            }
        }
        worst
    }

    /// Number of robots in each phase, for observations.
    pub fn phase_of(&self, id: usize) -> Phase {
        self.robots[id].task.phase()
    }

    /// Pads nobody holds.
    pub fn free_pad_count(&self) -> usize {
        self.pad_claims.iter().filter(|c| c.is_none()).count()
    }

    /// Path length (m) from robot `id` to the nearest unclaimed order's face.
    pub fn nearest_order_m(&self, id: usize) -> Option<f32> {
        let from = self.robot_cell(id);
        self.orders
            .pending
            .iter()
            .filter_map(|&o| {
                self.statics
                    .grid
                    .distance_m(from, self.orders.orders[o].face)
            })
            .min_by(f32::total_cmp)
    }

    /// Path length (m) from robot `id` to the nearest free pad.
    pub fn nearest_free_pad_m(&self, id: usize) -> Option<f32> {
        let pad = self.free_pad(id)?;
        self.statics.grid.distance_m(
            self.robot_cell(id),
            self.statics.scenario.layout.charging_pads[pad],
        )
    }
}

/// An exponential inter-arrival time (infinite for a zero rate).
fn exponential(rng: &mut ChaCha8Rng, rate: f64) -> f64 {
    if rate <= 0.0 {
        return f64::INFINITY;
    }
    let u: f64 = rng.random();
    -(1.0 - u).ln() / rate
}
