//! `coma` with `critic_heads = "zones"`: COMA whose critic is a sum over zones.
//!
//! pymarl's COMA critic reads the whole joint state and every robot's action, so its input
//! grows with the fleet (about 2,700 numbers at 128 robots into 64 hidden units). On a floor
//! of zones that meet only at their borders the team's return is, up to those borders, the
//! sum of the zones' returns, and this critic is built that way:
//!
//!   Q(s, u) = m + sigma * sum_z q(s_z, u_z)
//!
//! one network q reads a zone's state in the zone's own frame
//! ([`MultiAgentEnv::neighbourhood_state`]) and its robots' actions one-hot; m and sigma are
//! the running standardisation every critic here keeps. Its input is a zone's whatever the
//! number of zones, and every zone's decisions train the one network. It learns from the
//! shared reward alone: the sum is fitted to TD(lambda) targets of the team's return,
//! bootstrapped on the target network's sum at the next decision, as COMA's critic is
//!
//!   G_t = r_t + gamma * ((1 - lambda) * Q_target(s_{t+1}, u_{t+1}) + lambda * G_{t+1}).
//!
//! (A linearly decomposed critic, as in DOP (Wang et al. 2021), over zones rather than
//! robots.) Robot i's counterfactual advantage marginalises its own action out of the sum;
//! every other zone's term is the same on both sides and cancels:
//!
//!   A_i = sigma * (q(s_z, u_z) - sum_a' pi_i(a' | tau_i) q(s_z, (u_z,-i, a')))
//!
//! with z robot i's zone. With one zone q is a joint-action critic of the whole state. As in
//! [`super::Coma`], the advantages are read before the critic fits the batch, and a forced
//! Continue has advantage 0.

use super::coma::{PREDICT_CHUNK, counterfactual_advantages};
use super::critic::{Critic, lambda_returns};
use super::{Advantages, CreditContext, CreditError, CreditKind, CreditModule, CriticSettings};
use crate::env::MultiAgentEnv;
use crate::rollout::Batch;
use nalgebra::DMatrix;

/// One critic input: episode, decision, zone, and the robot place and action that replace
/// the one taken (a counterfactual), if any.
type Column = (usize, usize, usize, Option<(usize, usize)>);

/// The `coma` module with a critic summed over zones.
pub struct ZoneComa {
    critic: Critic,
    /// Each zone's robots, in id order.
    zones: Vec<Vec<usize>>,
    /// Each robot's zone and place in that zone's list.
    place: Vec<(usize, usize)>,
    /// Length of a zone's state; `None` when the zones differ in shape.
    zone_dim: Option<usize>,
    n_actions: usize,
}

impl ZoneComa {
    /// A zone-critic COMA for environments shaped like `env`, its critic built from
    /// `settings` (its hidden width, learning rate, clip and seed).
    pub fn new<E: MultiAgentEnv>(env: &E, settings: CriticSettings) -> ZoneComa {
        let mut zones = vec![Vec::new(); env.neighbourhoods()];
        let place = (0..env.n_agents())
            .map(|i| {
                let z = env.neighbourhood(i);
                zones[z].push(i);
                (z, zones[z].len() - 1)
            })
            .collect();
        let robots = zones.first().map_or(0, Vec::len);
        let zone_dim = env
            .neighbourhood_state_dim()
            .filter(|_| zones.iter().all(|z| z.len() == robots));
        let inputs = zone_dim.unwrap_or(0) + robots * env.n_actions();
        ZoneComa {
            critic: Critic::new(inputs, 1, settings),
            zones,
            place,
            zone_dim,
            n_actions: env.n_actions(),
        }
    }

    fn zone_dim(&self) -> Result<usize, CreditError> {
        self.zone_dim.ok_or_else(|| CreditError::Unsupported {
            what: "COMA's zone critic (`critic_heads = \"zones\"`) needs zones of one shape \
                   (as many robots and charging pads in each)"
                .into(),
        })
    }

    /// Every zone's state before each decision of each episode, and after the last:
    /// `states[e][(t * zones + z) * zone_dim..]`.
    fn zone_states<E: MultiAgentEnv>(&self, batch: &Batch<E>, zd: usize) -> Vec<Vec<f32>> {
        let zones = self.zones.len();
        batch
            .episodes
            .iter()
            .enumerate()
            .map(|(e, ep)| {
                let mut out = vec![0.0; (ep.len + 1) * zones * zd];
                for t in 0..=ep.len {
                    for z in 0..zones {
                        let at = (t * zones + z) * zd;
                        ep.final_env.neighbourhood_state(
                            batch.state(e, t),
                            z,
                            &mut out[at..at + zd],
                        );
                    }
                }
                out
            })
            .collect()
    }

    /// The critic's input for `column`, written into `col`: [zone state | the zone's robots'
    /// actions one-hot, in id order].
    fn input<E>(&self, batch: &Batch<E>, states: &[Vec<f32>], column: Column, col: &mut [f32]) {
        let (e, t, z, instead) = column;
        let zd = col.len() - self.zones[z].len() * self.n_actions;
        let at = (t * self.zones.len() + z) * zd;
        col.iter_mut().for_each(|v| *v = 0.0);
        col[..zd].copy_from_slice(&states[e][at..at + zd]);
        for (k, &j) in self.zones[z].iter().enumerate() {
            let action = match instead {
                Some((place, a)) if place == k => a,
                _ => batch.action(e, t, j),
            };
            col[zd + k * self.n_actions + action] = 1.0;
        }
    }

    fn inputs_of<E>(
        &self,
        batch: &Batch<E>,
        states: &[Vec<f32>],
        columns: &[Column],
    ) -> DMatrix<f32> {
        let mut x = DMatrix::zeros(self.critic.net.inputs(), columns.len());
        for (c, &column) in columns.iter().enumerate() {
            self.input(batch, states, column, x.column_mut(c).as_mut_slice());
        }
        x
    }

    /// `net`'s standardised output q at each column, [`PREDICT_CHUNK`] columns at a time.
    fn predict<E>(
        &self,
        net: &crate::nn::Mlp,
        batch: &Batch<E>,
        states: &[Vec<f32>],
        columns: &[Column],
    ) -> Vec<f32> {
        columns
            .chunks(PREDICT_CHUNK)
            .flat_map(|chunk| {
                let out = net.forward(self.inputs_of(batch, states, chunk));
                out.output().row(0).iter().copied().collect::<Vec<f32>>()
            })
            .collect()
    }
}

impl<E: MultiAgentEnv> CreditModule<E> for ZoneComa {
    fn kind(&self) -> CreditKind {
        CreditKind::Coma
    }

    fn has_critic(&self) -> bool {
        true
    }

    /// Q(s, (u_-i, a)) for each action a of `agent`: the sum over zones, the agent's zone's
    /// term with its action replaced.
    fn critic_q(&self, batch: &Batch<E>, e: usize, t: usize, agent: usize) -> Option<Vec<f32>> {
        let zd = self.zone_dim?;
        let states = self.zone_states(batch, zd);
        let (zone, place) = self.place[agent];
        let others: Vec<Column> = (0..self.zones.len())
            .filter(|&z| z != zone)
            .map(|z| (e, t, z, None))
            .collect();
        let rest: f32 = self
            .predict(&self.critic.net, batch, &states, &others)
            .iter()
            .sum();
        let own: Vec<Column> = (0..self.n_actions)
            .map(|a| (e, t, zone, Some((place, a))))
            .collect();
        let (m, s) = self.critic.standardisation();
        Some(
            self.predict(&self.critic.net, batch, &states, &own)
                .iter()
                .map(|q| m as f32 + s as f32 * (q + rest))
                .collect(),
        )
    }

    fn critic_live_units(&self, batch: &Batch<E>) -> Option<Vec<usize>> {
        let zd = self.zone_dim?;
        let states = self.zone_states(batch, zd);
        let columns: Vec<Column> = batch
            .choices()
            .map(|(e, t, i)| (e, t, self.place[i].0, None))
            .collect();
        Some(
            self.critic
                .net
                .live_units(self.inputs_of(batch, &states, &columns)),
        )
    }

    fn advantages(
        &mut self,
        batch: &Batch<E>,
        ctx: &CreditContext,
    ) -> Result<Advantages, CreditError> {
        let zd = self.zone_dim()?;
        if ctx.fit_critic {
            self.critic.refresh_target();
        }
        let (n, zones) = (batch.n_agents, self.zones.len());
        let states = self.zone_states(batch, zd);
        let (mean, std) = self.critic.standardisation();
        // TD(lambda) targets of the team's return at every decision, bootstrapped on the
        // target network's sum over zones at the next decision.
        let mut targets = Vec::new();
        let mut samples = Vec::new();
        for (e, ep) in batch.episodes.iter().enumerate() {
            let next: Vec<Column> = (1..ep.len)
                .flat_map(|t| (0..zones).map(move |z| (e, t, z, None)))
                .collect();
            let q = self.predict(&self.critic.target, batch, &states, &next);
            let next_values: Vec<f64> = (0..ep.len)
                .map(|t| match t + 1 < ep.len {
                    true => {
                        let sum: f32 = q[t * zones..(t + 1) * zones].iter().sum();
                        mean + std * sum as f64
                    }
                    false => 0.0,
                })
                .collect();
            targets.extend(lambda_returns(
                &ep.rewards,
                &next_values,
                ctx.gamma,
                ctx.lambda,
            ));
            samples.extend((0..ep.len).flat_map(|t| (0..zones).map(move |z| (e, t, z, None))));
        }
        // The advantages at the choices, from the critic as it was before this batch: each
        // chooser's zone term for every one of its actions, the rest of its zone as it was.
        let choices: Vec<(usize, usize, usize)> = batch.choices().collect();
        let columns: Vec<Column> = choices
            .iter()
            .flat_map(|&(e, t, i)| {
                let (zone, place) = self.place[i];
                (0..self.n_actions).map(move |a| (e, t, zone, Some((place, a))))
            })
            .collect();
        let q = self.predict(&self.critic.net, batch, &states, &columns);
        let mut advantages: Advantages = batch
            .episodes
            .iter()
            .map(|ep| vec![0.0; ep.len * n])
            .collect();
        for (c, &(e, t, i)) in choices.iter().enumerate() {
            let q_of: Vec<f32> = q[c * self.n_actions..(c + 1) * self.n_actions]
                .iter()
                .map(|v| v * std as f32)
                .collect();
            let all = counterfactual_advantages(&q_of, batch.probs(e, t, i), batch.mask(e, t, i));
            let a = all[batch.action(e, t, i)];
            if !a.is_finite() {
                return Err(CreditError::NonFinite {
                    what: "COMA advantage".into(),
                });
            }
            advantages[e][t * n + i] = a;
        }
        if ctx.fit_critic {
            let x = self.inputs_of(batch, &states, &samples);
            self.critic.fit_sums(&x, zones, &targets, ctx.update)?;
        }
        Ok(advantages)
    }
}
