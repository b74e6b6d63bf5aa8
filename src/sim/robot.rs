//! A robot's task-level state, its battery and its per-episode tallies.

use super::nav::Nav;
use super::{DropId, OrderId, PadId, RobotId};
use serde::Serialize;

/// What a robot is doing. `Free` robots wait for a decision; all others are busy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Task {
    /// Waiting for a decision.
    Free,
    /// Driving to the pick face of `order`.
    ToPick { order: OrderId },
    /// Picking `order` until `until_s`.
    Picking { order: OrderId, until_s: f64 },
    /// Carrying `order` to drop point index `drop`.
    ToDrop { order: OrderId, drop: DropId },
    /// Dropping `order` at drop point `drop` until `until_s`.
    Dropping {
        order: OrderId,
        drop: DropId,
        until_s: f64,
    },
    /// Waiting where it stands for a charging pad to free up.
    AwaitPad,
    /// Driving to charging pad index `pad`.
    ToPad { pad: PadId },
    /// Charging on `pad` until full.
    Charging { pad: PadId },
    /// Full, sitting on `pad` until `until_s`.
    DockDwell { pad: PadId, until_s: f64 },
    /// Idle where it stands until `until_s` (the no-op decision).
    Parked { until_s: f64 },
    /// Battery empty: out for the rest of the episode.
    Stranded,
}

impl Task {
    /// Coarse state used in observations, reports and recordings.
    pub fn phase(&self) -> Phase {
        match self {
            Task::Free => Phase::Free,
            Task::ToPick { .. } | Task::Picking { .. } => Phase::ToPick,
            Task::ToDrop { .. } | Task::Dropping { .. } => Phase::Carrying,
            Task::AwaitPad
            | Task::ToPad { .. }
            | Task::Charging { .. }
            | Task::DockDwell { .. } => Phase::Charging,
            Task::Parked { .. } => Phase::Parked,
            Task::Stranded => Phase::Stranded,
        }
    }

    /// The pad this task holds, if any.
    pub fn pad(&self) -> Option<PadId> {
        match *self {
            Task::ToPad { pad } | Task::Charging { pad } | Task::DockDwell { pad, .. } => Some(pad),
            _ => None,
        }
    }
}

/// Coarse robot state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Phase {
    Free,
    ToPick,
    Carrying,
    Charging,
    Parked,
    Stranded,
}

impl Phase {
    pub const ALL: [Phase; 6] = [
        Phase::Free,
        Phase::ToPick,
        Phase::Carrying,
        Phase::Charging,
        Phase::Parked,
        Phase::Stranded,
    ];
}

/// Per-episode tallies of one robot.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct RobotTally {
    pub deliveries: usize,
    pub metres: f64,
    pub energy: f64,
    /// Seconds idle (free, parked, on a pad at full battery, or waiting for a pad at full
    /// battery) while orders were pending.
    pub idle_s: f64,
    /// Seconds standing on a charging pad.
    pub dock_s: f64,
    /// Seconds on a pad at full battery.
    pub dock_full_s: f64,
    /// Seconds spent with no progress on a drive.
    pub blocked_s: f64,
    /// When the battery ran out, if it did.
    pub stranded_at_s: Option<f64>,
    pub replans: usize,
}

/// One robot of the fleet.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    pub id: RobotId,
    pub battery: f64,
    pub task: Task,
    /// Heading in radians (world frame, x east, y down), the direction it last drove.
    pub heading: f32,
    /// Position of the robot's centre in the world frame (metres), after the last tick.
    pub world_from_robot: (f32, f32),
    pub nav: Nav,
    pub tally: RobotTally,
    /// Current continuous stretch with no progress on a drive, seconds.
    pub stuck_s: f64,
    /// Longest such stretch in the episode, seconds.
    pub longest_stuck_s: f64,
    /// No-progress time since the last re-plan, seconds (triggers the next re-plan).
    pub stalled_s: f64,
}
