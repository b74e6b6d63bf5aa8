//! How far the zone-scoped difference reward (`[training] counterfactual_scope = "zone"`) is
//! from the exact one, and what each costs (results/zone_counterfactual.txt).
//!
//! On a zoned warehouse, episodes are played by a uniform fleet (every robot picks among its
//! available actions at random, so choices of every kind are made everywhere). At a sample of
//! decisions with choosers, every chooser's difference reward is computed twice from the same
//! snapshot with common random numbers, branches to the episode's end as training uses them:
//! exactly (the whole world re-simulated, the actual return read from the recording) and
//! zone-scoped (the chooser's zone alone re-simulated, its actual branch too). Reported per
//! scenario: the choices compared, the error of the zone-scoped value against the exact one
//! (mean absolute error, its ratio to the exact values' mean absolute size, the share of
//! choices within 0.01 and of equal sign, Pearson's correlation), and the wall time and
//! robot-decisions simulated by each, measured in the same run. Run:
//!
//!   cargo run --release --example zone_counterfactual -- warehouse64 warehouse128 warehouse256
//!
//! Arguments: scenarios (default warehouse64), then optionally `--episodes N` (default 2) and
//! `--decisions N` (sampled decisions per episode, default 12).

use fleetcredit::credit::ground_truth::{Branches, DecisionPoint, Truth, recorded_return};
use fleetcredit::env::{MultiAgentEnv, WarehouseEnv};
use fleetcredit::policy::{ActorFleet, sample_seed};
use fleetcredit::rollout::collect_batch;
use fleetcredit::scenario::Scenario;
use fleetcredit::sim::Statics;
use rayon::prelude::*;
use std::sync::Arc;
use std::time::Instant;

/// One way of computing the credits at the sampled decisions: (robot, credit) per decision,
/// robot-decisions simulated, seconds.
struct Run {
    credits: Vec<Vec<(usize, f64)>>,
    robot_decisions: f64,
    seconds: f64,
}

/// Pearson's correlation of paired samples (None when either is constant).
fn pearson(xs: &[f64], ys: &[f64]) -> Option<f64> {
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (x, y) in xs.iter().zip(ys) {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx).powi(2);
        syy += (y - my).powi(2);
    }
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

fn main() {
    let mut scenarios = Vec::new();
    let (mut episodes, mut decisions) = (2u64, 12usize);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut number = |flag: &str| -> usize {
            let v = args
                .next()
                .unwrap_or_else(|| panic!("{flag} needs a number"));
            v.parse()
                .unwrap_or_else(|_| panic!("{flag} {v}: not a number"))
        };
        match a.as_str() {
            "--episodes" => episodes = number("--episodes") as u64,
            "--decisions" => decisions = number("--decisions"),
            _ => scenarios.push(a),
        }
    }
    if scenarios.is_empty() {
        scenarios.push("warehouse64".to_string());
    }
    println!(
        "# cargo run --release --example zone_counterfactual -- {} --episodes {episodes} --decisions {decisions}",
        scenarios.join(" ")
    );
    println!(
        "# uniform fleet, world seeds 1..={episodes}, branches to the episode's end, gamma 0.99"
    );
    for name in &scenarios {
        measure(name, episodes, decisions);
    }
}

fn measure(name: &str, episodes: u64, per_episode: usize) {
    let statics = Arc::new(Statics::new(Scenario::load(name).expect("a scenario")));
    let env = WarehouseEnv::new(Arc::clone(&statics), 0);
    let n = env.n_agents();
    let fleet = ActorFleet::new(&env, 0, false, "uniform", 7);
    let seeds: Vec<(u64, u64)> = (1..=episodes).map(|s| (s, sample_seed(s))).collect();
    let batch = collect_batch(&env, &fleet, &seeds, true);
    let gamma = 0.99;
    // Decisions with a chooser, evenly spaced through each episode.
    let mut points = Vec::new();
    for (e, ep) in batch.episodes.iter().enumerate() {
        let with: Vec<usize> = (0..ep.len)
            .filter(|&t| (0..n).any(|i| batch.mask(e, t, i).is_choice()))
            .collect();
        let stride = (with.len() / per_episode).max(1);
        points.extend(
            with.iter()
                .step_by(stride)
                .take(per_episode)
                .map(|&t| (e, t)),
        );
    }
    let point = |e: usize, t: usize| DecisionPoint::of(&batch, e, t).expect("snapshots kept");
    let zone_size = n as f64 / env.neighbourhoods() as f64;
    let run = |zoned: bool| -> Run {
        let started = Instant::now();
        let out: Vec<(Vec<(usize, f64)>, f64)> = points
            .par_iter()
            .map(|&(e, t)| {
                let p = point(e, t);
                let branches = || Branches::new(p, &fleet, None, gamma);
                if !zoned {
                    let actual = recorded_return(&batch.episodes[e].rewards, t, None, gamma);
                    let mut b = branches().with_actual(actual);
                    let credits = b.credit(Truth::Difference, 0);
                    return (credits, b.simulated_decisions as f64 * n as f64);
                }
                let mut zones: Vec<usize> = p
                    .choosers()
                    .iter()
                    .map(|&i| p.env.neighbourhood(i))
                    .collect();
                zones.sort_unstable();
                zones.dedup();
                let (mut credits, mut cost) = (Vec::new(), 0.0);
                for z in zones {
                    let mut b = branches().within(z);
                    credits.extend(b.credit(Truth::Difference, 0));
                    cost += b.simulated_decisions as f64 * zone_size;
                }
                credits.sort_by_key(|&(i, _)| i);
                (credits, cost)
            })
            .collect();
        Run {
            seconds: started.elapsed().as_secs_f64(),
            robot_decisions: out.iter().map(|o| o.1).sum(),
            credits: out.into_iter().map(|o| o.0).collect(),
        }
    };
    let exact = run(false);
    let zone = run(true);
    let (mut x, mut z) = (Vec::new(), Vec::new());
    for (a, b) in exact.credits.iter().zip(&zone.credits) {
        assert_eq!(a.len(), b.len(), "the same choosers");
        for (&(i, da), &(j, db)) in a.iter().zip(b) {
            assert_eq!(i, j);
            x.push(da);
            z.push(db);
        }
    }
    let k = x.len() as f64;
    let mae = x.iter().zip(&z).map(|(a, b)| (a - b).abs()).sum::<f64>() / k;
    let size = x.iter().map(|a| a.abs()).sum::<f64>() / k;
    let close = x
        .iter()
        .zip(&z)
        .filter(|(a, b)| (*a - *b).abs() <= 0.01)
        .count() as f64
        / k;
    let sign = |v: f64| if v.abs() < 1e-9 { 0 } else { v.signum() as i8 };
    let same_sign = x
        .iter()
        .zip(&z)
        .filter(|(a, b)| sign(**a) == sign(**b))
        .count() as f64
        / k;
    let r = pearson(&x, &z).map_or("n/a".to_string(), |r| format!("{r:.4}"));
    println!(
        "== {name}: {} robots, {} zones, {} sampled decisions, {} choices",
        n,
        env.neighbourhoods(),
        points.len(),
        x.len()
    );
    println!(
        "   error of zone against exact: mean |D| {size:.4}, mean abs error {mae:.4} ({:.1}% of mean |D|), within 0.01 {:.1}%, same sign {:.1}%, Pearson {r}",
        100.0 * mae / size.max(1e-12),
        100.0 * close,
        100.0 * same_sign
    );
    println!(
        "   cost: exact {:.2} s, {:.3e} robot-decisions; zone {:.2} s, {:.3e} robot-decisions; exact / zone {:.1}x time, {:.1}x robot-decisions",
        exact.seconds,
        exact.robot_decisions,
        zone.seconds,
        zone.robot_decisions,
        exact.seconds / zone.seconds,
        exact.robot_decisions / zone.robot_decisions
    );
}
