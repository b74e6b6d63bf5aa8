//! What the critic-based modules share: an MLP regressor with a target copy, targets
//! standardised by running statistics, and TD(lambda) returns.

use super::{CreditError, CriticSettings};
use crate::nn::{Adam, Mlp, clip_grad_norm};
use nalgebra::DMatrix;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

/// Minibatch size of critic updates.
pub const MINIBATCH: usize = 256;
/// Adam steps of every critic per update by default (`training.critic_steps`), whatever its
/// module: each on a minibatch of [`MINIBATCH`] samples drawn without replacement from the
/// update's samples (reshuffled when they run out), so every critic sees `steps x MINIBATCH`
/// samples an update (fewer only when the update has fewer than a minibatch), whatever the
/// fleet's size.
pub const CRITIC_STEPS: usize = 16;

/// A critic network predicting standardised values, with a target copy.
pub struct Critic {
    /// The network being trained.
    pub net: Mlp,
    /// Frozen copy used for bootstrapped targets; refreshed at the start of every update.
    pub target: Mlp,
    adam: Adam,
    grad_clip: f32,
    /// Adam steps per fit ([`CriticSettings::steps`]).
    steps: usize,
    /// Running mean, mean square and standard deviation of the raw targets.
    mean: f64,
    mean_sq: f64,
    std: f64,
    seen: bool,
    seed: u64,
}

impl Critic {
    /// A critic with two hidden layers of `s.hidden` units, `inputs` inputs and `outputs` outputs,
    /// seeded by `s.seed`.
    pub fn new(inputs: usize, outputs: usize, s: CriticSettings) -> Critic {
        let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
        let net = Mlp::new(&[inputs, s.hidden, s.hidden, outputs], 0.1, &mut rng);
        Critic {
            target: net.clone(),
            adam: Adam::new(net.params.len(), s.lr as f32),
            net,
            grad_clip: s.grad_clip as f32,
            steps: s.steps,
            mean: 0.0,
            mean_sq: 1.0,
            std: 1.0,
            seen: false,
            seed: s.seed,
        }
    }

    /// Copies the online network into the target network.
    pub fn refresh_target(&mut self) {
        self.target = self.net.clone();
    }

    /// Raw-unit predictions of `net` for inputs given as columns (`inputs x batch`).
    pub fn predict(&self, net: &Mlp, x: DMatrix<f32>) -> DMatrix<f32> {
        let mut out = net.forward(x).output().clone();
        let (m, s) = (self.mean as f32, self.std as f32);
        out.apply(|v| *v = *v * s + m);
        out
    }

    /// Fits output `outputs[k]` of input column `k` to `targets[k]` (raw units) by minibatch
    /// Adam on the squared error of the standardised value; returns the mean loss.
    pub fn fit(
        &mut self,
        inputs: &DMatrix<f32>,
        outputs: &[usize],
        targets: &[f64],
        update: usize,
    ) -> Result<f64, CreditError> {
        self.fit_clipped(inputs, outputs, targets, None, update)
    }

    /// [`Critic::fit`] with MAPPO's value clipping when `old` is given: `old.0[k]` is the
    /// prediction for sample `k` (raw units) that collected the batch, and the loss of a
    /// prediction v against target y is
    ///   max((v - y)^2, (v_old + clip(v - v_old, -eps, eps) - y)^2) / 2,
    /// in standardised units, `eps = old.1` (so a step cannot move a value far from the one
    /// its advantage was computed with).
    pub fn fit_clipped(
        &mut self,
        inputs: &DMatrix<f32>,
        outputs: &[usize],
        targets: &[f64],
        old: Option<(&[f64], f64)>,
        update: usize,
    ) -> Result<f64, CreditError> {
        let n = targets.len();
        if n == 0 {
            return Ok(0.0);
        }
        // Running standardisation of the targets (EPyMARL standardises returns likewise):
        // moving averages of the mean and of the mean square, so the spread between batches
        // counts too (a batch whose targets are all equal must not shrink the scale). The
        // first batch starts from a unit-variance prior.
        let batch_mean = targets.iter().sum::<f64>() / n as f64;
        let batch_sq = targets.iter().map(|t| t * t).sum::<f64>() / n as f64;
        if self.seen {
            self.mean = 0.9 * self.mean + 0.1 * batch_mean;
            self.mean_sq = 0.9 * self.mean_sq + 0.1 * batch_sq;
        } else {
            (self.mean, self.mean_sq, self.seen) = (batch_mean, batch_sq + 1.0, true);
        }
        self.std = (self.mean_sq - self.mean * self.mean).max(1e-4).sqrt();
        let mut order: Vec<usize> = (0..n).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(
            self.seed ^ (update as u64).wrapping_mul(0x2545_F491_4F6C_DD1D),
        );
        let mut total = 0.0;
        let mut count = 0;
        let mut grad = vec![0.0f32; self.net.params.len()];
        let size = MINIBATCH.min(n);
        let mut next = n; // start with a shuffle
        let mut chunk = Vec::with_capacity(size);
        for _ in 0..self.steps {
            chunk.clear();
            while chunk.len() < size {
                if next == n {
                    order.shuffle(&mut rng);
                    next = 0;
                }
                chunk.push(order[next]);
                next += 1;
            }
            let x = DMatrix::from_fn(inputs.nrows(), chunk.len(), |r, c| inputs[(r, chunk[c])]);
            let cache = self.net.forward(x);
            let out = cache.output();
            // L = mean over the minibatch of (q[a] - y)^2 / 2, standardised units.
            let mut d = DMatrix::zeros(out.nrows(), out.ncols());
            let mut loss = 0.0;
            for (c, &k) in chunk.iter().enumerate() {
                let y = ((targets[k] - self.mean) / self.std) as f32;
                let v = out[(outputs[k], c)];
                let err = v - y;
                // The clipped term is the larger only outside the clip, where it is constant
                // in v: its gradient is then zero.
                let (l, g) = match old {
                    Some((old, eps)) if eps > 0.0 => {
                        let v_old = ((old[k] - self.mean) / self.std) as f32;
                        let clipped = v_old + (v - v_old).clamp(-eps as f32, eps as f32);
                        let err_clipped = clipped - y;
                        if err_clipped.abs() > err.abs() {
                            (err_clipped, 0.0)
                        } else {
                            (err, err)
                        }
                    }
                    _ => (err, err),
                };
                loss += 0.5 * (l as f64).powi(2);
                d[(outputs[k], c)] = g / chunk.len() as f32;
            }
            if !loss.is_finite() {
                return Err(CreditError::NonFinite {
                    what: "critic loss".into(),
                });
            }
            grad.iter_mut().for_each(|g| *g = 0.0);
            self.net.backward(&cache, d, &mut grad);
            clip_grad_norm(&mut grad, self.grad_clip);
            self.adam.step(&mut self.net.params, &grad);
            total += loss;
            count += chunk.len();
        }
        Ok(total / count as f64)
    }
}

/// TD(lambda) returns of one trajectory, backwards:
/// G_{T-1} = r_{T-1};  G_t = r_t + gamma * ((1 - lambda) * v_{t+1} + lambda * G_{t+1}),
/// where `next_values[t]` is the bootstrap value v_{t+1} (the episode ends at its time limit,
/// which is part of the state, so the last step is terminal).
pub fn lambda_returns(rewards: &[f64], next_values: &[f64], gamma: f64, lambda: f64) -> Vec<f64> {
    let n = rewards.len();
    let mut g = vec![0.0; n];
    let mut next_g = 0.0;
    for t in (0..n).rev() {
        g[t] = if t + 1 == n {
            rewards[t]
        } else {
            rewards[t] + gamma * ((1.0 - lambda) * next_values[t] + lambda * next_g)
        };
        next_g = g[t];
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lambda_one_is_the_monte_carlo_return_and_zero_is_td0() {
        let r = [1.0, 0.0, 2.0];
        let v = [10.0, 20.0, 0.0];
        let mc = lambda_returns(&r, &v, 0.5, 1.0);
        assert_eq!(
            mc,
            vec![1.0 + 0.5 * (0.0 + 0.5 * 2.0), 0.0 + 0.5 * 2.0, 2.0]
        );
        let td = lambda_returns(&r, &v, 0.5, 0.0);
        assert_eq!(td, vec![1.0 + 0.5 * 10.0, 0.0 + 0.5 * 20.0, 2.0]);
    }

    #[test]
    fn a_critic_fitted_on_a_known_tabular_q_recovers_it() {
        // Q(s, a) for 6 one-hot states and 3 actions.
        let q = [
            [1.0, -2.0, 0.5],
            [3.0, 0.0, -1.0],
            [0.0, 4.0, 2.0],
            [-3.0, 1.0, 1.0],
            [2.0, 2.0, -2.0],
            [0.5, -0.5, 5.0],
        ];
        let settings = CriticSettings {
            hidden: 32,
            steps: crate::credit::critic::CRITIC_STEPS,
            heads: crate::credit::CriticHeads::Shared,
            lr: 3e-3,
            grad_clip: 10.0,
            value_clip: 0.2,
            q: crate::credit::QSettings::default(),
            seed: 1,
        };
        let mut critic = Critic::new(6, 3, settings);
        let pairs: Vec<(usize, usize)> = (0..6).flat_map(|s| (0..3).map(move |a| (s, a))).collect();
        let reps = 20;
        let n = pairs.len() * reps;
        let x = DMatrix::from_fn(6, n, |r, c| (pairs[c % pairs.len()].0 == r) as u8 as f32);
        let outputs: Vec<usize> = (0..n).map(|c| pairs[c % pairs.len()].1).collect();
        let targets: Vec<f64> = (0..n)
            .map(|c| q[pairs[c % pairs.len()].0][pairs[c % pairs.len()].1])
            .collect();
        for update in 0..400 {
            critic.fit(&x, &outputs, &targets, update).unwrap();
        }
        let states = DMatrix::from_fn(6, 6, |r, c| (r == c) as u8 as f32);
        let pred = critic.predict(&critic.net, states);
        for s in 0..6 {
            for a in 0..3 {
                assert!(
                    (pred[(a, s)] as f64 - q[s][a]).abs() < 0.1,
                    "Q({s},{a}) = {} not {}",
                    pred[(a, s)],
                    q[s][a]
                );
            }
        }
    }

    /// A fit takes the critic's `steps` Adam steps: one fit of 64 steps leaves a closer fit
    /// than one of a single step, from the same initial net.
    #[test]
    fn a_fit_takes_the_critics_steps() {
        let settings = |steps| CriticSettings {
            hidden: 8,
            steps,
            heads: crate::credit::CriticHeads::Shared,
            lr: 1e-2,
            grad_clip: 10.0,
            value_clip: 0.2,
            q: crate::credit::QSettings::default(),
            seed: 1,
        };
        // Eight one-hot states, each its own target.
        let x = DMatrix::from_fn(8, 8, |r, c| (r == c) as u8 as f32);
        let targets: Vec<f64> = (0..8).map(|c| c as f64).collect();
        let error = |steps| {
            let mut critic = Critic::new(8, 1, settings(steps));
            critic.fit(&x, &[0; 8], &targets, 0).unwrap();
            let pred = critic.predict(&critic.net, x.clone());
            (0..8)
                .map(|c| (pred[(0, c)] as f64 - targets[c]).powi(2))
                .sum::<f64>()
        };
        let (one, many) = (error(1), error(64));
        assert!(many < 0.5 * one, "64 steps: {many}, one step: {one}");
    }
}
