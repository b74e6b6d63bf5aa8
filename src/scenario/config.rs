//! The scenario file as written by a user: TOML tables mapped onto structs.
//!
//! Every table rejects unknown keys, and [`ScenarioConfig::validate`] checks every range,
//! so a typo or a negative speed is an error naming the key, never a silent default.

use serde::{Deserialize, Serialize};

/// A whole scenario file (`scenarios/NAME.toml`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScenarioConfig {
    /// `"warehouse"` when given (the default kind; see [`crate::scenario::ScenarioKind`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    /// Name of the scenario, used in reports.
    pub name: String,
    /// Layout map, relative to the scenario file's folder.
    pub layout: String,
    /// Default seed (overridden by `--seed`).
    #[serde(default)]
    pub seed: u64,
    /// Length of one episode in simulated seconds.
    pub episode_s: f64,
    /// Time between two synchronous fleet decisions, in seconds.
    pub decision_interval_s: f64,
    /// Physics time step in seconds.
    pub physics_dt_s: f64,
    pub robots: RobotConfig,
    pub battery: BatteryConfig,
    pub orders: OrderConfig,
    pub reward: RewardConfig,
    #[serde(default)]
    pub heuristic: HeuristicConfig,
    #[serde(default)]
    pub training: TrainingConfig,
    #[serde(default)]
    pub detector: DetectorConfig,
}

/// The robots: how many, how big, how fast, and how they navigate.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    pub count: usize,
    /// Radius of the round footprint in metres (0.3 gives the 0.6 m robot).
    pub radius_m: f64,
    pub max_speed_mps: f64,
    /// How long a Park decision keeps a robot idle, and how long a charged robot sits on its pad.
    pub park_s: f64,
    /// A robot making less than a quarter of its commanded progress for this long re-plans.
    pub replan_after_s: f64,
}

/// Batteries: capacity in energy units, drain and charge rates.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BatteryConfig {
    pub capacity: f64,
    pub drain_per_m: f64,
    pub drain_per_s: f64,
    pub charge_per_s: f64,
    /// Initial charge is drawn uniformly in [initial_min, initial_max] x capacity.
    pub initial_min: f64,
    pub initial_max: f64,
}

/// The order stream.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OrderConfig {
    /// Poisson arrival rate, orders per second.
    pub arrival_rate_per_s: f64,
    /// Arrivals while this many orders wait unclaimed are turned away.
    pub max_pending: usize,
    /// Orders already waiting when the shift starts.
    #[serde(default)]
    pub initial_pending: usize,
    pub pick_s: f64,
    pub drop_s: f64,
}

/// Weights of the one shared team reward.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RewardConfig {
    pub order_value: f64,
    pub energy_cost: f64,
    pub stranded_penalty: f64,
}

/// The credit modules a scenario can name (`[training] credit`, `--credit`), in the order
/// reports list them. A new module is a variant here and a file in `credit/`; the compiler
/// then asks for it in `credit::build` and wherever else a module must be known.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Serialize,
    Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum CreditKind {
    /// The team return minus a learned state value.
    Shared,
    /// `shared` with a TD(lambda) return (a sensitivity check).
    SharedTd,
    /// The exact difference reward, by re-simulation.
    Difference,
    /// COMA's counterfactual baseline from a centralized critic.
    Coma,
}

impl CreditKind {
    /// Every module, in the order reports list them.
    pub const ALL: [CreditKind; 4] = [
        CreditKind::Shared,
        CreditKind::SharedTd,
        CreditKind::Difference,
        CreditKind::Coma,
    ];

    /// The name in scenario files, on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            CreditKind::Shared => "shared",
            CreditKind::SharedTd => "shared-td",
            CreditKind::Difference => "difference",
            CreditKind::Coma => "coma",
        }
    }
}

impl std::fmt::Display for CreditKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// A name that is no credit module.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("unknown credit module '{0}' (known: shared, shared-td, difference, coma)")]
pub struct UnknownCreditKind(pub String);

impl std::str::FromStr for CreditKind {
    type Err = UnknownCreditKind;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        CreditKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownCreditKind(s.to_string()))
    }
}

/// The scripted `heuristic` policy.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct HeuristicConfig {
    /// Charge when the battery fraction is below this, else pick.
    pub charge_below: f64,
}

impl Default for HeuristicConfig {
    fn default() -> Self {
        Self { charge_below: 0.4 }
    }
}

/// Hyperparameters of the learners (used by the training job).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TrainingConfig {
    /// Credit modules trained by the main job.
    pub credit: Vec<CreditKind>,
    /// Training episodes per module.
    pub episodes: usize,
    /// Episodes rolled out per update.
    pub batch_episodes: usize,
    pub lr_actor: f64,
    pub lr_critic: f64,
    pub entropy: f64,
    pub gamma: f64,
    pub lambda: f64,
    pub grad_clip: f64,
    /// Hidden width of the centralized critics.
    pub critic_hidden: usize,
    /// Hidden width of the actors (0 = linear policies).
    pub actor_hidden: usize,
    /// One actor shared by every robot instead of one each.
    pub share_actor: bool,
    /// Horizon of the difference reward's re-simulation, in seconds.
    pub difference_horizon_s: f64,
    /// Evaluation episodes per fleet.
    pub eval_episodes: usize,
}

impl Default for TrainingConfig {
    fn default() -> Self {
        Self {
            credit: vec![CreditKind::Shared, CreditKind::Coma],
            episodes: 200,
            batch_episodes: 8,
            lr_actor: 5e-3,
            lr_critic: 5e-4,
            entropy: 0.01,
            gamma: 0.99,
            lambda: 0.8,
            grad_clip: 10.0,
            critic_hidden: 64,
            actor_hidden: 0,
            share_actor: false,
            difference_horizon_s: 60.0,
            eval_episodes: 4,
        }
    }
}

/// The freeloader detector.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorConfig {
    /// A robot idle for more than this fraction of the time orders were pending is a freeloader.
    pub idle_threshold: f64,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            idle_threshold: 0.3,
        }
    }
}

/// One failed range check: the dotted key and what is wrong with it.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeViolation {
    pub field: &'static str,
    pub message: String,
}

impl ScenarioConfig {
    /// Checks every numeric range; returns the first violation.
    pub fn validate(&self) -> Result<(), RangeViolation> {
        fn check(field: &'static str, v: f64, ok: bool, rule: &str) -> Result<(), RangeViolation> {
            if ok {
                Ok(())
            } else {
                Err(RangeViolation {
                    field,
                    message: format!("must be {rule} (got {v})"),
                })
            }
        }
        fn positive(field: &'static str, v: f64) -> Result<(), RangeViolation> {
            check(field, v, v.is_finite() && v > 0.0, "a finite number > 0")
        }
        fn non_negative(field: &'static str, v: f64) -> Result<(), RangeViolation> {
            check(field, v, v.is_finite() && v >= 0.0, "a finite number >= 0")
        }
        fn unit(field: &'static str, v: f64) -> Result<(), RangeViolation> {
            check(field, v, (0.0..=1.0).contains(&v), "in [0, 1]")
        }
        fn at_least_one(field: &'static str, v: usize) -> Result<(), RangeViolation> {
            check(field, v as f64, v >= 1, "at least 1")
        }
        if self.seed > u32::MAX as u64 {
            return Err(RangeViolation {
                field: "seed",
                message: format!("must be at most {} (got {})", u32::MAX, self.seed),
            });
        }
        positive("episode_s", self.episode_s)?;
        positive("physics_dt_s", self.physics_dt_s)?;
        positive("decision_interval_s", self.decision_interval_s)?;
        if self.decision_interval_s < self.physics_dt_s {
            return Err(RangeViolation {
                field: "decision_interval_s",
                message: format!(
                    "must be at least physics_dt_s ({} < {})",
                    self.decision_interval_s, self.physics_dt_s
                ),
            });
        }
        if self.physics_dt_s > 0.25 {
            return Err(RangeViolation {
                field: "physics_dt_s",
                message: format!(
                    "must be at most 0.25 s for stable contacts (got {})",
                    self.physics_dt_s
                ),
            });
        }
        at_least_one("robots.count", self.robots.count)?;
        positive("robots.radius_m", self.robots.radius_m)?;
        if self.robots.radius_m >= 0.5 {
            return Err(RangeViolation {
                field: "robots.radius_m",
                message: format!(
                    "must be below 0.5 so a robot fits in a 1 m cell (got {})",
                    self.robots.radius_m
                ),
            });
        }
        positive("robots.max_speed_mps", self.robots.max_speed_mps)?;
        non_negative("robots.park_s", self.robots.park_s)?;
        positive("robots.replan_after_s", self.robots.replan_after_s)?;
        positive("battery.capacity", self.battery.capacity)?;
        non_negative("battery.drain_per_m", self.battery.drain_per_m)?;
        non_negative("battery.drain_per_s", self.battery.drain_per_s)?;
        non_negative("battery.charge_per_s", self.battery.charge_per_s)?;
        unit("battery.initial_min", self.battery.initial_min)?;
        unit("battery.initial_max", self.battery.initial_max)?;
        if self.battery.initial_min > self.battery.initial_max {
            return Err(RangeViolation {
                field: "battery.initial_min",
                message: format!(
                    "must not exceed battery.initial_max ({} > {})",
                    self.battery.initial_min, self.battery.initial_max
                ),
            });
        }
        if self.battery.initial_min <= 0.0 {
            return Err(RangeViolation {
                field: "battery.initial_min",
                message: "must be > 0: a robot may not start stranded".into(),
            });
        }
        non_negative("orders.arrival_rate_per_s", self.orders.arrival_rate_per_s)?;
        at_least_one("orders.max_pending", self.orders.max_pending)?;
        if self.orders.initial_pending > self.orders.max_pending {
            return Err(RangeViolation {
                field: "orders.initial_pending",
                message: format!(
                    "must not exceed orders.max_pending ({} > {})",
                    self.orders.initial_pending, self.orders.max_pending
                ),
            });
        }
        non_negative("orders.pick_s", self.orders.pick_s)?;
        non_negative("orders.drop_s", self.orders.drop_s)?;
        non_negative("reward.order_value", self.reward.order_value)?;
        non_negative("reward.energy_cost", self.reward.energy_cost)?;
        non_negative("reward.stranded_penalty", self.reward.stranded_penalty)?;
        unit("heuristic.charge_below", self.heuristic.charge_below)?;
        let t = &self.training;
        at_least_one("training.episodes", t.episodes)?;
        at_least_one("training.batch_episodes", t.batch_episodes)?;
        at_least_one("training.eval_episodes", t.eval_episodes)?;
        at_least_one("training.critic_hidden", t.critic_hidden)?;
        positive("training.lr_actor", t.lr_actor)?;
        positive("training.lr_critic", t.lr_critic)?;
        non_negative("training.entropy", t.entropy)?;
        unit("training.gamma", t.gamma)?;
        unit("training.lambda", t.lambda)?;
        positive("training.grad_clip", t.grad_clip)?;
        positive("training.difference_horizon_s", t.difference_horizon_s)?;
        unit("detector.idle_threshold", self.detector.idle_threshold)?;
        Ok(())
    }
}
