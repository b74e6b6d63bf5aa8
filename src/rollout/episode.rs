//! The one episode loop. Evaluation episodes, training batches, counterfactual branches and
//! recordings all run through [`Rollout::run`]; what each of them keeps is an [`Observer`].

use crate::env::{MultiAgentEnv, Transition};
use crate::policy::{Decision, FleetPolicy};

/// What a caller of the episode loop wants to see of an episode. Every hook defaults to
/// nothing.
pub trait Observer<E: MultiAgentEnv> {
    /// Whether the policy should also write its probabilities and observations into
    /// [`Decision::detail`] (a training batch records them).
    fn wants_detail(&self) -> bool {
        false
    }
    /// Before each decision: the masks are read, no action is chosen yet.
    fn before_decision(&mut self, _env: &E, _decision: &Decision) {}
    /// After each physics tick of a step (once per step for environments without ticks).
    fn after_tick(&mut self, _env: &E) {}
    /// After each step: the joint action taken, its team reward and the step's events.
    fn after_step(
        &mut self,
        _env: &E,
        _decision: &Decision,
        _transition: &Transition,
        _events: &[E::Event],
    ) {
    }
}

/// Sees nothing.
impl<E: MultiAgentEnv> Observer<E> for () {}

impl<E: MultiAgentEnv, O: Observer<E> + ?Sized> Observer<E> for &mut O {
    fn wants_detail(&self) -> bool {
        (**self).wants_detail()
    }
    fn before_decision(&mut self, env: &E, decision: &Decision) {
        (**self).before_decision(env, decision)
    }
    fn after_tick(&mut self, env: &E) {
        (**self).after_tick(env)
    }
    fn after_step(&mut self, env: &E, d: &Decision, t: &Transition, events: &[E::Event]) {
        (**self).after_step(env, d, t, events)
    }
}

/// An observer that may be absent (watching only when asked, e.g. for a recording).
impl<E: MultiAgentEnv, O: Observer<E>> Observer<E> for Option<O> {
    fn wants_detail(&self) -> bool {
        self.as_ref().is_some_and(|o| o.wants_detail())
    }
    fn before_decision(&mut self, env: &E, decision: &Decision) {
        if let Some(o) = self {
            o.before_decision(env, decision)
        }
    }
    fn after_tick(&mut self, env: &E) {
        if let Some(o) = self {
            o.after_tick(env)
        }
    }
    fn after_step(&mut self, env: &E, d: &Decision, t: &Transition, events: &[E::Event]) {
        if let Some(o) = self {
            o.after_step(env, d, t, events)
        }
    }
}

/// Two observers of one episode, called in order.
impl<E: MultiAgentEnv, A: Observer<E>, B: Observer<E>> Observer<E> for (A, B) {
    fn wants_detail(&self) -> bool {
        self.0.wants_detail() || self.1.wants_detail()
    }
    fn before_decision(&mut self, env: &E, decision: &Decision) {
        self.0.before_decision(env, decision);
        self.1.before_decision(env, decision);
    }
    fn after_tick(&mut self, env: &E) {
        self.0.after_tick(env);
        self.1.after_tick(env);
    }
    fn after_step(&mut self, env: &E, d: &Decision, t: &Transition, events: &[E::Event]) {
        self.0.after_step(env, d, t, events);
        self.1.after_step(env, d, t, events);
    }
}

/// The discounted team return of the steps it sees: sum_k gamma^k r_k.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscountedReturn {
    /// Discount factor per step.
    pub gamma: f64,
    /// The discounted return so far.
    pub total: f64,
    discount: f64,
}

impl DiscountedReturn {
    /// A return of zero, discounting by `gamma` per step.
    pub fn new(gamma: f64) -> Self {
        Self {
            gamma,
            total: 0.0,
            discount: 1.0,
        }
    }
}

impl<E: MultiAgentEnv> Observer<E> for DiscountedReturn {
    fn after_step(&mut self, _: &E, _: &Decision, t: &Transition, _: &[E::Event]) {
        self.total += self.discount * t.reward;
        self.discount *= self.gamma;
    }
}

/// One run of the episode loop: who acts, from which decision, for how long.
pub struct Rollout<'a, E: MultiAgentEnv> {
    policy: &'a dyn FleetPolicy<E>,
    sample_seed: u64,
    start_step: u32,
    horizon: Option<usize>,
    first_actions: Option<&'a [usize]>,
}

impl<'a, E: MultiAgentEnv> Rollout<'a, E> {
    /// `policy` acts at every decision, drawing the dice of `sample_seed`.
    pub fn new(policy: &'a dyn FleetPolicy<E>, sample_seed: u64) -> Self {
        Self {
            policy,
            sample_seed,
            start_step: 0,
            horizon: None,
            first_actions: None,
        }
    }

    /// The environment is at decision `step` of its episode (a branch of a cloned state).
    pub fn from_step(mut self, step: u32) -> Self {
        self.start_step = step;
        self
    }

    /// Stop after `decisions` decisions (or at the episode's end, whichever comes first).
    pub fn horizon(mut self, decisions: usize) -> Self {
        self.horizon = Some(decisions);
        self
    }

    /// The first decision's joint action is `actions` instead of the policy's (a
    /// counterfactual); no policy detail is written for it.
    pub fn first_actions(mut self, actions: &'a [usize]) -> Self {
        self.first_actions = Some(actions);
        self
    }

    /// Runs `env` to the end of its episode or the horizon; returns the decisions taken.
    pub fn run(&self, env: &mut E, observer: &mut impl Observer<E>) -> usize {
        let mut decision = Decision::new(env, self.sample_seed, observer.wants_detail());
        let mut events = Vec::new();
        let mut taken = 0usize;
        while !env.is_done() && self.horizon.is_none_or(|h| taken < h) {
            decision.begin(env, self.start_step + taken as u32);
            observer.before_decision(env, &decision);
            match self.first_actions.filter(|_| taken == 0) {
                Some(first) => decision.actions.extend_from_slice(first),
                None => self.policy.act(env, &mut decision),
            }
            events.clear();
            let transition = env
                .step_with(&decision.actions, &mut events, |e| observer.after_tick(e))
                .expect("policies choose only available actions");
            observer.after_step(env, &decision, &transition, &events);
            taken += 1;
        }
        taken
    }
}
