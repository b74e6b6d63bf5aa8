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
//! that was not the no-op. The branches are [`super::ground_truth::Branches`], the same ones
//! the ground truths and the `fidelity` command use.

use super::ground_truth::resimulated_advantages;
use super::{Advantages, CreditContext, CreditError, CreditKind, CreditModule, Simulated};
use crate::env::MultiAgentEnv;
use crate::policy::ActorFleet;
use crate::rollout::{Batch, DiscountedReturn, Rollout};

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

#[derive(Default)]
pub struct Difference {
    simulated: Simulated,
}

impl<E: MultiAgentEnv> CreditModule<E> for Difference {
    fn kind(&self) -> CreditKind {
        CreditKind::Difference
    }

    fn needs_snapshots(&self) -> bool {
        true
    }

    fn simulated(&self) -> Simulated {
        self.simulated
    }

    fn advantages(
        &mut self,
        batch: &Batch<E>,
        ctx: &CreditContext,
    ) -> Result<Advantages, CreditError> {
        let (advantages, cost) =
            resimulated_advantages(batch, ctx, "difference reward", |branches, _| {
                let choosers = branches.point().choosers();
                choosers
                    .into_iter()
                    .map(|i| (i, branches.difference(i)))
                    .collect()
            })?;
        self.simulated.add(cost);
        Ok(advantages)
    }
}
