//! The command-line reference (docs/cli.md), generated from the clap definitions, so the
//! flags are documented in one place: their doc comments. `fleetcredit help-markdown` prints
//! it; a test checks that docs/cli.md is current.

use clap::{Arg, ArgAction, Command};

/// The whole reference, as Markdown.
pub fn markdown(cli: &Command) -> String {
    let mut out = String::from(
        "# Command-line reference\n\nGenerated from the program's own help by `cargo run --release -- help-markdown > docs/cli.md`; do not edit by hand.\n\n",
    );
    command(&mut out, cli, &[]);
    out
}

fn command(out: &mut String, cmd: &Command, parents: &[&str]) {
    let mut path: Vec<&str> = parents.to_vec();
    path.push(cmd.get_name());
    let level = if parents.is_empty() { "##" } else { "###" };
    out.push_str(&format!("{level} `{}`\n\n", path.join(" ")));
    if let Some(about) = cmd.get_long_about().or(cmd.get_about()) {
        out.push_str(&format!("{}\n\n", about.to_string().trim()));
    }
    let args: Vec<&Arg> = cmd
        .get_arguments()
        .filter(|a| !a.is_hide_set() && a.get_long().is_some())
        .filter(|a| !matches!(a.get_long(), Some("help") | Some("version")))
        .collect();
    for a in args {
        let long = a.get_long().expect("filtered on long");
        let value = match a.get_action() {
            ArgAction::SetTrue | ArgAction::SetFalse | ArgAction::Count => String::new(),
            _ => {
                let names = a
                    .get_value_names()
                    .map(|n| {
                        n.iter()
                            .map(|s| s.to_string())
                            .collect::<Vec<_>>()
                            .join(" ")
                    })
                    .unwrap_or_else(|| a.get_id().as_str().to_uppercase());
                format!(" <{names}>")
            }
        };
        let help = a
            .get_long_help()
            .or(a.get_help())
            .map(|h| h.to_string())
            .unwrap_or_default();
        let help = help.split_whitespace().collect::<Vec<_>>().join(" ");
        let defaults: Vec<String> = a
            .get_default_values()
            .iter()
            .map(|v| v.to_string_lossy().into_owned())
            .collect();
        let default = if defaults.is_empty() {
            String::new()
        } else {
            format!(" (default: `{}`)", defaults.join(","))
        };
        out.push_str(&format!("- `--{long}{value}`: {help}{default}\n"));
    }
    out.push('\n');
    for sub in cmd.get_subcommands().filter(|s| !s.is_hide_set()) {
        if sub.get_name() == "help" {
            continue;
        }
        command(out, sub, &path);
    }
}
