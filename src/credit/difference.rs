//! `difference`: the exact difference reward (Wolpert & Tumer), by re-simulation.
//!
//!   D_i(t) = G_{t:t+H}(actual) - G_{t:t+H}(robot i's action at t replaced by the no-op)
//!
//! G is the discounted team return over the next H decisions. The counterfactual branch is a
//! clone of the world at decision t, stepped with the same joint action except robot i's, and
//! then with the same policies drawing the same dice (common random numbers: the order
//! stream and every robot's uniforms are the same in both branches). Because policies are pure
//! functions of (state, dice), re-simulating the actual branch would replay the recorded
//! rewards exactly, so only the counterfactual branch is simulated.
//!
//! It is computed only where robot i had a real choice; where robot i chose the no-op itself,
//! D_i = 0 without simulation. Cost: one H-decision rollout per (decision, robot) choice
//! that was not the no-op.

use super::{Advantages, CreditContext, CreditError, CreditKind, CreditModule};
use crate::env::MultiAgentEnv;
use crate::policy::ActorFleet;
use crate::rollout::{Batch, DiscountedReturn, Rollout};
use rayon::prelude::*;

pub struct Difference;

/// The discounted team return of the next `horizon` decisions of `branch` from decision
/// `step`, whose first joint action is `first`, with `fleet` acting afterwards.
pub fn branch_return<E: MultiAgentEnv>(
    mut branch: E,
    first: &[usize],
    fleet: &ActorFleet,
    step: u32,
    sample_seed: u64,
    horizon: usize,
    gamma: f64,
) -> f64 {
    let mut g = DiscountedReturn::new(gamma);
    Rollout::new(fleet, sample_seed)
        .from_step(step)
        .horizon(horizon)
        .first_actions(first)
        .run(&mut branch, &mut g);
    g.total
}

/// The (episode, decision, robot) choices that need a counterfactual branch: every real
/// choice that was not the no-op itself.
pub fn branch_jobs<E: MultiAgentEnv>(batch: &Batch<E>) -> Vec<(usize, usize, usize)> {
    batch
        .choices()
        .filter(|&(e, t, i)| batch.action(e, t, i) != batch.episodes[e].final_env.noop_action())
        .collect()
}

/// How many decisions an update re-simulates for `batch`: each branch runs `horizon`
/// decisions or to the end of its episode. This count over the batch's own decisions is
/// what the difference reward costs over the rollouts.
pub fn branch_decisions<E: MultiAgentEnv>(batch: &Batch<E>, horizon: usize) -> usize {
    branch_jobs(batch)
        .iter()
        .map(|&(e, t, _)| horizon.min(batch.episodes[e].len - t))
        .sum()
}

impl<E: MultiAgentEnv> CreditModule<E> for Difference {
    fn kind(&self) -> CreditKind {
        CreditKind::Difference
    }

    fn needs_snapshots(&self) -> bool {
        true
    }

    fn advantages(
        &mut self,
        batch: &Batch<E>,
        ctx: &CreditContext,
    ) -> Result<Advantages, CreditError> {
        let n = batch.n_agents;
        let jobs = branch_jobs(batch);
        let values: Vec<f32> = jobs
            .par_iter()
            .map(|&(e, t, i)| {
                let ep = &batch.episodes[e];
                let snapshot = ep.snapshots[t]
                    .clone()
                    .expect("snapshots are kept at every choice");
                let mut counterfactual = ep.actions[t * n..(t + 1) * n].to_vec();
                counterfactual[i] = snapshot.noop_action();
                // The actual branch's return, from the recorded rewards.
                let actual: f64 = ep.rewards[t..t.saturating_add(ctx.horizon).min(ep.len)]
                    .iter()
                    .enumerate()
                    .map(|(k, r)| ctx.gamma.powi(k as i32) * r)
                    .sum();
                let cf = branch_return(
                    snapshot,
                    &counterfactual,
                    ctx.fleet,
                    t as u32,
                    ep.sample_seed,
                    ctx.horizon,
                    ctx.gamma,
                );
                (actual - cf) as f32
            })
            .collect();
        let mut advantages: Advantages = batch
            .episodes
            .iter()
            .map(|ep| vec![0.0; ep.len * n])
            .collect();
        for (&(e, t, i), &d) in jobs.iter().zip(&values) {
            if !d.is_finite() {
                return Err(CreditError::NonFinite {
                    what: "difference reward".into(),
                });
            }
            advantages[e][t * n + i] = d;
        }
        Ok(advantages)
    }
}
