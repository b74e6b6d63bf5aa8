//! fleetcredit: a testbed for multi-agent credit assignment in a simulated warehouse fleet.
//!
//! Modules follow the flow of an experiment; see ARCHITECTURE.md for the map.
//! - [`scenario`]: scenario files and layout maps, loaded and checked.
//! - [`sim`]: the rapier2d warehouse (navigation, robots, batteries, orders).
//! - [`env`]: the multi-agent environment interface over the simulation.
//! - [`policy`]: scripted fleets (heuristic, random, forced loiterers).
//! - [`rollout`]: running episodes and summarising them.
//! - [`record`]: rerun recordings.
//! - [`report`]: tables and JSON.
//! - [`chapter`]: the source chapter's effort game, reproduced.
//! - [`experiment`]: training, evaluation and sweeps as the command line runs them.
//! - [`bench`]: the `bench` command.
//! - [`cli`]: the command line.

pub mod bench;
pub mod chapter;
pub mod cli;
pub mod credit;
pub mod detect;
pub mod env;
pub mod error;
pub mod experiment;
pub mod learn;
pub mod policy;
pub mod record;
pub mod report;
pub mod rollout;
pub mod scenario;
pub mod sim;
