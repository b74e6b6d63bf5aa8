//! The re-simulating credit modules: a ground truth of [`super::ground_truth`] as the
//! advantage, computed at every decision of a batch where a robot chose. One struct,
//! [`Resimulated`], serves the three; a new one is a [`Truth`] and a [`CreditKind`].
//!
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
//!
//! `aristocrat`: the exact aristocrat utility as the advantage, by re-simulation.
//!
//!   A_i(t) = G(u) - sum_a pi_i(a | tau_i) G(u with u_i -> a)
//!
//! over robot i's available actions, G the discounted team return of the next H decisions of
//! a branch cloned at t and continued by the current policies with the same dice (see
//! [`super::ground_truth`]). This is the counterfactual baseline COMA's critic learns to
//! estimate, computed instead of learned. Cost: one branch per available action of each
//! chooser, less the action it took (its branch is the actual one).
//!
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
//!
//! Scope (`[training] counterfactual_scope`). With `fleet` (the default) a branch is the
//! whole world. With `zone`, on a floor of several zones, the choosers of each zone are
//! credited from branches of that zone alone ([`crate::sim::World::keep_zone`]: the other
//! zones' robots taken out), the zone's actual branch re-simulated the same way:
//!
//!   D_i^zone(t) = G^z(u) - G^z(u with u_i -> Park),   z robot i's zone
//!
//! G^z the discounted return of zone z's robots alone. Robots of different zones share no
//! order, pad or drop point, and observe only their own zone, so D_i^zone = D_i wherever
//! they never meet on the floor (a test checks a floor whose zones a wall divides); where
//! they do, the error is measured (`examples/zone_counterfactual.rs`). A branch then costs
//! the zone's robots, not the fleet's. Shapley credit becomes each zone's game among its
//! own choosers. With one zone the two scopes are the same.

use super::ground_truth::{Truth, resimulated_advantages};
use super::{Advantages, CreditContext, CreditError, CreditKind, CreditModule, Simulated};
use crate::env::MultiAgentEnv;
use crate::rollout::Batch;

/// A ground truth as the credit module's advantage.
pub struct Resimulated {
    truth: Truth,
    simulated: Simulated,
}

impl Resimulated {
    /// The module that uses `truth` as its advantage.
    pub fn new(truth: Truth) -> Resimulated {
        Resimulated {
            truth,
            simulated: Simulated::default(),
        }
    }
}

impl<E: MultiAgentEnv> CreditModule<E> for Resimulated {
    fn kind(&self) -> CreditKind {
        match self.truth {
            Truth::Difference => CreditKind::Difference,
            Truth::Aristocrat => CreditKind::Aristocrat,
            Truth::Shapley => CreditKind::Shapley,
        }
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
        let (advantages, cost) = resimulated_advantages(batch, ctx, self.truth)?;
        self.simulated.add(cost);
        Ok(advantages)
    }
}
