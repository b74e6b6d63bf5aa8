//! Task logic: commands, arrivals at goals, timers and charging, stranding, and the order
//! stream.

use super::{Command, Event, NEEDLESS_CHARGE_FRACTION, Offered, TickOutcome, World};
use crate::sim::Statics;
use crate::sim::robot::Task;
use crate::sim::{PadId, RobotId, ZoneId};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

impl World {
    /// Whether robot `id` may be given `cmd` now.
    pub fn can(&self, id: RobotId, cmd: Command) -> bool {
        self.offered(id).contains(cmd)
    }

    /// The macro-actions robot `id` may be given now (none unless it is free), the battery
    /// reserve judged once.
    pub fn offered(&self, id: RobotId) -> Offered {
        if self.robots[id].task != Task::Free || self.is_absent(id) {
            return Offered::default();
        }
        let waiting = self.pending_in(self.statics.zones.home(id)) > 0;
        let within = self.pick_within_reserve(id);
        Offered {
            pick: waiting && within,
            charge: true,
            // A robot whose charge cannot cover the waiting work is sent to charge, as a
            // fleet manager would: it may not park while orders wait.
            park: !waiting || within,
        }
    }

    /// Whether robot `id`'s charge covers `battery.pick_reserve` times the energy of the job
    /// a Pick would give it now: the drive to the nearest order's face, the pick, the drive
    /// to the drop point nearest that face, the drop, and the drive on to the nearest pad,
    /// at full speed. An estimate: the drop point a robot gets is the nearest free one, and
    /// traffic can slow it. Always true with a reserve of 0, and when no waiting order is
    /// reachable from the robot (there is no job to judge; a Pick then fails as it would
    /// without a reserve).
    pub fn pick_within_reserve(&self, id: RobotId) -> bool {
        let cfg = self.config();
        let reserve = cfg.battery.pick_reserve;
        if reserve <= 0.0 {
            return true;
        }
        let (grid, layout) = (&self.statics.grid, &self.statics.scenario.layout);
        let Some((to_face_m, order)) = self.nearest_order(id) else {
            return true;
        };
        let face = self.orders.get(order).face;
        let zones = &self.statics.zones;
        let zone = zones.of(face);
        let drops = zones
            .drops(zone)
            .iter()
            .map(|&d| layout.drop_points[d.index()]);
        let Some((to_drop_m, drop)) = grid.nearest(face, drops.map(|c| (c, c))) else {
            return true;
        };
        let pads = zones
            .pads(zone)
            .iter()
            .map(|&p| layout.charging_pads[p.index()]);
        let to_pad_m = grid
            .nearest(drop, pads.map(|c| (c, c)))
            .map_or(0.0, |p| p.0);
        let metres = f64::from(to_face_m + to_drop_m + to_pad_m);
        let class = self.statics.class(id);
        let seconds = metres / class.max_speed_mps + cfg.orders.pick_s + cfg.orders.drop_s;
        let job = metres * class.drain_per_m + seconds * cfg.battery.drain_per_s;
        self.robots[id].battery >= reserve * job
    }

    /// Gives a free robot a macro-action. Returns false (and changes nothing) if it is not
    /// available; see [`World::can`].
    pub fn command(&mut self, id: RobotId, cmd: Command) -> bool {
        if !self.can(id, cmd) {
            return false;
        }
        let now = self.time_s();
        let nearly_full =
            self.robots[id].battery >= NEEDLESS_CHARGE_FRACTION * self.statics.class(id).capacity;
        self.robots[id].needless_charge = cmd == Command::Charge && nearly_full;
        match cmd {
            Command::Pick => {
                let Some((_, order)) = self.nearest_order(id) else {
                    return false;
                };
                self.orders.claim(order, id, now);
                let face = self.orders.get(order).face;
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

    pub(super) fn head_to_pad(&mut self, id: RobotId, pad: PadId) {
        self.pad_claims[pad] = Some(id);
        let cell = self.statics.scenario.layout.charging_pads[pad.index()];
        let robot = &mut self.robots[id];
        robot.task = Task::ToPad { pad };
        robot.nav.set_goal(cell);
    }

    /// One Poisson arrival: at a random pick face (the next free face of its zone if that one
    /// has an open order or a robot on it), unless the zone's queue is full. The RNG is drawn the same way
    /// either way, so branches of a world share their order stream.
    pub(super) fn arrive_order(&mut self, now: f64, events: &mut Vec<Event>) {
        let rate = self.config().orders.arrival_rate_per_s;
        self.orders.next_arrival_s += exponential(&mut self.order_rng, rate);
        self.place_order(now, events);
    }

    fn place_order(&mut self, now: f64, events: &mut Vec<Event>) {
        let statics = Arc::clone(&self.statics);
        let faces = &statics.scenario.layout.pick_faces;
        let start = self.order_rng.random_range(0..faces.len());
        let zone = statics.zones.of(faces[start]);
        self.place_order_from(zone, statics.zones.face_slot(start), now, events);
    }

    /// An order at a random pick face of zone `zone` (the next free face of the zone if that
    /// one has an open order or a robot on it), unless the zone's queue is full.
    pub(super) fn place_order_in(&mut self, zone: ZoneId, now: f64, events: &mut Vec<Event>) {
        let faces = self.statics.zones.faces(zone).len();
        let slot = self.order_rng.random_range(0..faces);
        self.place_order_from(zone, slot, now, events);
    }

    /// An order at the first free face of zone `zone` from its `slot`-th face on, unless the
    /// zone's queue is full.
    fn place_order_from(&mut self, zone: ZoneId, slot: usize, now: f64, events: &mut Vec<Event>) {
        if self.pending_in(zone) >= self.config().orders.max_pending {
            self.orders.rejected += 1;
            events.push(Event::OrderRejected);
            return;
        }
        let statics = Arc::clone(&self.statics);
        let faces = &statics.scenario.layout.pick_faces;
        let zone_faces = statics.zones.faces(zone);
        let free_face = (0..zone_faces.len())
            .map(|k| faces[zone_faces[(slot + k) % zone_faces.len()]])
            .find(|&f| !self.orders.face_has_open_order(f) && !self.robot_on(f, None));
        match free_face {
            Some(face) => {
                let order = self.orders.create(face, zone, now);
                events.push(Event::OrderCreated { order, face });
            }
            None => {
                self.orders.rejected += 1;
                events.push(Event::OrderRejected);
            }
        }
    }

    /// Robot `id` reached its drive's goal.
    pub(super) fn arrive(&mut self, id: RobotId, now: f64) {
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
    pub(super) fn advance_task(
        &mut self,
        statics: &Statics,
        id: RobotId,
        now: f64,
        out: &mut TickOutcome,
        events: &mut Vec<Event>,
    ) {
        let cfg = statics.config();
        let layout = &statics.scenario.layout;
        match self.robots[id].task {
            Task::Picking { order, until_s } if now >= until_s - 1e-9 => {
                self.orders.pick(order, now);
                let from = self.robot_cell(id);
                let zone = statics.zones.of(self.orders.get(order).face);
                let drop = (statics.zones.drops(zone).iter().copied())
                    .filter_map(|d| {
                        let at = layout.drop_points[d.index()];
                        let busy = self.drop_claims[d] > 0 || self.occupied_by_other(at, id);
                        Some((busy, statics.grid.distance_m(from, at)?, d))
                    })
                    .min_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)))
                    .map(|(_, _, d)| d)
                    .expect("check_usable guarantees a reachable drop point");
                self.drop_claims[drop] += 1;
                let robot = &mut self.robots[id];
                robot.task = Task::ToDrop { order, drop };
                robot.nav.set_goal(layout.drop_points[drop.index()]);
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
                let capacity = self.statics.class(id).capacity;
                let robot = &mut self.robots[id];
                robot.battery =
                    (robot.battery + cfg.battery.charge_per_s * cfg.physics_dt_s).min(capacity);
                if robot.battery >= capacity {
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
    pub(super) fn strand(&mut self, id: RobotId, now: f64) {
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
}

/// An exponential inter-arrival time (infinite for a zero rate).
pub(super) fn exponential(rng: &mut ChaCha8Rng, rate: f64) -> f64 {
    if rate <= 0.0 {
        return f64::INFINITY;
    }
    let u: f64 = rng.random();
    -(1.0 - u).ln() / rate
}
