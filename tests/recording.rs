//! rerun recordings: read back and checked, and recording leaves the results unchanged.
#![cfg(feature = "record")]

use crate::common;

use common::{TempDir, fails, fleetcredit, stderr};
use fleetcredit::credit::CreditKind;
use fleetcredit::detect::detect;
use fleetcredit::env::WarehouseEnv;
use fleetcredit::jobs::compare::{Compare, Comparison, Progress};
use fleetcredit::policy::{ScriptedKind, ScriptedPolicy};
use fleetcredit::record::{EpisodeCapture, Recorder, StateCode};
use fleetcredit::rollout::Batch;
use fleetcredit::train::UpdateLog;
use rerun::log::{Chunk, LogMsg};
use std::collections::BTreeMap;
use std::sync::Arc;

/// Rows per entity path, and the values of every Scalars entity, in the recording; the text
/// of its blueprints (view names, contents) and the applications it holds.
struct Decoded {
    rows: BTreeMap<String, usize>,
    scalars: BTreeMap<String, Vec<f64>>,
    /// The colours (RGBA) of each entity's series lines, series points and state lanes.
    colors: BTreeMap<String, Vec<u32>>,
    blueprints: String,
    /// The blueprint's entity paths (views, containers, their properties).
    blueprint_paths: Vec<String>,
    applications: Vec<String>,
}

fn decode(messages: Vec<LogMsg>) -> Decoded {
    let scalar_id = rerun::Scalars::descriptor_scalars().component;
    let color_ids = [
        rerun::SeriesLines::descriptor_colors().component,
        rerun::SeriesPoints::descriptor_colors().component,
        rerun::StateConfiguration::descriptor_colors().component,
    ];
    let mut rows = BTreeMap::new();
    let mut scalars: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut colors: BTreeMap<String, Vec<u32>> = BTreeMap::new();
    let mut blueprints = String::new();
    let mut blueprint_paths = Vec::new();
    let mut applications = Vec::new();
    for msg in messages {
        if let LogMsg::SetStoreInfo(info) = &msg {
            let id = &info.info.store_id;
            applications.push(format!("{:?} {}", id.kind(), id.application_id()));
        }
        if let LogMsg::ArrowMsg(store, arrow) = msg {
            let chunk = Chunk::from_arrow_msg(&arrow).expect("a valid chunk");
            if store.kind() == rerun::StoreKind::Blueprint {
                blueprint_paths.push(chunk.entity_path().to_string());
                for c in chunk.components().values() {
                    blueprints += &format!("{:?}\n", c.list_array);
                }
                continue;
            }
            let path = chunk
                .entity_path()
                .to_string()
                .trim_start_matches('/')
                .to_string();
            *rows.entry(path.clone()).or_default() += chunk.num_rows();
            for values in chunk.iter_slices::<f64>(scalar_id) {
                scalars
                    .entry(path.clone())
                    .or_default()
                    .extend_from_slice(values);
            }
            for id in color_ids {
                for values in chunk.iter_slices::<u32>(id) {
                    colors
                        .entry(path.clone())
                        .or_default()
                        .extend_from_slice(values);
                }
            }
        }
    }
    Decoded {
        rows,
        scalars,
        colors,
        blueprints,
        blueprint_paths,
        applications,
    }
}

/// The main job on warehouse8 for one module, briefly trained from training seed `seed` and
/// evaluated from seed `seed`, capturing the episodes.
fn compare(
    module: CreditKind,
    eval_episodes: usize,
    seed: u64,
    progress: &mut impl Progress,
) -> Comparison {
    let statics = common::statics("warehouse8");
    let mut experiment = common::experiment("warehouse8");
    experiment.training.credit = vec![module];
    experiment.training.episodes = 4;
    experiment.budgets = vec![4];
    experiment.training.eval_episodes = eval_episodes;
    experiment.eval_seed = seed;
    experiment.seeds = fleetcredit::experiment::Seeds::one(seed).unwrap();
    // The heuristic and the module (reference fleets are recorded the same way).
    experiment.references.clear();
    Compare {
        statics: &statics,
        experiment: &experiment,
        stored: None,
        capture: true,
        episode_shapley: None,
    }
    .run(progress)
}

/// Training curves into the recording, as the main job draws them.
struct Curves<'a>(&'a mut Recorder);

impl Progress for Curves<'_> {
    fn update(&mut self, module: CreditKind, log: &UpdateLog, _: &Batch<WarehouseEnv>) {
        self.0
            .training_point(module.name(), log.episodes, log.mean_return, 0.0, 0.0)
    }
}

#[test]
fn the_recorded_episode_is_the_evaluated_one() {
    // The capture watches the evaluation itself: its last completed count and its rewards are
    // the report's first episode.
    let comparison = compare(CreditKind::Shared, 2, 3, &mut ());
    assert_eq!(comparison.captured.len(), 2);
    for (fleet, captured) in comparison.report.fleets.iter().zip(&comparison.captured) {
        let first = &fleet.per_episode[0];
        let team = &captured.episode.team;
        assert_eq!(first.seed, 3);
        assert_eq!(
            team.completed.last().copied(),
            Some(first.orders_completed as f64),
            "{}",
            fleet.name
        );
        let total: f64 = team.reward.iter().sum();
        assert!((total - first.team_return).abs() < 1e-9, "{}", fleet.name);
        let flagged: Vec<usize> = captured.flags.iter().map(|f| f.robot).collect();
        assert_eq!(flagged, fleet.freeloaders);
    }
}

/// A scripted fleet's first warehouse8 episode (seed 1), captured while the detector
/// evaluates it (with knockout episodes if `knockout`).
fn scripted_capture(
    statics: &Arc<fleetcredit::sim::Statics>,
    policy: &ScriptedPolicy,
    knockout: bool,
) -> (EpisodeCapture, fleetcredit::detect::Detection) {
    let mut capture = Some(EpisodeCapture::new(&WarehouseEnv::new(
        Arc::clone(statics),
        1,
    )));
    let detection = detect(
        statics,
        common::detector("warehouse8"),
        policy,
        &[1],
        knockout,
        &mut capture,
    )
    .unwrap();
    (capture.expect("the capture is kept"), detection)
}

#[test]
fn a_recording_has_every_entity_one_pose_per_robot_and_step_and_the_flagged_robots() {
    let statics = common::statics("warehouse8");
    let n = statics.config().robots.count;
    let steps = statics.episode_ticks as usize;
    let (mut recorder, storage) = Recorder::in_memory();

    // A scripted fleet with two forced loiterers, captured while the detector evaluates it.
    let loiter = ScriptedPolicy {
        loiter: vec![2, 5],
        ..ScriptedPolicy::new(ScriptedKind::Heuristic, &common::heuristic("warehouse8"))
    };
    let (capture, detection) = scripted_capture(&statics, &loiter, true);
    assert_eq!(detection.freeloaders, vec![2, 5]);
    let layout = &statics.scenario.layout;
    recorder.episode(layout, "loiter", &capture, &detection.flags(), None);

    // A (briefly) trained COMA fleet with its credit signal, as the main job records it.
    let comparison = compare(CreditKind::Coma, 1, 1, &mut Curves(&mut recorder));
    let coma = &comparison.captured[1];
    assert_eq!(coma.root, "coma");
    let credit = coma.credit.as_ref().unwrap().as_ref().unwrap();
    recorder.episode(layout, "coma", &coma.episode, &coma.flags, Some(credit));
    recorder.finish().expect("an in-memory recording finishes");
    let decoded = decode(storage.take());

    for root in ["loiter", "coma"] {
        for layer in [
            "walls",
            "racks",
            "pack_station",
            "pick_faces",
            "drop_points",
            "charging_pads",
        ] {
            assert!(
                decoded.rows.contains_key(&format!("{root}/world/{layer}")),
                "{root}/world/{layer} missing"
            );
        }
        for path in ["orders/pending", "team/reward", "team/completed", "events"] {
            assert!(
                decoded.rows.contains_key(&format!("{root}/{path}")),
                "{root}/{path} missing"
            );
        }
        let mut poses = 0;
        for id in 0..n {
            for leaf in ["footprint", "body", "heading", "path", "battery", "state"] {
                assert!(
                    decoded
                        .rows
                        .contains_key(&format!("{root}/robots/{id}/{leaf}")),
                    "{root}/robots/{id}/{leaf} missing"
                );
            }
            poses += decoded.rows[&format!("{root}/robots/{id}/footprint")];
        }
        assert_eq!(
            poses,
            n * (steps + 1),
            "{root}: one footprint per robot at 0 s and after every physics tick"
        );
    }
    assert!(
        (0..n).any(|id| decoded
            .rows
            .contains_key(&format!("coma/robots/{id}/credit"))),
        "the credit signal is recorded"
    );
    // The file opens as a comparison: a blueprint for the episodes naming every fleet's views,
    // and the training curves in a recording of their own with theirs.
    for view in [
        "maps",
        "loiter battery",
        "coma battery",
        "loiter state",
        "coma credit",
        "coma team reward",
        "loiter orders completed",
        "loiter events",
        "training return",
        "training orders_per_hour",
        "training freeloaders",
    ] {
        assert!(decoded.blueprints.contains(view), "no view named {view:?}");
    }
    assert!(
        !decoded.blueprints.contains("loiter credit"),
        "a scripted fleet has no credit"
    );
    // Every episode plot (battery and team reward and orders for both fleets, credit for
    // COMA's) shows the whole episode, with no legend over it.
    for property in ["TimeAxis", "PlotLegend"] {
        let n = decoded
            .blueprint_paths
            .iter()
            .filter(|p| p.ends_with(&format!("/{property}")))
            .count();
        assert_eq!(n, 7, "{property} on every episode plot");
    }
    for app in [
        "Recording fleetcredit",
        "Recording fleetcredit-training",
        "Blueprint fleetcredit",
    ] {
        assert!(
            decoded.applications.iter().any(|a| a == app),
            "{app} missing from {:?}",
            decoded.applications
        );
    }
    for id in 0..n {
        assert!(
            decoded
                .rows
                .contains_key(&format!("coma/robots/{id}/phase"))
        );
    }
    for name in ["return", "orders_per_hour", "freeloaders"] {
        assert!(decoded.rows.contains_key(&format!("training/coma/{name}")));
    }
    // Colours: a robot's series have its palette colour in every fleet, neighbours differ;
    // a module's training curves have its colour; the state lanes have the map's colours.
    let rgba = |[r, g, b]: [u8; 3]| u32::from_be_bytes([r, g, b, 255]);
    for id in 0..n {
        let want = vec![rgba(fleetcredit::palette::robot(id))];
        for root in ["loiter", "coma"] {
            assert_eq!(decoded.colors[&format!("{root}/robots/{id}/battery")], want);
        }
        assert_eq!(decoded.colors[&format!("coma/robots/{id}/credit")], want);
        assert_ne!(want[0], rgba(fleetcredit::palette::robot(id + 1)));
        let lanes = &decoded.colors[&format!("coma/robots/{id}/phase")];
        assert_eq!(
            *lanes,
            StateCode::ALL.map(|c| rgba(c.rgb())).to_vec(),
            "the lane colours are the map's"
        );
    }
    // A fleet's colour, made visible on the viewer's dark background, for its training
    // curves and its team series.
    let fleet = |name| {
        vec![rgba(fleetcredit::palette::on_dark(
            fleetcredit::palette::fleet(name),
        ))]
    };
    assert_eq!(decoded.colors["training/coma/return"], fleet("coma"));
    for root in ["loiter", "coma"] {
        for leaf in ["reward", "completed"] {
            assert_eq!(decoded.colors[&format!("{root}/team/{leaf}")], fleet(root));
        }
    }
    let freeloader = StateCode::Freeloader as u8 as f64;
    for id in 0..n {
        let states = &decoded.scalars[&format!("loiter/robots/{id}/state")];
        let flagged = [2, 5].contains(&id);
        assert_eq!(
            states.iter().all(|&s| s == freeloader),
            flagged,
            "robot {id}: states {:?}",
            &states[..5]
        );
        assert!(flagged || states.iter().all(|&s| s != freeloader));
    }
}

#[test]
fn recording_does_not_change_the_report() {
    let dir = TempDir::new("record-same");
    let (a, b, rrd) = (
        dir.path().join("a.json"),
        dir.path().join("b.json"),
        dir.path().join("run.rrd"),
    );
    let base = [
        "--scenario",
        "warehouse8",
        "--budgets",
        "6",
        "--eval-episodes",
        "1",
        "--credit",
        "shared,coma",
    ];
    let plain = fleetcredit(&[&base[..], &["--json", a.to_str().unwrap()]].concat());
    let recorded = fleetcredit(
        &[
            &base[..],
            &[
                "--json",
                b.to_str().unwrap(),
                "--record",
                rrd.to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    assert!(
        plain.status.success() && recorded.status.success(),
        "{}",
        stderr(&recorded)
    );
    let strip = |p: &std::path::Path| {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        for f in v["fleets"].as_array_mut().unwrap() {
            f.as_object_mut().unwrap().remove("train_seconds");
        }
        v
    };
    assert_eq!(strip(&a), strip(&b), "the report changed when recording");
    assert!(
        std::fs::metadata(&rrd).unwrap().len() > 10_000,
        "the .rrd file was written"
    );
}

#[test]
fn an_unwritable_recording_path_fails_before_anything_runs() {
    let dir = TempDir::new("bad-rrd");
    let policies = dir.path().join("policies");
    let err = fails(&[
        "--record",
        "/no-such-dir/run.rrd",
        "--save-policy",
        policies.to_str().unwrap(),
    ]);
    assert!(
        err.contains("cannot record to /no-such-dir/run.rrd"),
        "{err}"
    );
    assert!(
        !policies.exists(),
        "the recording path is checked before anything is written or trained"
    );
}

#[test]
fn fidelity_curves_are_recorded_per_module_and_truth_with_a_view_of_their_own() {
    let (mut recorder, storage) = Recorder::in_memory();
    for (episodes, value) in [(8, 0.25), (16, 0.5)] {
        recorder.fidelity_point(
            "coma",
            episodes,
            &[("aristocrat", value), ("shapley", -value)],
        );
    }
    recorder.finish().expect("the recording finishes");
    let decoded = decode(storage.take());
    assert_eq!(
        decoded.scalars["training/coma/fidelity/aristocrat"],
        vec![0.25, 0.5]
    );
    assert_eq!(
        decoded.scalars["training/coma/fidelity/shapley"],
        vec![-0.25, -0.5]
    );
    for truth in ["aristocrat", "shapley"] {
        assert!(
            decoded
                .blueprints
                .contains(&format!("fidelity against {truth}")),
            "a plot of its own for {truth}"
        );
    }
    // Only the training curves were recorded: no empty episode recording beside them.
    let mut stores = decoded.applications.clone();
    stores.dedup();
    assert_eq!(
        stores,
        vec![
            "Recording fleetcredit-training",
            "Blueprint fleetcredit-training"
        ]
    );
    assert!(
        !decoded.blueprints.contains("training return"),
        "no view for curves that were not logged"
    );
}

#[test]
fn a_run_without_training_records_no_training_recording() {
    let statics = common::statics("warehouse8");
    let (mut recorder, storage) = Recorder::in_memory();
    let heuristic = ScriptedPolicy::new(ScriptedKind::Heuristic, &common::heuristic("warehouse8"));
    let (capture, detection) = scripted_capture(&statics, &heuristic, false);
    let layout = &statics.scenario.layout;
    recorder.episode(layout, "heuristic", &capture, &detection.flags(), None);
    recorder.finish().expect("an in-memory recording finishes");
    let decoded = decode(storage.take());
    let mut stores = decoded.applications.clone();
    stores.dedup();
    assert_eq!(
        stores,
        vec!["Recording fleetcredit", "Blueprint fleetcredit"]
    );
    // Every robot has its body on the map, from 0 s (where the file opens) to the end.
    let n = statics.config().robots.count;
    let ticks = statics.episode_ticks as usize;
    for id in 0..n {
        assert_eq!(
            decoded.rows[&format!("heuristic/robots/{id}/body")],
            ticks + 1
        );
    }
}
