//! Scripted fleet policies for reference and calibration: `heuristic`, the constant
//! `always-pick`, `random`, and forced loiterers that sit at the dock (to calibrate the
//! freeloader detector).

use super::{Decision, FleetPolicy};
use crate::env::{WarehouseAction, WarehouseEnv};
use crate::experiment::HeuristicConfig;
use crate::sim::RobotId;
use serde::Serialize;

/// Which scripted policy drives the robots that are not forced to loiter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ScriptedKind {
    /// Pick when the battery is above `heuristic.charge_below`, else charge; park when there
    /// is nothing to do.
    Heuristic,
    /// The constant policy: Pick whenever it is offered, else Charge (the battery reserve, where
    /// the world has one, decides when Pick stops being offered).
    AlwaysPick,
    /// The other constant: Pick whenever it is offered, else Park where Park is offered, else
    /// Charge.
    PickOrPark,
    /// Uniform over the available actions.
    Random,
}

impl ScriptedKind {
    /// Every kind, in the order tables list them.
    pub const ALL: [ScriptedKind; 4] = [
        ScriptedKind::Heuristic,
        ScriptedKind::AlwaysPick,
        ScriptedKind::PickOrPark,
        ScriptedKind::Random,
    ];

    /// The kind's name in flags, files and reports.
    pub fn name(self) -> &'static str {
        match self {
            ScriptedKind::Heuristic => "heuristic",
            ScriptedKind::AlwaysPick => "always-pick",
            ScriptedKind::PickOrPark => "pick-or-park",
            ScriptedKind::Random => "random",
        }
    }
}

impl std::str::FromStr for ScriptedKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        ScriptedKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                let known: Vec<&str> = ScriptedKind::ALL.iter().map(|k| k.name()).collect();
                format!(
                    "unknown scripted policy '{s}' (known: {})",
                    known.join(", ")
                )
            })
    }
}

/// A scripted fleet: one kind for everyone, except the robots in `loiter`.
#[derive(Debug, Clone, PartialEq)]
pub struct ScriptedPolicy {
    /// The policy every robot but the loiterers follows.
    pub kind: ScriptedKind,
    /// Robots forced to loiter at the dock: they always choose Charge, so they sit on a pad
    /// (or wait for one) at full battery.
    pub loiter: Vec<usize>,
    /// The heuristic charges below this battery fraction (`[heuristic] charge_below`).
    pub charge_below: f64,
}

impl ScriptedPolicy {
    /// A fleet of `kind`, the heuristic set by the experiment's `heuristic`.
    pub fn new(kind: ScriptedKind, heuristic: &HeuristicConfig) -> Self {
        Self {
            kind,
            loiter: Vec::new(),
            charge_below: heuristic.charge_below,
        }
    }
}

impl FleetPolicy<WarehouseEnv> for ScriptedPolicy {
    /// `heuristic`, or `heuristic+loiter[2,5]`.
    fn name(&self) -> String {
        let base = self.kind.name();
        if self.loiter.is_empty() {
            base.to_string()
        } else {
            let ids: Vec<String> = self.loiter.iter().map(|i| i.to_string()).collect();
            format!("{base}+loiter[{}]", ids.join(","))
        }
    }

    fn act(&self, env: &WarehouseEnv, decision: &mut Decision) {
        let world = env.world();
        let charge_below = self.charge_below;

        for (agent, &mask) in decision.masks.iter().enumerate() {
            let has = |a: WarehouseAction| mask.contains(a as usize);
            let action = if !mask.is_choice() {
                mask.iter().next().expect("a mask is never empty")
            } else if self.loiter.contains(&agent) {
                // Charge is always available to a free robot: it sits on a pad, or waits for
                // one, at full battery.
                WarehouseAction::Charge as usize
            } else {
                match self.kind {
                    ScriptedKind::Heuristic => {
                        let id = RobotId::new(agent);
                        let battery = world.robot(id).battery;
                        let capacity = world.statics().class(id).capacity;
                        let low = battery < charge_below * capacity;
                        // Low with every pad of its zone taken: keep working while above
                        // half the threshold, else queue for a pad.
                        let pad_free = world.home_pads(id).0 > 0;
                        let can_work =
                            !low || (!pad_free && battery > 0.5 * charge_below * capacity);
                        if can_work && has(WarehouseAction::Pick) {
                            WarehouseAction::Pick as usize
                        } else if low {
                            WarehouseAction::Charge as usize
                        } else {
                            WarehouseAction::Park as usize
                        }
                    }
                    ScriptedKind::AlwaysPick => {
                        if has(WarehouseAction::Pick) {
                            WarehouseAction::Pick as usize
                        } else if has(WarehouseAction::Charge) {
                            WarehouseAction::Charge as usize
                        } else {
                            mask.iter().next().expect("a mask is never empty")
                        }
                    }
                    ScriptedKind::PickOrPark => {
                        let first = [
                            WarehouseAction::Pick,
                            WarehouseAction::Park,
                            WarehouseAction::Charge,
                        ]
                        .into_iter()
                        .find(|&a| has(a));
                        first.map_or_else(
                            || mask.iter().next().expect("a mask is never empty"),
                            |a| a as usize,
                        )
                    }
                    ScriptedKind::Random => {
                        let u = decision.uniform(agent);
                        let k = ((u * mask.count() as f32) as usize).min(mask.count() - 1);
                        mask.iter().nth(k).expect("k < count")
                    }
                }
            };
            decision.actions.push(action);
        }
    }
}
