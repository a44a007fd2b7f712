//! The choice options are typed (`ValueEnum`): a choice the parser lets through fails here.
//! (Every documented command line is parsed by `doc_commands.rs`.)

use clap::Parser;
use visual_roadmap_tools::cli::{Cli, Command};
use visual_roadmap_tools::commands::bake::{LabelMethodArg, MasksArg};
use visual_roadmap_tools::commands::plan::LocalPlannerArg;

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
