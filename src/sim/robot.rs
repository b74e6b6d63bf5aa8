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
    ToPick {
        /// The order claimed.
        order: OrderId,
    },
    /// Picking `order` until `until_s`.
    Picking {
        /// The order being picked.
        order: OrderId,
        /// Simulated time the pick ends, in seconds.
        until_s: f64,
    },
    /// Carrying `order` to drop point index `drop`.
    ToDrop {
        /// The order carried.
        order: OrderId,
        /// The drop point heading for.
        drop: DropId,
    },
    /// Dropping `order` at drop point `drop` until `until_s`.
    Dropping {
        /// The order being dropped.
        order: OrderId,
        /// The drop point.
        drop: DropId,
        /// Simulated time the drop ends, in seconds.
        until_s: f64,
    },
    /// Waiting where it stands for a charging pad to free up.
    AwaitPad,
    /// Driving to charging pad index `pad`.
    ToPad {
        /// The pad heading for (claimed).
        pad: PadId,
    },
    /// Charging on `pad` until full.
    Charging {
        /// The pad it charges on.
        pad: PadId,
    },
    /// Full, sitting on `pad` until `until_s`.
    DockDwell {
        /// The pad it sits on.
        pad: PadId,
        /// Simulated time it leaves the pad, in seconds.
        until_s: f64,
    },
    /// Idle where it stands until `until_s` (the no-op decision).
    Parked {
        /// Simulated time the park ends, in seconds.
        until_s: f64,
    },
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
    /// Waiting for a decision.
    Free,
    /// Driving to a pick face or picking.
    ToPick,
    /// Carrying an order to a drop point or dropping it.
    Carrying,
    /// Waiting for, driving to, charging on or sitting on a charging pad.
    Charging,
    /// Idle after a Park decision.
    Parked,
    /// Out of battery for the rest of the episode.
    Stranded,
}

impl Phase {
    /// Every phase, in the order of the one-hot phase features.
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
    /// Orders delivered.
    pub deliveries: usize,
    /// Metres driven.
    pub metres: f64,
    /// Battery energy drained, in energy units.
    pub energy: f64,
    /// Seconds idle while orders were pending: free, parked, on a charging trip begun nearly
    /// full, or stranded (not the dwell on the pad that ends a charge).
    pub idle_s: f64,
    /// Seconds standing on a charging pad.
    pub dock_s: f64,
    /// Seconds on a pad at full battery.
    pub dock_full_s: f64,
    /// Seconds spent with no progress on a drive.
    pub blocked_s: f64,
    /// When the battery ran out, if it did.
    pub stranded_at_s: Option<f64>,
    /// Re-plans around blockages.
    pub replans: usize,
}

/// One robot of the fleet.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// The robot's id, its index in the fleet.
    pub id: RobotId,
    /// Charge left, in energy units.
    pub battery: f64,
    /// What the robot is doing.
    pub task: Task,
    /// Heading in radians (world frame, x east, y down), the direction it last drove.
    pub heading: f32,
    /// Position of the robot's centre in the world frame (metres), after the last tick.
    pub world_from_robot: (f32, f32),
    /// Its navigation state: the path it drives and its progress along it.
    pub nav: Nav,
    /// What it did this episode.
    pub tally: RobotTally,
    /// Current continuous stretch with no progress on a drive, seconds.
    pub stuck_s: f64,
    /// Longest such stretch in the episode, seconds.
    pub longest_stuck_s: f64,
    /// No-progress time since the last re-plan, seconds (triggers the next re-plan).
    pub stalled_s: f64,
    /// The charging trip under way began with the battery at
    /// [`super::world::NEEDLESS_CHARGE_FRACTION`] of its capacity or more: counted as idle
    /// time (a trip that charges more is not).
    pub needless_charge: bool,
}
