//! The warehouse as a [`MultiAgentEnv`]: macro-actions Pick / Charge / Park for free robots,
//! Continue for busy ones, one decision every `decision_interval_s`.

use super::{ActionMask, EnvError, MultiAgentEnv, Transition};
use crate::scenario::CellKind;
use crate::sim::{
    Command, Event, OrderId, PadId, Phase, RobotId, Statics, Task, TickOutcome, World, ZoneId,
};
use std::sync::Arc;

/// Action indices of the warehouse.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum WarehouseAction {
    /// Claim the nearest unclaimed pending order and deliver it.
    Pick = 0,
    /// Go to the nearest free pad, charge to full, then sit for the park period.
    Charge = 1,
    /// Stay idle where it stands for the park period (the no-op).
    Park = 2,
    /// Carry on with the current task (the only action of a busy robot).
    Continue = 3,
}

impl WarehouseAction {
    /// Number of actions.
    pub const COUNT: usize = 4;
    /// Action names by index, as reports and recordings print them.
    pub const NAMES: [&'static str; 4] = ["pick", "charge", "park", "continue"];

    fn command(self) -> Option<Command> {
        match self {
            WarehouseAction::Pick => Some(Command::Pick),
            WarehouseAction::Charge => Some(Command::Charge),
            WarehouseAction::Park => Some(Command::Park),
            WarehouseAction::Continue => None,
        }
    }

    fn from_index(i: usize) -> Option<Self> {
        [Self::Pick, Self::Charge, Self::Park, Self::Continue]
            .get(i)
            .copied()
    }
}

/// Observation features of one robot.
const OBS_DIM: usize = 11;
/// Global state features per robot (position, battery, phase one-hot, the cell its task
/// heads for, its task timer), per pending-order slot (present, pick face), per charging
/// pad (claimed), then team-level features.
const STATE_PER_ROBOT: usize = 3 + Phase::ALL.len() + 3;
const STATE_PER_ORDER: usize = 3;
const STATE_TEAM: usize = 3;

/// The warehouse fleet environment.
#[derive(Clone)]
pub struct WarehouseEnv {
    world: World,
}

impl WarehouseEnv {
    /// A fresh episode of the warehouse `statics` describes, its batteries and order stream drawn
    /// from `seed`.
    pub fn new(statics: Arc<Statics>, seed: u64) -> Self {
        Self {
            world: World::new(statics, seed),
        }
    }

    /// The simulated world.
    pub fn world(&self) -> &World {
        &self.world
    }
}

impl MultiAgentEnv for WarehouseEnv {
    type Event = Event;

    fn n_agents(&self) -> usize {
        self.world.robots().len()
    }

    fn n_actions(&self) -> usize {
        WarehouseAction::COUNT
    }

    fn obs_dim(&self) -> usize {
        OBS_DIM
    }

    fn state_dim(&self) -> usize {
        let layout = &self.world.statics().scenario.layout;
        STATE_PER_ROBOT * self.n_agents()
            + STATE_PER_ORDER * self.world.config().queue_capacity()
            + layout.charging_pads.len()
            + STATE_TEAM
    }

    fn noop_action(&self) -> usize {
        WarehouseAction::Park as usize
    }

    fn action_name(&self, action: usize) -> &'static str {
        WarehouseAction::NAMES.get(action).copied().unwrap_or("?")
    }

    fn reset(&mut self, seed: u64) {
        self.world = World::new(Arc::clone(self.world.statics()), seed);
    }

    /// Battery fraction, free flag, pending-order fraction, path distance to the nearest
    /// order and to the nearest free pad (1 = none), free-pad fraction, on-pad flag,
    /// position, time remaining, full-battery flag. Orders and pads are the robot's home
    /// zone's (`[zones]`; the whole floor's with one zone).
    fn observe(&self, agent: usize, out: &mut [f32]) {
        let w = &self.world;
        let cfg = w.config();
        let layout = &w.statics().scenario.layout;
        let diameter = w.statics().grid.diameter_m();
        let id = RobotId::new(agent);
        let robot = w.robot(id);
        let (x, y) = robot.world_from_robot;
        let battery = (robot.battery / w.statics().class(id).capacity) as f32;
        out[0] = battery;
        out[1] = (robot.task == Task::Free) as u8 as f32;
        // At most 1: a stranded robot's order goes back to a queue that may be full.
        let home = w.statics().zones.home(id);
        out[2] = (w.pending_in(home) as f32 / cfg.orders.max_pending as f32).min(1.0);
        out[3] = w.nearest_order_m(id).map_or(1.0, |d| d / diameter);
        out[4] = w.nearest_free_pad_m(id).map_or(1.0, |d| d / diameter);
        let (free_pads, pads) = w.home_pads(id);
        out[5] = free_pads as f32 / pads as f32;
        out[6] = (layout.kind(w.robot_cell(id)) == CellKind::ChargingPad) as u8 as f32;
        out[7] = x / layout.width as f32;
        out[8] = y / layout.height as f32;
        out[9] = (1.0 - w.time_s() / cfg.episode_s).max(0.0) as f32;
        out[10] = (battery >= 1.0) as u8 as f32;
    }

    /// What makes the task Markov for a centralized critic (all in [0, 1]):
    /// - per robot: position, battery fraction, phase one-hot, the cell its task heads for
    ///   (the order's pick face, the drop point or the pad; zeros and a 0 flag when none) and
    ///   its task timer (seconds left of picking, dropping, dwelling or parking, over the
    ///   longest of those times);
    /// - per pending-order slot (`orders.max_pending` times the zones, oldest first): present,
    ///   pick face position;
    /// - per charging pad: held by a robot;
    /// - pending-order fraction, free-pad fraction, time remaining.
    ///
    /// The time of the next arrival is left out: arrivals are Poisson, so given the rest the
    /// wait is exponential whatever has happened, and the critic sees no future dice.
    fn global_state(&self, out: &mut [f32]) {
        let w = &self.world;
        let cfg = w.config();
        let layout = &w.statics().scenario.layout;
        let (width, height) = (layout.width as f32, layout.height as f32);
        let longest_timer = cfg
            .orders
            .pick_s
            .max(cfg.orders.drop_s)
            .max(cfg.robots.park_s)
            .max(1e-9);
        let now = w.time_s();
        let face = |order: OrderId| w.orders().get(order).face;
        for (i, robot) in w.robots().iter().enumerate() {
            let o = &mut out[i * STATE_PER_ROBOT..(i + 1) * STATE_PER_ROBOT];
            o[0] = robot.world_from_robot.0 / width;
            o[1] = robot.world_from_robot.1 / height;
            o[2] = (robot.battery / w.statics().class(robot.id).capacity) as f32;
            let phase = robot.task.phase();
            for (k, p) in Phase::ALL.iter().enumerate() {
                o[3 + k] = (*p == phase) as u8 as f32;
            }
            let (target, until_s) = match robot.task {
                Task::ToPick { order } => (Some(face(order)), None),
                Task::Picking { order, until_s } => (Some(face(order)), Some(until_s)),
                Task::ToDrop { drop, .. } => (Some(layout.drop_points[drop.index()]), None),
                Task::Dropping { drop, until_s, .. } => {
                    (Some(layout.drop_points[drop.index()]), Some(until_s))
                }
                Task::ToPad { pad } | Task::Charging { pad } => {
                    (Some(layout.charging_pads[pad.index()]), None)
                }
                Task::DockDwell { pad, until_s } => {
                    (Some(layout.charging_pads[pad.index()]), Some(until_s))
                }
                Task::Parked { until_s } => (None, Some(until_s)),
                Task::Free | Task::AwaitPad | Task::Stranded => (None, None),
            };
            let k = 3 + Phase::ALL.len();
            if let Some(cell) = target {
                let (x, y) = cell.center();
                (o[k], o[k + 1]) = (x / width, y / height);
            } else {
                (o[k], o[k + 1]) = (0.0, 0.0);
            }
            o[k + 2] = until_s.map_or(0.0, |u| ((u - now) / longest_timer).clamp(0.0, 1.0) as f32);
        }
        let mut at = w.robots().len() * STATE_PER_ROBOT;
        for slot in 0..cfg.queue_capacity() {
            let o = &mut out[at..at + STATE_PER_ORDER];
            match w.orders().pending().get(slot) {
                Some(&order) => {
                    let (x, y) = face(order).center();
                    (o[0], o[1], o[2]) = (1.0, x / width, y / height);
                }
                None => o.iter_mut().for_each(|v| *v = 0.0),
            }
            at += STATE_PER_ORDER;
        }
        for pad in PadId::all(layout.charging_pads.len()) {
            out[at] = w.pad_claimed(pad) as u8 as f32;
            at += 1;
        }
        let t = &mut out[at..at + STATE_TEAM];
        t[0] = (w.orders().pending().len() as f32 / cfg.queue_capacity() as f32).min(1.0);
        t[1] = w.free_pad_count() as f32 / layout.charging_pads.len() as f32;
        t[2] = (1.0 - w.time_s() / cfg.episode_s).max(0.0) as f32;
    }

    fn available_actions(&self, agent: usize) -> ActionMask {
        let mut mask = ActionMask::default();
        let offered = self.world.offered(RobotId::new(agent));
        for action in [
            WarehouseAction::Pick,
            WarehouseAction::Charge,
            WarehouseAction::Park,
        ] {
            if offered.contains(action.command().expect("free-robot action")) {
                mask = mask.with(action as usize);
            }
        }
        if mask.count() == 0 {
            mask = ActionMask::only(WarehouseAction::Continue as usize);
        }
        mask
    }

    fn step(&mut self, actions: &[usize], events: &mut Vec<Event>) -> Result<Transition, EnvError> {
        self.step_with(actions, events, |_| {})
    }

    /// Calls `on_tick` after every physics tick.
    fn step_with(
        &mut self,
        actions: &[usize],
        events: &mut Vec<Event>,
        mut on_tick: impl FnMut(&Self),
    ) -> Result<Transition, EnvError> {
        let n = self.n_agents();
        if actions.len() != n {
            return Err(EnvError::WrongActionCount {
                expected: n,
                got: actions.len(),
            });
        }
        if self.world.is_over() {
            return Err(EnvError::EpisodeOver);
        }
        for (agent, &action) in actions.iter().enumerate() {
            if !self.available_actions(agent).contains(action) {
                return Err(EnvError::UnavailableAction { agent, action });
            }
        }
        // Commands go out in id order. A robot whose Pick or Charge was taken by a robot
        // before it (the last order, the last pad) stays free and decides again next step.
        for (agent, &action) in actions.iter().enumerate() {
            if let Some(cmd) =
                WarehouseAction::from_index(action).and_then(WarehouseAction::command)
            {
                self.world.command(RobotId::new(agent), cmd);
            }
        }
        let mut total = TickOutcome::default();
        for _ in 0..self.world.statics().ticks_per_decision {
            if self.world.is_over() {
                break;
            }
            total.add(self.world.tick(events));
            on_tick(self);
        }
        let r = &self.world.config().reward;
        let reward = total.completed as f64 * r.order_value
            - total.energy * r.energy_cost
            - total.stranded as f64 * r.stranded_penalty;
        Ok(Transition {
            reward,
            done: self.world.is_over(),
        })
    }

    fn is_done(&self) -> bool {
        self.world.is_over()
    }

    /// Continue: the robot's task goes on.
    fn continue_action(&self) -> Option<usize> {
        Some(WarehouseAction::Continue as usize)
    }

    /// The floor's zones (`[zones]`).
    fn neighbourhoods(&self) -> usize {
        self.world.statics().zones.count()
    }

    /// The robot's home zone.
    fn neighbourhood(&self, agent: usize) -> usize {
        self.world.statics().zones.home(RobotId::new(agent)).index()
    }

    /// With zones of one shape (robots and pads per zone): the state of a zone's robots, its
    /// `orders.max_pending` order slots and its pads, then its pending-order fraction, its
    /// free-pad fraction and the time remaining (see [`WarehouseEnv::neighbourhood_state`]).
    fn neighbourhood_state_dim(&self) -> Option<usize> {
        let zones = &self.world.statics().zones;
        let first = zones.shape(ZoneId::new(0));
        zones.unlike_first().is_none().then(|| {
            first.0 * STATE_PER_ROBOT
                + STATE_PER_ORDER * self.world.config().orders.max_pending
                + first.1
                + STATE_TEAM
        })
    }

    /// Zone `n`'s part of [`WarehouseEnv::global_state`], positions in the zone's frame
    /// ([`crate::scenario::ZoneGrid::frame`]: the zone's share of the floor spans [0, 1], so
    /// zones alike read alike): its robots' blocks in id order, its pending orders oldest
    /// first (the global slots whose pick face lies in the zone, up to `orders.max_pending`;
    /// zeros after), its pads' claimed flags, then its pending-order fraction, its free-pad
    /// fraction and the time remaining.
    fn neighbourhood_state(&self, state: &[f32], n: usize, out: &mut [f32]) {
        let statics = self.world.statics();
        let (cfg, layout) = (&statics.scenario.config, &statics.scenario.layout);
        let (width, height) = (layout.width as f32, layout.height as f32);
        let ((x0, y0), (w, h)) = cfg.zones.frame(n, layout.width, layout.height);
        // A global coordinate (over the map's width or height) in the zone's frame.
        let local = |x: f32, y: f32| {
            (
                ((x * width) as f64 - x0) as f32 / w as f32,
                ((y * height) as f64 - y0) as f32 / h as f32,
            )
        };
        let mut at = 0;
        for i in statics
            .zones
            .robots(ZoneId::new(n))
            .iter()
            .map(|id| id.index())
        {
            let o = &mut out[at..at + STATE_PER_ROBOT];
            o.copy_from_slice(&state[i * STATE_PER_ROBOT..(i + 1) * STATE_PER_ROBOT]);
            (o[0], o[1]) = local(o[0], o[1]);
            let k = 3 + Phase::ALL.len();
            // A target of (0, 0) is none.
            if (o[k], o[k + 1]) != (0.0, 0.0) {
                (o[k], o[k + 1]) = local(o[k], o[k + 1]);
            }
            at += STATE_PER_ROBOT;
        }
        let slots = cfg.orders.max_pending;
        let orders = self.n_agents() * STATE_PER_ROBOT;
        let mut pending = 0;
        for slot in 0..cfg.queue_capacity() {
            let g = &state[orders + slot * STATE_PER_ORDER..orders + (slot + 1) * STATE_PER_ORDER];
            if g[0] == 0.0 {
                continue;
            }
            let cell = crate::scenario::Cell {
                col: (g[1] * width) as usize,
                row: (g[2] * height) as usize,
            };
            if statics.zones.of(cell).index() != n {
                continue;
            }
            if pending < slots {
                let o =
                    &mut out[at + pending * STATE_PER_ORDER..at + (pending + 1) * STATE_PER_ORDER];
                o[0] = 1.0;
                (o[1], o[2]) = local(g[1], g[2]);
            }
            pending += 1;
        }
        for v in &mut out[at + pending.min(slots) * STATE_PER_ORDER..at + slots * STATE_PER_ORDER] {
            *v = 0.0;
        }
        at += slots * STATE_PER_ORDER;
        let pads_at = orders + cfg.queue_capacity() * STATE_PER_ORDER;
        let pads = statics.zones.pads(ZoneId::new(n));
        let mut claimed = 0.0;
        for pad in pads {
            out[at] = state[pads_at + pad.index()];
            claimed += out[at];
            at += 1;
        }
        let team = pads_at + layout.charging_pads.len();
        out[at] = (pending as f32 / slots as f32).min(1.0);
        out[at + 1] = 1.0 - claimed / pads.len() as f32;
        out[at + 2] = state[team + 2];
    }

    /// Each zone's robots' deliveries times the order value, less their energy times its
    /// cost and their strandings times the penalty: the terms of the team reward, robot by
    /// robot, summed by home zone.
    fn neighbourhood_earnings(&self, out: &mut [f64]) -> bool {
        let r = &self.world.config().reward;
        let zones = &self.world.statics().zones;
        out.iter_mut().for_each(|v| *v = 0.0);
        for robot in self.world.robots() {
            let t = &robot.tally;
            out[zones.home(robot.id).index()] += t.deliveries as f64 * r.order_value
                - t.energy * r.energy_cost
                - t.stranded_at_s.map_or(0.0, |_| r.stranded_penalty);
        }
        true
    }

    /// [`World::keep_zone`].
    fn keep_neighbourhood(&mut self, n: usize) {
        if self.neighbourhoods() > 1 {
            self.world.keep_zone(ZoneId::new(n));
        }
    }
}
