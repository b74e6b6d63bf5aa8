//! Built without the `record` feature: `--record` is refused with a clear error.

use super::FleetEpisode;
use crate::sim::Statics;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A recording could not be made.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("cannot record to {}: this build has no rerun support (build with the `record` feature)", .path.display())]
    Unavailable { path: PathBuf },
}

/// Never constructed in this build.
pub enum Recorder {}

impl Recorder {
    pub fn to_file(path: &Path) -> Result<Recorder, RecordError> {
        Err(RecordError::Unavailable {
            path: path.to_path_buf(),
        })
    }

    pub fn training_point(&mut self, _: &str, _: usize, _: f64, _: f64, _: f64) {
        match *self {}
    }

    pub fn episode(&mut self, _: &Arc<Statics>, _: &FleetEpisode) {
        match *self {}
    }

    pub fn finish(self) -> Result<(), RecordError> {
        match self {}
    }
}
