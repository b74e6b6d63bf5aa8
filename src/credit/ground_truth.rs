//! Ground-truth credit at one decision, by re-simulation with common random numbers.
//!
//! At decision t let C_t be the robots with a real choice (busy robots continue in every
//! branch). A branch clones the world at t, applies a joint action u', then runs every robot's
//! current policy with the same dice (the same order stream, the same uniforms) for H
//! decisions, and returns the discounted team return G(u'). For robot i in C_t:
//!
//!   difference   D_i  = G(u) - G(u with u_i -> Park)
//!   aristocrat   AU_i = G(u) - sum_a pi_i(a | tau_i) G(u with u_i -> a)
//!                       (over i's available actions, pi renormalised over them)
//!   Shapley      phi_i = sum_{S in C_t \ {i}} |S|! (k - |S| - 1)! / k! [v(S + i) - v(S)]
//!                v(S) = G(robots in S take their chosen actions, the rest of C_t Park),
//!                k = |C_t|
//!
//! AU is the quantity COMA's learned baseline estimates; D is Wolpert and Tumer's
//! wonderful-life utility. Shapley is exact (2^k branches, [`EXACT_SHAPLEY_MAX`] choosers at
//! most) or estimated from [`SHAPLEY_ORDERINGS`] random orderings of C_t. Every branch's
//! return is memoised by its joint action, so a robot that chose Park costs nothing and the
//! actual branch is simulated at most once (or read from the recorded rewards, see
//! [`Branches::with_actual`]).

use super::{Advantages, CreditContext, CreditError, Simulated};
use crate::env::{ActionMask, MultiAgentEnv};
use crate::policy::{ActorFleet, FleetPolicy};
use crate::rollout::{Batch, DiscountedReturn, Rollout};
use crate::scenario::CounterfactualScope;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};

/// Shapley credit is exact up to this many choosers at one decision (2^8 = 256 branches),
/// and estimated from random orderings above it.
pub const EXACT_SHAPLEY_MAX: usize = 8;
/// Orderings of the choosers sampled when Shapley credit is not exact.
pub const SHAPLEY_ORDERINGS: usize = 64;

/// The ground truths [`Branches`] computes: the difference reward, the aristocrat utility and
/// Shapley credit. The re-simulating credit modules, the `fidelity` job and the Python
/// package all name them by this.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Truth {
    /// The difference reward D_i: the team return minus that of the branch where robot i parks
    /// instead.
    Difference,
    /// The aristocrat utility AU_i: the team return minus its expectation over robot i's own
    /// policy.
    Aristocrat,
    /// Shapley credit phi_i over the robots with a choice, exact or from sampled orderings.
    Shapley,
}

impl Truth {
    /// Every truth: difference, aristocrat, Shapley, in the order reports and arrays use.
    pub const ALL: [Truth; 3] = [Truth::Difference, Truth::Aristocrat, Truth::Shapley];

    /// The truth's name in files, flags and reports (`difference`, `aristocrat`, `shapley`).
    pub fn name(self) -> &'static str {
        match self {
            Truth::Difference => "difference",
            Truth::Aristocrat => "aristocrat",
            Truth::Shapley => "shapley",
        }
    }

    /// What the credit is called in errors.
    pub fn what(self) -> &'static str {
        match self {
            Truth::Difference => "difference reward",
            Truth::Aristocrat => "aristocrat utility",
            Truth::Shapley => "Shapley credit",
        }
    }
}

impl std::fmt::Display for Truth {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

impl std::str::FromStr for Truth {
    type Err = String;

    fn from_str(s: &str) -> Result<Truth, String> {
        Truth::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| format!("truth '{s}': one of difference, aristocrat, shapley"))
    }
}

/// One decision of a recorded episode: the world before the joint action, and the action.
pub struct DecisionPoint<'a, E> {
    /// The environment before the decision's actions (a snapshot).
    pub env: &'a E,
    /// The decision's index in its episode.
    pub step: u32,
    /// The episode's dice.
    pub sample_seed: u64,
    /// The joint action taken, one per agent.
    pub actions: &'a [usize],
    /// Every agent's available actions.
    pub masks: &'a [ActionMask],
    /// `n_agents x n_actions`: every agent's pi at the decision.
    pub probs: &'a [f32],
}

impl<E> Clone for DecisionPoint<'_, E> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<E> Copy for DecisionPoint<'_, E> {}

impl<'a, E: MultiAgentEnv> DecisionPoint<'a, E> {
    /// Decision `t` of episode `e` of `batch`, recorded with its snapshots (`None` where the
    /// decision kept none: no robot chose there, or the batch kept no snapshots).
    pub fn of(batch: &'a Batch<E>, e: usize, t: usize) -> Option<Self> {
        let (n, a) = (batch.n_agents, batch.n_actions);
        let ep = &batch.episodes[e];
        Some(DecisionPoint {
            env: ep.snapshots.get(t)?.as_ref()?,
            step: t as u32,
            sample_seed: ep.sample_seed,
            actions: &ep.actions[t * n..(t + 1) * n],
            masks: &ep.masks[t * n..(t + 1) * n],
            probs: &ep.probs[t * n * a..(t + 1) * n * a],
        })
    }
}

impl<E> DecisionPoint<'_, E> {
    /// The robots with a real choice, C_t, in increasing id.
    pub fn choosers(&self) -> Vec<usize> {
        (0..self.masks.len())
            .filter(|&i| self.masks[i].is_choice())
            .collect()
    }
}

/// The discounted return sum_k gamma^k r_{t+k} of a recorded episode's rewards from decision
/// `t`, over `horizon` decisions (`None`: to the episode's end).
pub fn recorded_return(rewards: &[f64], t: usize, horizon: Option<usize>, gamma: f64) -> f64 {
    let end = horizon.map_or(rewards.len(), |h| t.saturating_add(h).min(rewards.len()));
    rewards[t..end]
        .iter()
        .enumerate()
        .map(|(k, r)| gamma.powi(k as i32) * r)
        .sum()
}

/// Exact Shapley values of a k-player game from the values `v[S]` of all 2^k coalitions (bit
/// i of S: player i is in): phi_i = sum_{S not containing i} |S|! (k-|S|-1)! / k!
/// [v(S + i) - v(S)].
pub fn shapley_of_values(k: usize, v: &[f64]) -> Vec<f64> {
    assert_eq!(v.len(), 1 << k, "a value for every coalition");
    let factorial = |m: usize| (1..=m).map(|x| x as f64).product::<f64>();
    let weight: Vec<f64> = (0..k)
        .map(|s| factorial(s) * factorial(k - s - 1) / factorial(k))
        .collect();
    (0..k)
        .map(|bit| {
            (0..1usize << k)
                .filter(|s| s & (1 << bit) == 0)
                .map(|s| weight[s.count_ones() as usize] * (v[s | 1 << bit] - v[s]))
                .sum()
        })
        .collect()
}

/// The counterfactual branches of one decision, memoised by joint action.
pub struct Branches<'a, E: MultiAgentEnv> {
    point: DecisionPoint<'a, E>,
    policy: &'a dyn FleetPolicy<E>,
    horizon: Option<usize>,
    gamma: f64,
    values: HashMap<Vec<usize>, f64>,
    /// The neighbourhood every branch is restricted to ([`Branches::within`]).
    neighbourhood: Option<usize>,
    /// Once set, branches not yet simulated are not simulated (a caller gave up: an error, an
    /// interrupt); their values are then meaningless.
    stop: Option<&'a AtomicBool>,
    /// Branches simulated so far.
    pub simulated: usize,
    /// Decisions those branches ran.
    pub simulated_decisions: usize,
}

impl<'a, E: MultiAgentEnv> Branches<'a, E> {
    /// Branches of `point` continued by `policy` for `horizon` decisions (`None`: to the
    /// episode's end), discounted by `gamma`.
    pub fn new(
        point: DecisionPoint<'a, E>,
        policy: &'a dyn FleetPolicy<E>,
        horizon: Option<usize>,
        gamma: f64,
    ) -> Self {
        Self {
            point,
            policy,
            horizon,
            gamma,
            values: HashMap::new(),
            neighbourhood: None,
            stop: None,
            simulated: 0,
            simulated_decisions: 0,
        }
    }

    /// The actual branch's return is `g` (read from the recorded rewards, see
    /// [`recorded_return`]): a policy that is a pure function of (state, dice) would replay
    /// them exactly, so it is not simulated again.
    pub fn with_actual(mut self, g: f64) -> Self {
        assert!(
            self.neighbourhood.is_none(),
            "a recorded return is the whole world's, not a neighbourhood's"
        );
        self.values.insert(self.point.actions.to_vec(), g);
        self
    }

    /// Restricts the branches to neighbourhood `n` ([`MultiAgentEnv::keep_neighbourhood`]):
    /// every branch, the actual one included, re-simulates only the agents of `n`, and the
    /// choosers credited are theirs. With one neighbourhood, the same as unrestricted.
    pub fn within(mut self, n: usize) -> Self {
        if self.point.env.neighbourhoods() > 1 {
            self.neighbourhood = Some(n);
            // A recorded actual return is the whole world's.
            self.values.clear();
        }
        self
    }

    /// The robots credited: those of [`DecisionPoint::choosers`] in the neighbourhood the
    /// branches are restricted to, if any.
    pub fn choosers(&self) -> Vec<usize> {
        let mut choosers = self.point.choosers();
        if let Some(n) = self.neighbourhood {
            choosers.retain(|&i| self.point.env.neighbourhood(i) == n);
        }
        choosers
    }

    /// Simulates no further branch once `stop` is set: [`Branches::value`] then returns 0
    /// for a branch it has not simulated yet, and whatever the caller computes is to be
    /// discarded.
    pub fn stop_when(mut self, stop: &'a AtomicBool) -> Self {
        self.stop = Some(stop);
        self
    }

    /// The decision the branches start from.
    pub fn point(&self) -> &DecisionPoint<'a, E> {
        &self.point
    }

    /// G(joint): the branch's discounted team return.
    pub fn value(&mut self, joint: &[usize]) -> f64 {
        if let Some(&g) = self.values.get(joint) {
            return g;
        }
        if self.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
            return 0.0;
        }
        let mut branch = self.point.env.clone();
        let restricted: Vec<usize>;
        let first = match self.neighbourhood {
            None => joint,
            Some(n) => {
                branch.keep_neighbourhood(n);
                // The agents taken out have only their no-choice action left.
                restricted = (joint.iter().enumerate())
                    .map(|(j, &a)| match branch.neighbourhood(j) == n {
                        true => a,
                        false => (branch.available_actions(j).iter().next())
                            .expect("a mask is never empty"),
                    })
                    .collect();
                &restricted
            }
        };
        let mut g = DiscountedReturn::new(self.gamma);
        let mut rollout = Rollout::new(self.policy, self.point.sample_seed)
            .from_step(self.point.step)
            .first_actions(first);
        if let Some(h) = self.horizon {
            rollout = rollout.horizon(h);
        }
        self.simulated_decisions += rollout.run(&mut branch, &mut g);
        self.simulated += 1;
        self.values.insert(joint.to_vec(), g.total);
        g.total
    }

    /// G(u): the actual joint action's return.
    pub fn actual(&mut self) -> f64 {
        self.value(self.point.actions)
    }

    /// The joint action with robot `i`'s action replaced by `action`.
    pub fn replaced(&self, i: usize, action: usize) -> Vec<usize> {
        let mut joint = self.point.actions.to_vec();
        joint[i] = action;
        joint
    }

    /// D_i = G(u) - G(u with u_i -> Park); exactly 0 where robot i parked.
    pub fn difference(&mut self, i: usize) -> f64 {
        let noop = self.point.env.noop_action();
        let parked = self.replaced(i, noop);
        self.actual() - self.value(&parked)
    }

    /// AU_i = G(u) - sum_a pi_i(a) G(u with u_i -> a), pi renormalised over i's mask.
    pub fn aristocrat(&mut self, i: usize) -> f64 {
        let mask = self.point.masks[i];
        let n_actions = self.point.probs.len() / self.point.masks.len();
        let pi = &self.point.probs[i * n_actions..(i + 1) * n_actions];
        let total: f64 = mask.iter().map(|a| pi[a] as f64).sum();
        let mut baseline = 0.0;
        for a in mask.iter() {
            let joint = self.replaced(i, a);
            baseline += pi[a] as f64 / total * self.value(&joint);
        }
        self.actual() - baseline
    }

    /// Every chooser's credit under `truth`, as (robot, credit) pairs in the order of
    /// [`DecisionPoint::choosers`]; `seed` draws the orderings of sampled Shapley credit.
    pub fn credit(&mut self, truth: Truth, seed: u64) -> Vec<(usize, f64)> {
        let choosers = self.choosers();
        match truth {
            Truth::Difference => choosers
                .into_iter()
                .map(|i| (i, self.difference(i)))
                .collect(),
            Truth::Aristocrat => choosers
                .into_iter()
                .map(|i| (i, self.aristocrat(i)))
                .collect(),
            Truth::Shapley => {
                let phi = self.shapley(seed);
                choosers.into_iter().zip(phi).collect()
            }
        }
    }

    /// The joint action of the coalition `members` (a bit per chooser, in the order of
    /// `choosers`): members take their chosen actions, the other choosers Park.
    fn coalition(&self, choosers: &[usize], members: u64) -> Vec<usize> {
        let noop = self.point.env.noop_action();
        let mut joint = self.point.actions.to_vec();
        for (bit, &i) in choosers.iter().enumerate() {
            if members & (1 << bit) == 0 {
                joint[i] = noop;
            }
        }
        joint
    }

    /// v(S) for the coalition `members` of `choosers`.
    fn coalition_value(&mut self, choosers: &[usize], members: u64) -> f64 {
        let joint = self.coalition(choosers, members);
        self.value(&joint)
    }

    /// Every chooser's Shapley credit, in the order of [`DecisionPoint::choosers`]: exact up
    /// to [`EXACT_SHAPLEY_MAX`] choosers, else from [`SHAPLEY_ORDERINGS`] orderings drawn
    /// from `seed`.
    pub fn shapley(&mut self, seed: u64) -> Vec<f64> {
        let choosers = self.choosers();
        if choosers.len() <= EXACT_SHAPLEY_MAX {
            self.shapley_exact(&choosers)
        } else {
            self.shapley_sampled(&choosers, SHAPLEY_ORDERINGS, seed)
        }
    }

    /// phi_i = sum_{S not containing i} |S|! (k-|S|-1)! / k! [v(S+i) - v(S)], all 2^k
    /// coalitions.
    pub fn shapley_exact(&mut self, choosers: &[usize]) -> Vec<f64> {
        let k = choosers.len();
        assert!(
            k <= EXACT_SHAPLEY_MAX,
            "exact Shapley credit for {k} choosers"
        );
        let v: Vec<f64> = (0..1u64 << k)
            .map(|s| self.coalition_value(choosers, s))
            .collect();
        shapley_of_values(k, &v)
    }

    /// phi_i estimated as the mean of v(P_i + i) - v(P_i) over `orderings` random orderings
    /// of the choosers, P_i the robots before i (each ordering's credits sum to
    /// v(C_t) - v(empty), so the estimate is efficient too).
    pub fn shapley_sampled(&mut self, choosers: &[usize], orderings: usize, seed: u64) -> Vec<f64> {
        let k = choosers.len();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut order: Vec<usize> = (0..k).collect();
        let mut phi = vec![0.0; k];
        for _ in 0..orderings {
            order.shuffle(&mut rng);
            let mut members = 0u64;
            let mut before = self.coalition_value(choosers, members);
            for &bit in &order {
                members |= 1 << bit;
                let after = self.coalition_value(choosers, members);
                phi[bit] += after - before;
                before = after;
            }
        }
        phi.iter().map(|p| p / orderings.max(1) as f64).collect()
    }
}

/// The decisions of `batch` where some robot chose, and every chooser's credit there under
/// `truth`, computed in parallel over decisions (in batch order, whatever the thread count).
/// The branches are continued by `ctx.fleet` for `ctx.horizon` decisions, the actual return
/// read from the recorded rewards; each decision draws sampled orderings from a seed of its
/// own. Zero where a robot had no choice.
pub fn resimulated_advantages<E: MultiAgentEnv>(
    batch: &Batch<E>,
    ctx: &CreditContext,
    truth: Truth,
) -> Result<(Advantages, Simulated), CreditError> {
    let n = batch.n_agents;
    let decisions: Vec<(usize, usize)> = batch
        .episodes
        .iter()
        .enumerate()
        .flat_map(|(e, ep)| (0..ep.len).map(move |t| (e, t)))
        .filter(|&(e, t)| (0..n).any(|i| batch.mask(e, t, i).is_choice()))
        .collect();
    let results: Vec<(Vec<(usize, f64)>, Simulated)> = decisions
        .par_iter()
        .map(|&(e, t)| {
            let ep = &batch.episodes[e];
            let point = DecisionPoint::of(batch, e, t)
                .expect("snapshots are kept at every decision with a choice");
            let seed = ep.sample_seed ^ (t as u64).wrapping_mul(0xD1B5_4A32_D192_ED03);
            let branches = || Branches::new(point, ctx.fleet, Some(ctx.horizon), ctx.gamma);
            let mut cost = Simulated::default();
            let mut credits = Vec::new();
            let mut run = |mut branches: Branches<E>| {
                credits.extend(branches.credit(truth, seed));
                cost.add(Simulated {
                    branches: branches.simulated as u64,
                    decisions: branches.simulated_decisions as u64,
                });
            };
            match neighbourhoods_of(ctx.scope, &point) {
                // The whole world: the actual return is the recorded one.
                None => run(branches().with_actual(recorded_return(
                    &ep.rewards,
                    t,
                    Some(ctx.horizon),
                    ctx.gamma,
                ))),
                // One set of branches per neighbourhood with a chooser, its actual return
                // re-simulated within it; credits in robot order as in the whole world.
                Some(ns) => {
                    for n in ns {
                        run(branches().within(n));
                    }
                    credits.sort_by_key(|&(i, _)| i);
                }
            }
            (credits, cost)
        })
        .collect();
    let mut advantages: Advantages = batch
        .episodes
        .iter()
        .map(|ep| vec![0.0; ep.len * n])
        .collect();
    let mut total = Simulated::default();
    for (&(e, t), (credits, cost)) in decisions.iter().zip(results) {
        total.add(cost);
        for (i, c) in credits {
            let c = c as f32;
            if !c.is_finite() {
                return Err(CreditError::NonFinite {
                    what: truth.what().into(),
                });
            }
            advantages[e][t * n + i] = c;
        }
    }
    Ok((advantages, total))
}

/// The neighbourhoods of `point`'s choosers, in increasing order, where `scope` restricts
/// branches to them and the environment has more than one; `None`: branches simulate the
/// whole world.
fn neighbourhoods_of<E: MultiAgentEnv>(
    scope: CounterfactualScope,
    point: &DecisionPoint<'_, E>,
) -> Option<Vec<usize>> {
    if scope.is_fleet() || point.env.neighbourhoods() <= 1 {
        return None;
    }
    let mut ns: Vec<usize> = (point.choosers().into_iter())
        .map(|i| point.env.neighbourhood(i))
        .collect();
    ns.sort_unstable();
    ns.dedup();
    Some(ns)
}

/// The discounted team return of the next `horizon` decisions of `branch` from decision
/// `step`, whose first joint action is `first`, with `fleet` acting afterwards: one branch,
/// simulated by hand, without [`Branches`]' memo (the tests check the branches against it).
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{EnvError, Transition};
    use crate::policy::Decision;

    /// A one-step game: agents choose 0 (work), 1 (park) or 2 (other); the team reward is a
    /// function of the set of agents that worked, given as a table.
    #[derive(Clone)]
    struct TableGame {
        n: usize,
        /// Reward for each set of workers (bit i: agent i worked).
        reward_of: Vec<f64>,
        done: bool,
    }

    impl MultiAgentEnv for TableGame {
        type Event = ();
        fn n_agents(&self) -> usize {
            self.n
        }
        fn n_actions(&self) -> usize {
            3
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
            ["work", "park", "other"][a]
        }
        fn reset(&mut self, _: u64) {
            self.done = false;
        }
        fn observe(&self, _: usize, out: &mut [f32]) {
            out[0] = 0.0;
        }
        fn global_state(&self, out: &mut [f32]) {
            out[0] = 0.0;
        }
        fn available_actions(&self, _: usize) -> ActionMask {
            ActionMask::only(0).with(1).with(2)
        }
        fn step(&mut self, actions: &[usize], _: &mut Vec<()>) -> Result<Transition, EnvError> {
            if self.done {
                return Err(EnvError::EpisodeOver);
            }
            let workers = (0..self.n)
                .filter(|&i| actions[i] == 0)
                .fold(0usize, |s, i| s | 1 << i);
            self.done = true;
            Ok(Transition {
                reward: self.reward_of[workers],
                done: true,
            })
        }
        fn is_done(&self) -> bool {
            self.done
        }
    }

    struct Parks;
    impl FleetPolicy<TableGame> for Parks {
        fn name(&self) -> String {
            "parks".into()
        }
        fn act(&self, env: &TableGame, d: &mut Decision) {
            d.actions.extend((0..env.n).map(|_| 1));
        }
    }

    fn with_branches<T>(
        game: &TableGame,
        actions: &[usize],
        probs: &[f32],
        f: impl FnOnce(&mut Branches<TableGame>) -> T,
    ) -> T {
        let masks = vec![game.available_actions(0); game.n];
        let point = DecisionPoint {
            env: game,
            step: 0,
            sample_seed: 0,
            actions,
            masks: &masks,
            probs,
        };
        f(&mut Branches::new(point, &Parks, None, 0.9))
    }

    fn uniform_probs(n: usize) -> Vec<f32> {
        vec![1.0 / 3.0; n * 3]
    }

    #[test]
    fn difference_and_aristocrat_by_hand() {
        // Two agents; reward 1 per worker, "other" is worth nothing.
        let game = TableGame {
            n: 2,
            reward_of: vec![0.0, 1.0, 1.0, 2.0],
            done: false,
        };
        let probs = [0.5, 0.25, 0.25, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0];
        with_branches(&game, &[0, 2], &probs, |b| {
            assert_eq!(b.actual(), 1.0);
            assert_eq!(b.difference(0), 1.0);
            assert_eq!(b.difference(1), 0.0, "'other' is as good as parking");
            // AU_0 = 1 - (0.5 * 1 + 0.25 * 0 + 0.25 * 0) = 0.5
            assert!((b.aristocrat(0) - 0.5).abs() < 1e-7);
            // AU_1 = 1 - (1/3 * 2 + 1/3 * 1 + 1/3 * 1) = -1/3
            assert!((b.aristocrat(1) + 1.0 / 3.0).abs() < 1e-7);
            // [0,2] [1,2] [2,2] for robot 0, [0,0] [0,1] for robot 1 ([0,2] again, memoised).
            assert_eq!(b.simulated, 5);
        });
    }

    #[test]
    fn shapley_is_efficient_symmetric_and_gives_a_dummy_nothing() {
        // Three workers: 0 and 1 are complements (2 together, nothing alone), 2 adds nothing.
        let reward_of: Vec<f64> = (0..8usize)
            .map(|s| if s & 0b011 == 0b011 { 2.0 } else { 0.0 })
            .collect();
        let game = TableGame {
            n: 3,
            reward_of,
            done: false,
        };
        let probs = uniform_probs(3);
        with_branches(&game, &[0, 0, 0], &probs, |b| {
            let phi = b.shapley(0);
            let grand = b.actual();
            let empty = b.value(&[1, 1, 1]);
            assert_eq!(
                phi.iter().sum::<f64>(),
                grand - empty,
                "efficiency, exactly"
            );
            assert_eq!(phi[0], phi[1], "symmetric robots get equal credit");
            assert_eq!(phi[0], 1.0);
            assert_eq!(phi[2], 0.0, "a dummy robot gets nothing");
            // The difference reward gives each complement the whole 2: it is not efficient.
            assert_eq!(b.difference(0) + b.difference(1), 4.0);
        });
    }

    #[test]
    fn sampled_shapley_agrees_with_exact_and_stays_efficient() {
        // Five agents with an asymmetric, non-additive game.
        let reward_of: Vec<f64> = (0..32u32)
            .map(|s| (s.count_ones() as f64).powf(1.5) + if s & 1 == 1 { 0.7 } else { 0.0 })
            .collect();
        let game = TableGame {
            n: 5,
            reward_of,
            done: false,
        };
        let probs = uniform_probs(5);
        with_branches(&game, &[0; 5], &probs, |b| {
            let choosers = b.point().choosers();
            let exact = b.shapley_exact(&choosers);
            let sampled = b.shapley_sampled(&choosers, 4000, 3);
            let total = b.actual() - b.value(&[1; 5]);
            assert!((exact.iter().sum::<f64>() - total).abs() < 1e-12);
            assert!((sampled.iter().sum::<f64>() - total).abs() < 1e-9);
            for (e, s) in exact.iter().zip(&sampled) {
                assert!((e - s).abs() < 0.05, "exact {exact:?}, sampled {sampled:?}");
            }
            assert!(exact[0] > exact[1] + 0.5, "agent 0 is worth more");
        });
    }

    #[test]
    fn a_parked_chooser_costs_no_branch_and_has_zero_credit() {
        let game = TableGame {
            n: 2,
            reward_of: vec![0.0, 1.0, 1.0, 2.0],
            done: false,
        };
        let probs = uniform_probs(2);
        with_branches(&game, &[0, 1], &probs, |b| {
            let phi = b.shapley(0);
            assert_eq!(phi, vec![1.0, 0.0]);
            assert_eq!(b.difference(1), 0.0);
            assert_eq!(b.simulated, 2, "v({{0}}) = G(u) and v({{}}): two branches");
        });
    }
}
