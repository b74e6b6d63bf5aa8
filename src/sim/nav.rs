//! Waypoint following: a planned path of cell centres driven by velocity commands.
//!
//! The controller steers straight at the next waypoint at full speed, slows onto the last one,
//! and leaves re-planning decisions (blocked too long, pushed off the path) to the world.

use crate::scenario::Cell;

/// Distance (m) at which an intermediate waypoint counts as passed.
const WAYPOINT_TOLERANCE_M: f32 = 0.35;
/// Distance (m) from the goal centre at which a robot has arrived.
pub const ARRIVAL_TOLERANCE_M: f32 = 0.1;
/// Farther than this from the next waypoint, the robot was pushed off its path: re-plan.
const OFF_PATH_M: f32 = 2.0;

/// Navigation state of one robot.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Nav {
    /// Goal cell of the current drive.
    pub goal: Option<Cell>,
    /// Remaining waypoints, the goal last.
    pub path: Vec<Cell>,
    /// Index of the waypoint being driven to.
    pub next: usize,
    /// Standing still (after a failed re-plan) for this many more seconds.
    pub wait_s: f64,
    /// The next plan should route around the cells other robots stand on.
    pub avoid_others: bool,
    /// The path is a side-step out of another robot's way, not the way to the goal.
    pub detour: bool,
}

/// What the controller wants this step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Steer {
    /// Drive with this velocity (m/s, world frame).
    Drive {
        /// Velocity along x (east), in metres per second.
        vx: f32,
        /// Velocity along y (down), in metres per second.
        vy: f32,
    },
    /// At the goal.
    Arrived,
    /// A path is needed before driving.
    NeedPlan,
    /// Hold still this step.
    Hold,
}

impl Nav {
    /// Starts a drive to `goal`; the path is planned on the next step.
    pub fn set_goal(&mut self, goal: Cell) {
        *self = Nav {
            goal: Some(goal),
            ..Nav::default()
        };
    }

    /// Ends the drive.
    pub fn clear(&mut self) {
        *self = Nav::default();
    }

    /// Installs a freshly planned path.
    pub fn set_path(&mut self, path: Vec<Cell>) {
        self.path = path;
        self.next = 0;
        self.avoid_others = false;
        self.detour = false;
    }

    /// Drops the path; the next one is planned around the other robots.
    pub fn replan_avoiding_others(&mut self) {
        self.path.clear();
        self.avoid_others = true;
        self.detour = false;
    }

    /// Steps aside to `cell`, pauses there, then plans around the others to the goal.
    pub fn detour_via(&mut self, cell: Cell) {
        self.path = vec![cell];
        self.next = 0;
        self.detour = true;
    }

    /// Velocity command towards the next waypoint, from `world_from_robot` (the robot's
    /// position in metres), at most `max_speed`, for a step of `dt` seconds.
    pub fn steer(&mut self, world_from_robot: (f32, f32), max_speed: f32, dt: f32) -> Steer {
        let Some(goal) = self.goal else {
            return Steer::Hold;
        };
        if self.wait_s > 0.0 {
            self.wait_s -= dt as f64;
            return Steer::Hold;
        }
        if self.path.is_empty() {
            let (gx, gy) = goal.center();
            let d = ((gx - world_from_robot.0).powi(2) + (gy - world_from_robot.1).powi(2)).sqrt();
            return if d < ARRIVAL_TOLERANCE_M {
                Steer::Arrived
            } else {
                Steer::NeedPlan
            };
        }
        let last = self.path.len() - 1;
        loop {
            let (tx, ty) = self.path[self.next].center();
            let (dx, dy) = (tx - world_from_robot.0, ty - world_from_robot.1);
            let d = (dx * dx + dy * dy).sqrt();
            if self.next < last && d < WAYPOINT_TOLERANCE_M {
                self.next += 1;
                continue;
            }
            if self.next == last && d < ARRIVAL_TOLERANCE_M {
                if self.detour {
                    // Out of the way: let the other robot pass, then head for the goal.
                    self.replan_avoiding_others();
                    self.wait_s = 1.0;
                    return Steer::Hold;
                }
                return Steer::Arrived;
            }
            if d > OFF_PATH_M {
                self.path.clear();
                return Steer::NeedPlan;
            }
            // Full speed between waypoints; onto the goal, at most what lands on it this step.
            let speed = if self.next == last {
                max_speed.min(d / dt)
            } else {
                max_speed
            };
            return Steer::Drive {
                vx: dx / d * speed,
                vy: dy / d * speed,
            };
        }
    }
}
