//! Obstacle-mask policy against the generator's exact truth on the bundled arm3 set: for
//! foreground thresholds and margins, the share of free poses (geometric truth) the obstacle
//! test removes, beside the image test on exact masks, and colliding poses called free.
//! `cargo bench -p visual_roadmap_tools --bench obstacle_masks` (prints a table; docs/planning.md).
use visual_roadmap::collision::scene::{
    OBSTACLE_THRESHOLD, ObstacleShadows, dilate, obstacle_mask_with,
};
use visual_roadmap::collision::{ObstacleMasks, foreground_mask, free_space};
use visual_roadmap::roadmap::Roadmap;
fn main() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let r = Roadmap::load(root.join("assets/robots/arm3.roadmap.ron")).unwrap();
    let bg = image::open(root.join("assets/robots/arm3/background/top.png"))
        .unwrap()
        .into_rgb8();
    for scene in ["boxes", "narrow"] {
        let img = image::open(root.join(format!(
            "assets/robots/arm3/scenes/{scene}/obstacle_scene/top.png"
        )))
        .unwrap()
        .into_rgb8();
        let text = std::fs::read_to_string(root.join(format!(
            "assets/robots/arm3/truth/scenes/{scene}/collisions.csv"
        )))
        .unwrap();
        let rows: Vec<(String, bool, bool)> = text
            .lines()
            .skip(1)
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[0].to_string(), f[1] == "1", f[2] == "1")
            })
            .collect();
        let geo_free = rows.iter().filter(|r| !r.1).count();
        let exact_removed = rows.iter().filter(|r| !r.1 && r.2).count();
        println!(
            "{scene}: geometric-free {geo_free}, exact-mask image test removes {:.2} %",
            100.0 * exact_removed as f64 / geo_free as f64
        );
        let mut policies: Vec<(String, visual_roadmap::collision::RleMask)> = Vec::new();
        for t in [2u8, 4, 8, 12, 24] {
            for m in [0u32, 1] {
                let o = dilate(&foreground_mask(&img, &bg, t).unwrap(), m);
                policies.push((format!("threshold {t:>2} margin {m}"), o));
            }
        }
        for (name, s) in [
            ("keep", ObstacleShadows::Keep),
            ("ignore", ObstacleShadows::Ignore),
        ] {
            let t = r.mask_info().map_or(OBSTACLE_THRESHOLD, |m| m.1);
            let o = obstacle_mask_with(&img, &bg, t, s).unwrap();
            policies.push((format!("obstacle_mask, shadows {name}"), o));
        }
        {
            for (policy, o) in policies {
                let free = free_space(r.masks().unwrap(), &[ObstacleMasks::new(vec![o])]).unwrap();
                let (mut removed, mut bad_geo, mut bad_img) = (0, 0, 0);
                for (name, geo, im) in &rows {
                    let u = r.node_named(name).unwrap();
                    let f = free.is_free(u);
                    if !geo && !f {
                        removed += 1;
                    }
                    if *geo && f {
                        bad_geo += 1;
                    }
                    if *im && f {
                        bad_img += 1;
                    }
                }
                println!(
                    "  {policy}: removed-free {:.2} %, geometric-colliding called free {bad_geo}, exact-image-colliding called free {bad_img}",
                    100.0 * removed as f64 / geo_free as f64
                );
            }
        }
    }
}
