//! The warehouse world: physics, robots, batteries, orders and claims, advanced one physics
//! tick at a time. `World` is the whole state (Clone = a branch for counterfactuals); the
//! parts that never change during an episode live in the shared [`Statics`].
//!
//! This file holds the state, the tick and what observations read; `tasks.rs` the task logic
//! and the order stream, `traffic.rs` steering and the rules between robots.

mod tasks;
mod traffic;

use super::Statics;
use super::nav::Nav;
use super::orders::OrderBook;
use super::physics::{PhysicsScratch, PhysicsState};
use super::robot::{Robot, RobotTally, Task};
use super::{OrderId, PadId, RobotId, ZoneId};
use crate::scenario::{Cell, CellKind, ScenarioConfig};
use parry2d::bounding_volume::Aabb;
use parry2d::math::Vector;
use parry2d::query::PointQuery;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::sync::Arc;

/// A charging trip begun with the battery at this share of its capacity or more is counted
/// as idle time: it adds too little to be work (a robot that has just charged and dwelt on
/// its pad holds about 99.5%).
pub const NEEDLESS_CHARGE_FRACTION: f64 = 0.9;

/// Whether robot `k` is taken out, by [`World`]'s `absent` table (empty: nobody is).
fn absent(table: &[bool], k: usize) -> bool {
    table.get(k).copied().unwrap_or(false)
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

/// Which macro-actions a robot may be given now ([`World::offered`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Offered {
    /// Pick is offered.
    pub pick: bool,
    /// Charge is offered.
    pub charge: bool,
    /// Park is offered.
    pub park: bool,
}

impl Offered {
    /// Whether `cmd` is offered.
    pub fn contains(self, cmd: Command) -> bool {
        match cmd {
            Command::Pick => self.pick,
            Command::Charge => self.charge,
            Command::Park => self.park,
        }
    }
}

/// Something that happened during a tick.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Event {
    /// An order arrived at a pick face.
    OrderCreated {
        /// The new order.
        order: OrderId,
        /// The pick face it waits at.
        face: Cell,
    },
    /// An arrival was turned away because the pending queue was full.
    OrderRejected,
    /// A robot delivered an order.
    OrderCompleted {
        /// The order delivered.
        order: OrderId,
        /// The robot that delivered it.
        robot: RobotId,
    },
    /// A robot's battery ran out.
    RobotStranded {
        /// The robot stranded.
        robot: RobotId,
    },
}

/// What one tick added to the team's account.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TickOutcome {
    /// Orders delivered.
    pub completed: usize,
    /// Battery energy drained by the whole fleet, in energy units.
    pub energy: f64,
    /// Robots that ran out of battery.
    pub stranded: usize,
}

impl TickOutcome {
    /// Adds `other`'s counts to these.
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
    robots: Vec<Robot>,
    orders: OrderBook,
    /// Robot holding each charging pad.
    pad_claims: Vec<Option<RobotId>>,
    /// Robots heading to or dropping at each drop point.
    drop_claims: Vec<u32>,
    /// Drives order arrivals only, so a counterfactual branch sees the same stream.
    order_rng: ChaCha8Rng,
    tick: u64,
    /// Seconds during which at least one order waited unclaimed.
    pending_s: f64,
    /// Scratch: each robot's velocity command of the current tick.
    commanded: Vec<(f32, f32)>,
    /// Scratch: whether an order waits in each zone, this tick.
    waiting_zones: Vec<bool>,
    /// The robots by cell, for what asks who is near (kept current between ticks).
    nearby: traffic::Nearby,
    /// The robots taken out of a branch by [`World::keep_zone`], by id (empty: none).
    absent: Vec<bool>,
}

impl World {
    /// A fresh episode: robots at their starts with random initial charge, no orders yet.
    pub fn new(statics: Arc<Statics>, seed: u64) -> World {
        let mut order_rng = ChaCha8Rng::seed_from_u64(seed);
        let cfg = statics.config();
        let layout = &statics.scenario.layout;
        let robots = RobotId::all(cfg.robots.count)
            .map(|id| {
                let frac =
                    order_rng.random_range(cfg.battery.initial_min..=cfg.battery.initial_max);
                Robot {
                    id,
                    battery: frac * statics.class(id).capacity,
                    task: Task::Free,
                    heading: 0.0,
                    nav: Nav::default(),
                    tally: RobotTally::default(),
                    stuck_s: 0.0,
                    longest_stuck_s: 0.0,
                    stalled_s: 0.0,
                    needless_charge: false,
                    world_from_robot: layout.robot_starts[id.index()].center(),
                }
            })
            .collect();
        let first_arrival = tasks::exponential(&mut order_rng, cfg.orders.arrival_rate_per_s);
        let mut world = World {
            physics: statics.initial_physics.clone(),
            scratch: PhysicsScratch::new(),
            robots,
            orders: OrderBook::new(first_arrival, statics.zones.count()),
            pad_claims: vec![None; layout.charging_pads.len()],
            drop_claims: vec![0; layout.drop_points.len()],
            order_rng,
            tick: 0,
            pending_s: 0.0,
            commanded: Vec::new(),
            waiting_zones: Vec::new(),
            nearby: traffic::Nearby::default(),
            absent: Vec::new(),
            statics,
        };
        world.index_robots();
        let mut events = Vec::new();
        for zone in ZoneId::all(world.statics.zones.count()) {
            for _ in 0..world.config().orders.initial_pending {
                world.place_order_in(zone, 0.0, &mut events);
            }
        }
        world
    }

    /// What never changes in the episode, shared with every clone.
    pub fn statics(&self) -> &Arc<Statics> {
        &self.statics
    }

    /// Every robot, by id.
    pub fn robots(&self) -> &[Robot] {
        &self.robots
    }

    /// Robot `id`.
    pub fn robot(&self, id: RobotId) -> &Robot {
        &self.robots[id]
    }

    /// Takes every robot whose home is not `zone` out of the world, for a branch that
    /// re-simulates one zone only: they stop where they stand, drain nothing, take no
    /// decision (no action is offered them and commands to them are ignored), and neither
    /// collide with nor are seen by the robots that stay. Their claims and the orders of
    /// their zones stay as they were; the order stream is drawn as before, so the zone's
    /// orders are those of the whole world. The zone's own course differs from the whole
    /// world's only where robots of other zones would have met its robots.
    ///
    /// Once per world: robots taken out do not come back.
    pub fn keep_zone(&mut self, zone: ZoneId) {
        assert!(self.absent.is_empty(), "a world is kept to one zone once");
        let zones = &self.statics.zones;
        self.absent = RobotId::all(self.robots.len())
            .map(|id| zones.home(id) != zone)
            .collect();
        for (k, &gone) in self.absent.iter().enumerate() {
            if gone {
                self.physics.remove_robot(k);
            }
        }
        self.index_robots();
    }

    /// Whether robot `id` was taken out by [`World::keep_zone`].
    pub fn is_absent(&self, id: RobotId) -> bool {
        absent(&self.absent, id.index())
    }

    /// Sets robot `id`'s charge (energy units): a fixture for tests and what-if studies, as
    /// if the robot had driven until then.
    pub fn set_battery(&mut self, id: RobotId, charge: f64) {
        self.robots[id].battery = charge;
    }

    /// The episode's orders.
    pub fn orders(&self) -> &OrderBook {
        &self.orders
    }

    /// The scenario's configuration.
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
    pub fn robot_cell(&self, id: RobotId) -> Cell {
        let layout = &self.statics.scenario.layout;
        let (x, y) = self.robots[id].world_from_robot;
        let here = layout.cell_at(x, y);
        if let Some(c) = here.filter(|c| layout.kind(*c).is_walkable()) {
            return c;
        }
        let mut best = layout.robot_starts[id.index()];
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

    /// Calls `visit` with every robot whose centre may be within `range` metres of (`x`, `y`)
    /// along both axes: the robots of the cells in range while the index of robots by cell is
    /// current (between ticks and while the robots steer), else every robot.
    fn visit_near(&self, x: f32, y: f32, range: f32, visit: impl FnMut(usize)) {
        match self.nearby.is_valid() {
            // The index leaves absent robots out.
            true => self.nearby.within(x, y, range).for_each(visit),
            false => (0..self.robots.len())
                .filter(|&j| !absent(&self.absent, j))
                .for_each(visit),
        }
    }

    /// Whether a robot other than `except` stands in `cell` ([`Self::robot_cell`]).
    fn robot_on(&self, cell: Cell, except: Option<RobotId>) -> bool {
        let (x, y) = cell.center();
        let mut found = false;
        // A robot's cell is the one its centre is in or a neighbour of it: within 1.5 m of the
        // cell's centre along both axes.
        self.visit_near(x, y, 1.5, |j| {
            let j = RobotId::new(j);
            found |= Some(j) != except && self.robot_cell(j) == cell;
        });
        found
    }

    fn occupied_by_other(&self, cell: Cell, me: RobotId) -> bool {
        self.robot_on(cell, Some(me))
    }

    /// The nearest pad of its home zone nobody holds or stands on (but itself), by path
    /// length from robot `id`.
    fn free_pad(&self, id: RobotId) -> Option<PadId> {
        let pads = &self.statics.scenario.layout.charging_pads;
        let home = self.statics.zones.home(id);
        let free = (self.statics.zones.pads(home).iter().copied())
            .filter(|&p| {
                self.pad_claims[p].is_none() && !self.occupied_by_other(pads[p.index()], id)
            })
            .map(|p| (pads[p.index()], p));
        let (_, pad) = self.statics.grid.nearest(self.robot_cell(id), free)?;
        Some(pad)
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
        for id in RobotId::all(self.robots.len()) {
            if self.robots[id].task == Task::AwaitPad
                && !self.is_absent(id)
                && let Some(pad) = self.free_pad(id)
            {
                self.head_to_pad(id, pad);
            }
        }

        let mut commanded = std::mem::take(&mut self.commanded);
        commanded.clear();
        for id in RobotId::all(self.robots.len()) {
            if self.is_absent(id) {
                commanded.push((0.0, 0.0));
                continue;
            }
            // The navigation's wish; the safety field may slow the wheels below it, and the
            // shortfall is what counts as being blocked.
            let (vx, vy) = self.steer(statics, id, now);
            let slow = self.safety_factor(id, vx, vy);
            self.physics
                .command_velocity(id.index(), vx * slow, vy * slow);
            commanded.push((vx, vy));
        }
        self.physics.step(&mut self.scratch);
        self.tick += 1;
        // Robots move below: the index of robots by cell is stale until rebuilt after them.
        self.nearby.invalidate();
        let after = self.time_s();

        let mut out = TickOutcome::default();
        if !self.orders.pending().is_empty() {
            self.pending_s += dt;
        }
        // Idle time counts while an order waits in the robot's own zone (as the tick found
        // the queues, before anyone strands below).
        let mut waiting_zones = std::mem::take(&mut self.waiting_zones);
        waiting_zones.clear();
        waiting_zones.extend(self.orders.zones_waiting());
        for (k, &(vx, vy)) in commanded.iter().enumerate() {
            let id = RobotId::new(k);
            if self.is_absent(id) {
                continue;
            }
            let orders_waiting = waiting_zones[statics.zones.home(id).index()];
            let previous = self.robots[id].world_from_robot;
            let world_from_robot = self.physics.robot_position(k);
            let robot = &mut self.robots[id];
            robot.world_from_robot = world_from_robot;
            if robot.task == Task::Stranded {
                // A stranded robot does nothing for the rest of the episode: idle.
                if orders_waiting {
                    robot.tally.idle_s += dt;
                }
                continue;
            }
            let (dx, dy) = (
                world_from_robot.0 - previous.0,
                world_from_robot.1 - previous.1,
            );
            let moved = ((dx * dx + dy * dy) as f64).sqrt();
            robot.tally.metres += moved;
            let drain_per_m = self.statics.class(robot.id).drain_per_m;
            let drain = (moved * drain_per_m + dt * cfg.battery.drain_per_s).min(robot.battery);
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
        self.waiting_zones = waiting_zones;
        self.index_robots();
        out
    }

    /// Rebuilds the index of robots by cell from where they stand now.
    fn index_robots(&mut self) {
        let layout = &self.statics.scenario.layout;
        let gone = &self.absent;
        let positions = (self.robots.iter().enumerate())
            .map(|(k, r)| (!absent(gone, k)).then_some(r.world_from_robot));
        (self.nearby).rebuild(layout.width, layout.height, positions);
    }

    fn tally_time(&mut self, id: RobotId, orders_waiting: bool, dt: f64) {
        let cell = self.robot_cell(id);
        let on_pad = self.statics.scenario.layout.kind(cell) == CellKind::ChargingPad;
        let full = self.robots[id].battery >= self.statics.class(id).capacity - 1e-9;
        let robot = &mut self.robots[id];
        // A charging trip (to the pad, waiting for one, charging, the dwell that ends it) is
        // idle only when it began at full battery: the dwell is not the robot's choice.
        let idle = match robot.task {
            Task::Free | Task::Parked { .. } => true,
            Task::ToPad { .. }
            | Task::AwaitPad
            | Task::Charging { .. }
            | Task::DockDwell { .. } => robot.needless_charge,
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

    /// How far robot `id`'s footprint reaches into walls, racks or the pack station (metres,
    /// 0 when clear), measured against the map, not against rapier's own contacts.
    pub fn solid_penetration_m(&self, id: RobotId) -> f32 {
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
                // Distance from the robot centre to the solid cell's box (world frame).
                let (lo, hi) = (c as f32, r as f32);
                let cell = Aabb::new(Vector::new(lo, hi), Vector::new(lo + 1.0, hi + 1.0));
                let d = cell.distance_to_local_point(Vector::new(x, y), true);
                worst = worst.max(radius - d);
            }
        }
        worst
    }

    /// Whether some robot holds charging pad `pad` (driving to it, charging or dwelling).
    pub fn pad_claimed(&self, pad: PadId) -> bool {
        self.pad_claims
            .get(pad.index())
            .is_some_and(|c| c.is_some())
    }

    /// Pads nobody holds.
    pub fn free_pad_count(&self) -> usize {
        self.pad_claims.iter().filter(|c| c.is_none()).count()
    }

    /// Robot `id`'s home zone's pads: how many nobody holds, and how many there are.
    pub fn home_pads(&self, id: RobotId) -> (usize, usize) {
        let pads = self.statics.zones.pads(self.statics.zones.home(id));
        let free = pads.iter().filter(|&&p| self.pad_claims[p].is_none());
        (free.count(), pads.len())
    }

    /// Unclaimed orders waiting in zone `zone`.
    pub fn pending_in(&self, zone: ZoneId) -> usize {
        self.orders.pending_in(zone).len()
    }

    /// Path length (m) from robot `id` to the nearest unclaimed order's face.
    pub fn nearest_order_m(&self, id: RobotId) -> Option<f32> {
        self.nearest_order(id).map(|(metres, _)| metres)
    }

    /// The unclaimed order of its home zone whose face robot `id` reaches by the shortest
    /// path, with that path's length (m): the order a Pick claims (the first of equals, in
    /// queue order).
    pub fn nearest_order(&self, id: RobotId) -> Option<(f32, OrderId)> {
        let waiting = self.orders.pending_in(self.statics.zones.home(id));
        let waiting = waiting.iter().map(|&o| (self.orders.get(o).face, o));
        self.statics.grid.nearest(self.robot_cell(id), waiting)
    }

    /// Path length (m) from robot `id` to the nearest free pad.
    pub fn nearest_free_pad_m(&self, id: RobotId) -> Option<f32> {
        let pad = self.free_pad(id)?;
        self.statics.grid.distance_m(
            self.robot_cell(id),
            self.statics.scenario.layout.charging_pads[pad.index()],
        )
    }
}
