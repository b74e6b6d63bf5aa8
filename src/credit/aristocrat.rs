//! `aristocrat`: the exact aristocrat utility as the advantage, by re-simulation.
//!
//!   A_i(t) = G(u) - sum_a pi_i(a | tau_i) G(u with u_i -> a)
//!
//! over robot i's available actions, G the discounted team return of the next H decisions of
//! a branch cloned at t and continued by the current policies with the same dice (see
//! [`super::ground_truth`]). This is the counterfactual baseline COMA's critic learns to
//! estimate, computed instead of learned. Cost: one branch per available action of each
//! chooser, less the action it took (its branch is the actual one).

use super::ground_truth::resimulated_advantages;
use super::{Advantages, CreditContext, CreditError, CreditKind, CreditModule, Simulated};
use crate::env::MultiAgentEnv;
use crate::rollout::Batch;

#[derive(Default)]
pub struct Aristocrat {
    simulated: Simulated,
}

impl<E: MultiAgentEnv> CreditModule<E> for Aristocrat {
    fn kind(&self) -> CreditKind {
        CreditKind::Aristocrat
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
            resimulated_advantages(batch, ctx, "aristocrat utility", |branches, _| {
                let choosers = branches.point().choosers();
                choosers
                    .into_iter()
                    .map(|i| (i, branches.aristocrat(i)))
                    .collect()
            })?;
        self.simulated.add(cost);
        Ok(advantages)
    }
}
