//! Training on warehouse8 at the experiment's budget (40 episodes), over three development
//! seeds: counterfactual credit leaves no freeloaders and keeps throughput near the
//! heuristic's, the shared reward leaves freeloaders, and training is deterministic.

use crate::common;

use fleetcredit::credit::{self, CreditKind, CriticHeads, CriticSettings};
use fleetcredit::env::{ActionMask, EnvError, MultiAgentEnv, Transition};
use fleetcredit::jobs::evaluate;
use fleetcredit::policy::{ScriptedKind, ScriptedPolicy};
use fleetcredit::scenario::CounterfactualScope;
use fleetcredit::sim::Statics;
use fleetcredit::train::{TrainSettings, train, train_warehouse};
use std::sync::Arc;

/// Training seeds from the development set (1000..=1009, whose tables chose the margins
/// here; the README's tables come from the final seeds, 2000 and up), and the development
/// evaluation episodes 1000..1003.
const SEEDS: [u64; 3] = [1000, 1001, 1002];
const EVAL_SEED: u64 = 1000;

/// The reporting evaluation seeds.
fn eval_seeds(statics: &Statics) -> Vec<u64> {
    let t = common::training(&statics.config().name);
    (0..t.eval_episodes as u64).map(|k| EVAL_SEED + k).collect()
}

/// (freeloaders, orders/hour, team return) of `module` trained for `episodes` with each seed.
fn train_and_evaluate(
    statics: &Arc<Statics>,
    module: CreditKind,
    episodes: usize,
) -> Vec<(Vec<usize>, f64, f64)> {
    let seeds = eval_seeds(statics);
    let detector = common::detector(&statics.config().name);
    let t = common::training(&statics.config().name);
    SEEDS
        .iter()
        .map(|&seed| {
            let mut settings = TrainSettings::new(statics, &t, seed);
            settings.episodes = episodes;
            let trained = train_warehouse(statics, module, &settings, |_, _| {}).0;
            assert!(
                trained.error.is_none(),
                "{module} seed {seed}: {:?}",
                trained.error
            );
            let report = evaluate(statics, detector, &trained.fleet, &seeds, true).unwrap();
            (
                report.freeloaders,
                report.orders_per_hour,
                report.team_return,
            )
        })
        .collect()
}

/// The heuristic fleet's (orders/hour, team return) on the reporting evaluation seeds.
fn heuristic(statics: &Arc<Statics>) -> (f64, f64) {
    let name = &statics.config().name;
    let report = evaluate(
        statics,
        common::detector(name),
        &ScriptedPolicy::new(ScriptedKind::Heuristic, &common::heuristic(name)),
        &eval_seeds(statics),
        false,
    )
    .unwrap();
    (report.orders_per_hour, report.team_return)
}

/// Trains `module` for `episodes` on the three seeds and asserts at most `allowed`
/// freeloaders in all and a mean orders/hour of at least 90% of the heuristic's; returns the
/// runs and the heuristic's return.
fn assert_no_idle_robots(
    module: CreditKind,
    episodes: usize,
    allowed: usize,
) -> (Vec<(Vec<usize>, f64, f64)>, f64) {
    let statics = common::statics("warehouse8");
    let (heuristic, heuristic_return) = heuristic(&statics);
    let runs = train_and_evaluate(&statics, module, episodes);
    let left: usize = runs.iter().map(|r| r.0.len()).sum();
    assert!(
        left <= allowed,
        "{module} left {left} freeloaders over {} seeds, more than {allowed} ({runs:?})",
        SEEDS.len()
    );
    let mean = runs.iter().map(|r| r.1).sum::<f64>() / runs.len() as f64;
    assert!(
        mean >= 0.9 * heuristic,
        "{module}: {mean:.1} orders/hour is below 90% of the heuristic's {heuristic:.1} ({runs:?})"
    );
    (runs, heuristic_return)
}

/// COMA at 80 episodes: on the 10 development seeds it left no freeloader on any
/// (`sweep --scenario warehouse8 --credit shared,coma,difference --budgets 40,80 --seeds
/// 1000..1010 --eval-seed 1000`).
#[test]
fn no_idle_robots_after_training_coma() {
    assert_no_idle_robots(CreditKind::Coma, 80, 0);
}

/// The difference reward at 80 episodes (branches to the episode's end): on the development
/// seeds it left one freeloader in ten fleets, and a mean return of 59.25 against the
/// heuristic's 59.19 (the lowest seed 98% of it); here at most one over the three seeds, and
/// a mean return of at least 97% of the heuristic's.
#[test]
fn no_idle_robots_after_training_difference() {
    let (runs, heuristic_return) = assert_no_idle_robots(CreditKind::Difference, 80, 1);
    let mean = runs.iter().map(|r| r.2).sum::<f64>() / runs.len() as f64;
    assert!(
        mean >= 0.97 * heuristic_return,
        "difference: return {mean:.2} is below 97% of the heuristic's {heuristic_return:.2} ({runs:?})"
    );
}

/// The shared reward at 40 episodes leaves freeloaders: on the development seeds 4.7 a fleet
/// (3 to 7), against 0.6 for COMA; here at least 2 a fleet on average over the three seeds,
/// and a mean orders/hour below 90% of the heuristic's (647 on the development seeds).
#[test]
fn shared_reward_leaves_freeloaders() {
    let statics = common::statics("warehouse8");
    let (heuristic, _) = heuristic(&statics);
    let runs = train_and_evaluate(&statics, CreditKind::Shared, 40);
    let mean_left = runs.iter().map(|r| r.0.len() as f64).sum::<f64>() / runs.len() as f64;
    assert!(
        mean_left >= 2.0,
        "shared reward left {mean_left:.2} freeloaders a fleet, fewer than 2 ({runs:?})"
    );
    let mean = runs.iter().map(|r| r.1).sum::<f64>() / runs.len() as f64;
    assert!(
        mean < 0.9 * heuristic,
        "shared: {mean:.1} orders/hour reaches 90% of the heuristic's {heuristic:.1} ({runs:?})"
    );
}

#[test]
fn training_twice_with_one_seed_gives_identical_weights() {
    let statics = common::statics("warehouse8");
    for module in [CreditKind::Shared, CreditKind::Coma] {
        let mut settings =
            TrainSettings::new(&statics, &common::training(&statics.config().name), 7);
        settings.episodes = 12;
        let a = train_warehouse(&statics, module, &settings, |_, _| {}).0;
        let b = train_warehouse(&statics, module, &settings, |_, _| {}).0;
        assert_eq!(a.fleet, b.fleet, "{module}: two runs with one seed differ");
        assert!(
            a.fleet
                .actors
                .iter()
                .any(|x| x.net.params.iter().any(|&p| p != 0.0)),
            "{module}: training changed nothing"
        );
        settings.seed = 8;
        let c = train_warehouse(&statics, module, &settings, |_, _| {}).0;
        assert_ne!(
            a.fleet, c.fleet,
            "{module}: another seed gave the same weights"
        );
    }
}

/// A one-decision game whose reward turns NaN from training episode 4 on (the low bits of
/// the training episode's world seed count episodes).
#[derive(Clone)]
struct Poisoned {
    seed: u64,
    done: bool,
}

impl MultiAgentEnv for Poisoned {
    type Event = ();
    fn n_agents(&self) -> usize {
        2
    }
    fn n_actions(&self) -> usize {
        2
    }
    fn obs_dim(&self) -> usize {
        1
    }
    fn state_dim(&self) -> usize {
        1
    }
    fn noop_action(&self) -> usize {
        1
    }
    fn action_name(&self, a: usize) -> &'static str {
        ["work", "idle"][a]
    }
    fn reset(&mut self, seed: u64) {
        (self.seed, self.done) = (seed, false);
    }
    fn observe(&self, _: usize, out: &mut [f32]) {
        out[0] = 1.0;
    }
    fn global_state(&self, out: &mut [f32]) {
        out[0] = 1.0;
    }
    fn available_actions(&self, _: usize) -> ActionMask {
        ActionMask::only(0).with(1)
    }
    fn step(&mut self, actions: &[usize], _: &mut Vec<()>) -> Result<Transition, EnvError> {
        self.done = true;
        let worked = actions.iter().filter(|&&a| a == 0).count() as f64;
        let poisoned = self.seed & 0xFF_FFFF >= 4;
        Ok(Transition {
            reward: if poisoned { f64::NAN } else { worked },
            done: true,
        })
    }
    fn is_done(&self) -> bool {
        self.done
    }
}

#[test]
fn a_non_finite_signal_stops_training_names_the_module_and_update_and_keeps_the_last_finite_fleet()
{
    let game = Poisoned {
        seed: 0,
        done: false,
    };
    let settings = TrainSettings {
        episodes: 20,
        batch_episodes: 2,
        lr_actor: 0.1,
        entropy: 0.0,
        grad_clip: 10.0,
        gamma: 0.99,
        lambda: 0.8,
        horizon: 1,
        scope: CounterfactualScope::Fleet,
        ppo_epochs: 4,
        ppo_clip: 0.2,
        seed: 1,
        actor_hidden: 0,
        share_actor: false,
        critic: CriticSettings {
            hidden: 8,
            steps: fleetcredit::credit::critic::CRITIC_STEPS,
            heads: CriticHeads::Shared,
            lr: 1e-3,
            grad_clip: 10.0,
            value_clip: 0.2,
            q: fleetcredit::credit::QSettings::default(),
            seed: 1,
        },
    };
    for kind in [CreditKind::Shared, CreditKind::Difference, CreditKind::Coma] {
        let mut module = credit::build(kind, &game, settings.critic);
        let trained = train(&game, module.as_mut(), &settings, |_, _, _, _| {});
        let error = trained.error.expect("training stops").to_string();
        assert!(
            error.contains(&format!("module '{kind}', update 2")) && error.contains("not finite"),
            "{error}"
        );
        assert_eq!(trained.log.len(), 2, "two finite updates were kept");
        assert!(
            trained
                .fleet
                .actors
                .iter()
                .all(|a| a.net.params.iter().all(|p| p.is_finite())),
            "the fleet is the last finite one"
        );
    }
}

#[test]
fn frozen_actors_stay_as_given_while_the_critic_learns() {
    use fleetcredit::env::WarehouseEnv;
    use fleetcredit::train::train_from;
    let statics = common::statics("warehouse2");
    let mut settings = TrainSettings::new(&statics, &common::training(&statics.config().name), 3);
    settings.episodes = 4;
    let env = WarehouseEnv::new(Arc::clone(&statics), 0);
    let mut module = credit::build(CreditKind::Coma, &env, settings.critic);
    let learned = train(&env, module.as_mut(), &settings, |_, _, _, _| {}).fleet;
    let mut critic = credit::build(CreditKind::Coma, &env, settings.critic);
    let mut updates = 0;
    let frozen = train_from(
        &env,
        critic.as_mut(),
        &settings,
        Some(learned.clone()),
        |log, _, fleet, _| {
            assert_eq!(log.actor_loss, 0.0);
            assert_eq!(
                fleet, &learned,
                "update {}: the actors did not move",
                log.update
            );
            updates += 1;
        },
    );
    assert!(frozen.error.is_none());
    assert_eq!(frozen.fleet, learned);
    assert_eq!(updates, 2, "the critic saw the whole budget");
}
