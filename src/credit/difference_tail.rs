//! `difference-tail`: the difference reward over a short re-simulated horizon, with a learned
//! state value standing in for everything after it.
//!
//!   D_i(t) = G_{t:t+H}(actual) - G_{t:t+H}(cf)  +  gamma^H [ V(s_{t+H}) - V(s^cf_{t+H}) ]
//!
//! G and the branch are exactly those of `difference` (same snapshot, same common random
//! numbers); V is a centralized state-value critic fitted, like `shared`'s, to the batch's
//! Monte Carlo team returns, and read from its target network (the critic before this update).
//! Where the window reaches the end of the episode, both branches end there and the tail is 0.
//! With V exact this is the full-episode difference reward; with a learned V it trades the
//! exactness of `difference` for a horizon short enough to be cheap.

use super::critic::{Critic, lambda_returns};
use super::difference::{branch_jobs, recorded_return, run_branch};
use super::{Advantages, CreditContext, CreditError, CreditModule, CriticSettings};
use crate::env::MultiAgentEnv;
use crate::learn::Batch;
use nalgebra::DMatrix;
use rayon::prelude::*;

pub struct DifferenceTail {
    critic: Critic,
}

impl DifferenceTail {
    pub fn new<E: MultiAgentEnv>(env: &E, settings: CriticSettings) -> DifferenceTail {
        DifferenceTail {
            critic: Critic::new(env.state_dim(), 1, settings),
        }
    }

    /// V(s) of the critic's target network for the states stored column by column in `x`.
    fn values(&self, state_dim: usize, x: &[f32]) -> Vec<f64> {
        let cols = x.len() / state_dim;
        let x = DMatrix::from_column_slice(state_dim, cols, x);
        let v = self.critic.predict(&self.critic.target, x);
        v.iter().map(|&v| v as f64).collect()
    }
}

impl<E: MultiAgentEnv> CreditModule<E> for DifferenceTail {
    fn name(&self) -> &'static str {
        "difference-tail"
    }

    fn needs_snapshots(&self) -> bool {
        true
    }

    fn advantages(
        &mut self,
        batch: &Batch<E>,
        ctx: &CreditContext,
    ) -> Result<Advantages, CreditError> {
        if ctx.fit_critic {
            self.critic.refresh_target();
        }
        let (n, sd, h) = (batch.n_agents, batch.state_dim, ctx.horizon);
        let jobs = branch_jobs(batch);
        // Each branch: its discounted return and, when the window ends before the episode
        // does, its state at the window's end.
        let branches: Vec<(f64, Option<Vec<f32>>)> = jobs
            .par_iter()
            .map(|&(e, t, i)| {
                let ep = &batch.episodes[e];
                let snapshot = ep.snapshots[t]
                    .clone()
                    .expect("snapshots are kept at every choice");
                let mut counterfactual = ep.actions[t * n..(t + 1) * n].to_vec();
                counterfactual[i] = snapshot.noop_action();
                let (g, end) = run_branch(
                    snapshot,
                    &counterfactual,
                    ctx.fleet,
                    t as u32,
                    ep.sample_seed,
                    h,
                    ctx.gamma,
                );
                let tail_state = (t + h < ep.len).then(|| {
                    let mut s = vec![0.0; sd];
                    end.global_state(&mut s);
                    s
                });
                (g, tail_state)
            })
            .collect();
        let cf_states: Vec<f32> = branches
            .iter()
            .filter_map(|(_, s)| s.as_deref())
            .flatten()
            .copied()
            .collect();
        let cf_values = self.values(sd, &cf_states);
        let actual_values: Vec<Vec<f64>> = batch
            .episodes
            .iter()
            .map(|ep| self.values(sd, &ep.states))
            .collect();

        let mut advantages: Advantages = batch
            .episodes
            .iter()
            .map(|ep| vec![0.0; ep.len * n])
            .collect();
        let mut cf_value = cf_values.iter();
        let discount_h = ctx.gamma.powi(h as i32);
        for (&(e, t, i), (g_cf, tail_state)) in jobs.iter().zip(&branches) {
            let ep = &batch.episodes[e];
            let g_actual = recorded_return(&ep.rewards, t, t + h, ctx.gamma);
            let tail = match tail_state {
                Some(_) => {
                    let v_cf = cf_value.next().expect("one value per tail state");
                    discount_h * (actual_values[e][t + h] - v_cf)
                }
                None => 0.0,
            };
            let d = (g_actual - g_cf + tail) as f32;
            if !d.is_finite() {
                return Err(CreditError::NonFinite {
                    what: "difference-tail reward".into(),
                });
            }
            advantages[e][t * n + i] = d;
        }

        if ctx.fit_critic {
            let mut states = Vec::new();
            let mut targets = Vec::new();
            for (e, ep) in batch.episodes.iter().enumerate() {
                let returns = lambda_returns(&ep.rewards, &actual_values[e][1..], ctx.gamma, 1.0);
                states.extend_from_slice(&ep.states[..ep.len * sd]);
                targets.extend(returns);
            }
            let x = DMatrix::from_column_slice(sd, targets.len(), &states);
            let outputs = vec![0; targets.len()];
            self.critic.fit(&x, &outputs, &targets, ctx.update)?;
        }
        Ok(advantages)
    }
}
