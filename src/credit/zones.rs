//! The robots by zone, for a critic that reads one zone (`critic_heads = "zones"` or
//! `"zones-local"`): each zone's robots, every zone's state in its own frame at every decision
//! of a batch ([`MultiAgentEnv::neighbourhood_state`]) and, for `zones-local`, each zone's part
//! of the team reward ([`Batch::zone_rewards`]).

use super::CreditError;
use crate::env::MultiAgentEnv;
use crate::rollout::Batch;

/// The robots by zone.
pub(super) struct ZoneView {
    /// Each zone's robots, in id order.
    pub members: Vec<Vec<usize>>,
    /// Each robot's zone and place in its zone's list.
    pub place: Vec<(usize, usize)>,
    /// Length of a zone's state; `None` when the zones differ in shape (robots or pads:
    /// [`MultiAgentEnv::neighbourhood_state_dim`]).
    pub state_dim: Option<usize>,
}

impl ZoneView {
    /// The zones of environments shaped like `env`.
    pub fn new<E: MultiAgentEnv>(env: &E) -> ZoneView {
        let mut members = vec![Vec::new(); env.neighbourhoods()];
        let place = (0..env.n_agents())
            .map(|i| {
                let z = env.neighbourhood(i);
                members[z].push(i);
                (z, members[z].len() - 1)
            })
            .collect();
        ZoneView {
            members,
            place,
            state_dim: env.neighbourhood_state_dim(),
        }
    }

    /// Robots per zone.
    pub fn robots(&self) -> usize {
        self.members.first().map_or(0, Vec::len)
    }

    /// How many zones.
    pub fn count(&self) -> usize {
        self.members.len()
    }

    /// Robot `agent`'s zone.
    pub fn zone_of(&self, agent: usize) -> usize {
        self.place[agent].0
    }

    /// A zone's state length (an error when the zones differ in shape).
    pub fn state_len(&self) -> Result<usize, CreditError> {
        self.state_dim.ok_or_else(|| CreditError::Unsupported {
            what: "a zone critic (`critic_heads = \"zones\"` or \"zones-local\") needs zones \
                   of one shape (as many robots and charging pads in each)"
                .into(),
        })
    }

    /// Every zone's state before each decision of every episode of `batch`, and with
    /// `final_state` after its last: `out[e][(t * zones + z) * state_len..]`.
    pub fn states<E: MultiAgentEnv>(
        &self,
        batch: &Batch<E>,
        final_state: bool,
    ) -> Result<Vec<Vec<f32>>, CreditError> {
        let (zd, zones) = (self.state_len()?, self.count());
        Ok(batch
            .episodes
            .iter()
            .enumerate()
            .map(|(e, ep)| {
                let decisions = ep.len + usize::from(final_state);
                let mut out = vec![0.0; decisions * zones * zd];
                for t in 0..decisions {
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
            .collect())
    }

    /// Each zone's part of every decision's reward in episode `e`, a list per zone; with one
    /// zone, the team's. An error where the episode did not record the split (an environment
    /// that does not split its reward).
    pub fn rewards<E>(&self, batch: &Batch<E>, e: usize) -> Result<Vec<Vec<f64>>, CreditError> {
        if self.count() == 1 {
            return Ok(vec![batch.episodes[e].rewards.clone()]);
        }
        (0..self.count())
            .map(|z| {
                batch
                    .zone_rewards(e, z)
                    .ok_or_else(|| CreditError::Unsupported {
                        what: "a zone-local critic (`critic_heads = \"zones-local\"`) needs an \
                           environment that splits its reward by zone"
                            .into(),
                    })
            })
            .collect()
    }
}
