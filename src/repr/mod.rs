//! Representations of configurations and their metrics (thesis Table "metrics").
//!
//! A [`MetricSpec`] names a representation and its distance; the bake pipeline turns it
//! into a [`crate::kernels::Metric`] over the image set:
//!
//! | spec | representation | distance | thesis |
//! |---|---|---|---|
//! | `pixels` | raw pixels (u8, RGB or gray, optional downscale) | L2 | "Img L2" |
//! | `projection:D` | Gaussian random projection of the pixels to D dims | L2 | "RP L2" |
//! | `pose` | `poses.csv` parameters | circular for angles, summed; L2 for the rest | "theta-G" |
//! | `actuator:D` (`pose-projection:D`) | joint angles (wrapping ones as cos/sin), Gaussian random projection to D dims | L2 | ch. 5 "actuator manifold" |
//! | `itp` | ideal tracked points (`points/<view>.csv`) | L2 over coordinates | "ITP L2" |
//! | `st-h` | Shi-Tomasi corners per link (`links.ron` colours) | Hausdorff, summed over links | "ST-H" |
//! | `a*pixels + b*pose` | several of the above | weighted sum of normalised terms | ch. 5 joint manifold |
//!
//! A pixel term reads the views given on the command line unless it names its own in
//! brackets: `pixels[arm]`, `projection[hand]:2000`, `pixels[arm|hand,gray,/2]` (views
//! separated by `|`, `gray` for one gray channel, `/N` for a downscale), the form
//! [`MetricSpec::describe`] prints. `pose[q1_deg,q2_deg]` and `actuator[q1_deg]:1000` pick
//! pose columns the same way.
//!
//! In a combination every term is divided by its *scale*, the mean distance between random
//! pairs of images under that term (measured at bake time, recorded in the roadmap), so
//! `1*pixels + 1*pose` weighs both equally on average and the weights mean what they say.

pub mod actuator;
pub mod combined;
pub mod hausdorff;
pub mod pixels;
pub mod projection;

pub use combined::{Combined, PoseMetric};
pub use hausdorff::{ItpL2, StHausdorff};
pub use pixels::PixelL2;
pub use projection::{F32L2, GaussianProjection, ProjectionError};

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Which pixels a pixel-based representation reads.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PixelSpec {
    /// Views to use, by name (empty = all views, stitched in view order).
    #[serde(default)]
    pub views: Vec<String>,
    /// Convert to one gray channel first.
    #[serde(default)]
    pub grayscale: bool,
    /// Integer box-filter downscale factor (1 = none).
    #[serde(default = "one")]
    pub downscale: u32,
}

fn one() -> u32 {
    1
}

impl Default for PixelSpec {
    fn default() -> Self {
        PixelSpec {
            views: Vec::new(),
            grayscale: false,
            downscale: 1,
        }
    }
}

/// A representation and its metric, as written in a baked roadmap.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum MetricSpec {
    /// Raw pixels, L2 (thesis "Img L2").
    Pixels(PixelSpec),
    /// Gaussian random projection of the pixels to `dims` dimensions, L2 (thesis "RP L2").
    Projection {
        /// Which pixels.
        pixels: PixelSpec,
        /// Output dimensions.
        dims: usize,
        /// Seed of the projection matrix.
        seed: u64,
    },
    /// Pose parameters (thesis "theta-G"): angles by shortest circular difference in radians,
    /// summed; other parameters Euclidean. `params` empty = all columns.
    Pose {
        /// Columns to use, by name (empty = all).
        #[serde(default)]
        params: Vec<String>,
    },
    /// The pose-projection ("actuator") representation (thesis ch. 5 "actuator manifold"):
    /// the pose columns as a vector, wrapping angles as `(cos, sin)`, limited angles in
    /// radians, linear columns as they are, projected by a seeded Gaussian matrix to `dims`
    /// dimensions, L2 ([`actuator::project_poses`]). `params` empty = all columns.
    PoseProjection {
        /// Columns to use, by name (empty = all).
        #[serde(default)]
        params: Vec<String>,
        /// Output dimensions.
        dims: usize,
        /// Seed of the projection matrix.
        seed: u64,
    },
    /// Ideal tracked points on the body (`points/<view>.csv`), L2 over their image
    /// coordinates (thesis "ITP L2").
    TrackedPoints,
    /// Shi-Tomasi corners per link (links separated by their `links.ron` colours), the sum
    /// over links of the Hausdorff distance between the two images' corner sets (thesis
    /// "ST-H"); a link with corners in one image only adds the image diagonal.
    CornerHausdorff,
    /// Weighted sum of normalised terms (thesis ch. 5, d = alpha d_images + gamma d_pose).
    Combined(Vec<WeightedMetric>),
}

/// One term of a [`MetricSpec::Combined`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeightedMetric {
    /// Its weight (>= 0).
    pub weight: f64,
    /// The term (not itself combined).
    pub metric: MetricSpec,
}

/// A metric description that cannot be parsed or used.
#[derive(Debug, Error, PartialEq)]
#[non_exhaustive]
pub enum MetricSpecError {
    /// The text is not a metric.
    #[error(
        "metric {text:?}: {why}. Write one of `pixels[views,gray,/N]`, `projection[views]:D`, `pose[:col,col]`, `actuator[cols]:D` (= `pose-projection`), `itp`, `st-h` (brackets optional), or a sum such as `1*pixels[arm] + 0.5*pose`"
    )]
    Syntax {
        /// The text given.
        text: String,
        /// What is wrong.
        why: String,
    },
}

/// A pixel term's bracket options (`arm|hand,gray,/2`) over `base`: view names replace
/// the base's views, `gray` turns grayscale on, `/N` sets the downscale.
fn parse_pixel_options(opts: &str, base: &PixelSpec) -> Result<PixelSpec, String> {
    let mut p = base.clone();
    let mut views = Vec::new();
    for item in opts.split(',').map(str::trim) {
        if item.is_empty() {
            return Err(format!("an empty item in `[{opts}]`"));
        } else if item == "gray" || item == "grey" {
            p.grayscale = true;
        } else if let Some(f) = item.strip_prefix('/') {
            p.downscale = match f.trim().parse::<u32>() {
                Ok(k) if k >= 1 => k,
                _ => {
                    return Err(format!(
                        "downscale {item:?} in `[{opts}]` must be `/N` with N a whole number >= 1"
                    ));
                }
            };
        } else {
            for v in item.split('|').map(str::trim) {
                if v.is_empty() {
                    return Err(format!("an empty view name in `[{opts}]`"));
                }
                views.push(v.to_string());
            }
        }
    }
    if !views.is_empty() {
        p.views = views;
    }
    Ok(p)
}

impl MetricSpec {
    /// Parses the command-line form: `pixels[opts]`, `projection[opts][:D]`,
    /// `pose[cols]` (or `pose:cols`), `actuator[cols][:D]` (also `pose-projection`, default
    /// D 1,000), `itp`, `st-h`, or a sum of `[weight*]term`; brackets are optional (see the
    /// module documentation). `pixels` (every pixel term) takes `base` as its pixel options (views,
    /// grayscale, downscale given separately on the command line); `seed` seeds projections.
    pub fn parse(text: &str, base: &PixelSpec, seed: u64) -> Result<MetricSpec, MetricSpecError> {
        let err = |why: String| MetricSpecError::Syntax {
            text: text.to_string(),
            why,
        };
        let terms: Vec<&str> = text.split('+').map(str::trim).collect();
        let mut parsed = Vec::new();
        for term in &terms {
            let (weight, name) = match term.split_once('*') {
                Some((w, n)) => {
                    let w: f64 = w
                        .trim()
                        .parse()
                        .map_err(|_| err(format!("weight {:?} is not a number", w.trim())))?;
                    if !(w.is_finite() && w >= 0.0) {
                        return Err(err(format!("weight {w} must be finite and >= 0")));
                    }
                    (w, n.trim())
                }
                None => (1.0, *term),
            };
            let (head, arg) = match name.split_once(':') {
                Some((h, a)) => (h.trim(), Some(a.trim())),
                None => (name, None),
            };
            let (head, opts) = match head.split_once('[') {
                Some((h, rest)) => match rest.strip_suffix(']') {
                    Some(o) => (h.trim(), Some(o)),
                    None => {
                        return Err(err(format!(
                            "{head:?} opens `[` without closing it with `]` at the end of the term name"
                        )));
                    }
                },
                None => (head, None),
            };
            let pixels = |opts: Option<&str>| -> Result<PixelSpec, MetricSpecError> {
                match opts {
                    None => Ok(base.clone()),
                    Some(o) => parse_pixel_options(o, base).map_err(err),
                }
            };
            let columns = |list: &str| -> Vec<String> {
                list.split(',')
                    .map(|c| c.trim().to_string())
                    .filter(|c| !c.is_empty())
                    .collect()
            };
            let dims_of = |arg: Option<&str>, what: &str| -> Result<usize, MetricSpecError> {
                let dims = match arg {
                    None => 2000,
                    Some(a) => a.parse().map_err(|_| {
                        err(format!("{what} dimensions {a:?} is not a whole number"))
                    })?,
                };
                if dims == 0 {
                    return Err(err(format!("{what} dimensions must be at least 1")));
                }
                Ok(dims)
            };
            let spec = match (head, arg) {
                ("pixels" | "img", None) => MetricSpec::Pixels(pixels(opts)?),
                ("projection" | "rp", arg) => MetricSpec::Projection {
                    pixels: pixels(opts)?,
                    dims: dims_of(arg, "projection")?,
                    seed,
                },
                ("actuator" | "pose-projection", arg) => MetricSpec::PoseProjection {
                    params: opts.map(columns).unwrap_or_default(),
                    dims: match arg {
                        None => 1000,
                        a => dims_of(a, "pose-projection")?,
                    },
                    seed,
                },
                ("pose" | "theta", arg) => {
                    if opts.is_some() && arg.is_some() {
                        return Err(err(
                            "give the pose columns once: `pose[a,b]` or `pose:a,b`".into()
                        ));
                    }
                    MetricSpec::Pose {
                        params: opts.or(arg).map(columns).unwrap_or_default(),
                    }
                }
                ("itp" | "points" | "st-h" | "sth" | "corners", _) if opts.is_some() => {
                    return Err(err(format!("`{head}` takes no `[...]` options")));
                }
                ("itp" | "points", None) => MetricSpec::TrackedPoints,
                ("st-h" | "sth" | "corners", None) => MetricSpec::CornerHausdorff,
                ("", _) => return Err(err("an empty term".into())),
                ("pixels" | "img" | "itp" | "points" | "st-h" | "sth" | "corners", Some(_)) => {
                    return Err(err(format!("`{head}` takes no `:` argument")));
                }
                (h, _) => {
                    return Err(err(format!(
                        "unknown term {h:?} (known: pixels[views], projection[views]:D, pose[cols], actuator[cols]:D, itp, st-h)"
                    )));
                }
            };
            parsed.push(WeightedMetric {
                weight,
                metric: spec,
            });
        }
        if parsed.len() == 1 && parsed[0].weight == 1.0 && !terms[0].contains('*') {
            return Ok(parsed.pop().unwrap().metric);
        }
        if parsed.iter().all(|t| t.weight == 0.0) {
            return Err(err("all weights are 0".into()));
        }
        Ok(MetricSpec::Combined(parsed))
    }

    /// The terms of the metric as `(weight, spec)` (one term of weight 1 when not combined).
    pub fn terms(&self) -> Vec<(f64, &MetricSpec)> {
        match self {
            MetricSpec::Combined(ts) => ts.iter().map(|t| (t.weight, &t.metric)).collect(),
            m => vec![(1.0, m)],
        }
    }

    /// Whether any term reads pixels.
    pub fn uses_pixels(&self) -> bool {
        self.terms()
            .iter()
            .any(|(_, m)| matches!(m, MetricSpec::Pixels(_) | MetricSpec::Projection { .. }))
    }

    /// Whether any term reads poses.
    pub fn uses_poses(&self) -> bool {
        self.terms().iter().any(|(_, m)| {
            matches!(
                m,
                MetricSpec::Pose { .. } | MetricSpec::PoseProjection { .. }
            )
        })
    }

    /// A short human-readable form (`pixels`, `0.5*pixels[gray,/2] + 1*pose`).
    pub fn describe(&self) -> String {
        fn px(p: &PixelSpec) -> String {
            let mut opts = Vec::new();
            if !p.views.is_empty() {
                opts.push(p.views.join("|"));
            }
            if p.grayscale {
                opts.push("gray".into());
            }
            if p.downscale > 1 {
                opts.push(format!("/{}", p.downscale));
            }
            if opts.is_empty() {
                String::new()
            } else {
                format!("[{}]", opts.join(","))
            }
        }
        match self {
            MetricSpec::Pixels(p) => format!("pixels{} L2", px(p)),
            MetricSpec::Projection { pixels, dims, seed } => {
                format!("projection{}:{dims} (seed {seed}) L2", px(pixels))
            }
            MetricSpec::Pose { params } if params.is_empty() => "pose (theta-G)".into(),
            MetricSpec::Pose { params } => format!("pose[{}] (theta-G)", params.join(",")),
            MetricSpec::PoseProjection { params, dims, seed } => {
                let cols = if params.is_empty() {
                    String::new()
                } else {
                    format!("[{}]", params.join(","))
                };
                format!("actuator{cols}:{dims} (pose projection, seed {seed}) L2")
            }
            MetricSpec::TrackedPoints => "tracked points (ITP) L2".into(),
            MetricSpec::CornerHausdorff => "Shi-Tomasi corners per link, Hausdorff (ST-H)".into(),
            MetricSpec::Combined(ts) => ts
                .iter()
                .map(|t| format!("{}*{}", t.weight, t.metric.describe()))
                .collect::<Vec<_>>()
                .join(" + "),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_single_and_combined_terms() {
        let base = PixelSpec {
            views: vec!["head".into()],
            grayscale: true,
            downscale: 2,
        };
        assert_eq!(
            MetricSpec::parse("pixels", &base, 1).unwrap(),
            MetricSpec::Pixels(base.clone())
        );
        assert_eq!(
            MetricSpec::parse("projection:256", &base, 9).unwrap(),
            MetricSpec::Projection {
                pixels: base.clone(),
                dims: 256,
                seed: 9
            }
        );
        assert_eq!(
            MetricSpec::parse("pose", &base, 1).unwrap(),
            MetricSpec::Pose { params: vec![] }
        );
        let c = MetricSpec::parse("2*pixels + 0.5 * pose:yaw_deg,pitch_deg", &base, 1).unwrap();
        assert_eq!(
            c,
            MetricSpec::Combined(vec![
                WeightedMetric {
                    weight: 2.0,
                    metric: MetricSpec::Pixels(base.clone())
                },
                WeightedMetric {
                    weight: 0.5,
                    metric: MetricSpec::Pose {
                        params: vec!["yaw_deg".into(), "pitch_deg".into()]
                    }
                },
            ])
        );
        assert!(c.uses_pixels() && c.uses_poses());
        assert_eq!(
            MetricSpec::parse("st-h", &base, 1).unwrap(),
            MetricSpec::CornerHausdorff
        );
        assert_eq!(
            MetricSpec::parse("itp", &base, 1).unwrap(),
            MetricSpec::TrackedPoints
        );
    }

    #[test]
    fn parses_per_view_pixel_terms_and_the_actuator_metric() {
        let base = PixelSpec {
            views: vec!["head".into()],
            grayscale: false,
            downscale: 1,
        };
        let arm = PixelSpec {
            views: vec!["arm".into()],
            ..base.clone()
        };
        assert_eq!(
            MetricSpec::parse("pixels[arm]", &base, 1).unwrap(),
            MetricSpec::Pixels(arm.clone())
        );
        assert_eq!(
            MetricSpec::parse("projection[hand]:500", &base, 4).unwrap(),
            MetricSpec::Projection {
                pixels: PixelSpec {
                    views: vec!["hand".into()],
                    ..base.clone()
                },
                dims: 500,
                seed: 4
            }
        );
        let two = MetricSpec::parse("pixels[arm|hand,gray,/2]", &base, 1).unwrap();
        assert_eq!(
            two,
            MetricSpec::Pixels(PixelSpec {
                views: vec!["arm".into(), "hand".into()],
                grayscale: true,
                downscale: 2
            })
        );
        // describe prints the form parse reads.
        assert_eq!(two.describe(), "pixels[arm|hand,gray,/2] L2");
        for text in ["actuator:1000", "pose-projection:1000"] {
            assert_eq!(
                MetricSpec::parse(text, &base, 5).unwrap(),
                MetricSpec::PoseProjection {
                    params: vec![],
                    dims: 1000,
                    seed: 5
                }
            );
        }
        let a = MetricSpec::parse("actuator[q1_deg,q2_deg]", &base, 0).unwrap();
        assert_eq!(
            a,
            MetricSpec::PoseProjection {
                params: vec!["q1_deg".into(), "q2_deg".into()],
                dims: 1000,
                seed: 0
            }
        );
        assert!(a.uses_poses() && !a.uses_pixels());
        assert_eq!(
            MetricSpec::parse("pose[q1_deg]", &base, 0).unwrap(),
            MetricSpec::Pose {
                params: vec!["q1_deg".into()]
            }
        );
        let c = MetricSpec::parse("1*pixels[arm] + 2*actuator:64", &base, 3).unwrap();
        assert_eq!(
            c,
            MetricSpec::Combined(vec![
                WeightedMetric {
                    weight: 1.0,
                    metric: MetricSpec::Pixels(arm)
                },
                WeightedMetric {
                    weight: 2.0,
                    metric: MetricSpec::PoseProjection {
                        params: vec![],
                        dims: 64,
                        seed: 3
                    }
                },
            ])
        );
    }

    #[test]
    fn rejects_nonsense_naming_the_value() {
        let base = PixelSpec::default();
        for (text, needle) in [
            ("pixel", "unknown term \"pixel\""),
            ("x*pose", "weight \"x\""),
            ("projection:abc", "\"abc\""),
            ("projection:0", "at least 1"),
            ("pose + ", "empty term"),
            ("0*pose", "all weights are 0"),
            ("-1*pose", "finite and >= 0"),
            ("pixels[arm", "without closing"),
            ("pixels[arm,/0]", "\"/0\""),
            ("pixels[]", "empty item"),
            ("pixels[a||b]", "empty view name"),
            ("actuator:0", "at least 1"),
            ("actuator:x", "\"x\""),
            ("itp[arm]", "no `[...]`"),
            ("st-h:3", "no `:`"),
            ("pose[a]:b", "once"),
            ("actuatr:10", "unknown term \"actuatr\""),
        ] {
            let e = MetricSpec::parse(text, &base, 0).unwrap_err().to_string();
            assert!(e.contains(needle), "{text}: {e}");
        }
    }
}
