//! Reports: per-robot and team figures averaged over episodes, as a text table and as JSON.

use crate::detect::Detection;
use crate::rollout::EpisodeSummary;
use serde::Serialize;
use std::fmt::Write as _;

/// One robot's figures, averaged over the evaluated episodes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotReport {
    /// The robot's id.
    pub id: usize,
    /// Orders delivered per episode.
    pub deliveries: f64,
    /// Metres driven per episode.
    pub metres: f64,
    /// Battery energy used per episode, in energy units.
    pub energy: f64,
    /// Share of the time orders were pending that the robot spent idle.
    pub idle_fraction: f64,
    /// Share of the episode spent on a charging pad.
    pub dock_fraction: f64,
    /// Share of the episode spent on a pad at full battery.
    pub dock_full_fraction: f64,
    /// Share of episodes in which the robot ran out of battery.
    pub stranded: f64,
    /// Share of the episode spent unable to make progress on a drive (congestion).
    pub blocked_fraction: f64,
    /// Longest continuous stretch unable to make progress, seconds (max over episodes).
    pub longest_stuck_s: f64,
    /// Above the detector's idle threshold.
    pub idle: bool,
    /// A freeloader under the detector's rule (see [`FleetReport::rule`]).
    pub freeloader: bool,
    /// Team return as is minus with this robot parked all episode (same seeds).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub knockout_marginal: Option<f64>,
    /// For an idle robot: team return as is minus with it made to take every order offered
    /// (same seeds); negative when its idling costs the team.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub idle_value: Option<f64>,
    /// The robot's episode Shapley value (its share of v(all) - v(nobody), v(S) the team
    /// return with the robots outside S parked), where measured.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub episode_shapley: Option<f64>,
    /// Its standard error.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub episode_shapley_se: Option<f64>,
}

/// One evaluated fleet (a scripted policy or a trained credit module).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FleetReport {
    /// The fleet's name (the scripted policy or the credit module).
    pub name: String,
    /// Evaluation episodes averaged over.
    pub episodes: usize,
    /// Orders completed per simulated hour, mean over episodes.
    pub orders_per_hour: f64,
    /// Undiscounted team return per episode, mean over episodes.
    #[serde(rename = "return")]
    pub team_return: f64,
    /// Orders completed per episode, mean over episodes.
    pub orders_completed: f64,
    /// Arrivals turned away because the pending queue was full, per episode.
    pub orders_rejected: f64,
    /// Per robot, its figures.
    pub robots: Vec<RobotReport>,
    /// The freeloaders, by id, under `rule`.
    pub freeloaders: Vec<usize>,
    /// The robots above the idle threshold, by id (the idle rule's freeloaders).
    pub idle: Vec<usize>,
    /// The detector rule applied: `contribution`, or `idle` where the knockout marginals
    /// were not measured.
    pub rule: crate::detect::DetectorRule,
    /// Wall time of training, for trained fleets.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub train_seconds: Option<f64>,
    /// Why training stopped early, if it did (the fleet is reported as far as it got).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub train_error: Option<String>,
    /// Decisions of the evaluation episodes, all together.
    pub decisions_played: usize,
    /// For the planner: the decisions its branches simulated over every evaluation episode
    /// (knockouts included).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub simulated_decisions: Option<u64>,
    /// Per-episode seeds, returns and completions.
    pub per_episode: Vec<EpisodeLine>,
}

/// One episode's team figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeLine {
    /// The episode's seed.
    pub seed: u64,
    /// Undiscounted team return of the episode.
    #[serde(rename = "return")]
    pub team_return: f64,
    /// Orders completed in the episode.
    pub orders_completed: usize,
    /// Orders completed per simulated hour.
    pub orders_per_hour: f64,
}

impl FleetReport {
    /// For the planner: decisions simulated in its branches per decision of the episodes it
    /// played. With `knockout`, those are the evaluation episodes, one knockout episode per
    /// robot and seed and one forced-work episode per flagged robot and seed; without, the
    /// evaluation episodes alone.
    pub fn simulated_per_decision(&self, knockout: bool) -> Option<f64> {
        let episodes_per_seed = if knockout {
            let forced = self
                .robots
                .iter()
                .filter(|r| r.idle_value.is_some())
                .count();
            1 + self.robots.len() + forced
        } else {
            1
        };
        let played = (self.decisions_played * episodes_per_seed).max(1);
        self.simulated_decisions.map(|d| d as f64 / played as f64)
    }
}

/// A whole run's report, the `--json` output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunReport {
    /// The scenario's name.
    pub scenario: String,
    /// The scenario's version.
    pub version: u32,
    /// The evaluation seed: episode k uses seed + k.
    pub seed: u64,
    /// Evaluation episodes per fleet.
    pub episodes: usize,
    /// The heuristic first, then each module's fleet.
    pub fleets: Vec<FleetReport>,
    /// An interrupt stopped the run: `fleets` are those finished before it.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub partial: bool,
}

impl FleetReport {
    /// Averages the detector's episodes (at least one) and takes its verdict on each robot.
    pub fn new(name: &str, detection: &Detection) -> FleetReport {
        let episodes = &detection.episodes;
        assert!(
            !episodes.is_empty(),
            "a fleet report needs at least one episode"
        );
        let n = episodes.len() as f64;
        let mean = |f: &dyn Fn(&EpisodeSummary) -> f64| episodes.iter().map(f).sum::<f64>() / n;
        let robots = (0..episodes[0].robots.len())
            .map(|id| RobotReport {
                id,
                deliveries: mean(&|e| e.robots[id].deliveries as f64),
                metres: mean(&|e| e.robots[id].metres),
                energy: mean(&|e| e.robots[id].energy),
                idle_fraction: detection.idle_fraction[id],
                dock_fraction: mean(&|e| e.robots[id].dock_s / e.episode_s),
                dock_full_fraction: mean(&|e| e.robots[id].dock_full_s / e.episode_s),
                stranded: mean(&|e| e.robots[id].stranded_at_s.is_some() as u8 as f64),
                blocked_fraction: mean(&|e| e.robots[id].blocked_s / e.episode_s),
                longest_stuck_s: episodes
                    .iter()
                    .map(|e| e.longest_stuck_s[id])
                    .fold(0.0, f64::max),
                idle: detection.idle.contains(&id),
                freeloader: detection.freeloaders.contains(&id),
                knockout_marginal: detection.knockout_marginal.as_ref().and_then(|k| k[id]),
                idle_value: detection.idle_value[id],
                episode_shapley: detection.episode_shapley.as_ref().map(|v| v.value[id]),
                episode_shapley_se: detection.episode_shapley.as_ref().map(|v| v.std_error[id]),
            })
            .collect();
        FleetReport {
            name: name.to_string(),
            episodes: episodes.len(),
            orders_per_hour: mean(&|e| e.orders_per_hour()),
            team_return: mean(&|e| e.team_return),
            orders_completed: mean(&|e| e.orders.completed as f64),
            orders_rejected: mean(&|e| e.orders.rejected as f64),
            robots,
            freeloaders: detection.freeloaders.clone(),
            idle: detection.idle.clone(),
            rule: detection.rule,
            train_seconds: None,
            train_error: None,
            simulated_decisions: None,
            decisions_played: episodes.iter().map(|e| e.decisions).sum(),
            per_episode: episodes
                .iter()
                .map(|e| EpisodeLine {
                    seed: e.seed,
                    team_return: e.team_return,
                    orders_completed: e.orders.completed,
                    orders_per_hour: e.orders_per_hour(),
                })
                .collect(),
        }
    }

    /// The per-robot table and the team line.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "fleet: {} ({} episode{})",
            self.name,
            self.episodes,
            if self.episodes == 1 { "" } else { "s" }
        );
        let shapley = self.robots.iter().any(|r| r.episode_shapley.is_some());
        let _ = writeln!(
            s,
            "{:>5} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>8} {:>7}{}  flag",
            "robot",
            "deliv.",
            "metres",
            "energy",
            "idle%",
            "dock%",
            "block%",
            "strand",
            "knockout",
            "idling",
            if shapley {
                format!(" {:>13}", "shapley (se)")
            } else {
                String::new()
            }
        );
        for r in &self.robots {
            let _ = writeln!(
                s,
                "{:>5} {:>6.1} {:>6.0} {:>6.1} {:>6.1} {:>6.1} {:>6.1} {:>6} {:>8} {:>7}{}  {}",
                r.id,
                r.deliveries,
                r.metres,
                r.energy,
                100.0 * r.idle_fraction,
                100.0 * r.dock_fraction,
                100.0 * r.blocked_fraction,
                if r.stranded > 0.0 {
                    format!("{:.0}%", 100.0 * r.stranded)
                } else {
                    "no".into()
                },
                r.knockout_marginal
                    .map_or("-".to_string(), |k| format!("{k:+.2}")),
                match (r.idle, r.idle_value) {
                    (true, Some(v)) => format!("{v:+.2}"),
                    _ => "-".into(),
                },
                match (r.episode_shapley, r.episode_shapley_se) {
                    (Some(v), Some(se)) => format!(" {:>13}", format!("{v:+.2} ({se:.2})")),
                    _ if shapley => format!(" {:>13}", "-"),
                    _ => String::new(),
                },
                match (r.freeloader, r.idle) {
                    (false, false) => "",
                    (true, _) => "FREELOADER",
                    (false, true) => "idle",
                }
            );
            // No trailing spaces where a robot has no flag.
            s.truncate(s.trim_end().len());
            s.push('\n');
        }
        let _ = writeln!(
            s,
            " team: {:.1} orders/hour, {:.1} orders per episode ({:.1} turned away), return {:.2}",
            self.orders_per_hour, self.orders_completed, self.orders_rejected, self.team_return
        );
        s
    }
}

/// What the columns of [`FleetReport::table`] mean, printed once after the tables.
pub fn robot_table_legend() -> String {
    wrapped(
        "deliv.: orders delivered; block%: time blocked; strand: share of episodes stranded; \
         knockout: team return minus the return with the robot parked; idling (idle robots): \
         team return minus the return with the robot made to take every order offered \
         (negative: its idling costs the team)",
        0,
    )
}

/// The one comparison of the main job: per fleet, orders/hour, return, idle robots and
/// freeloaders, and the idle robots by id with their idle %, knockout marginal and whether
/// their idling costs the team or helps it (freeloaders marked `*`).
pub fn comparison_table(fleets: &[FleetReport], detector: &crate::detect::Detector) -> String {
    let mut s = String::new();
    let rule = match detector.rule {
        crate::detect::DetectorRule::Contribution => format!(
            "idle more than {:.0}% of the time orders were pending{}, and idling that costs the team",
            100.0 * detector.idle_threshold,
            detector
                .contribution_threshold
                .map_or(String::new(), |c| format!(
                    ", knockout marginal below {c:+.2}"
                ))
        ),
        crate::detect::DetectorRule::Idle => format!(
            "idle more than {:.0}% of the time orders were pending",
            100.0 * detector.idle_threshold
        ),
    };
    s += &wrapped(&format!("comparison (freeloader: {rule})"), 4);
    let _ = writeln!(
        s,
        "{:>12} {:>12} {:>9} {:>5} {:>11} {:>10}",
        "fleet", "orders/hour", "return", "idle", "freeloaders", "train s"
    );
    let mut idle_lists = String::new();
    for f in fleets {
        let flagged: Vec<String> = f
            .robots
            .iter()
            .filter(|r| r.idle)
            .map(|r| {
                let judged = match r.idle_value {
                    Some(v) if v < 0.0 => ", costs",
                    Some(_) => ", helps",
                    None => "",
                };
                let star = if r.freeloader { "*" } else { "" };
                match r.knockout_marginal {
                    Some(k) => {
                        format!(
                            "{}{star}: {:.0}%, {:+.2}{judged}",
                            r.id,
                            100.0 * r.idle_fraction,
                            k
                        )
                    }
                    None => format!("{}{star}: {:.0}%{judged}", r.id, 100.0 * r.idle_fraction),
                }
            })
            .collect();
        let _ = writeln!(
            s,
            "{:>12} {:>12.1} {:>9.2} {:>5} {:>11} {:>10}",
            f.name,
            f.orders_per_hour,
            f.team_return,
            f.idle.len(),
            format!(
                "{}{}",
                f.freeloaders.len(),
                if f.rule != detector.rule {
                    " (idle rule)"
                } else {
                    ""
                }
            ),
            f.train_seconds
                .map_or("-".to_string(), |t| format!("{t:.1}")),
        );
        idle_lists += &wrapped_items(&format!("{:>12}  ", f.name), &flagged, "none");
    }
    s += "idle robots (id: idle%, knockout marginal, idling costs or helps the team; * a freeloader)\n";
    s += &idle_lists;
    for f in fleets {
        if let (Some(d), Some(per)) = (f.simulated_decisions, f.simulated_per_decision(true)) {
            let _ = writeln!(
                s,
                "{}: {d} decisions simulated in its branches, {per:.0} per decision played",
                f.name
            );
        }
    }
    s
}

/// The width tables and notes are laid out for: a terminal's 100 columns.
pub const COLUMNS: usize = 100;

/// `text` broken at spaces into lines of at most [`COLUMNS`] characters (a longer word stays
/// whole), every line after the first indented by `indent` spaces; each line ends in a newline.
/// The text's leading spaces (a right-aligned name) are kept.
pub fn wrapped(text: &str, indent: usize) -> String {
    let mut out = String::new();
    let lead = text.len() - text.trim_start_matches(' ').len();
    let mut line = " ".repeat(lead);
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        let prefix = if out.is_empty() { 0 } else { indent };
        if !line.trim_start().is_empty()
            && prefix + line.chars().count() + 1 + word.chars().count() > COLUMNS
        {
            out += &" ".repeat(prefix);
            out += &line;
            out.push('\n');
            line.clear();
        }
        if !line.trim_start().is_empty() {
            line.push(' ');
        }
        line += word;
    }
    if !line.is_empty() || out.is_empty() {
        out += &" ".repeat(if out.is_empty() { 0 } else { indent });
        out += &line;
        out.push('\n');
    }
    out
}

/// `head` then `items` joined by "; ", broken into lines of at most [`COLUMNS`] characters
/// between items only, the lines after the first indented to `head`'s width; `empty` when there
/// are no items.
pub fn wrapped_items(head: &str, items: &[String], empty: &str) -> String {
    let indent = head.chars().count();
    let mut out = String::new();
    let mut line = head.to_string();
    let mut first = true;
    for (k, item) in items.iter().enumerate() {
        let sep = if k + 1 < items.len() { ";" } else { "" };
        let piece = format!("{item}{sep}");
        if !first && line.chars().count() + 1 + piece.chars().count() > COLUMNS {
            out += &line;
            out.push('\n');
            line = " ".repeat(indent);
            first = true;
        }
        if !first {
            line.push(' ');
        }
        line += &piece;
        first = false;
    }
    if items.is_empty() {
        line += empty;
    }
    out += &line;
    out.push('\n');
    out
}

#[cfg(test)]
mod wrap_tests {
    use super::*;

    #[test]
    fn wrapped_lines_fit_the_columns_and_keep_every_word() {
        let text = "idle robots (id: idle%, knockout marginal) ".repeat(12);
        let out = wrapped(&text, 6);
        assert!(out.lines().count() > 1);
        for (k, line) in out.lines().enumerate() {
            assert!(line.chars().count() <= COLUMNS, "{line}");
            assert_eq!(line.starts_with("      "), k > 0, "{line:?}");
        }
        let words = |s: &str| s.split_whitespace().collect::<Vec<_>>().join(" ");
        assert_eq!(words(&out), words(&text));
        assert_eq!(wrapped("short", 4), "short\n");
        assert_eq!(wrapped("  right-aligned", 4), "  right-aligned\n");
    }

    #[test]
    fn lists_break_between_items() {
        let items: Vec<String> = (0..40)
            .map(|k| format!("{k}*: 16%, +4.36, costs"))
            .collect();
        let out = wrapped_items("        coma  ", &items, "none");
        for line in out.lines() {
            assert!(line.chars().count() <= COLUMNS, "{line}");
            assert!(
                line.trim_end().ends_with(';') || line.ends_with("costs"),
                "{line}"
            );
        }
        assert!(out.starts_with("        coma  0*: 16%"), "{out}");
        assert_eq!(out.matches("costs").count(), 40);
        assert_eq!(wrapped_items("  x  ", &[], "none"), "  x  none\n");
    }
}
