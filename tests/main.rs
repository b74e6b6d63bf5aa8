//! The integration tests, as one binary (one link instead of one per file): each module
//! reads like a user's session with the library or the `fleetcredit` binary.

mod common;

mod battery_reserve;
mod bench_command;
mod cli_errors;
mod cli_reference;
mod critics;
mod detector;
mod determinism;
mod difference_reward;
mod effort_game;
mod fidelity_command;
mod figures;
mod ground_truth;
mod heuristic_fleet;
mod main_job;
mod outputs;
mod physics_invariants;
mod planner;
mod properties;
mod recording;
mod robot_classes;
mod sweep_command;
mod training;
mod tune_command;
mod unprivileged;
mod zones;
