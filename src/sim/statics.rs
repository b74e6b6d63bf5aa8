//! What never changes during an episode, shared by every clone of a world.

use super::grid::NavGrid;
use super::physics::PhysicsState;
use super::zones::Zones;
use crate::scenario::{RobotClass, Scenario, ScenarioConfig};

/// What never changes during an episode: the scenario, the navigation graph and the
/// physics of an empty-handed start. Shared by every clone of a world.
#[derive(Clone)]
pub struct Statics {
    /// The checked scenario.
    pub scenario: Scenario,
    /// The navigation graph of the layout, with the path lengths from its goal cells.
    pub grid: NavGrid,
    /// Physics at the start of an episode (robots at their starts).
    pub initial_physics: PhysicsState,
    /// Physics ticks per decision.
    pub ticks_per_decision: u64,
    /// Physics ticks per episode.
    pub episode_ticks: u64,
    /// Every robot's own speed, capacity and drain, by id (the fleet's unless the scenario has
    /// `[[robots.classes]]`).
    pub classes: Vec<RobotClass>,
    /// The floor's zones: each robot's home zone and what each zone holds.
    pub zones: Zones,
}

impl Statics {
    /// The statics of `scenario`: its navigation graph, start physics and tick counts.
    pub fn new(scenario: Scenario) -> Statics {
        let cfg = &scenario.config;
        let grid = NavGrid::new(&scenario.layout, &scenario.config.zones);
        let zones = Zones::new(&scenario);
        let starts = &scenario.layout.robot_starts[..cfg.robots.count];
        let classes = cfg.robot_classes();
        // Continuous collision detection is decided by the fastest robot.
        let fastest = classes.iter().map(|c| c.max_speed_mps).fold(0.0, f64::max);
        let initial_physics = PhysicsState::new(
            &scenario.layout,
            starts,
            cfg.robots.radius_m as f32,
            fastest as f32,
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
            classes,
            zones,
        }
    }

    /// Robot `id`'s own speed, capacity and drain.
    pub fn class(&self, id: super::RobotId) -> &RobotClass {
        &self.classes[id.index()]
    }

    /// The scenario's configuration.
    pub fn config(&self) -> &ScenarioConfig {
        &self.scenario.config
    }
}
