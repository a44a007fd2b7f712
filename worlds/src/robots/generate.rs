//! `roadmap generate robot`: samples configurations, renders every view in parallel and writes
//! the image set with its masks, tracked points, scenes and `truth/`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::RobotError;
use super::render::Renderer;
use super::world::{RobotKind, World};
use visual_roadmap::imageset::writer::ImageSetWriter;

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct GenerateConfig {
    /// Robot kind.
    pub kind: RobotKind,
    /// Number of configurations (images per view), >= 1.
    pub count: usize,
    /// Image width = height, pixels (16..=1024).
    pub size: u32,
    /// Seed: same seed, count and size give byte-identical sets.
    pub seed: u64,
    /// Output folder.
    pub out: PathBuf,
    /// Replace an existing non-empty output folder.
    pub overwrite: bool,
}

/// Summary of a generated set.
#[derive(Debug, Clone, PartialEq)]
pub struct GenerateReport {
    /// Where the set is.
    pub out: PathBuf,
    /// Images per view.
    pub count: usize,
    /// Per scene: name, geometric collisions, image-overlap collisions, configurations where
    /// the two tests agree.
    pub scenes: Vec<(String, usize, usize, usize)>,
}

/// Zero-padded image name of configuration `i` (at least 5 digits).
pub fn image_name(i: usize, count: usize) -> String {
    let digits = count.saturating_sub(1).to_string().len().max(5);
    format!("{i:0digits$}.png")
}

/// Configuration `i` of a world: uniform within the joint limits, drawn from a ChaCha8 stream
/// (`seed`, stream `i`) so it does not depend on thread count or order, rounded to 4
/// decimals so `poses.csv` holds it exactly.
pub fn sample_pose(world: &World, i: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(world.seed);
    rng.set_stream(i as u64);
    world
        .joints
        .iter()
        .map(|j| (rng.random_range(j.min..j.max) * 1e4).round() / 1e4)
        .collect()
}

/// Per-configuration output gathered for the CSV files.
struct Row {
    points: Vec<String>,
    /// Per scene: geometric, per-view overlaps.
    truth: Vec<(bool, Vec<bool>)>,
}

/// Generates a robot image set (see `docs/worlds.md` for the layout).
///
/// # Errors
/// [`RobotError::BadParam`] for a zero count or a size outside 16..=1024; write errors.
///
/// # Complexity
/// O(N V (P + L O)) for N configurations, V views, P pixels rendered per image, L links and
/// O obstacles per scene; parallel over configurations.
pub fn generate(cfg: &GenerateConfig) -> Result<GenerateReport, RobotError> {
    generate_limited(cfg, None)
}

/// The standard world of `kind`, every angle joint limited to `limits` (degrees, not
/// wrapping) when given: `[-135, 135]` turns the fully rotating `arm2` / `arm3` into
/// non-wrapping sets and gives the thesis's SCARA ranges.
///
/// # Errors
/// [`RobotError::BadParam`] for limits outside -180..=180, not increasing, or on a robot
/// without angle joints (the mobile robot).
pub fn limited_world(
    kind: RobotKind,
    size: u32,
    count: usize,
    seed: u64,
    limits: Option<[f64; 2]>,
) -> Result<World, RobotError> {
    let mut world = World::standard(kind, size, count, seed);
    let Some([lo, hi]) = limits else {
        return Ok(world);
    };
    if !(lo.is_finite() && hi.is_finite() && -180.0 <= lo && lo < hi && hi <= 180.0) {
        return Err(RobotError::BadParam {
            what: "limits",
            value: format!("{lo},{hi}"),
            hint: "give MIN,MAX in degrees with -180 <= MIN < MAX <= 180 (e.g. --limits=-135,135)",
        });
    }
    let mut any = false;
    for j in world.joints.iter_mut().filter(|j| j.name.ends_with("_deg")) {
        j.min = lo;
        j.max = hi;
        j.wraps = false;
        any = true;
    }
    if !any {
        return Err(RobotError::BadParam {
            what: "limits",
            value: format!("{lo},{hi} for the {} robot", kind.name()),
            hint: "joint limits apply to the arms' angle joints (arm2, arm3, scara, spatial3); the mobile robot has none",
        });
    }
    Ok(world)
}

/// [`generate`] with every angle joint limited to `limits` (see [`limited_world`]); `None`
/// is the standard world.
///
/// # Errors
/// As [`generate`] and [`limited_world`].
pub fn generate_limited(
    cfg: &GenerateConfig,
    limits: Option<[f64; 2]>,
) -> Result<GenerateReport, RobotError> {
    if cfg.count == 0 {
        return Err(RobotError::BadParam {
            what: "count",
            value: "0".into(),
            hint: "ask for at least 1 image (-n 1000)",
        });
    }
    if !(16..=1024).contains(&cfg.size) {
        return Err(RobotError::BadParam {
            what: "size",
            value: cfg.size.to_string(),
            hint: "use a square image side between 16 and 1024 pixels (default 100)",
        });
    }
    let world = limited_world(cfg.kind, cfg.size, cfg.count, cfg.seed, limits)?;
    let views = world.view_names();
    let view_refs: Vec<&str> = views.iter().map(String::as_str).collect();
    let writer = ImageSetWriter::create(&cfg.out, &view_refs, cfg.overwrite)?;
    let renderer = Renderer::new(&world);
    write_static_files(&writer, &renderer)?;

    let rows: Vec<Row> = (0..cfg.count)
        .into_par_iter()
        .map(|i| -> Result<Row, RobotError> {
            let q = sample_pose(&world, i);
            let name = image_name(i, cfg.count);
            let mut points = Vec::with_capacity(views.len());
            for (v, view) in views.iter().enumerate() {
                let r = renderer.render(&q, v);
                writer.write_image(view, &name, &r.image)?;
                writer.write_mask(view, &name, &r.mask)?;
                let mut s = String::new();
                for (l, pts) in renderer.tracked_points(&q, v).iter().enumerate() {
                    for (k, p) in pts.iter().enumerate() {
                        let _ = writeln!(s, "{name},{l},{k},{:.4},{:.4}", p[0], p[1]);
                    }
                }
                points.push(s);
            }
            let truth = (0..world.scenes.len())
                .map(|sc| {
                    let overlaps = (0..views.len())
                        .map(|v| renderer.overlaps_in_view(&q, sc, v))
                        .collect();
                    (renderer.collides_geometric(&q, sc), overlaps)
                })
                .collect();
            Ok(Row { points, truth })
        })
        .collect::<Result<_, _>>()?;

    let mut poses = String::from("image");
    for j in &world.joints {
        poses.push(',');
        poses.push_str(&j.name);
    }
    poses.push('\n');
    for i in 0..cfg.count {
        let _ = write!(poses, "{}", image_name(i, cfg.count));
        for v in sample_pose(&world, i) {
            let _ = write!(poses, ",{v:.4}");
        }
        poses.push('\n');
    }
    writer.write_text("poses.csv", &poses)?;
    writer.write_text("joints.ron", &joints_ron(&world))?;
    for (v, view) in views.iter().enumerate() {
        let mut s = String::from("image,link,point,x,y\n");
        for r in &rows {
            s.push_str(&r.points[v]);
        }
        writer.write_text(&format!("points/{view}.csv"), &s)?;
    }
    let mut summary = Vec::new();
    for (sc, scene) in world.scenes.iter().enumerate() {
        let mut s = String::from("image,geometric,image_overlap");
        for view in &views {
            let _ = write!(s, ",overlap_{view}");
        }
        s.push('\n');
        let (mut geo, mut img, mut agree) = (0, 0, 0);
        for (i, r) in rows.iter().enumerate() {
            let (g, ov) = &r.truth[sc];
            let all = ov.iter().all(|&b| b);
            geo += *g as usize;
            img += all as usize;
            agree += (*g == all) as usize;
            let _ = write!(s, "{},{},{}", image_name(i, cfg.count), *g as u8, all as u8);
            for &o in ov {
                let _ = write!(s, ",{}", o as u8);
            }
            s.push('\n');
        }
        writer.write_text(&format!("truth/scenes/{}/collisions.csv", scene.name), &s)?;
        summary.push((scene.name.clone(), geo, img, agree));
    }
    let mut text =
        String::from("scene,configurations,geometric_collisions,image_collisions,agreement\n");
    for (name, g, i, a) in &summary {
        let _ = writeln!(
            text,
            "{name},{},{g},{i},{:.4}",
            cfg.count,
            *a as f64 / cfg.count as f64
        );
    }
    writer.write_text("truth/summary.csv", &text)?;
    let out = writer.finish()?;
    Ok(GenerateReport {
        out,
        count: cfg.count,
        scenes: summary,
    })
}

/// world.ron, links.ron, backgrounds, obstacle scenes and the scenes' obstacle masks.
fn write_static_files(writer: &ImageSetWriter, r: &Renderer) -> Result<(), RobotError> {
    let world = r.world();
    let ron_cfg = ron::ser::PrettyConfig::new().depth_limit(6);
    let world_ron =
        ron::ser::to_string_pretty(world, ron_cfg.clone()).expect("a World always serialises");
    writer.write_text("world.ron", &(world_ron + "\n"))?;
    let links: Vec<String> = world
        .links()
        .iter()
        .map(|(n, c)| format!("    (name: \"{n}\", color: ({}, {}, {})),", c.0, c.1, c.2))
        .collect();
    writer.write_text("links.ron", &format!("[\n{}\n]\n", links.join("\n")))?;
    let size = world.size;
    for (v, view) in world.view_names().iter().enumerate() {
        writer.write_background(view, r.background(v))?;
        for (k, sc) in r.scenes().iter().enumerate() {
            if k == 0 {
                writer.write_obstacle_scene(None, view, &sc.images[v])?;
            }
            writer.write_obstacle_scene(Some(&sc.name), view, &sc.images[v])?;
            let mask = image::GrayImage::from_raw(
                size,
                size,
                sc.masks[v]
                    .iter()
                    .map(|&m| if m { 255 } else { 0 })
                    .collect(),
            )
            .expect("mask has size*size pixels");
            writer.write_gray_png(
                &format!("truth/scenes/{}/obstacle_mask/{view}.png", sc.name),
                &mask,
            )?;
        }
    }
    Ok(())
}

/// Whether `dir` looks like a generated robot set (has `world.ron`).
pub fn is_robot_set(dir: &Path) -> bool {
    dir.join("world.ron").is_file()
}

/// `joints.ron` for the world's joints (docs/imageset-format.md): `(wraps: true)` for a fully
/// rotating joint, else the limits the samples are drawn within.
pub fn joints_ron(world: &World) -> String {
    let mut s = String::from("// joint limits and wrap flags of poses.csv's columns\n{\n");
    for j in &world.joints {
        if j.wraps {
            let _ = writeln!(s, "    \"{}\": (wraps: true),", j.name);
        } else {
            let _ = writeln!(
                s,
                "    \"{}\": (min: {:?}, max: {:?}),",
                j.name, j.min, j.max
            );
        }
    }
    s.push_str("}\n");
    s
}
