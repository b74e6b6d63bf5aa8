//! The rapier2d side of the world: static colliders from the map, one dynamic body per robot.
//!
//! [`PhysicsState`] is everything that determines the future (all rapier sets) and is cheap to
//! clone for counterfactual re-simulation. [`PhysicsScratch`] is rapier's pipeline workspace:
//! it holds no state that affects results, so a cloned world gets a fresh one.

use crate::scenario::{Cell, Layout};
use rapier2d::prelude::*;

/// Solver substeps per physics step.
const SOLVER_ITERATIONS: usize = 4;

/// Whether a robot can move more than its radius in one step, the tunnelling bound of
/// [`PhysicsState::new`].
pub fn needs_ccd(robot_radius: f32, max_speed: f32, dt: f32) -> bool {
    max_speed * dt > robot_radius
}

/// All rapier sets of the warehouse. Clone it to branch the world.
#[derive(Clone)]
pub struct PhysicsState {
    integration_parameters: IntegrationParameters,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    /// One body per robot, indexed by robot id.
    robot_bodies: Vec<RigidBodyHandle>,
}

/// rapier's scratch workspace; cloning gives a new empty one.
pub struct PhysicsScratch {
    pipeline: PhysicsPipeline,
    ccd: CCDSolver,
}

impl PhysicsScratch {
    /// A fresh pipeline and CCD solver.
    pub fn new() -> Self {
        Self {
            pipeline: PhysicsPipeline::new(),
            ccd: CCDSolver::new(),
        }
    }
}

impl Default for PhysicsScratch {
    fn default() -> Self {
        Self::new()
    }
}

impl Clone for PhysicsScratch {
    fn clone(&self) -> Self {
        Self::new()
    }
}

impl PhysicsState {
    /// Builds the static warehouse from `layout` (one cuboid per rectangle of solid
    /// cells, plus a boundary around the map) and one round robot body at each start.
    ///
    /// `max_speed` (m/s) decides whether rapier's continuous collision detection is needed:
    /// a robot that moves at most its own radius per step cannot pass through another robot
    /// (two radii thick) or a rack (a whole cell, 1 m), so the contacts of the next step
    /// resolve any overlap and CCD is switched off. Faster robots keep it.
    pub fn new(
        layout: &Layout,
        starts: &[Cell],
        robot_radius: f32,
        max_speed: f32,
        dt: f32,
    ) -> PhysicsState {
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        for rect in layout.solid_rects() {
            let half = Vector::new(rect.width as f32 * 0.5, rect.height as f32 * 0.5);
            let world_from_rect = Vector::new(
                rect.first.col as f32 + half.x,
                rect.first.row as f32 + half.y,
            );
            colliders.insert(
                ColliderBuilder::cuboid(half.x, half.y)
                    .translation(world_from_rect)
                    .friction(0.0),
            );
        }
        let (w, h) = (layout.width as f32, layout.height as f32);
        for (center, half) in [
            (Vector::new(w * 0.5, -0.5), Vector::new(w * 0.5 + 1.0, 0.5)),
            (
                Vector::new(w * 0.5, h + 0.5),
                Vector::new(w * 0.5 + 1.0, 0.5),
            ),
            (Vector::new(-0.5, h * 0.5), Vector::new(0.5, h * 0.5 + 1.0)),
            (
                Vector::new(w + 0.5, h * 0.5),
                Vector::new(0.5, h * 0.5 + 1.0),
            ),
        ] {
            colliders.insert(
                ColliderBuilder::cuboid(half.x, half.y)
                    .translation(center)
                    .friction(0.0),
            );
        }
        let robot_bodies = starts
            .iter()
            .map(|cell| {
                let (x, y) = cell.center();
                let body = RigidBodyBuilder::dynamic()
                    .translation(Vector::new(x, y))
                    .lock_rotations()
                    .can_sleep(false)
                    .build();
                let handle = bodies.insert(body);
                colliders.insert_with_parent(
                    ColliderBuilder::ball(robot_radius)
                        .friction(0.0)
                        .restitution(0.0)
                        .density(1.0),
                    handle,
                    &mut bodies,
                );
                handle
            })
            .collect();
        let defaults = IntegrationParameters::default();
        let integration_parameters = IntegrationParameters {
            dt,
            num_solver_iterations: SOLVER_ITERATIONS,
            // 0 switches all CCD off (rapier's documented global switch).
            max_ccd_substeps: if needs_ccd(robot_radius, max_speed, dt) {
                defaults.max_ccd_substeps
            } else {
                0
            },
            ..defaults
        };
        PhysicsState {
            integration_parameters,
            islands: IslandManager::new(),
            // A small tree (8-32 robots, 5-30 static rectangles): the incremental optimizer
            // costs more than it saves (measured with `fleetcredit bench`).
            broad_phase: BroadPhaseBvh::with_optimization_strategy(BvhOptimizationStrategy::None),
            narrow_phase: NarrowPhase::new(),
            bodies,
            colliders,
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            robot_bodies,
        }
    }

    /// Whether rapier's continuous collision detection runs (see [`PhysicsState::new`]).
    pub fn ccd_enabled(&self) -> bool {
        self.integration_parameters.max_ccd_substeps > 0
    }

    /// World position of robot `id` (metres).
    pub fn robot_position(&self, id: usize) -> (f32, f32) {
        let t = self.bodies[self.robot_bodies[id]].translation();
        (t.x, t.y)
    }

    /// Sets robot `id`'s velocity command (m/s) for the next step.
    pub fn command_velocity(&mut self, id: usize, vx: f32, vy: f32) {
        self.bodies[self.robot_bodies[id]].set_linvel(Vector::new(vx, vy), true);
    }

    /// Removes robot `id`'s body and collider from the simulation for good (a branch that
    /// simulates some robots only): the robot's position and velocity may not be asked for
    /// or set after this.
    pub fn remove_robot(&mut self, id: usize) {
        self.bodies.remove(
            self.robot_bodies[id],
            &mut self.islands,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            true,
        );
    }

    /// Advances physics by one time step, top-down (no gravity).
    pub fn step(&mut self, scratch: &mut PhysicsScratch) {
        scratch.pipeline.step(
            Vector::ZERO,
            &self.integration_parameters,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut scratch.ccd,
            &(),
            &(),
        );
    }
}
