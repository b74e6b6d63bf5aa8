//! The source chapter's effort game, reproduced honestly.

use crate::common;
use fleetcredit::credit::{self, CreditContext, CreditKind, CriticHeads, CriticSettings};
use fleetcredit::effort::{
    Baseline, EFFORT, EffortGame, NOOP, chapter_learner, module_learner, scaling_study,
};
use fleetcredit::env::MultiAgentEnv;
use fleetcredit::experiment::{Loaded, Request};
use fleetcredit::policy::ActorFleet;
use fleetcredit::rollout::{Batch, Episode};
use fleetcredit::scenario::CounterfactualScope;
use fleetcredit::scenario::{EffortConfig, ScalingConfig, StudyMethod};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A bundled effort scenario with its default experiment.
fn load(scenario: &str) -> Loaded {
    fleetcredit::experiment::load(&Request {
        scenario,
        experiment: None,
        overrides: &[],
    })
    .unwrap()
}

fn effort4() -> EffortConfig {
    match load("effort4") {
        Loaded::Effort(c) => c,
        other => panic!("effort4 is an effort game, not {other:?}"),
    }
}

/// The bundled team-size study cut to one team size, one budget and `methods`.
fn study(agents: usize, steps: usize, methods: &[CreditKind]) -> ScalingConfig {
    let mut config = match load("effort-scaling") {
        Loaded::EffortScaling(c) => c,
        other => panic!("effort-scaling is the team-size study, not {other:?}"),
    };
    config.agents = vec![agents];
    config.steps = vec![steps];
    config.methods = methods.iter().map(|&m| StudyMethod::Module(m)).collect();
    config
}

/// The chapter's learner on effort4 with `baseline`, seed 0.
fn chapter(c: &EffortConfig, baseline: Baseline) -> Vec<f64> {
    let game = EffortGame::from_config(&c.game);
    chapter_learner(&game, c.training.steps, c.training.lr, baseline, 0)
}

#[test]
fn the_chapters_learner_never_moves_its_logits() {
    let p = chapter(&effort4(), Baseline::ChapterMeanOverAgents);
    assert!(
        p.iter().all(|&x| x == 0.5),
        "{p:?}: the advantage minus its own mean is identically zero"
    );
}

#[test]
fn an_honest_shared_baseline_learns_the_four_agent_game() {
    let c = effort4();
    // Learning the game means the useful agent works and the three freeloaders do not.
    let p = chapter(&c, Baseline::RunningMean);
    assert!(p[0] > 0.9, "running-mean baseline: {p:?}");
    assert!(
        p[1..].iter().all(|&x| x < 0.05),
        "running-mean baseline: {p:?}"
    );
    let p = module_learner(&c, CreditKind::Shared, 0).unwrap();
    assert!(p[0] > 0.9, "shared module: {p:?}");
    assert!(p[1..].iter().all(|&x| x < 0.05), "shared module: {p:?}");
}

#[test]
fn the_difference_learner_separates_the_useful_agent_from_the_freeloaders() {
    let c = effort4();
    let p = module_learner(&c, CreditKind::Difference, 0).unwrap();
    assert!(p[0] > 0.99, "{p:?}");
    assert!(p[1..].iter().all(|&x| x < 0.05), "{p:?}");
}

#[test]
fn coma_separates_the_useful_agent_from_the_freeloaders_on_five_seeds() {
    // Reporting seeds 0..=4; effort4's actor step was chosen on seeds 100..=139.
    let c = effort4();
    for seed in 0..5 {
        let p = module_learner(&c, CreditKind::Coma, seed).unwrap();
        assert!(p[0] > 0.95, "seed {seed}: {p:?}");
        assert!(p[1..].iter().all(|&x| x < 0.05), "seed {seed}: {p:?}");
    }
}

#[test]
fn difference_rewards_are_factored_on_the_effort_game() {
    // Changing only agent i's action moves D_i and the team reward (noise held fixed) the
    // same way.
    let game = EffortGame::new(vec![1.0, 0.1, 0.1, 0.1], 0.25, 0.3);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..200 {
        let actions: Vec<usize> = (0..4)
            .map(|_| if rng.random::<bool>() { EFFORT } else { NOOP })
            .collect();
        let seed: u64 = rng.random();
        let reward = |a: &[usize]| {
            let mut g = game.clone();
            g.reset(seed);
            g.step(a, &mut Vec::new()).unwrap().reward
        };
        // D_i from the difference module itself, on a one-play batch of this joint action.
        let d = |a: &[usize], i: usize| {
            let mut before = game.clone();
            before.reset(seed);
            let episode = Episode {
                seed,
                sample_seed: 0,
                len: 1,
                obs: vec![0.0; 4 * game.obs_dim()],
                states: vec![0.0; 2 * game.state_dim()],
                actions: a.to_vec(),
                masks: (0..4).map(|j| before.available_actions(j)).collect(),
                probs: vec![0.5; 4 * game.n_actions()],
                rewards: vec![reward(a)],
                zone_rewards: Vec::new(),
                snapshots: vec![Some(before.clone())],
                final_env: before,
            };
            let batch = Batch::new(&game, vec![episode]);
            let fleet = ActorFleet::new(&game, 0, false, "uniform", 0);
            let ctx = CreditContext {
                fleet: &fleet,
                gamma: 0.99,
                lambda: 0.8,
                horizon: 1,
                scope: CounterfactualScope::Fleet,
                update: 0,
                fit_critic: false,
            };
            let critic = CriticSettings {
                hidden: 4,
                steps: fleetcredit::credit::critic::CRITIC_STEPS,
                heads: CriticHeads::Shared,
                lr: 1e-3,
                grad_clip: 1.0,
                value_clip: 0.2,
                q: fleetcredit::credit::QSettings::default(),
                seed: 0,
            };
            let mut module = credit::build(CreditKind::Difference, &game, critic);
            module.advantages(&batch, &ctx).unwrap()[0][i] as f64
        };
        let i = rng.random_range(0..4);
        let mut flipped = actions.clone();
        flipped[i] = if actions[i] == EFFORT { NOOP } else { EFFORT };
        let (dr, dd) = (
            reward(&flipped) - reward(&actions),
            d(&flipped, i) - d(&actions, i),
        );
        assert!(
            dr * dd > 0.0 || (dr == 0.0 && dd == 0.0),
            "reward moved {dr}, D_{i} moved {dd}"
        );
    }
}

#[test]
fn the_effort_job_prints_every_method_and_writes_p_effort() {
    let dir = std::env::temp_dir().join(format!("fleetcredit-effort-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("effort.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_fleetcredit"))
        .args(["--scenario", "effort4", "--json", json.to_str().unwrap()])
        .current_dir(common::checkout())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("identically zero"), "{text}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let methods = report["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 5);
    for m in methods {
        assert_eq!(m["p_effort"].as_array().unwrap().len(), 4, "{m}");
    }
    assert_eq!(methods[0]["p_effort"][0], 0.5);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn with_32_agents_comas_useful_agent_keeps_working_and_the_freeloaders_do_not() {
    // The study's critic has one head per agent (`critic_heads = "per-agent"`). With one
    // shared head its hidden layers die and every agent's gap becomes the team's average
    // effect of effort, negative here: the useful agent then stops too (P(effort) 0.004).
    let mut config = study(32, 500, &[CreditKind::Coma]);
    config.seeds = 3;
    let rows = scaling_study(&config, |_| {}).unwrap();
    for row in &rows {
        assert!(
            row.p_agent0 > 0.9,
            "seed {}: useful agent {:.3}",
            row.seed,
            row.p_agent0
        );
    }
    let freeloaders = rows.iter().map(|r| r.p_others).sum::<f64>() / rows.len() as f64;
    assert!(
        freeloaders < 0.1,
        "freeloaders' mean P(effort) {freeloaders:.3}"
    );
}

#[test]
fn first_seed_moves_the_study_s_seeds_and_is_bounded() {
    use fleetcredit::scenario::Override;
    let with_first_seed = |first: i64| {
        let o = [
            Override::new("first_seed", toml::Value::Integer(first)),
            Override::new("seeds", toml::Value::Integer(2)),
        ];
        fleetcredit::experiment::load(&Request {
            scenario: "effort-scaling",
            experiment: None,
            overrides: &o,
        })
    };
    let mut config = match with_first_seed(7).unwrap() {
        Loaded::EffortScaling(c) => c,
        other => panic!("effort-scaling is the team-size study, not {other:?}"),
    };
    config.agents = vec![2];
    config.steps = vec![5];
    config.methods = vec![StudyMethod::RunningMean];
    let seeds: Vec<u64> = scaling_study(&config, |_| {})
        .unwrap()
        .iter()
        .map(|r| r.seed)
        .collect();
    assert_eq!(seeds, vec![7, 8]);
    let err = with_first_seed(4294967295).unwrap_err().to_string();
    assert!(err.contains("first_seed") && err.contains("2^32"), "{err}");
}

#[test]
fn with_128_agents_and_500_plays_shared_freeloaders_work_more_than_difference_ones() {
    let config = study(128, 500, &[CreditKind::Shared, CreditKind::Difference]);
    let rows = scaling_study(&config, |_| {}).unwrap();
    let mean = |m: CreditKind| {
        let ps: Vec<f64> = rows
            .iter()
            .filter(|r| r.method == StudyMethod::Module(m))
            .map(|r| r.p_others)
            .collect();
        ps.iter().sum::<f64>() / ps.len() as f64
    };
    let (shared, difference) = (mean(CreditKind::Shared), mean(CreditKind::Difference));
    assert!(
        shared > difference,
        "freeloaders' P(effort): shared {shared:.4}, difference {difference:.4}"
    );
}

/// `fleetcredit effort` runs effort4 by default, as `--scenario effort4` does.
#[test]
fn the_effort_subcommand_runs_the_chapters_game() {
    let plain = common::fleetcredit(&["--scenario", "effort4"]);
    let sub = common::fleetcredit(&["effort"]);
    assert!(plain.status.success() && sub.status.success());
    assert_eq!(common::stdout(&plain), common::stdout(&sub));
}

/// Ctrl-C during `--scenario effort4`: the methods finished before it are printed and
/// reported as partial, the run exits non-zero, and no method after it is reported untrained.
#[test]
fn an_interrupt_stops_the_effort_game_and_marks_the_report_partial() {
    use std::process::{Command, Stdio};
    let dir = common::TempDir::new("effort-sigint");
    let json = dir.path().join("effort.json");
    let child = Command::new(env!("CARGO_BIN_EXE_fleetcredit"))
        .args([
            "--scenario",
            "effort4",
            "--set",
            "training.steps=10000000",
            "--json",
        ])
        .arg(&json)
        .current_dir(common::checkout())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let out = child.wait_with_output().unwrap();
    assert!(!out.status.success(), "an interrupted run exits non-zero");
    assert!(String::from_utf8_lossy(&out.stderr).contains("interrupted"));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["partial"], true);
    // 10^7 plays of a learner take far longer than 1.5 s: the modules never finished.
    let names: Vec<&str> = report["methods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert!(
        !names.contains(&"coma"),
        "an unfinished module is not reported: {names:?}"
    );
}

/// Whether a method's P(effort) per agent is the game's right answer: the useful agent works
/// and the three freeloaders do not.
fn right_answer(p: &[f64]) -> bool {
    p[0] > 0.95 && p[1..].iter().all(|&x| x < 0.05)
}

#[test]
fn the_fields_baselines_learn_the_four_agent_game_on_tuning_seeds() {
    // MAPPO, IPPO, VDN and QMIX at effort4's settings, on its tuning seeds 100..=102. The
    // value-decomposition modules take 16 minibatch steps a play, so they get 400 plays
    // instead of 8,000 (a budget that keeps the test short; they learn the game well before).
    let mut c = effort4();
    for kind in [
        CreditKind::Mappo,
        CreditKind::Ippo,
        CreditKind::Vdn,
        CreditKind::Qmix,
    ] {
        c.training.steps = match kind {
            CreditKind::Vdn | CreditKind::Qmix => 400,
            _ => 8000,
        };
        for seed in 100..=102 {
            let p = module_learner(&c, kind, seed).unwrap();
            assert!(right_answer(&p), "{kind}, seed {seed}: {p:?}");
        }
    }
}

#[test]
fn learned_shapley_credit_learns_the_four_agent_game_at_its_own_settings() {
    // At its [training.modules.shapley-q] step sizes (experiments/effort4.toml), on tuning
    // seeds 100..=109: 9 of the 10 learn the game there, 3 at the shared step sizes.
    let c = effort4();
    let learned = (100..110)
        .filter(|&seed| right_answer(&module_learner(&c, CreditKind::ShapleyQ, seed).unwrap()))
        .count();
    assert!(learned >= 8, "{learned} of 10 tuning seeds");
    let mut shared = c.clone();
    shared.training.modules.clear();
    let at_shared = (100..110)
        .filter(|&seed| right_answer(&module_learner(&shared, CreditKind::ShapleyQ, seed).unwrap()))
        .count();
    assert!(
        at_shared < learned,
        "{at_shared} at the shared settings, {learned} at its own"
    );
}
