//! The exact difference reward: equal to the hand-computed marginal on a tiny game, and on
//! the warehouse equal to an explicit re-simulation of both branches.

use crate::common;

use fleetcredit::credit::{
    self, CreditContext, CreditKind, CriticHeads, CriticSettings, ground_truth::branch_return,
};
use fleetcredit::env::{ActionMask, EnvError, MultiAgentEnv, Transition, WarehouseEnv};
use fleetcredit::policy::{ActorFleet, sample_seed};
use fleetcredit::rollout::collect_batch;
use fleetcredit::scenario::CounterfactualScope;
use fleetcredit::sim::Statics;
use std::sync::Arc;

/// A tiny cooperative game: each agent works (action 0) or idles (action 1, the no-op).
/// Team reward per step = sum over workers of (value_i - cost) + noise_t, where the noise
/// depends only on (seed, t), so both branches of a counterfactual see the same noise.
#[derive(Clone)]
struct TinyGame {
    value: Vec<f64>,
    cost: f64,
    t: usize,
    len: usize,
    seed: u64,
}

impl MultiAgentEnv for TinyGame {
    type Event = ();
    fn n_agents(&self) -> usize {
        self.value.len()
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
        self.t = 0;
        self.seed = seed;
    }
    fn observe(&self, _: usize, out: &mut [f32]) {
        out[0] = self.t as f32;
    }
    fn global_state(&self, out: &mut [f32]) {
        out[0] = self.t as f32;
    }
    fn available_actions(&self, _: usize) -> ActionMask {
        ActionMask::only(0).with(1)
    }
    fn step(&mut self, actions: &[usize], _: &mut Vec<()>) -> Result<Transition, EnvError> {
        let work: f64 = actions
            .iter()
            .zip(&self.value)
            .filter(|(a, _)| **a == 0)
            .map(|(_, v)| v - self.cost)
            .sum();
        let noise = fleetcredit::policy::uniform(self.seed, self.t as u32, 99) as f64 - 0.5;
        self.t += 1;
        Ok(Transition {
            reward: work + 3.0 * noise,
            done: self.t >= self.len,
        })
    }
    fn is_done(&self) -> bool {
        self.t >= self.len
    }
}

fn settings() -> CriticSettings {
    CriticSettings {
        hidden: 8,
        steps: fleetcredit::credit::critic::CRITIC_STEPS,
        heads: CriticHeads::Shared,
        lr: 1e-3,
        grad_clip: 10.0,
        value_clip: 0.2,
        q: fleetcredit::credit::QSettings::default(),
        seed: 1,
    }
}

#[test]
fn difference_reward_equals_the_hand_computed_marginal_on_a_tiny_game() {
    let game = TinyGame {
        value: vec![1.0, 0.1, 0.1],
        cost: 0.25,
        t: 0,
        len: 6,
        seed: 0,
    };
    let fleet = ActorFleet::new(&game, 0, false, "uniform", 1);
    let seeds: Vec<(u64, u64)> = (0..4).map(|k| (k, sample_seed(k))).collect();
    let batch = collect_batch(&game, &fleet, &seeds, true);
    let mut module = credit::build(CreditKind::Difference, &game, settings());
    let ctx = CreditContext {
        fleet: &fleet,
        gamma: 0.9,
        lambda: 0.8,
        horizon: 3,
        scope: CounterfactualScope::Fleet,
        update: 0,
        fit_critic: true,
    };
    let adv = module.advantages(&batch, &ctx).unwrap();
    let mut worked = 0;
    for (e, ep) in batch.episodes.iter().enumerate() {
        for t in 0..ep.len {
            for i in 0..3 {
                // Working adds value_i - cost to this step's reward and nothing later.
                let expected = if batch.action(e, t, i) == 0 {
                    game.value[i] - game.cost
                } else {
                    0.0
                };
                worked += (batch.action(e, t, i) == 0) as usize;
                let got = adv[e][t * 3 + i] as f64;
                assert!(
                    (got - expected).abs() < 1e-5,
                    "episode {e} t {t} agent {i}: D = {got}, expected {expected}"
                );
            }
        }
    }
    assert!(worked > 10, "the uniform policies worked sometimes");
}

#[test]
fn difference_reward_on_the_warehouse_matches_an_explicit_re_simulation_of_both_branches() {
    let statics = common::statics("warehouse8");
    let env = WarehouseEnv::new(Arc::clone(&statics), 0);
    let fleet = ActorFleet::new(&env, 0, false, "uniform", 3);
    let batch = collect_batch(&env, &fleet, &[(11, sample_seed(11))], true);
    let horizon = 20;
    let ctx = CreditContext {
        fleet: &fleet,
        gamma: 0.99,
        lambda: 0.8,
        horizon,
        scope: CounterfactualScope::Fleet,
        update: 0,
        fit_critic: true,
    };
    let mut module = credit::build(CreditKind::Difference, &env, settings());
    let adv = module.advantages(&batch, &ctx).unwrap();
    let ep = &batch.episodes[0];
    let n = batch.n_agents;
    let mut checked = 0;
    let mut nonzero = 0;
    // 24 choices spread over the whole episode (late branches end at the episode's end,
    // before the horizon), both branches re-simulated explicitly.
    let choices: Vec<(usize, usize)> = batch.choices().map(|(_, t, i)| (t, i)).collect();
    let stride = (choices.len() / 24).max(1);
    let last_t = choices.last().map_or(0, |c| c.0);
    for &(t, i) in choices.iter().step_by(stride) {
        {
            let snapshot = ep.snapshots[t].clone().unwrap();
            let actual = &ep.actions[t * n..(t + 1) * n];
            let mut parked = actual.to_vec();
            parked[i] = env.noop_action();
            let g_actual = branch_return(
                snapshot.clone(),
                actual,
                &fleet,
                t as u32,
                ep.sample_seed,
                horizon,
                0.99,
            );
            let g_parked = branch_return(
                snapshot,
                &parked,
                &fleet,
                t as u32,
                ep.sample_seed,
                horizon,
                0.99,
            );
            let expected = (g_actual - g_parked) as f32;
            assert!(
                (adv[0][t * n + i] - expected).abs() < 1e-4,
                "t {t} robot {i}: module {} vs re-simulated {expected}",
                adv[0][t * n + i]
            );
            checked += 1;
            nonzero += (expected != 0.0) as usize;
        }
    }
    assert!(
        checked >= 24 && nonzero > 0,
        "checked {checked}, nonzero {nonzero}"
    );
    assert!(
        choices
            .iter()
            .step_by(stride)
            .any(|&(t, _)| t + horizon > last_t),
        "a checked branch runs into the episode's end"
    );
}

#[test]
fn coma_critic_learns_each_agents_own_marginal_on_the_tiny_game() {
    // Working is worth +0.75 to the team for agent 0 and -0.15 for agent 1. A COMA critic that
    // sees the other agent's action (and not the agent's own) must learn, per agent, which of
    // its actions is better: the counterfactual advantage of working takes the marginal's sign.
    let game = TinyGame {
        value: vec![1.0, 0.1],
        cost: 0.25,
        t: 0,
        len: 6,
        seed: 0,
    };
    let fleet = ActorFleet::new(&game, 0, false, "uniform", 1);
    let settings = CriticSettings {
        hidden: 32,
        steps: fleetcredit::credit::critic::CRITIC_STEPS,
        heads: CriticHeads::Shared,
        lr: 3e-3,
        grad_clip: 10.0,
        value_clip: 0.2,
        q: fleetcredit::credit::QSettings::default(),
        seed: 2,
    };
    let mut module = credit::build(CreditKind::Coma, &game, settings);
    let mut work_advantage = [0.0f64; 2];
    let mut count = [0usize; 2];
    for update in 0..150 {
        let seeds: Vec<(u64, u64)> = (0..8)
            .map(|k| (update * 8 + k, sample_seed(update * 8 + k)))
            .collect();
        let batch = collect_batch(&game, &fleet, &seeds, false);
        let ctx = CreditContext {
            fleet: &fleet,
            gamma: 0.0,
            lambda: 0.0,
            horizon: 1,
            scope: CounterfactualScope::Fleet,
            update: update as usize,
            fit_critic: true,
        };
        let adv = module.advantages(&batch, &ctx).unwrap();
        if update >= 120 {
            for (e, t, i) in batch.choices() {
                if batch.action(e, t, i) == 0 {
                    work_advantage[i] += adv[e][t * 2 + i] as f64;
                    count[i] += 1;
                }
            }
        }
    }
    let mean = [
        work_advantage[0] / count[0] as f64,
        work_advantage[1] / count[1] as f64,
    ];
    assert!(mean[0] > 0.2, "agent 0's work advantage {mean:?}");
    assert!(mean[1] < 0.0, "agent 1's work advantage {mean:?}");
}

/// The difference reward of every choice of one uniform-policy episode of `statics`, its
/// branches `horizon` decisions long, simulating `scope`.
fn differences(statics: &Arc<Statics>, horizon: usize, scope: CounterfactualScope) -> Vec<f32> {
    let env = WarehouseEnv::new(Arc::clone(statics), 0);
    let fleet = ActorFleet::new(&env, 0, false, "uniform", 3);
    let batch = collect_batch(&env, &fleet, &[(11, sample_seed(11))], true);
    let ctx = CreditContext {
        fleet: &fleet,
        gamma: 0.99,
        lambda: 0.8,
        horizon,
        scope,
        update: 0,
        fit_critic: true,
    };
    let mut module = credit::build(CreditKind::Difference, &env, settings());
    module.advantages(&batch, &ctx).unwrap().remove(0)
}

#[test]
fn zone_branches_are_the_whole_worlds_on_one_zone() {
    let statics = common::statics("warehouse8");
    let fleet = differences(&statics, 12, CounterfactualScope::Fleet);
    assert!(fleet.iter().filter(|d| **d != 0.0).count() > 20);
    assert_eq!(differences(&statics, 12, CounterfactualScope::Zone), fleet);
}

#[test]
fn zone_branches_are_exact_where_zones_never_meet() {
    // Robots of the two zones never meet: re-simulating the chooser's zone alone gives the
    // whole world's difference.
    let dir = common::TempDir::new("zone-scope");
    let statics = common::walled_halves(&dir);
    assert_eq!(statics.zones.count(), 2);
    let fleet = differences(&statics, 10, CounterfactualScope::Fleet);
    let zone = differences(&statics, 10, CounterfactualScope::Zone);
    assert!(fleet.iter().filter(|d| **d != 0.0).count() > 20);
    for (k, (f, z)) in fleet.iter().zip(&zone).enumerate() {
        assert!(
            (f - z).abs() < 1e-4,
            "decision {} robot {}: {f} vs {z}",
            k / 16,
            k % 16
        );
    }
}
