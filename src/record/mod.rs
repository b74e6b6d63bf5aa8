//! rerun recordings (`--record PATH.rrd`) for viewing a run afterwards.
//!
//! An evaluated episode is captured while it is evaluated ([`EpisodeCapture`], an observer of
//! the episode loop), so the recording shows the episode the report describes. The capture
//! is plain data; the [`Recorder`] sends it, with the detector's flags and the module's
//! credit, once the report is made.
//!
//! Entity paths (also in docs/recordings.md):
//! - `<fleet>/world/{walls,racks,pack_station,pick_faces,drop_points,charging_pads}`: static
//!   Boxes2D with labels, so every fleet root is a complete 2D view;
//! - `<fleet>/world/frame`: a transparent box a margin larger than the layout, so every
//!   fleet's map is framed the same whatever its robots' labels reach;
//! - `<fleet>/robots/<id>/body` (Points2D, a disc labelled with the id), `footprint` (closed
//!   LineStrips2D) and `heading` (Arrows2D), coloured by state, at 0 s and every physics tick;
//! - `<fleet>/robots/<id>/{path, battery, state, credit}` at every decision: the planned path
//!   (LineStrips2D), battery (Scalars), the state code (Scalars, see [`StateCode`]) and, for
//!   trained fleets, the credit signal the module gave the robot where it had a choice;
//! - `<fleet>/orders/pending` (Points2D at the pick faces), `<fleet>/team/{reward,completed}`
//!   (Scalars) and `<fleet>/events` (TextLog);
//! - `training/<module>/{return, orders_per_hour, freeloaders}` and
//!   `training/<module>/fidelity/<truth>` on the `episode` timeline, in a recording of their
//!   own; a file holds only the recordings that have something in them.
//!
//! Episodes use the `sim_time` timeline (seconds). The world frame is the map's: x east, y
//! down, metres, as the 2D view draws it.

#[cfg(feature = "record")]
mod blueprint;
mod capture;
#[cfg(not(feature = "record"))]
mod disabled;
#[cfg(feature = "record")]
mod with_rerun;

pub use capture::{EpisodeCapture, StateCode};
#[cfg(not(feature = "record"))]
pub use disabled::{RecordError, Recorder};
#[cfg(feature = "record")]
pub use with_rerun::{RecordError, Recorder};
