//! `roadmap experiment body-schema` on a small set: the tables' invariants checked against the
//! generator's truth (not timings).

use visual_roadmap::graph::NodeId;
use visual_roadmap_worlds::body::BodySet;
use visual_roadmap_worlds::body::eval::{bake_body, hand_path_shape, turning_at_scale};
use visual_roadmap_worlds::body::experiment::{
    BodyExperimentOptions, Manifold, format_report, run_body_experiment,
};

#[test]
fn hand_path_shape_of_analytic_paths() {
    let s = hand_path_shape(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]);
    assert_eq!(
        (s.length, s.straight, s.turning_deg, s.turns),
        (2.0, 2.0, 0.0, 1)
    );
    // Out and back: 180 degrees of turning; a right angle: 90.
    let s = hand_path_shape(&[[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]);
    assert!((s.turning_deg - 180.0).abs() < 1e-9 && s.straight == 0.0 && s.length == 2.0);
    let s = hand_path_shape(&[[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 1.0]]);
    assert!((s.turning_deg - 90.0).abs() < 1e-9 && s.turns == 1);
    assert!((s.straight - 2f64.sqrt()).abs() < 1e-12);
}

#[test]
fn turning_at_scale_of_analytic_paths() {
    // A straight line with a fine zigzag: every point turns, the line does not.
    let zigzag: Vec<[f64; 2]> = (0..=100)
        .map(|i| [i as f64 * 0.01, if i % 2 == 0 { 0.001 } else { -0.001 }])
        .collect();
    assert!(hand_path_shape(&zigzag).turning_deg > 2000.0);
    let t = turning_at_scale(&zigzag, 0.1);
    assert!(t < 25.0, "{t}");
    // A quarter circle turns 90 degrees however it is sampled (less one chord's angle).
    let arc: Vec<[f64; 2]> = (0..=1000)
        .map(|i| {
            let a = std::f64::consts::FRAC_PI_2 * i as f64 / 1000.0;
            [a.cos(), a.sin()]
        })
        .collect();
    let t = turning_at_scale(&arc, 0.1);
    assert!((80.0..=90.0).contains(&t), "{t}");
    // A right-angle corner: cut by the resampling, still 90 degrees in all.
    let corner = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
    assert!((turning_at_scale(&corner, 0.3) - 90.0).abs() < 1e-9);
    // No scale: the points as they are.
    assert_eq!(
        turning_at_scale(&zigzag, 0.0),
        hand_path_shape(&zigzag).turning_deg
    );
}

#[test]
fn body_schema_experiment_tables_agree_with_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let o = BodyExperimentOptions {
        work: dir.path().join("work"),
        seed: 4,
        sizes: vec![40, 400],
        manifolds: Manifold::ALL.to_vec(),
        targets: 12,
        growing: 400,
        scene: "window".into(),
        updates: 30,
        k: 10,
        size: 128,
    };
    let r = run_body_experiment(&o, &|_| {}).unwrap();
    // Swatting: one row per size and manifold, counts consistent, the hand path no shorter
    // than the straight distance between its ends.
    assert_eq!(r.swatting.len(), 2 * 4);
    for row in &r.swatting {
        assert_eq!(row.targets, 12);
        assert!(row.within_hand_width <= row.reached && row.reached <= row.targets);
        assert!(row.bad_paths <= row.reached);
        if row.reached > 0 {
            assert!(
                row.mean_hand_path + 1e-12 >= row.mean_hand_straight,
                "{row:?}"
            );
            assert!(row.mean_nodes >= 1.0 && row.mean_turning_deg >= 0.0);
        }
    }
    // More experience reaches better on the image manifolds.
    let within = |n: usize, m: Manifold| {
        r.swatting
            .iter()
            .find(|x| x.poses == n && x.manifold == m)
            .unwrap()
            .within_hand_width
    };
    assert!(within(400, Manifold::Hand) >= within(40, Manifold::Hand));

    let g = r.growing.as_ref().unwrap();
    assert_eq!(g.ages.len(), 3);
    // The age-1 graph, baked again (deterministic), gives the truth oracle: every bad edge
    // is an edge of the graph whose 1-degree interpolation collides at that age.
    let roadmap = bake_body(
        &dir.path().join("work/body-n400-age1"),
        "arm",
        10,
        4,
        &dir.path().join("rebake"),
    )
    .unwrap();
    for a in &g.ages {
        let set = BodySet::open(&dir.path().join(format!("work/body-n400-age{}", a.age))).unwrap();
        let truth = set.truth();
        let scene = set.scene("window").unwrap();
        let colliding = set
            .poses()
            .iter()
            .filter(|q| truth.collides(q, Some(scene)))
            .count();
        assert_eq!(a.truth_colliding, colliding);
        let removed = a.removed_self_contact + a.removed_obstacle;
        assert!(
            removed.abs_diff(colliding) <= 400 / 20,
            "age {}: {removed} removed from the images, {colliding} collide by the truth",
            a.age
        );
        let all_bad = roadmap
            .graph()
            .edges()
            .filter(|&(u, v, _)| u < v)
            .filter(|&(u, v, _)| {
                truth
                    .edge_first_collision(
                        roadmap.pose(u as NodeId),
                        roadmap.pose(v as NodeId),
                        Some(scene),
                    )
                    .is_some()
            })
            .count();
        assert!(a.bad_edges <= all_bad && a.bad_edges <= a.free_edges);
        assert!(a.bad_passed_by_local_planner <= a.bad_edges);
        assert!((a.bad_rate - a.bad_edges as f64 / a.free_edges.max(1) as f64).abs() < 1e-12);
    }
    // The column with the age-1 free nodes kept: at age 1 it is the age's own count, and
    // every age counts the same edges.
    assert_eq!(g.ages[0].t1_nodes_bad_edges, g.ages[0].bad_edges);
    assert!(
        g.ages
            .iter()
            .all(|a| a.t1_nodes_free_edges == g.ages[0].free_edges)
    );
    // The update takes out exactly the edges it met: the bad ones among them leave the
    // count of bad edges, every one leaves the count of free edges.
    let u = &g.update;
    let t3 = &g.ages[2];
    assert_eq!(u.queries, 30);
    assert!(u.removed_bad <= u.refused_by_local_planner + u.collided_on_execution);
    assert_eq!(u.bad_edges_after, t3.bad_edges - u.removed_bad);
    assert_eq!(
        u.free_edges_after,
        t3.free_edges - u.refused_by_local_planner - u.collided_on_execution
    );
    // Both outputs.
    let text = format_report(&r);
    assert!(text.contains("Swatting") && text.contains("Growing body") && text.contains("| t3 |"));
    let json = serde_json::to_value(&r).unwrap();
    assert_eq!(json["growing"]["ages"][2]["age"], 3);
    assert_eq!(json["swatting"][0]["manifold"], "actuator");
    // Deterministic: the same seed gives the same tables (timings aside).
    let again = run_body_experiment(
        &BodyExperimentOptions {
            sizes: vec![40],
            growing: 0,
            ..o.clone()
        },
        &|_| {},
    )
    .unwrap();
    // (Compared as text: a row with no reach has a NaN median, never equal to itself.)
    assert_eq!(
        format!("{:?}", again.swatting),
        format!("{:?}", &r.swatting[..4])
    );
}
