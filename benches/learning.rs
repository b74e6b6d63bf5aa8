//! Learning costs on warehouse8: a critic update (the COMA critic's shape) on 1 and on 256
//! samples, and one training iteration (one batch: rollouts, credit, actor step) per module.

use criterion::{Criterion, criterion_group, criterion_main};
use fleetcredit::credit::critic::Critic;
use fleetcredit::credit::{CreditKind, CriticHeads, CriticSettings};
use fleetcredit::env::{MultiAgentEnv, WarehouseEnv};
use fleetcredit::experiment::{Request, load_warehouse};
use fleetcredit::sim::Statics;
use fleetcredit::train::{TrainSettings, train_warehouse};
use nalgebra::DMatrix;
use std::sync::Arc;

fn learning(c: &mut Criterion) {
    let experiment = load_warehouse(&Request {
        scenario: "warehouse8",
        ..Request::default()
    })
    .expect("bundled experiment");
    let statics = Arc::new(Statics::new(experiment.scenario.clone()));
    let env = WarehouseEnv::new(Arc::clone(&statics), 0);
    let inputs = env.state_dim() + env.n_agents() * env.n_actions() + env.n_agents();
    let settings = CriticSettings {
        hidden: 64,
        steps: fleetcredit::credit::critic::CRITIC_STEPS,
        heads: CriticHeads::Shared,
        lr: 1e-3,
        grad_clip: 10.0,
        value_clip: 0.2,
        q: fleetcredit::credit::QSettings::default(),
        seed: 1,
    };
    for batch in [1usize, 256] {
        let mut critic = Critic::new(inputs, env.n_actions(), settings);
        let x = DMatrix::from_fn(inputs, batch, |r, c| ((r * 7 + c * 13) % 10) as f32 / 10.0);
        let outputs: Vec<usize> = (0..batch).map(|k| k % env.n_actions()).collect();
        let targets: Vec<f64> = (0..batch).map(|k| (k % 5) as f64).collect();
        let mut update = 0;
        c.bench_function(&format!("critic_update/batch_{batch}"), |b| {
            b.iter(|| {
                update += 1;
                critic.fit(&x, &outputs, &targets, update).expect("finite")
            })
        });
    }
    let mut group = c.benchmark_group("train_iteration/warehouse8");
    group.sample_size(10);
    for module in [CreditKind::Shared, CreditKind::Coma, CreditKind::Difference] {
        let mut s = TrainSettings::new(&statics, &experiment.training, 1);
        s.episodes = s.batch_episodes;
        group.bench_function(module.name(), |b| {
            b.iter(|| train_warehouse(&statics, module, &s, |_, _| {}))
        });
    }
    group.finish();
}

criterion_group!(benches, learning);
criterion_main!(benches);
