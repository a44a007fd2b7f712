//! `joints.ron`: per-column joint limits and wrap flags for `poses.csv`, and the inference
//! used for columns it does not describe (see `docs/imageset-format.md`).

use std::fmt;
use std::path::Path;

use serde::Deserialize;
use serde::de::{Deserializer, MapAccess, Visitor};

use super::error::ImageSetError;
use super::pose::{ParamKind, PoseParam};

/// One column's entry: every field optional.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct JointSpec {
    /// Lower limit, in the column's unit.
    #[serde(default)]
    pub min: Option<f64>,
    /// Upper limit.
    #[serde(default)]
    pub max: Option<f64>,
    /// Whether the column is periodic.
    #[serde(default)]
    pub wraps: Option<bool>,
}

/// A RON map read entry by entry, so file order and repeated keys survive.
struct OrderedSpecs(Vec<(String, JointSpec)>);

impl<'de> Deserialize<'de> for OrderedSpecs {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = OrderedSpecs;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a map from poses.csv column name to (min: .., max: .., wraps: ..)")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<OrderedSpecs, A::Error> {
                let mut out = Vec::new();
                while let Some((k, v)) = map.next_entry::<String, JointSpec>()? {
                    out.push((k, v));
                }
                Ok(OrderedSpecs(out))
            }
        }
        d.deserialize_map(V)
    }
}

/// Reads `joints.ron` at `path` against the `poses.csv` column names: one optional entry per
/// column (in `columns` order), checked for unknown or repeated columns and inconsistent
/// fields.
/// Reads the bytes of `joints.ron` (named `path` in errors).
pub(crate) fn parse_bytes(
    bytes: &[u8],
    path: &Path,
    columns: &[String],
) -> Result<Vec<Option<JointSpec>>, ImageSetError> {
    let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    let specs: OrderedSpecs = ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .from_bytes(bytes)
        .map_err(|e| ImageSetError::JointsSyntax {
            path: path.to_path_buf(),
            line: e.span.start.line,
            col: e.span.start.col,
            message: e.code.to_string(),
        })?;
    let mut out: Vec<Option<JointSpec>> = vec![None; columns.len()];
    for (name, spec) in specs.0 {
        let bad = |problem: String| ImageSetError::JointsBadEntry {
            path: path.to_path_buf(),
            column: name.clone(),
            problem,
        };
        let Some(c) = columns.iter().position(|x| *x == name) else {
            return Err(ImageSetError::JointsUnknownColumn {
                path: path.to_path_buf(),
                column: name.clone(),
                columns: columns.join(", "),
            });
        };
        if out[c].is_some() {
            return Err(bad("the column appears twice; keep one entry".into()));
        }
        let p = PoseParam::from_name(&name);
        match (spec.min, spec.max) {
            (Some(_), None) | (None, Some(_)) => {
                return Err(bad(
                    "give both `min` and `max`, or neither (then the samples' range is used)"
                        .into(),
                ));
            }
            (Some(lo), Some(hi)) => {
                if !lo.is_finite() || !hi.is_finite() || lo >= hi {
                    return Err(bad(format!("limits {lo}..{hi}: need finite min < max")));
                }
                if let Some(turn) = p.turn()
                    && hi - lo > turn
                {
                    return Err(bad(format!(
                        "limits {lo}..{hi} span more than a full turn ({turn}); a fully rotating joint is `(wraps: true)`"
                    )));
                }
                if spec.wraps == Some(true) {
                    return Err(bad(
                        "a wrapping column has no limits; remove `min`/`max` or set `wraps: false`"
                            .into(),
                    ));
                }
            }
            (None, None) => {}
        }
        if spec.wraps == Some(true) && p.kind == ParamKind::Linear {
            return Err(bad(
                "only angle columns (`_deg`, `_rad`) can wrap; remove `wraps: true`".into(),
            ));
        }
        out[c] = Some(spec);
    }
    Ok(out)
}

/// The column `name` from its `joints.ron` entry (if any) and its samples: an entry's
/// fields win, the rest is [`PoseParam::infer`]red (the caller checks the samples against
/// declared limits, naming the line).
pub(crate) fn column(name: &str, spec: Option<&JointSpec>, samples: &[f64]) -> PoseParam {
    let inferred = PoseParam::infer(name, samples.iter().copied());
    let Some(spec) = spec else {
        return inferred;
    };
    let mut p = PoseParam::from_name(name);
    match (spec.min, spec.max, spec.wraps) {
        (Some(lo), Some(hi), _) => {
            p.wraps = false;
            p.limits = Some([lo, hi]);
        }
        (_, _, Some(true)) => {
            p.wraps = true;
            p.limits = None;
        }
        (_, _, Some(false)) => {
            p.wraps = false;
            p.limits = sample_range(samples);
        }
        _ => p = inferred,
    }
    p
}

/// `[min, max]` of the samples (`None` without samples).
fn sample_range(samples: &[f64]) -> Option<[f64; 2]> {
    let lo = samples.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = samples.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo <= hi).then_some([lo, hi])
}
