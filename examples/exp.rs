use fleetcredit::credit::{self, CriticSettings};
use fleetcredit::detect::{detect, evaluation_seed};
use fleetcredit::env::WarehouseEnv;
use fleetcredit::learn::{TrainSettings, train};
use fleetcredit::policy::*;
use fleetcredit::scenario::Scenario;
use fleetcredit::sim::Statics;
use std::sync::Arc;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let module = args[1].clone();
    let episodes: usize = args[2].parse().unwrap();
    let seed: u64 = args[3].parse().unwrap();
    let lr: f64 = args.get(4).map(|s| s.parse().unwrap()).unwrap_or(0.01);
    let s = Scenario::load("warehouse8").unwrap();
    let st = Arc::new(Statics::new(s));
    let t = st.config().training.clone();
    let env = WarehouseEnv::new(st.clone(), 0);
    let cs = CriticSettings {
        hidden: t.critic_hidden,
        lr: t.lr_critic,
        grad_clip: t.grad_clip,
        seed,
    };
    let mut m = credit::build(&module, &env, cs).unwrap();
    let settings = TrainSettings {
        episodes,
        batch_episodes: t.batch_episodes,
        lr_actor: lr,
        entropy: t.entropy,
        grad_clip: t.grad_clip,
        gamma: t.gamma,
        lambda: t.lambda,
        horizon: t.difference_horizon_s as usize,
        seed,
        actor_hidden: 0,
        share_actor: false,
        critic: cs,
    };
    let trained = train(&env, m.as_mut(), &settings, |log, _b, _f| {
        if log.update % 5 == 0 {
            eprintln!(
                "upd {} ep {} ret {:.2} loss {:.3}",
                log.update, log.episodes, log.mean_return, log.actor_loss
            );
        }
    });
    eprintln!("trained in {:.1}s err {:?}", trained.seconds, trained.error);
    let seeds: Vec<u64> = (0..4).map(evaluation_seed).collect();
    let d = detect(&st, &trained.fleet, &seeds, false);
    let r = d.report(&module);
    print!("{}", r.table());
    println!("freeloaders {:?}", r.freeloaders);
    let h = detect(
        &st,
        &ScriptedPolicy::new(ScriptedKind::Heuristic),
        &seeds,
        false,
    )
    .report("heuristic");
    println!("heuristic oph {:.0}", h.orders_per_hour);
    let ra = detect(
        &st,
        &ScriptedPolicy::new(ScriptedKind::Random),
        &seeds,
        false,
    )
    .report("random");
    println!(
        "random oph {:.0} freeloaders {:?}",
        ra.orders_per_hour, ra.freeloaders
    );
    for a in 0..8 {
        let w = &trained.fleet.actors[a].net.params;
        println!(
            "actor {a}: {:?}",
            w.iter()
                .map(|x| (x * 100.0).round() / 100.0)
                .collect::<Vec<_>>()
        );
    }
}
