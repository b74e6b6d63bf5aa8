//! `mappo` and `ippo`: proximal policy optimisation with a shared team reward (Yu et al. 2022,
//! "The Surprising Effectiveness of PPO in Cooperative Multi-Agent Games"; de Witt et al. 2020,
//! "Is Independent Learning All You Need in the StarCraft Multi-Agent Challenge?").
//!
//! Both give every choosing robot the generalised advantage estimate of the team reward,
//! which is the TD(lambda) return minus the value it bootstraps on:
//!
//!   A_t = sum_k (gamma lambda)^k delta_{t+k},  delta_t = r_t + gamma V_{t+1} - V_t
//!       = G^lambda_t - V_t.
//!
//! They differ in the value. MAPPO's is centralized, V(s_t) on the global state at every
//! decision (EPyMARL's `cv_critic`); the same advantage then goes to every robot that chose at
//! t. IPPO's is each robot's own, V(o_i, i) on the robot's observation and id one-hot
//! (EPyMARL's `ac_critic`), and it lives on that robot's own decisions: between two choices
//! of robot i the team rewards are summed, discounted, into one step, and the step discounts
//! by gamma to the power of the decisions it spans (a semi-Markov step). A busy robot (only
//! `continue` available) neither adds a sample to IPPO's value nor to the policy loss.
//!
//! The critic fits the returns with MAPPO's value clipping (`training.value_clip`, see
//! [`super::critic::Critic::fit_clipped`]); the actors take `training.ppo_epochs` steps of the
//! clipped surrogate on each batch (the learner, `train.rs`).
//!
//! Where this differs from EPyMARL's `ppo_learner`, and why: the advantage is GAE(lambda)
//! (the MAPPO paper's) rather than EPyMARL's 5-step TD error; each epoch is one full-batch
//! step, as EPyMARL's, but the critic takes the testbed's `training.critic_steps` minibatch steps
//! per batch as every other critic does (the same critic budget for every module); the actors
//! are the testbed's, one per robot without recurrence (EPyMARL shares one GRU actor with an id
//! input), so that every module trains the same actor; and advantages are scaled by the
//! learner's running root mean square, the rule every module gets, not standardised per batch.

use super::critic::{Critic, lambda_returns};
use super::{Advantages, CreditContext, CreditError, CreditKind, CreditModule, CriticSettings};
use crate::env::MultiAgentEnv;
use crate::rollout::Batch;
use nalgebra::DMatrix;

/// The `mappo` and `ippo` modules' critic and advantage.
pub struct Ppo {
    critic: Critic,
    /// MAPPO's centralized value (else IPPO's per-robot one).
    centralized: bool,
    value_clip: f64,
}

impl Ppo {
    /// `mappo` (with `centralized`) or `ippo` for environments shaped like `env`.
    pub fn new<E: MultiAgentEnv>(env: &E, settings: CriticSettings, centralized: bool) -> Ppo {
        let inputs = match centralized {
            true => env.state_dim(),
            false => env.obs_dim() + env.n_agents(),
        };
        Ppo {
            critic: Critic::new(inputs, 1, settings),
            centralized,
            value_clip: settings.value_clip,
        }
    }

    /// MAPPO: V(s_t) at every decision, the same advantage for every robot that chose.
    fn centralized<E>(
        &mut self,
        batch: &Batch<E>,
        ctx: &CreditContext,
    ) -> Result<Advantages, CreditError> {
        let n = batch.n_agents;
        let (mut states, mut targets, mut old) = (Vec::new(), Vec::new(), Vec::new());
        let mut advantages = Vec::with_capacity(batch.episodes.len());
        for (e, ep) in batch.episodes.iter().enumerate() {
            let x = DMatrix::from_column_slice(batch.state_dim, ep.len + 1, &ep.states);
            let v: Vec<f64> = self
                .critic
                .predict(&self.critic.net, x)
                .iter()
                .map(|&v| v as f64)
                .collect();
            let returns = lambda_returns(&ep.rewards, &v[1..], ctx.gamma, ctx.lambda);
            let mut adv = vec![0.0f32; ep.len * n];
            for t in 0..ep.len {
                for i in (0..n).filter(|&i| batch.mask(e, t, i).is_choice()) {
                    adv[t * n + i] = (returns[t] - v[t]) as f32;
                }
            }
            advantages.push(adv);
            states.extend_from_slice(&ep.states[..ep.len * batch.state_dim]);
            old.extend_from_slice(&v[..ep.len]);
            targets.extend(returns);
        }
        let x = DMatrix::from_column_slice(batch.state_dim, targets.len(), &states);
        self.fit(x, &targets, &old, ctx)?;
        Ok(advantages)
    }

    /// IPPO: V(o_i, i) at robot i's own choices, semi-Markov steps between them.
    fn independent<E>(
        &mut self,
        batch: &Batch<E>,
        ctx: &CreditContext,
    ) -> Result<Advantages, CreditError> {
        let (n, d) = (batch.n_agents, batch.obs_dim);
        let rows = d + n;
        let (mut inputs, mut targets, mut old) = (Vec::new(), Vec::new(), Vec::new());
        let mut advantages = Vec::with_capacity(batch.episodes.len());
        for (e, ep) in batch.episodes.iter().enumerate() {
            let mut adv = vec![0.0f32; ep.len * n];
            for i in 0..n {
                let times: Vec<usize> = (0..ep.len)
                    .filter(|&t| batch.mask(e, t, i).is_choice())
                    .collect();
                if times.is_empty() {
                    continue;
                }
                let mut x = DMatrix::zeros(rows, times.len());
                for (c, &t) in times.iter().enumerate() {
                    let mut col = x.column_mut(c);
                    col.rows_mut(0, d).copy_from_slice(batch.obs(e, t, i));
                    col[d + i] = 1.0;
                }
                let v: Vec<f64> = self
                    .critic
                    .predict(&self.critic.net, x.clone())
                    .iter()
                    .map(|&v| v as f64)
                    .collect();
                let returns = semi_markov_returns(&ep.rewards, &times, &v, ctx.gamma, ctx.lambda);
                for (k, &t) in times.iter().enumerate() {
                    adv[t * n + i] = (returns[k] - v[k]) as f32;
                }
                inputs.extend_from_slice(x.as_slice());
                old.extend(v);
                targets.extend(returns);
            }
            advantages.push(adv);
        }
        let x = DMatrix::from_column_slice(rows, targets.len(), &inputs);
        self.fit(x, &targets, &old, ctx)?;
        Ok(advantages)
    }

    fn fit(
        &mut self,
        x: DMatrix<f32>,
        targets: &[f64],
        old: &[f64],
        ctx: &CreditContext,
    ) -> Result<(), CreditError> {
        if ctx.fit_critic {
            let outputs = vec![0; targets.len()];
            let clip = Some((old, self.value_clip));
            self.critic
                .fit_clipped(&x, &outputs, targets, clip, ctx.update)?;
        }
        Ok(())
    }
}

/// TD(lambda) returns over one robot's own decisions `times` (increasing) of an episode with
/// per-decision team `rewards`; `values[k]` is V at `times[k]`. Step k spans decisions
/// `times[k]..times[k + 1]` (the last one runs to the episode's end, which is terminal):
///   R_k = sum_{t in step k} gamma^(t - times[k]) r_t,   D_k = gamma^(times[k+1] - times[k]),
///   G_last = R_last,   G_k = R_k + D_k ((1 - lambda) V_{k+1} + lambda G_{k+1}).
pub fn semi_markov_returns(
    rewards: &[f64],
    times: &[usize],
    values: &[f64],
    gamma: f64,
    lambda: f64,
) -> Vec<f64> {
    let m = times.len();
    let mut g = vec![0.0; m];
    for k in (0..m).rev() {
        let end = times.get(k + 1).copied().unwrap_or(rewards.len());
        let step: f64 = (times[k]..end)
            .map(|t| gamma.powi((t - times[k]) as i32) * rewards[t])
            .sum();
        g[k] = match k + 1 < m {
            true => {
                let discount = gamma.powi((end - times[k]) as i32);
                step + discount * ((1.0 - lambda) * values[k + 1] + lambda * g[k + 1])
            }
            false => step,
        };
    }
    g
}

impl<E: MultiAgentEnv> CreditModule<E> for Ppo {
    fn kind(&self) -> CreditKind {
        match self.centralized {
            true => CreditKind::Mappo,
            false => CreditKind::Ippo,
        }
    }

    fn has_critic(&self) -> bool {
        true
    }

    fn advantages(
        &mut self,
        batch: &Batch<E>,
        ctx: &CreditContext,
    ) -> Result<Advantages, CreditError> {
        // The advantages read the critic as it was before the batch: it fits the batch only
        // after they are computed.
        let advantages = match self.centralized {
            true => self.centralized(batch, ctx)?,
            false => self.independent(batch, ctx)?,
        };
        if advantages.iter().flatten().any(|a| !a.is_finite()) {
            return Err(CreditError::NonFinite {
                what: format!("{} advantage", CreditModule::<E>::kind(self)),
            });
        }
        Ok(advantages)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn semi_markov_returns_sum_the_rewards_between_choices_and_discount_by_the_span() {
        let r = [1.0, 2.0, 4.0, 8.0, 16.0];
        let (g, l) = (0.5, 0.0);
        // Choices at 0, 2 and 3: steps [0, 2), [2, 3), [3, 5).
        let v = [100.0, 10.0, 20.0];
        let got = semi_markov_returns(&r, &[0, 2, 3], &v, g, l);
        let last = 8.0 + 0.5 * 16.0;
        assert_eq!(got[2], last);
        assert_eq!(got[1], 4.0 + 0.5 * 20.0);
        assert_eq!(got[0], 1.0 + 0.5 * 2.0 + 0.25 * 10.0);
        // lambda = 1: the discounted return from each choice to the end.
        let mc = semi_markov_returns(&r, &[0, 2, 3], &v, g, 1.0);
        let from =
            |t0: usize| -> f64 { (t0..5).map(|t| g.powi((t - t0) as i32) * r[t]).sum::<f64>() };
        for (k, t) in [0, 2, 3].into_iter().enumerate() {
            assert!((mc[k] - from(t)).abs() < 1e-12, "{k}");
        }
        // A choice at every decision is the ordinary TD(lambda) return.
        let every = [0, 1, 2, 3, 4];
        let vals = [0.0, 1.0, 2.0, 3.0, 4.0];
        let td = lambda_returns(&r, &vals[1..], 0.9, 0.7);
        let sm = semi_markov_returns(&r, &every, &vals, 0.9, 0.7);
        for k in 0..5 {
            assert!((td[k] - sm[k]).abs() < 1e-12);
        }
    }
}
