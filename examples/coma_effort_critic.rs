//! What COMA's critic believes on the source chapter's effort game, play by play: per agent,
//! Q[effort] - Q[noop] (the other agents' actions as played) and P(effort), and the critic's
//! live ReLU units per hidden layer on the play's inputs, over the first plays of `effort4`
//! with the testbed's trainer, as `--scenario effort4` runs COMA.
//!
//!   cargo run --release --example coma_effort_critic [-- PLAYS SEED]
//!
//! The net marginal value of effort is +0.75 for agent 0 and -0.15 for agents 1-3.

use fleetcredit::credit::{self, CreditKind};
use fleetcredit::effort::chapter::module_settings;
use fleetcredit::effort::{EFFORT, EffortGame, NOOP};
use fleetcredit::env::ActionMask;
use fleetcredit::experiment::{Loaded, Request, load};
use fleetcredit::train::train;

fn main() {
    let mut args = std::env::args().skip(1);
    let plays: usize = args
        .next()
        .map_or(200, |a| a.parse().expect("PLAYS is a number"));
    let seed: u64 = args
        .next()
        .map_or(0, |a| a.parse().expect("SEED is a number"));
    let request = Request {
        scenario: "effort4",
        ..Request::default()
    };
    let Loaded::Effort(config) = load(&request).expect("effort4 loads") else {
        panic!("effort4 is an effort game");
    };
    let game = EffortGame::from_config(&config.game);
    // The settings `--scenario effort4` trains COMA with, for `plays` plays.
    let mut settings = module_settings(&config, CreditKind::Coma, seed);
    settings.episodes = plays;
    let mut module = credit::build(CreditKind::Coma, &game, settings.critic);
    println!(
        "play  Q[effort]-Q[noop] agents 0-3           P(effort) agents 0-3   live units (of {})",
        config.training.critic_hidden
    );
    let mut logits = Vec::new();
    train(&game, module.as_mut(), &settings, |log, batch, fleet, m| {
        let gaps: Vec<f32> = (0..4)
            .map(|i| {
                let q = m.critic_q(batch, 0, 0, i).expect("COMA has a Q critic");
                q[EFFORT] - q[NOOP]
            })
            .collect();
        let p: Vec<f32> = (0..4)
            .map(|i| {
                let mut p = [0.0f32; 2];
                let mask = ActionMask::only(0).with(1);
                fleet.actor(i).probs(&[0.0], mask, &mut logits, &mut p);
                p[EFFORT]
            })
            .collect();
        let live = m.critic_live_units(batch).expect("COMA has a critic");
        if log.update < 20 || (log.update + 1) % 10 == 0 {
            println!(
                "{:>4}  {:+.3} {:+.3} {:+.3} {:+.3}    {:.3} {:.3} {:.3} {:.3}   {:?}",
                log.update + 1,
                gaps[0],
                gaps[1],
                gaps[2],
                gaps[3],
                p[0],
                p[1],
                p[2],
                p[3],
                live
            );
        }
    });
}
