//! `shapley`: each chooser's Shapley credit of the decision as its advantage.
//!
//!   phi_i(t) = sum_{S in C_t \ {i}} |S|! (k - |S| - 1)! / k! [v(S + i) - v(S)]
//!   v(S)     = G(robots in S take their chosen actions, the other choosers Park)
//!
//! C_t the k robots with a choice at t, G the discounted team return of the next H decisions
//! of a branch cloned at t and continued by the current policies with the same dice (see
//! [`super::ground_truth`]). Unlike the difference reward, the credits of one decision add up
//! to v(C_t) - v(empty). Exact up to [`super::ground_truth::EXACT_SHAPLEY_MAX`] choosers
//! (2^k branches, fewer when some chose Park), from sampled orderings above it.

use super::ground_truth::resimulated_advantages;
use super::{Advantages, CreditContext, CreditError, CreditKind, CreditModule, Simulated};
use crate::env::MultiAgentEnv;
use crate::rollout::Batch;

#[derive(Default)]
pub struct Shapley {
    simulated: Simulated,
}

impl<E: MultiAgentEnv> CreditModule<E> for Shapley {
    fn kind(&self) -> CreditKind {
        CreditKind::Shapley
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
            resimulated_advantages(batch, ctx, "Shapley credit", |branches, seed| {
                let choosers = branches.point().choosers();
                let phi = branches.shapley(seed);
                choosers.into_iter().zip(phi).collect()
            })?;
        self.simulated.add(cost);
        Ok(advantages)
    }
}
