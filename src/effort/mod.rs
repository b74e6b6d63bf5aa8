//! The source chapter's effort game, reproduced: the game as a [`MultiAgentEnv`]
//! ([`EffortGame`]), the chapter's own learner beside the testbed's credit modules, and the
//! team-size study with its figure. Its scenario kinds are parsed in [`crate::scenario`].
//!
//! [`MultiAgentEnv`]: crate::env::MultiAgentEnv

pub mod chapter;
pub mod game;
pub mod plot;
pub mod study;

pub use chapter::{Baseline, MethodResult, chapter_learner, module_learner, run_all};
pub use game::{EFFORT, EffortGame, NOOP};
pub use plot::scaling_svg;
pub use study::{ScalingRow, scaling_study};
