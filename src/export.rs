//! A baked roadmap against its image set and scenes, for other tools: edges and free space as
//! CSV (`roadmap export`), the obstacles of scene folders under the roadmap's collision policy
//! ([`crate::collision::scene`]) that `roadmap plan` and `roadmap export --free` share,
//! query images linked to the roadmap as planning endpoints, and the local planners built over
//! the roadmap and its set.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use image::RgbImage;
use thiserror::Error;

use crate::bake::{BakeError, NoProgress, view_background};
use crate::collision::scene::{
    ObstacleShadows, SceneError, obstacle_mask_with, scene_images, scene_images_seen,
};
use crate::collision::{CollisionError, DEFAULT_THRESHOLD, ObstacleMasks, free_space};
use crate::graph::{Graph, NodeId};
use crate::imageset::{ImageSet, ImageSetError, PixelOptions};
use crate::planning::ImageEndpoint;
use crate::repr::MetricSpec;
use crate::roadmap::Roadmap;

/// Why a roadmap's obstacles or an export could not be made.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ExportError {
    /// The roadmap's image set (for its backgrounds) could not be opened.
    #[error("opening the roadmap's image set {} for its background", set.display())]
    ImageSet {
        /// The image-set folder.
        set: PathBuf,
        /// The reader's error (boxed: it is large, and rare).
        #[source]
        source: Box<ImageSetError>,
    },
    /// The roadmap's image set no longer has the views the roadmap was baked from (a view
    /// gone, or its images or background of another size).
    #[error(
        "the image set {} changed since the roadmap was baked: {detail}; re-bake the roadmap from the set as it is now",
        set.display()
    )]
    SetChanged {
        /// The image-set folder.
        set: PathBuf,
        /// What differs, naming the file or view.
        detail: String,
    },
    /// A view's background could not be made.
    #[error(transparent)]
    Background(#[from] BakeError),
    /// The obstacle scenes could not be read.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// Masks do not fit together.
    #[error(transparent)]
    Collision(#[from] CollisionError),
    /// The roadmap's images could not be read for a query image's distances.
    #[error(transparent)]
    Pixels(ImageSetError),
    /// Query images need a roadmap baked with the pixel metric.
    #[error("image endpoints need a roadmap baked with the `pixels` metric (this one: {0})")]
    NotPixelMetric(String),
    /// A local planner could not be built.
    #[error(transparent)]
    Planner(#[from] crate::local_planner::LocalPlannerError),
    /// ITP's tracked points could not be read.
    #[error("ITP needs tracked points in {}", dir.display())]
    Points {
        /// The set's `points/` folder.
        dir: PathBuf,
        /// The reader's error (boxed: it is large, and rare).
        #[source]
        source: Box<crate::features::PointsError>,
    },
    /// JNST's link colours could not be read.
    #[error("JNST needs the set's links.ron (one colour per link)")]
    Palette(#[source] crate::features::LinksError),
    /// JNST's per-link corners could not be computed.
    #[error(transparent)]
    Corners(#[from] crate::features::LinksError),
    /// The roadmap was baked without foreground masks.
    #[error("the roadmap has no foreground masks: re-bake it with `roadmap bake <set> --masks on`")]
    NoMasks,
}

/// The foreground threshold the roadmap's masks were made with (the default for a roadmap
/// without masks): obstacles and query images must be cut out the same way.
pub fn mask_threshold(roadmap: &Roadmap) -> u8 {
    roadmap
        .mask_info()
        .map(|m| m.1)
        .unwrap_or(DEFAULT_THRESHOLD)
}

/// The background of every view of the roadmap's image set: `background/<view>.png`, else the
/// mean of the view's images ([`view_background`], as the roadmap's masks were made).
///
/// # Errors
/// [`ExportError::ImageSet`], [`ExportError::SetChanged`] when a view of the roadmap is
/// missing from the set or has another size there (naming the background file), or
/// [`ExportError::Background`].
pub fn backgrounds(roadmap: &Roadmap) -> Result<Vec<RgbImage>, ExportError> {
    let set_path = roadmap.image_set_path();
    // The set's own backgrounds, read without scanning its images (a 5,000-image set's
    // headers and masks cost half a second per call); a view without one falls back to the
    // full scan below, which makes the mean background and names what changed.
    let views: Vec<(&str, u32, u32)> = roadmap
        .views()
        .iter()
        .map(|v| (v.name.as_str(), v.width, v.height))
        .collect();
    match ImageSet::read_backgrounds(&set_path, &views) {
        Ok(Some(bgs)) => return Ok(bgs),
        Ok(None) => {}
        Err(ImageSetError::SceneSize {
            path,
            view,
            expected,
            found,
        }) => {
            return Err(ExportError::SetChanged {
                set: set_path.clone(),
                detail: format!(
                    "background {} is {}x{} but the roadmap's view {view} is {}x{}",
                    path.display(),
                    found.width,
                    found.height,
                    expected.width,
                    expected.height
                ),
            });
        }
        // Anything else (a set that moved, an unreadable folder) is reported by the scan.
        Err(_) => {}
    }
    let set = ImageSet::open(&set_path).map_err(|source| ExportError::ImageSet {
        set: set_path.clone(),
        source: Box::new(source),
    })?;
    roadmap
        .views()
        .iter()
        .map(|want| {
            let Some(vi) = set.views().iter().position(|v| v.name == want.name) else {
                return Err(ExportError::SetChanged {
                    set: set_path.clone(),
                    detail: format!("it has no view {:?}", want.name),
                });
            };
            let view = &set.views()[vi];
            if (view.width, view.height) != (want.width, want.height) {
                let what = view
                    .background_path()
                    .map(|p| format!("background {}", p.display()))
                    .unwrap_or_else(|| format!("the images of view {:?}", want.name));
                return Err(ExportError::SetChanged {
                    set: set_path.clone(),
                    detail: format!(
                        "{what} is {}x{} but the roadmap's view {:?} is {}x{}",
                        view.width, view.height, want.name, want.width, want.height
                    ),
                });
            }
            Ok(view_background(&set, vi, &NoProgress)?.0)
        })
        .collect()
}

/// The obstacle scenes of `folder` for the roadmap's views
/// ([`scene_images`](crate::collision::scene::scene_images)).
///
/// # Errors
/// [`ExportError::Scene`] naming the folder, view or file.
pub fn roadmap_scene_images(
    folder: &Path,
    roadmap: &Roadmap,
) -> Result<Vec<RgbImage>, ExportError> {
    let views = roadmap.views();
    Ok(scene_images(
        folder,
        views.iter().map(|v| (v.name.as_str(), v.width, v.height)),
    )?)
}

/// The obstacle of the scenes in `folder` for `roadmap`: per view the scene's difference from
/// `backgrounds` at the roadmap's mask threshold, grown by the safety margin
/// ([`obstacle_mask`](crate::collision::scene::obstacle_mask): cast shadows taken out). Returns the masks and the scene images (for rendering).
///
/// # Errors
/// [`ExportError::Scene`] or [`ExportError::Collision`].
pub fn obstacles(
    folder: &Path,
    roadmap: &Roadmap,
    backgrounds: &[RgbImage],
) -> Result<(ObstacleMasks, Vec<RgbImage>), ExportError> {
    obstacles_with(folder, roadmap, backgrounds, ObstacleShadows::default())
}

/// [`obstacles`] with an explicit cast-shadow policy ([`obstacle_mask_with`]; `roadmap plan
/// --obstacle-shadows`): [`ObstacleShadows::Ignore`] takes the shadows out of the obstacle
/// (the default), [`ObstacleShadows::Keep`] counts them as obstacle.
///
/// **The obstacle rule over the views that have an image.** `folder` needs an obstacle image
/// for at least one of the roadmap's views ([`scene_images_seen`]). A view without one does
/// not see the obstacle ([`ObstacleMasks::from_seen`]): it never proves a configuration free,
/// so a view without an obstacle image never hides a collision seen in another view, and the
/// multi-view rule is decided by the views that have one. Its scene image (for rendering) is
/// the view's background.
///
/// # Errors
/// [`ExportError::Scene`] (no image for any view: [`SceneError::NoView`], naming the files
/// expected) or [`ExportError::Collision`].
pub fn obstacles_with(
    folder: &Path,
    roadmap: &Roadmap,
    backgrounds: &[RgbImage],
    shadows: ObstacleShadows,
) -> Result<(ObstacleMasks, Vec<RgbImage>), ExportError> {
    let views = roadmap.views();
    let seen = scene_images_seen(
        folder,
        views.iter().map(|v| (v.name.as_str(), v.width, v.height)),
    )?;
    let threshold = mask_threshold(roadmap);
    let masks = seen
        .iter()
        .zip(backgrounds)
        .map(|(s, bg)| {
            s.as_ref()
                .map(|s| obstacle_mask_with(s, bg, threshold, shadows))
                .transpose()
        })
        .collect::<Result<Vec<_>, _>>()?;
    let sizes: Vec<(u32, u32)> = views.iter().map(|v| (v.width, v.height)).collect();
    let scenes = seen
        .into_iter()
        .zip(backgrounds)
        .map(|(s, bg)| s.unwrap_or_else(|| bg.clone()))
        .collect();
    Ok((ObstacleMasks::from_seen(masks, &sizes), scenes))
}

/// A query configuration given as images (one per roadmap view, each the view's size), linked
/// to the roadmap as the thesis's "Start and Goal States" do: its foreground masks against
/// `backgrounds` at the roadmap's mask threshold, and its pixel-L2 distance to every node
/// under the roadmap's own pixel options.
///
/// # Errors
/// [`ExportError::NotPixelMetric`] for a roadmap baked with another metric,
/// [`ExportError::Pixels`] when its images cannot be read, [`ExportError::Collision`] for a
/// query image of the wrong size.
///
/// # Complexity
/// O(n d) for n nodes of d pixel values (the roadmap's images are decoded once).
pub fn image_endpoint(
    r: &Roadmap,
    images: &[RgbImage],
    backgrounds: &[RgbImage],
) -> Result<ImageEndpoint, ExportError> {
    let threshold = mask_threshold(r);
    let masks = images
        .iter()
        .zip(backgrounds)
        .map(|(i, b)| crate::collision::foreground_mask(i, b, threshold))
        .collect::<Result<Vec<_>, _>>()?;
    let MetricSpec::Pixels(px) = &r.bake_params().metric else {
        return Err(ExportError::NotPixelMetric(
            r.bake_params().metric.describe(),
        ));
    };
    let views = r.views();
    let set = ImageSet::open(r.image_set_path()).map_err(ExportError::Pixels)?;
    let sel: Vec<usize> = if px.views.is_empty() {
        (0..views.len()).collect()
    } else {
        px.views
            .iter()
            .filter_map(|n| views.iter().position(|v| &v.name == n))
            .collect()
    };
    let opts = PixelOptions {
        grayscale: px.grayscale,
        downscale: px.downscale,
    };
    let rows = set
        .load_pixels_of(&sel, &opts, &|_| {})
        .map_err(ExportError::Pixels)?;
    let query = opts.pixel_row(&sel.iter().map(|&v| &images[v]).collect::<Vec<_>>());
    let distances: Vec<f32> = (0..rows.len())
        .map(|i| {
            let sq: u64 = rows
                .row(i)
                .iter()
                .zip(&query)
                .map(|(&a, &b)| (a.abs_diff(b) as u64).pow(2))
                .sum();
            (sq as f64).sqrt() as f32
        })
        .collect();
    Ok(ImageEndpoint { masks, distances })
}

/// Which local planner checks a path's edges against the obstacles (thesis "Local Planner in
/// VRM"; `roadmap plan --local-planner`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LocalPlannerKind {
    /// Node checks only.
    None,
    /// Superimposed common neighbourhood (needs only the roadmap).
    Lts,
    /// Segments between tracked points (needs the set's `points/`).
    Itp,
    /// Joined Shi-Tomasi corners per link (needs `links.ron` and the images).
    Jnst,
}

/// LTS over `graph` (the roadmap's graph, shared with the caller's planner) and the roadmap's
/// masks; when the roadmap has poses, its supports are restricted to each edge's joint-space
/// ellipse ([`crate::local_planner::Lts::with_poses`]), as `roadmap plan` and the robots of
/// the Bevy plugin use it. Images only: the thesis's LTS.
///
/// # Errors
/// [`ExportError::NoMasks`] for a roadmap baked without masks; a graph that is not the
/// roadmap's (another node count) is refused too.
pub fn lts(
    r: &Roadmap,
    graph: std::sync::Arc<Graph>,
) -> Result<crate::local_planner::Lts, ExportError> {
    let Some(masks) = r.masks() else {
        return Err(ExportError::NoMasks);
    };
    let lts = crate::local_planner::Lts::new(graph, masks.clone())?;
    Ok(match r.poses() {
        Some(poses) if !r.pose_params().is_empty() => lts.with_poses(r.pose_params(), poses)?,
        _ => lts,
    })
}

/// Builds the local planner `kind` over the roadmap (and, for ITP / JNST, its image set);
/// `None` for [`LocalPlannerKind::None`].
///
/// # Errors
/// [`ExportError::NoMasks`] for a roadmap baked without masks, or what reading the planner's
/// data returns, naming the file.
pub fn local_planner(
    kind: LocalPlannerKind,
    r: &Roadmap,
) -> Result<Option<Box<dyn crate::collision::LocalPlanner>>, ExportError> {
    use crate::features::{LinkCornerSets, LinkPalette, ShiTomasiParams, TrackedPoints};
    use crate::local_planner::{Itp, Jnst};
    use std::sync::Arc;
    let Some(masks) = r.masks() else {
        return Err(ExportError::NoMasks);
    };
    let set = r.image_set_path();
    let views: Vec<String> = r.views().iter().map(|v| v.name.clone()).collect();
    let names: Vec<String> = (0..r.len() as NodeId)
        .map(|u| r.name(u).to_string())
        .collect();
    Ok(match kind {
        LocalPlannerKind::None => None,
        LocalPlannerKind::Lts => Some(Box::new(lts(r, Arc::new(r.graph().clone()))?)),
        LocalPlannerKind::Itp => {
            let points = TrackedPoints::read(&set, &views, &names).map_err(|source| {
                ExportError::Points {
                    dir: set.join("points"),
                    source: Box::new(source),
                }
            })?;
            Some(Box::new(Itp::with_default_radius(
                masks.clone(),
                Arc::new(points),
            )?))
        }
        LocalPlannerKind::Jnst => {
            let palette =
                LinkPalette::read(&set.join("links.ron")).map_err(ExportError::Palette)?;
            let image_set = ImageSet::open(&set).map_err(ExportError::Pixels)?;
            let corners = LinkCornerSets::compute(
                views.clone(),
                &palette,
                &ShiTomasiParams::default(),
                r.len(),
                |i| {
                    (0..views.len())
                        .map(|v| image_set.load_image(v, i).map_err(ExportError::Pixels))
                        .collect::<Result<Vec<_>, _>>()
                },
            )?;
            Some(Box::new(Jnst::with_default_radius(
                masks.clone(),
                Arc::new(corners),
            )?))
        }
    })
}

/// CSV-quotes a field when needed.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The edge list as CSV: `u,v,weight` (image names), one undirected edge per row.
pub fn edges_csv(r: &Roadmap) -> String {
    let mut s = String::from("u,v,weight\n");
    for (u, v, w) in r.graph().edges() {
        let _ = writeln!(s, "{},{},{w}", csv_field(r.name(u)), csv_field(r.name(v)));
    }
    s
}

/// `image,free` for every node under the obstacles of all `folders` together, and the number
/// of free nodes.
///
/// # Errors
/// [`ExportError::NoMasks`] for a roadmap baked without masks, or what [`obstacles`] returns.
pub fn free_csv(r: &Roadmap, folders: &[PathBuf]) -> Result<(String, usize), ExportError> {
    free_csv_with(r, folders, ObstacleShadows::default())
}

/// [`free_csv`] with an explicit cast-shadow policy ([`obstacles_with`]).
///
/// # Errors
/// As [`free_csv`].
pub fn free_csv_with(
    r: &Roadmap,
    folders: &[PathBuf],
    shadows: ObstacleShadows,
) -> Result<(String, usize), ExportError> {
    let Some(masks) = r.masks() else {
        return Err(ExportError::NoMasks);
    };
    let bgs = backgrounds(r)?;
    let obs: Vec<ObstacleMasks> = folders
        .iter()
        .map(|f| obstacles_with(f, r, &bgs, shadows).map(|o| o.0))
        .collect::<Result<_, _>>()?;
    let free = free_space(masks, &obs)?;
    let mut s = String::from("image,free\n");
    for u in 0..r.len() as NodeId {
        s.push_str(&format!("{},{}\n", csv_field(r.name(u)), free.is_free(u)));
    }
    Ok((s, free.free_count()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_fields_are_quoted_only_when_needed() {
        assert_eq!(csv_field("00001.png"), "00001.png");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(csv_field("two\nlines"), "\"two\nlines\"");
    }
}
