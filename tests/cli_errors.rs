//! Bad input gets a clear error naming the problem and where it is, a non-zero exit, and
//! never a panic. Each test is one mistake a user could make.

use crate::common;

use common::{TempDir, fails, fleetcredit, stderr, warehouse_experiment_toml, warehouse8_toml};

/// A scenario that is warehouse8 with one line replaced.
fn scenario_with(dir: &TempDir, find: &str, replace: &str) -> String {
    let text = warehouse8_toml();
    assert!(
        text.contains(find),
        "fixture line {find:?} not in warehouse8.toml"
    );
    dir.write("scenario.toml", &text.replacen(find, replace, 1))
        .display()
        .to_string()
}

/// The error of warehouse8 with one line replaced.
fn fails_with_line(tag: &str, find: &str, replace: &str) -> String {
    let dir = TempDir::new(tag);
    let path = scenario_with(&dir, find, replace);
    fails(&["--scenario", &path])
}

/// An experiment that is experiments/warehouse.toml with one line replaced.
fn experiment_with(dir: &TempDir, find: &str, replace: &str) -> String {
    let text = warehouse_experiment_toml();
    assert!(
        text.contains(find),
        "fixture line {find:?} not in experiments/warehouse.toml"
    );
    dir.write("experiment.toml", &text.replacen(find, replace, 1))
        .display()
        .to_string()
}

/// The error of warehouse8 run with experiments/warehouse.toml with one line replaced.
fn experiment_fails_with_line(tag: &str, find: &str, replace: &str) -> String {
    let dir = TempDir::new(tag);
    let path = experiment_with(&dir, find, replace);
    fails(&["--scenario", "warehouse8", "--experiment", &path])
}

/// The error of warehouse8 on another map, with one robot.
fn fails_on_map(tag: &str, map: &str) -> String {
    let dir = TempDir::new(tag);
    let path = scenario_on_map(&dir, map);
    fails(&["--scenario", &path])
}

/// A scenario that is warehouse8 on another map.
fn scenario_on_map(dir: &TempDir, map: &str) -> String {
    let layout = dir.write("map.txt", map);
    let text = warehouse8_toml();
    let line = text
        .lines()
        .find(|l| l.starts_with("layout ="))
        .unwrap()
        .to_string();
    let text = text
        .replace(
            &line,
            &format!("layout = {:?}", layout.display().to_string()),
        )
        .replace("count = 8", "count = 1");
    dir.write("scenario.toml", &text).display().to_string()
}

#[test]
fn malformed_toml_names_line_and_column() {
    let err = fails_with_line("malformed", "episode_s = 300.0", "episode_s = = 300.0");
    let line = warehouse8_toml()
        .lines()
        .position(|l| l.starts_with("episode_s"))
        .unwrap()
        + 1;
    assert!(err.contains(&format!("scenario.toml:{line}:")), "{err}");
}

#[test]
fn unknown_key_is_named() {
    let dir = TempDir::new("unknown-key");
    let path = scenario_with(
        &dir,
        "max_speed_mps = 1.5",
        "max_speed_mps = 1.5\nmax_sped = 2.0",
    );
    let err = fails(&["--scenario", &path]);
    assert!(err.contains("max_sped"), "{err}");
}

#[test]
fn zero_robots_is_out_of_range() {
    assert!(fails_with_line("zero-robots", "count = 8", "count = 0").contains("robots.count"));
}

#[test]
fn negative_speed_is_out_of_range() {
    let err = fails_with_line(
        "negative-speed",
        "max_speed_mps = 1.5",
        "max_speed_mps = -1.5",
    );
    assert!(
        err.contains("robots.max_speed_mps") && err.contains("-1.5"),
        "{err}"
    );
}

#[test]
fn negative_pick_time_is_out_of_range() {
    assert!(
        fails_with_line("negative-pick", "pick_s = 3.0", "pick_s = -3.0").contains("orders.pick_s")
    );
}

#[test]
fn more_robots_than_start_cells() {
    let err = fails_with_line("too-many-robots", "count = 8", "count = 40");
    assert!(
        err.contains("40 robots") && err.contains("start cells"),
        "{err}"
    );
}

#[test]
fn layout_without_charging_pads() {
    assert!(fails_on_map("no-pads", "#####\n#SPR#\n#.D.#\n#####\n").contains("no charging pad"));
}

#[test]
fn layout_without_drop_points() {
    assert!(
        fails_on_map("no-drops", "#####\n#SPR#\n#.C.#\n#####\n")
            .contains("no pack-station drop point")
    );
}

#[test]
fn pick_face_unreachable_from_the_dock_is_located() {
    // The pick face on map line 3 is walled in.
    // The robot, at line 2 column 2, reaches the pad and the drop point but no pick face.
    let err = fails_on_map("unreachable", "#######\n#SC.#P#\n#D..###\n#######\n");
    assert!(
        err.contains("map.txt:2:2") && err.contains("a pick face is unreachable"),
        "{err}"
    );
}

#[test]
fn unknown_map_character_is_located() {
    let err = fails_on_map("bad-char", "#####\n#SCx#\n#PD.#\n#####\n");
    assert!(err.contains("map.txt:2:4") && err.contains("'x'"), "{err}");
}

#[test]
fn missing_layout_file_is_named() {
    let dir = TempDir::new("missing-layout");
    let text = warehouse8_toml();
    let line = text
        .lines()
        .find(|l| l.starts_with("layout ="))
        .unwrap()
        .to_string();
    let path = dir.write(
        "scenario.toml",
        &text.replace(&line, "layout = \"no-such-map.txt\""),
    );
    let err = fails(&["--scenario", path.to_str().unwrap()]);
    assert!(
        err.contains("no-such-map.txt") && err.contains("cannot read"),
        "{err}"
    );
}

#[test]
fn unknown_scenario_name_lists_where_it_looked() {
    let err = fails(&["--scenario", "warehouse-nope"]);
    assert!(
        err.contains("warehouse-nope") && err.contains("scenarios/warehouse-nope.toml"),
        "{err}"
    );
}

#[test]
fn wrong_flag_and_wrong_value_are_usage_errors() {
    let out = fleetcredit(&["--sceanrio", "warehouse8"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--sceanrio"));
    let out = fleetcredit(&["--policy", "lazy"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("heuristic"),
        "the error lists the valid policies"
    );
    // A count of episodes below one, or not a number, says so, naming the flag (an alias by
    // the flag it stands for).
    for (flag, value, named, says) in [
        ("--episodes", "0", "--eval-episodes", "must be at least 1"),
        (
            "--eval-episodes",
            "0",
            "--eval-episodes",
            "must be at least 1",
        ),
        ("--budgets", "80,0", "--budgets", "must be at least 1"),
        (
            "--budgets",
            "eighty",
            "--budgets",
            "not a whole number of episodes",
        ),
    ] {
        let out = fleetcredit(&[flag, value]);
        assert_eq!(out.status.code(), Some(2), "{flag} {value}");
        let err = stderr(&out);
        assert!(
            err.contains(named) && err.contains(says),
            "{flag} {value}: {err}"
        );
    }
    let out = fleetcredit(&["--eval-seed", "4294967296"]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "clap bounds the evaluation seed"
    );
}

#[test]
fn zero_difference_horizon_is_refused() {
    let err = fails(&[
        "--credit",
        "difference",
        "--set",
        "training.difference_horizon_s=0",
    ]);
    assert!(
        err.contains("--set training.difference_horizon_s")
            && err.contains("`training.difference_horizon_s`")
            && err.contains("(got 0)"),
        "{err}"
    );
}

#[test]
fn a_horizon_longer_than_the_episode_is_one_episode() {
    let out = fleetcredit(&[
        "--credit",
        "difference",
        "--set",
        "training.difference_horizon_s=1e30",
        "--budgets",
        "1",
        "--set",
        "training.batch_episodes=1",
        "--eval-episodes",
        "1",
    ]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    assert!(common::stdout(&out).contains("difference"));
}

#[test]
fn loiter_id_outside_the_fleet() {
    let err = fails(&["--policy", "heuristic", "--loiter", "3,9"]);
    assert!(err.contains("--loiter 9"), "{err}");
    let out = fleetcredit(&["--loiter", "3"]);
    assert_eq!(out.status.code(), Some(2), "--loiter needs --policy");
}

#[test]
fn unwritable_report_path_fails_before_running() {
    let dir = TempDir::new("bad-json");
    let policies = dir.path().join("policies");
    let out = fleetcredit(&[
        "--json",
        "/no-such-dir/report.json",
        "--save-policy",
        policies.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(err.contains("/no-such-dir/report.json"), "{err}");
    assert!(common::stdout(&out).is_empty());
    assert!(
        !policies.exists(),
        "the report path is checked before anything is written or trained"
    );
}

// Issue 11, by class. Each of these panicked, hung, aborted or ran on in silence before.

#[test]
fn a_start_region_without_a_drop_point_is_refused_at_the_robots_start() {
    // One row: the robot reaches a pick face and a pad but no drop point.
    let err = fails_on_map("region-no-drop", "SPC#CD\n");
    assert!(
        err.contains("map.txt:1:1") && err.contains("robot 0") && err.contains("drop point"),
        "{err}"
    );
}

#[test]
fn a_region_no_robot_can_work_in_is_refused() {
    // The robot's side has a pad only; the pick face and the drop point are beyond a wall.
    let err = fails_on_map("region-no-work", "SC#CPD\n");
    assert!(
        err.contains("robot 0") && err.contains("pick face is unreachable"),
        "{err}"
    );
    // Orders at a face that no robot can reach would never be served.
    let err = fails_on_map("region-unserved", "SCPD#PD\n");
    assert!(
        err.contains("map.txt:1:6") && err.contains("no robot"),
        "{err}"
    );
}

#[test]
fn counts_beyond_their_bound_name_the_flag_or_key_and_the_bound() {
    // A flag's value beyond the key's bound: the error starts with the flag (for --set, the
    // assignment) and names the key, the value and the bound.
    for (flag, value, key) in [
        ("--eval-episodes", "1000000000000", "training.eval_episodes"),
        ("--budgets", "1000000000000", "budgets"),
        (
            "--set",
            "training.batch_episodes=1000000000000",
            "training.batch_episodes",
        ),
    ] {
        let err = fails(&[flag, value]);
        assert!(
            common::error_starts(&err, flag)
                && err.contains(&format!("`{key}`"))
                && err.contains("1000000000000")
                && err.contains(']'),
            "{flag}: {err}"
        );
    }
    // The alias --episodes of --eval-episodes is named by the flag it stands for.
    let err = fails(&["--episodes", "1000000000000"]);
    assert!(
        err.contains("--eval-episodes") && err.contains("1000000000000"),
        "{err}"
    );
    // The same keys beyond their bound in an experiment file: the file and the key.
    for (find, replace, key) in [
        (
            "critic_hidden = 64",
            "critic_hidden = 65536",
            "training.critic_hidden",
        ),
        (
            "actor_hidden = 0 ",
            "actor_hidden = 2147483648 ",
            "training.actor_hidden",
        ),
        (
            "episodes = 40",
            "episodes = 1000000000000",
            "training.episodes",
        ),
    ] {
        let err = experiment_fails_with_line("big-count", find, replace);
        assert!(
            err.contains("experiment.toml")
                && err.contains(&format!("`{key}`"))
                && err.contains("whole number in ["),
            "{key}: {err}"
        );
    }
}

#[test]
fn values_without_meaning_for_the_simulation_are_refused() {
    for (find, replace, key) in [
        (
            "arrival_rate_per_s = 0.35",
            "arrival_rate_per_s = 1e9",
            "orders.arrival_rate_per_s",
        ),
        ("episode_s = 300.0", "episode_s = 65536.0", "episode_s"),
        ("physics_dt_s = 0.1", "physics_dt_s = 1e-5", "physics_dt_s"),
        (
            "max_speed_mps = 1.5",
            "max_speed_mps = 1e30",
            "robots.max_speed_mps",
        ),
        (
            "order_value = 1.0",
            "order_value = 1.7e308",
            "reward.order_value",
        ),
        (
            "initial_pending = 6",
            "initial_pending = 9000000000000000000",
            "orders.initial_pending",
        ),
        (
            "max_pending = 12",
            "max_pending = 9000000000000000000",
            "orders.max_pending",
        ),
    ] {
        let err = fails_with_line("meaningless", find, replace);
        assert!(err.contains(key), "{replace}: {err}");
    }
    let err = fails(&["--set", "training.lr_actor=1e30"]);
    assert!(
        common::error_starts(&err, "--set training.lr_actor=1e30")
            && err.contains("`training.lr_actor`")
            && err.contains("(0, 1]"),
        "{err}"
    );
}

#[test]
fn a_layout_that_is_not_a_regular_file_is_refused_without_reading_it() {
    let dir = TempDir::new("special-layout");
    let fifo = dir.path().join("fifo.txt");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    assert!(made.is_ok_and(|s| s.success()), "mkfifo");
    for layout in ["/dev/zero", fifo.to_str().unwrap()] {
        let text = warehouse8_toml();
        let line = text.lines().find(|l| l.starts_with("layout =")).unwrap();
        let path = dir.write(
            "scenario.toml",
            &text.replace(line, &format!("layout = {layout:?}")),
        );
        let started = std::time::Instant::now();
        let err = fails(&["--scenario", path.to_str().unwrap()]);
        assert!(err.contains("not a regular file"), "{err}");
        assert!(started.elapsed().as_secs() < 20, "it returned at once");
    }
}

#[test]
fn duplicates_are_refused_and_messages_say_their_cause_once() {
    let err = fails(&["--credit", "shared,shared"]);
    assert!(err.contains("--credit") && err.contains("twice"), "{err}");
    let err = fails(&["--policy", "heuristic", "--loiter", "2,2"]);
    assert!(err.contains("--loiter") && err.contains("twice"), "{err}");
    let err = fails(&["--set=training.entropy=-1"]);
    assert!(
        err.contains("--set training.entropy") && err.contains("[0, 100]"),
        "{err}"
    );
    let err = fails(&["--scenario", "warehouse-nope"]);
    assert_eq!(err.matches("not found").count(), 1, "{err}");
    let err = fails(&["--credit", "telepathy"]);
    assert_eq!(err.matches("telepathy").count(), 1, "{err}");
}

#[test]
fn a_warehouse_flag_on_an_effort_game_is_refused_not_ignored() {
    // The effort game takes its settings from its experiment file (changed with --set);
    // these flags would do nothing there.
    for (scenario, flag, value) in [
        ("effort4", "--budgets", "5"),
        ("effort4", "--credit", "coma"),
        ("effort4", "--seeds", "1..=3"),
        ("effort4", "--eval-episodes", "2"),
        ("effort-scaling", "--credit", "coma"),
        ("effort-scaling", "--eval-seed", "3"),
        ("effort-scaling", "--budgets", "5"),
    ] {
        let err = fails(&["--scenario", scenario, flag, value]);
        assert!(
            common::error_starts(&err, flag)
                && err.contains("does not apply to")
                && err.contains("effort game"),
            "{scenario} {flag}: {err}"
        );
    }
    for (scenario, flag, value) in [
        ("effort4", "--policy", "heuristic"),
        ("effort-scaling", "--record", "/tmp/fleetcredit-never.rrd"),
    ] {
        let err = fails(&["--scenario", scenario, flag, value]);
        assert!(
            err.contains("is an effort game: --policy")
                && err.contains("apply to warehouse scenarios"),
            "{scenario} {flag}: {err}"
        );
    }
}

#[test]
fn an_experiment_key_in_a_scenario_file_is_refused() {
    for table in [
        "[training]\nepisodes = 5\n",
        "[heuristic]\ncharge_below = 0.1\n",
        "eval_seed = 3\n",
    ] {
        let dir = TempDir::new("key-in-scenario");
        let text = if table.starts_with('[') {
            format!("{}\n{table}", warehouse8_toml())
        } else {
            format!("{table}{}", warehouse8_toml())
        };
        let path = dir.write("scenario.toml", &text);
        let err = fails(&["--scenario", path.to_str().unwrap()]);
        assert!(
            err.contains("scenario.toml") && err.contains("belongs in an experiment file"),
            "{table}: {err}"
        );
    }
}

#[test]
fn a_wrong_type_in_an_experiment_file_names_its_line_and_column() {
    let err = experiment_fails_with_line(
        "experiment-type",
        "critic_hidden = 64",
        "critic_hidden = \"wide\"",
    );
    let line = warehouse_experiment_toml()
        .lines()
        .position(|l| l.starts_with("critic_hidden"))
        .unwrap()
        + 1;
    assert!(err.contains(&format!("experiment.toml:{line}:")), "{err}");
    let err = experiment_fails_with_line(
        "experiment-unknown",
        "entropy = 0.01",
        "entropy = 0.01\nentropi = 0.1",
    );
    assert!(
        err.contains("experiment.toml") && err.contains("entropi"),
        "{err}"
    );
}

#[test]
fn a_job_that_trains_once_takes_one_budget_and_one_seed() {
    let err = fails(&["--budgets", "2,4"]);
    assert!(
        common::error_starts(&err, "--budgets") && err.contains("takes one budget"),
        "{err}"
    );
    let err = fails(&["--seeds", "1..=2"]);
    assert!(
        common::error_starts(&err, "--seeds") && err.contains("takes one training seed"),
        "{err}"
    );
    let err = fails(&["--set", "training.lr_actor=2"]);
    assert!(
        common::error_starts(
            &err,
            "--set training.lr_actor=2: `training.lr_actor` must be"
        ),
        "{err}"
    );
    let err = fails(&["--experiment", "no-such-experiment"]);
    assert!(err.contains("no-such-experiment"), "{err}");
}

/// The subcommands that name a kind run only scenarios of that kind, and say which command
/// runs the other.
#[test]
fn a_subcommand_of_one_kind_refuses_a_scenario_of_another() {
    for (args, says) in [
        (
            &["effort", "--scenario", "warehouse8"][..],
            "warehouse8 is a warehouse",
        ),
        (
            &["train", "--scenario", "effort4"][..],
            "effort4 is an effort game",
        ),
        (
            &["effort-study", "--scenario", "effort4"][..],
            "`fleetcredit effort-study` runs another kind",
        ),
    ] {
        let err = common::fails(args);
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

/// A scenario's name becomes part of output file names: a path, an empty name or a dotted one
/// is refused before anything runs, so no output lands outside the folder named.
#[test]
fn a_scenario_name_that_is_not_a_plain_file_name_is_refused() {
    let dir = common::TempDir::new("names");
    for name in ["../x", "/tmp/x", "", ".hidden", "a\\\\b"] {
        let set = format!("name={}", toml::Value::String(name.into()));
        let out = dir.path().join("out");
        let err = common::fails(&[
            "--scenario",
            "effort-scaling",
            "--set",
            &set,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(err.contains("`name`"), "{name:?}: {err}");
        assert!(!out.exists(), "{name:?}: nothing is written");
    }
    let err = common::fails(&["--scenario", "warehouse8", "--set", "name=\"a/b\""]);
    assert!(err.contains("plain file name"), "{err}");
}

#[test]
fn the_zone_critic_on_zones_of_different_shapes_is_refused_at_load() {
    // warehouse16-zoned with 12 robots: 8 in zone 0, 4 in zone 1.
    let uneven = [
        "--scenario",
        "warehouse16-zoned",
        "--set",
        "robots.count=12",
    ];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut args = uneven.to_vec();
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--budgets", "1", "--eval-episodes", "1"]);
        args
    };
    let err = common::fails(&with(&[
        "--credit",
        "coma",
        "--set",
        "training.critic_heads=\"zones\"",
    ]));
    assert!(
        common::error_starts(&err, "--set training.critic_heads")
            && err.contains("zone 0 holds 8 robots")
            && err.contains("zone 1 holds 4 robots"),
        "{err}"
    );
    // Set in COMA's own table, that key is named.
    let err = common::fails(&with(&[
        "--credit",
        "shared,coma",
        "--set",
        "training.modules.coma.critic_heads=\"zones\"",
    ]));
    assert!(
        common::error_starts(&err, "--set training.modules.coma.critic_heads"),
        "{err}"
    );
    // `shared-td` reads a zone with `zones-local`, and its own table's key is named.
    let err = common::fails(&with(&[
        "--credit",
        "shared,shared-td",
        "--set",
        "training.modules.shared-td.critic_heads=\"zones-local\"",
    ]));
    assert!(
        common::error_starts(&err, "--set training.modules.shared-td.critic_heads")
            && err.contains("shared-td's zone critic"),
        "{err}"
    );
    // Without COMA `zones` is read by no module, and the run goes ahead.
    let out = common::fleetcredit(&with(&[
        "--credit",
        "shared",
        "--set",
        "training.critic_heads=\"zones\"",
    ]));
    assert!(out.status.success(), "{}", common::stderr(&out));
}
