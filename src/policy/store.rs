//! Stored fleets: `DIR/MODULE.json`, read back with its shape checked against the scenario.

use super::ActorFleet;
use crate::env::MultiAgentEnv;
use crate::files::{read_bounded, write_atomic};
use crate::scenario::CreditKind;
use crate::scenario::limits::{MAX_HIDDEN, MAX_POLICY_FILE_BYTES};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Format version of [`PolicyFile`].
pub const POLICY_FORMAT: u32 = 1;

/// A stored fleet: the actors and what they were trained for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyFile {
    /// Format version of the file ([`POLICY_FORMAT`] when written).
    pub format: u32,
    /// Name of the scenario the fleet was trained on.
    pub scenario: String,
    /// The credit module that trained it.
    pub module: CreditKind,
    /// The actors.
    pub fleet: ActorFleet,
}

/// A policy file could not be read, does not fit, or could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PolicyFileError {
    /// The file cannot be read.
    #[error("cannot read the policy file {}", .path.display())]
    Read {
        /// The policy file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not valid JSON of a policy file.
    #[error("{}: not a fleetcredit policy file ({message})", .path.display())]
    Corrupt {
        /// The policy file.
        path: PathBuf,
        /// What the JSON parser says is wrong.
        message: String,
    },
    /// The file is another format, module or scenario than asked for, or its actors do not fit the
    /// scenario.
    #[error("{}: {message}", .path.display())]
    Mismatch {
        /// The policy file.
        path: PathBuf,
        /// What does not fit.
        message: String,
    },
    /// The file cannot be written.
    #[error("cannot write {}", .path.display())]
    Write {
        /// The policy file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

impl PolicyFile {
    /// Where module `module`'s fleet is stored in `dir`.
    pub fn path(dir: &Path, module: CreditKind) -> PathBuf {
        dir.join(format!("{}.json", module.name()))
    }

    /// Reads the fleet `module` stored for `scenario` (at most
    /// [`MAX_POLICY_FILE_BYTES`]) and checks that it fits environments shaped like `env`:
    /// the module and scenario it names, its robots, observations and actions, its layer
    /// sizes, and finite weights.
    pub fn read<E: MultiAgentEnv>(
        path: &Path,
        module: CreditKind,
        scenario: &str,
        env: &E,
    ) -> Result<PolicyFile, PolicyFileError> {
        let text =
            read_bounded(path, MAX_POLICY_FILE_BYTES).map_err(|source| PolicyFileError::Read {
                path: path.to_path_buf(),
                source,
            })?;
        let file: PolicyFile =
            serde_json::from_str(&text).map_err(|e| PolicyFileError::Corrupt {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        let mismatch = |message: String| PolicyFileError::Mismatch {
            path: path.to_path_buf(),
            message,
        };
        if file.format != POLICY_FORMAT {
            return Err(mismatch(format!(
                "format {} (this build reads {POLICY_FORMAT})",
                file.format
            )));
        }
        if file.module != module {
            return Err(mismatch(format!(
                "holds a fleet trained with '{}', not '{module}'",
                file.module
            )));
        }
        if file.scenario != scenario {
            return Err(mismatch(format!(
                "holds a fleet trained on scenario '{}', not '{scenario}'",
                file.scenario
            )));
        }
        let robots = env.n_agents();
        if file.fleet.n_agents != robots {
            return Err(mismatch(format!(
                "trained for {} robots, the scenario has {robots}",
                file.fleet.n_agents
            )));
        }
        let expected_actors = if file.fleet.shared { 1 } else { robots };
        let shapes_ok = file.fleet.obs_dim == env.obs_dim()
            && file.fleet.n_actions == env.n_actions()
            && file.fleet.actors.len() == expected_actors
            && file.fleet.actors.iter().all(|a| {
                // What ActorFleet::new builds: linear, or one hidden layer of a bounded width.
                let sizes = &a.net.sizes;
                let hidden_ok = match sizes.len() {
                    2 => true,
                    3 => (1..=MAX_HIDDEN).contains(&sizes[1]),
                    _ => false,
                };
                let n: Option<usize> = sizes.windows(2).try_fold(0usize, |acc, w| {
                    w[0].checked_mul(w[1])?.checked_add(w[1])?.checked_add(acc)
                });
                hidden_ok
                    && sizes.first() == Some(&env.obs_dim())
                    && sizes.last() == Some(&env.n_actions())
                    && n == Some(a.net.params.len())
            });
        if !shapes_ok {
            return Err(mismatch(
                "the actors' shapes do not match this scenario's observations and actions".into(),
            ));
        }
        let weights = file.fleet.actors.iter().flat_map(|a| &a.net.params);
        if let Some(w) = weights.into_iter().find(|w| !w.is_finite()) {
            return Err(mismatch(format!(
                "a weight is {w} (every weight must be a finite 32-bit number)"
            )));
        }
        // Finite weights can still overflow (3.4e38 is finite). Every observation lies in
        // the box [0, 1]^obs_dim, so a bound on each unit's magnitude over the whole box
        // (|b_j| + sum_i |w_ji| * bound_i, layer by layer, in f64) bounds every partial
        // sum the forward pass computes; logits within LOGIT_BOUND give finite
        // probabilities on every observation the scenario can produce.
        for (index, actor) in file.fleet.actors.iter().enumerate() {
            let bound = logit_bound(&actor.net);
            if bound > LOGIT_BOUND {
                let whose = if file.fleet.shared {
                    "the shared actor".to_string()
                } else {
                    format!("robot {index}'s actor")
                };
                return Err(mismatch(format!(
                    "{whose} can reach a logit of {bound:.3e} on observations in [0, 1] \
                     (at most {LOGIT_BOUND:e}): its weights overflow"
                )));
            }
        }
        Ok(file)
    }

    /// Writes the file atomically (a kill leaves the old file or the new one, never half).
    pub fn write(&self, path: &Path) -> Result<(), PolicyFileError> {
        let text = serde_json::to_string(self).expect("a fleet serialises");
        write_atomic(path, text.as_bytes()).map_err(|source| PolicyFileError::Write {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// The largest logit magnitude a stored actor may reach on an observation in the box
/// [0, 1]^obs_dim: far below `f32::MAX` (3.4e38), so the forward pass and the softmax stay
/// finite, and far above anything training produces.
pub const LOGIT_BOUND: f64 = 1e30;

/// An upper bound on |output| of `net` over inputs in [0, 1]^inputs (ReLU hidden layers):
/// per unit, |b| + sum |w| * (the bound of its input), in f64; infinite when it overflows.
fn logit_bound(net: &crate::nn::Mlp) -> f64 {
    let mut bounds = vec![1.0f64; net.sizes[0]];
    for l in 0..net.sizes.len() - 1 {
        let (fan_in, fan_out) = (net.sizes[l], net.sizes[l + 1]);
        let start: usize = net
            .sizes
            .windows(2)
            .take(l)
            .map(|w| w[0] * w[1] + w[1])
            .sum();
        let (weights, bias) = net.params[start..].split_at(fan_in * fan_out);
        // Column-major, as the forward pass reads it: input i's weights are
        // weights[i * fan_out..(i + 1) * fan_out].
        let mut next: Vec<f64> = bias[..fan_out].iter().map(|b| (*b as f64).abs()).collect();
        for (i, &bound_i) in bounds.iter().enumerate() {
            for (n, w) in next
                .iter_mut()
                .zip(&weights[i * fan_out..(i + 1) * fan_out])
            {
                *n += (*w as f64).abs() * bound_i;
            }
        }
        bounds = next;
    }
    bounds.into_iter().fold(0.0, f64::max)
}
