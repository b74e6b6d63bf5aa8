//! `shapley-q`: learned Shapley credit, the learned counterpart of the `shapley` module (in the
//! line of Shapley Q-value, Wang et al. 2020, and SHAQ, Wang et al. 2022). A centralized critic
//! of the joint action, Q(s, u), stands in for the re-simulated return, and each chooser's
//! credit is its Shapley value in the game of coalitions of the robots that chose at t:
//!
//!   v(S)     = Q(s_t, u^S),  u^S: choosers in S take their chosen actions, the other choosers
//!              the no-op (Park), busy robots their `continue`
//!   phi_i(t) = sum_{S in C_t \ {i}} |S|! (k - |S| - 1)! / k! [v(S + i) - v(S)]
//!
//! exact over all 2^k coalitions up to [`EXACT_SHAPLEY_MAX`] choosers, else the mean over
//! [`SHAPLEY_ORDERINGS`] random orderings. Either way the credits are efficient: they add up to
//! Q(s, u) - Q(s, u^empty), every ordering's marginals summing to that. As with the exact
//! module, Shapley credit used as an advantage is not an unbiased policy gradient where
//! several robots chose (v(S) of coalitions without i depends on i's own action only through
//! the robots' chosen actions, and the weights do not make the baseline independent of a_i);
//! at a decision with one chooser it is Q(s, u) - Q(s, u with i's action -> no-op), a
//! difference reward on the critic.
//!
//! The critic's input is the global state and every robot's action one-hot; it regresses
//! TD(lambda) targets bootstrapped on its target network (as COMA's), read before it fits the
//! batch, with the critic budget every module has.

use super::critic::{Critic, lambda_returns};
use super::ground_truth::{EXACT_SHAPLEY_MAX, SHAPLEY_ORDERINGS, shapley_of_values};
use super::{Advantages, CreditContext, CreditError, CreditKind, CreditModule, CriticSettings};
use crate::env::MultiAgentEnv;
use crate::rollout::Batch;
use nalgebra::DMatrix;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;

/// The `shapley-q` module: a joint-action critic and the Shapley credit it gives.
pub struct ShapleyQ {
    critic: Critic,
    noop: usize,
    seed: u64,
}

impl ShapleyQ {
    /// A learned-Shapley module for environments shaped like `env`.
    pub fn new<E: MultiAgentEnv>(env: &E, settings: CriticSettings) -> ShapleyQ {
        let inputs = env.state_dim() + env.n_agents() * env.n_actions();
        ShapleyQ {
            critic: Critic::new(inputs, 1, settings),
            noop: env.noop_action(),
            seed: settings.seed,
        }
    }

    /// The critic's input for the state before decision `t` of episode `e` and `joint`.
    fn input<E>(batch: &Batch<E>, e: usize, t: usize, joint: &[usize], col: &mut [f32]) {
        let s = batch.state_dim;
        col.iter_mut().for_each(|v| *v = 0.0);
        col[..s].copy_from_slice(batch.state(e, t));
        for (i, &a) in joint.iter().enumerate() {
            col[s + i * batch.n_actions + a] = 1.0;
        }
    }

    /// Q of each (decision, joint action), by the network as it is now.
    fn values<E>(&self, batch: &Batch<E>, e: usize, queries: &[(usize, Vec<usize>)]) -> Vec<f64> {
        let rows = batch.state_dim + batch.n_agents * batch.n_actions;
        let mut x = DMatrix::zeros(rows, queries.len());
        for (c, (t, joint)) in queries.iter().enumerate() {
            Self::input(batch, e, *t, joint, x.column_mut(c).as_mut_slice());
        }
        self.critic
            .predict(&self.critic.net, x)
            .iter()
            .map(|&v| v as f64)
            .collect()
    }

    /// The choosers' Shapley credit at decision `t` of episode `e`, in the order of
    /// `choosers`.
    fn credit<E>(
        &self,
        batch: &Batch<E>,
        e: usize,
        t: usize,
        choosers: &[usize],
        seed: u64,
    ) -> Vec<f64> {
        let n = batch.n_agents;
        let joint: Vec<usize> = (0..n).map(|i| batch.action(e, t, i)).collect();
        let coalition = |members: u64| -> (usize, Vec<usize>) {
            let mut u = joint.clone();
            for (bit, &i) in choosers.iter().enumerate() {
                if members & (1 << bit) == 0 {
                    u[i] = self.noop;
                }
            }
            (t, u)
        };
        let k = choosers.len();
        if k <= EXACT_SHAPLEY_MAX {
            let queries: Vec<_> = (0..1u64 << k).map(coalition).collect();
            return shapley_of_values(k, &self.values(batch, e, &queries));
        }
        // Sampled orderings: every coalition they pass through, valued in one pass.
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut order: Vec<usize> = (0..k).collect();
        let orderings: Vec<Vec<usize>> = (0..SHAPLEY_ORDERINGS)
            .map(|_| {
                order.shuffle(&mut rng);
                order.clone()
            })
            .collect();
        let mut index: HashMap<u64, usize> = HashMap::new();
        let mut masks = Vec::new();
        for o in &orderings {
            let mut members = 0u64;
            for m in std::iter::once(0).chain(o.iter().map(|&bit| {
                members |= 1 << bit;
                members
            })) {
                index.entry(m).or_insert_with(|| {
                    masks.push(m);
                    masks.len() - 1
                });
            }
        }
        let queries: Vec<_> = masks.iter().map(|&m| coalition(m)).collect();
        let v = self.values(batch, e, &queries);
        let mut phi = vec![0.0; k];
        for o in &orderings {
            let mut members = 0u64;
            for &bit in o {
                let before = v[index[&members]];
                members |= 1 << bit;
                phi[bit] += v[index[&members]] - before;
            }
        }
        phi.iter().map(|p| p / SHAPLEY_ORDERINGS as f64).collect()
    }
}

impl<E: MultiAgentEnv> CreditModule<E> for ShapleyQ {
    fn kind(&self) -> CreditKind {
        CreditKind::ShapleyQ
    }

    fn has_critic(&self) -> bool {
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
        let n = batch.n_agents;
        let rows = batch.state_dim + n * batch.n_actions;
        let mut inputs = Vec::new();
        let mut targets = Vec::new();
        let mut advantages = Vec::with_capacity(batch.episodes.len());
        for (e, ep) in batch.episodes.iter().enumerate() {
            let taken: Vec<(usize, Vec<usize>)> = (0..ep.len)
                .map(|t| (t, (0..n).map(|i| batch.action(e, t, i)).collect()))
                .collect();
            let mut x = DMatrix::zeros(rows, ep.len);
            for (c, (t, joint)) in taken.iter().enumerate() {
                Self::input(batch, e, *t, joint, x.column_mut(c).as_mut_slice());
            }
            // G_t = r_t + gamma ((1 - lambda) Q^-(s_{t+1}, u_{t+1}) + lambda G_{t+1}).
            let q_target: Vec<f64> = self
                .critic
                .predict(&self.critic.target, x.clone())
                .iter()
                .map(|&v| v as f64)
                .collect();
            let returns = lambda_returns(
                &ep.rewards,
                &q_target[1.min(ep.len)..],
                ctx.gamma,
                ctx.lambda,
            );
            let mut adv = vec![0.0f32; ep.len * n];
            for t in 0..ep.len {
                let choosers: Vec<usize> = (0..n)
                    .filter(|&i| batch.mask(e, t, i).is_choice())
                    .collect();
                if choosers.is_empty() {
                    continue;
                }
                let seed = self.seed
                    ^ (ctx.update as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
                    ^ ((e as u64) << 32 | t as u64);
                let phi = self.credit(batch, e, t, &choosers, seed);
                for (&i, p) in choosers.iter().zip(phi) {
                    adv[t * n + i] = p as f32;
                }
            }
            advantages.push(adv);
            inputs.extend_from_slice(x.as_slice());
            targets.extend(returns);
        }
        if ctx.fit_critic {
            let x = DMatrix::from_column_slice(rows, targets.len(), &inputs);
            let outputs = vec![0; targets.len()];
            self.critic.fit(&x, &outputs, &targets, ctx.update)?;
        }
        if advantages.iter().flatten().any(|a| !a.is_finite()) {
            return Err(CreditError::NonFinite {
                what: "shapley-q advantage".into(),
            });
        }
        Ok(advantages)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effort::EffortGame;
    use crate::policy::ActorFleet;
    use crate::rollout::collect_batch;

    #[test]
    fn learned_shapley_credit_is_efficient() {
        // An untrained critic's credits add up to Q(s, u) - Q(s, u^empty) at every decision,
        // exact (4 choosers) and sampled (12 choosers, above the exact limit).
        for agents in [4, 12] {
            let game = EffortGame::new(vec![0.5; agents], 0.1, 0.2);
            let settings = CriticSettings {
                hidden: 16,
                steps: crate::credit::critic::CRITIC_STEPS,
                heads: crate::credit::CriticHeads::Shared,
                lr: 1e-3,
                grad_clip: 10.0,
                value_clip: 0.2,
                q: crate::credit::QSettings::default(),
                seed: 3,
            };
            let module = ShapleyQ::new(&game, settings);
            let fleet = ActorFleet::new(&game, 0, false, "test", 1);
            let seeds: Vec<(u64, u64)> = (0..4).map(|k| (k, k + 100)).collect();
            let batch = collect_batch(&game, &fleet, &seeds, false);
            for e in 0..batch.episodes.len() {
                let choosers: Vec<usize> = (0..agents).collect();
                let phi = module.credit(&batch, e, 0, &choosers, 7);
                let joint: Vec<usize> = (0..agents).map(|i| batch.action(e, 0, i)).collect();
                let empty = vec![game.noop_action(); agents];
                let v = module.values(&batch, e, &[(0, joint), (0, empty)]);
                let sum: f64 = phi.iter().sum();
                assert!(
                    (sum - (v[0] - v[1])).abs() < 1e-4 * (1.0 + v[0].abs()),
                    "{agents} agents, episode {e}: sum {sum} vs {}",
                    v[0] - v[1]
                );
            }
        }
    }
}
