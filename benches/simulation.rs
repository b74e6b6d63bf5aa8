//! Simulation costs on warehouse8 mid-episode (robots driving, contacts warm):
//! one rapier step, one world tick (navigation + physics + batteries + orders), one decision
//! epoch (all ticks until the next decision), and a whole-world clone.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use fleetcredit::env::{MultiAgentEnv, WarehouseEnv};
use fleetcredit::policy::{FleetPolicy, ScriptedKind, ScriptedPolicy};
use fleetcredit::scenario::Scenario;
use fleetcredit::sim::Statics;
use fleetcredit::sim::physics::PhysicsScratch;
use std::hint::black_box;
use std::sync::Arc;

/// A warehouse8 heuristic episode advanced `decisions` decisions in.
fn mid_episode(decisions: u32) -> (WarehouseEnv, ScriptedPolicy) {
    let statics = Arc::new(Statics::new(
        Scenario::load("warehouse8").expect("bundled scenario"),
    ));
    let mut env = WarehouseEnv::new(statics, 1);
    let policy = ScriptedPolicy::new(ScriptedKind::Heuristic);
    let (mut actions, mut events) = (Vec::new(), Vec::new());
    for step in 0..decisions {
        policy.act(&env, step, 1, &mut actions);
        env.step(&actions, &mut events)
            .expect("heuristic actions are available");
    }
    (env, policy)
}

fn simulation(c: &mut Criterion) {
    let (env, policy) = mid_episode(60);
    c.bench_function("warehouse8/physics_step", |b| {
        let mut physics = env.world().physics().clone();
        let mut scratch = PhysicsScratch::new();
        b.iter(|| physics.step(black_box(&mut scratch)))
    });
    c.bench_function("warehouse8/world_tick", |b| {
        b.iter_batched_ref(
            || (env.world().clone(), Vec::new()),
            |(world, events)| world.tick(events),
            BatchSize::SmallInput,
        )
    });
    c.bench_function("warehouse8/decision_epoch", |b| {
        b.iter_batched_ref(
            || (env.clone(), Vec::new(), Vec::new()),
            |(env, actions, events)| {
                policy.act(env, 60, 1, actions);
                env.step(actions, events).expect("available")
            },
            BatchSize::SmallInput,
        )
    });
    c.bench_function("warehouse8/world_clone", |b| {
        b.iter(|| black_box(env.clone()))
    });
}

criterion_group!(benches, simulation);
criterion_main!(benches);
