//! The strong reference: a planner that uses the simulator, multiagent rollout policy
//! improvement (Bertsekas, "Multiagent rollout algorithms and reinforcement learning", 2019).
//!
//! At each decision t the base policy proposes a joint action u^0. The robots with a choice,
//! in increasing id, then improve it one at a time: robot i tries each of its available
//! actions a with the earlier robots' improved actions and the later robots' base actions,
//!
//!   Q(a) = G_t(u^{i-1} with u_i -> a),  u^i = u^{i-1} with u_i -> argmax_a Q(a)
//!
//! where G_t(u) is the team return of a branch: a clone of the world at t, stepped with the
//! joint action u, then with the base policy to the episode's end (or `horizon` decisions),
//! discounted by `gamma`. A robot keeps its base action unless another is strictly better.
//! Cost: one branch per available action other than the current one, per robot with a
//! choice, per decision; `sum_i (|A_i| - 1)` branches of up to the episode's remaining
//! length, plus one for u^0 ([`PlanCost`] counts them).
//!
//! **What it sees.** A branch is a clone of the whole world, its order stream included, so the
//! planner evaluates its options against the arrivals the episode will actually draw: it is
//! a clairvoyant reference, not a fleet one could deploy. It is one step of policy
//! improvement over its base, not an optimum, so a learned fleet can beat it. Because every
//! branch runs the same dice as the actual episode (common random numbers) and the base
//! policy is a pure function of state and dice, the base continuing from the next decision
//! replays the branch the planner chose; so with the horizon at the episode's end and
//! `gamma` = 1, the planner's return is at least its base policy's on every seed (the
//! rollout algorithm's cost improvement), which the tests check. A planner over a planner
//! is a second step of improvement, at the square of the cost (not measured here).

use crate::env::{MultiAgentEnv, WarehouseEnv};
use crate::experiment::{HeuristicConfig, Reference};
use crate::policy::{Decision, FleetPolicy, ScriptedKind, ScriptedPolicy};
use crate::rollout::{DiscountedReturn, Rollout};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// What a planner has simulated so far (every decision it planned, all threads).
#[derive(Debug, Default)]
pub struct PlanCost {
    branches: AtomicU64,
    decisions: AtomicU64,
}

impl PlanCost {
    /// Branches simulated.
    pub fn branches(&self) -> u64 {
        self.branches.load(Ordering::Relaxed)
    }

    /// Decisions those branches ran.
    pub fn decisions(&self) -> u64 {
        self.decisions.load(Ordering::Relaxed)
    }
}

/// Multiagent rollout over `base` (see the module's header).
pub struct Planner<P> {
    /// The policy that proposes each joint action and continues every branch.
    pub base: P,
    /// Decisions a branch runs (`None`: to the episode's end).
    pub horizon: Option<usize>,
    /// The branches' discount per decision.
    pub gamma: f64,
    cost: PlanCost,
}

impl<P> Planner<P> {
    /// A planner over `base` whose branches run to the episode's end, undiscounted: the
    /// setting in which it is never worse than `base`.
    pub fn new(base: P) -> Self {
        Self {
            base,
            horizon: None,
            gamma: 1.0,
            cost: PlanCost::default(),
        }
    }

    /// What it has simulated so far.
    pub fn cost(&self) -> &PlanCost {
        &self.cost
    }
}

impl<P> Planner<P> {
    /// G_t(joint): the team return of a branch cloned from `env` at `decision`.
    fn value<E: MultiAgentEnv>(&self, env: &E, decision: &Decision, joint: &[usize]) -> f64
    where
        P: FleetPolicy<E>,
    {
        let mut branch = env.clone();
        let mut g = DiscountedReturn::new(self.gamma);
        let mut rollout = Rollout::new(&self.base, decision.sample_seed)
            .from_step(decision.step)
            .first_actions(joint);
        if let Some(h) = self.horizon {
            rollout = rollout.horizon(h);
        }
        let ran = rollout.run(&mut branch, &mut g);
        self.cost.branches.fetch_add(1, Ordering::Relaxed);
        self.cost.decisions.fetch_add(ran as u64, Ordering::Relaxed);
        g.total
    }
}

impl<E: MultiAgentEnv, P: FleetPolicy<E>> FleetPolicy<E> for Planner<P> {
    /// `planner` over the heuristic, else `planner(BASE)`.
    fn name(&self) -> String {
        match self.base.name().as_str() {
            "heuristic" => "planner".into(),
            base => format!("planner({base})"),
        }
    }

    fn act(&self, env: &E, decision: &mut Decision) {
        self.base.act(env, decision);
        let choosers: Vec<usize> = (0..decision.masks.len())
            .filter(|&i| decision.masks[i].is_choice())
            .collect();
        if choosers.is_empty() {
            return;
        }
        let mut joint = decision.actions.clone();
        let mut best = self.value(env, decision, &joint);
        for &i in &choosers {
            let current = joint[i];
            let options: Vec<usize> = decision.masks[i].iter().filter(|&a| a != current).collect();
            // The options' branches are independent: simulated in parallel, compared in
            // action order, so the choice does not depend on the thread count.
            let values: Vec<f64> = options
                .par_iter()
                .map(|&a| {
                    let mut tried = joint.clone();
                    tried[i] = a;
                    self.value(env, decision, &tried)
                })
                .collect();
            for (&a, &v) in options.iter().zip(&values) {
                if v > best + 1e-9 {
                    (best, joint[i]) = (v, a);
                }
            }
        }
        decision.actions = joint;
    }
}

/// A reference fleet, built.
pub enum ReferencePolicy {
    /// A scripted fleet.
    Scripted(ScriptedPolicy),
    /// The planner over the heuristic.
    Planner(Planner<ScriptedPolicy>),
}

impl ReferencePolicy {
    /// The fleet `kind`, its heuristic set by `heuristic`; the planner plans over the
    /// heuristic, branches to the episode's end, undiscounted.
    pub fn new(kind: Reference, heuristic: &HeuristicConfig) -> ReferencePolicy {
        let scripted = |k| ScriptedPolicy::new(k, heuristic);
        match kind {
            Reference::Random => ReferencePolicy::Scripted(scripted(ScriptedKind::Random)),
            Reference::AlwaysPick => ReferencePolicy::Scripted(scripted(ScriptedKind::AlwaysPick)),
            Reference::PickOrPark => ReferencePolicy::Scripted(scripted(ScriptedKind::PickOrPark)),
            Reference::Heuristic => ReferencePolicy::Scripted(scripted(ScriptedKind::Heuristic)),
            Reference::Planner => {
                ReferencePolicy::Planner(Planner::new(scripted(ScriptedKind::Heuristic)))
            }
        }
    }

    /// The fleet as a policy.
    pub fn as_policy(&self) -> &dyn FleetPolicy<WarehouseEnv> {
        match self {
            ReferencePolicy::Scripted(p) => p,
            ReferencePolicy::Planner(p) => p,
        }
    }

    /// What the planner simulated (`None` for a scripted fleet).
    pub fn cost(&self) -> Option<&PlanCost> {
        match self {
            ReferencePolicy::Scripted(_) => None,
            ReferencePolicy::Planner(p) => Some(p.cost()),
        }
    }
}
