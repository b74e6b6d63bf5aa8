//! What never changes during an episode, shared by every clone of a world.

use super::grid::NavGrid;
use super::physics::PhysicsState;
use crate::scenario::{Scenario, ScenarioConfig};

/// What never changes during an episode: the scenario, the navigation graph and the
/// physics of an empty-handed start. Shared by every clone of a world.
#[derive(Clone)]
pub struct Statics {
    /// The checked scenario.
    pub scenario: Scenario,
    /// The navigation graph of the layout, with its all-pairs path lengths.
    pub grid: NavGrid,
    /// Physics at the start of an episode (robots at their starts).
    pub initial_physics: PhysicsState,
    /// Physics ticks per decision.
    pub ticks_per_decision: u64,
    /// Physics ticks per episode.
    pub episode_ticks: u64,
}

impl Statics {
    /// The statics of `scenario`: its navigation graph, start physics and tick counts.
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

    /// The scenario's configuration.
    pub fn config(&self) -> &ScenarioConfig {
        &self.scenario.config
    }
}
