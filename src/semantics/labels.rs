//! Learning per-image semantic labels from exemplars by k-nearest-exemplar voting, and the
//! category probabilities P(s) (thesis Algorithm "Learning Probabilities of Semantic
//! Categories").

use crate::kernels::Metric;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::io::Write;
use thiserror::Error;

/// The thesis's Table "probabilities" (ch. 6): P(s) learned from ~4,500 images of an avatar
/// at a desk, for printing beside a learned distribution.
pub const THESIS_PROBABILITIES: [(&str, f64); 7] = [
    ("mouse", 0.033011),
    ("keyboard", 0.204710),
    ("screen", 0.454308),
    ("pen", 0.076288),
    ("wall", 0.189815),
    ("floor", 0.038245),
    ("space", 0.003623),
];

/// Errors of the semantics module.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SemanticsError {
    /// No category was given.
    #[error(
        "no semantic categories were given; to fix this, list at least one category with exemplar images (exemplars.ron)"
    )]
    NoCategories,
    /// A category has an empty or blank name.
    #[error("category #{index} has an empty name; give every category a non-empty name")]
    EmptyCategoryName {
        /// Position of the category in the input list.
        index: usize,
    },
    /// The same category name appears twice.
    #[error("category {category:?} is listed twice; merge its exemplars into one entry")]
    DuplicateCategory {
        /// The repeated name.
        category: String,
    },
    /// A category has no exemplar.
    #[error("category {category:?} has no exemplars; add at least one image to it or remove it")]
    EmptyCategory {
        /// The category.
        category: String,
    },
    /// An exemplar names a node that does not exist.
    #[error(
        "category {category:?} names exemplar node {node}, but there are only {n} images (valid: 0..{n})"
    )]
    NodeOutOfRange {
        /// The category.
        category: String,
        /// The bad node index.
        node: usize,
        /// Number of images.
        n: usize,
    },
    /// One image is an exemplar of two categories.
    #[error(
        "image {node} is an exemplar of both {first:?} and {second:?}; an image can show only one object, keep it in one category"
    )]
    NodeInTwoCategories {
        /// The image index.
        node: usize,
        /// The first category naming it.
        first: String,
        /// The second category naming it.
        second: String,
    },
    /// One image is listed twice within the same category.
    #[error(
        "image {node} is listed twice among the exemplars of {category:?}; remove the duplicate"
    )]
    DuplicateExemplar {
        /// The image index.
        node: usize,
        /// The category.
        category: String,
    },
    /// `k` was zero.
    #[error(
        "k = 0 nearest exemplars cannot vote; use k >= 1 (the thesis uses a small odd k such as 5)"
    )]
    ZeroK,
    /// More categories than a label can index.
    #[error("{count} categories given; at most 65535 are supported")]
    TooManyCategories {
        /// How many were given.
        count: usize,
    },
    /// Truth labels cover a different number of images.
    #[error(
        "truth labels cover {truth} images but the labels cover {n}; give one truth entry per image (None where unknown)"
    )]
    TruthLength {
        /// Entries in the truth.
        truth: usize,
        /// Images labelled.
        n: usize,
    },
    /// Image names given for CSV export do not match the labels.
    #[error(
        "{names} image names given for {n} labelled images; pass the roadmap's image names in node order"
    )]
    NameCount {
        /// Names given.
        names: usize,
        /// Images labelled.
        n: usize,
    },
    /// Labels read from a file are inconsistent.
    #[error("labels are inconsistent: {what}; re-bake the roadmap")]
    Inconsistent {
        /// What is wrong.
        what: String,
    },
    /// Writing the CSV failed.
    #[error("writing labels CSV: {0}")]
    Io(#[from] std::io::Error),
}

/// Semantic labels of every image of a roadmap: what the avatar looks at in each.
///
/// Stored in the baked roadmap (serde). Categories keep the order they were given in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Labels {
    categories: Vec<String>,
    /// Category index of each node.
    node_category: Vec<u16>,
    /// Confidence of each node's label in [0, 1]: the share of the k exemplar votes the
    /// winning category got (1 for exemplars).
    confidence: Vec<f32>,
    /// Whether each node is an exemplar.
    exemplar: Vec<bool>,
    /// The k used.
    k: usize,
}

/// Ground-truth categories of a roadmap's images (from `truth/labels.csv` of a generated
/// set): one entry per node, `None` where unknown.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TruthLabels {
    /// Category name per node, in node order.
    pub per_node: Vec<Option<String>>,
}

/// How learned labels compare with ground truth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LabelAccuracy {
    /// Share of images with a truth label whose learned category equals it.
    pub accuracy: f64,
    /// The same over non-exemplar images only (exemplars are right by construction).
    pub non_exemplar_accuracy: f64,
    /// Number of images compared (those with a truth label).
    pub compared: usize,
    /// P(s) of the truth labels, aligned with [`Labels::categories`] (truth categories not
    /// among the learned ones are left out).
    pub truth_probabilities: Vec<f64>,
}

/// The owning category of every exemplar node, and the `(node, category)` pairs.
pub(super) type ExemplarOwners = (Vec<Option<u16>>, Vec<(usize, u16)>);

/// Validates exemplar lists over `n` images: returns the owning category of every exemplar
/// node and the `(node, category)` pairs, or the first problem found.
pub(super) fn exemplar_owners(
    exemplars: &[(String, Vec<usize>)],
    n: usize,
) -> Result<ExemplarOwners, SemanticsError> {
    if exemplars.is_empty() {
        return Err(SemanticsError::NoCategories);
    }
    if exemplars.len() > u16::MAX as usize {
        return Err(SemanticsError::TooManyCategories {
            count: exemplars.len(),
        });
    }
    // owner[node] = category index of an exemplar node.
    let mut owner: Vec<Option<u16>> = vec![None; n];
    let mut flat: Vec<(usize, u16)> = Vec::new();
    for (ci, (name, nodes)) in exemplars.iter().enumerate() {
        if name.trim().is_empty() {
            return Err(SemanticsError::EmptyCategoryName { index: ci });
        }
        if exemplars[..ci].iter().any(|(other, _)| other == name) {
            return Err(SemanticsError::DuplicateCategory {
                category: name.clone(),
            });
        }
        if nodes.is_empty() {
            return Err(SemanticsError::EmptyCategory {
                category: name.clone(),
            });
        }
        for &node in nodes {
            if node >= n {
                return Err(SemanticsError::NodeOutOfRange {
                    category: name.clone(),
                    node,
                    n,
                });
            }
            match owner[node] {
                Some(o) if o as usize == ci => {
                    return Err(SemanticsError::DuplicateExemplar {
                        node,
                        category: name.clone(),
                    });
                }
                Some(o) => {
                    return Err(SemanticsError::NodeInTwoCategories {
                        node,
                        first: exemplars[o as usize].0.clone(),
                        second: name.clone(),
                    });
                }
                None => owner[node] = Some(ci as u16),
            }
            flat.push((node, ci as u16));
        }
    }
    Ok((owner, flat))
}

/// Labels every image with the category most frequent among its `k` nearest exemplars
/// (thesis Algorithm "Learning Probabilities of Semantic Categories"). Exemplars keep their
/// own category with confidence 1.
///
/// Tie rules (deterministic): the k nearest exemplars are taken by (distance, node index);
/// when two categories get the same number of votes, the one whose voting exemplars have the
/// smaller summed distance wins, then the one listed first. With fewer than `k` exemplars in
/// all, every exemplar votes.
///
/// # Arguments
/// * `metric` - distances between the images (e.g. the gaze view), `metric.len()` = n.
/// * `exemplars` - `(category, exemplar node indices)` in the order categories are reported.
/// * `k` - number of nearest exemplars voting (>= 1).
///
/// # Returns
/// The [`Labels`], or an error naming the offending category / node.
///
/// # Complexity
/// O(n E) distance evaluations and O(n E log E) time for n images and E exemplars
/// (parallel over images); O(n + E) auxiliary space per thread.
///
/// # Example
/// ```
/// use visual_roadmap::kernels::Metric;
/// use visual_roadmap::semantics::learn_labels;
/// struct Line(Vec<f32>);
/// impl Metric for Line {
///     fn len(&self) -> usize { self.0.len() }
///     fn distance(&self, i: usize, j: usize) -> f32 { (self.0[i] - self.0[j]).abs() }
/// }
/// let m = Line(vec![0.0, 1.0, 2.0, 8.0, 9.0, 10.0]);
/// let ex = vec![("left".to_string(), vec![0]), ("right".to_string(), vec![5])];
/// let labels = learn_labels(&m, &ex, 1).unwrap();
/// assert_eq!(labels.category_name(2), "left");
/// assert_eq!(labels.category_name(3), "right");
/// assert_eq!(labels.probabilities(), vec![0.5, 0.5]);
/// ```
pub fn learn_labels<M: Metric + ?Sized>(
    metric: &M,
    exemplars: &[(String, Vec<usize>)],
    k: usize,
) -> Result<Labels, SemanticsError> {
    let n = metric.len();
    if k == 0 {
        return Err(SemanticsError::ZeroK);
    }
    let (owner, mut flat) = exemplar_owners(exemplars, n)?;
    // Exemplars sorted by node index: the secondary key of the neighbour order.
    flat.sort_unstable();
    let kk = k.min(flat.len());
    let n_cat = exemplars.len();
    let voted: Vec<(u16, f32)> = (0..n)
        .into_par_iter()
        .map_init(
            || (Vec::with_capacity(flat.len()), vec![(0u32, 0f64); n_cat]),
            |(near, tally), i| {
                if let Some(c) = owner[i] {
                    return (c, 1.0);
                }
                near.clear();
                near.extend(flat.iter().map(|&(e, c)| (metric.distance(i, e), e, c)));
                let cmp = |a: &(f32, usize, u16), b: &(f32, usize, u16)| {
                    a.0.total_cmp(&b.0).then(a.1.cmp(&b.1))
                };
                if kk < near.len() {
                    near.select_nth_unstable_by(kk - 1, cmp);
                }
                tally.iter_mut().for_each(|t| *t = (0, 0.0));
                for &(d, _, c) in &near[..kk] {
                    tally[c as usize].0 += 1;
                    tally[c as usize].1 += d as f64;
                }
                let mut best = 0usize;
                for c in 1..n_cat {
                    let (v, s) = tally[c];
                    let (bv, bs) = tally[best];
                    if v > bv || (v == bv && s < bs) {
                        best = c;
                    }
                }
                (best as u16, tally[best].0 as f32 / kk as f32)
            },
        )
        .collect();
    Ok(Labels {
        categories: exemplars.iter().map(|(s, _)| s.clone()).collect(),
        node_category: voted.iter().map(|v| v.0).collect(),
        confidence: voted.iter().map(|v| v.1).collect(),
        exemplar: owner.iter().map(Option::is_some).collect(),
        k: kk,
    })
}

impl Labels {
    /// Assembles labels from their parts (for other labelling methods in this module),
    /// validated.
    pub(super) fn from_parts(
        categories: Vec<String>,
        node_category: Vec<u16>,
        confidence: Vec<f32>,
        exemplar: Vec<bool>,
        k: usize,
    ) -> Result<Labels, SemanticsError> {
        let labels = Labels {
            categories,
            node_category,
            confidence,
            exemplar,
            k,
        };
        labels.validate()?;
        Ok(labels)
    }

    /// Builds labels directly from per-node category indices (confidence 1, no exemplars):
    /// for synthetic worlds whose truth is known, and for tests.
    pub fn from_assignment(
        categories: Vec<String>,
        node_category: Vec<u16>,
    ) -> Result<Labels, SemanticsError> {
        let n = node_category.len();
        let labels = Labels {
            categories,
            confidence: vec![1.0; n],
            exemplar: vec![false; n],
            node_category,
            k: 0,
        };
        labels.validate()?;
        Ok(labels)
    }

    /// Checks internal consistency (after deserialising a roadmap file).
    pub fn validate(&self) -> Result<(), SemanticsError> {
        let n = self.node_category.len();
        let bad = |what: String| Err(SemanticsError::Inconsistent { what });
        if self.categories.is_empty() {
            return Err(SemanticsError::NoCategories);
        }
        if self.confidence.len() != n || self.exemplar.len() != n {
            return bad(format!(
                "{n} categories per node but {} confidences and {} exemplar flags",
                self.confidence.len(),
                self.exemplar.len()
            ));
        }
        if let Some((i, &c)) = self
            .node_category
            .iter()
            .enumerate()
            .find(|(_, c)| **c as usize >= self.categories.len())
        {
            return bad(format!(
                "node {i} has category index {c} of {}",
                self.categories.len()
            ));
        }
        if let Some((i, c)) = self
            .confidence
            .iter()
            .enumerate()
            .find(|(_, c)| !(0.0..=1.0).contains(*c))
        {
            return bad(format!("node {i} has confidence {c}, outside [0, 1]"));
        }
        Ok(())
    }

    /// Number of labelled images.
    pub fn len(&self) -> usize {
        self.node_category.len()
    }

    /// Whether no image is labelled.
    pub fn is_empty(&self) -> bool {
        self.node_category.is_empty()
    }

    /// The category names, in the order given.
    pub fn categories(&self) -> &[String] {
        &self.categories
    }

    /// Index of the category named `name`.
    pub fn category_index(&self, name: &str) -> Option<usize> {
        self.categories.iter().position(|c| c == name)
    }

    /// Category index of node `node`.
    #[inline]
    pub fn category(&self, node: usize) -> usize {
        self.node_category[node] as usize
    }

    /// Category name of node `node`.
    pub fn category_name(&self, node: usize) -> &str {
        &self.categories[self.category(node)]
    }

    /// Per-node category indices.
    pub fn node_categories(&self) -> &[u16] {
        &self.node_category
    }

    /// Confidence of node `node`'s label: the share of the k nearest exemplars that voted
    /// for its category (1 for exemplars).
    #[inline]
    pub fn confidence(&self, node: usize) -> f32 {
        self.confidence[node]
    }

    /// Whether node `node` is an exemplar.
    pub fn is_exemplar(&self, node: usize) -> bool {
        self.exemplar[node]
    }

    /// The number k of exemplars that voted (k capped at the number of exemplars).
    pub fn k(&self) -> usize {
        self.k
    }

    /// Number of images per category.
    pub fn counts(&self) -> Vec<usize> {
        let mut counts = vec![0; self.categories.len()];
        for &c in &self.node_category {
            counts[c as usize] += 1;
        }
        counts
    }

    /// P(s): the share of images labelled with each category, aligned with
    /// [`Labels::categories`] (thesis Algorithm "Learning Probabilities of Semantic
    /// Categories"). All zeros for an empty set.
    pub fn probabilities(&self) -> Vec<f64> {
        let n = self.len().max(1) as f64;
        self.counts().into_iter().map(|c| c as f64 / n).collect()
    }

    /// Nodes labelled `category` with confidence >= `min_confidence`, ascending.
    pub fn nodes_in(&self, category: usize, min_confidence: f32) -> Vec<u32> {
        (0..self.len())
            .filter(|&i| self.category(i) == category && self.confidence[i] >= min_confidence)
            .map(|i| i as u32)
            .collect()
    }

    /// Compares with ground truth.
    pub fn accuracy_against(&self, truth: &TruthLabels) -> Result<LabelAccuracy, SemanticsError> {
        if truth.per_node.len() != self.len() {
            return Err(SemanticsError::TruthLength {
                truth: truth.per_node.len(),
                n: self.len(),
            });
        }
        let (mut compared, mut right, mut ne_compared, mut ne_right) = (0usize, 0usize, 0, 0);
        let mut truth_counts = vec![0usize; self.categories.len()];
        for (i, t) in truth.per_node.iter().enumerate() {
            let Some(t) = t else { continue };
            compared += 1;
            if let Some(ti) = self.category_index(t) {
                truth_counts[ti] += 1;
            }
            let ok = self.category_name(i) == t;
            right += ok as usize;
            if !self.exemplar[i] {
                ne_compared += 1;
                ne_right += ok as usize;
            }
        }
        let share = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
        Ok(LabelAccuracy {
            accuracy: share(right, compared),
            non_exemplar_accuracy: share(ne_right, ne_compared),
            compared,
            truth_probabilities: truth_counts.iter().map(|&c| share(c, compared)).collect(),
        })
    }

    /// Writes `image,category,confidence` rows (with that header) for every node, in node
    /// order, `names[i]` being node i's image name. Confidence is printed with 4 decimals.
    pub fn write_csv<W: Write>(&self, names: &[String], mut out: W) -> Result<(), SemanticsError> {
        if names.len() != self.len() {
            return Err(SemanticsError::NameCount {
                names: names.len(),
                n: self.len(),
            });
        }
        let mut w = csv::Writer::from_writer(&mut out);
        let io = |e: csv::Error| SemanticsError::Io(std::io::Error::other(e));
        w.write_record(["image", "category", "confidence"])
            .map_err(io)?;
        for (i, name) in names.iter().enumerate() {
            let conf = format!("{:.4}", self.confidence[i]);
            w.write_record([name.as_str(), self.category_name(i), conf.as_str()])
                .map_err(io)?;
        }
        w.flush()?;
        Ok(())
    }

    /// The thesis's Table "probabilities" layout (category, P) with the image count and,
    /// where the category name matches one of the thesis's (case-insensitive), the thesis's
    /// value beside it.
    pub fn probability_table(&self) -> String {
        let p = self.probabilities();
        let counts = self.counts();
        let width = self
            .categories
            .iter()
            .map(|c| c.len())
            .max()
            .unwrap_or(8)
            .max(17);
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<width$}  {:>7}  {:>11}  {:>8}",
            "Semantic Category", "images", "Probability", "thesis"
        );
        for (i, c) in self.categories.iter().enumerate() {
            let thesis = THESIS_PROBABILITIES
                .iter()
                .find(|(t, _)| t.eq_ignore_ascii_case(c))
                .map_or("-".to_string(), |(_, v)| format!("{v:.6}"));
            let _ = writeln!(
                s,
                "{c:<width$}  {:>7}  {:>11.6}  {thesis:>8}",
                counts[i], p[i]
            );
        }
        s
    }
}
