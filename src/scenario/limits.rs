//! The bounds every input is checked against, each from what the simulation can mean, and
//! the checks that name the key, the value and the bound. docs/limits.md lists
//! them.

use super::RangeViolation;

/// Scenario, layout and effort-game files are at most this many bytes (a 1000 x 1000 map).
pub const MAX_TEXT_FILE_BYTES: u64 = 1 << 20;
/// A stored fleet is at most this many bytes.
pub const MAX_POLICY_FILE_BYTES: u64 = 256 << 20;
/// A sweep CSV being resumed is at most this many bytes (millions of runs).
pub const MAX_SWEEP_CSV_BYTES: u64 = 256 << 20;
/// The longest episode: an 8-hour shift.
pub const MAX_EPISODE_S: f64 = 28_800.0;
/// The shortest physics step (1 ms; a robot at full speed then moves at most 2 cm a step).
pub const MIN_PHYSICS_DT_S: f64 = 1e-3;
/// The longest physics step for stable contacts.
pub const MAX_PHYSICS_DT_S: f64 = 0.25;
/// The fastest robot: 20 m/s, far above any warehouse robot.
pub const MAX_SPEED_MPS: f64 = 20.0;
/// The smallest robot radius.
pub const MIN_RADIUS_M: f64 = 0.05;
/// The largest robot radius: a robot must fit in a 1 m cell.
pub const MAX_RADIUS_M: f64 = 0.5;
/// The most orders per second: at this rate any queue fills within a physics step.
pub const MAX_ARRIVAL_RATE_PER_S: f64 = 1_000.0;
/// The largest battery capacity, drain or charge rate and reward weight: with these, a whole
/// episode's return stays finite.
pub const MAX_MAGNITUDE: f64 = 1e6;
/// The largest battery reserve of a Pick (times the job's energy). Whether a full battery
/// covers the reserve in a given layout is not checked: with too large a reserve no Pick is
/// offered and the robots only charge.
pub const MAX_PICK_RESERVE: f64 = 1_000.0;
/// The most training episodes per module.
pub const MAX_TRAINING_EPISODES: usize = 1_000_000;
/// The most episodes rolled out per update.
pub const MAX_BATCH_EPISODES: usize = 4_096;
/// The most evaluation episodes per fleet (and episodes of a scripted run).
pub const MAX_EVAL_EPISODES: usize = 10_000;
/// The widest hidden layer of an actor or critic.
pub const MAX_HIDDEN: usize = 4_096;
/// Most Adam steps of a critic per update (`training.critic_steps`).
pub const MAX_CRITIC_STEPS: usize = 100_000;
/// The largest learning rate: Adam's step is about the learning rate per parameter.
pub const MAX_LEARNING_RATE: f64 = 1.0;
/// The largest entropy bonus and gradient-norm clip.
pub const MAX_ENTROPY: f64 = 100.0;
/// Most PPO passes over one batch (`training.ppo_epochs`).
pub const MAX_PPO_EPOCHS: usize = 100;
/// The largest gradient-norm clip.
pub const MAX_GRAD_CLIP: f64 = 1e6;
/// The most agents of an effort game.
pub const MAX_AGENTS: usize = 4_096;
/// The most plays of an effort game per learner.
pub const MAX_PLAYS: usize = 10_000_000;
/// The most zones across (or down) a floor.
pub const MAX_ZONES_ACROSS: usize = 256;
/// The most seeds of a sweep or a study.
pub const MAX_SEEDS: u64 = 10_000;

/// Largest magnitude of the detector's contribution threshold (team return per episode).
pub const MAX_CONTRIBUTION_THRESHOLD: f64 = 1e6;

/// `v` must be finite and in `[lo, hi]`, or `(lo, hi]` with `open_low`.
pub fn real(
    field: &'static str,
    v: f64,
    lo: f64,
    hi: f64,
    open_low: bool,
) -> Result<(), RangeViolation> {
    let ok = v.is_finite() && v <= hi && if open_low { v > lo } else { v >= lo };
    if ok {
        return Ok(());
    }
    let bracket = if open_low { '(' } else { '[' };
    Err(RangeViolation {
        field,
        message: format!(
            "must be a finite number in {bracket}{lo}, {hi}] (got {})",
            readable(v)
        ),
    })
}

/// A number as a person would write it: 1e30, not thirty-one digits.
fn readable(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e9).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// `v` must be finite and positive (values past what a run can use are clamped where used).
pub fn positive(field: &'static str, v: f64) -> Result<(), RangeViolation> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(RangeViolation {
            field,
            message: format!("must be a finite number > 0 (got {})", readable(v)),
        })
    }
}

/// `v` must be in `[lo, hi]`.
pub fn count<T: PartialOrd + std::fmt::Display>(
    field: &'static str,
    v: T,
    lo: T,
    hi: T,
) -> Result<(), RangeViolation> {
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err(RangeViolation {
            field,
            message: format!("must be a whole number in [{lo}, {hi}] (got {v})"),
        })
    }
}

/// `v` (the value of `field`) must not exceed `bound`, the value of the key `other`.
pub fn not_above<T: PartialOrd + std::fmt::Display>(
    field: &'static str,
    v: T,
    other: &str,
    bound: T,
) -> Result<(), RangeViolation> {
    if v <= bound {
        Ok(())
    } else {
        Err(RangeViolation {
            field,
            message: format!("must not exceed {other} ({v} > {bound})"),
        })
    }
}

/// A list must not name the same entry twice.
pub fn distinct<T: PartialEq + std::fmt::Display>(
    field: &'static str,
    items: &[T],
) -> Result<(), RangeViolation> {
    match items
        .iter()
        .enumerate()
        .find(|(k, x)| items[..*k].contains(x))
    {
        Some((_, x)) => Err(RangeViolation {
            field,
            message: format!("names {x} twice"),
        }),
        None => Ok(()),
    }
}

/// The longest scenario name: it names output files.
pub const MAX_NAME_CHARS: usize = 64;

/// A name that becomes part of a file name (`scaling_NAME.csv`, `NAME.svg`): not empty, at
/// most [`MAX_NAME_CHARS`] characters, no path separator, no leading dot, no control
/// character, so an output stays in the folder the user named.
pub fn file_name(field: &'static str, name: &str) -> Result<(), RangeViolation> {
    let fail = |why: &str| {
        Err(RangeViolation {
            field,
            message: format!("{why} (got {:?}): it names output files", excerpt(name)),
        })
    };
    if name.is_empty() {
        return fail("must not be empty");
    }
    if name.chars().count() > MAX_NAME_CHARS {
        return fail(&format!("must be at most {MAX_NAME_CHARS} characters"));
    }
    if name.contains(['/', '\\']) || name.starts_with('.') || name.chars().any(char::is_control) {
        return fail("must be a plain file name: no '/', no leading '.', no control character");
    }
    Ok(())
}

/// At most the first 80 characters of `text`, for an error message.
pub fn excerpt(text: &str) -> String {
    match text.char_indices().nth(80) {
        Some((end, _)) => format!("{}...", &text[..end]),
        None => text.to_string(),
    }
}
