//! The experiment proper: k-NN graphs per metric and set size, the gold standard on their
//! edges, and what each local planner keeps.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use visual_roadmap::collision::LocalPlanner;
use visual_roadmap::graph::{Graph, NodeId};
use visual_roadmap::kernels::Metric;
use visual_roadmap::knn::exact;
use visual_roadmap::local_planner::{Itp, Jnst, Lts};
use visual_roadmap::matrix::{F32Rows, U8Rows};
use visual_roadmap::repr::{F32L2, GaussianProjection, ItpL2, MetricSpec, PixelL2, StHausdorff};

use super::metrics::{self, column, label};
use super::{ExperimentError, ExperimentInputs};

/// Which nodes the k-NN search runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum KnnOn {
    /// The thesis's order: the roadmap is built on every image, then colliding nodes and
    /// their edges are removed.
    All,
    /// The k-NN graph is built on the free nodes only (free nodes near the obstacle find
    /// replacement neighbours, often across it).
    Free,
}

/// Options of [`evaluate`].
#[derive(Debug, Clone, PartialEq)]
pub struct EvalConfig {
    /// Neighbours per node (thesis: 10).
    pub k: usize,
    /// Metric columns to compute, each one of the thesis's five
    /// ([`metrics::all_columns`]; the projection carries its dimensions and seed).
    pub metrics: Vec<MetricSpec>,
    /// Set sizes (prefixes of the set) for the unsafe-fraction sweep, ascending; the largest
    /// is also the table's size.
    pub sizes: Vec<usize>,
    /// Half-width of the ITP / JNST segments, pixels.
    pub segment_radius_px: f32,
    /// Where the k-NN search runs.
    pub knn_on: KnnOn,
}

/// One cell group of the table: a metric's graph and what each planner leaves of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricResult {
    /// The metric (in JSON by its column name, `"Img"` .. `"Sth"`).
    #[serde(with = "metrics")]
    pub metric: MetricSpec,
    /// Edges between free nodes.
    pub edges: usize,
    /// Of those, unsafe by the gold standard.
    pub bad: usize,
    /// Of the bad ones, those with an end the gold standard itself finds colliding (nodes our
    /// obstacle foreground calls free): no planner working on the images can reject them.
    pub bad_at_ends: usize,
    /// Per planner row (none, LTS, ITP, JNST): `(kept, bad kept)`; `None` where the planner
    /// lacks its data.
    pub planners: Vec<Option<(usize, usize)>>,
}

impl MetricResult {
    /// % of the edges the planner keeps that are bad (the table's definition).
    pub fn pct_of_kept(&self, row: usize) -> Option<f64> {
        self.planners[row].map(|(kept, bad)| {
            if kept == 0 {
                0.0
            } else {
                100.0 * bad as f64 / kept as f64
            }
        })
    }

    /// % of all edges (before the planner) that are bad and kept.
    pub fn pct_of_all(&self, row: usize) -> Option<f64> {
        self.planners[row].map(|(_, bad)| {
            if self.edges == 0 {
                0.0
            } else {
                100.0 * bad as f64 / self.edges as f64
            }
        })
    }

    /// % of the good edges the planner rejects.
    pub fn pct_good_rejected(&self, row: usize) -> Option<f64> {
        let good = self.edges - self.bad;
        self.planners[row].map(|(kept, bad)| {
            let good_kept = kept - bad;
            if good == 0 {
                0.0
            } else {
                100.0 * (good - good_kept) as f64 / good as f64
            }
        })
    }
}

/// One point of the unsafe-fraction sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    /// Images used (a prefix of the set).
    pub images: usize,
    /// Free ones among them.
    pub free: usize,
    /// Per metric: (edges, bad edges).
    #[serde(with = "metrics::per_metric")]
    pub per_metric: Vec<(MetricSpec, usize, usize)>,
}

/// The experiment's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Images of the table (the largest size).
    pub images: usize,
    /// Free nodes among them.
    pub free: usize,
    /// k.
    pub k: usize,
    /// Where the k-NN search ran.
    pub knn_on: KnnOn,
    /// The table.
    pub table: Vec<MetricResult>,
    /// The sweep, ascending sizes.
    pub sweep: Vec<SweepPoint>,
    /// Named phases and their wall-clock seconds.
    pub timings: Vec<(String, f64)>,
}

/// A metric restricted to a list of items.
struct Subset<'a, M: Metric> {
    inner: &'a M,
    ids: &'a [usize],
}

impl<M: Metric> Metric for Subset<'_, M> {
    fn len(&self) -> usize {
        self.ids.len()
    }
    fn distance(&self, i: usize, j: usize) -> f32 {
        self.inner.distance(self.ids[i], self.ids[j])
    }
}

fn gather_u8(rows: &U8Rows, ids: &[usize]) -> U8Rows {
    let mut data = Vec::with_capacity(ids.len() * rows.dim());
    for &i in ids {
        data.extend_from_slice(rows.row(i));
    }
    U8Rows::new(ids.len(), rows.dim(), data)
}

fn gather_f32(rows: &F32Rows, ids: &[usize]) -> F32Rows {
    let mut data = Vec::with_capacity(ids.len() * rows.dim());
    for &i in ids {
        data.extend_from_slice(rows.row(i));
    }
    F32Rows::new(ids.len(), rows.dim(), data)
}

/// k-NN graph over `ids` under `metric`, as global edges `(u < v)` (the whole graph, colliding
/// nodes included: LTS needs their images in the neighbourhoods).
fn knn_edges<M: Metric>(
    metric: &M,
    ids: &[usize],
    k: usize,
) -> Result<Vec<(NodeId, NodeId, f32)>, ExperimentError> {
    let lists = exact(metric, k, &|_| {})?;
    let g = lists.to_graph();
    let mut out: Vec<(NodeId, NodeId, f32)> = g
        .edges()
        .map(|(a, b, w)| (ids[a as usize] as NodeId, ids[b as usize] as NodeId, w))
        .map(|(u, v, w)| if u < v { (u, v, w) } else { (v, u, w) })
        .collect();
    out.sort_by_key(|a| (a.0, a.1));
    Ok(out)
}

/// Runs the experiment on loaded inputs; `gold(u, v)` is the gold standard (true = the
/// motion is safe). Deterministic for the same inputs.
///
/// # Complexity
/// Per metric and size N: O(N² · d) for the exact k-NN search (d = cost of a distance), then
/// O(E · (G + P)) for E edges, G the gold-standard cost and P a planner's.
pub fn evaluate(
    inputs: &ExperimentInputs,
    cfg: &EvalConfig,
    gold: &(dyn Fn(NodeId, NodeId) -> bool + Sync),
    log: &(dyn Fn(&str) + Sync),
) -> Result<Report, ExperimentError> {
    let n_all = inputs.masks.node_count();
    let mut sizes = cfg.sizes.clone();
    sizes.sort_unstable();
    sizes.dedup();
    sizes.retain(|&s| s > 0);
    let Some(&n_max) = sizes.last() else {
        return Err(ExperimentError::NoSizes);
    };
    if n_max > n_all {
        return Err(ExperimentError::SizeAboveSet {
            size: n_max,
            images: n_all,
        });
    }
    let mut timings = Vec::new();
    let t = Instant::now();
    let free: Vec<bool> = (0..n_all as NodeId)
        .map(|u| !inputs.obstacle.collides(inputs.masks.node(u)))
        .collect();
    timings.push(("free space".to_string(), t.elapsed().as_secs_f64()));

    let mut columns = Vec::new();
    for m in &cfg.metrics {
        let c = column(m).ok_or_else(|| ExperimentError::NotAColumn(m.describe()))?;
        let missing = match c {
            0 | 1 => inputs.pixels.is_none().then_some("pixels"),
            2 => inputs.poses.is_none().then_some("poses.csv"),
            3 => inputs.points.is_none().then_some("points/<view>.csv"),
            _ => inputs
                .corners
                .is_none()
                .then_some("links.ron (per-link corners)"),
        };
        if let Some(what) = missing {
            return Err(ExperimentError::MissingData {
                metric: label(m),
                what,
            });
        }
        columns.push(c);
    }
    // Each distinct projection once, on the largest prefix.
    let mut projected: Vec<((usize, u64), F32Rows)> = Vec::new();
    for m in &cfg.metrics {
        if let MetricSpec::Projection { dims, seed, .. } = *m
            && !projected.iter().any(|(k, _)| *k == (dims, seed))
        {
            let px = inputs.pixels.as_ref().expect("checked above");
            let t = Instant::now();
            let p =
                GaussianProjection::new(px.dim(), dims, seed)?.project(&px.rows_prefix(n_max))?;
            timings.push((
                format!("random projection to {dims} dims"),
                t.elapsed().as_secs_f64(),
            ));
            projected.push(((dims, seed), p));
        }
    }

    // graphs[size][metric] = (metric, edges between free nodes, all edges)
    type Edges = Vec<(NodeId, NodeId, f32)>;
    let mut graphs: Vec<Vec<(MetricSpec, Edges, Edges)>> = Vec::new();
    for &s in &sizes {
        let ids: Vec<usize> = match cfg.knn_on {
            KnnOn::All => (0..s).collect(),
            KnnOn::Free => (0..s).filter(|&u| free[u]).collect(),
        };
        let mut per = Vec::new();
        for (m, &c) in cfg.metrics.iter().zip(&columns) {
            let t = Instant::now();
            let edges = match c {
                0 => {
                    let rows = gather_u8(inputs.pixels.as_ref().expect("checked"), &ids);
                    knn_edges(&PixelL2::new(&rows), &ids, cfg.k)?
                }
                1 => {
                    let MetricSpec::Projection { dims, seed, .. } = *m else {
                        unreachable!("column 1 is the projection")
                    };
                    let p = &projected
                        .iter()
                        .find(|(k, _)| *k == (dims, seed))
                        .expect("projected above")
                        .1;
                    let rows = gather_f32(p, &ids);
                    knn_edges(&F32L2::new(&rows)?, &ids, cfg.k)?
                }
                2 => {
                    let pm = inputs.poses.as_ref().expect("checked");
                    knn_edges(
                        &Subset {
                            inner: pm,
                            ids: &ids,
                        },
                        &ids,
                        cfg.k,
                    )?
                }
                3 => {
                    let pm = ItpL2::new(inputs.points.as_ref().expect("checked"));
                    knn_edges(
                        &Subset {
                            inner: &pm,
                            ids: &ids,
                        },
                        &ids,
                        cfg.k,
                    )?
                }
                _ => {
                    let pm = StHausdorff::new(
                        inputs.corners.as_ref().expect("checked"),
                        inputs.st_h_empty_penalty,
                    );
                    knn_edges(
                        &Subset {
                            inner: &pm,
                            ids: &ids,
                        },
                        &ids,
                        cfg.k,
                    )?
                }
            };
            let secs = t.elapsed().as_secs_f64();
            log(&format!(
                "  {:>7} images, {:<7}: {} edges, k-NN {:.1} s",
                s,
                label(m),
                edges.len(),
                secs
            ));
            timings.push((format!("k-NN {} on {} images", label(m), ids.len()), secs));
            let free_edges: Vec<_> = edges
                .iter()
                .copied()
                .filter(|&(u, v, _)| free[u as usize] && free[v as usize])
                .collect();
            per.push((m.clone(), free_edges, edges));
        }
        graphs.push(per);
    }

    // Gold standard once per distinct edge.
    let t = Instant::now();
    let mut all: Vec<(NodeId, NodeId)> = graphs
        .iter()
        .flatten()
        .flat_map(|(_, es, _)| es.iter().map(|&(u, v, _)| (u, v)))
        .collect();
    all.sort_unstable();
    all.dedup();
    log(&format!(
        "  gold standard on {} distinct edges ...",
        all.len()
    ));
    let safe: Vec<bool> = all.par_iter().map(|&(u, v)| gold(u, v)).collect();
    let gold_of: BTreeMap<(NodeId, NodeId), bool> = all.iter().copied().zip(safe).collect();
    // The gold standard on a single pose (an edge from a node to itself).
    let node_gold: Vec<bool> = (0..n_max as NodeId)
        .into_par_iter()
        .map(|u| !free[u as usize] || gold(u, u))
        .collect();
    timings.push(("gold standard".to_string(), t.elapsed().as_secs_f64()));

    let sweep = sizes
        .iter()
        .zip(&graphs)
        .map(|(&s, per)| SweepPoint {
            images: s,
            free: free[..s].iter().filter(|&&f| f).count(),
            per_metric: per
                .iter()
                .map(|(m, es, _)| {
                    (
                        m.clone(),
                        es.len(),
                        es.iter().filter(|e| !gold_of[&(e.0, e.1)]).count(),
                    )
                })
                .collect(),
        })
        .collect();

    // Planners on the largest size.
    let t = Instant::now();
    let main = graphs.last().expect("at least one size");
    let itp = match &inputs.points {
        Some(p) => Some(Itp::new(
            inputs.masks.clone(),
            p.clone(),
            cfg.segment_radius_px,
        )?),
        None => None,
    };
    let jnst = match &inputs.corners {
        Some(c) => Some(Jnst::new(
            inputs.masks.clone(),
            c.clone(),
            cfg.segment_radius_px,
        )?),
        None => None,
    };
    let mut table = Vec::new();
    for (m, edges, all_edges) in main {
        // LTS neighbourhoods come from the roadmap as baked (all images of the size): with
        // only free neighbours the superimposed images could never meet the obstacle.
        let graph = Arc::new(Graph::from_edges(n_all, all_edges)?);
        let lts = Lts::new(graph, inputs.masks.clone())?;
        let planners: [Option<&dyn LocalPlanner>; 3] = [
            Some(&lts),
            itp.as_ref().map(|p| p as &dyn LocalPlanner),
            jnst.as_ref().map(|p| p as &dyn LocalPlanner),
        ];
        let verdicts: Vec<[Option<bool>; 3]> = edges
            .par_iter()
            .map(|&(u, v, _)| planners.map(|p| p.map(|p| p.edge_is_safe(u, v, &inputs.obstacle))))
            .collect();
        let bad_of = |e: &(NodeId, NodeId, f32)| !gold_of[&(e.0, e.1)];
        let bad = edges.iter().filter(|e| bad_of(e)).count();
        let bad_at_ends = edges
            .iter()
            .filter(|e| bad_of(e) && !(node_gold[e.0 as usize] && node_gold[e.1 as usize]))
            .count();
        let mut rows = vec![Some((edges.len(), bad))];
        for p in 0..3 {
            if planners[p].is_none() {
                rows.push(None);
                continue;
            }
            let (mut kept, mut bad_kept) = (0, 0);
            for (e, v) in edges.iter().zip(&verdicts) {
                if v[p] == Some(true) {
                    kept += 1;
                    if bad_of(e) {
                        bad_kept += 1;
                    }
                }
            }
            rows.push(Some((kept, bad_kept)));
        }
        table.push(MetricResult {
            metric: m.clone(),
            edges: edges.len(),
            bad,
            bad_at_ends,
            planners: rows,
        });
    }
    timings.push(("local planners".to_string(), t.elapsed().as_secs_f64()));
    Ok(Report {
        images: n_max,
        free: free[..n_max].iter().filter(|&&f| f).count(),
        k: cfg.k,
        knn_on: cfg.knn_on,
        table,
        sweep,
        timings,
    })
}

trait RowsPrefix {
    fn rows_prefix(&self, n: usize) -> U8Rows;
}

impl RowsPrefix for U8Rows {
    fn rows_prefix(&self, n: usize) -> U8Rows {
        U8Rows::new(n, self.dim(), self.rows(0..n).to_vec())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::format_report;
    use visual_roadmap::collision::{NodeMasks, ObstacleMasks, RleMask};
    use visual_roadmap::features::{LinkCornerSets, TrackedPoints};
    use visual_roadmap::repr::PoseMetric;

    /// A 1-DOF "robot": a 2x2 square at x = node position on a 40x6 strip; obstacle column
    /// at x = 20; gold standard: the segment between the two positions crosses 19..=21.
    fn inputs(n: usize) -> (ExperimentInputs, Vec<u32>) {
        let (w, h) = (40u32, 6u32);
        let xs: Vec<u32> = (0..n as u32).map(|i| (i * 7919) % 37).collect();
        let masks: Vec<Vec<RleMask>> = xs
            .iter()
            .map(|&x| {
                vec![RleMask::from_predicate(w, h, |i| {
                    let (px, py) = (i as u32 % w, i as u32 / w);
                    px >= x && px < x + 2 && (2..4).contains(&py)
                })]
            })
            .collect();
        let obstacle =
            ObstacleMasks::new(vec![RleMask::from_predicate(w, h, |i| i as u32 % w == 20)]);
        let rows: Vec<Vec<[f32; 2]>> = xs
            .iter()
            .map(|&x| vec![[x as f32, 2.0], [x as f32 + 1.0, 3.0]])
            .collect();
        let points = TrackedPoints::new(
            vec!["v".into()],
            vec![vec![("l".into(), "0".into()), ("l".into(), "1".into())]],
            rows.clone(),
        );
        let mut corners = LinkCornerSets::new(vec!["v".into()], vec!["l".into()]);
        for r in &rows {
            corners.push_node(&[vec![r.clone()]]).unwrap();
        }
        let pixels = U8Rows::new(
            n,
            (w * h) as usize,
            masks
                .iter()
                .flat_map(|m| m[0].to_bits().into_iter().map(|b| if b { 255 } else { 0 }))
                .collect(),
        );
        let poses = PoseMetric::new(
            vec![visual_roadmap::imageset::PoseParam::from_name("x")],
            xs.iter().map(|&x| x as f64).collect(),
        );
        (
            ExperimentInputs {
                masks: Arc::new(NodeMasks::new(vec![(w, h)], masks).unwrap()),
                obstacle,
                pixels: Some(pixels),
                poses: Some(poses),
                points: Some(Arc::new(points)),
                corners: Some(Arc::new(corners)),
                st_h_empty_penalty: 50.0,
            },
            xs,
        )
    }

    #[test]
    fn counts_match_a_direct_recount() {
        let (inp, xs) = inputs(60);
        let gold = |u: NodeId, v: NodeId| {
            let (a, b) = (
                xs[u as usize].min(xs[v as usize]),
                xs[u as usize].max(xs[v as usize]),
            );
            // The square spans [x, x + 2): it sweeps [a, b + 2), which must miss column 20.
            !(a <= 20 && b + 1 >= 20)
        };
        let cfg = EvalConfig {
            k: 4,
            metrics: metrics::all_columns(16, 1),
            sizes: vec![30, 60],
            segment_radius_px: 0.5,
            knn_on: KnnOn::All,
        };
        let r = evaluate(&inp, &cfg, &gold, &|_| {}).unwrap();
        assert_eq!(r.table.len(), 5);
        assert_eq!(r.sweep.len(), 2);
        let free = xs.iter().filter(|&&x| !(x == 19 || x == 20)).count();
        assert_eq!(r.free, free);
        for m in &r.table {
            assert!(m.edges > 0);
            // In 1-D, ITP's segments are exactly the swept region: it keeps no bad edge and
            // rejects no good one.
            let (kept_itp, bad_itp) = m.planners[2].unwrap();
            assert_eq!(bad_itp, 0, "{:?}", m.metric);
            assert_eq!(kept_itp, m.edges - m.bad, "{:?}", m.metric);
            for row in 1..4 {
                let (kept, bad) = m.planners[row].unwrap();
                assert!(kept <= m.edges && bad <= m.bad.min(kept));
            }
            // Direct recount of the "none" row from the theta metric's k-NN by brute force.
            if column(&m.metric) == Some(2) {
                let mut want = std::collections::BTreeSet::new();
                for u in 0..60usize {
                    let mut d: Vec<(f64, usize)> = (0..60)
                        .filter(|&v| v != u)
                        .map(|v| ((xs[u] as f64 - xs[v] as f64).abs(), v))
                        .collect();
                    d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                    for &(_, v) in &d[..4] {
                        let fu = !(xs[u] == 19 || xs[u] == 20);
                        let fv = !(xs[v] == 19 || xs[v] == 20);
                        if fu && fv {
                            want.insert((u.min(v), u.max(v)));
                        }
                    }
                }
                assert_eq!(m.edges, want.len());
                let bad = want
                    .iter()
                    .filter(|&&(u, v)| !gold(u as NodeId, v as NodeId))
                    .count();
                assert_eq!(m.bad, bad);
            }
        }
        let text = format_report(&r);
        assert!(text.contains("10.59") && text.contains("ST-H"), "{text}");
        // Same inputs, same report.
        assert_eq!(evaluate(&inp, &cfg, &gold, &|_| {}).unwrap().table, r.table);
    }

    #[test]
    fn bad_sizes_are_errors() {
        let (inp, _) = inputs(20);
        let cfg = EvalConfig {
            k: 3,
            metrics: vec![MetricSpec::Pose { params: Vec::new() }],
            sizes: vec![50],
            segment_radius_px: 1.0,
            knn_on: KnnOn::Free,
        };
        let e = evaluate(&inp, &cfg, &|_, _| true, &|_| {}).unwrap_err();
        assert!(
            matches!(
                e,
                ExperimentError::SizeAboveSet {
                    size: 50,
                    images: 20
                }
            ),
            "{e:?}"
        );
        assert!(e.to_string().contains("larger than the set"), "{e}");
    }
}
