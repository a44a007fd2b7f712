//! `roadmap manifold`: Isomap of a baked roadmap's graph, the residual variance per
//! dimension and the intrinsic-dimension estimate, with figures.

use crate::plot::{self, Colouring};
use anyhow::{Context, Result, bail};
use clap::Args;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Instant;
use visual_roadmap::io::write_atomic;
use visual_roadmap::manifold::{
    self, ELBOW_FLOOR, ELBOW_TOLERANCE, Isomap, IsomapParams, Landmarks,
};
use visual_roadmap::roadmap::Roadmap;

/// `--landmarks`: `auto`, `exact` or a count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LandmarksArg(pub Landmarks);

impl FromStr for LandmarksArg {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(LandmarksArg(Landmarks::Auto)),
            "exact" | "none" => Ok(LandmarksArg(Landmarks::Exact)),
            n => n
                .parse::<usize>()
                .map(|m| LandmarksArg(Landmarks::Count(m)))
                .map_err(|_| {
                    format!(
                        "'{n}' is not a landmark count: give auto, exact or a number such as 1000"
                    )
                }),
        }
    }
}

/// Embed a baked roadmap with Isomap (geodesics on its own k-NN graph, classical MDS) and
/// estimate how many degrees of freedom its images have.
#[derive(Debug, Args)]
pub struct ManifoldArgs {
    /// The baked roadmap (`*.roadmap.ron`).
    pub roadmap: PathBuf,
    /// Largest embedding dimension: residual variances for d = 1..=this.
    #[arg(long, default_value_t = 6)]
    pub max_dims: usize,
    /// `auto` (exact up to 10,000 nodes, 1,000 random landmarks above), `exact`, or a
    /// landmark count.
    #[arg(long, default_value = "auto")]
    pub landmarks: LandmarksArg,
    /// Seed of the landmark draw (landmark mode).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write the summary as JSON (residual_variance, dof, nodes_embedded, landmarks, ...).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the embedding as CSV `image,c1,c2,...`.
    #[arg(long)]
    pub embedding: Option<PathBuf>,
    /// Write the residual-variance curve as a PNG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Write a scatter plot of the embedding as a PNG.
    #[arg(long)]
    pub scatter: Option<PathBuf>,
    /// Dimensions of the scatter plot: 2, or 3 (a fixed perspective).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u8).range(2..=3))]
    pub dims: u8,
    /// Colour the scatter plot by a pose column (e.g. `yaw_deg`) or `category` (the
    /// semantic labels). Default: `category` when the roadmap has labels, else the first
    /// pose column.
    #[arg(long)]
    pub color_by: Option<String>,
}

/// Runs `roadmap manifold`.
pub fn run(args: &ManifoldArgs) -> Result<()> {
    let t0 = Instant::now();
    let r = Roadmap::load(&args.roadmap)?;
    let load = t0.elapsed();
    let label = args.roadmap.display().to_string();
    // Check every option against the roadmap before computing anything.
    let colour = colour_source(&r, &label, args.color_by.as_deref(), args.scatter.is_some())?;
    if args.scatter.is_some() && args.dims as usize > args.max_dims {
        bail!(
            "--dims {} needs --max-dims {} or more (it is {})",
            args.dims,
            args.dims,
            args.max_dims
        );
    }
    let params = IsomapParams {
        max_dims: args.max_dims,
        landmarks: args.landmarks.0,
        seed: args.seed,
    };
    let iso =
        manifold::isomap_roadmap(&r, &params).with_context(|| format!("embedding {label}"))?;

    // Everything is rendered in memory first; files are written (atomically) at the end.
    let mut outputs: Vec<(&Path, Vec<u8>)> = Vec::new();
    if let Some(p) = &args.json {
        outputs.push((p, json(&r, &label, &iso, load).into_bytes()));
    }
    if let Some(p) = &args.embedding {
        outputs.push((p, embedding_csv(&r, &iso).into_bytes()));
    }
    let name = args
        .roadmap
        .file_name()
        .map(|f| {
            f.to_string_lossy()
                .trim_end_matches(".roadmap.ron")
                .to_string()
        })
        .unwrap_or_default();
    if let Some(p) = &args.plot {
        let img = plot::residual_curve_image(
            &format!("{name}: residual variance"),
            &iso.residual_variance,
            iso.dof,
        )?;
        outputs.push((p, visual_roadmap::io::png_bytes(&img)?));
    }
    if let Some(p) = &args.scatter {
        let colouring = colour
            .map(|c| c.for_nodes(&r, &iso))
            .unwrap_or(Colouring::Plain);
        let by = match &colouring {
            Colouring::Continuous { name, .. } => format!(" by {name}"),
            Colouring::Categories { .. } => " by category".into(),
            Colouring::Plain => String::new(),
        };
        let img = plot::scatter_image(
            &format!("{name}: Isomap {}-D{by}", args.dims),
            &iso.embedding,
            iso.dims,
            args.dims as usize,
            &colouring,
        )?;
        outputs.push((p, visual_roadmap::io::png_bytes(&img)?));
    }
    print!("{}", summary(&label, &iso, load));
    for (p, bytes) in outputs {
        write_atomic(p, &bytes).with_context(|| format!("writing {}", p.display()))?;
        println!("wrote {}", p.display());
    }
    Ok(())
}

/// What the scatter plot is coloured by, checked against the roadmap.
#[derive(Debug, Clone, PartialEq)]
enum ColourSource {
    Category,
    Pose(usize, String),
}

impl ColourSource {
    fn for_nodes(&self, r: &Roadmap, iso: &Isomap) -> Colouring {
        match self {
            ColourSource::Category => {
                let l = r.semantics().expect("checked: the roadmap has labels");
                Colouring::Categories {
                    names: l.categories().to_vec(),
                    index: iso.nodes.iter().map(|&u| l.category(u as usize)).collect(),
                }
            }
            ColourSource::Pose(c, name) => Colouring::Continuous {
                name: name.clone(),
                values: iso.nodes.iter().map(|&u| r.pose(u)[*c]).collect(),
            },
        }
    }
}

fn colour_source(
    r: &Roadmap,
    label: &str,
    by: Option<&str>,
    scatter: bool,
) -> Result<Option<ColourSource>> {
    let columns: Vec<&str> = r.pose_params().iter().map(|p| p.name.as_str()).collect();
    let has_poses = r.poses().is_some() && !columns.is_empty();
    let there = || {
        let mut s = String::new();
        if has_poses {
            let _ = write!(s, "its pose columns are {}", columns.join(", "));
        } else {
            s.push_str("it has no poses (its image set has no poses.csv)");
        }
        s.push_str(if r.semantics().is_some() {
            "; `category` (semantic labels) is available"
        } else {
            "; it has no semantic labels"
        });
        s
    };
    match by {
        None if !scatter => Ok(None),
        None => Ok(if r.semantics().is_some() {
            Some(ColourSource::Category)
        } else if has_poses {
            Some(ColourSource::Pose(0, columns[0].to_string()))
        } else {
            None
        }),
        Some(_) if !scatter => {
            bail!("--color-by colours the --scatter plot: give --scatter emb.png too")
        }
        Some("category") => {
            if r.semantics().is_none() {
                bail!(
                    "--color-by category: {label} has no semantic labels ({})",
                    there()
                );
            }
            Ok(Some(ColourSource::Category))
        }
        Some(col) => match columns.iter().position(|c| *c == col) {
            Some(i) if has_poses => Ok(Some(ColourSource::Pose(i, col.to_string()))),
            _ => bail!(
                "--color-by {col}: {label} has no pose column '{col}' ({})",
                there()
            ),
        },
    }
}

fn summary(label: &str, iso: &Isomap, load: std::time::Duration) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "manifold {label}");
    if iso.components > 1 {
        let _ = writeln!(
            s,
            "  nodes embedded {} of {} (the largest of {} components; the others are left out)",
            iso.len(),
            iso.total_nodes,
            iso.components
        );
    } else {
        let _ = writeln!(
            s,
            "  nodes embedded {} of {} (connected)",
            iso.len(),
            iso.total_nodes
        );
    }
    match &iso.landmarks {
        None => {
            let _ = writeln!(s, "  mode           exact Isomap (all-pairs geodesics)");
        }
        Some(l) => {
            let _ = writeln!(
                s,
                "  mode           landmark Isomap, {} random landmarks (seeded)",
                l.len()
            );
        }
    }
    let _ = writeln!(
        s,
        "  residual variance (1 - r^2, geodesic vs embedded distances)"
    );
    for (d, v) in iso.residual_variance.iter().enumerate() {
        let _ = writeln!(s, "    d {:<2} {v:.4}", d + 1);
    }
    let more = if iso.dof == iso.dims {
        format!(
            " (still falling at d {}: try a larger --max-dims)",
            iso.dims
        )
    } else {
        String::new()
    };
    let _ = writeln!(
        s,
        "  dof {}{more}  (elbow: smallest d that no larger d improves on by max({ELBOW_FLOOR}, {ELBOW_TOLERANCE} x rv(1)) or more)",
        iso.dof
    );
    let t = &iso.times;
    let _ = writeln!(
        s,
        "  time           load {:.2} s, geodesics {:.2} s, eigensolve {:.2} s, residual {:.2} s",
        load.as_secs_f64(),
        t.geodesics.as_secs_f64(),
        t.eigensolve.as_secs_f64(),
        t.residual.as_secs_f64()
    );
    s
}

fn json(r: &Roadmap, label: &str, iso: &Isomap, load: std::time::Duration) -> String {
    let t = &iso.times;
    let names = |v: &[u32]| v.iter().map(|&u| r.name(u).to_string()).collect::<Vec<_>>();
    let value = serde_json::json!({
        "roadmap": label,
        "nodes_total": iso.total_nodes,
        "nodes_embedded": iso.len(),
        "components": iso.components,
        "max_dims": iso.dims,
        "residual_variance": iso.residual_variance,
        "eigenvalues": iso.eigenvalues,
        "dof": iso.dof,
        "elbow_rule": format!("smallest d with rv[d] - min(rv[d' > d]) < max({ELBOW_FLOOR}, {ELBOW_TOLERANCE} * rv[1])"),
        "mode": if iso.landmarks.is_some() { "landmark" } else { "exact" },
        "landmarks": iso.landmarks.as_deref().map(names),
        "times_s": {
            "load": load.as_secs_f64(),
            "component": t.component.as_secs_f64(),
            "geodesics": t.geodesics.as_secs_f64(),
            "eigensolve": t.eigensolve.as_secs_f64(),
            "residual": t.residual.as_secs_f64(),
        },
        "eigensolve_products": t.operator_products,
    });
    let mut s = serde_json::to_string_pretty(&value).expect("JSON of plain values");
    s.push('\n');
    s
}

fn embedding_csv(r: &Roadmap, iso: &Isomap) -> String {
    let mut s = String::from("image");
    for k in 1..=iso.dims {
        let _ = write!(s, ",c{k}");
    }
    s.push('\n');
    for (i, &u) in iso.nodes.iter().enumerate() {
        s.push_str(r.name(u));
        for v in iso.point(i) {
            let _ = write!(s, ",{v}");
        }
        s.push('\n');
    }
    s
}
