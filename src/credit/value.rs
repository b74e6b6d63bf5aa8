//! `vdn` and `qmix`: value decomposition (Sunehag et al. 2018, "Value-Decomposition Networks";
//! Rashid et al. 2018, "QMIX"), the implicit way of assigning credit: each robot's net is a Q
//! function over its own observation, and the team's Q is their mix,
//!
//!   VDN:  Q_tot(s, u) = sum_i Q_i(o_i, u_i)
//!   QMIX: Q_tot(s, u) = |W_f(s)| . elu(|W_1(s)|^T q + b_1(s)) + V(s),   q = (Q_i(o_i, u_i))_i,
//!
//! QMIX's weights come from hypernetworks of the global state and pass through an absolute
//! value, so Q_tot is monotonic in every Q_i and the robots' greedy actions are the team's.
//! Q_tot regresses the one-step target of the team reward with double Q-learning on target
//! networks (EPyMARL's `q_learner` with `double_q`):
//!
//!   y = R + D * Q_tot^-(s', argmax_u' Q(o', u')),
//!
//! The robots act epsilon-greedily on their Q (annealed, `training.epsilon_*`) and greedily
//! when a fleet is evaluated.
//!
//! Busy robots: a decision where no robot has a choice is not a transition. A transition runs
//! from one decision where some robot chooses to the next: R is the team reward summed,
//! discounted, over the decisions between, D = gamma^span (0 at the episode's end). Only the
//! transitions enter the replay and the loss's mean, and only choosers' Q enter a robot's net.
//! QMIX mixes the choosers' Q, a busy robot's input a zero: the state tells the hypernetworks
//! who is busy, and its V(s) carries the value of the work under way. VDN's sum has no such
//! term, so a busy robot adds its own, the value of the macro-action it has under way:
//!
//!   VDN:  Q_tot(s, u) = sum_{i chose} Q_i(o_i, u_i) + sum_{j busy} B(o_j, c_j),
//!
//! c_j robot j's latest choice (one-hot), B one net for every robot (the critics' width),
//! learned in the same TD loss. Without it (the choosers summed alone) Q_tot left the busy
//! robots' share of the team's value to whichever robots chose, a different set at every
//! decision, and VDN learned to park (27 orders/hour on `warehouse8-mixed`, 80 episodes).
//! EPyMARL needs no B: its agents are recurrent and see their last action, so a busy agent's
//! Q of its one legal action knows its task; the actors here are memoryless, and the
//! observation of a robot with no choice says only that it is busy.
//!
//! Where this differs from EPyMARL, and why: the replay holds transitions rather than whole
//! episodes (the robots' nets are feed-forward, EPyMARL's default for these two), and each
//! update takes the testbed's critic budget (`training.critic_steps` Adam steps of `MINIBATCH`
//! transitions) instead of one step on 32 episodes, so every module's learned values get the
//! same number of steps; rewards are divided by their running standard deviation and not
//! centred (a centred reward over spans of different lengths would change the task); the
//! networks learn at `lr_critic`, the critics' rate; the robots' nets are the actors every
//! module trains (one per robot unless `share_actor`).
//!
//! The credit signal ([`CreditModule::advantages`], for the fidelity study) is the mixer's own
//! counterfactual, A_i = Q_tot(s, u) - sum_a pi_i(a) Q_tot(s, (u_-i, a)); for VDN it is
//! Q_i(u_i) - sum_a pi_i(a) Q_i(a).

use super::QSettings;
use super::critic::MINIBATCH;
use super::{Advantages, CreditContext, CreditError, CreditKind, CreditModule, CriticSettings};
use crate::env::{ActionMask, MultiAgentEnv};
use crate::nn::{Adam, ForwardCache, Mlp};
use crate::policy::{ActorFleet, PolicyHead, greedy};
use crate::rollout::Batch;
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;

/// QMIX's mixing network: hypernetworks of the global state give the mixing weights.
#[derive(Debug, Clone, PartialEq)]
pub struct Mixer {
    /// state -> hypernet_embed -> n x embed: the first layer's weights (before |.|).
    w1: Mlp,
    /// state -> embed: the first layer's bias.
    b1: Mlp,
    /// state -> hypernet_embed -> embed: the final layer's weights (before |.|).
    wf: Mlp,
    /// state -> embed -> 1: the state value in place of a final bias.
    v: Mlp,
    n: usize,
    embed: usize,
}

/// What the mixer's backward pass needs of a forward one.
pub struct MixerCache {
    states: [ForwardCache; 4],
    q: DMatrix<f32>,
    pre: DMatrix<f32>,
}

impl Mixer {
    /// A mixer for `n` robots over states of `state_dim` features (EPyMARL's
    /// `hypernet_layers = 2`).
    pub fn new(n: usize, state_dim: usize, embed: usize, hyper: usize, seed: u64) -> Mixer {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x9E37_79B9_7F4A_7C15);
        // Biases drawn as torch's `nn.Linear` draws them, U(-1/sqrt(fan_in), 1/sqrt(fan_in)):
        // with zero biases a constant state gives all-zero mixing weights, where |.| has no
        // gradient, and the mixer would never learn.
        let mut net = |sizes: &[usize]| {
            let mut net = Mlp::new(sizes, 1.0, &mut rng);
            let mut at = 0;
            for w in sizes.windows(2) {
                at += w[0] * w[1];
                let bound = 1.0 / (w[0].max(1) as f32).sqrt();
                for b in &mut net.params[at..at + w[1]] {
                    *b = rng.random_range(-bound..=bound);
                }
                at += w[1];
            }
            net
        };
        Mixer {
            w1: net(&[state_dim, hyper, n * embed]),
            b1: net(&[state_dim, embed]),
            wf: net(&[state_dim, hyper, embed]),
            v: net(&[state_dim, embed, 1]),
            n,
            embed,
        }
    }

    fn nets(&self) -> [&Mlp; 4] {
        [&self.w1, &self.b1, &self.wf, &self.v]
    }

    fn nets_mut(&mut self) -> [&mut Mlp; 4] {
        [&mut self.w1, &mut self.b1, &mut self.wf, &mut self.v]
    }

    /// Q_tot for columns of per-robot Q values `q` (`n x batch`) and states (`state x batch`).
    pub fn forward(&self, q: DMatrix<f32>, states: &DMatrix<f32>) -> (Vec<f32>, MixerCache) {
        let caches = self.nets().map(|net| net.forward(states.clone()));
        let (w1, b1, wf, v) = (
            caches[0].output(),
            caches[1].output(),
            caches[2].output(),
            caches[3].output(),
        );
        let (n, k) = (self.n, self.embed);
        let mut pre = DMatrix::zeros(k, q.ncols());
        let mut y = vec![0.0f32; q.ncols()];
        for c in 0..q.ncols() {
            for j in 0..k {
                let mut p = b1[(j, c)];
                for i in 0..n {
                    p += q[(i, c)] * w1[(i * k + j, c)].abs();
                }
                pre[(j, c)] = p;
                y[c] += elu(p) * wf[(j, c)].abs();
            }
            y[c] += v[(0, c)];
        }
        let cache = MixerCache {
            states: caches,
            q,
            pre,
        };
        (y, cache)
    }

    /// Given dL/dQ_tot per column, adds dL/dparams to `grads` (one per hypernetwork, in the
    /// order w1, b1, wf, v) and returns dL/dq (`n x batch`).
    pub fn backward(
        &self,
        cache: &MixerCache,
        d_y: &[f32],
        grads: &mut [Vec<f32>; 4],
    ) -> DMatrix<f32> {
        let (n, k, cols) = (self.n, self.embed, d_y.len());
        let w1 = cache.states[0].output();
        let wf = cache.states[2].output();
        let mut d_w1 = DMatrix::zeros(n * k, cols);
        let mut d_b1 = DMatrix::zeros(k, cols);
        let mut d_wf = DMatrix::zeros(k, cols);
        let d_v = DMatrix::from_row_slice(1, cols, d_y);
        let mut d_q = DMatrix::zeros(n, cols);
        for c in 0..cols {
            for j in 0..k {
                let p = cache.pre[(j, c)];
                // y = sum_j elu(p_j) |wf_j| + v;  p_j = sum_i q_i |w1_ij| + b1_j.
                d_wf[(j, c)] = d_y[c] * elu(p) * sign(wf[(j, c)]);
                let d_p = d_y[c] * wf[(j, c)].abs() * elu_grad(p);
                d_b1[(j, c)] = d_p;
                for i in 0..n {
                    let w = w1[(i * k + j, c)];
                    d_w1[(i * k + j, c)] = d_p * cache.q[(i, c)] * sign(w);
                    d_q[(i, c)] += d_p * w.abs();
                }
            }
        }
        for (((net, cache), d), g) in self
            .nets()
            .into_iter()
            .zip(&cache.states)
            .zip([d_w1, d_b1, d_wf, d_v])
            .zip(grads.iter_mut())
        {
            net.backward(cache, d, g);
        }
        d_q
    }

    /// dQ_tot/dq at each column, by the backward pass (for the monotonicity check).
    pub fn gradient_in_q(&self, q: DMatrix<f32>, states: &DMatrix<f32>) -> DMatrix<f32> {
        let (y, cache) = self.forward(q, states);
        let mut grads = self.nets().map(|net| vec![0.0; net.params.len()]);
        self.backward(&cache, &vec![1.0; y.len()], &mut grads)
    }
}

/// Feature `r` of B's input for a busy robot: its observation, then its macro-action under
/// way one-hot (all zero before its first choice).
fn busy_feature(obs: &[f32], part: &Part, r: usize) -> f32 {
    match obs.get(r) {
        Some(&x) => x,
        None => (part.under_way == Some(r - obs.len())) as u8 as f32,
    }
}

fn elu(x: f32) -> f32 {
    if x > 0.0 { x } else { x.exp() - 1.0 }
}

fn elu_grad(x: f32) -> f32 {
    if x > 0.0 { 1.0 } else { x.exp() }
}

/// The derivative of |x| (0 at 0, as torch's).
fn sign(x: f32) -> f32 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// One net's forward pass over the rows it serves (`None`: it serves none), and which rows.
type NetPass = Option<(ForwardCache, Vec<usize>)>;

/// One robot's part of a decision in the replay (its observation is in [`Point::obs`]).
#[derive(Debug, Clone)]
struct Part {
    agent: usize,
    mask: ActionMask,
    action: usize,
    /// Its latest choice before this decision (`None` before its first): for a busy robot,
    /// the macro-action under way.
    under_way: Option<usize>,
}

/// A decision where some robot chooses, or an episode's end (no parts), as the replay keeps
/// it: once, as one transition's start and the previous transition's next.
#[derive(Debug, Clone)]
struct Point {
    /// The global state (empty for VDN).
    state: Vec<f32>,
    parts: Vec<Part>,
    /// The parts' observations, one after another (`obs_dim` each).
    obs: Vec<f32>,
    obs_dim: usize,
}

impl Point {
    /// Each part with its observation.
    fn each(&self) -> impl Iterator<Item = (&Part, &[f32])> {
        let d = self.obs_dim;
        (self.parts.iter().enumerate()).map(move |(k, part)| (part, &self.obs[k * d..(k + 1) * d]))
    }
}

/// An episode in the replay: its points, and from each point to the next the team reward
/// over the decisions spanned, discounted to the first (raw units), and gamma^span (0 into
/// the episode's end).
#[derive(Debug, Clone)]
struct EpisodeReplay {
    points: Vec<Point>,
    links: Vec<(f64, f64)>,
}

impl EpisodeReplay {
    fn transitions(&self) -> impl Iterator<Item = Transition<'_>> {
        (self.links.iter().enumerate()).map(|(k, &(reward, discount))| Transition {
            now: &self.points[k],
            next: &self.points[k + 1],
            reward,
            discount,
        })
    }
}

/// From one decision where some robot chooses to the next.
#[derive(Debug, Clone, Copy)]
struct Transition<'a> {
    now: &'a Point,
    /// The next decision's parts (their `action` unused), or the episode's end.
    next: &'a Point,
    reward: f64,
    discount: f64,
}

/// The `vdn` and `qmix` modules: the replay, the mixer, and the target networks.
pub struct ValueDecomposition {
    mixer: Option<Mixer>,
    target_mixer: Option<Mixer>,
    /// VDN's value of a busy robot's macro-action under way, B(o, c), and its target.
    busy: Option<Mlp>,
    /// The environment's action of a busy robot ([`MultiAgentEnv::continue_action`]).
    continue_action: Option<usize>,
    target_busy: Option<Mlp>,
    busy_adam: Option<Adam>,
    target_agents: Vec<Mlp>,
    agent_adam: Vec<Adam>,
    mixer_adam: Vec<Adam>,
    replay: VecDeque<EpisodeReplay>,
    q: QSettings,
    lr: f32,
    grad_clip: f32,
    /// Adam steps per update ([`CriticSettings::steps`]).
    steps: usize,
    seed: u64,
    /// Running mean square of the per-decision team reward.
    reward_sq: f64,
    reward_count: u64,
    updates: usize,
}

impl ValueDecomposition {
    /// `vdn`, or with `qmix` QMIX, for environments shaped like `env`.
    pub fn new<E: MultiAgentEnv>(env: &E, settings: CriticSettings, qmix: bool) -> Self {
        let mixer = qmix.then(|| {
            Mixer::new(
                env.n_agents(),
                env.state_dim(),
                settings.q.mixer_embed,
                settings.q.hypernet_embed,
                settings.seed,
            )
        });
        let mixer_adam = mixer
            .iter()
            .flat_map(|m| {
                m.nets()
                    .map(|n| Adam::new(n.params.len(), settings.lr as f32))
            })
            .collect();
        let busy = (!qmix).then(|| {
            let mut rng = ChaCha8Rng::seed_from_u64(settings.seed ^ 0xB5AD_4ECE_DA1C_E2A9);
            let inputs = env.obs_dim() + env.n_actions();
            Mlp::new(&[inputs, settings.hidden, 1], 1.0, &mut rng)
        });
        ValueDecomposition {
            target_mixer: mixer.clone(),
            mixer,
            target_busy: busy.clone(),
            busy_adam: busy
                .as_ref()
                .map(|b| Adam::new(b.params.len(), settings.lr as f32)),
            busy,
            continue_action: env.continue_action(),
            target_agents: Vec::new(),
            agent_adam: Vec::new(),
            mixer_adam,
            replay: VecDeque::new(),
            q: settings.q,
            lr: settings.lr as f32,
            grad_clip: settings.grad_clip as f32,
            steps: settings.steps,
            seed: settings.seed,
            reward_sq: 0.0,
            reward_count: 0,
            updates: 0,
        }
    }

    /// Episode `e` of `batch` for the replay; each point holds the choosers' parts, or with
    /// `everyone` (VDN) every robot's and no states (VDN's sum reads none).
    fn transitions<E>(
        batch: &Batch<E>,
        e: usize,
        gamma: f64,
        everyone: bool,
        continue_action: Option<usize>,
    ) -> EpisodeReplay {
        let ep = &batch.episodes[e];
        let n = batch.n_agents;
        // Each robot's latest action before each decision other than continuing one (a
        // choice, or a command it was left no choice about, such as Charge below its reserve).
        let new_action = |t: usize, i: usize| match continue_action {
            Some(c) => batch.action(e, t, i) != c,
            None => batch.mask(e, t, i).is_choice(),
        };
        let mut latest = vec![None; n];
        let under_way: Vec<Vec<Option<usize>>> = (0..=ep.len)
            .map(|t| {
                let now = latest.clone();
                for (i, slot) in latest.iter_mut().enumerate() {
                    if t < ep.len && new_action(t, i) {
                        *slot = Some(batch.action(e, t, i));
                    }
                }
                now
            })
            .collect();
        let state = |t: usize| match everyone {
            true => Vec::new(),
            false => batch.state(e, t).to_vec(),
        };
        let point = |t: usize| -> Point {
            let robots: Vec<usize> = (0..n)
                .filter(|&i| t < ep.len && (everyone || batch.mask(e, t, i).is_choice()))
                .collect();
            Point {
                state: state(t),
                parts: (robots.iter())
                    .map(|&i| Part {
                        agent: i,
                        mask: batch.mask(e, t, i),
                        action: batch.action(e, t, i),
                        under_way: under_way[t][i],
                    })
                    .collect(),
                obs: (robots.iter())
                    .flat_map(|&i| batch.obs(e, t, i).iter().copied())
                    .collect(),
                obs_dim: batch.obs_dim,
            }
        };
        let times: Vec<usize> = (0..ep.len)
            .filter(|&t| (0..n).any(|i| batch.mask(e, t, i).is_choice()))
            .collect();
        let mut points: Vec<Point> = times.iter().map(|&t| point(t)).collect();
        let links = (times.iter().enumerate())
            .map(|(k, &t)| {
                let next = times.get(k + 1).copied();
                let end = next.unwrap_or(ep.len);
                let reward = (t..end)
                    .map(|u| gamma.powi((u - t) as i32) * ep.rewards[u])
                    .sum();
                (reward, next.map_or(0.0, |u| gamma.powi((u - t) as i32)))
            })
            .collect();
        if !times.is_empty() {
            points.push(point(ep.len));
        }
        EpisodeReplay { points, links }
    }

    /// Q_tot of columns `q` (`n x batch`; for QMIX zero for robots that did not choose) under `mixer`
    /// (none: VDN's sum), with its cache.
    fn mix(
        mixer: Option<&Mixer>,
        q: DMatrix<f32>,
        states: &DMatrix<f32>,
    ) -> (Vec<f32>, Option<MixerCache>) {
        match mixer {
            None => ((0..q.ncols()).map(|c| q.column(c).sum()).collect(), None),
            Some(m) => {
                let (y, cache) = m.forward(q, states);
                (y, Some(cache))
            }
        }
    }

    /// Each robot's Q of every action at the given observations, by the nets of `nets` (the
    /// fleet's or the targets'), one forward pass per net: `out[k]` is Q of `rows[k]`.
    fn agent_q(
        fleet: &ActorFleet,
        nets: &[&Mlp],
        rows: &[(usize, &[f32])],
    ) -> (Vec<Vec<f32>>, Vec<NetPass>) {
        let mut out = vec![Vec::new(); rows.len()];
        let mut caches = Vec::with_capacity(nets.len());
        for (k, net) in nets.iter().enumerate() {
            let mine: Vec<usize> = (0..rows.len())
                .filter(|&r| fleet.actor_index(rows[r].0) == k)
                .collect();
            if mine.is_empty() {
                caches.push(None);
                continue;
            }
            let d = rows[mine[0]].1.len();
            let x = DMatrix::from_fn(d, mine.len(), |r, c| rows[mine[c]].1[r]);
            let cache = net.forward(x);
            for (c, &r) in mine.iter().enumerate() {
                out[r] = cache.output().column(c).iter().copied().collect();
            }
            caches.push(Some((cache, mine)));
        }
        (out, caches)
    }

    /// One Adam step on a minibatch of transitions; returns its loss.
    fn step(
        &mut self,
        fleet: &mut ActorFleet,
        minibatch: &[Transition<'_>],
        reward_scale: f64,
    ) -> Result<f64, CreditError> {
        let n = fleet.n_agents;
        let b = minibatch.len();
        let state_dim = minibatch[0].now.state.len();
        let states = DMatrix::from_fn(state_dim, b, |r, c| minibatch[c].now.state[r]);
        let next_states = DMatrix::from_fn(state_dim, b, |r, c| minibatch[c].next.state[r]);
        // The choosers' Q now, and the next choosers' Q by the online nets (which action) and
        // by the targets (its value).
        let chose = |(part, _): &(&Part, &[f32])| part.mask.is_choice();
        let rows: Vec<(usize, &[f32])> = (minibatch.iter())
            .flat_map(|tr| tr.now.each().filter(chose))
            .map(|(part, obs)| (part.agent, obs))
            .collect();
        let next_rows: Vec<(usize, &[f32])> = (minibatch.iter())
            .flat_map(|tr| tr.next.each().filter(chose))
            .map(|(part, obs)| (part.agent, obs))
            .collect();
        // VDN's busy robots, now (online B) and next (target B): (column, part, observation).
        let busy_of = |next: bool| -> Vec<(usize, &Part, &[f32])> {
            let mut out = Vec::new();
            for (c, tr) in minibatch.iter().enumerate() {
                let point = if next { tr.next } else { tr.now };
                out.extend(
                    point
                        .each()
                        .filter(|(part, _)| !part.mask.is_choice())
                        .map(|(part, obs)| (c, part, obs)),
                );
            }
            out
        };
        let busy_now = busy_of(false);
        let busy_next = busy_of(true);
        let busy_pass = |net: &Mlp, rows: &[(usize, &Part, &[f32])]| {
            let d = net.sizes[0];
            net.forward(DMatrix::from_fn(d, rows.len(), |r, k| {
                busy_feature(rows[k].2, rows[k].1, r)
            }))
        };
        let busy_cache = (self.busy.as_ref())
            .filter(|_| !busy_now.is_empty())
            .map(|net| busy_pass(net, &busy_now));
        let busy_next_values: Vec<f32> = (self.target_busy.as_ref())
            .filter(|_| !busy_next.is_empty())
            .map(|net| {
                busy_pass(net, &busy_next)
                    .output()
                    .row(0)
                    .iter()
                    .copied()
                    .collect()
            })
            .unwrap_or_default();
        let online: Vec<&Mlp> = fleet.actors.iter().map(|a| &a.net).collect();
        let targets: Vec<&Mlp> = self.target_agents.iter().collect();
        let (q_rows, caches) = Self::agent_q(fleet, &online, &rows);
        let (q_next_online, _) = Self::agent_q(fleet, &online, &next_rows);
        let (q_next_target, _) = Self::agent_q(fleet, &targets, &next_rows);
        let mut q = DMatrix::zeros(n, b);
        let mut q_next = DMatrix::zeros(n, b);
        let (mut r, mut r_next) = (0, 0);
        for (c, tr) in minibatch.iter().enumerate() {
            for (part, _) in tr.now.each().filter(chose) {
                q[(part.agent, c)] = q_rows[r][part.action];
                r += 1;
            }
            for (part, _) in tr.next.each().filter(chose) {
                let best = greedy(&q_next_online[r_next], part.mask);
                q_next[(part.agent, c)] = q_next_target[r_next][best];
                r_next += 1;
            }
        }
        if let Some(cache) = &busy_cache {
            for (k, &(c, part, _)) in busy_now.iter().enumerate() {
                q[(part.agent, c)] = cache.output()[(0, k)];
            }
        }
        for (&(c, part, _), &v) in busy_next.iter().zip(&busy_next_values) {
            q_next[(part.agent, c)] = v;
        }
        let (q_tot, cache) = Self::mix(self.mixer.as_ref(), q, &states);
        let (q_tot_next, _) = Self::mix(self.target_mixer.as_ref(), q_next, &next_states);
        // L = mean over transitions of (Q_tot - y)^2 / 2.
        let mut loss = 0.0;
        let d_y: Vec<f32> = (0..b)
            .map(|c| {
                let tr = &minibatch[c];
                let y = tr.reward * reward_scale + tr.discount * q_tot_next[c] as f64;
                let err = q_tot[c] as f64 - y;
                loss += 0.5 * err * err / b as f64;
                (err / b as f64) as f32
            })
            .collect();
        if !loss.is_finite() {
            return Err(CreditError::NonFinite {
                what: "TD loss".into(),
            });
        }
        let mut mixer_grads = match &self.mixer {
            Some(m) => m.nets().map(|net| vec![0.0; net.params.len()]),
            None => Default::default(),
        };
        let d_q = match (&self.mixer, &cache) {
            (Some(m), Some(cache)) => m.backward(cache, &d_y, &mut mixer_grads),
            _ => DMatrix::from_fn(n, b, |_, c| d_y[c]),
        };
        // Through each chooser's Q of its action into its net.
        let mut d_rows = vec![(0usize, 0.0f32); rows.len()];
        let mut r = 0;
        for (c, tr) in minibatch.iter().enumerate() {
            for (part, _) in tr.now.each().filter(chose) {
                d_rows[r] = (part.action, d_q[(part.agent, c)]);
                r += 1;
            }
        }
        // And through each busy robot's B into B's net.
        let mut busy_grads = self.busy.as_ref().map(|b| vec![0.0; b.params.len()]);
        if let (Some(net), Some(cache), Some(g)) = (&self.busy, &busy_cache, &mut busy_grads) {
            let d = DMatrix::from_fn(1, busy_now.len(), |_, k| {
                let (c, part, _) = busy_now[k];
                d_q[(part.agent, c)]
            });
            net.backward(cache, d, g);
        }
        let mut agent_grads: Vec<Vec<f32>> = fleet
            .actors
            .iter()
            .map(|a| vec![0.0; a.net.params.len()])
            .collect();
        for (k, cache) in caches.iter().enumerate() {
            let Some((cache, mine)) = cache else { continue };
            let mut d = DMatrix::zeros(fleet.n_actions, mine.len());
            for (c, &row) in mine.iter().enumerate() {
                let (action, g) = d_rows[row];
                d[(action, c)] = g;
            }
            fleet.actors[k].net.backward(cache, d, &mut agent_grads[k]);
        }
        // One norm over every parameter, as EPyMARL clips (agents and mixer together).
        let norm = agent_grads
            .iter()
            .chain(mixer_grads.iter())
            .chain(busy_grads.iter())
            .flatten()
            .map(|g| g * g)
            .sum::<f32>()
            .sqrt();
        if !norm.is_finite() {
            return Err(CreditError::NonFinite {
                what: "TD gradient".into(),
            });
        }
        let shrink = if norm > self.grad_clip {
            self.grad_clip / norm
        } else {
            1.0
        };
        for ((actor, adam), grad) in fleet
            .actors
            .iter_mut()
            .zip(&mut self.agent_adam)
            .zip(&mut agent_grads)
        {
            grad.iter_mut().for_each(|g| *g *= shrink);
            adam.step(&mut actor.net.params, grad);
        }
        if let (Some(net), Some(adam), Some(grad)) =
            (&mut self.busy, &mut self.busy_adam, &mut busy_grads)
        {
            grad.iter_mut().for_each(|g| *g *= shrink);
            adam.step(&mut net.params, grad);
        }
        if let Some(m) = &mut self.mixer {
            for ((net, adam), grad) in m
                .nets_mut()
                .into_iter()
                .zip(&mut self.mixer_adam)
                .zip(&mut mixer_grads)
            {
                grad.iter_mut().for_each(|g| *g *= shrink);
                adam.step(&mut net.params, grad);
            }
        }
        Ok(loss)
    }
}

impl<E: MultiAgentEnv> CreditModule<E> for ValueDecomposition {
    fn kind(&self) -> CreditKind {
        match self.mixer {
            Some(_) => CreditKind::Qmix,
            None => CreditKind::Vdn,
        }
    }

    fn policy_head(&self, episodes: Option<usize>) -> Option<PolicyHead> {
        let epsilon = episodes.map_or(0.0, |k| self.q.epsilon(k)) as f32;
        Some(PolicyHead::Greedy { epsilon })
    }

    fn learn_actors(
        &mut self,
        fleet: &mut ActorFleet,
        batch: &Batch<E>,
        gamma: f64,
        update: usize,
    ) -> Option<Result<f64, CreditError>> {
        for e in 0..batch.episodes.len() {
            // VDN's sum runs over every robot, QMIX's mix over the choosers.
            let everyone = self.mixer.is_none();
            let c = self.continue_action;
            self.replay
                .push_back(Self::transitions(batch, e, gamma, everyone, c));
        }
        while self.replay.len() > self.q.replay_episodes {
            self.replay.pop_front();
        }
        for ep in &batch.episodes {
            self.reward_sq += ep.rewards.iter().map(|r| r * r).sum::<f64>();
            self.reward_count += ep.rewards.len() as u64;
        }
        let reward_rms = (self.reward_sq / self.reward_count.max(1) as f64).sqrt();
        let reward_scale = if reward_rms > 1e-8 {
            1.0 / reward_rms
        } else {
            1.0
        };
        if self.agent_adam.is_empty() {
            self.agent_adam = fleet
                .actors
                .iter()
                .map(|a| Adam::new(a.net.params.len(), self.lr))
                .collect();
        }
        if self.updates.is_multiple_of(self.q.target_period) || self.target_agents.is_empty() {
            self.target_agents = fleet.actors.iter().map(|a| a.net.clone()).collect();
            self.target_mixer = self.mixer.clone();
            self.target_busy = self.busy.clone();
        }
        // Out of `self` while the steps borrow it mutably.
        let replay = std::mem::take(&mut self.replay);
        let all: Vec<Transition> = replay.iter().flat_map(|ep| ep.transitions()).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(
            self.seed ^ (update as u64).wrapping_mul(0x2545_F491_4F6C_DD1D),
        );
        let before = fleet.clone();
        let mut total = 0.0;
        let mut failed = None;
        let steps = if all.is_empty() { 0 } else { self.steps };
        for _ in 0..steps {
            // Uniform over the replay's transitions, with replacement.
            let minibatch: Vec<Transition> = (0..MINIBATCH.min(all.len()))
                .map(|_| all[rng.random_range(0..all.len())])
                .collect();
            match self.step(fleet, &minibatch, reward_scale) {
                Ok(loss) => total += loss,
                Err(e) => {
                    failed = Some(e);
                    break;
                }
            }
        }
        drop(all);
        self.replay = replay;
        if let Some(e) = failed {
            *fleet = before;
            return Some(Err(e));
        }
        if fleet
            .actors
            .iter()
            .any(|a| a.net.params.iter().any(|p| !p.is_finite()))
        {
            *fleet = before;
            return Some(Err(CreditError::NonFinite {
                what: "Q network weights".into(),
            }));
        }
        self.updates += 1;
        Some(Ok(total / steps.max(1) as f64))
    }

    /// A_i = Q_tot(s, u) - sum_a pi_i(a) Q_tot(s, (u_-i, a)), from the fleet's nets and the
    /// mixer as they are (nothing is fitted here).
    fn advantages(
        &mut self,
        batch: &Batch<E>,
        ctx: &CreditContext,
    ) -> Result<Advantages, CreditError> {
        let n = batch.n_agents;
        let fleet = ctx.fleet;
        let online: Vec<&Mlp> = fleet.actors.iter().map(|a| &a.net).collect();
        let mut out = Vec::with_capacity(batch.episodes.len());
        for (e, ep) in batch.episodes.iter().enumerate() {
            let mut adv = vec![0.0f32; ep.len * n];
            for t in 0..ep.len {
                let choosers: Vec<usize> = (0..n)
                    .filter(|&i| batch.mask(e, t, i).is_choice())
                    .collect();
                if choosers.is_empty() {
                    continue;
                }
                let rows: Vec<(usize, &[f32])> =
                    choosers.iter().map(|&i| (i, batch.obs(e, t, i))).collect();
                let (q_rows, _) = Self::agent_q(fleet, &online, &rows);
                let mut taken = DMatrix::zeros(n, 1);
                for (k, &i) in choosers.iter().enumerate() {
                    taken[(i, 0)] = q_rows[k][batch.action(e, t, i)];
                }
                // Column 0: the joint action taken; then one column per (chooser, action).
                let mut columns = vec![taken.clone()];
                let mut index = Vec::new();
                for (k, &i) in choosers.iter().enumerate() {
                    for a in batch.mask(e, t, i).iter() {
                        let mut col = taken.clone();
                        col[(i, 0)] = q_rows[k][a];
                        columns.push(col);
                        index.push((i, a));
                    }
                }
                let q = DMatrix::from_fn(n, columns.len(), |r, c| columns[c][(r, 0)]);
                let s = batch.state(e, t);
                let states = DMatrix::from_fn(s.len(), columns.len(), |r, _| s[r]);
                let (q_tot, _) = Self::mix(self.mixer.as_ref(), q, &states);
                for (c, &(i, a)) in index.iter().enumerate() {
                    let pi = batch.probs(e, t, i)[a];
                    adv[t * n + i] -= pi * q_tot[c + 1];
                }
                for &i in &choosers {
                    adv[t * n + i] += q_tot[0];
                }
            }
            if adv.iter().any(|a| !a.is_finite()) {
                return Err(CreditError::NonFinite {
                    what: "value-decomposition advantage".into(),
                });
            }
            out.push(adv);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effort::EffortGame;

    #[test]
    fn vdns_q_tot_is_the_choosers_q_plus_the_busy_robots_value_of_their_task() {
        let game = EffortGame::new(vec![1.0; 3], 0.0, 0.0);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut fleet = ActorFleet::new(&game, 0, false, "test", 3);
        for actor in &mut fleet.actors {
            actor
                .net
                .params
                .iter_mut()
                .for_each(|p| *p = rng.random_range(-1.0..1.0));
        }
        let settings = CriticSettings {
            hidden: 4,
            steps: crate::credit::critic::CRITIC_STEPS,
            heads: crate::scenario::CriticHeads::Shared,
            lr: 1e-3,
            grad_clip: 10.0,
            value_clip: 0.2,
            q: QSettings::default(),
            seed: 5,
        };
        let mut vdn = ValueDecomposition::new(&game, settings, false);
        let busy = vdn.busy.as_mut().expect("VDN has B");
        busy.params
            .iter_mut()
            .for_each(|p| *p = rng.random_range(-1.0..1.0));
        let d = game.obs_dim();
        let both = ActionMask::only(0).with(1);
        let part = |agent: usize, mask, action, under_way| Part {
            agent,
            mask,
            action,
            under_way,
        };
        let obs = |agent: usize| vec![0.2 + 0.3 * agent as f32; d];
        // Robots 0 and 1 choose; robot 2 is busy with the macro-action 1 it chose before.
        let now = Point {
            state: vec![0.0; game.state_dim()],
            parts: vec![
                part(0, both, 1, None),
                part(1, both, 0, Some(1)),
                part(2, ActionMask::only(0), 0, Some(1)),
            ],
            obs: (0..3).flat_map(obs).collect(),
            obs_dim: d,
        };
        let q = |i: usize, a: usize| {
            let mut out = Vec::new();
            fleet.actors[i].net.forward_one(&obs(i), &mut out);
            out[a] as f64
        };
        let mut b = Vec::new();
        let busy = vdn.busy.as_ref().unwrap();
        let input: Vec<f32> = (0..d + game.n_actions())
            .map(|r| busy_feature(&obs(2), &now.parts[2], r))
            .collect();
        busy.forward_one(&input, &mut b);
        let q_tot = q(0, 1) + q(1, 0) + b[0] as f64;
        let end = Point {
            state: vec![0.0; game.state_dim()],
            parts: Vec::new(),
            obs: Vec::new(),
            obs_dim: d,
        };
        let tr = Transition {
            now: &now,
            next: &end,
            reward: 2.0,
            discount: 0.0,
        };
        // The step's loss is taken before its update: (Q_tot - y)^2 / 2 with y = R.
        let loss = vdn.step(&mut fleet, &[tr], 1.0).unwrap();
        assert!(
            (loss - 0.5 * (q_tot - 2.0).powi(2)).abs() < 1e-5,
            "loss {loss}, Q_tot {q_tot}"
        );
        // And the step moves Q_tot towards the target.
        let before = (q_tot - 2.0).abs();
        let again = vdn.step(&mut fleet, &[tr], 1.0).unwrap();
        assert!((2.0 * again).sqrt() < before, "{again} vs {before}");
    }

    #[test]
    fn the_qmix_mixer_is_monotonic_in_every_robots_q_and_its_gradient_is_right() {
        let (n, s) = (4, 6);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for seed in 0..5 {
            let mixer = Mixer::new(n, s, 8, 16, seed);
            let states = DMatrix::from_fn(s, 20, |_, _| rng.random_range(-1.0..1.0f32));
            let q = DMatrix::from_fn(n, 20, |_, _| rng.random_range(-3.0..3.0f32));
            let grad = mixer.gradient_in_q(q.clone(), &states);
            assert!(grad.iter().all(|&g| g >= 0.0), "a negative dQ_tot/dQ_i");
            // The backward pass against finite differences, and Q_tot never falls when a
            // robot's Q rises.
            let (y, _) = mixer.forward(q.clone(), &states);
            for i in 0..n {
                let mut up = q.clone();
                up.row_mut(i).add_scalar_mut(1e-2);
                let (y_up, _) = mixer.forward(up, &states);
                for c in 0..20 {
                    let fd = (y_up[c] - y[c]) / 1e-2;
                    assert!(y_up[c] >= y[c] - 1e-5, "Q_tot fell");
                    assert!(
                        (fd - grad[(i, c)]).abs() < 2e-2 * (1.0 + fd.abs()),
                        "{fd} vs {}",
                        grad[(i, c)]
                    );
                }
            }
        }
    }
}
