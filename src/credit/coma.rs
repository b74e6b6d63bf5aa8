//! `coma`: counterfactual multi-agent policy gradients (Foerster et al. 2018).
//!
//! A centralized critic Q(s, u_-i, i) gives, in one pass, Q for every action of robot i with
//! the other robots' actions held at what they did. Its input is the global state, robot i's
//! own observation, the other robots' actions one-hot (robot i's own slot zeroed) and robot
//! i's id one-hot, as in pymarl's COMA critic. Its outputs are one head of `n_actions` Q values
//! shared by every robot (the default, pymarl's) or, with `critic_heads = "per-agent"`, one head
//! per robot over the same hidden layers (robot i reads its own).
//!
//! With `critic_heads = "zones"` the critic reads robot i's zone alone: the zone's state in
//! the zone's own frame ([`MultiAgentEnv::neighbourhood_state`]), robot i's observation, its
//! zone-mates' actions one-hot (its own slot zeroed) and its place in the zone one-hot, into
//! one shared head. Its input is then a zone's whatever the fleet (at 128 robots pymarl's
//! critic reads 2,830 numbers into 64 hidden units), and every zone's robots train the
//! one network. It still regresses the team's return: the other zones' part of it is noise
//! to this critic, which it cannot explain, but that part does not depend on robot i's
//! action, so it moves Q(s, (u_-i, a')) alike for every a' and leaves A_i unbiased where
//! zones do not meet. With one zone it is pymarl's critic with the state in the zone's frame.
//!
//! With `critic_heads = "zones-local"` the zone critic regresses its zone's own part of the
//! team reward instead ([`MultiAgentEnv::neighbourhood_earnings`]: what the zone's robots
//! delivered, less their energy and strandings), so the other zones' part is not in its
//! targets at all: Q_z(s_z, u_z) is zone z's share of the team's Q, and where zones do not
//! meet the team's Q is their sum, whose every other term cancels out of A_i.
//!
//! The advantage marginalises robot i's own action out:
//!
//!   A_i = Q(s, u)[u_i] - sum_a' pi_i(a' | tau_i) Q(s, (u_-i, a'))
//!
//! over the available actions (pi is already renormalised over them). A forced Continue has
//! advantage 0. The advantages are read from the critic as it was before the batch: it fits
//! the batch only afterwards, so the batch's own returns never leak into A_i. The critic regresses TD(lambda) targets bootstrapped on a target network:
//!   G_t = r_t + gamma * ((1 - lambda) * Q_target(s_{t+1}, u_{t+1})[u_i(t+1)] + lambda * G_{t+1}).

use super::critic::{Critic, MINIBATCH, lambda_returns};
use super::zones::ZoneView;
use super::{
    Advantages, CreditContext, CreditError, CreditKind, CreditModule, CriticHeads, CriticSettings,
};
use crate::env::MultiAgentEnv;
use crate::rollout::Batch;
use nalgebra::DMatrix;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

/// The critic predicts at most this many (decision, robot) columns at once: a whole episode
/// of a large fleet's inputs (joint state, actions and one-hot for every robot at every
/// decision) would not fit in memory (about 28 GB at 1,024 robots).
const PREDICT_CHUNK: usize = 4096;

/// The `coma` module: a centralized action-value critic whose counterfactual baseline
/// marginalises each robot's own action out.
pub struct Coma {
    critic: Critic,
    /// One head per robot (`critic_heads = "per-agent"`), else one shared head.
    per_agent: bool,
    /// `critic_heads = "zones"` or `"zones-local"`: the critic reads the robot's zone alone.
    zones: Option<ZoneView>,
    /// `critic_heads = "zones-local"`: it regresses the zone's part of the reward.
    zone_reward: bool,
    /// (decision, robot) pairs the critic trains on per update, its steps times a minibatch:
    /// every pair where the robot had a choice, topped up with a random sample of the forced
    /// ones.
    samples: usize,
    seed: u64,
}

/// What the critic's inputs are read from: the batch and, for a zone critic, every zone's
/// state before each decision of each episode (`zone_states[e][(t * zones + z) * dim..]`).
struct Reader<'a, E> {
    batch: &'a Batch<E>,
    zone_states: Vec<Vec<f32>>,
}

impl Coma {
    /// A COMA module for environments shaped like `env`, its critic built from `settings`.
    pub fn new<E: MultiAgentEnv>(env: &E, settings: CriticSettings) -> Coma {
        let zones = settings
            .heads
            .reads_zone(CreditKind::Coma)
            .then(|| ZoneView::new(env));
        let inputs = match &zones {
            None => {
                env.state_dim() + env.obs_dim() + env.n_agents() * env.n_actions() + env.n_agents()
            }
            Some(v) => {
                v.state_dim.unwrap_or(0) + env.obs_dim() + v.robots() * (env.n_actions() + 1)
            }
        };
        let per_agent = settings.heads == CriticHeads::PerAgent;
        let outputs = match per_agent {
            false => env.n_actions(),
            true => env.n_agents() * env.n_actions(),
        };
        Coma {
            critic: Critic::new(inputs, outputs, settings),
            per_agent,
            zones,
            zone_reward: settings.heads == CriticHeads::ZonesLocal,
            samples: settings.steps * MINIBATCH,
            seed: settings.seed,
        }
    }

    /// The critic's input for robot `agent` at decision `t` of episode `e`, written into
    /// `col`: [state, own observation, others' actions one-hot (own zeroed), agent id
    /// one-hot].
    fn input<E>(batch: &Batch<E>, e: usize, t: usize, agent: usize, col: &mut [f32]) {
        let (s, d, n, a) = (
            batch.state_dim,
            batch.obs_dim,
            batch.n_agents,
            batch.n_actions,
        );
        col.iter_mut().for_each(|v| *v = 0.0);
        col[..s].copy_from_slice(batch.state(e, t));
        col[s..s + d].copy_from_slice(batch.obs(e, t, agent));
        let actions = s + d;
        for j in (0..n).filter(|&j| j != agent) {
            col[actions + j * a + batch.action(e, t, j)] = 1.0;
        }
        col[actions + n * a + agent] = 1.0;
    }

    /// The zone critic's input for robot `agent` at decision `t` of episode `e`, written into
    /// `col`: [its zone's state, own observation, zone-mates' actions one-hot (own zeroed),
    /// its place in the zone one-hot].
    fn zone_input<E>(
        view: &ZoneView,
        r: &Reader<E>,
        e: usize,
        t: usize,
        agent: usize,
        col: &mut [f32],
    ) {
        let batch = r.batch;
        let (d, a) = (batch.obs_dim, batch.n_actions);
        let (zone, place) = view.place[agent];
        let mates = &view.members[zone];
        let zd = col.len() - d - mates.len() * (a + 1);
        let at = (t * view.members.len() + zone) * zd;
        col.iter_mut().for_each(|v| *v = 0.0);
        col[..zd].copy_from_slice(&r.zone_states[e][at..at + zd]);
        col[zd..zd + d].copy_from_slice(batch.obs(e, t, agent));
        let actions = zd + d;
        for (k, &j) in mates.iter().enumerate().filter(|&(k, _)| k != place) {
            col[actions + k * a + batch.action(e, t, j)] = 1.0;
        }
        col[actions + mates.len() * a + place] = 1.0;
    }

    /// A reader of `batch`'s critic inputs: for a zone critic, with every zone's state at every
    /// decision (an error when the zones differ in shape).
    fn reader<'a, E: MultiAgentEnv>(
        &self,
        batch: &'a Batch<E>,
    ) -> Result<Reader<'a, E>, CreditError> {
        let zone_states = match &self.zones {
            None => Vec::new(),
            Some(view) => view.states(batch, false)?,
        };
        Ok(Reader { batch, zone_states })
    }

    /// The rewards the critic's targets regress in episode `e`, per zone: the team's (one
    /// list), or with `zones-local` each zone's own part of it.
    fn rewards_by_zone<E>(&self, batch: &Batch<E>, e: usize) -> Result<Vec<Vec<f64>>, CreditError> {
        match &self.zones {
            Some(view) if self.zone_reward => view.rewards(batch, e),
            _ => Ok(vec![batch.episodes[e].rewards.clone()]),
        }
    }

    /// The TD(lambda) targets of every (decision, robot) of episode `e` (decision-major),
    /// bootstrapped on `q_target`, the target network's output at each of them:
    ///   G_t = r_t + gamma * ((1 - lambda) * Q_target(s_{t+1}, u_{t+1})[u_i(t+1)] + lambda * G_{t+1})
    /// with r the team's reward, or with `zones-local` robot i's zone's part of it.
    fn targets_of<E>(
        &self,
        batch: &Batch<E>,
        e: usize,
        q_target: &DMatrix<f32>,
        gamma: f64,
        lambda: f64,
    ) -> Result<Vec<f64>, CreditError> {
        let (n, len) = (batch.n_agents, batch.episodes[e].len);
        let rewards = self.rewards_by_zone(batch, e)?;
        let mut targets = vec![0.0; len * n];
        for i in 0..n {
            // The team's rewards (one list for every robot), or robot i's zone's.
            let rewards = match rewards.len() {
                1 => &rewards[0],
                _ => &rewards[self.zones.as_ref().map_or(0, |v| v.zone_of(i))],
            };
            let next_values: Vec<f64> = (0..len)
                .map(|t| match t + 1 < len {
                    true => {
                        let row = self.row(batch.n_actions, i, batch.action(e, t + 1, i));
                        q_target[(row, (t + 1) * n + i)] as f64
                    }
                    false => 0.0,
                })
                .collect();
            let g = lambda_returns(rewards, &next_values, gamma, lambda);
            for t in 0..len {
                targets[t * n + i] = g[t];
            }
        }
        Ok(targets)
    }

    /// The critic's output row holding Q[`action`] of robot `agent`: the action's row of the
    /// one shared head, or of the robot's own head.
    fn row(&self, n_actions: usize, agent: usize, action: usize) -> usize {
        match self.per_agent {
            false => action,
            true => agent * n_actions + action,
        }
    }

    /// Robot `agent`'s Q of each of its actions, from one column of the critic's output.
    fn q_of<'q>(&self, column: &'q [f32], n_actions: usize, agent: usize) -> &'q [f32] {
        let first = self.row(n_actions, agent, 0);
        &column[first..first + n_actions]
    }

    /// `net`'s outputs (raw units) at the (episode, decision, robot) `pairs`, a column each,
    /// computed [`PREDICT_CHUNK`] columns at a time.
    fn predict_pairs<E>(
        &self,
        net: &crate::nn::Mlp,
        r: &Reader<E>,
        pairs: &[(usize, usize, usize)],
    ) -> DMatrix<f32> {
        if pairs.len() <= PREDICT_CHUNK {
            return self.critic.predict(net, self.inputs_of(r, pairs));
        }
        let parts: Vec<DMatrix<f32>> = pairs
            .chunks(PREDICT_CHUNK)
            .map(|chunk| self.critic.predict(net, self.inputs_of(r, chunk)))
            .collect();
        let rows = parts[0].nrows();
        let mut out = DMatrix::zeros(rows, pairs.len());
        let mut at = 0;
        for part in &parts {
            out.columns_mut(at, part.ncols()).copy_from(part);
            at += part.ncols();
        }
        out
    }

    fn inputs_of<E>(&self, r: &Reader<E>, pairs: &[(usize, usize, usize)]) -> DMatrix<f32> {
        let mut x = DMatrix::zeros(self.critic.net.inputs(), pairs.len());
        for (c, &(e, t, i)) in pairs.iter().enumerate() {
            let mut col = x.column_mut(c);
            match &self.zones {
                None => Self::input(r.batch, e, t, i, col.as_mut_slice()),
                Some(view) => Self::zone_input(view, r, e, t, i, col.as_mut_slice()),
            }
        }
        x
    }
}

impl<E: MultiAgentEnv> CreditModule<E> for Coma {
    fn kind(&self) -> CreditKind {
        CreditKind::Coma
    }

    fn critic_q(&self, batch: &Batch<E>, e: usize, t: usize, agent: usize) -> Option<Vec<f32>> {
        let r = self.reader(batch).ok()?;
        let q = self
            .critic
            .predict(&self.critic.net, self.inputs_of(&r, &[(e, t, agent)]));
        Some(
            self.q_of(q.column(0).as_slice(), batch.n_actions, agent)
                .to_vec(),
        )
    }

    fn critic_live_units(&self, batch: &Batch<E>) -> Option<Vec<usize>> {
        let choices: Vec<(usize, usize, usize)> = batch.choices().collect();
        let r = self.reader(batch).ok()?;
        Some(self.critic.net.live_units(self.inputs_of(&r, &choices)))
    }

    fn has_critic(&self) -> bool {
        true
    }

    fn advantages(
        &mut self,
        batch: &Batch<E>,
        ctx: &CreditContext,
    ) -> Result<Advantages, CreditError> {
        let r = self.reader(batch)?;
        if ctx.fit_critic {
            self.critic.refresh_target();
        }
        let n = batch.n_agents;
        // TD(lambda) targets for every (episode, decision, robot) from the target network.
        let mut choice_pairs = Vec::new();
        let mut forced_pairs = Vec::new();
        let mut targets = Vec::with_capacity(batch.episodes.len());
        for (e, ep) in batch.episodes.iter().enumerate() {
            let pairs: Vec<(usize, usize, usize)> = (0..ep.len)
                .flat_map(|t| (0..n).map(move |i| (e, t, i)))
                .collect();
            let q_target = self.predict_pairs(&self.critic.target, &r, &pairs);
            targets.push(self.targets_of(batch, e, &q_target, ctx.gamma, ctx.lambda)?);
            for &(e, t, i) in &pairs {
                if batch.mask(e, t, i).is_choice() {
                    choice_pairs.push((e, t, i));
                } else {
                    forced_pairs.push((e, t, i));
                }
            }
        }
        let mut rng = ChaCha8Rng::seed_from_u64(
            self.seed ^ (ctx.update as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        );
        forced_pairs.shuffle(&mut rng);
        let mut train_pairs = choice_pairs.clone();
        train_pairs.extend(
            forced_pairs
                .into_iter()
                .take(self.samples.saturating_sub(choice_pairs.len())),
        );
        let outputs: Vec<usize> = train_pairs
            .iter()
            .map(|&(e, t, i)| self.row(batch.n_actions, i, batch.action(e, t, i)))
            .collect();
        let y: Vec<f64> = train_pairs
            .iter()
            .map(|&(e, t, i)| targets[e][t * n + i])
            .collect();
        // Counterfactual advantages at the choices, from the critic as it was before this
        // batch: they are computed before the critic (and its target standardisation) learns
        // from the batch, since a critic just regressed on this batch's own returns would
        // leak them into A_i.
        let mut advantages: Advantages = batch
            .episodes
            .iter()
            .map(|ep| vec![0.0; ep.len * n])
            .collect();
        let q = self.predict_pairs(&self.critic.net, &r, &choice_pairs);
        for (c, &(e, t, i)) in choice_pairs.iter().enumerate() {
            let all = counterfactual_advantages(
                self.q_of(q.column(c).as_slice(), batch.n_actions, i),
                batch.probs(e, t, i),
                batch.mask(e, t, i),
            );
            let a = all[batch.action(e, t, i)];
            if !a.is_finite() {
                return Err(CreditError::NonFinite {
                    what: "COMA advantage".into(),
                });
            }
            advantages[e][t * n + i] = a;
        }
        if ctx.fit_critic {
            self.critic
                .fit(&self.inputs_of(&r, &train_pairs), &outputs, &y, ctx.update)?;
        }

        Ok(advantages)
    }
}

/// The COMA advantage of every action for one robot at one decision, given the critic's Q
/// for each of its actions: A(a) = Q[a] - sum_a' pi(a') Q[a'] over the available actions.
pub fn counterfactual_advantages(q: &[f32], pi: &[f32], mask: crate::env::ActionMask) -> Vec<f32> {
    let baseline: f32 = mask.iter().map(|a| pi[a] * q[a]).sum();
    (0..q.len())
        .map(|a| {
            if mask.contains(a) {
                q[a] - baseline
            } else {
                0.0
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::ActionMask;

    #[test]
    fn the_critic_input_has_the_robots_observation_hides_its_action_and_names_it() {
        use crate::rollout::{Batch, Episode};
        let ep = Episode {
            seed: 0,
            sample_seed: 0,
            len: 1,
            obs: vec![0.1, 0.7, 0.3],
            states: vec![0.5, -0.5, 0.0, 0.0],
            actions: vec![1, 0, 1],
            masks: vec![ActionMask::only(0).with(1); 3],
            probs: vec![0.5; 6],
            rewards: vec![0.0],
            zone_rewards: Vec::new(),
            snapshots: vec![None],
            final_env: (),
        };
        let batch = Batch {
            episodes: vec![ep],
            n_agents: 3,
            n_actions: 2,
            obs_dim: 1,
            state_dim: 2,
        };
        let mut col = vec![9.0; 2 + 1 + 3 * 2 + 3];
        Coma::input(&batch, 0, 0, 1, &mut col);
        // [state | own obs | agent 0 took 1 | agent 1's own slot empty | agent 2 took 1 | id 1]
        assert_eq!(
            col,
            vec![0.5, -0.5, 0.7, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0]
        );
    }

    #[test]
    fn the_zone_critics_input_is_the_robots_zone_its_observation_and_its_zone_mates_actions() {
        use crate::rollout::{Batch, Episode};
        // Four robots in two zones ({0, 2} and {1, 3}), one decision, zone states of length 2.
        let ep = Episode {
            seed: 0,
            sample_seed: 0,
            len: 1,
            obs: vec![0.1, 0.2, 0.3, 0.4],
            states: vec![0.0; 3],
            actions: vec![1, 0, 0, 1],
            masks: vec![ActionMask::only(0).with(1); 4],
            probs: vec![0.5; 8],
            rewards: vec![0.0],
            zone_rewards: Vec::new(),
            snapshots: vec![None],
            final_env: (),
        };
        let batch = Batch {
            episodes: vec![ep],
            n_agents: 4,
            n_actions: 2,
            obs_dim: 1,
            state_dim: 3,
        };
        let view = ZoneView {
            members: vec![vec![0, 2], vec![1, 3]],
            place: vec![(0, 0), (1, 0), (0, 1), (1, 1)],
            state_dim: Some(2),
        };
        let reader = Reader {
            batch: &batch,
            zone_states: vec![vec![0.5, 0.6, 0.7, 0.8]],
        };
        let mut col = vec![9.0; 2 + 1 + 2 * 2 + 2];
        Coma::zone_input(&view, &reader, 0, 0, 3, &mut col);
        // [zone 1's state | robot 3's obs | robot 1 took 0 | own slot empty | place 1]
        assert_eq!(col, vec![0.7, 0.8, 0.4, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        Coma::zone_input(&view, &reader, 0, 0, 0, &mut col);
        // [zone 0's state | robot 0's obs | own slot empty | robot 2 took 0 | place 0]
        assert_eq!(col, vec![0.5, 0.6, 0.1, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0]);
    }

    #[test]
    fn the_zone_local_critic_regresses_its_zones_part_of_the_reward_and_the_zone_critic_the_teams()
    {
        use crate::credit::CriticSettings;
        use crate::rollout::{Batch, Episode};
        // Four robots in two zones ({0, 2} and {1, 3}), three decisions; each decision's
        // reward split between the zones, decision-major.
        let batch = |zone1: [f64; 3]| {
            let zone0 = [1.0, 0.0, 2.0];
            let ep = Episode {
                seed: 0,
                sample_seed: 0,
                len: 3,
                obs: vec![0.0; 12],
                states: vec![0.0; 4],
                actions: vec![0; 12],
                masks: vec![ActionMask::only(0).with(1); 12],
                probs: vec![0.5; 24],
                rewards: (0..3).map(|t| zone0[t] + zone1[t]).collect(),
                zone_rewards: (0..3).flat_map(|t| [zone0[t], zone1[t]]).collect(),
                snapshots: vec![None; 3],
                final_env: (),
            };
            Batch {
                episodes: vec![ep],
                n_agents: 4,
                n_actions: 2,
                obs_dim: 1,
                state_dim: 1,
            }
        };
        let coma = |zone_reward| Coma {
            critic: Critic::new(
                4,
                2,
                CriticSettings {
                    hidden: 4,
                    steps: crate::credit::critic::CRITIC_STEPS,
                    heads: CriticHeads::Zones,
                    lr: 1e-3,
                    grad_clip: 1.0,
                    value_clip: 0.2,
                    q: crate::credit::QSettings::default(),
                    seed: 3,
                },
            ),
            per_agent: false,
            zones: Some(ZoneView {
                members: vec![vec![0, 2], vec![1, 3]],
                place: vec![(0, 0), (1, 0), (0, 1), (1, 1)],
                state_dim: Some(1),
            }),
            zone_reward,
            samples: 0,
            seed: 3,
        };
        // Target values of zero: the targets are the rewards' returns, discounted by gamma
        // times lambda.
        let q = DMatrix::zeros(2, 12);
        let targets = |zone_reward, zone1| {
            coma(zone_reward)
                .targets_of(&batch(zone1), 0, &q, 0.5, 1.0)
                .unwrap()
        };
        let robot = |t: &[f64], i: usize| [t[i], t[4 + i], t[8 + i]];
        let local = targets(true, [0.0, 4.0, 0.0]);
        assert_eq!(robot(&local, 0), [1.5, 1.0, 2.0], "zone 0's own return");
        assert_eq!(robot(&local, 2), robot(&local, 0));
        assert_eq!(robot(&local, 1), [2.0, 4.0, 0.0], "zone 1's own return");
        let other = targets(true, [8.0, -8.0, 8.0]);
        assert_eq!(
            robot(&other, 0),
            robot(&local, 0),
            "zone 0 read zone 1's reward"
        );
        assert_ne!(robot(&other, 1), robot(&local, 1));
        let team = targets(false, [0.0, 4.0, 0.0]);
        assert_eq!(robot(&team, 0), [3.5, 5.0, 2.0], "the team's return");
        assert_eq!(robot(&team, 1), robot(&team, 0));
        // An episode that did not record the split is refused, not read as the team's.
        let mut unsplit = batch([0.0; 3]);
        unsplit.episodes[0].zone_rewards.clear();
        let err = coma(true)
            .targets_of(&unsplit, 0, &q, 0.5, 1.0)
            .unwrap_err();
        assert!(err.to_string().contains("zones-local"), "{err}");
    }

    #[test]
    fn per_agent_heads_give_each_robot_its_own_rows_of_the_critic() {
        use crate::credit::CriticSettings;
        use crate::effort::EffortGame;
        use crate::rollout::{Batch, Episode};
        let game = EffortGame::new(vec![1.0, 0.1], 0.25, 0.3);
        let settings = |heads| CriticSettings {
            hidden: 4,
            steps: crate::credit::critic::CRITIC_STEPS,
            heads,
            lr: 1e-3,
            grad_clip: 1.0,
            value_clip: 0.2,
            q: crate::credit::QSettings::default(),
            seed: 3,
        };
        let ep = Episode {
            seed: 0,
            sample_seed: 0,
            len: 1,
            obs: vec![0.0; 2],
            states: vec![0.0; 2],
            actions: vec![0, 1],
            masks: vec![ActionMask::only(0).with(1); 2],
            probs: vec![0.5; 4],
            rewards: vec![1.0],
            zone_rewards: Vec::new(),
            snapshots: vec![None],
            final_env: game.clone(),
        };
        let batch = Batch::new(&game, vec![ep]);
        let shared = Coma::new(&game, settings(CriticHeads::Shared));
        assert_eq!(
            shared
                .critic
                .net
                .forward(shared.inputs_of(&shared.reader(&batch).unwrap(), &[(0, 0, 0)]))
                .output()
                .nrows(),
            2
        );
        let coma = Coma::new(&game, settings(CriticHeads::PerAgent));
        for agent in 0..2 {
            let raw = coma.critic.predict(
                &coma.critic.net,
                coma.inputs_of(&coma.reader(&batch).unwrap(), &[(0, 0, agent)]),
            );
            assert_eq!(raw.nrows(), 4, "two heads of two actions");
            let q = CreditModule::<EffortGame>::critic_q(&coma, &batch, 0, 0, agent).unwrap();
            assert_eq!(
                q,
                raw.column(0).as_slice()[2 * agent..2 * agent + 2].to_vec(),
                "robot {agent} reads its head"
            );
            assert_eq!(coma.row(2, agent, 1), 2 * agent + 1);
        }
    }

    /// Predicting in chunks gives every column exactly what one pass over them all gives.
    #[test]
    fn chunked_predictions_equal_one_pass() {
        use crate::credit::CriticSettings;
        use crate::effort::EffortGame;
        use crate::rollout::{Batch, Episode};
        let game = EffortGame::new(vec![1.0, 0.1], 0.25, 0.3);
        let len = PREDICT_CHUNK + 100;
        let ep = Episode {
            seed: 0,
            sample_seed: 0,
            len,
            obs: (0..2 * len).map(|k| (k % 7) as f32 / 7.0).collect(),
            states: (0..2 * len).map(|k| (k % 5) as f32 / 5.0).collect(),
            actions: (0..2 * len).map(|k| k % 2).collect(),
            masks: vec![ActionMask::only(0).with(1); 2 * len],
            probs: vec![0.5; 4 * len],
            rewards: vec![1.0; len],
            zone_rewards: Vec::new(),
            snapshots: vec![None; len],
            final_env: game.clone(),
        };
        let batch = Batch::new(&game, vec![ep]);
        let coma = Coma::new(
            &game,
            CriticSettings {
                hidden: 8,
                steps: crate::credit::critic::CRITIC_STEPS,
                heads: CriticHeads::Shared,
                lr: 1e-3,
                grad_clip: 1.0,
                value_clip: 0.2,
                q: crate::credit::QSettings::default(),
                seed: 5,
            },
        );
        let pairs: Vec<(usize, usize, usize)> = (0..len)
            .flat_map(|t| (0..2).map(move |i| (0, t, i)))
            .collect();
        let whole = coma.critic.predict(
            &coma.critic.net,
            coma.inputs_of(&coma.reader(&batch).unwrap(), &pairs),
        );
        let chunked = coma.predict_pairs(&coma.critic.net, &coma.reader(&batch).unwrap(), &pairs);
        assert!(pairs.len() > 2 * PREDICT_CHUNK);
        assert_eq!(whole, chunked);
    }

    #[test]
    fn the_counterfactual_baseline_has_zero_policy_weighted_advantage() {
        let q = [1.5, -0.7, 3.2, 9.0];
        let pi = [0.2, 0.5, 0.3, 0.0];
        let mask = ActionMask::only(0).with(1).with(2);
        let adv = counterfactual_advantages(&q, &pi, mask);
        let weighted: f32 = mask.iter().map(|a| pi[a] * adv[a]).sum();
        assert!(weighted.abs() < 1e-6, "sum_a pi(a) A(a) = {weighted}");
        assert_eq!(adv[3], 0.0, "an unavailable action gets no advantage");
        assert!(adv[2] > 0.0 && adv[1] < 0.0);
    }
}
