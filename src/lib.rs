//! fleetcredit: a testbed for multi-agent credit assignment in a simulated warehouse fleet.
//!
//! Modules follow the flow of an experiment, and each imports only those above it in this
//! list (see ARCHITECTURE.md for the map):
//! - [`files`], [`interrupt`], [`stats`]: bounded reads and atomic writes, the interrupt
//!   request, summaries (used at every level).
//! - [`scenario`]: scenario files (the world) and layout maps, loaded once and checked.
//! - [`experiment`]: experiment files (what is learned and judged in a world), overrides,
//!   seeds: the one checked value every job runs.
//! - [`sim`]: the rapier2d warehouse (navigation, robots, batteries, orders).
//! - [`env`]: the multi-agent environment interface over the simulation.
//! - [`nn`]: the small MLP and Adam that actors and critics are made of.
//! - [`policy`]: fleet policies (scripted and learned actors), their dice, stored fleets.
//! - [`rollout`]: the one episode loop and what observes it (summaries, training batches).
//! - [`credit`]: credit modules, one file each, behind one trait and one enum.
//! - [`train`]: the one learner every module shares.
//! - [`detect`]: the freeloader detector.
//! - [`report`]: tables and JSON; [`plot`]: SVG figures; [`record`]: rerun recordings.
//! - [`effort`]: the source chapter's effort game, its learner and the team-size study.
//! - [`jobs`]: the experiments the command line runs, as library calls.
//! - [`cli`]: the command line.

#![warn(missing_docs)]

pub mod cli;
pub mod credit;
pub mod detect;
pub mod effort;
pub mod env;
pub mod error;
pub mod experiment;
pub(crate) mod files;
pub(crate) mod interrupt;
pub mod jobs;
pub(crate) mod nn;
pub mod palette;
pub mod plan;
pub(crate) mod plot;
pub mod policy;
pub mod record;
pub mod report;
pub mod rollout;
pub mod scenario;
pub mod sim;
pub(crate) mod stats;
pub mod train;

/// The checkout the unit tests run in. Cargo sets `CARGO_MANIFEST_DIR` when it runs a test,
/// so it is read at run time: a test binary built in another clone of the same sources, and
/// reused by cargo, keeps the compile-time path of a folder that may be gone.
#[cfg(test)]
pub(crate) fn checkout() -> std::path::PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")))
}
