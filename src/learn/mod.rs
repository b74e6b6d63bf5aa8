//! Learning: decentralized actors trained centrally by one actor-critic learner whose
//! advantage comes from a pluggable credit module (see [`crate::credit`]).

pub mod actor;
pub mod batch;
pub mod mlp;
pub mod trainer;

pub use actor::{Actor, ActorFleet};
pub use batch::{Batch, Episode, collect_batch, collect_episode};
pub use trainer::{TrainError, TrainSettings, Trained, UpdateLog, train};
