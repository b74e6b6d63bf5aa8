//! `shared`: the shared-reward actor-critic (MAA2C). Every robot's signal is the same team
//! return, with a learned centralized state value as its baseline:
//!
//!   A_i(t) = G_t - V(s_t)   for every robot i with a choice at t,
//!
//! G_t = sum_k gamma^k r_{t+k} the discounted team return. The baseline depends only on the
//! state, so it removes variance without bias; no mean over robots is subtracted (that would
//! zero the signal).
//!
//! `shared-td` is the same learner with the TD(lambda) return G^lambda_t (bootstrapped on V)
//! in place of G_t. Its advantage is mostly V(s_{t+1}) - V(s_t) over the next few decisions,
//! and since the global state shows each robot's phase, the value critic then does part of
//! the credit assignment itself: it is the sensitivity check on how much of the gap between
//! `shared` and the counterfactual modules a TD critic closes.
//!
//! With `critic_heads = "zones-local"` on a zoned floor each zone is a team of its own: the
//! value critic reads a zone's state in its own frame and regresses the zone's own part of the
//! team reward ([`crate::env::MultiAgentEnv::neighbourhood_earnings`]), and robot i's signal
//! is its zone's return less its zone's value,
//!
//!   A_i(t) = G_z(t) - V(s_z(t)),   z robot i's zone,
//!
//! one network for every zone. It is the control for COMA's zone-local critic: the same
//! zone's reward, with no per-robot credit within the zone.

use super::critic::{Critic, lambda_returns};
use super::zones::ZoneView;
use super::{
    Advantages, CreditContext, CreditError, CreditKind, CreditModule, CriticHeads, CriticSettings,
};
use crate::env::MultiAgentEnv;
use crate::rollout::Batch;
use nalgebra::DMatrix;

/// The `shared` and `shared-td` modules: the team return with a learned state-value baseline.
pub struct Shared {
    critic: Critic,
    /// Use the TD(lambda) return of the context instead of the Monte Carlo team return.
    td: bool,
    /// `critic_heads = "zones-local"`: every zone's return with its own value.
    zones: Option<ZoneView>,
}

impl Shared {
    /// `shared` (Monte Carlo team return) or, with `td`, `shared-td`.
    /// With `critic_heads = "zones-local"`, each zone's return and value.
    pub fn new<E: MultiAgentEnv>(env: &E, settings: CriticSettings, td: bool) -> Shared {
        let zones = (settings.heads == CriticHeads::ZonesLocal).then(|| ZoneView::new(env));
        let inputs = match &zones {
            None => env.state_dim(),
            Some(view) => view.state_dim.unwrap_or(0),
        };
        Shared {
            critic: Critic::new(inputs, 1, settings),
            td,
            zones,
        }
    }

    /// The zone-local signal: every zone's TD(lambda) (or Monte Carlo) return of its own
    /// reward less its value, for each of its robots with a choice; the critic fits every
    /// zone's returns.
    fn zone_advantages<E: MultiAgentEnv>(
        critic: &mut Critic,
        td: bool,
        view: &ZoneView,
        batch: &Batch<E>,
        ctx: &CreditContext,
    ) -> Result<Advantages, CreditError> {
        let (n, zones, zd) = (batch.n_agents, view.count(), view.state_len()?);
        let states = view.states(batch, true)?;
        let lambda = if td { ctx.lambda } else { 1.0 };
        let (mut all_states, mut all_targets) = (Vec::new(), Vec::new());
        let mut advantages = Vec::with_capacity(batch.episodes.len());
        for (e, ep) in batch.episodes.iter().enumerate() {
            // V(s_z(0..T)) of every zone, column t * zones + z, from the target network when
            // fitting (the critic before this update), else the critic as trained.
            let net = match ctx.fit_critic {
                true => &critic.target,
                false => &critic.net,
            };
            let x = DMatrix::from_column_slice(zd, (ep.len + 1) * zones, &states[e]);
            let v = critic.predict(net, x);
            let rewards = view.rewards(batch, e)?;
            let mut adv = vec![0.0f32; ep.len * n];
            let mut targets = vec![0.0; ep.len * zones];
            for (z, members) in view.members.iter().enumerate() {
                let values: Vec<f64> = (0..=ep.len).map(|t| v[t * zones + z] as f64).collect();
                let returns = lambda_returns(&rewards[z], &values[1..], ctx.gamma, lambda);
                for t in 0..ep.len {
                    targets[t * zones + z] = returns[t];
                    let a = (returns[t] - values[t]) as f32;
                    for &i in members {
                        if batch.mask(e, t, i).is_choice() {
                            adv[t * n + i] = a;
                        }
                    }
                }
            }
            advantages.push(adv);
            all_states.extend_from_slice(&states[e][..ep.len * zones * zd]);
            all_targets.extend(targets);
        }
        if ctx.fit_critic {
            let x = DMatrix::from_column_slice(zd, all_targets.len(), &all_states);
            let outputs = vec![0; all_targets.len()];
            critic.fit(&x, &outputs, &all_targets, ctx.update)?;
        }
        Ok(advantages)
    }
}

impl<E: MultiAgentEnv> CreditModule<E> for Shared {
    fn kind(&self) -> CreditKind {
        if self.td {
            CreditKind::SharedTd
        } else {
            CreditKind::Shared
        }
    }

    fn has_critic(&self) -> bool {
        true
    }

    fn critic_live_units(&self, batch: &Batch<E>) -> Option<Vec<usize>> {
        if let Some(view) = &self.zones {
            let zd = view.state_len().ok()?;
            let states: Vec<f32> = view.states(batch, false).ok()?.concat();
            let x = DMatrix::from_column_slice(zd, states.len() / zd.max(1), &states);
            return Some(self.critic.net.live_units(x));
        }
        let states: Vec<f32> = batch
            .episodes
            .iter()
            .flat_map(|ep| ep.states[..ep.len * batch.state_dim].iter().copied())
            .collect();
        let x =
            DMatrix::from_column_slice(batch.state_dim, states.len() / batch.state_dim, &states);
        Some(self.critic.net.live_units(x))
    }

    fn advantages(
        &mut self,
        batch: &Batch<E>,
        ctx: &CreditContext,
    ) -> Result<Advantages, CreditError> {
        if ctx.fit_critic {
            self.critic.refresh_target();
        }
        if let Some(view) = &self.zones {
            let advantages = Self::zone_advantages(&mut self.critic, self.td, view, batch, ctx);
            return finite(advantages?);
        }
        let n = batch.n_agents;
        let mut all_states = Vec::new();
        let mut all_targets = Vec::new();
        let mut advantages = Vec::with_capacity(batch.episodes.len());
        for (e, ep) in batch.episodes.iter().enumerate() {
            // V(s_0..s_T) from the target network (the critic before this update); the
            // critic learns the same return the advantage uses. Reading the signal only, the
            // critic as trained.
            let x = DMatrix::from_column_slice(batch.state_dim, ep.len + 1, &ep.states);
            let critic = if ctx.fit_critic {
                &self.critic.target
            } else {
                &self.critic.net
            };
            let v = self.critic.predict(critic, x);
            let values: Vec<f64> = v.iter().map(|&x| x as f64).collect();
            let lambda = if self.td { ctx.lambda } else { 1.0 };
            let returns = lambda_returns(&ep.rewards, &values[1..], ctx.gamma, lambda);
            let mut adv = vec![0.0f32; ep.len * n];
            for t in 0..ep.len {
                let a = (returns[t] - values[t]) as f32;
                for i in 0..n {
                    if batch.mask(e, t, i).is_choice() {
                        adv[t * n + i] = a;
                    }
                }
            }
            advantages.push(adv);
            all_states.extend_from_slice(&ep.states[..ep.len * batch.state_dim]);
            all_targets.extend(returns);
        }
        let x = DMatrix::from_column_slice(batch.state_dim, all_targets.len(), &all_states);
        let outputs = vec![0; all_targets.len()];
        if ctx.fit_critic {
            self.critic.fit(&x, &outputs, &all_targets, ctx.update)?;
        }
        finite(advantages)
    }
}

/// `advantages`, or an error if one is not finite.
fn finite(advantages: Advantages) -> Result<Advantages, CreditError> {
    if advantages.iter().flatten().any(|a| !a.is_finite()) {
        return Err(CreditError::NonFinite {
            what: "shared advantage".into(),
        });
    }
    Ok(advantages)
}
