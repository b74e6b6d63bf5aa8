//! Traffic: steering along the planned path, the safety field, and resolving blockages
//! between robots.

use super::World;
use crate::scenario::Cell;
use crate::sim::RobotId;
use crate::sim::Statics;
use crate::sim::nav::Steer;

/// Robots sorted by the map cell their centre is in (row by row), rebuilt whenever the robots
/// have moved (after each tick's physics), so it holds between ticks and while robots steer: a
/// query near a point looks at the cells within range, not at every robot. Not kept for small
/// fleets, where the scan is cheaper.
#[derive(Debug, Clone, Default)]
pub(super) struct Nearby {
    width: usize,
    /// (cell key, robot index), sorted.
    keyed: Vec<(u32, u32)>,
    /// Whether the order is of where the robots stand now.
    valid: bool,
}

/// Fleets up to this size scan every robot instead.
const NEARBY_MIN_ROBOTS: usize = 48;

impl Nearby {
    /// Sorts `positions` (world frame, metres; `None` for a robot left out) by cell on a map
    /// `width` x `height` cells.
    pub(super) fn rebuild(
        &mut self,
        width: usize,
        height: usize,
        positions: impl ExactSizeIterator<Item = Option<(f32, f32)>>,
    ) {
        self.valid = false;
        if positions.len() <= NEARBY_MIN_ROBOTS {
            return;
        }
        self.width = width;
        let cell = |v: f32, cells: usize| (v.max(0.0) as usize).min(cells.saturating_sub(1));
        self.keyed.clear();
        self.keyed
            .extend(positions.enumerate().filter_map(|(k, at)| {
                let (x, y) = at?;
                Some(((cell(y, height) * width + cell(x, width)) as u32, k as u32))
            }));
        self.keyed.sort_unstable();
        self.valid = true;
    }

    /// The robots are moving: the order is stale until rebuilt.
    pub(super) fn invalidate(&mut self) {
        self.valid = false;
    }

    /// Whether the order is of where the robots stand now.
    pub(super) fn is_valid(&self) -> bool {
        self.valid
    }

    /// Every robot whose cell is within `range` metres of (`x`, `y`) along both axes (a
    /// superset of those within `range`).
    pub(super) fn within(&self, x: f32, y: f32, range: f32) -> impl Iterator<Item = usize> + '_ {
        let span = |v: f32| {
            (
                (v - range).floor().max(0.0) as u32,
                (v + range).floor().max(0.0) as u32,
            )
        };
        let (c0, c1) = span(x);
        let (r0, r1) = span(y);
        let c1 = c1.min(self.width as u32 - 1);
        (r0..=r1).flat_map(move |row| {
            let (lo, hi) = (row * self.width as u32 + c0, row * self.width as u32 + c1);
            let start = self.keyed.partition_point(|&(key, _)| key < lo);
            self.keyed[start..]
                .iter()
                .take_while(move |&&(key, _)| key <= hi)
                .map(|&(_, k)| k as usize)
        })
    }
}

impl World {
    /// The velocity command of robot `id` for this tick; handles arrivals and re-planning.
    pub(super) fn steer(&mut self, statics: &Statics, id: RobotId, now: f64) -> (f32, f32) {
        let cfg = statics.config();
        let dt = cfg.physics_dt_s as f32;
        let max_speed = statics.class(id).max_speed_mps as f32;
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
    pub(super) fn resolve_blockage(&mut self, id: RobotId) {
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
    /// of the direction `(dx, dy)`, a unit vector); the lowest id of equals.
    pub(super) fn robot_ahead(&self, id: RobotId, dx: f32, dy: f32, range: f32) -> Option<RobotId> {
        let (x, y) = self.robots[id].world_from_robot;
        let ahead = |j: usize| {
            let r = &self.robots[j];
            let (ox, oy) = (r.world_from_robot.0 - x, r.world_from_robot.1 - y);
            let dist = (ox * ox + oy * oy).sqrt();
            (r.id != id && dist < range && ox * dx + oy * dy >= 0.8 * dist).then_some((dist, r.id))
        };
        let mut nearest: Option<(f32, RobotId)> = None;
        self.visit_near(x, y, range, |j| {
            if let Some(c) = ahead(j)
                && nearest.is_none_or(|n| c.0.total_cmp(&n.0).then(c.1.cmp(&n.1)).is_lt())
            {
                nearest = Some(c);
            }
        });
        nearest.map(|(_, j)| j)
    }

    /// A neighbouring cell of robot `id` clear of every other robot, as far as possible from
    /// `blocker`.
    pub(super) fn side_step_cell(&self, id: RobotId, blocker: RobotId) -> Option<Cell> {
        let clearance = 3.0 * self.config().robots.radius_m as f32;
        let (bx, by) = self.robots[blocker].world_from_robot;
        self.statics
            .grid
            .neighbours(self.robot_cell(id))
            .filter(|c| {
                let (cx, cy) = c.center();
                let mut clear = true;
                self.visit_near(cx, cy, clearance, |j| {
                    let r = &self.robots[j];
                    clear &= r.id == id
                        || (cx - r.world_from_robot.0).powi(2)
                            + (cy - r.world_from_robot.1).powi(2)
                            >= clearance * clearance;
                });
                clear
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
    pub(super) fn safety_factor(&self, id: RobotId, vx: f32, vy: f32) -> f32 {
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

    pub(super) fn plan(&mut self, id: RobotId) {
        let goal = self.robots[id].nav.goal.expect("planning needs a goal");
        let from = self.robot_cell(id);
        let avoid = self.robots[id].nav.avoid_others;
        // Routing around the others: a cell is blocked if standing on its centre would
        // overlap another robot (with a margin), except the cell the robot is in. The blocked
        // cells are found once per plan around each other robot (the same test, cell by
        // cell) rather than by testing every robot at every cell the search expands.
        let clearance = 3.0 * self.config().robots.radius_m as f32;
        let span = |v: f32| {
            let low = (v - clearance - 0.5).floor() as i64 - 1;
            let high = (v + clearance - 0.5).ceil() as i64 + 1;
            (low.max(0) as usize)..=(high.max(0) as usize)
        };
        let mut near: Vec<Cell> = Vec::new();
        let others = RobotId::all(self.robots.len()).filter(|&j| j != id && !self.is_absent(j));
        for j in others.filter(|_| avoid) {
            let (x, y) = self.robots[j].world_from_robot;
            for row in span(y) {
                for col in span(x) {
                    let c = Cell { col, row };
                    let (cx, cy) = c.center();
                    if (cx - x).powi(2) + (cy - y).powi(2) < clearance * clearance {
                        near.push(c);
                    }
                }
            }
        }
        near.sort_unstable();
        near.dedup();
        let blocked = |c: Cell| c != from && near.binary_search(&c).is_ok();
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
                robot.nav.wait_s = 0.5 + 0.25 * (id.index() % 4) as f64;
            }
            None => robot.nav.wait_s = 1.0,
        }
    }
}
