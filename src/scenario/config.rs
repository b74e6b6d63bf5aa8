//! The scenario file as written by a user: TOML tables mapped onto structs.
//!
//! Every table rejects unknown keys, and [`ScenarioConfig::validate`] checks every range,
//! so a typo or a negative speed is an error naming the key, never a silent default.

use serde::{Deserialize, Serialize};

/// A whole scenario file (`scenarios/NAME.toml`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScenarioConfig {
    /// `"warehouse"` when given (the default kind; see [`crate::experiment::Loaded`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    /// Name of the scenario, used in reports.
    pub name: String,
    /// Layout map, relative to the scenario file's folder.
    pub layout: String,
    /// The world's version: bumped whenever a change to the file or to the simulation's rules
    /// can move learning results (as PettingZoo versions its environments). Reports, sweep
    /// CSVs and the Python env name it.
    pub version: u32,
    /// Length of one episode in simulated seconds.
    pub episode_s: f64,
    /// Time between two synchronous fleet decisions, in seconds.
    pub decision_interval_s: f64,
    /// Physics time step in seconds.
    pub physics_dt_s: f64,
    /// The robots (`[robots]`): how many, how big, how fast, how they navigate.
    pub robots: RobotConfig,
    /// Batteries (`[battery]`): capacity, drain and charge rates, initial charge.
    pub battery: BatteryConfig,
    /// The order stream (`[orders]`): arrivals, queue bound, pick and drop times.
    pub orders: OrderConfig,
    /// Weights of the one shared team reward (`[reward]`).
    pub reward: RewardConfig,
    /// The floor's zones (`[zones]`; one zone, the whole floor, when absent).
    #[serde(default, skip_serializing_if = "ZoneGrid::is_single")]
    pub zones: ZoneGrid,
}

/// The floor cut into zones (`[zones]`): the map inside its outer ring divided into `columns`
/// x `rows` equal rectangles, numbered row by row. A robot works in the zone it starts in (its
/// home zone): it picks only that zone's orders, drops at that zone's drop points and charges
/// on that zone's pads. Orders arrive at random faces of the whole floor, and each zone keeps
/// its own queue of at most `orders.max_pending`. With one zone (the default) the whole floor
/// is one zone and nothing is local.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct ZoneGrid {
    /// Zones across the map.
    pub columns: usize,
    /// Zones down the map.
    pub rows: usize,
}

impl Default for ZoneGrid {
    fn default() -> Self {
        ZoneGrid {
            columns: 1,
            rows: 1,
        }
    }
}

impl ZoneGrid {
    /// How many zones.
    pub fn count(&self) -> usize {
        self.columns * self.rows
    }

    /// Whether the floor is one zone.
    pub fn is_single(&self) -> bool {
        self.count() == 1
    }

    /// The zone (numbered row by row) of cell (`col`, `row`) on a map `width` x `height`
    /// cells: the cells inside the outer ring are cut into equal rectangles, the ring itself
    /// belongs to the nearest zone.
    pub fn zone_of(&self, col: usize, row: usize, width: usize, height: usize) -> usize {
        let band = |at: usize, cells: usize, parts: usize| {
            let inner = cells.saturating_sub(2).max(1);
            (at.saturating_sub(1) * parts / inner).min(parts - 1)
        };
        band(row, height, self.rows) * self.columns + band(col, width, self.columns)
    }

    /// Zone `zone`'s frame on a map `width` x `height` cells: the corner of its share of the
    /// cells inside the outer ring and that share's size, in cells, as `((x0, y0), (w, h))`
    /// (real numbers: the inner cells are cut evenly). On a floor of identical zones each
    /// zone's contents sit at the same place in its frame.
    pub fn frame(&self, zone: usize, width: usize, height: usize) -> ((f64, f64), (f64, f64)) {
        let band = |k: usize, cells: usize, parts: usize| {
            let size = cells.saturating_sub(2).max(1) as f64 / parts as f64;
            (1.0 + k as f64 * size, size)
        };
        let (x0, w) = band(zone % self.columns, width, self.columns);
        let (y0, h) = band(zone / self.columns, height, self.rows);
        ((x0, y0), (w, h))
    }

    /// The cells whose path lengths from zone `zone`'s goals are kept: the zone's rectangle
    /// (the outer ring included where it borders it) widened by [`ZONE_WINDOW_MARGIN`] cells
    /// on every side and cut to the map, as `(col0, row0, col1, row1)`, ends excluded. With one
    /// zone, the whole map.
    pub fn window(&self, zone: usize, width: usize, height: usize) -> (usize, usize, usize, usize) {
        // The cells `at` of band `k` of `parts`: those with zone_of's band(at) == k.
        let band = |k: usize, cells: usize, parts: usize| {
            let inner = cells.saturating_sub(2).max(1);
            let start = |k: usize| 1 + (k * inner).div_ceil(parts);
            let lo = if k == 0 { 0 } else { start(k) };
            let hi = if k + 1 == parts { cells } else { start(k + 1) };
            (
                lo.saturating_sub(ZONE_WINDOW_MARGIN),
                (hi + ZONE_WINDOW_MARGIN).min(cells),
            )
        };
        let (c0, c1) = band(zone % self.columns, width, self.columns);
        let (r0, r1) = band(zone / self.columns, height, self.rows);
        (c0, r0, c1, r1)
    }
}

/// Cells beyond its zone's rectangle that a zone's path lengths still cover: a robot jostled
/// out of its zone, or using the aisle it shares with the next zone, is still measured
/// exactly within this margin.
pub const ZONE_WINDOW_MARGIN: usize = 3;

/// The robots: how many, how big, how fast, and how they navigate.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Robots in the fleet (one start cell each).
    pub count: usize,
    /// Radius of the round footprint in metres (0.3 gives the 0.6 m robot).
    pub radius_m: f64,
    /// Top driving speed, in metres per second.
    pub max_speed_mps: f64,
    /// How long a Park decision keeps a robot idle, and how long a charged robot sits on its pad.
    pub park_s: f64,
    /// A robot making less than a quarter of its commanded progress for this long re-plans.
    pub replan_after_s: f64,
    /// A heterogeneous fleet: classes of robots in id order (the first `count` robots are the
    /// first class, and so on), each changing some of the fleet's values; their counts add
    /// up to `count`. Empty (the default): every robot has the values above.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub classes: Vec<RobotClassConfig>,
}

/// One class of a heterogeneous fleet (`[[robots.classes]]`): how many robots, and the values
/// in which they differ from the fleet's `[robots]` and `[battery]`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotClassConfig {
    /// Robots of this class.
    pub count: usize,
    /// Their top speed (default `robots.max_speed_mps`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_speed_mps: Option<f64>,
    /// Their full charge (default `battery.capacity`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub battery_capacity: Option<f64>,
    /// Their drain per metre (default `battery.drain_per_m`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drain_per_m: Option<f64>,
}

/// One robot's own values: the fleet's, or its class's where it has one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotClass {
    /// Top speed, metres per second.
    pub max_speed_mps: f64,
    /// Full charge, energy units.
    pub capacity: f64,
    /// Energy drained per metre driven.
    pub drain_per_m: f64,
}

impl ScenarioConfig {
    /// Every robot's values, by id (the classes in order; the fleet's values where there are
    /// none).
    pub fn robot_classes(&self) -> Vec<RobotClass> {
        let base = RobotClass {
            max_speed_mps: self.robots.max_speed_mps,
            capacity: self.battery.capacity,
            drain_per_m: self.battery.drain_per_m,
        };
        if self.robots.classes.is_empty() {
            return vec![base; self.robots.count];
        }
        self.robots
            .classes
            .iter()
            .flat_map(|c| {
                let class = RobotClass {
                    max_speed_mps: c.max_speed_mps.unwrap_or(base.max_speed_mps),
                    capacity: c.battery_capacity.unwrap_or(base.capacity),
                    drain_per_m: c.drain_per_m.unwrap_or(base.drain_per_m),
                };
                std::iter::repeat_n(class, c.count)
            })
            .collect()
    }
}

/// Batteries: capacity in energy units, drain and charge rates.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BatteryConfig {
    /// Full charge, in energy units.
    pub capacity: f64,
    /// Energy drained per metre driven.
    pub drain_per_m: f64,
    /// Energy drained per second of simulated time, moving or not.
    pub drain_per_s: f64,
    /// Energy charged per second on a pad.
    pub charge_per_s: f64,
    /// Initial charge is drawn uniformly in [initial_min, initial_max] x capacity.
    pub initial_min: f64,
    /// Upper end of the initial charge, as a fraction of capacity.
    pub initial_max: f64,
    /// Battery reserve of a Pick: a free robot is offered Pick only while its charge covers
    /// this many times the energy of the nearest order's whole job (drive to its face, pick,
    /// drive to the nearest drop point, drop, drive to the nearest pad). Below it, while
    /// orders wait, it is not offered Park either: it is sent to charge. 0 (the default)
    /// offers Pick and Park whatever the charge.
    #[serde(default)]
    pub pick_reserve: f64,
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
    /// Time a pick takes at the face, in seconds.
    pub pick_s: f64,
    /// Time a drop takes at the drop point, in seconds.
    pub drop_s: f64,
}

/// Weights of the one shared team reward.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RewardConfig {
    /// Reward per completed order.
    pub order_value: f64,
    /// Reward cost per energy unit drained.
    pub energy_cost: f64,
    /// Reward cost per robot that runs out of battery.
    pub stranded_penalty: f64,
}

/// The credit modules an experiment can name (`[training] credit`, `--credit`), in the order
/// reports list them. A new module is a variant here and a file in `credit/`; the compiler
/// then asks for it in `credit::build` and wherever else a module must be known.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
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
    /// The exact aristocrat utility (COMA's baseline, computed), by re-simulation.
    Aristocrat,
    /// Each chooser's exact Shapley credit of the decision, by re-simulation.
    Shapley,
    /// MAPPO: PPO's clipped surrogate with a centralized state-value baseline (GAE).
    Mappo,
    /// IPPO: PPO's clipped surrogate with a value baseline on each robot's own observation.
    Ippo,
    /// VDN: per-robot Q values whose sum is the team's, learned by Q-learning.
    Vdn,
    /// QMIX: per-robot Q values mixed monotonically, conditioned on the global state.
    Qmix,
    /// Learned Shapley credit: each chooser's Shapley value under a joint-action critic.
    ShapleyQ,
}

/// How COMA's critic is laid out (`[training] critic_heads`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CriticHeads {
    /// One head of Q per action, shared by every agent, which the agent's id one-hot input
    /// tells apart (pymarl's COMA critic).
    #[default]
    Shared,
    /// One head of Q per action for each agent, over the shared hidden layers.
    PerAgent,
    /// One shared head over an input of the robot's zone alone: the zone's state in its own
    /// frame, the robot's observation, its zone-mates' actions and its place in the zone, so
    /// the critic's input is a zone's whatever the fleet (needs zones of one shape).
    Zones,
    /// As `Zones`, regressing the zone's own part of the team reward (what its robots earned
    /// and spent) instead of the whole team's: the other zones' part, which no critic of one
    /// zone can explain, is left out of its targets. `shared` and `shared-td` read it too:
    /// each zone's return less a value of the zone's state, every zone a team of its own.
    ZonesLocal,
}

impl CriticHeads {
    /// Module `kind`'s critic reads one zone at a time with these heads: COMA's with `zones`
    /// or `zones-local`, `shared`'s and `shared-td`'s with `zones-local` (the other heads are
    /// COMA's alone).
    pub fn reads_zone(self, kind: CreditKind) -> bool {
        match kind {
            CreditKind::Coma => matches!(self, CriticHeads::Zones | CriticHeads::ZonesLocal),
            CreditKind::Shared | CreditKind::SharedTd => self == CriticHeads::ZonesLocal,
            _ => false,
        }
    }
}

/// What a counterfactual episode simulates: a branch of the re-simulating modules
/// (`difference`, `aristocrat`, `shapley`; `[training] counterfactual_scope`), or the
/// detector's knockout and forced-work episodes (`[detector] scope`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CounterfactualScope {
    /// The whole world: the exact counterfactual.
    #[default]
    Fleet,
    /// The robot's zone only, both sides of its difference (as is and counterfactual)
    /// simulated with the other zones' robots taken out: the physics, steering and planning
    /// of such an episode are the zone's (a branch's clone, and a pass over the robot list
    /// each tick, are still the whole world's), and it differs from the exact value only
    /// where robots of different zones meet. The same as `fleet` on a floor of one zone.
    Zone,
}

impl CounterfactualScope {
    /// Whether branches simulate the whole world.
    pub fn is_fleet(&self) -> bool {
        *self == CounterfactualScope::Fleet
    }
}

impl CreditKind {
    /// Every module, in the order reports list them.
    pub const ALL: [CreditKind; 11] = [
        CreditKind::Shared,
        CreditKind::SharedTd,
        CreditKind::Difference,
        CreditKind::Coma,
        CreditKind::Aristocrat,
        CreditKind::Shapley,
        CreditKind::Mappo,
        CreditKind::Ippo,
        CreditKind::Vdn,
        CreditKind::Qmix,
        CreditKind::ShapleyQ,
    ];

    /// The name in scenario files, on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            CreditKind::Shared => "shared",
            CreditKind::SharedTd => "shared-td",
            CreditKind::Difference => "difference",
            CreditKind::Coma => "coma",
            CreditKind::Aristocrat => "aristocrat",
            CreditKind::Shapley => "shapley",
            CreditKind::Mappo => "mappo",
            CreditKind::Ippo => "ippo",
            CreditKind::Vdn => "vdn",
            CreditKind::Qmix => "qmix",
            CreditKind::ShapleyQ => "shapley-q",
        }
    }

    /// Whether the module's actors take PPO's clipped steps (`training.ppo_epochs` of them per
    /// batch) instead of one plain policy-gradient step.
    pub fn is_ppo(self) -> bool {
        matches!(self, CreditKind::Mappo | CreditKind::Ippo)
    }
}

impl std::fmt::Display for CreditKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// A name that is no credit module.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "unknown credit module '{0}' (known: shared, shared-td, difference, coma, aristocrat, shapley, mappo, ippo, vdn, qmix, shapley-q)"
)]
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

/// One failed range check: the dotted key and what is wrong with it.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeViolation {
    /// The dotted key.
    pub field: &'static str,
    /// What is wrong with its value.
    pub message: String,
}

impl RangeViolation {
    /// The error of this violation in the file at `path`.
    pub fn in_file(self, path: &std::path::Path) -> crate::error::ScenarioError {
        crate::error::ScenarioError::Invalid {
            path: path.to_path_buf(),
            field: self.field.to_string(),
            message: self.message,
        }
    }
}

impl ScenarioConfig {
    /// Checks every value against its bound (see [`super::limits`]); returns the first
    /// violation.
    pub fn validate(&self) -> Result<(), RangeViolation> {
        use super::limits::*;
        let fail = |field: &'static str, message: String| Err(RangeViolation { field, message });
        count("version", self.version, 1, u32::MAX)?;
        file_name("name", &self.name)?;
        real("episode_s", self.episode_s, 0.0, MAX_EPISODE_S, true)?;
        real(
            "physics_dt_s",
            self.physics_dt_s,
            MIN_PHYSICS_DT_S,
            MAX_PHYSICS_DT_S,
            false,
        )?;
        real(
            "decision_interval_s",
            self.decision_interval_s,
            self.physics_dt_s,
            self.episode_s,
            false,
        )?;
        let r = &self.robots;
        count("robots.count", r.count, 1, usize::MAX)?;
        real(
            "robots.radius_m",
            r.radius_m,
            MIN_RADIUS_M,
            MAX_RADIUS_M,
            false,
        )?;
        if r.radius_m >= MAX_RADIUS_M {
            return fail(
                "robots.radius_m",
                format!(
                    "must be below 0.5 so a robot fits in a 1 m cell (got {})",
                    r.radius_m
                ),
            );
        }
        real(
            "robots.max_speed_mps",
            r.max_speed_mps,
            0.0,
            MAX_SPEED_MPS,
            true,
        )?;
        real("robots.park_s", r.park_s, 0.0, MAX_EPISODE_S, false)?;
        real(
            "robots.replan_after_s",
            r.replan_after_s,
            0.0,
            MAX_EPISODE_S,
            true,
        )?;
        if !r.classes.is_empty() {
            let total: usize = r.classes.iter().map(|c| c.count).sum();
            if total != r.count {
                return fail(
                    "robots.classes",
                    format!(
                        "the classes' counts add up to {total}, robots.count is {}",
                        r.count
                    ),
                );
            }
            for (k, c) in r.classes.iter().enumerate() {
                let within = |field: &'static str, v: Option<f64>, hi: f64, open: bool| {
                    v.map_or(Ok(()), |v| real(field, v, 0.0, hi, open))
                        .map_err(|e| RangeViolation {
                            field: e.field,
                            message: format!("class {k}: {}", e.message),
                        })
                };
                if c.count == 0 {
                    return fail(
                        "robots.classes.count",
                        format!("class {k}: must be at least 1"),
                    );
                }
                within(
                    "robots.classes.max_speed_mps",
                    c.max_speed_mps,
                    MAX_SPEED_MPS,
                    true,
                )?;
                within(
                    "robots.classes.battery_capacity",
                    c.battery_capacity,
                    MAX_MAGNITUDE,
                    true,
                )?;
                within(
                    "robots.classes.drain_per_m",
                    c.drain_per_m,
                    MAX_MAGNITUDE,
                    false,
                )?;
            }
        }
        let b = &self.battery;
        real("battery.capacity", b.capacity, 0.0, MAX_MAGNITUDE, true)?;
        real(
            "battery.drain_per_m",
            b.drain_per_m,
            0.0,
            MAX_MAGNITUDE,
            false,
        )?;
        real(
            "battery.drain_per_s",
            b.drain_per_s,
            0.0,
            MAX_MAGNITUDE,
            false,
        )?;
        real(
            "battery.charge_per_s",
            b.charge_per_s,
            0.0,
            MAX_MAGNITUDE,
            false,
        )?;
        real("battery.initial_min", b.initial_min, 0.0, 1.0, false)?;
        real("battery.initial_max", b.initial_max, 0.0, 1.0, false)?;
        real(
            "battery.pick_reserve",
            b.pick_reserve,
            0.0,
            MAX_PICK_RESERVE,
            false,
        )?;
        not_above(
            "battery.initial_min",
            b.initial_min,
            "battery.initial_max",
            b.initial_max,
        )?;
        if b.initial_min <= 0.0 {
            return fail(
                "battery.initial_min",
                "must be > 0: a robot may not start stranded".into(),
            );
        }
        let o = &self.orders;
        real(
            "orders.arrival_rate_per_s",
            o.arrival_rate_per_s,
            0.0,
            MAX_ARRIVAL_RATE_PER_S,
            false,
        )?;
        count("orders.max_pending", o.max_pending, 1, usize::MAX)?;
        count("zones.columns", self.zones.columns, 1, MAX_ZONES_ACROSS)?;
        count("zones.rows", self.zones.rows, 1, MAX_ZONES_ACROSS)?;
        not_above(
            "orders.initial_pending",
            o.initial_pending,
            "orders.max_pending",
            o.max_pending,
        )?;
        real("orders.pick_s", o.pick_s, 0.0, MAX_EPISODE_S, false)?;
        real("orders.drop_s", o.drop_s, 0.0, MAX_EPISODE_S, false)?;
        let w = &self.reward;
        real(
            "reward.order_value",
            w.order_value,
            0.0,
            MAX_MAGNITUDE,
            false,
        )?;
        real(
            "reward.energy_cost",
            w.energy_cost,
            0.0,
            MAX_MAGNITUDE,
            false,
        )?;
        real(
            "reward.stranded_penalty",
            w.stranded_penalty,
            0.0,
            MAX_MAGNITUDE,
            false,
        )?;
        Ok(())
    }

    /// Orders that can wait at once over the whole floor: `orders.max_pending` in every zone.
    pub fn queue_capacity(&self) -> usize {
        self.orders.max_pending * self.zones.count()
    }

    /// Checks the values that depend on the layout: every zone is a whole small warehouse
    /// (a pick face, a drop point, a charging pad and a robot start among the fleet's), and
    /// a zone's queue holds at most one order per pick face of the zone.
    pub fn validate_against(&self, layout: &super::Layout) -> Result<(), RangeViolation> {
        let zones = self.zones;
        let zone = |c: &super::Cell| zones.zone_of(c.col, c.row, layout.width, layout.height);
        let mut counts = vec![[0usize; 4]; zones.count()];
        let starts = &layout.robot_starts[..self.robots.count.min(layout.robot_starts.len())];
        for (k, cells) in [
            &layout.pick_faces[..],
            &layout.drop_points[..],
            &layout.charging_pads[..],
            starts,
        ]
        .into_iter()
        .enumerate()
        {
            for c in cells {
                counts[zone(c)][k] += 1;
            }
        }
        let what = [
            "pick face ('P')",
            "drop point ('D')",
            "charging pad ('C')",
            "robot start ('S') of the fleet's",
        ];
        for (z, n) in counts.iter().enumerate() {
            if let Some(k) = n.iter().position(|&n| n == 0) {
                return Err(RangeViolation {
                    field: "zones",
                    message: format!(
                        "zone {z} (column {}, row {} of {} x {}) has no {}: every zone needs a pick face, a drop point, a charging pad and a robot",
                        z % zones.columns,
                        z / zones.columns,
                        zones.columns,
                        zones.rows,
                        what[k]
                    ),
                });
            }
        }
        let fewest_faces = counts.iter().map(|n| n[0]).min().unwrap_or(0);
        super::limits::count(
            "orders.max_pending",
            self.orders.max_pending,
            1,
            fewest_faces.max(1),
        )
    }
}
