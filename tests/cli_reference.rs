//! docs/cli.md is the command line's own reference (`fleetcredit help-markdown`, generated
//! from the flags' doc comments): this test fails when a flag changes and the file does not.
//! `FLEETCREDIT_BLESS=1` writes the file instead of comparing.

use crate::common;

use common::{fleetcredit, stderr, stdout};

#[test]
fn cli_reference_is_current() {
    let out = fleetcredit(&["help-markdown"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let generated = stdout(&out);
    for heading in [
        "## `fleetcredit`",
        "`fleetcredit sweep`",
        "`fleetcredit bench`",
        "`fleetcredit team-size`",
        "`fleetcredit fidelity`",
    ] {
        assert!(
            generated.contains(heading),
            "missing {heading:?} in\n{generated}"
        );
    }
    for flag in [
        "--experiment",
        "--set",
        "--budgets",
        "--eval-seed",
        "--seeds",
    ] {
        assert!(generated.contains(flag), "{flag} is not documented");
    }
    // --credit's help names every module there is.
    let credit = generated
        .lines()
        .find(|l| l.starts_with("- `--credit"))
        .expect("--credit is documented");
    let listed = credit
        .split_once("comma-separated (")
        .and_then(|(_, rest)| rest.split_once(')'))
        .map(|(list, _)| list.split(", ").collect::<Vec<_>>())
        .expect("--credit's help lists the modules");
    for kind in fleetcredit::scenario::CreditKind::ALL {
        assert!(
            listed.contains(&kind.name()),
            "--credit's help does not name {}: {credit}",
            kind.name()
        );
    }
    assert!(
        !generated.contains("help-markdown`"),
        "the hidden subcommand is not documented"
    );
    let path = common::checkout().join("docs/cli.md");
    if std::env::var("FLEETCREDIT_BLESS").as_deref() == Ok("1") {
        std::fs::write(&path, &generated).expect("docs/cli.md is writable");
        return;
    }
    let stored = std::fs::read_to_string(&path).unwrap_or_default();
    if stored != generated {
        let line = stored
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .unwrap_or_else(|| stored.lines().count().min(generated.lines().count()));
        panic!(
            "docs/cli.md is not the current command-line reference (first difference at line \
             {}): run `FLEETCREDIT_BLESS=1 cargo test --release cli_reference` (or `cargo run \
             --release -- help-markdown > docs/cli.md`) and commit the result",
            line + 1
        );
    }
}
