//! The README's `roadmap ...` command lines parse with the tool's own clap `Cli`, and the
//! choice options are typed (`ValueEnum`): a documented command that no longer parses, or a
//! choice the parser lets through, fails here.

use clap::Parser;
use visual_roadmap_tools::cli::{Cli, Command};
use visual_roadmap_tools::commands::bake::{LabelMethodArg, MasksArg};
use visual_roadmap_tools::commands::plan::LocalPlannerArg;

/// The concrete `roadmap ...` lines of the README's shell blocks (continuations joined,
/// comments cut, `[optional parts]` dropped; lines with `<placeholders>` left out).
fn readme_commands() -> Vec<String> {
    let text = include_str!("../../README.md");
    let mut out = Vec::new();
    let mut in_sh = false;
    let mut pending = String::new();
    for line in text.lines() {
        if line.starts_with("```") {
            in_sh = line.trim() == "```sh";
            continue;
        }
        if !in_sh {
            continue;
        }
        let line = line.split(" # ").next().unwrap_or("").trim_end();
        if !pending.is_empty() || line.starts_with("roadmap ") {
            pending.push_str(line.trim_start().trim_end_matches('\\'));
            pending.push(' ');
            if !line.ends_with('\\') {
                let mut cmd = std::mem::take(&mut pending);
                while let (Some(a), Some(b)) = (cmd.find('['), cmd.find(']')) {
                    cmd.replace_range(a..=b.max(a), "");
                }
                if !cmd.contains('<') {
                    out.push(cmd.trim().to_string());
                }
            }
        }
    }
    out
}

#[test]
fn every_concrete_readme_command_parses() {
    let cmds = readme_commands();
    assert!(cmds.len() >= 8, "{cmds:?}");
    for cmd in &cmds {
        if let Err(e) = Cli::try_parse_from(cmd.split_whitespace()) {
            panic!("{cmd}: {e}");
        }
    }
    // The plan line names its obstacles and endpoints as the README shows them.
    let plan = cmds.iter().find(|c| c.starts_with("roadmap plan")).unwrap();
    let Command::Plan(p) = Cli::try_parse_from(plan.split_whitespace())
        .unwrap()
        .command
    else {
        panic!("{plan}");
    };
    assert_eq!(p.from.as_deref(), Some("00001.png"));
    assert_eq!(p.to.as_deref(), Some("pose:170,10,10"));
    assert_eq!(p.local_planner, LocalPlannerArg::Lts);
}

#[test]
fn choice_options_are_typed() {
    let bake = |extra: &[&str]| {
        let args = ["roadmap", "bake", "set"].iter().chain(extra).copied();
        Cli::try_parse_from(args).map(|c| match c.command {
            Command::Bake(b) => (b.masks, b.label_method),
            _ => unreachable!(),
        })
    };
    assert_eq!(bake(&[]).unwrap(), (MasksArg::Auto, LabelMethodArg::Votes));
    assert_eq!(
        bake(&["--masks", "off", "--label-method", "geodesic"]).unwrap(),
        (MasksArg::Off, LabelMethodArg::Geodesic)
    );
    let e = bake(&["--masks", "maybe"]).unwrap_err();
    assert_eq!(e.kind(), clap::error::ErrorKind::InvalidValue);
    let plan = |lp: &str| {
        Cli::try_parse_from([
            "roadmap",
            "plan",
            "r.roadmap.ron",
            "--obstacles",
            "o",
            "--from",
            "1",
            "--to",
            "2",
            "--local-planner",
            lp,
        ])
        .map(|c| match c.command {
            Command::Plan(p) => p.local_planner,
            _ => unreachable!(),
        })
    };
    assert_eq!(plan("jnst").unwrap(), LocalPlannerArg::Jnst);
    assert_eq!(plan("none").unwrap(), LocalPlannerArg::None);
    assert_eq!(
        plan("rrt").unwrap_err().kind(),
        clap::error::ErrorKind::InvalidValue
    );
}
