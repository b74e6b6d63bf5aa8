use fleetcredit::credit::{self, CriticSettings};
use fleetcredit::detect::{detect, evaluation_seed};
use fleetcredit::env::WarehouseEnv;
use fleetcredit::learn::{TrainSettings, train};
use fleetcredit::scenario::Scenario;
use fleetcredit::sim::Statics;
use std::sync::Arc;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let modules: Vec<String> = args[1].split(',').map(String::from).collect();
    let budgets: Vec<usize> = args[2].split(',').map(|s| s.parse().unwrap()).collect();
    let seeds: u64 = args[3].parse().unwrap();
    let lr: f64 = args[4].parse().unwrap();
    let batch: usize = args[5].parse().unwrap();
    let lrc: f64 = args[6].parse().unwrap();
    let s = Scenario::load("warehouse8").unwrap();
    let st = Arc::new(Statics::new(s));
    let t = st.config().training.clone();
    let env = WarehouseEnv::new(st.clone(), 0);
    let eval: Vec<u64> = (0..4).map(evaluation_seed).collect();
    for &n in &budgets {
        for m in &modules {
            let (mut fl, mut oph, mut ret, mut secs) = (vec![], vec![], vec![], 0.0);
            for seed in 1..=seeds {
                let cs = CriticSettings {
                    hidden: t.critic_hidden,
                    lr: lrc,
                    grad_clip: t.grad_clip,
                    seed,
                };
                let mut module = credit::build(m, &env, cs).unwrap();
                let settings = TrainSettings {
                    episodes: n,
                    batch_episodes: batch,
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
                let tr = train(&env, module.as_mut(), &settings, |_, _, _| {});
                secs += tr.seconds;
                let r = detect(&st, &tr.fleet, &eval, false).report(m);
                fl.push(r.freeloaders.len());
                oph.push(r.orders_per_hour);
                ret.push(r.team_return);
            }
            let k = seeds as f64;
            println!(
                "{m:10} n={n:4} freeloaders {:?} mean {:.1} | oph mean {:.0} min {:.0} | ret {:.1} | {:.1}s/run",
                fl,
                fl.iter().sum::<usize>() as f64 / k,
                oph.iter().sum::<f64>() / k,
                oph.iter().cloned().fold(f64::MAX, f64::min),
                ret.iter().sum::<f64>() / k,
                secs / k
            );
        }
    }
}
