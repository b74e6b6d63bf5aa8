//! Built without the `record` feature: `--record` is refused with a clear error.

use super::EpisodeCapture;
use crate::detect::Flag;
use crate::scenario::Layout;
use std::path::{Path, PathBuf};

/// A recording could not be made.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// This build has no rerun support.
    #[error("cannot record to {}: this build has no rerun support (build with the `record` feature)", .path.display())]
    Unavailable {
        /// The recording asked for.
        path: PathBuf,
    },
}

/// Never constructed in this build.
pub enum Recorder {}

impl Recorder {
    /// Refuses: this build cannot record.
    pub fn to_file(path: &Path) -> Result<Recorder, RecordError> {
        Err(RecordError::Unavailable {
            path: path.to_path_buf(),
        })
    }

    /// Never called (no recorder exists in this build).
    pub fn training_point(&mut self, _: &str, _: usize, _: f64, _: f64, _: f64) {
        match *self {}
    }

    /// Never called (no recorder exists in this build).
    pub fn fidelity_point(&mut self, _: &str, _: usize, _: &[(&str, f64)]) {
        match *self {}
    }

    /// Never called (no recorder exists in this build).
    pub fn episode(
        &mut self,
        _: &Layout,
        _: &str,
        _: &EpisodeCapture,
        _: &[Flag],
        _: Option<&[f32]>,
    ) {
        match *self {}
    }

    /// Never called (no recorder exists in this build).
    pub fn finish(self) -> Result<(), RecordError> {
        match self {}
    }
}
