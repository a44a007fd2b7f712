//! Per-link segmentation of robot images by the link colours of `links.ron`, and the per-node
//! per-view per-link Shi-Tomasi corner sets (thesis "Joins of Nearest Shi-Tomasi features":
//! "we assume that each link of the robot can be separated and that the Shi-Tomasi features
//! are computed on each link").
//!
//! `links.ron` (optional file of an image set) lists one colour per link:
//!
//! ```text
//! [(name: "link1", color: (230, 60, 40)), (name: "link2", color: (40, 200, 60))]
//! ```
//!
//! A pixel belongs to link `i` when each of its R, G, B values is within `tolerance` of
//! link `i`'s colour and no other link colour is closer (Chebyshev distance; ties go to the
//! earlier link). Each link's binary mask (0 / 255) is then fed to the Shi-Tomasi detector.

use std::path::{Path, PathBuf};

use image::{GrayImage, RgbImage};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::Point;
use super::shi_tomasi::{ShiTomasiError, ShiTomasiParams, good_features_to_track};

/// Errors reading `links.ron` or computing per-link corners.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum LinksError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not valid RON of the expected shape.
    #[error(
        "{path}: {message}. Expected a list like [(name: \"link1\", color: (230, 60, 40)), ...]"
    )]
    Parse {
        /// The file.
        path: PathBuf,
        /// What the RON parser said (with line and column).
        message: String,
    },
    /// The palette is empty or two links share a name or a colour.
    #[error("{path}: {message}")]
    Invalid {
        /// The file (or `<memory>`).
        path: PathBuf,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// Images of one node have a different number of views than the corner sets expect.
    #[error("node {node}: got {got} view images, expected {expected} (one per view)")]
    ViewCount {
        /// The node.
        node: usize,
        /// Images given.
        got: usize,
        /// Views expected.
        expected: usize,
    },
    /// Bad Shi-Tomasi parameters.
    #[error(transparent)]
    ShiTomasi(#[from] ShiTomasiError),
}

/// One robot link: its name and its colour in the images.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LinkSpec {
    /// Link name (as in `points/<view>.csv`'s `link` column).
    pub name: String,
    /// RGB colour the link is drawn with.
    pub color: (u8, u8, u8),
}

/// The link colours of an image set (`links.ron`) and the colour tolerance used to segment.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LinkPalette {
    /// The links, in file order.
    pub links: Vec<LinkSpec>,
    /// Largest per-channel difference (0..=255) for a pixel to count as a link's colour.
    /// Default: 32 (absorbs anti-aliasing and PNG quantisation, far below the distance
    /// between distinct link colours).
    pub tolerance: u8,
}

/// Default colour tolerance of [`LinkPalette`].
pub const DEFAULT_TOLERANCE: u8 = 32;

impl LinkPalette {
    /// A palette from link specs, checking names and colours are distinct.
    pub fn new(links: Vec<LinkSpec>, tolerance: u8) -> Result<LinkPalette, LinksError> {
        Self::checked(links, tolerance, Path::new("<memory>"))
    }

    fn checked(
        links: Vec<LinkSpec>,
        tolerance: u8,
        path: &Path,
    ) -> Result<LinkPalette, LinksError> {
        let invalid = |message: String| LinksError::Invalid {
            path: path.to_path_buf(),
            message,
        };
        if links.is_empty() {
            return Err(invalid(
                "no links listed; give at least one (name, color)".into(),
            ));
        }
        for (i, a) in links.iter().enumerate() {
            for b in &links[..i] {
                if a.name == b.name {
                    return Err(invalid(format!("link name {:?} appears twice", a.name)));
                }
                if a.color == b.color {
                    return Err(invalid(format!(
                        "links {:?} and {:?} share colour {:?}; each link needs its own colour",
                        b.name, a.name, a.color
                    )));
                }
            }
        }
        Ok(LinkPalette { links, tolerance })
    }

    /// Reads `links.ron` (see the module docs) with the default tolerance.
    pub fn read(path: &Path) -> Result<LinkPalette, LinksError> {
        let text = std::fs::read_to_string(path).map_err(|source| LinksError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let links: Vec<LinkSpec> = ron::from_str(&text).map_err(|e| LinksError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Self::checked(links, DEFAULT_TOLERANCE, path)
    }

    /// Number of links.
    pub fn len(&self) -> usize {
        self.links.len()
    }

    /// Whether there are no links (never true for a checked palette).
    pub fn is_empty(&self) -> bool {
        self.links.is_empty()
    }

    /// Index of a link by name.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// The link a pixel colour belongs to, if any.
    #[inline]
    pub fn classify(&self, rgb: [u8; 3]) -> Option<usize> {
        let mut best: Option<(usize, u8)> = None;
        for (i, l) in self.links.iter().enumerate() {
            let c = [l.color.0, l.color.1, l.color.2];
            let d = (0..3).map(|k| rgb[k].abs_diff(c[k])).max().unwrap_or(0);
            if d <= self.tolerance && best.is_none_or(|(_, bd)| d < bd) {
                best = Some((i, d));
            }
        }
        best.map(|b| b.0)
    }

    /// One binary mask (0 / 255) per link of `image`.
    ///
    /// # Complexity
    /// O(w·h·L) time for L links, O(w·h·L) space (the masks).
    pub fn segment(&self, image: &RgbImage) -> Vec<GrayImage> {
        let (w, h) = image.dimensions();
        let mut masks = vec![GrayImage::new(w, h); self.links.len()];
        for (x, y, p) in image.enumerate_pixels() {
            if let Some(i) = self.classify(p.0) {
                masks[i].put_pixel(x, y, image::Luma([255]));
            }
        }
        masks
    }

    /// Shi-Tomasi corners of each link of `image` (one point list per link, strongest first).
    pub fn link_corners(
        &self,
        image: &RgbImage,
        params: &ShiTomasiParams,
    ) -> Result<Vec<Vec<Point>>, ShiTomasiError> {
        self.segment(image)
            .iter()
            .map(|m| {
                good_features_to_track(m, params)
                    .map(|cs| cs.iter().map(|c| [c.x as f32, c.y as f32]).collect())
            })
            .collect()
    }
}

/// Per-node, per-view, per-link point sets (Shi-Tomasi corners of each link), stored flat so
/// that they serialise compactly into the baked roadmap.
///
/// ```text
/// set(node, view, link) = points[offsets[s] .. offsets[s + 1]],  s = (node·V + view)·L + link
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkCornerSets {
    /// View names, in image-set order.
    pub views: Vec<String>,
    /// Link names, in `links.ron` order.
    pub links: Vec<String>,
    offsets: Vec<u32>,
    points: Vec<Point>,
}

impl LinkCornerSets {
    /// Empty sets (no nodes yet) for these views and links.
    pub fn new(views: Vec<String>, links: Vec<String>) -> LinkCornerSets {
        LinkCornerSets {
            views,
            links,
            offsets: vec![0],
            points: Vec::new(),
        }
    }

    /// Appends one node's sets: `sets[view][link]` is that link's point list in that view.
    pub fn push_node(&mut self, sets: &[Vec<Vec<Point>>]) -> Result<(), LinksError> {
        let node = self.node_count();
        if sets.len() != self.views.len() {
            return Err(LinksError::ViewCount {
                node,
                got: sets.len(),
                expected: self.views.len(),
            });
        }
        for (v, per_link) in sets.iter().enumerate() {
            if per_link.len() != self.links.len() {
                return Err(LinksError::Invalid {
                    path: PathBuf::from("<memory>"),
                    message: format!(
                        "node {node} view {v}: {} link sets, expected {}",
                        per_link.len(),
                        self.links.len()
                    ),
                });
            }
        }
        for per_link in sets {
            for pts in per_link {
                self.points.extend_from_slice(pts);
                self.offsets.push(self.points.len() as u32);
            }
        }
        Ok(())
    }

    /// Computes every node's sets from its view images (`images(node)` returns one RGB
    /// image per view), in parallel, deterministically (node order is kept).
    ///
    /// # Complexity
    /// O(n·V·w·h·L) time; O(total corners) space.
    pub fn compute<F, E>(
        views: Vec<String>,
        palette: &LinkPalette,
        params: &ShiTomasiParams,
        n: usize,
        images: F,
    ) -> Result<LinkCornerSets, E>
    where
        F: Fn(usize) -> Result<Vec<RgbImage>, E> + Sync,
        E: From<LinksError> + Send,
    {
        use rayon::prelude::*;
        params.validate().map_err(LinksError::from)?;
        let nv = views.len();
        let per_node: Vec<Vec<Vec<Vec<Point>>>> = (0..n)
            .into_par_iter()
            .map(|u| {
                let imgs = images(u)?;
                if imgs.len() != nv {
                    return Err(E::from(LinksError::ViewCount {
                        node: u,
                        got: imgs.len(),
                        expected: nv,
                    }));
                }
                imgs.iter()
                    .map(|im| {
                        palette
                            .link_corners(im, params)
                            .map_err(|e| E::from(e.into()))
                    })
                    .collect()
            })
            .collect::<Result<_, E>>()?;
        let mut sets = LinkCornerSets::new(
            views,
            palette.links.iter().map(|l| l.name.clone()).collect(),
        );
        for s in &per_node {
            sets.push_node(s).map_err(E::from)?;
        }
        Ok(sets)
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        let per = (self.views.len() * self.links.len()).max(1);
        (self.offsets.len() - 1) / per
    }

    /// The point set of `link` of `node` in `view`.
    #[inline]
    pub fn set(&self, node: usize, view: usize, link: usize) -> &[Point] {
        let s = (node * self.views.len() + view) * self.links.len() + link;
        &self.points[self.offsets[s] as usize..self.offsets[s + 1] as usize]
    }

    /// Total number of stored points.
    pub fn point_count(&self) -> usize {
        self.points.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn palette() -> LinkPalette {
        LinkPalette::new(
            vec![
                LinkSpec {
                    name: "a".into(),
                    color: (200, 0, 0),
                },
                LinkSpec {
                    name: "b".into(),
                    color: (0, 200, 0),
                },
            ],
            32,
        )
        .unwrap()
    }

    #[test]
    fn classify_uses_tolerance_and_nearest() {
        let p = palette();
        assert_eq!(p.classify([200, 0, 0]), Some(0));
        assert_eq!(p.classify([180, 20, 10]), Some(0));
        assert_eq!(p.classify([150, 0, 0]), None);
        assert_eq!(p.classify([0, 232, 0]), Some(1));
        assert_eq!(p.classify([255, 255, 255]), None);
    }

    #[test]
    fn duplicate_colour_is_an_error() {
        let l = vec![
            LinkSpec {
                name: "a".into(),
                color: (1, 2, 3),
            },
            LinkSpec {
                name: "b".into(),
                color: (1, 2, 3),
            },
        ];
        let e = LinkPalette::new(l, 10).unwrap_err().to_string();
        assert!(e.contains("share colour"), "{e}");
    }

    #[test]
    fn reads_links_ron_and_reports_bad_files() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("links.ron");
        std::fs::write(
            &p,
            "[(name: \"l1\", color: (230, 60, 40)), (name: \"l2\", color: (40, 200, 60))]",
        )
        .unwrap();
        let pal = LinkPalette::read(&p).unwrap();
        assert_eq!(pal.len(), 2);
        assert_eq!(pal.links[1].color, (40, 200, 60));
        std::fs::write(&p, "[(name: \"l1\", colour: (1, 2, 3))]").unwrap();
        let e = LinkPalette::read(&p).unwrap_err().to_string();
        assert!(e.contains("links.ron"), "{e}");
    }

    #[test]
    fn corner_sets_round_trip() {
        let mut s = LinkCornerSets::new(vec!["v0".into()], vec!["a".into(), "b".into()]);
        s.push_node(&[vec![vec![[1.0, 2.0]], vec![]]]).unwrap();
        s.push_node(&[vec![vec![], vec![[3.0, 4.0], [5.0, 6.0]]]])
            .unwrap();
        assert_eq!(s.node_count(), 2);
        assert_eq!(s.set(0, 0, 0), &[[1.0, 2.0]]);
        assert!(s.set(0, 0, 1).is_empty());
        assert_eq!(s.set(1, 0, 1), &[[3.0, 4.0], [5.0, 6.0]]);
        let text = ron::to_string(&s).unwrap();
        let back: LinkCornerSets = ron::from_str(&text).unwrap();
        assert_eq!(back, s);
        assert!(matches!(
            s.push_node(&[]),
            Err(LinksError::ViewCount { .. })
        ));
    }

    #[test]
    fn segment_and_corners_of_a_two_link_image() {
        let p = palette();
        let mut img = RgbImage::new(30, 30);
        for y in 5..12 {
            for x in 5..20 {
                img.put_pixel(x, y, image::Rgb([200, 0, 0]));
            }
        }
        for y in 18..26 {
            for x in 10..16 {
                img.put_pixel(x, y, image::Rgb([0, 200, 0]));
            }
        }
        let masks = p.segment(&img);
        assert_eq!(masks[0].pixels().filter(|q| q.0[0] == 255).count(), 15 * 7);
        assert_eq!(masks[1].pixels().filter(|q| q.0[0] == 255).count(), 6 * 8);
        let c = p.link_corners(&img, &ShiTomasiParams::default()).unwrap();
        assert_eq!(c[0].len(), 4);
        assert_eq!(c[1].len(), 4);
        // Every corner of link a lies within 1 px of a corner of its rectangle.
        for q in &c[0] {
            let near = [(5.0, 5.0), (19.0, 5.0), (5.0, 11.0), (19.0, 11.0)]
                .iter()
                .any(|&(x, y): &(f32, f32)| (q[0] - x).abs() <= 1.0 && (q[1] - y).abs() <= 1.0);
            assert!(near, "{q:?}");
        }
    }
}
