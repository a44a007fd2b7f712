//! `roadmap evaluate idle`: measured realism of idle head motion on a baked roadmap.

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};
use visual_roadmap::idle::{BehaviourConfig, IdleModel, evaluate_idle};
use visual_roadmap::roadmap::Roadmap;
use visual_roadmap::semantics::TruthLabels;

/// Evaluations of a baked roadmap.
#[derive(Debug, Subcommand)]
pub enum Evaluate {
    /// Simulate avatars idling at a desk and report the realism measures against their bars.
    Idle(EvaluateIdleArgs),
}

/// Arguments of `roadmap evaluate idle`.
#[derive(Debug, Args)]
pub struct EvaluateIdleArgs {
    /// The baked roadmap (with semantic labels, e.g. of the office set).
    pub roadmap: PathBuf,
    /// Avatars simulated.
    #[arg(long, default_value_t = 100)]
    pub avatars: usize,
    /// Simulated minutes per avatar (at 60 Hz).
    #[arg(long, default_value_t = 10.0)]
    pub minutes: f64,
    /// Seed of the first avatar (the others follow).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Behaviour config (RON, see docs/idle-motion.md); default: the built-in defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `roadmap evaluate ...`.
pub fn run(cmd: &Evaluate) -> Result<()> {
    match cmd {
        Evaluate::Idle(a) => run_idle(a),
    }
}

fn run_idle(a: &EvaluateIdleArgs) -> Result<()> {
    let r = Roadmap::load(&a.roadmap)?;
    let Some(labels) = r.semantics() else {
        bail!(
            "{} has no semantic labels: bake it from an image set with exemplars.ron",
            a.roadmap.display()
        );
    };
    let config = match &a.config {
        None => BehaviourConfig::default(),
        Some(p) => {
            let bytes = std::fs::read(p).with_context(|| format!("reading {}", p.display()))?;
            BehaviourConfig::from_bytes(&bytes).with_context(|| format!("in {}", p.display()))?
        }
    };
    let model = IdleModel::new(r.graph(), r.pose_params(), r.poses(), labels, &config)?;
    let truth = read_truth(&r.image_set_path(), &r)?;
    let report = evaluate_idle(&model, a.avatars, a.minutes, a.seed, truth.as_ref());
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{report}");
    }
    Ok(())
}

/// The generator's `truth/labels.csv` (`image,category,...`) in node order, when the set has
/// one. Only this evaluation tool reads `truth/`; the product never does.
pub fn read_truth(set: &Path, r: &Roadmap) -> Result<Option<TruthLabels>> {
    let path = set.join("truth").join("labels.csv");
    if !path.is_file() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let mut by_name = std::collections::HashMap::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let mut f = line.split(',');
        match (f.next(), f.next()) {
            (Some(name), Some(cat)) => {
                by_name.insert(name.to_string(), cat.to_string());
            }
            _ => bail!(
                "{}:{}: expected `image,category,...`",
                path.display(),
                i + 1
            ),
        }
    }
    Ok(Some(TruthLabels {
        per_node: (0..r.len() as u32)
            .map(|u| by_name.get(r.name(u)).cloned())
            .collect(),
    }))
}
