//! Zoned warehouses: every robot works in its home zone (its orders, drop points and pads),
//! a zone that is not a whole small warehouse is refused with the zone named, and the
//! detector's candidate-only knockouts flag what knocking out every robot flags.

use crate::common;

use fleetcredit::credit::{self, CreditKind, CriticHeads};
use fleetcredit::detect::{Knockouts, detect};
use fleetcredit::env::{MultiAgentEnv, WarehouseEnv};
use fleetcredit::policy::{ActorFleet, sample_seed};
use fleetcredit::policy::{FleetPolicy, Loiterers, ScriptedKind, ScriptedPolicy};
use fleetcredit::rollout::collect_batch;
use fleetcredit::rollout::run_episode_with;
use fleetcredit::scenario::CounterfactualScope;
use fleetcredit::sim::{Command, RobotId, Statics, Task, World, ZoneId};
use fleetcredit::train::TrainSettings;
use std::sync::Arc;

#[test]
fn robots_take_orders_drops_and_pads_of_their_own_zone_only() {
    let statics = common::statics("warehouse64");
    let zones = &statics.zones;
    assert_eq!(zones.count(), 8);
    let layout = &statics.scenario.layout;
    let policy = ScriptedPolicy::new(ScriptedKind::Heuristic, &common::heuristic("warehouse64"));
    let mut checked = 0usize;
    let summary = run_episode_with(&statics, &policy, 7, |w| {
        for id in RobotId::all(w.robots().len()) {
            let home = zones.home(id);
            let robot = w.robot(id);
            let goal = match robot.task {
                Task::ToPick { order } | Task::Picking { order, .. } => {
                    Some(w.orders().get(order).face)
                }
                Task::ToDrop { drop, .. } | Task::Dropping { drop, .. } => {
                    Some(layout.drop_points[drop.index()])
                }
                Task::ToPad { pad } | Task::Charging { pad } | Task::DockDwell { pad, .. } => {
                    Some(layout.charging_pads[pad.index()])
                }
                _ => None,
            };
            if let Some(cell) = goal {
                assert_eq!(
                    zones.of(cell),
                    home,
                    "robot {id} of {home} works at {cell} in {} ({:?})",
                    zones.of(cell),
                    robot.task
                );
                checked += 1;
            }
        }
    });
    assert!(checked > 10_000, "only {checked} robot-steps had a goal");
    // Every zone's robots deliver: no zone starves.
    for z in 0..zones.count() {
        let delivered: usize = (0..64)
            .filter(|&r| zones.home(RobotId::new(r)).index() == z)
            .map(|r| summary.robots[r].deliveries)
            .sum();
        assert!(delivered > 20, "zone {z}'s robots delivered {delivered}");
    }
}

#[test]
fn a_zone_without_a_drop_point_is_refused_by_name() {
    let dir = common::TempDir::new("zones");
    // warehouse8 cut in two: its pack station is all in the right half.
    let text = format!(
        "{}\n[zones]\ncolumns = 2\nrows = 1\n",
        common::warehouse8_toml()
    );
    let path = dir.write("halves.toml", &text);
    let err = common::fails(&["--scenario", path.to_str().unwrap()]);
    assert!(
        err.contains("halves.toml")
            && err.contains("`zones`")
            && err.contains("zone 0 (column 0, row 0 of 2 x 1) has no drop point"),
        "{err}"
    );
}

#[test]
fn candidate_knockouts_flag_what_knocking_out_everyone_flags() {
    let statics = common::statics("warehouse8");
    let heuristic = common::heuristic("warehouse8");
    let base = ScriptedPolicy::new(ScriptedKind::Heuristic, &heuristic);
    let policy = Loiterers {
        inner: &base as &dyn FleetPolicy<_>,
        robots: vec![(1, 1.0), (4, 0.5)],
    };
    let seeds: Vec<u64> = (0..4).map(|k| 77_000 + k).collect();
    let all = common::detector("warehouse8");
    let mut candidates = all;
    candidates.knockouts = Knockouts::Candidates;
    let everyone = detect(&statics, all, &policy, &seeds, true, &mut ()).unwrap();
    let some = detect(&statics, candidates, &policy, &seeds, true, &mut ()).unwrap();
    assert_eq!(everyone.freeloaders, vec![1, 4]);
    assert_eq!(some.freeloaders, everyone.freeloaders);
    assert_eq!(some.idle_value, everyone.idle_value);
    let (all_k, some_k) = (
        everyone.knockout_marginal.unwrap(),
        some.knockout_marginal.unwrap(),
    );
    for r in 0..8 {
        if everyone.idle.contains(&r) {
            assert_eq!(some_k[r], all_k[r], "robot {r}");
        } else {
            assert!(all_k[r].is_some() && some_k[r].is_none(), "robot {r}");
        }
    }
}

#[test]
fn a_world_kept_to_one_zone_runs_that_zone_as_the_whole_world_does() {
    let dir = common::TempDir::new("keep-zone");
    let statics = common::walled_halves(&dir);
    let mut whole = World::new(Arc::clone(&statics), 5);
    let mut kept = whole.clone();
    kept.keep_zone(ZoneId::new(0));
    let zone = |id: RobotId| statics.zones.home(id).index();
    let start: Vec<_> = kept.robots().to_vec();
    let (mut events, mut delivered) = (Vec::new(), [0usize; 2]);
    for _ in 0..2000 {
        for world in [&mut whole, &mut kept] {
            for id in RobotId::all(16) {
                if !world.command(id, Command::Pick) {
                    world.command(id, Command::Charge);
                }
            }
        }
        delivered[0] += whole.tick(&mut events).completed;
        delivered[1] += kept.tick(&mut events).completed;
    }
    for id in RobotId::all(16) {
        let (w, k) = (whole.robot(id), kept.robot(id));
        match zone(id) {
            0 => {
                assert_eq!(w.world_from_robot, k.world_from_robot, "robot {id}");
                assert_eq!(w.battery, k.battery, "robot {id}");
                assert_eq!(w.tally.deliveries, k.tally.deliveries, "robot {id}");
            }
            _ => {
                assert!(kept.is_absent(id));
                assert_eq!(k.world_from_robot, start[id.index()].world_from_robot);
                assert_eq!(k.battery, start[id.index()].battery);
                assert_eq!(k.tally.deliveries, 0);
                assert!(
                    w.tally.deliveries > 0,
                    "robot {id} of the whole world delivered"
                );
            }
        }
    }
    let zone0: usize = (RobotId::all(16).filter(|&id| zone(id) == 0))
        .map(|id| whole.robot(id).tally.deliveries)
        .sum();
    assert!(zone0 > 10, "zone 0 delivered {zone0}");
    assert_eq!(
        delivered[1], zone0,
        "the kept world's deliveries are zone 0's"
    );
    assert!(delivered[0] > delivered[1]);
}

/// warehouse32-mixed is warehouse8-mixed four times over: robot `r` works in zone `r / 8`,
/// has the class of warehouse8-mixed's robot `r % 8` and starts where that robot starts
/// within its zone.
#[test]
fn warehouse32_mixed_is_four_zones_of_warehouse8_mixed() {
    let small = common::statics("warehouse8-mixed");
    let big = common::statics("warehouse32-mixed");
    assert_eq!(big.zones.count(), 4);
    let start = |s: &fleetcredit::sim::Statics, r: usize| {
        let c = s.scenario.layout.robot_starts[r];
        (c.col as i64, c.row as i64)
    };
    for r in 0..32 {
        let (id, twin) = (RobotId::new(r), RobotId::new(r % 8));
        assert_eq!(big.zones.home(id).index(), r / 8, "robot {r}'s zone");
        assert_eq!(big.class(id), small.class(twin), "robot {r}'s class");
        let first = r - r % 8;
        let (a, b) = (start(&big, r), start(&big, first));
        let (c, d) = (start(&small, r % 8), start(&small, 0));
        assert_eq!(
            (a.0 - b.0, a.1 - b.1),
            (c.0 - d.0, c.1 - d.1),
            "robot {r}'s start"
        );
    }
}

/// The detector with `scope = "zone"` runs each robot's knockout and forced-work episodes in
/// its zone alone, against that zone alone as is: where zones never meet (a wall between
/// them), its marginals are the whole world's.
#[test]
fn zone_scoped_detection_is_exact_where_zones_never_meet() {
    let dir = common::TempDir::new("zone-detect");
    let statics = common::walled_halves(&dir);
    let heuristic = common::heuristic("warehouse8");
    let base = ScriptedPolicy::new(ScriptedKind::Heuristic, &heuristic);
    let policy = Loiterers {
        inner: &base as &dyn FleetPolicy<_>,
        robots: vec![(1, 1.0), (4, 0.5), (10, 1.0)],
    };
    let seeds = [31_000, 31_001];
    let fleet = common::detector("warehouse8");
    let mut zone = fleet;
    zone.scope = CounterfactualScope::Zone;
    let whole = detect(&statics, fleet, &policy, &seeds, true, &mut ()).unwrap();
    let zoned = detect(&statics, zone, &policy, &seeds, true, &mut ()).unwrap();
    assert!(whole.freeloaders.contains(&1) && whole.freeloaders.contains(&10));
    assert_eq!(zoned.freeloaders, whole.freeloaders);
    let pairs = [
        (
            whole.knockout_marginal.unwrap(),
            zoned.knockout_marginal.unwrap(),
        ),
        (whole.idle_value.clone(), zoned.idle_value.clone()),
    ];
    let mut compared = 0;
    for (a, b) in pairs {
        for r in 0..16 {
            assert_eq!(a[r].is_some(), b[r].is_some(), "robot {r}");
            if let (Some(x), Some(y)) = (a[r], b[r]) {
                assert!((x - y).abs() < 1e-6, "robot {r}: {x} vs {y}");
                compared += 1;
            }
        }
    }
    assert!(compared > 16, "{compared} values compared");
}

/// On warehouse64, where robots of neighbouring zones share the cross-aisles, the zone-scoped
/// detector flags the freeloaders the whole-world one flags.
#[test]
fn zone_scoped_detection_flags_the_same_freeloaders_on_warehouse64() {
    let statics = common::statics("warehouse64");
    let heuristic = common::heuristic("warehouse64");
    let base = ScriptedPolicy::new(ScriptedKind::Heuristic, &heuristic);
    let policy = Loiterers {
        inner: &base as &dyn FleetPolicy<_>,
        robots: vec![(3, 1.0), (12, 1.0), (40, 0.5), (61, 1.0)],
    };
    let seeds = [32_000, 32_001];
    let fleet = common::detector("warehouse64");
    assert_eq!(fleet.knockouts, Knockouts::Candidates);
    let mut zone = fleet;
    zone.scope = CounterfactualScope::Zone;
    let whole = detect(&statics, fleet, &policy, &seeds, true, &mut ()).unwrap();
    let zoned = detect(&statics, zone, &policy, &seeds, true, &mut ()).unwrap();
    for r in [3, 12, 61] {
        assert!(whole.freeloaders.contains(&r), "{:?}", whole.freeloaders);
    }
    assert_eq!(zoned.freeloaders, whole.freeloaders);
}

/// The zone-scoped detector runs what it says: one episode of each zone with an idle robot
/// per seed before the knockouts (the whole-world detector runs none), and the knockout and
/// forced-work episodes of the idle robots.
#[test]
fn the_zone_scoped_detector_plans_one_baseline_per_zone_and_seed() {
    use fleetcredit::detect::{Progress, detect_with_progress};
    use std::sync::atomic::{AtomicUsize, Ordering};
    let statics = common::statics("warehouse64");
    let heuristic = common::heuristic("warehouse64");
    let base = ScriptedPolicy::new(ScriptedKind::Heuristic, &heuristic);
    // Idle robots in zones 0 (two) and 5.
    let policy = Loiterers {
        inner: &base as &dyn FleetPolicy<_>,
        robots: vec![(1, 1.0), (2, 1.0), (44, 1.0)],
    };
    let seeds = [33_000, 33_001];
    let planned = |detector| {
        let (planned, done) = (AtomicUsize::new(0), AtomicUsize::new(0));
        let found =
            detect_with_progress(&statics, detector, &policy, &seeds, true, &mut (), &|p| {
                match p {
                    Progress::Planned(k) => planned.fetch_add(k, Ordering::Relaxed),
                    Progress::Done => done.fetch_add(1, Ordering::Relaxed),
                };
            })
            .unwrap();
        assert_eq!(
            planned.load(Ordering::Relaxed),
            done.load(Ordering::Relaxed)
        );
        (planned.load(Ordering::Relaxed), found.idle)
    };
    let fleet = common::detector("warehouse64");
    let mut zone = fleet;
    zone.scope = CounterfactualScope::Zone;
    let (whole, idle) = planned(fleet);
    assert_eq!(idle, vec![1, 2, 44]);
    // Evaluation, then a knockout and a forced-work episode per idle robot and seed.
    assert_eq!(whole, 2 + 2 * 3 * 2);
    let homes: std::collections::BTreeSet<usize> = (idle.iter())
        .map(|&r| statics.zones.home(RobotId::new(r)).index())
        .collect();
    assert_eq!(homes.len(), 2);
    assert_eq!(planned(zone).0, whole + homes.len() * 2);
}

/// A warehouse16-zoned zone's state length, its order slots and the length of a robot's block
/// in it (its 8 robots' blocks, 3 numbers an order slot, a claim a pad, 3 zone features).
fn zone_state_shape(statics: &Statics, env: &WarehouseEnv) -> (usize, usize, usize) {
    let zd = env
        .neighbourhood_state_dim()
        .expect("two zones of one shape");
    let max_pending = statics.config().orders.max_pending;
    let pads = statics.zones.pads(ZoneId::new(0)).len();
    let per_robot = (zd - 3 * max_pending - pads - 3) / 8;
    assert_eq!(8 * per_robot + 3 * max_pending + pads + 3, zd);
    (zd, max_pending, per_robot)
}

/// A zone's state is its own robots, orders and pads in the zone's frame: on
/// warehouse16-zoned (two copies of warehouse8's floor) both zones' robots start at the same
/// place in their frames, and each zone's pending-order count is its own.
#[test]
fn a_zones_state_lists_its_robots_orders_and_pads_in_its_own_frame() {
    let statics = common::statics("warehouse16-zoned");
    let mut env = WarehouseEnv::new(Arc::clone(&statics), 3);
    let (zd, max_pending, per_robot) = zone_state_shape(&statics, &env);
    let mut state = vec![0.0; env.state_dim()];
    let mut zone = [vec![0.0; zd], vec![0.0; zd]];
    let read = |env: &WarehouseEnv, state: &mut Vec<f32>, zone: &mut [Vec<f32>; 2]| {
        env.global_state(state);
        for (z, out) in zone.iter_mut().enumerate() {
            env.neighbourhood_state(state, z, out);
        }
    };
    read(&env, &mut state, &mut zone);
    for r in 0..8 {
        for k in 0..2 {
            let (a, b) = (zone[0][r * per_robot + k], zone[1][r * per_robot + k]);
            assert!(
                (a - b).abs() < 1e-5,
                "robot {r} coordinate {k}: {a} and {b}"
            );
            assert!((0.0..=1.0).contains(&a), "robot {r} coordinate {k}: {a}");
        }
    }
    let mut events = Vec::new();
    let mut seen_orders = 0;
    for _ in 0..60 {
        let actions: Vec<usize> = (0..16)
            .map(|i| {
                let mask = env.available_actions(i);
                mask.iter().next().expect("an action")
            })
            .collect();
        env.step(&actions, &mut events).unwrap();
        if env.is_done() {
            break;
        }
        read(&env, &mut state, &mut zone);
        for (z, out) in zone.iter().enumerate() {
            let pending = env.world().pending_in(ZoneId::new(z));
            let fraction = (pending as f32 / max_pending as f32).min(1.0);
            assert_eq!(out[zd - 3], fraction, "zone {z}'s pending orders");
            assert_eq!(out[zd - 1], state[state.len() - 1], "the time remaining");
            let slots = &out[8 * per_robot..8 * per_robot + 3 * max_pending];
            let listed = slots.chunks(3).filter(|s| s[0] == 1.0).count();
            assert_eq!(listed, pending.min(max_pending), "zone {z}'s order slots");
            // Each of the zone's pending orders at its pick face's place in the zone's frame.
            let layout = &statics.scenario.layout;
            let ((x0, y0), (w, h)) = statics.config().zones.frame(z, layout.width, layout.height);
            let orders = env.world().orders();
            let own = orders.pending_in(ZoneId::new(z));
            for (slot, &order) in own.iter().take(max_pending).enumerate() {
                let (x, y) = orders.get(order).face.center();
                let s = &slots[3 * slot..3 * slot + 3];
                let expected = [((x as f64 - x0) / w) as f32, ((y as f64 - y0) / h) as f32];
                assert!(
                    (s[1] - expected[0]).abs() < 1e-4 && (s[2] - expected[1]).abs() < 1e-4,
                    "zone {z} slot {slot}: {s:?}, its pick face at {expected:?}"
                );
                seen_orders += 1;
            }
            // Its pads' claims and free fraction.
            let (free, total) = env.world().home_pads(RobotId::new(8 * z));
            let claims = &out[8 * per_robot + 3 * max_pending..zd - 3];
            assert_eq!(claims.len(), total, "zone {z}'s pads");
            let unclaimed = claims.iter().filter(|&&c| c == 0.0).count();
            assert_eq!(unclaimed, free, "zone {z}'s free pads");
            assert_eq!(
                out[zd - 2],
                free as f32 / total as f32,
                "zone {z}'s free fraction"
            );
        }
    }
    assert!(seen_orders > 50, "{seen_orders} orders seen");
}

/// COMA's zone critic, regressing the team's return or the zone's own, gives robot i an
/// advantage that reads robot i's zone only: the other zone's actions changed, its advantages
/// stay as they were, to the bit, while the changed zone's move.
#[test]
fn the_zone_critics_advantages_read_the_choosers_zone_only() {
    for heads in [CriticHeads::Zones, CriticHeads::ZonesLocal] {
        zone_critic_reads_the_choosers_zone_only(heads);
    }
}

/// warehouse16-zoned's training settings with the critic's `heads`, its environment, a
/// uniform fleet, and the length of a robot's block of the global state (the robots' blocks
/// lead it, one per robot).
fn zoned16(heads: CriticHeads) -> (TrainSettings, WarehouseEnv, ActorFleet, usize) {
    let statics = common::statics("warehouse16-zoned");
    let mut settings = TrainSettings::new(&statics, &common::training("warehouse16-zoned"), 5);
    settings.critic.heads = heads;
    let env = WarehouseEnv::new(Arc::clone(&statics), 0);
    let fleet = ActorFleet::new(&env, 0, false, "uniform", 5);
    let (_, _, per_robot) = zone_state_shape(&statics, &env);
    (settings, env, fleet, per_robot)
}

fn zone_critic_reads_the_choosers_zone_only(heads: CriticHeads) {
    let (settings, env, fleet, per_robot) = zoned16(heads);
    let batch =
        |seeds: [u64; 2]| collect_batch(&env, &fleet, &seeds.map(|s| (s, sample_seed(s))), false);
    let ctx = |update, fit_critic| common::credit_context(&fleet, &settings, update, fit_critic);
    let state_dim = env.state_dim();
    let mut coma = credit::build(CreditKind::Coma, &env, settings.critic);
    coma.advantages(&batch([31, 32]), &ctx(0, true)).unwrap();
    let before = coma.advantages(&batch([33, 34]), &ctx(1, false)).unwrap();
    // One zone's robots' actions and state blocks changed (position and battery).
    let changed = |robots: std::ops::Range<usize>| {
        let mut b = batch([33, 34]);
        for ep in &mut b.episodes {
            for t in 0..ep.len {
                for i in robots.clone() {
                    let a = &mut ep.actions[t * 16 + i];
                    *a = (*a + 1) % 4;
                    let block = t * state_dim + i * per_robot;
                    for v in &mut ep.states[block..block + 3] {
                        *v = 1.0 - *v;
                    }
                }
            }
        }
        b
    };
    let after = coma.advantages(&changed(8..16), &ctx(1, false)).unwrap();
    let own = coma.advantages(&changed(0..8), &ctx(1, false)).unwrap();
    let zone = |z: usize| {
        move |adv: &Vec<Vec<f32>>| -> Vec<f32> {
            adv.iter()
                .flat_map(|ep| {
                    ep.chunks(16)
                        .flat_map(move |d| d[8 * z..8 * (z + 1)].to_vec())
                })
                .collect()
        }
    };
    assert!(
        zone(0)(&before).iter().any(|&a| a != 0.0),
        "a signal at all"
    );
    assert_eq!(zone(0)(&before), zone(0)(&after), "zone 0 read zone 1");
    assert_ne!(
        zone(1)(&before),
        zone(1)(&after),
        "zone 1's own actions and state count"
    );
    assert_ne!(
        zone(0)(&before),
        zone(0)(&own),
        "zone 0's own actions and state count"
    );
    assert_eq!(zone(1)(&before), zone(1)(&own), "zone 1 read zone 0");
}

/// Each zone's part of the team reward is what the world kept to that zone earns: on a floor
/// a wall divides, zone 0's part of every step of the whole world's reward is the reward of the
/// same step in the world kept to zone 0, and the parts sum to the whole world's reward.
#[test]
fn a_zones_part_of_the_reward_is_what_the_world_kept_to_it_earns() {
    let dir = common::TempDir::new("zone-earnings");
    let statics = common::walled_halves(&dir);
    let mut whole = WarehouseEnv::new(Arc::clone(&statics), 5);
    whole.reset(5);
    let mut kept = whole.clone();
    kept.keep_neighbourhood(0);
    let first = |env: &WarehouseEnv| -> Vec<usize> {
        (0..16)
            .map(|i| env.available_actions(i).iter().next().unwrap())
            .collect()
    };
    let (mut before, mut after) = ([0.0; 2], [0.0; 2]);
    let (mut events, mut steps, mut earned) = (Vec::new(), 0, [0.0; 2]);
    while !whole.is_done() {
        assert!(whole.neighbourhood_earnings(&mut before));
        let t = whole.step(&first(&whole), &mut events).unwrap();
        let k = kept.step(&first(&kept), &mut events).unwrap();
        whole.neighbourhood_earnings(&mut after);
        let parts = [after[0] - before[0], after[1] - before[1]];
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()));
        assert!(
            close(parts[0], k.reward),
            "step {steps}: {parts:?}, kept {}",
            k.reward
        );
        assert!(
            close(parts[0] + parts[1], t.reward),
            "step {steps}: {parts:?}, {}",
            t.reward
        );
        (earned[0], earned[1]) = (earned[0] + parts[0].abs(), earned[1] + parts[1].abs());
        steps += 1;
    }
    assert!(
        earned[0] > 1.0 && earned[1] > 1.0,
        "both zones earned: {earned:?}"
    );
    // The recorder keeps the split where there is one to keep.
    let fleet = ActorFleet::new(&whole, 0, false, "uniform", 5);
    let batch = collect_batch(&whole, &fleet, &[(7, sample_seed(7))], false);
    let ep = &batch.episodes[0];
    assert_eq!(ep.zone_rewards.len(), 2 * ep.len);
    for z in 0..2 {
        assert_eq!(batch.zone_rewards(0, z).unwrap().len(), ep.len);
    }
    let one_zone = WarehouseEnv::new(common::statics("warehouse8"), 0);
    let fleet = ActorFleet::new(&one_zone, 0, false, "uniform", 5);
    let batch = collect_batch(&one_zone, &fleet, &[(7, sample_seed(7))], false);
    assert!(
        batch.episodes[0].zone_rewards.is_empty(),
        "one zone: the team's reward"
    );
}

/// `shared-td` with `critic_heads = "zones-local"` makes each zone a team of its own: every
/// robot of a zone that chooses at a decision gets the zone's one signal, and the other zone's
/// reward and robots' state blocks changed leave it as it was, to the bit, while the changed
/// zone's moves.
#[test]
fn the_zone_local_shared_signal_is_each_zones_own_return_less_its_value() {
    let (settings, env, fleet, per_robot) = zoned16(CriticHeads::ZonesLocal);
    let batch =
        |seeds: [u64; 2]| collect_batch(&env, &fleet, &seeds.map(|s| (s, sample_seed(s))), false);
    let ctx = |update, fit_critic| common::credit_context(&fleet, &settings, update, fit_critic);
    let state_dim = env.state_dim();
    let mut module = credit::build(CreditKind::SharedTd, &env, settings.critic);
    module.advantages(&batch([31, 32]), &ctx(0, true)).unwrap();
    let original = batch([33, 34]);
    let before = module.advantages(&original, &ctx(1, false)).unwrap();
    // Zone 1's (robots 8..16) reward raised and its robots' positions and batteries moved.
    let mut changed = batch([33, 34]);
    for ep in &mut changed.episodes {
        for t in 0..ep.len {
            ep.rewards[t] += 1.0;
            ep.zone_rewards[t * 2 + 1] += 1.0;
            for i in 8..16 {
                let block = t * state_dim + i * per_robot;
                for v in &mut ep.states[block..block + 3] {
                    *v = 1.0 - *v;
                }
            }
        }
    }
    let after = module.advantages(&changed, &ctx(1, false)).unwrap();
    let zone = |adv: &Vec<Vec<f32>>, z: usize| -> Vec<f32> {
        (adv.iter())
            .flat_map(|ep| {
                ep.chunks(16)
                    .flat_map(move |d| d[8 * z..8 * (z + 1)].to_vec())
            })
            .collect()
    };
    assert_eq!(zone(&before, 0), zone(&after, 0), "zone 0 read zone 1");
    assert_ne!(
        zone(&before, 1),
        zone(&after, 1),
        "zone 1's own reward and state count"
    );
    // One signal per zone and decision, for every robot of the zone that chose.
    let (mut differ, mut signals) = (false, 0);
    for (e, adv) in before.iter().enumerate() {
        for (t, d) in adv.chunks(16).enumerate() {
            let mut of_zone = [None; 2];
            for i in (0..16).filter(|&i| original.mask(e, t, i).is_choice()) {
                let a = d[i];
                let seen = of_zone[i / 8].get_or_insert(a);
                assert_eq!(*seen, a, "episode {e} decision {t} robot {i}");
                signals += usize::from(a != 0.0);
            }
            differ |= matches!(of_zone, [Some(a), Some(b)] if a != b);
        }
    }
    assert!(
        signals > 0 && differ,
        "a signal per zone: {signals} nonzero, zones differ: {differ}"
    );
}
