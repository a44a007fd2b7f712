//! What the experiment measures on, loaded from an image set with the product's own rules:
//! node masks and backgrounds as `roadmap bake` makes them ([`node_masks`],
//! [`view_background`]) and obstacles under the collision policy of `roadmap plan`
//! ([`obstacle_mask`]: the background difference above the obstacle threshold, cast shadows
//! left out).

use std::sync::Arc;

use visual_roadmap::bake::{NoProgress, node_masks, view_background};
use visual_roadmap::collision::scene::obstacle_mask;
use visual_roadmap::collision::{DEFAULT_THRESHOLD, NodeMasks, ObstacleMasks};
use visual_roadmap::features::{LinkCornerSets, LinkPalette, ShiTomasiParams, TrackedPoints};
use visual_roadmap::graph::NodeId;
use visual_roadmap::imageset::{ImageSet, PixelOptions};
use visual_roadmap::matrix::U8Rows;
use visual_roadmap::repr::PoseMetric;

use super::ExperimentError;

/// What [`evaluate`](super::evaluate) needs, loaded from an image set.
pub struct ExperimentInputs {
    /// Foreground of every node in every view.
    pub masks: Arc<NodeMasks>,
    /// The obstacle, one mask per view.
    pub obstacle: ObstacleMasks,
    /// Stitched RGB pixels per node (Img L2, RP L2).
    pub pixels: Option<U8Rows>,
    /// Joint angles (theta-G).
    pub poses: Option<PoseMetric>,
    /// Tracked points (ITP L2 and the ITP planner).
    pub points: Option<Arc<TrackedPoints>>,
    /// Per-link Shi-Tomasi corners (ST-H and the JNST planner).
    pub corners: Option<Arc<LinkCornerSets>>,
    /// What a link empty in one image only adds to ST-H, pixels.
    pub st_h_empty_penalty: f32,
}

/// Loads the experiment's inputs from an image set: node masks (`masks/` or the difference
/// from `background/` or the mean image, above [`DEFAULT_THRESHOLD`]), the obstacle of
/// `scenes/<scene>/obstacle_scene/<view>.png` (or the set's own `obstacle_scene/` when `scene`
/// is `None`) against the background above `obstacle_threshold`, grown by the safety margin,
/// pixels, poses, tracked points and per-link corners (whichever the set has). Only the
/// first `n` images are used.
///
/// # Errors
/// [`ExperimentError`] naming the file, view or scene at fault.
pub fn load_inputs(
    set: &ImageSet,
    scene: Option<&str>,
    n: usize,
    need_pixels: bool,
    obstacle_threshold: u8,
) -> Result<ExperimentInputs, ExperimentError> {
    let views = set.views();
    let n = n.min(set.len());
    let (all_masks, _) = node_masks(set, DEFAULT_THRESHOLD, &NoProgress)?;
    let masks = Arc::new(NodeMasks::new(
        all_masks.sizes().to_vec(),
        (0..n as NodeId)
            .map(|u| all_masks.node(u).to_vec())
            .collect(),
    )?);
    drop(all_masks);
    let mut obstacle_views = Vec::new();
    for (v, view) in views.iter().enumerate() {
        let img = match scene {
            Some(name) => {
                let file = if view.name.is_empty() {
                    "obstacle_scene.png".to_string()
                } else {
                    format!("{}.png", view.name)
                };
                let path = set
                    .root()
                    .join("scenes")
                    .join(name)
                    .join("obstacle_scene")
                    .join(file);
                image::open(&path)
                    .map_err(|cause| ExperimentError::SceneImage {
                        scene: name.to_string(),
                        path: path.clone(),
                        scenes: set.root().join("scenes"),
                        cause,
                    })?
                    .to_rgb8()
            }
            None => {
                set.load_obstacle_scene(v)?
                    .ok_or_else(|| ExperimentError::NoObstacleScene {
                        view: view.name.clone(),
                    })?
            }
        };
        let (background, _) = view_background(set, v, &NoProgress)?;
        obstacle_views.push(obstacle_mask(&img, &background, obstacle_threshold)?);
    }
    let obstacle = ObstacleMasks::new(obstacle_views);
    obstacle.check_against(masks.sizes())?;
    let view_names: Vec<String> = views.iter().map(|v| v.name.clone()).collect();
    let pixels = if need_pixels {
        let all = set.load_pixels(&PixelOptions::default(), &|_| {})?;
        Some(U8Rows::new(n, all.dim(), all.rows(0..n).to_vec()))
    } else {
        None
    };
    let poses = set.poses().map(|p| {
        PoseMetric::new(
            p.params().to_vec(),
            p.values()[..n * p.params().len()].to_vec(),
        )
    });
    let points = if set.root().join("points").is_dir() {
        // The files list every image of the set: read them whole, keep the first n nodes.
        let all = TrackedPoints::read(set.root(), &view_names, set.names())?;
        let rows = (0..n).map(|u| all.node(u).to_vec()).collect();
        Some(Arc::new(TrackedPoints::new(
            all.views.clone(),
            all.keys.clone(),
            rows,
        )))
    } else {
        None
    };
    let links = set.root().join("links.ron");
    let corners = if links.is_file() {
        let palette = LinkPalette::read(&links)?;
        let params = ShiTomasiParams::default();
        let c =
            LinkCornerSets::compute::<_, ExperimentError>(view_names, &palette, &params, n, |i| {
                (0..views.len())
                    .map(|v| set.load_image(v, i).map_err(ExperimentError::from))
                    .collect()
            })?;
        Some(Arc::new(c))
    } else {
        None
    };
    let diag = views
        .iter()
        .map(|v| ((v.width as f32).powi(2) + (v.height as f32).powi(2)).sqrt())
        .fold(0.0, f32::max);
    Ok(ExperimentInputs {
        masks,
        obstacle,
        pixels,
        poses,
        points,
        corners,
        st_h_empty_penalty: diag,
    })
}
