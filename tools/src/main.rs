//! `roadmap`: bake visual roadmaps from image sets, generate synthetic worlds, inspect and
//! export. A thin shell: every command is a library call in `roadmap_tools`.

use clap::{Parser, Subcommand};
use roadmap_tools::commands::{
    atlas, bake, evaluate, experiment, export, inspect, office, plan, robots,
};
use std::process::ExitCode;
use tracing_subscriber::EnvFilter;

/// Visual roadmaps: motion planned on graphs of images.
#[derive(Debug, Parser)]
#[command(name = "roadmap", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Bake a k-NN visual roadmap from an image set.
    Bake(bake::BakeArgs),
    /// Print the summary of a baked roadmap.
    Inspect(inspect::InspectArgs),
    /// Export a baked roadmap's edges (and more) as CSV.
    Export(export::ExportArgs),
    /// Write a texture atlas (tile i = node i's image) of one view, for flip-book playback.
    Atlas(atlas::AtlasArgs),
    /// Plan a collision-free path on a robot roadmap around obstacle scenes.
    Plan(plan::PlanArgs),
    /// Measure a roadmap: idle-motion realism.
    #[command(subcommand)]
    Evaluate(evaluate::Evaluate),
    /// Experiments reproducing the thesis's tables.
    #[command(subcommand)]
    Experiment(Experiment),
    /// Generate synthetic image sets with ground truth (robots, the virtual office).
    #[command(subcommand)]
    Generate(Generate),
    /// Check edges and paths against a generated world's ground truth.
    #[command(subcommand)]
    Truth(Truth),
    /// Write a contact sheet (grid of images) of a robot image set.
    ContactSheet(robots::ContactSheetArgs),
}

#[derive(Debug, Subcommand)]
enum Experiment {
    /// The thesis's table "% bad edges remaining" (local planners x metrics) and the unsafe
    /// fraction against the number of images, on a generated arm set.
    LocalPlanners(experiment::LocalPlannersArgs),
}

#[derive(Debug, Subcommand)]
enum Generate {
    /// A robot world: mobile, arm2, arm3, scara or spatial3.
    Robot(robots::GenerateRobotArgs),
    /// The virtual office: gaze-space and head images of an avatar at a desk.
    Office(office::GenerateOfficeArgs),
}

#[derive(Debug, Subcommand)]
enum Truth {
    /// Gold-standard local planner: interpolate joints at 1 degree between two images'
    /// configurations and test each pose.
    EdgeCheck(robots::EdgeCheckArgs),
    /// Check every edge of a path (image names) with the gold standard.
    PathCheck(robots::PathCheckArgs),
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            EnvFilter::try_from_env("ROADMAP_LOG").unwrap_or_else(|_| EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Bake(a) => bake::run(a),
        Command::Inspect(a) => inspect::run(a),
        Command::Export(a) => export::run(a),
        Command::Atlas(a) => atlas::run(a),
        Command::Plan(a) => plan::run(a),
        Command::Evaluate(a) => evaluate::run(a),
        Command::Experiment(Experiment::LocalPlanners(a)) => experiment::run(a),
        Command::Generate(Generate::Robot(a)) => robots::run_generate(a),
        Command::Generate(Generate::Office(a)) => office::run(a),
        Command::Truth(Truth::EdgeCheck(a)) => robots::run_edge_check(a),
        Command::Truth(Truth::PathCheck(a)) => robots::run_path_check(a),
        Command::ContactSheet(a) => robots::run_contact_sheet(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
