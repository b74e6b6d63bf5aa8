//! The main job as a user runs it: train, evaluate, compare; store and reuse fleets; and what
//! happens when something goes wrong.

use crate::common;

use common::{TempDir, fails, fleetcredit, fleetcredit_in, stderr, stdout, warehouse8_toml};
use serde_json::Value;

/// A quick main job: 8 training episodes per module, 1 evaluation episode.
fn quick(extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "--scenario",
        "warehouse8",
        "--budgets",
        "8",
        "--eval-episodes",
        "1",
    ];
    args.extend_from_slice(extra);
    fleetcredit(&args)
}

#[test]
fn main_job_reports_every_fleet_in_the_json() {
    let dir = TempDir::new("main-json");
    let json = dir.path().join("report.json");
    let out = quick(&["--credit", "shared,coma", "--json", json.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(text.contains("comparison"), "{text}");
    assert!(
        text.starts_with("scenario warehouse8 v2, seed 1, 1 evaluation episodes per fleet"),
        "{text}"
    );
    let report: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["scenario"], "warehouse8");
    assert_eq!(report["version"], 2);
    assert!(report["seed"].is_u64());
    let fleets = report["fleets"].as_array().unwrap();
    let names: Vec<&str> = fleets.iter().map(|f| f["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "heuristic",
            "always-pick",
            "pick-or-park",
            "random",
            "shared",
            "coma"
        ]
    );
    for f in fleets {
        assert!(
            f["orders_per_hour"].is_f64() && f["return"].is_f64() && f["freeloaders"].is_array()
        );
        let robots = f["robots"].as_array().unwrap();
        assert_eq!(robots.len(), 8);
        for r in robots {
            for key in [
                "id",
                "deliveries",
                "idle_fraction",
                "dock_fraction",
                "knockout_marginal",
            ] {
                assert!(!r[key].is_null(), "robot entry lacks {key}: {r}");
            }
        }
        let trained = !["heuristic", "always-pick", "pick-or-park", "random"]
            .contains(&f["name"].as_str().unwrap());
        assert_eq!(f["train_seconds"].is_f64(), trained);
    }
}

#[test]
fn a_saved_fleet_loads_back_and_evaluates_the_same() {
    let dir = TempDir::new("save-load");
    let policies = dir.path().join("policies");
    let (a, b) = (dir.path().join("a.json"), dir.path().join("b.json"));
    let trained = quick(&[
        "--credit",
        "coma",
        "--save-policy",
        policies.to_str().unwrap(),
        "--json",
        a.to_str().unwrap(),
    ]);
    assert!(trained.status.success(), "{}", stderr(&trained));
    assert!(policies.join("coma.json").is_file());
    let loaded = quick(&[
        "--credit",
        "coma",
        "--load-policy",
        policies.to_str().unwrap(),
        "--json",
        b.to_str().unwrap(),
    ]);
    assert!(loaded.status.success(), "{}", stderr(&loaded));
    let read = |p: &std::path::Path| -> Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let (a, b) = (read(&a), read(&b));
    let coma = |r: &Value| -> Value {
        r["fleets"]
            .as_array()
            .unwrap()
            .iter()
            .find(|f| f["name"] == "coma")
            .expect("a coma fleet")
            .clone()
    };
    let (a, b) = (coma(&a), coma(&b));
    assert_eq!(a["robots"], b["robots"]);
    assert_eq!(a["orders_per_hour"], b["orders_per_hour"]);
}

#[test]
fn a_corrupt_policy_file_is_a_clear_error() {
    let dir = TempDir::new("corrupt-policy");
    dir.write("coma.json", "{\"format\": 1, \"fleet\": [1, 2");
    let err = fails(&[
        "--scenario",
        "warehouse8",
        "--credit",
        "coma",
        "--load-policy",
        dir.path().to_str().unwrap(),
    ]);
    assert!(
        err.contains("coma.json") && err.contains("not a fleetcredit policy file"),
        "{err}"
    );
}

#[test]
fn a_policy_for_another_robot_count_is_refused() {
    let dir = TempDir::new("policy-count");
    let policies = dir.path().join("p");
    let saved = quick(&[
        "--credit",
        "shared",
        "--save-policy",
        policies.to_str().unwrap(),
    ]);
    assert!(saved.status.success(), "{}", stderr(&saved));
    let four = dir.write(
        "four.toml",
        &warehouse8_toml().replacen("count = 8", "count = 4", 1),
    );
    let err = fails(&[
        "--scenario",
        four.to_str().unwrap(),
        "--credit",
        "shared",
        "--load-policy",
        policies.to_str().unwrap(),
    ]);
    assert!(
        err.contains("trained for 8 robots, the scenario has 4"),
        "{err}"
    );
}

#[test]
fn an_unknown_credit_module_is_named() {
    let out = quick(&["--credit", "shared,telepathy"]);
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(err.contains("telepathy") && err.contains("coma"), "{err}");
}

#[test]
fn the_default_experiment_is_experiments_warehouse_and_scenarios_hold_no_learning_settings() {
    // One experiment for every warehouse: the scenario files describe the world only.
    let dir = common::checkout().join("scenarios");
    for name in [
        "warehouse2",
        "warehouse4",
        "warehouse8",
        "warehouse16",
        "warehouse32",
    ] {
        let text = std::fs::read_to_string(dir.join(format!("{name}.toml"))).unwrap();
        for table in ["[training]", "[detector]", "[heuristic]"] {
            assert!(!text.contains(table), "{name}.toml has a {table} table");
        }
        assert!(
            !text.lines().any(|l| l.starts_with("seed")),
            "{name}.toml has a seed"
        );
    }
    // warehouse8 without an experiment flag and with --experiment warehouse: the same run.
    let tmp = TempDir::new("default-experiment");
    let run = |experiment: &[&str], json: &str| {
        let json = tmp.path().join(json);
        let mut args = vec![
            "--scenario",
            "warehouse8",
            "--credit",
            "shared",
            "--budgets",
            "2",
            "--eval-episodes",
            "1",
            "--set",
            "episode_s=20",
            "--json",
            json.to_str().unwrap(),
        ];
        args.extend_from_slice(experiment);
        let out = fleetcredit(&args);
        assert!(out.status.success(), "{}", stderr(&out));
        let text = stdout(&out);
        let mut report: Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        for fleet in report["fleets"].as_array_mut().unwrap() {
            // The only figure that may differ between two runs.
            fleet.as_object_mut().unwrap().remove("train_seconds");
        }
        // Everything printed before the comparison (whose rows show training seconds).
        let tables = text[..text.find("comparison (").expect("a comparison")].to_string();
        (tables, report)
    };
    let plain = run(&[], "plain.json");
    let named = run(&["--experiment", "warehouse"], "named.json");
    assert!(
        plain.0.starts_with("scenario warehouse8 v2, seed 1,"),
        "{}",
        plain.0
    );
    assert_eq!(plain, named, "--experiment warehouse is the default");
}

#[test]
fn without_a_scenario_the_main_job_runs_warehouse8_mixed_with_its_own_experiment() {
    let out = fleetcredit(&[
        "--budgets",
        "1",
        "--eval-episodes",
        "1",
        "--set",
        "episode_s=10",
        "--set",
        "references=[]",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(
        text.starts_with("scenario warehouse8-mixed v1, seed 1,"),
        "{text}"
    );
    // experiments/warehouse8-mixed.toml names three modules; warehouse.toml two.
    for module in ["shared", "coma", "difference"] {
        assert!(
            text.contains(&format!("fleet: {module} (")),
            "{module} missing:\n{text}"
        );
    }
}

#[test]
fn the_fields_baselines_train_store_and_load_back_the_same() {
    // `--credit mappo,ippo,vdn,qmix,shapley-q` runs each like any module; a stored value-based
    // fleet keeps its greedy head, so loaded back it evaluates the same.
    let dir = TempDir::new("baselines");
    let policies = dir.path().join("policies");
    let (a, b) = (dir.path().join("a.json"), dir.path().join("b.json"));
    let modules = "mappo,ippo,vdn,qmix,shapley-q";
    let trained = quick(&[
        "--credit",
        modules,
        "--save-policy",
        policies.to_str().unwrap(),
        "--json",
        a.to_str().unwrap(),
    ]);
    assert!(trained.status.success(), "{}", stderr(&trained));
    let text = stdout(&trained);
    for m in modules.split(',') {
        assert!(text.contains(&format!("fleet: {m} ")), "{m}: {text}");
    }
    let stored = std::fs::read_to_string(policies.join("qmix.json")).unwrap();
    assert!(
        stored.contains("greedy"),
        "the stored QMIX fleet names its head"
    );
    let loaded = quick(&[
        "--credit",
        "qmix",
        "--load-policy",
        policies.to_str().unwrap(),
        "--json",
        b.to_str().unwrap(),
    ]);
    assert!(loaded.status.success(), "{}", stderr(&loaded));
    let fleet = |p: &std::path::Path| -> Value {
        let r: Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        r["fleets"]
            .as_array()
            .unwrap()
            .iter()
            .find(|f| f["name"] == "qmix")
            .expect("a qmix fleet")
            .clone()
    };
    let (a, b) = (fleet(&a), fleet(&b));
    assert_eq!(a["robots"], b["robots"]);
    assert_eq!(a["return"], b["return"]);
}

#[test]
fn away_from_the_repository_the_bundled_scenarios_and_experiments_run_the_same() {
    let args = [
        "--scenario",
        "warehouse8-mixed",
        "--budgets",
        "1",
        "--eval-episodes",
        "1",
        "--set",
        "episode_s=10",
        "--set",
        "references=[]",
    ];
    let here = fleetcredit(&args);
    assert!(here.status.success(), "{}", stderr(&here));
    let empty = TempDir::new("bundled-cwd");
    let away = fleetcredit_in(empty.path(), &args);
    assert!(away.status.success(), "{}", stderr(&away));
    // The same scenario, layout and experiment (warehouse8-mixed.toml extends warehouse.toml):
    // the same report, timings aside.
    let strip = |s: String| -> String {
        s.lines()
            .filter(|l| !l.contains(" s ") && !l.contains("time"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(strip(stdout(&here)), strip(stdout(&away)));
    // A scenario file in the working folder's scenarios/ wins over the bundled one.
    std::fs::create_dir_all(empty.path().join("scenarios")).unwrap();
    let text = warehouse8_toml().replace("version = 2", "version = 77");
    assert!(text.contains("version = 77"), "the test edits the version");
    std::fs::write(empty.path().join("scenarios/warehouse8.toml"), text).unwrap();
    let mine = fleetcredit_in(
        empty.path(),
        &[
            "--scenario",
            "warehouse8",
            "--budgets",
            "1",
            "--eval-episodes",
            "1",
            "--set",
            "episode_s=10",
        ],
    );
    assert!(mine.status.success(), "{}", stderr(&mine));
    assert!(
        stdout(&mine).starts_with("scenario warehouse8 v77,"),
        "{}",
        stdout(&mine)
    );
    // A name found nowhere lists the bundle among the places searched.
    let missing = fleetcredit_in(empty.path(), &["--scenario", "warehouse-nope"]);
    assert!(!missing.status.success());
    assert!(
        stderr(&missing).contains("<bundled>/scenarios/warehouse-nope.toml"),
        "{}",
        stderr(&missing)
    );
}

#[test]
fn an_experiment_of_ones_own_anywhere_extends_the_bundled_one() {
    // A folder of the user's own, away from the repository: mine/fast.toml extends
    // "warehouse", found in neither mine/ nor ./experiments/, so the bundled one.
    let dir = TempDir::new("own-experiment");
    std::fs::create_dir_all(dir.path().join("mine")).unwrap();
    std::fs::write(
        dir.path().join("mine/fast.toml"),
        "extends = \"warehouse\"\n[training]\ncredit = [\"shared\"]\nepisodes = 1\n",
    )
    .unwrap();
    let args = [
        "--scenario",
        "warehouse8",
        "--experiment",
        "mine/fast.toml",
        "--eval-episodes",
        "1",
        "--set",
        "episode_s=10",
    ];
    let out = fleetcredit_in(dir.path(), &args);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(
        text.contains("shared") && !text.contains("coma"),
        "its own modules, the rest from warehouse.toml: {text}"
    );
    // A parent found nowhere names the places searched, the bundle last.
    std::fs::write(dir.path().join("mine/fast.toml"), "extends = \"nope\"\n").unwrap();
    let err = stderr(&fleetcredit_in(dir.path(), &args));
    assert!(
        err.contains("experiment 'nope' not found")
            && err.contains("mine/nope.toml")
            && err.contains("<bundled>/experiments/nope.toml"),
        "{err}"
    );
}

#[test]
fn the_value_decomposition_fleets_work_on_the_mixed_warehouse() {
    // VDN and QMIX at the experiment's settings and default-sized budget (80 episodes), on
    // tuning seeds: each fleet delivers well over half the heuristic's orders/hour (summed
    // over the choosers alone, VDN's Q_tot had it park: 27 orders/hour against 545).
    let dir = TempDir::new("value-decomposition");
    let csv = dir.path().join("runs.csv");
    let out = fleetcredit(&[
        "sweep",
        "--scenario",
        "warehouse8-mixed",
        "--credit",
        "vdn,qmix",
        "--budgets",
        "80",
        "--seeds",
        "1..=2",
        "--eval-seed",
        "1",
        "--eval-episodes",
        "4",
        "--set",
        "references=[]",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    let heuristic: f64 = text
        .lines()
        .find_map(|l| l.strip_prefix("heuristic: "))
        .and_then(|l| l.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("the heuristic's orders/hour:\n{text}"));
    let rows = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = rows.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for module in ["vdn", "qmix"] {
        let orders: Vec<f64> = (rows.lines().skip(1))
            .map(|l| l.split(',').collect::<Vec<_>>())
            .filter(|r| r[col("module")] == module)
            .map(|r| r[col("orders_per_hour")].parse().unwrap())
            .collect();
        assert_eq!(orders.len(), 2, "{rows}");
        let mean = orders.iter().sum::<f64>() / 2.0;
        assert!(
            mean > 0.6 * heuristic,
            "{module}: {orders:?} orders/hour against the heuristic's {heuristic}"
        );
    }
}
