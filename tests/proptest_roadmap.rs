//! Property test of the baked roadmap file: random small roadmaps (names with quotes,
//! backslashes and non-ASCII letters, poses, edge weights, one or two views, with or without
//! masks) write -> load equal (every field, the graph, poses and masks), and writing again gives the same bytes.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use proptest::prelude::*;
use visual_roadmap::collision::{NodeMasks, RleMask};
use visual_roadmap::graph::Graph;
use visual_roadmap::imageset::PoseParam;
use visual_roadmap::repr::{MetricSpec, PixelSpec};
use visual_roadmap::roadmap::{BakeParams, Builder, MaskSource, Roadmap, ViewInfo};

#[derive(Debug, Clone)]
struct Spec {
    names: Vec<String>,
    params: Vec<String>,
    poses: Vec<f64>,
    edges: Vec<(u32, u32, f32)>,
    views: Vec<(u32, u32)>,
    mask_bits: Option<Vec<bool>>,
    k: usize,
}

fn spec() -> impl Strategy<Value = Spec> {
    let names = proptest::collection::btree_set("[a-zA-Z0-9 _\"\\\\é漢-]{1,6}\\.png", 2..=9);
    let params = proptest::sample::subsequence(vec!["q1_deg", "q2_rad", "x", "y_deg"], 0..=3);
    let views = proptest::collection::vec((1u32..=6, 1u32..=5), 1..=2);
    (names, params, views, any::<bool>(), 1usize..=4).prop_flat_map(
        |(names, params, views, masks, k)| {
            let names: Vec<String> = names
                .into_iter()
                .collect::<BTreeSet<_>>()
                .into_iter()
                .collect();
            let n = names.len();
            let p = params.len();
            let pixels: u32 = views.iter().map(|&(w, h)| w * h).sum();
            let poses = proptest::collection::vec(-1.0e6f64..1.0e6, n * p);
            let edges = proptest::collection::btree_map(
                (0..n as u32, 0..n as u32),
                0.001f32..1.0e4,
                0..=(n * 3),
            );
            let bits = proptest::collection::vec(any::<bool>(), n * pixels as usize);
            let params: Vec<String> = params.iter().map(|s| s.to_string()).collect();
            (poses, edges, bits).prop_map(move |(poses, edges, bits)| {
                let edges: BTreeMap<(u32, u32), f32> = edges
                    .into_iter()
                    .filter(|((u, v), _)| u != v)
                    .map(|((u, v), w)| ((u.min(v), u.max(v)), w))
                    .collect();
                Spec {
                    names: names.clone(),
                    params: params.clone(),
                    poses,
                    edges: edges.into_iter().map(|((u, v), w)| (u, v, w)).collect(),
                    views: views.clone(),
                    mask_bits: masks.then_some(bits),
                    k,
                }
            })
        },
    )
}

fn build(s: &Spec) -> Roadmap {
    let g = Graph::from_edges(s.names.len(), &s.edges).unwrap();
    let bake = BakeParams {
        k: s.k,
        metric: MetricSpec::Pixels(PixelSpec::default()),
        metric_scales: vec![],
        builder: Builder::Exact,
        allow_disconnected: true,
        edges: Default::default(),
        weights: Default::default(),
    };
    let views = s
        .views
        .iter()
        .enumerate()
        .map(|(i, &(width, height))| ViewInfo {
            name: format!("v{i}"),
            width,
            height,
        })
        .collect();
    let params = s.params.iter().map(|p| PoseParam::from_name(p)).collect();
    let poses = (!s.params.is_empty()).then_some(&s.poses[..]);
    let mut r = Roadmap::new(
        "../set".into(),
        bake,
        views,
        params,
        s.names.clone(),
        poses,
        g,
    )
    .unwrap();
    if let Some(bits) = &s.mask_bits {
        let mut at = 0;
        let per_node = (0..s.names.len())
            .map(|_| {
                s.views
                    .iter()
                    .map(|&(w, h)| {
                        let n = (w * h) as usize;
                        let m = RleMask::from_bits(w, h, &bits[at..at + n]);
                        at += n;
                        m
                    })
                    .collect()
            })
            .collect();
        let masks = NodeMasks::new(s.views.clone(), per_node).unwrap();
        let sources = vec![MaskSource::Exact; s.views.len()];
        r.set_masks(masks, sources, 8).unwrap();
    }
    r
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn random_roadmaps_write_then_load_equal(s in spec()) {
        let r = build(&s);
        let text = r.to_ron_string().unwrap();
        let back = Roadmap::from_bytes(text.as_bytes(), Path::new("p.roadmap.ron"))
            .map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        // Everything the file holds (the loaded one also knows its folder, the built one not).
        prop_assert!(back.to_file() == r.to_file(), "loaded roadmap differs:\n{}", text);
        prop_assert_eq!(back.graph(), r.graph());
        prop_assert_eq!(back.poses(), r.poses());
        prop_assert_eq!(back.masks(), r.masks());
        let again = Roadmap::from_bytes(text.as_bytes(), Path::new("p.roadmap.ron")).unwrap();
        prop_assert!(again == back);
        prop_assert_eq!(back.to_ron_string().unwrap(), text);
        for (i, name) in s.names.iter().enumerate() {
            prop_assert_eq!(back.name(i as u32), name.as_str());
        }
    }
}
