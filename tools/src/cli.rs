//! The `roadmap` command line: the clap [`Cli`] (so tests can `Cli::try_parse_from` the
//! documented command lines) and [`run`], which hands each subcommand to its module.

use crate::commands::{
    atlas, bake, body, evaluate, experiment, export, inspect, manifold, office, plan, reach, robots,
};
use clap::{Parser, Subcommand};

/// Visual roadmaps: motion planned on graphs of images.
#[derive(Debug, Parser)]
#[command(name = "roadmap", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    /// The subcommand.
    pub command: Command,
    /// Refuse work estimated to need more memory than this (bytes, or e.g. 512M, 8G); the
    /// limit is the smaller of this and 80 % of RAM.
    #[arg(long, global = true, value_parser = crate::bounds::parse_memory)]
    pub max_memory: Option<u64>,
}

/// The subcommands of `roadmap`.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Bake a k-NN visual roadmap from an image set.
    Bake(bake::BakeArgs),
    /// Print the summary of a baked roadmap.
    Inspect(inspect::InspectArgs),
    /// Export a baked roadmap's edges (and more) as CSV.
    Export(export::ExportArgs),
    /// Write a texture atlas (tile i = node i's image) of one view, for flip-book playback.
    Atlas(atlas::AtlasArgs),
    /// Isomap of a roadmap: residual variance per dimension, the intrinsic dimension,
    /// embedding and figures.
    Manifold(manifold::ManifoldArgs),
    /// Plan a collision-free path on a robot roadmap around obstacle scenes.
    Plan(plan::PlanArgs),
    /// Reach a desired hand (or arm) image on a body-schema roadmap, around the body and
    /// obstacles.
    Reach(reach::ReachArgs),
    /// The body-schema world: self-contact from images, reach measured against the truth,
    /// contact sheets.
    #[command(subcommand)]
    Body(body::BodyCommand),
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

/// `roadmap experiment ...`: the thesis's experiments.
#[derive(Debug, Subcommand)]
pub enum Experiment {
    /// The thesis's table "% bad edges remaining" (local planners x metrics) and the unsafe
    /// fraction against the number of images, on a generated arm set.
    LocalPlanners(experiment::LocalPlannersArgs),
    /// The body schema (thesis ch. 5): the swatting table (reach with 100 / 1,000 / 10,000
    /// poses on each manifold) and the growing-body table (the age-1 roadmap at ages 1-3,
    /// bad edges, and the update from the bad edges met).
    BodySchema(experiment::BodySchemaArgs),
}

/// `roadmap generate ...`: synthetic image sets with ground truth.
#[derive(Debug, Subcommand)]
pub enum Generate {
    /// A robot world: mobile, arm2, arm3, scara or spatial3.
    Robot(robots::GenerateRobotArgs),
    /// The virtual office: gaze-space and head images of an avatar at a desk.
    Office(office::GenerateOfficeArgs),
    /// The body-schema agent (thesis ch. 5): views `arm` and `hand`, ages 1-3.
    Body(body::GenerateBodyArgs),
}

/// `roadmap truth ...`: checks against a generated world's ground truth.
#[derive(Debug, Subcommand)]
pub enum Truth {
    /// Gold-standard local planner: interpolate joints at 1 degree between two images'
    /// configurations and test each pose.
    EdgeCheck(robots::EdgeCheckArgs),
    /// Check every edge of a path (image names) with the gold standard.
    PathCheck(robots::PathCheckArgs),
}

/// Runs the parsed command line.
///
/// # Errors
/// An option out of range or over the memory limit ([`crate::bounds`]), or the
/// subcommand's error, with its context.
pub fn run(cli: &Cli) -> anyhow::Result<()> {
    crate::bounds::validate(cli)?;
    match &cli.command {
        Command::Bake(a) => bake::run(a),
        Command::Inspect(a) => inspect::run(a),
        Command::Export(a) => export::run(a),
        Command::Atlas(a) => atlas::run(a),
        Command::Manifold(a) => manifold::run(a),
        Command::Plan(a) => plan::run(a),
        Command::Reach(a) => reach::run(a),
        Command::Body(a) => body::run(a),
        Command::Evaluate(a) => evaluate::run(a),
        Command::Experiment(Experiment::LocalPlanners(a)) => experiment::run(a),
        Command::Experiment(Experiment::BodySchema(a)) => experiment::run_body_schema(a),
        Command::Generate(Generate::Robot(a)) => robots::run_generate(a),
        Command::Generate(Generate::Office(a)) => office::run(a),
        Command::Generate(Generate::Body(a)) => body::run_generate(a),
        Command::Truth(Truth::EdgeCheck(a)) => robots::run_edge_check(a),
        Command::Truth(Truth::PathCheck(a)) => robots::run_path_check(a),
        Command::ContactSheet(a) => robots::run_contact_sheet(a),
    }
}
