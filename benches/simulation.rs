//! Simulation costs mid-episode (warehouse8, and one rapier step of warehouse32): one rapier
//! step, one world tick (navigation + physics + batteries + orders) of a fresh clone, one
//! decision epoch (all ticks until the next decision), a whole-world clone, and a whole
//! heuristic episode (the steady-state cost per tick is its time / 3000). On the zoned
//! warehouses (64, 256 and 1,024 robots): a whole-world clone, a decision epoch of the whole
//! world, and one of a clone kept to one zone (the zone-scoped counterfactual's branch).

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use fleetcredit::env::{MultiAgentEnv, WarehouseEnv};
use fleetcredit::experiment::HeuristicConfig;
use fleetcredit::policy::{ScriptedKind, ScriptedPolicy};
use fleetcredit::rollout::{Rollout, run_episode};
use fleetcredit::scenario::Scenario;
use fleetcredit::sim::Statics;
use fleetcredit::sim::physics::PhysicsScratch;
use std::hint::black_box;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A heuristic episode of `scenario` advanced `decisions` decisions in.
fn mid_episode(scenario: &str, decisions: u32) -> (WarehouseEnv, ScriptedPolicy) {
    let statics = Arc::new(Statics::new(
        Scenario::load(scenario).expect("bundled scenario"),
    ));
    let mut env = WarehouseEnv::new(statics, 1);
    let policy = ScriptedPolicy::new(ScriptedKind::Heuristic, &HeuristicConfig::default());
    Rollout::new(&policy, 1)
        .horizon(decisions as usize)
        .run(&mut env, &mut ());
    (env, policy)
}

/// One rapier step from the mid-episode state, with the velocities the robots were last
/// commanded. Stepping one copy for millions of iterations would drive the robots into the
/// racks and time a pile-up, so a fresh copy is taken every `STEPS_PER_COPY` steps; the
/// copying and each copy's first step (which fills rapier's workspace for the new state,
/// see `world_tick_after_clone`) are not timed.
fn physics_step(c: &mut Criterion, name: &str, env: &WarehouseEnv) {
    const STEPS_PER_COPY: u64 = 10;
    c.bench_function(name, |b| {
        let physics = env.world().physics().clone();
        let mut scratch = PhysicsScratch::new();
        b.iter_custom(|iters| {
            let mut timed = Duration::ZERO;
            let mut copy = physics.clone();
            copy.step(&mut scratch);
            for k in 0..iters {
                if k % STEPS_PER_COPY == 0 {
                    copy = physics.clone();
                    copy.step(&mut scratch);
                }
                let started = Instant::now();
                copy.step(black_box(&mut scratch));
                timed += started.elapsed();
            }
            timed
        })
    });
}

fn simulation(c: &mut Criterion) {
    let (big, _) = mid_episode("warehouse32", 60);
    physics_step(c, "warehouse32/physics_step", &big);
    let (env, policy) = mid_episode("warehouse8", 60);
    physics_step(c, "warehouse8/physics_step", &env);
    // The first tick of a clone pays for rapier's fresh workspace: the counterfactual cost.
    c.bench_function("warehouse8/world_tick_after_clone", |b| {
        b.iter_batched_ref(
            || (env.world().clone(), Vec::new()),
            |(world, events)| world.tick(events),
            BatchSize::SmallInput,
        )
    });
    c.bench_function("warehouse8/decision_epoch", |b| {
        b.iter_batched_ref(
            || env.clone(),
            |env| {
                Rollout::new(&policy, 1)
                    .from_step(60)
                    .horizon(1)
                    .run(env, &mut ())
            },
            BatchSize::SmallInput,
        )
    });
    c.bench_function("warehouse8/world_clone", |b| {
        b.iter(|| black_box(env.clone()))
    });
    let statics = Arc::clone(env.world().statics());
    let mut group = c.benchmark_group("warehouse8");
    group.sample_size(10);
    group.bench_function("heuristic_episode", |b| {
        b.iter(|| run_episode(&statics, &policy, 1).orders.completed)
    });
    group.finish();
}

fn zoned(c: &mut Criterion) {
    for scenario in ["warehouse64", "warehouse256", "warehouse1024"] {
        let (env, policy) = mid_episode(scenario, 60);
        let mut group = c.benchmark_group(scenario);
        group.sample_size(20);
        group.bench_function("world_clone", |b| b.iter(|| black_box(env.clone())));
        let epoch = |env: &mut WarehouseEnv| {
            Rollout::new(&policy, 1)
                .from_step(60)
                .horizon(1)
                .run(env, &mut ())
        };
        group.bench_function("decision_epoch", |b| {
            b.iter_batched_ref(|| env.clone(), epoch, BatchSize::SmallInput)
        });
        group.bench_function("decision_epoch_one_zone", |b| {
            b.iter_batched_ref(
                || {
                    let mut branch = env.clone();
                    branch.keep_neighbourhood(0);
                    branch
                },
                epoch,
                BatchSize::SmallInput,
            )
        });
        group.finish();
    }
}

criterion_group!(benches, simulation, zoned);
criterion_main!(benches);
