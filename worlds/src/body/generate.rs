//! `roadmap generate body`: samples the agent's poses (the same for every age given one seed),
//! renders the `arm` and `hand` views in parallel and writes the image set with masks,
//! tracked points, the obstacle scenes and `truth/`.

use std::fmt::Write as _;
use std::path::PathBuf;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::BodyError;
use super::render::{BodyRenderer, BodyView};
use super::truth::BodyTruth;
use super::world::{BodyWorld, JOINT_LIMITS, JOINT_NAMES, Palette};
use crate::robots::generate::image_name;
use visual_roadmap::imageset::writer::ImageSetWriter;

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyConfig {
    /// Number of poses (images per view), >= 1.
    pub count: usize,
    /// Age 1, 2 or 3 (arm width x1.1, arm length x1.2, body x1.15 per step).
    pub age: u32,
    /// Image side, pixels (16..=1024).
    pub size: u32,
    /// Seed of the joint samples: the same seed gives the same poses at every age.
    pub seed: u64,
    /// Colours.
    pub palette: Palette,
    /// Gaussian noise per image channel (standard deviation, 0..=64).
    pub noise: f64,
    /// Output folder.
    pub out: PathBuf,
    /// Replace an existing non-empty output folder.
    pub overwrite: bool,
}

/// Summary of a generated set.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyReport {
    /// Where the set is.
    pub out: PathBuf,
    /// Images per view.
    pub count: usize,
    /// Poses whose arm touches or overlaps the body.
    pub self_contact: usize,
    /// Free poses whose hand touches the body from outside (labelled by mark).
    pub touching: usize,
    /// Per scene: name and the poses touching its obstacles.
    pub scenes: Vec<(String, usize)>,
}

/// Pose `i` of seed `seed`: uniform within the thesis's joint limits, from ChaCha8 stream `i`
/// (independent of thread count, order and age), rounded to 4 decimals as `poses.csv` holds
/// it.
pub fn sample_pose(seed: u64, i: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x626f_6479_0000_0000);
    rng.set_stream(i as u64);
    JOINT_LIMITS
        .iter()
        .map(|&(lo, hi)| (rng.random_range(lo..hi) * 1e4).round() / 1e4)
        .collect()
}

/// The hand coming within this distance of the body (workspace units, about one pixel at
/// 128 pixels) counts as touching it.
pub const TOUCH_EPS: f64 = 0.016;

struct Row {
    points: [String; 2],
    self_contact: bool,
    touching: Option<&'static str>,
    hand: [f64; 2],
    scenes: Vec<bool>,
}

/// Generates a body-schema image set (layout in `docs/body-schema.md`).
///
/// # Errors
/// [`BodyError::BadParam`] for a zero count, an age outside 1..=3, a size outside 16..=1024
/// or noise outside 0..=64; write errors.
///
/// # Complexity
/// O(N (P + A s^2)) for N poses, P pixels per image, A pixels near the arm's outline and s
/// the supersampling; parallel over poses.
pub fn generate_body(cfg: &BodyConfig) -> Result<BodyReport, BodyError> {
    let bad = |what: &'static str, value: String, hint: &'static str| {
        Err(BodyError::BadParam { what, value, hint })
    };
    if cfg.count == 0 {
        return bad("count", "0".into(), "ask for at least 1 image (-n 3000)");
    }
    if !(1..=3).contains(&cfg.age) {
        return bad("age", cfg.age.to_string(), "use --age 1, 2 or 3");
    }
    if !(16..=1024).contains(&cfg.size) {
        return bad(
            "size",
            cfg.size.to_string(),
            "use a square image side between 16 and 1024 pixels (default 128)",
        );
    }
    if !(cfg.noise.is_finite() && (0.0..=64.0).contains(&cfg.noise)) {
        return bad(
            "noise",
            cfg.noise.to_string(),
            "use a standard deviation 0..=64 (e.g. --noise 6)",
        );
    }
    let world = BodyWorld::new(
        cfg.age,
        cfg.size,
        cfg.count,
        cfg.seed,
        cfg.palette,
        cfg.noise,
    );
    let renderer = BodyRenderer::new(&world);
    let truth = BodyTruth::new(&world);
    let views: Vec<&str> = BodyView::ALL.iter().map(|v| v.name()).collect();
    let writer = ImageSetWriter::create(&cfg.out, &views, cfg.overwrite)?;

    let ron_cfg = ron::ser::PrettyConfig::new().depth_limit(4);
    let text = ron::ser::to_string_pretty(&world, ron_cfg).expect("a BodyWorld always serialises");
    writer.write_text("body.ron", &(text + "\n"))?;
    let colors = world.palette.colors();
    let names = ["upper_arm", "forearm", "hand"];
    let links: Vec<String> = names
        .iter()
        .zip(colors.links)
        .map(|(n, c)| format!("    (name: \"{n}\", color: ({}, {}, {})),", c.0, c.1, c.2))
        .collect();
    writer.write_text("links.ron", &format!("[\n{}\n]\n", links.join("\n")))?;
    for v in &views {
        writer.write_background(v, renderer.background())?;
    }
    for sc in renderer.scenes() {
        writer.write_obstacle_scene(Some(&sc.name), "arm", &sc.image)?;
        let mask = image::GrayImage::from_raw(
            cfg.size,
            cfg.size,
            sc.mask.iter().map(|&m| if m { 255 } else { 0 }).collect(),
        )
        .expect("mask has size*size pixels");
        writer.write_gray_png(
            &format!("truth/scenes/{}/obstacle_mask/arm.png", sc.name),
            &mask,
        )?;
    }

    let rows: Vec<Row> = (0..cfg.count)
        .into_par_iter()
        .map(|i| -> Result<Row, BodyError> {
            let q = sample_pose(cfg.seed, i);
            let name = image_name(i, cfg.count);
            for (vi, view) in BodyView::ALL.iter().enumerate() {
                let (img, mask) = renderer.render(&q, *view, (i * 2 + vi) as u64);
                writer.write_image(view.name(), &name, &img)?;
                writer.write_mask(view.name(), &name, &mask)?;
            }
            let pts = renderer.tracked_points(&q);
            let mut arm_pts = String::new();
            for (l, link) in pts.iter().enumerate() {
                for (k, p) in link.iter().enumerate() {
                    let _ = writeln!(arm_pts, "{name},{l},{k},{:.4},{:.4}", p[0], p[1]);
                }
            }
            let mut hand_pts = String::new();
            for (k, p) in pts[2].iter().enumerate() {
                let _ = writeln!(hand_pts, "{name},0,{k},{:.4},{:.4}", p[0], p[1]);
            }
            Ok(Row {
                points: [arm_pts, hand_pts],
                self_contact: truth.self_contact(&q),
                touching: truth.touching(&q, TOUCH_EPS).map(|m| m.name()),
                hand: truth.hand_position(&q),
                scenes: (0..world.scenes.len())
                    .map(|s| truth.obstacle_contact(&q, s))
                    .collect(),
            })
        })
        .collect::<Result<_, _>>()?;

    let mut poses = format!("image,{}\n", JOINT_NAMES.join(","));
    for i in 0..cfg.count {
        let q = sample_pose(cfg.seed, i);
        let _ = writeln!(
            poses,
            "{},{:.4},{:.4},{:.4}",
            image_name(i, cfg.count),
            q[0],
            q[1],
            q[2]
        );
    }
    writer.write_text("poses.csv", &poses)?;
    let mut joints = String::from("// joint limits of poses.csv's columns (thesis ch. 5)\n{\n");
    for (n, (lo, hi)) in JOINT_NAMES.iter().zip(JOINT_LIMITS) {
        let _ = writeln!(joints, "    \"{n}\": (min: {lo:?}, max: {hi:?}),");
    }
    joints.push_str("}\n");
    writer.write_text("joints.ron", &joints)?;
    for (v, view) in views.iter().enumerate() {
        let mut s = String::from("image,link,point,x,y\n");
        for r in &rows {
            s.push_str(&r.points[v]);
        }
        writer.write_text(&format!("points/{view}.csv"), &s)?;
    }
    let mut s = String::from("image,self_contact,touching,hand_x,hand_y\n");
    for (i, r) in rows.iter().enumerate() {
        let _ = writeln!(
            s,
            "{},{},{},{:.5},{:.5}",
            image_name(i, cfg.count),
            r.self_contact as u8,
            r.touching.unwrap_or(""),
            r.hand[0],
            r.hand[1]
        );
    }
    writer.write_text("truth/self_contact.csv", &s)?;
    let mut scenes = Vec::new();
    for (k, sc) in world.scenes.iter().enumerate() {
        let mut s = String::from("image,obstacle_contact\n");
        let mut n = 0;
        for (i, r) in rows.iter().enumerate() {
            n += r.scenes[k] as usize;
            let _ = writeln!(s, "{},{}", image_name(i, cfg.count), r.scenes[k] as u8);
        }
        writer.write_text(&format!("truth/scenes/{}/collisions.csv", sc.name), &s)?;
        scenes.push((sc.name.clone(), n));
    }
    let self_contact = rows.iter().filter(|r| r.self_contact).count();
    let touching = rows.iter().filter(|r| r.touching.is_some()).count();
    let mut summary = String::from("what,poses,count\n");
    let _ = writeln!(summary, "self_contact,{},{self_contact}", cfg.count);
    let _ = writeln!(summary, "touching,{},{touching}", cfg.count);
    for (n, c) in &scenes {
        let _ = writeln!(summary, "scene_{n},{},{c}", cfg.count);
    }
    writer.write_text("truth/summary.csv", &summary)?;
    let out = writer.finish()?;
    Ok(BodyReport {
        out,
        count: cfg.count,
        self_contact,
        touching,
        scenes,
    })
}
