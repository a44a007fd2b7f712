//! The five metric columns of the thesis's table, as the core's [`MetricSpec`]s: raw pixels
//! ("Img L2"), their random projection ("RP L2"), joint angles ("theta-G"), tracked points
//! ("ITP L2") and per-link Shi-Tomasi corners ("ST-H").

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use visual_roadmap::repr::{MetricSpec, PixelSpec};

/// The thesis's column of a metric (0 = Img L2 .. 4 = ST-H), or `None` for a metric that is
/// not one of the five (a combination, a pixel subset, a pose subset).
pub fn column(spec: &MetricSpec) -> Option<usize> {
    match spec {
        MetricSpec::Pixels(px) if *px == PixelSpec::default() => Some(0),
        MetricSpec::Projection { pixels, .. } if *pixels == PixelSpec::default() => Some(1),
        MetricSpec::Pose { params } if params.is_empty() => Some(2),
        MetricSpec::TrackedPoints => Some(3),
        MetricSpec::CornerHausdorff => Some(4),
        _ => None,
    }
}

/// Column names as the report's JSON writes them.
const NAMES: [&str; 5] = ["Img", "Rp", "Theta", "Itp", "Sth"];

/// Column labels as the thesis prints them.
const LABELS: [&str; 5] = ["Img L2", "RP L2", "theta-G", "ITP L2", "ST-H"];

/// The thesis's column label of a metric ("Img L2", ...); the metric's own description for
/// one outside the table.
pub fn label(spec: &MetricSpec) -> String {
    column(spec).map_or_else(|| spec.describe(), |c| LABELS[c].to_string())
}

/// All five columns in the thesis's order; the projection with `rp_dims` dimensions and
/// `seed`.
pub fn all_columns(rp_dims: usize, seed: u64) -> Vec<MetricSpec> {
    vec![
        MetricSpec::Pixels(PixelSpec::default()),
        MetricSpec::Projection {
            pixels: PixelSpec::default(),
            dims: rp_dims,
            seed,
        },
        MetricSpec::Pose { params: Vec::new() },
        MetricSpec::TrackedPoints,
        MetricSpec::CornerHausdorff,
    ]
}

/// Serialises a column metric by its short name (`"Img"`, `"Rp"`, ...), the report's JSON
/// form; other metrics by their description.
pub fn serialize<S: Serializer>(spec: &MetricSpec, s: S) -> Result<S::Ok, S::Error> {
    match column(spec) {
        Some(c) => s.serialize_str(NAMES[c]),
        None => s.serialize_str(&spec.describe()),
    }
}

/// Reads a column name written by [`serialize`] (the projection with the thesis's 2,000
/// dimensions and seed 0: the JSON does not record them).
pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<MetricSpec, D::Error> {
    let name = String::deserialize(d)?;
    NAMES
        .iter()
        .position(|n| *n == name)
        .map(|c| all_columns(2000, 0).swap_remove(c))
        .ok_or_else(|| serde::de::Error::custom(format!("unknown metric column {name:?}")))
}

/// Serde adapter for `Vec<(MetricSpec, usize, usize)>` with the metric by column name.
pub mod per_metric {
    use super::*;

    #[derive(Serialize, Deserialize)]
    struct Entry(
        #[serde(
            serialize_with = "super::serialize",
            deserialize_with = "super::deserialize"
        )]
        MetricSpec,
        usize,
        usize,
    );

    /// Serialises the entries with the metric by column name.
    pub fn serialize<S: Serializer>(
        v: &[(MetricSpec, usize, usize)],
        s: S,
    ) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let mut seq = s.serialize_seq(Some(v.len()))?;
        for (m, e, b) in v {
            seq.serialize_element(&Entry(m.clone(), *e, *b))?;
        }
        seq.end()
    }

    /// Reads entries written by [`serialize`].
    pub fn deserialize<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<Vec<(MetricSpec, usize, usize)>, D::Error> {
        Ok(Vec::<Entry>::deserialize(d)?
            .into_iter()
            .map(|Entry(m, e, b)| (m, e, b))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize, Deserialize)]
    struct Wrap(#[serde(with = "per_metric")] Vec<(MetricSpec, usize, usize)>);

    #[test]
    fn the_five_columns_in_order_and_their_names_round_trip() {
        let all = all_columns(16, 3);
        let cols: Vec<Option<usize>> = all.iter().map(column).collect();
        assert_eq!(cols, [Some(0), Some(1), Some(2), Some(3), Some(4)]);
        let labels: Vec<String> = all.iter().map(label).collect();
        assert_eq!(labels, LABELS);
        // The command line's short names parse to the same columns.
        for (text, want) in ["img", "rp", "theta", "itp", "sth"].iter().zip(0..) {
            let spec = MetricSpec::parse(text, &PixelSpec::default(), 0).unwrap();
            assert_eq!(column(&spec), Some(want), "{text}");
        }
        let json = serde_json::to_string(&Wrap(vec![(all[2].clone(), 5, 1)])).unwrap();
        assert_eq!(json, r#"[["Theta",5,1]]"#);
        let back: Wrap = serde_json::from_str(&json).unwrap();
        assert_eq!(back.0, vec![(all[2].clone(), 5, 1)]);
        let pose_subset = MetricSpec::Pose {
            params: vec!["q1_deg".into()],
        };
        assert_eq!(column(&pose_subset), None);
    }
}
