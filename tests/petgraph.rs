//! petgraph's algorithms on our roadmap graph against our own: `dijkstra` distances, `astar`
//! costs and paths, `connected_components` and `tarjan_scc` vs `Graph::shortest_paths`,
//! `Graph::shortest_path` and `Graph::components`, unmasked and through
//! `NodeFiltered(&graph, &mask)` with a free-space mask, on the bundled baked roadmaps and on
//! random graphs.

use petgraph::algo::{astar, connected_components, dijkstra, tarjan_scc};
use petgraph::visit::{
    Bfs, EdgeRef, GraphProp, IntoEdgeReferences, IntoEdges, IntoNeighbors, NodeFiltered,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashSet;
use visual_roadmap::collision::{ObstacleMasks, RleMask, free_space};
use visual_roadmap::graph::{Graph, NodeId, NodeMask};
use visual_roadmap::knn;
use visual_roadmap::matrix::F32Rows;
use visual_roadmap::repr::F32L2;
use visual_roadmap::roadmap::Roadmap;

fn bundled(path: &str) -> Roadmap {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    Roadmap::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The arm roadmap's free space behind a box obstacle in its one view: the product's own
/// collision check of every node's robot mask.
fn arm_free_space(map: &Roadmap) -> NodeMask {
    let masks = map.masks().expect("the bundled arm roadmap has node masks");
    let views = masks
        .sizes()
        .iter()
        .map(|&(w, h)| {
            RleMask::from_predicate(w, h, |i| {
                let (x, y) = (i as u32 % w, i as u32 / w);
                (w * 6 / 10..w * 8 / 10).contains(&x) && (h / 4..h / 2).contains(&y)
            })
        })
        .collect();
    free_space(masks, &[ObstacleMasks::new(views)]).unwrap()
}

/// A k-NN graph of `n` random points in the plane (our exact builder), so ties and
/// components are as on a real roadmap.
fn random_knn_graph(rng: &mut ChaCha8Rng, n: usize, k: usize) -> Graph {
    let values: Vec<f32> = (0..n * 2).map(|_| rng.random_range(0.0..100.0)).collect();
    let rows = F32Rows::new(n, 2, values);
    let metric = F32L2::new(&rows).unwrap();
    knn::exact(&metric, k, &|_| {}).unwrap().to_graph()
}

/// A random sparse graph with integer weights (including 0), isolated nodes and several
/// components.
fn random_graph(rng: &mut ChaCha8Rng) -> Graph {
    let n = rng.random_range(1..80);
    let m = rng.random_range(0..n * 2);
    let edges: Vec<_> = (0..m)
        .filter_map(|_| {
            let (u, v) = (rng.random_range(0..n as u32), rng.random_range(0..n as u32));
            (u != v).then(|| (u, v, rng.random_range(0..6) as f32))
        })
        .collect();
    Graph::from_edges(n, &edges).unwrap()
}

fn random_mask(rng: &mut ChaCha8Rng, n: usize, blocked: f64) -> NodeMask {
    NodeMask::from_flags((0..n).map(|_| !rng.random_bool(blocked)).collect())
}

/// petgraph's Dijkstra (unmasked or through `NodeFiltered`) equals ours from `source`: the
/// same set of reached nodes and bit-identical distances.
fn check_dijkstra(g: &Graph, source: NodeId, mask: Option<&NodeMask>) {
    let ours = g.shortest_paths(source, mask);
    let theirs = match mask {
        None => dijkstra(g, source, None, |e| *e.weight()),
        Some(m) => dijkstra(&NodeFiltered(g, m), source, None, |e| *e.weight()),
    };
    for u in 0..g.node_count() as NodeId {
        let d = ours.distance(u);
        match theirs.get(&u) {
            Some(&t) => assert_eq!(t, d, "distance {source} -> {u}"),
            None => assert!(d.is_infinite(), "petgraph missed {source} -> {u} ({d})"),
        }
    }
    assert_eq!(
        theirs.len(),
        ours.distances().iter().filter(|d| d.is_finite()).count()
    );
}

/// petgraph's A* (zero heuristic) finds a path of our shortest length, through edges of the
/// graph and free nodes only.
fn check_astar(g: &Graph, s: NodeId, t: NodeId, mask: Option<&NodeMask>) {
    let ours = g.shortest_path(s, t, mask);
    let theirs = match mask {
        None => astar(g, s, |u| u == t, |e| *e.weight(), |_| 0.0),
        Some(m) => astar(&NodeFiltered(g, m), s, |u| u == t, |e| *e.weight(), |_| 0.0),
    };
    match (ours, theirs) {
        (None, None) => {}
        (Some(p), Some((cost, path))) => {
            assert_eq!(cost, p.length, "cost {s} -> {t}");
            assert_eq!((path[0], *path.last().unwrap()), (s, t));
            let mut sum = 0.0f32;
            for e in path.windows(2) {
                sum += g.edge_weight(e[0], e[1]).expect("astar walks graph edges");
            }
            assert_eq!(sum, cost);
            if let Some(m) = mask {
                assert!(path.iter().all(|&u| m.is_free(u)));
            }
        }
        (a, b) => panic!("{s} -> {t}: ours {a:?}, petgraph {b:?}"),
    }
}

/// Components as sorted node sets: ours (masked nodes left out) and petgraph's Tarjan SCC on
/// the undirected graph (every SCC of an undirected graph is a connected component).
fn check_components(g: &Graph, mask: Option<&NodeMask>) {
    let ours = g.components(mask);
    let mut want: Vec<Vec<NodeId>> = vec![Vec::new(); ours.count()];
    for (u, &c) in ours.label.iter().enumerate() {
        if c != u32::MAX {
            want[c as usize].push(u as NodeId);
        }
    }
    want.sort();
    let mut got = match mask {
        None => tarjan_scc(g),
        Some(m) => tarjan_scc(&NodeFiltered(g, m)),
    };
    for c in &mut got {
        c.sort_unstable();
    }
    got.sort();
    assert_eq!(got, want);
    if mask.is_none() {
        assert_eq!(connected_components(g), ours.count());
    }
}

/// Every undirected edge once, as in `Graph::edges`; `edges(u)` is `u`'s CSR list.
fn check_edges(g: &Graph) {
    let refs: Vec<_> = g
        .edge_references()
        .map(|e| (e.source(), e.target(), *e.weight()))
        .collect();
    assert_eq!(refs.len(), g.edge_count());
    assert_eq!(refs, g.edges().collect::<Vec<_>>());
    let ids: HashSet<_> = g.edge_references().map(|e| e.id()).collect();
    assert_eq!(ids.len(), g.edge_count());
    for u in 0..g.node_count() as NodeId {
        let at: Vec<_> = IntoEdges::edges(g, u)
            .map(|e| {
                assert_eq!(e.source(), u);
                assert!(ids.contains(&e.id()));
                (e.target(), *e.weight())
            })
            .collect();
        assert_eq!(at, g.neighbors(u).collect::<Vec<_>>());
        assert!(IntoNeighbors::neighbors(g, u).eq(g.neighbor_ids(u).iter().copied()));
    }
    assert!(!g.is_directed());
}

fn check_all(g: &Graph, mask: &NodeMask, rng: &mut ChaCha8Rng, sources: usize) {
    check_edges(g);
    check_components(g, None);
    check_components(g, Some(mask));
    let n = g.node_count() as u32;
    let free: Vec<NodeId> = (0..n).filter(|&u| mask.is_free(u)).collect();
    for _ in 0..sources {
        let s = rng.random_range(0..n);
        check_dijkstra(g, s, None);
        let t = rng.random_range(0..n);
        check_astar(g, s, t, None);
        if !free.is_empty() {
            let (s, t) = (
                free[rng.random_range(0..free.len())],
                free[rng.random_range(0..free.len())],
            );
            check_dijkstra(g, s, Some(mask));
            check_astar(g, s, t, Some(mask));
        }
    }
}

#[test]
fn petgraph_agrees_with_our_search_on_the_bundled_arm_roadmap() {
    let map = bundled("assets/robots/arm3.roadmap.ron");
    let g = map.graph();
    let mask = arm_free_space(&map);
    let blocked = g.node_count() - mask.free_count();
    assert!(
        blocked > 50 && mask.free_count() > 50,
        "the box blocks part of the arm's configurations ({blocked} blocked)"
    );
    // The obstacle splits free space: several components, the masked search matters.
    // The obstacle makes detours: masked distances are longer than the unmasked ones.
    let s = (0..g.node_count() as NodeId)
        .find(|&u| mask.is_free(u))
        .unwrap();
    let (open, masked) = (g.shortest_paths(s, None), g.shortest_paths(s, Some(&mask)));
    let detours = (0..g.node_count() as NodeId)
        .filter(|&u| mask.is_free(u) && masked.distance(u) > open.distance(u))
        .count();
    assert!(detours > 100, "{detours} detours");
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    check_all(g, &mask, &mut rng, 12);

    // BFS through the filter reaches exactly our masked component.
    let free_start = (0..g.node_count() as NodeId)
        .find(|&u| mask.is_free(u))
        .unwrap();
    let filtered = NodeFiltered(g, &mask);
    let mut bfs = Bfs::new(&filtered, free_start);
    let mut reached = Vec::new();
    while let Some(u) = bfs.next(&filtered) {
        reached.push(u);
    }
    let c = g.components(Some(&mask));
    let want: Vec<NodeId> = (0..g.node_count() as NodeId)
        .filter(|&u| c.same(u, free_start))
        .collect();
    reached.sort_unstable();
    assert_eq!(reached, want);
}

#[test]
fn petgraph_agrees_with_our_search_on_the_bundled_office_roadmap() {
    let map = bundled("assets/office/office.roadmap.ron");
    let g = map.graph();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let mask = random_mask(&mut rng, g.node_count(), 0.3);
    check_all(g, &mask, &mut rng, 6);
}

#[test]
fn petgraph_agrees_with_our_search_on_random_knn_graphs() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    for _ in 0..6 {
        let n = rng.random_range(20..400);
        let k = rng.random_range(1..6);
        let g = random_knn_graph(&mut rng, n, k);
        let mask = random_mask(&mut rng, n, 0.25);
        check_all(&g, &mask, &mut rng, 8);
    }
}

#[test]
fn petgraph_agrees_with_our_search_on_random_sparse_graphs() {
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    for _ in 0..40 {
        let g = random_graph(&mut rng);
        let mask = random_mask(&mut rng, g.node_count(), 0.2);
        check_all(&g, &mask, &mut rng, 5);
    }
}

#[test]
fn a_masked_source_reaches_nothing_through_the_filter() {
    let g = Graph::from_edges(3, &[(0, 1, 1.0), (1, 2, 1.0)]).unwrap();
    let mut mask = NodeMask::all_free(3);
    mask.set(0, false);
    let d = dijkstra(&NodeFiltered(&g, &mask), 0, None, |e| *e.weight());
    // petgraph scores the start itself; no edge leaves a filtered-out node.
    assert_eq!(d.len(), 1);
    assert!(g.shortest_paths(0, Some(&mask)).distance(1).is_infinite());
    assert!(
        astar(
            &NodeFiltered(&g, &mask),
            0,
            |u| u == 2,
            |e| *e.weight(),
            |_| 0.0
        )
        .is_none()
    );
    assert!(g.shortest_path(0, 2, Some(&mask)).is_none());
}
