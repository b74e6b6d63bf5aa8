//! How a module's critic and its fleet's charging evolve over warehouse training, update by
//! update: the critic's live ReLU units per hidden layer on the update's inputs, and among the
//! decisions of free robots below the battery reserve while orders wait (Pick not offered
//! though orders are pending; forced Charges included), the share that charged.
//!
//!   cargo run --release --example warehouse_critic [-- MODULE EPISODES SEED [SCENARIO]]
//!
//! Defaults: coma 160 1000 warehouse8 (the scenario's training settings otherwise).

use fleetcredit::credit::CreditKind;
use fleetcredit::env::WarehouseAction;
use fleetcredit::experiment::{Request, load_warehouse};
use fleetcredit::sim::Statics;
use fleetcredit::train::{TrainSettings, train};
use std::sync::Arc;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let module: CreditKind = args
        .first()
        .map_or("coma", |s| s)
        .parse()
        .expect("MODULE is a credit module");
    let episodes: usize = args
        .get(1)
        .map_or(160, |a| a.parse().expect("EPISODES is a number"));
    let seed: u64 = args
        .get(2)
        .map_or(1000, |a| a.parse().expect("SEED is a number"));
    let name = args.get(3).map_or("warehouse8", |s| s);
    let experiment = load_warehouse(&Request {
        scenario: name,
        ..Request::default()
    })
    .expect("the experiment loads");
    let statics = Arc::new(Statics::new(experiment.scenario.clone()));
    let mut settings = TrainSettings::new(&statics, &experiment.training, seed);
    settings.episodes = episodes;
    let env = fleetcredit::env::WarehouseEnv::new(Arc::clone(&statics), 0);
    let mut credit = fleetcredit::credit::build(module, &env, settings.critic);
    println!("update episodes  return  live units  below-reserve decisions  charged  parked");
    let (pick, charge, park, busy) = (
        WarehouseAction::Pick as usize,
        WarehouseAction::Charge as usize,
        WarehouseAction::Park as usize,
        WarehouseAction::Continue as usize,
    );
    // Observation feature 2: the pending-order fraction (see `WarehouseEnv::observe`).
    const PENDING: usize = 2;
    train(&env, credit.as_mut(), &settings, |log, batch, _, m| {
        let (mut below, mut charged, mut parked) = (0usize, 0usize, 0usize);
        let decisions = batch.episodes.iter().enumerate().flat_map(|(e, ep)| {
            (0..ep.len).flat_map(move |t| (0..batch.n_agents).map(move |i| (e, t, i)))
        });
        for (e, t, i) in decisions {
            let mask = batch.mask(e, t, i);
            let free = !mask.contains(busy);
            if free && !mask.contains(pick) && batch.obs(e, t, i)[PENDING] > 0.0 {
                below += 1;
                let a = batch.action(e, t, i);
                charged += (a == charge) as usize;
                parked += (a == park) as usize;
            }
        }
        let live = m.critic_live_units(batch);
        let share = |k: usize| {
            if below == 0 {
                0.0
            } else {
                k as f64 / below as f64
            }
        };
        println!(
            "{:>6} {:>8} {:>7.2}  {:>10}  {:>23}  {:>7.2}  {:>6.2}",
            log.update + 1,
            log.episodes,
            log.mean_return,
            live.map_or("-".to_string(), |l| format!("{l:?}")),
            below,
            share(charged),
            share(parked)
        );
    });
}
