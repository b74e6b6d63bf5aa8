//! The simulated warehouse: navigation grid, rapier physics, robots, batteries and orders.

pub mod grid;
mod ids;
pub mod nav;
pub mod orders;
pub mod physics;
pub mod robot;
mod statics;
pub mod world;
mod zones;

pub use grid::NavGrid;
pub use ids::{DropId, OrderId, PadId, RobotId, ZoneId};
pub use orders::{Order, OrderBook, OrderCounts, OrderStage};
pub use robot::{Phase, Robot, RobotTally, Task};
pub use statics::Statics;
pub use world::{Command, Event, Offered, TickOutcome, World};
pub use zones::Zones;
