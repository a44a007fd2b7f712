//! Tracked points (thesis "Ideal Tracked Points"): fixed points on the robot body whose
//! image position is known in every pose, read from `points/<view>.csv` of an image set.
//!
//! File format, one row per image, link and point (pixel coordinates, origin top-left):
//!
//! ```text
//! image,link,point,x,y
//! 00000.png,link1,0,12.5,40.0
//! 00000.png,link1,1,30.0,41.5
//! ```
//!
//! The points of a view are the `(link, point)` pairs in order of first appearance in its
//! file; every image must have every pair exactly once (ITP assumes points are known even
//! when occluded). Point `i` of node `u` corresponds to point `i` of node `v`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::Point;

/// Errors reading tracked points.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum PointsError {
    /// A file could not be opened or read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The header is not `image,link,point,x,y`.
    #[error("{path}: header is {found:?}; expected `image,link,point,x,y`")]
    Header {
        /// The file.
        path: PathBuf,
        /// What the header was.
        found: String,
    },
    /// A row is malformed (wrong number of fields, non-numeric or non-finite coordinate).
    #[error("{path}, line {line}: {message}")]
    Row {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// What is wrong.
        message: String,
    },
    /// An image name is not one of the set's images.
    #[error(
        "{path}, line {line}: image {image:?} is not in the image set (names must match images/<view>/ exactly)"
    )]
    UnknownImage {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// The name.
        image: String,
    },
    /// An image has a (link, point) twice.
    #[error("{path}, line {line}: image {image:?} has point ({link}, {point}) twice")]
    Duplicate {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// Image name.
        image: String,
        /// Link name.
        link: String,
        /// Point id.
        point: String,
    },
    /// An image lacks a (link, point) that other images have.
    #[error(
        "{path}: image {image:?} has no row for point ({link}, {point}); every image needs every tracked point"
    )]
    Missing {
        /// The file.
        path: PathBuf,
        /// Image name.
        image: String,
        /// Link name.
        link: String,
        /// Point id.
        point: String,
    },
}

/// Tracked points of every node in every view.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackedPoints {
    /// View names, in image-set order.
    pub views: Vec<String>,
    /// Per view, the `(link, point)` names of its tracked points, in storage order.
    pub keys: Vec<Vec<(String, String)>>,
    /// Per view, where its points start in a node's row (prefix sums of `keys[v].len()`).
    view_offsets: Vec<usize>,
    /// Row-major: node `u`'s points are `coords[u·P .. (u+1)·P]`, P = all views' points.
    coords: Vec<Point>,
}

impl TrackedPoints {
    /// Builds from per-view keys and per-node rows (each `P = Σ keys[v].len()` points, views
    /// concatenated in order).
    ///
    /// # Panics
    /// If a row has another length (a programming error; files go through
    /// [`TrackedPoints::read`], which reports bad data as errors).
    pub fn new(
        views: Vec<String>,
        keys: Vec<Vec<(String, String)>>,
        rows: Vec<Vec<Point>>,
    ) -> TrackedPoints {
        let mut view_offsets = vec![0];
        for k in &keys {
            view_offsets.push(view_offsets.last().copied().unwrap_or(0) + k.len());
        }
        let p = *view_offsets.last().unwrap_or(&0);
        let mut coords = Vec::with_capacity(rows.len() * p);
        for r in rows {
            assert_eq!(r.len(), p, "each row must hold every view's tracked points");
            coords.extend(r);
        }
        TrackedPoints {
            views,
            keys,
            view_offsets,
            coords,
        }
    }

    /// Reads `set/points/<view>.csv` for every view; `images` are the set's image names in
    /// node order.
    ///
    /// # Complexity
    /// O(rows · log n) time, O(n · P) space.
    pub fn read(
        set: &Path,
        views: &[String],
        images: &[String],
    ) -> Result<TrackedPoints, PointsError> {
        let index: BTreeMap<&str, usize> = images
            .iter()
            .enumerate()
            .map(|(i, s)| (s.as_str(), i))
            .collect();
        let mut keys = Vec::new();
        let mut per_view = Vec::new();
        for view in views {
            let path = set.join("points").join(format!("{view}.csv"));
            let (k, c) = read_view(&path, &index, images)?;
            keys.push(k);
            per_view.push(c);
        }
        let rows = (0..images.len())
            .map(|u| per_view.iter().flat_map(|c| c[u].iter().copied()).collect())
            .collect();
        Ok(TrackedPoints::new(views.to_vec(), keys, rows))
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        let p = self.points_per_node();
        self.coords.len().checked_div(p).unwrap_or(0)
    }

    /// Points per node, all views together.
    pub fn points_per_node(&self) -> usize {
        *self.view_offsets.last().unwrap_or(&0)
    }

    /// All tracked points of `node`, views concatenated.
    #[inline]
    pub fn node(&self, node: usize) -> &[Point] {
        let p = self.points_per_node();
        &self.coords[node * p..(node + 1) * p]
    }

    /// Tracked points of `node` in `view` (in `keys[view]` order).
    #[inline]
    pub fn view_points(&self, node: usize, view: usize) -> &[Point] {
        let row = self.node(node);
        &row[self.view_offsets[view]..self.view_offsets[view + 1]]
    }
}

type ViewData = (Vec<(String, String)>, Vec<Vec<Point>>);

fn read_view(
    path: &Path,
    index: &BTreeMap<&str, usize>,
    images: &[String],
) -> Result<ViewData, PointsError> {
    let io = |source| PointsError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(file);
    let header = rdr.headers().map_err(|e| PointsError::Row {
        path: path.to_path_buf(),
        line: 1,
        message: e.to_string(),
    })?;
    let h: Vec<&str> = header.iter().collect();
    if h != ["image", "link", "point", "x", "y"] {
        return Err(PointsError::Header {
            path: path.to_path_buf(),
            found: h.join(","),
        });
    }
    let mut keys: Vec<(String, String)> = Vec::new();
    let mut key_index: BTreeMap<(String, String), usize> = BTreeMap::new();
    // per image: key index -> point
    let mut got: Vec<BTreeMap<usize, Point>> = vec![BTreeMap::new(); images.len()];
    for rec in rdr.records() {
        let rec = rec.map_err(|e| PointsError::Row {
            path: path.to_path_buf(),
            line: e.position().map_or(0, |p| p.line()),
            message: e.to_string(),
        })?;
        let line = rec.position().map_or(0, |p| p.line());
        let row_err = |message: String| PointsError::Row {
            path: path.to_path_buf(),
            line,
            message,
        };
        if rec.len() != 5 {
            return Err(row_err(format!(
                "{} fields, expected 5 (image,link,point,x,y)",
                rec.len()
            )));
        }
        let image = &rec[0];
        let Some(&u) = index.get(image) else {
            return Err(PointsError::UnknownImage {
                path: path.to_path_buf(),
                line,
                image: image.into(),
            });
        };
        let mut coord = [0f32; 2];
        for (k, name) in [(3usize, "x"), (4, "y")] {
            let v: f32 = rec[k]
                .parse()
                .map_err(|_| row_err(format!("{name} = {:?} is not a number", &rec[k])))?;
            if !v.is_finite() {
                return Err(row_err(format!("{name} = {:?} is not finite", &rec[k])));
            }
            coord[k - 3] = v;
        }
        let key = (rec[1].to_string(), rec[2].to_string());
        let ki = *key_index.entry(key.clone()).or_insert_with(|| {
            keys.push(key.clone());
            keys.len() - 1
        });
        if got[u].insert(ki, coord).is_some() {
            return Err(PointsError::Duplicate {
                path: path.to_path_buf(),
                line,
                image: image.into(),
                link: key.0,
                point: key.1,
            });
        }
    }
    let mut rows = Vec::with_capacity(images.len());
    for (u, g) in got.iter().enumerate() {
        let mut r = Vec::with_capacity(keys.len());
        for (ki, key) in keys.iter().enumerate() {
            match g.get(&ki) {
                Some(p) => r.push(*p),
                None => {
                    return Err(PointsError::Missing {
                        path: path.to_path_buf(),
                        image: images[u].clone(),
                        link: key.0.clone(),
                        point: key.1.clone(),
                    });
                }
            }
        }
        rows.push(r);
    }
    Ok((keys, rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, view: &str, text: &str) {
        std::fs::create_dir_all(dir.join("points")).unwrap();
        std::fs::write(dir.join("points").join(format!("{view}.csv")), text).unwrap();
    }

    #[test]
    fn reads_two_views() {
        let d = tempfile::tempdir().unwrap();
        write(
            d.path(),
            "front",
            "image,link,point,x,y\na.png,l1,0,1,2\nb.png,l1,0,3,4\na.png,l2,0,5,6\nb.png,l2,0,7,8\n",
        );
        write(
            d.path(),
            "side",
            "image,link,point,x,y\nb.png,l1,0,9,9\na.png,l1,0,0.5,0.25\n",
        );
        let views = vec!["front".to_string(), "side".to_string()];
        let imgs = vec!["a.png".to_string(), "b.png".to_string()];
        let t = TrackedPoints::read(d.path(), &views, &imgs).unwrap();
        assert_eq!(t.node_count(), 2);
        assert_eq!(t.points_per_node(), 3);
        assert_eq!(t.view_points(0, 0), &[[1.0, 2.0], [5.0, 6.0]]);
        assert_eq!(t.view_points(1, 1), &[[9.0, 9.0]]);
        assert_eq!(t.node(0), &[[1.0, 2.0], [5.0, 6.0], [0.5, 0.25]]);
        assert_eq!(t.keys[0][1], ("l2".to_string(), "0".to_string()));
    }

    #[test]
    fn errors_name_file_line_and_value() {
        let d = tempfile::tempdir().unwrap();
        let views = vec!["v".to_string()];
        let imgs = vec!["a.png".to_string(), "b.png".to_string()];
        write(d.path(), "v", "image,link,point,x,y\na.png,l1,0,1,oops\n");
        let e = TrackedPoints::read(d.path(), &views, &imgs)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 2") && e.contains("oops") && e.contains("v.csv"),
            "{e}"
        );
        write(d.path(), "v", "image,link,point,x,y\na.png,l1,0,1,1\n");
        let e = TrackedPoints::read(d.path(), &views, &imgs)
            .unwrap_err()
            .to_string();
        assert!(e.contains("b.png") && e.contains("no row"), "{e}");
        write(d.path(), "v", "image,link,point,x,y\nz.png,l1,0,1,1\n");
        let e = TrackedPoints::read(d.path(), &views, &imgs)
            .unwrap_err()
            .to_string();
        assert!(e.contains("z.png"), "{e}");
        write(
            d.path(),
            "v",
            "image,link,point,x,y\na.png,l1,0,1,1\na.png,l1,0,1,1\n",
        );
        let e = TrackedPoints::read(d.path(), &views, &imgs)
            .unwrap_err()
            .to_string();
        assert!(e.contains("twice") && e.contains("line 3"), "{e}");
        write(d.path(), "v", "img,link,point,x,y\n");
        assert!(matches!(
            TrackedPoints::read(d.path(), &views, &imgs),
            Err(PointsError::Header { .. })
        ));
        let e = TrackedPoints::read(&d.path().join("nope"), &views, &imgs)
            .unwrap_err()
            .to_string();
        assert!(e.contains("cannot read"), "{e}");
    }
}
