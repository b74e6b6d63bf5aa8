//! A small multilayer perceptron with hand-written backpropagation and Adam.
//!
//! Parameters live in one flat `Vec<f32>` (per layer: the weight matrix column-major, then the
//! bias), so the optimizer, gradient clipping, saving and the finite-difference test all work
//! on plain slices. Hidden layers use ReLU; the output layer is linear. Batches are columns
//! of an nalgebra matrix (`inputs x batch`), multiplied with nalgebra's GEMM.

use nalgebra::{DMatrix, DMatrixView};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The network: layer sizes and flat parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mlp {
    /// `[inputs, hidden..., outputs]`.
    pub sizes: Vec<usize>,
    pub params: Vec<f32>,
}

/// Pre-activations and activations of a batch, kept for the backward pass.
pub struct ForwardCache {
    /// `activations[0]` is the input; `activations[l]` the output of layer l (after ReLU
    /// for hidden layers).
    activations: Vec<DMatrix<f32>>,
}

impl ForwardCache {
    /// The network's output for the batch (`outputs x batch`).
    pub fn output(&self) -> &DMatrix<f32> {
        self.activations.last().expect("at least the input")
    }
}

impl Mlp {
    /// Random init: He-uniform for hidden layers, and the output layer scaled by
    /// `output_scale` (0 gives an all-zero output at the start, e.g. a uniform policy).
    pub fn new(sizes: &[usize], output_scale: f32, rng: &mut impl Rng) -> Mlp {
        assert!(sizes.len() >= 2, "an MLP needs inputs and outputs");
        let n: usize = sizes.windows(2).map(|w| w[0] * w[1] + w[1]).sum();
        let mut params = Vec::with_capacity(n);
        let layers = sizes.len() - 1;
        for (l, w) in sizes.windows(2).enumerate() {
            let (fan_in, fan_out) = (w[0], w[1]);
            let bound = (6.0 / fan_in as f32).sqrt();
            let scale = if l + 1 == layers { output_scale } else { 1.0 };
            for _ in 0..fan_in * fan_out {
                params.push(rng.random_range(-bound..=bound) * scale);
            }
            params.extend(std::iter::repeat_n(0.0, fan_out));
        }
        Mlp {
            sizes: sizes.to_vec(),
            params,
        }
    }

    pub fn inputs(&self) -> usize {
        self.sizes[0]
    }

    pub fn outputs(&self) -> usize {
        *self.sizes.last().expect("sizes has at least two entries")
    }

    /// Offsets of layer l's weights and bias in `params`.
    fn layer_offsets(&self, l: usize) -> (usize, usize) {
        let start: usize = self
            .sizes
            .windows(2)
            .take(l)
            .map(|w| w[0] * w[1] + w[1])
            .sum();
        (start, start + self.sizes[l] * self.sizes[l + 1])
    }

    fn weights(&self, l: usize) -> DMatrixView<'_, f32> {
        let (w, _) = self.layer_offsets(l);
        let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
        DMatrixView::from_slice(&self.params[w..w + fan_in * fan_out], fan_out, fan_in)
    }

    /// Forward pass of one input into `out` without allocating per layer more than needed;
    /// the fast path for acting.
    pub fn forward_one(&self, x: &[f32], out: &mut Vec<f32>) {
        let mut current: Vec<f32> = x.to_vec();
        let layers = self.sizes.len() - 1;
        for l in 0..layers {
            let (w, b) = self.layer_offsets(l);
            let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
            let mut next = self.params[b..b + fan_out].to_vec();
            for (i, &xi) in current.iter().enumerate().take(fan_in) {
                let column = &self.params[w + i * fan_out..w + (i + 1) * fan_out];
                for (n, &wij) in next.iter_mut().zip(column) {
                    *n += wij * xi;
                }
            }
            if l + 1 < layers {
                next.iter_mut().for_each(|v| *v = v.max(0.0));
            }
            current = next;
        }
        *out = current;
    }

    /// Forward pass of a batch (`inputs x batch`).
    pub fn forward(&self, x: DMatrix<f32>) -> ForwardCache {
        let layers = self.sizes.len() - 1;
        let mut activations = Vec::with_capacity(layers + 1);
        activations.push(x);
        for l in 0..layers {
            let (_, b) = self.layer_offsets(l);
            let fan_out = self.sizes[l + 1];
            let mut z = self.weights(l) * &activations[l];
            let bias = &self.params[b..b + fan_out];
            for mut col in z.column_iter_mut() {
                for (v, &bi) in col.iter_mut().zip(bias) {
                    *v += bi;
                }
            }
            if l + 1 < layers {
                z.apply(|v| *v = v.max(0.0));
            }
            activations.push(z);
        }
        ForwardCache { activations }
    }

    /// Per hidden layer, how many ReLU units are positive on at least one input column of
    /// `x`: a unit at zero on every input gets no gradient from them (a dead unit).
    pub fn live_units(&self, x: DMatrix<f32>) -> Vec<usize> {
        let cache = self.forward(x);
        let hidden = &cache.activations[1..cache.activations.len() - 1];
        hidden
            .iter()
            .map(|a| {
                (0..a.nrows())
                    .filter(|&r| a.row(r).iter().any(|&v| v > 0.0))
                    .count()
            })
            .collect()
    }

    /// Backward pass: given dLoss/dOutput (`outputs x batch`), adds dLoss/dParams to `grad`.
    pub fn backward(&self, cache: &ForwardCache, d_output: DMatrix<f32>, grad: &mut [f32]) {
        assert_eq!(grad.len(), self.params.len());
        let layers = self.sizes.len() - 1;
        let mut delta = d_output;
        for l in (0..layers).rev() {
            let (w, b) = self.layer_offsets(l);
            let (fan_in, fan_out) = (self.sizes[l], self.sizes[l + 1]);
            let input = &cache.activations[l];
            // dW = delta * input^T ; db = row sums of delta.
            let d_w = &delta * input.transpose();
            for (g, d) in grad[w..w + fan_in * fan_out].iter_mut().zip(d_w.as_slice()) {
                *g += d;
            }
            for (r, g) in grad[b..b + fan_out].iter_mut().enumerate() {
                *g += delta.row(r).sum();
            }
            if l > 0 {
                // Through the weights, then through the ReLU of the layer below (its output is
                // zero exactly where its pre-activation was not positive).
                let mut below = self.weights(l).transpose() * &delta;
                below.zip_apply(input, |d, a| {
                    if a <= 0.0 {
                        *d = 0.0
                    }
                });
                delta = below;
            }
        }
    }
}

/// Adam (Kingma & Ba) over a flat parameter vector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Adam {
    pub lr: f32,
    beta1: f32,
    beta2: f32,
    eps: f32,
    m: Vec<f32>,
    v: Vec<f32>,
    t: i32,
}

impl Adam {
    pub fn new(n_params: usize, lr: f32) -> Adam {
        Adam {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            m: vec![0.0; n_params],
            v: vec![0.0; n_params],
            t: 0,
        }
    }

    /// One descent step: m = b1 m + (1-b1) g; v = b2 v + (1-b2) g^2;
    /// p -= lr * m_hat / (sqrt(v_hat) + eps).
    pub fn step(&mut self, params: &mut [f32], grad: &[f32]) {
        self.t += 1;
        let c1 = 1.0 - self.beta1.powi(self.t);
        let c2 = 1.0 - self.beta2.powi(self.t);
        for (((p, &g), m), v) in params
            .iter_mut()
            .zip(grad)
            .zip(&mut self.m)
            .zip(&mut self.v)
        {
            // Moments of parameters whose gradient stays zero (dead ReLUs) decay towards
            // subnormal floats, where every operation is many times slower: flush them.
            *m = flush_subnormal(self.beta1 * *m + (1.0 - self.beta1) * g);
            *v = flush_subnormal(self.beta2 * *v + (1.0 - self.beta2) * g * g);
            *p -= self.lr * (*m / c1) / ((*v / c2).sqrt() + self.eps);
        }
    }
}

/// Zero for magnitudes below 1e-30 (far above the subnormal range, far below any moment that
/// moves a parameter).
fn flush_subnormal(x: f32) -> f32 {
    if x.abs() < 1e-30 { 0.0 } else { x }
}

/// Scales `grad` so its L2 norm is at most `max_norm`; returns the norm before clipping.
pub fn clip_grad_norm(grad: &mut [f32], max_norm: f32) -> f32 {
    let norm = grad.iter().map(|g| g * g).sum::<f32>().sqrt();
    if norm > max_norm && norm.is_finite() {
        let s = max_norm / norm;
        grad.iter_mut().for_each(|g| *g *= s);
    }
    norm
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn loss(net: &Mlp, x: &DMatrix<f32>, target: &DMatrix<f32>) -> f64 {
        let out = net.forward(x.clone());
        out.output()
            .iter()
            .zip(target.iter())
            .map(|(o, t)| 0.5 * ((o - t) as f64).powi(2))
            .sum()
    }

    #[test]
    fn gradients_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let net = Mlp::new(&[5, 7, 6, 3], 1.0, &mut rng);
        let x = DMatrix::from_fn(5, 4, |_, _| rng.random_range(-1.0..1.0f32));
        let target = DMatrix::from_fn(3, 4, |_, _| rng.random_range(-1.0..1.0f32));
        let cache = net.forward(x.clone());
        let d_out = cache.output() - &target;
        let mut grad = vec![0.0; net.params.len()];
        net.backward(&cache, d_out, &mut grad);
        // Small enough that no perturbation crosses a ReLU kink of this net and input.
        let h = 1e-3f32;
        let mut worst = 0.0f64;
        for (k, &analytic) in grad.iter().enumerate() {
            let (mut plus, mut minus) = (net.clone(), net.clone());
            plus.params[k] += h;
            minus.params[k] -= h;
            let numeric = (loss(&plus, &x, &target) - loss(&minus, &x, &target)) / (2.0 * h as f64);
            let analytic = analytic as f64;
            let err = (numeric - analytic).abs() / (1e-3 + numeric.abs().max(analytic.abs()));
            worst = worst.max(err);
        }
        assert!(worst < 2e-2, "worst relative gradient error {worst}");
    }

    #[test]
    fn forward_one_matches_the_batch_forward() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let net = Mlp::new(&[4, 8, 2], 1.0, &mut rng);
        let x = [0.3, -0.2, 0.9, 0.1];
        let mut out = Vec::new();
        net.forward_one(&x, &mut out);
        let batch = net.forward(DMatrix::from_column_slice(4, 1, &x));
        for (a, b) in out.iter().zip(batch.output().iter()) {
            assert!((a - b).abs() < 1e-5);
        }
    }

    #[test]
    fn live_units_counts_the_units_positive_on_some_input() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let mut net = Mlp::new(&[2, 3, 1], 1.0, &mut rng);
        let x = DMatrix::from_column_slice(2, 2, &[1.0, 0.0, 0.0, 1.0]);
        // Hidden unit 0 sees +1 from the first input; units 1 and 2 get negative weights
        // and biases, so no input lifts them above zero.
        let (w, b) = net.layer_offsets(0);
        net.params[w..w + 6].copy_from_slice(&[1.0, -1.0, -1.0, 0.0, -1.0, -1.0]);
        net.params[b..b + 3].copy_from_slice(&[0.0, -0.5, -0.5]);
        assert_eq!(net.live_units(x), vec![1]);
    }

    #[test]
    fn adam_fits_a_linear_map() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut net = Mlp::new(&[2, 16, 1], 1.0, &mut rng);
        let mut adam = Adam::new(net.params.len(), 1e-2);
        let x = DMatrix::from_fn(2, 64, |_, _| rng.random_range(-1.0..1.0f32));
        let target = DMatrix::from_fn(1, 64, |_, c| 2.0 * x[(0, c)] - x[(1, c)] + 0.5);
        let before = loss(&net, &x, &target);
        for _ in 0..500 {
            let cache = net.forward(x.clone());
            let d = cache.output() - &target;
            let mut grad = vec![0.0; net.params.len()];
            net.backward(&cache, d, &mut grad);
            adam.step(&mut net.params, &grad);
        }
        let after = loss(&net, &x, &target);
        assert!(after < 0.01 * before, "loss {before} -> {after}");
    }
}
