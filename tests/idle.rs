//! Idle motion on synthetic yaw/pitch worlds: path trees vs Dijkstra, determinism,
//! independence between avatars, pose continuity and easing, shares, repetition,
//! unreachable targets, Markov learning, look-at, rebind and odd `dt`s.

use visual_roadmap::graph::{Graph, NodeId};
use visual_roadmap::idle::{
    BehaviourConfig, IdleCursor, IdleError, IdleModel, LookAt, Personality, Phase, SequenceModel,
    evaluate_idle, learn_transitions, stationary,
};
use visual_roadmap::imageset::pose::{PoseParam, pose_distance};
use visual_roadmap::semantics::Labels;

const DT: f64 = 1.0 / 60.0;

/// A yaw/pitch grid (8-neighbour edges weighted by the pose distance) labelled by region:
/// screen (centre, up), keyboard (centre, down), mouse (right, down), wall (right, up),
/// space (left). `offset` shifts every yaw (a "different roadmap").
struct World {
    graph: Graph,
    params: Vec<PoseParam>,
    poses: Vec<f64>,
    labels: Labels,
}

fn grid(yaw_lo: f64, yaw_hi: f64, step: f64, offset: f64, gap_at: Option<f64>) -> World {
    let params = vec![
        PoseParam::from_name("yaw_deg"),
        PoseParam::from_name("pitch_deg"),
    ];
    let ny = ((yaw_hi - yaw_lo) / step).round() as usize + 1;
    let np = (60.0 / step).round() as usize + 1;
    let mut poses = Vec::new();
    let mut cats = Vec::new();
    for i in 0..ny {
        for j in 0..np {
            let (y, p) = (yaw_lo + i as f64 * step, -30.0 + j as f64 * step);
            poses.extend([y + offset, p]);
            cats.push(if y <= -20.0 {
                4
            } else if y >= 20.0 {
                if p <= -5.0 { 2 } else { 3 }
            } else if p <= -5.0 {
                1
            } else {
                0
            });
        }
    }
    let id = |i: usize, j: usize| (i * np + j) as NodeId;
    let mut edges = Vec::new();
    for i in 0..ny {
        for j in 0..np {
            for (di, dj) in [(1, 0), (0, 1), (1, 1), (1, usize::MAX)] {
                let (a, b) = (i + di, j.wrapping_add(dj));
                if a >= ny || b >= np {
                    continue;
                }
                let ya = yaw_lo + i as f64 * step;
                let yb = yaw_lo + a as f64 * step;
                if let Some(g) = gap_at
                    && (ya < g) != (yb < g)
                {
                    continue;
                }
                let (u, v) = (id(i, j), id(a, b));
                let w = pose_distance(
                    &params,
                    &poses[u as usize * 2..][..2],
                    &poses[v as usize * 2..][..2],
                );
                edges.push((u, v, w as f32));
            }
        }
    }
    let names = ["screen", "keyboard", "mouse", "wall", "space"]
        .map(String::from)
        .to_vec();
    World {
        graph: Graph::from_edges(ny * np, &edges).unwrap(),
        params,
        poses,
        labels: Labels::from_assignment(names, cats).unwrap(),
    }
}

fn office() -> World {
    grid(-60.0, 60.0, 3.0, 0.0, None)
}

fn model(w: &World, c: &BehaviourConfig) -> IdleModel {
    IdleModel::new(&w.graph, &w.params, Some(&w.poses), &w.labels, c).unwrap()
}

fn run(m: &IdleModel, seed: u64, frames: usize) -> Vec<visual_roadmap::idle::Sample> {
    let mut c = IdleCursor::new(m, seed, Personality::from_seed(seed));
    (0..frames).map(|_| c.advance(m, DT)).collect()
}

#[test]
fn path_trees_match_plain_dijkstra() {
    // Irregular weights and two components (gap at yaw 0).
    let w = grid(-30.0, 30.0, 5.0, 0.0, Some(0.0));
    let mut cfg = BehaviourConfig::default();
    cfg.targets.pool_per_category = 5;
    let m = model(&w, &cfg);
    let trees = m.path_trees();
    assert_eq!(
        trees.len(),
        (0..5).map(|c| m.targets_of(c).len()).sum::<usize>()
    );
    for t in 0..trees.len() {
        let root = trees.root(t);
        for u in 0..w.graph.node_count() as NodeId {
            let want = w.graph.shortest_path(u, root, None);
            let got = trees.path(&w.graph, t, u);
            match (want, got) {
                (None, None) => assert!(!trees.reaches(t, u)),
                (Some(p), Some(q)) => {
                    assert_eq!((q[0], *q.last().unwrap()), (u, root));
                    let len: f32 = q
                        .windows(2)
                        .map(|e| w.graph.edge_weight(e[0], e[1]).unwrap())
                        .sum();
                    assert!(
                        (len - p.length).abs() <= 1e-4 * p.length.max(1.0),
                        "{u}->{root}: {len} vs {}",
                        p.length
                    );
                }
                (a, b) => panic!("reachability differs for {u} -> {root}: {a:?} vs {b:?}"),
            }
        }
    }
}

#[test]
fn same_seed_same_motion_different_seeds_uncorrelated() {
    let w = office();
    let m = model(&w, &BehaviourConfig::default());
    let a = run(&m, 7, 1200);
    assert_eq!(a, run(&m, 7, 1200));
    assert_ne!(a, run(&m, 8, 1200));
    // Two avatars for 60 simulated minutes: |r| of yaw and pitch below 0.1.
    let r = evaluate_idle(&m, 2, 60.0, 99, None);
    for c in &r.correlations {
        assert!(c.max_abs < 0.1, "{r}");
    }
    // A rebuilt identical model has the same fingerprint: no rebind, same motion.
    let m2 = model(&w, &BehaviourConfig::default());
    assert_eq!(m.fingerprint(), m2.fingerprint());
    let mut c1 = IdleCursor::new(&m, 3, Personality::default());
    let mut c2 = c1.clone();
    for i in 0..600 {
        assert_eq!(
            c1.advance(&m, DT),
            c2.advance(if i % 2 == 0 { &m } else { &m2 }, DT)
        );
    }
    assert_eq!(c2.stats().rebinds, 0);
}

#[test]
fn realism_bars_hold_on_the_synthetic_office() {
    let w = office();
    let m = model(&w, &BehaviourConfig::default());
    let r = evaluate_idle(&m, 16, 10.0, 1, None);
    assert!(r.steps_pass(), "{r}");
    assert!(r.shares_pass(), "{r}");
    assert!(r.repetition_pass(), "{r}");
    assert_eq!(r.unreachable_targets, 0);
    // Shares: the target is P of the labels.
    let p = w.labels.probabilities();
    for (c, s) in r.categories.iter().enumerate() {
        assert!((s.target_share - p[c]).abs() < 1e-12);
    }
    // Peak speed bar really binds: a slow cap gives smaller steps, still under it.
    let mut slow = BehaviourConfig::default();
    slow.shift.peak_speed_rad_per_sec = 0.8;
    let r2 = evaluate_idle(&model(&w, &slow), 4, 3.0, 1, None);
    assert!(
        r2.steps_pass() && r2.max_pose_step.unwrap() < r.max_pose_step.unwrap(),
        "{r2}"
    );
}

#[test]
fn shifts_are_eased_monotone_and_never_overshoot_on_a_chain() {
    // A 1-D chain of yaw values: every path is monotone, so any overshoot or reversal inside
    // one shift is a bug.
    let n = 120;
    let params = vec![PoseParam::from_name("yaw_deg")];
    let poses: Vec<f64> = (0..n).map(|i| -170.0 + i as f64 * 2.5).collect();
    let edges: Vec<_> = (0..n as u32 - 1)
        .map(|i| (i, i + 1, 2.5f32.to_radians()))
        .collect();
    let g = Graph::from_edges(n, &edges).unwrap();
    let cats: Vec<u16> = (0..n).map(|i| (i * 3 / n) as u16).collect();
    let labels = Labels::from_assignment(vec!["a".into(), "b".into(), "c".into()], cats).unwrap();
    let mut cfg = BehaviourConfig::default();
    cfg.micro.enabled = false;
    let m = IdleModel::new(&g, &params, Some(&poses), &labels, &cfg).unwrap();
    let s = run(&m, 5, 20_000);
    let yaw: Vec<f64> = s.iter().map(|x| x.pose.unwrap().as_slice()[0]).collect();
    let mut i = 1;
    let mut shifts = 0;
    while i < s.len() {
        if s[i].phase != Phase::Shifting {
            i += 1;
            continue;
        }
        let start = i - 1; // last dwelling frame
        let mut end = i;
        while end < s.len() && s[end].phase == Phase::Shifting {
            end += 1;
        }
        if end == s.len() {
            break;
        }
        let seg = &yaw[start..=end];
        let (a, b) = (seg[0], *seg.last().unwrap());
        let (lo, hi) = (a.min(b), a.max(b));
        assert!(
            seg.iter().all(|&y| y >= lo - 1e-9 && y <= hi + 1e-9),
            "overshoot {seg:?}"
        );
        let d: Vec<f64> = seg.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(d.iter().all(|&x| x * (b - a) >= -1e-12), "reversal {seg:?}");
        let peak = d.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        if d.len() >= 12 && peak > 0.0 {
            assert!(
                d[0].abs() < 0.3 * peak && d[d.len() - 1].abs() < 0.3 * peak,
                "not eased {d:?}"
            );
            shifts += 1;
        }
        i = end;
    }
    assert!(shifts > 20, "{shifts} shifts checked");
    // Longer shifts take longer (main sequence).
    let mut c = IdleCursor::new(&m, 1, Personality::default());
    let mut durations: Vec<(f64, usize)> = Vec::new();
    let (mut t0, mut y0, mut shifting) = (0usize, 0.0, false);
    for f in 0..40_000 {
        let x = c.advance(&m, DT);
        let y = x.pose.unwrap().as_slice()[0];
        match (shifting, x.phase == Phase::Shifting) {
            (false, true) => (t0, shifting) = (f, true),
            (true, false) => {
                durations.push(((y - y0).abs(), f - t0));
                shifting = false;
            }
            _ => {}
        }
        if !shifting {
            y0 = y;
        }
    }
    let small: Vec<usize> = durations
        .iter()
        .filter(|d| d.0 < 30.0)
        .map(|d| d.1)
        .collect();
    let big: Vec<usize> = durations
        .iter()
        .filter(|d| d.0 > 120.0)
        .map(|d| d.1)
        .collect();
    let mean = |v: &[usize]| v.iter().sum::<usize>() as f64 / v.len().max(1) as f64;
    assert!(!small.is_empty() && !big.is_empty() && mean(&big) > 1.5 * mean(&small));
}

#[test]
fn yaw_interpolates_the_short_way_round() {
    // A ring of yaw values around the full circle.
    let n = 72;
    let params = vec![PoseParam::from_name("yaw_deg")];
    let poses: Vec<f64> = (0..n).map(|i| i as f64 * 5.0).collect(); // 0..355, stored unwrapped
    let edges: Vec<_> = (0..n as u32)
        .map(|i| (i, (i + 1) % n as u32, 5f32.to_radians()))
        .collect();
    let g = Graph::from_edges(n, &edges).unwrap();
    let cats: Vec<u16> = (0..n).map(|i| (i / 18) as u16).collect();
    let labels = Labels::from_assignment((0..4).map(|c| format!("q{c}")).collect(), cats).unwrap();
    let m = IdleModel::new(
        &g,
        &params,
        Some(&poses),
        &labels,
        &BehaviourConfig::default(),
    )
    .unwrap();
    let s = run(&m, 2, 30_000);
    let bar = m.config().shift.peak_speed_rad_per_sec * DT;
    let mut crossed = 0;
    for w in s.windows(2) {
        let (a, b) = (
            w[0].pose.unwrap().as_slice()[0],
            w[1].pose.unwrap().as_slice()[0],
        );
        assert!((-180.0..180.0).contains(&b), "{b}");
        assert!(
            pose_distance(&params, &[a], &[b]) <= bar * (1.0 + 1e-9),
            "{a} -> {b}"
        );
        crossed += ((a - b).abs() > 180.0) as usize;
        // The pose lies on the 5 degree edge between its waypoints, the nearer of which is
        // shown: within 2.5 degrees of the shown node's yaw (the long way round would put it
        // up to 180 degrees away).
        let node_yaw = m.pose(w[1].node).unwrap()[0];
        assert!(
            params[0].delta(node_yaw, b).abs() <= 2.5 + 1e-9,
            "{b} vs node {node_yaw}"
        );
    }
    assert!(
        crossed > 0,
        "the run never crossed +-180, the test proves nothing"
    );
}

#[test]
fn unreachable_targets_are_skipped_and_counted() {
    let w = grid(-60.0, 60.0, 4.0, 0.0, Some(0.0));
    assert_eq!(w.graph.components(None).count(), 2);
    let m = model(&w, &BehaviourConfig::default());
    let r = evaluate_idle(&m, 4, 5.0, 3, None);
    assert!(r.unreachable_targets > 0 && r.shifts > 100, "{r}");
    assert!(r.steps_pass(), "{r}");
    // Every dwell happens on a node of the dwell's category.
    let s = run(&m, 11, 10_000);
    for x in s
        .iter()
        .filter(|x| x.phase == Phase::Dwelling && !x.looking_at)
    {
        assert_eq!(m.category_of(x.node), x.category as usize);
    }
}

#[test]
fn markov_learned_from_a_sequence_equals_counted_transitions() {
    let seq = [0usize, 1, 0, 0, 2, 0, 1, 1, 0, 2];
    let m = learn_transitions(4, &seq, 0.0);
    // Counts: from 0: ->1 x2, ->0 x1, ->2 x2 (5); from 1: ->0 x2, ->1 x1; from 2: ->0 x1.
    assert_eq!(m[0], vec![1.0 / 5.0, 2.0 / 5.0, 2.0 / 5.0, 0.0]);
    assert_eq!(m[1], vec![2.0 / 3.0, 1.0 / 3.0, 0.0, 0.0]);
    assert_eq!(m[2], vec![1.0, 0.0, 0.0, 0.0]);
    // Category 3 never occurs: its row is the visit frequencies.
    assert_eq!(m[3], vec![0.5, 0.3, 0.2, 0.0]);
    let s = learn_transitions(3, &[0, 1, 0], 1.0);
    assert_eq!(s[0], vec![1.0 / 3.0, 2.0 / 3.0, 0.0]);

    // Through the config: target shares = stationary distribution x mean dwell.
    let w = office();
    let names = [
        "screen", "keyboard", "screen", "mouse", "screen", "wall", "screen", "keyboard", "space",
        "screen",
    ];
    let cfg = BehaviourConfig {
        sequence: SequenceModel::Observed {
            sequence: names.map(String::from).to_vec(),
            smoothing: 0.0,
        },
        ..BehaviourConfig::default()
    };
    let model = model(&w, &cfg);
    let idx: Vec<usize> = names
        .iter()
        .map(|n| w.labels.category_index(n).unwrap())
        .collect();
    let t = learn_transitions(5, &idx, 0.0);
    let mu = stationary(&t, &[0.2; 5]);
    let d = model.mean_dwell_secs();
    let tot: f64 = (0..5).map(|c| mu[c] * d[c]).sum();
    for c in 0..5 {
        assert!((model.target_shares()[c] - mu[c] * d[c] / tot).abs() < 1e-9);
    }
    let r = evaluate_idle(&model, 16, 10.0, 4, None);
    assert!(r.shares_pass(), "{r}");
    // The sequence follows the chain: keyboard is never followed by mouse.
    let s = run(&model, 1, 30_000);
    let mut cats: Vec<u16> = s
        .iter()
        .filter(|x| x.phase == Phase::Dwelling)
        .map(|x| x.category)
        .collect();
    cats.dedup();
    let (kb, mouse) = (1u16, 2u16);
    assert!(cats.windows(2).all(|w| !(w[0] == kb && w[1] == mouse)));
}

#[test]
fn look_at_turns_holds_and_resumes() {
    let w = office();
    let m = model(&w, &BehaviourConfig::default());
    let mut c = IdleCursor::new(&m, 21, Personality::default());
    for _ in 0..137 {
        c.advance(&m, DT);
    }
    let target = [-45.0, 10.0];
    let want = m.nearest_node(&target).unwrap();
    assert_eq!(
        c.look_at_pose(&m, &target, 2.0).unwrap(),
        LookAt::Started { node: want }
    );
    let bar = m.config().shift.peak_speed_rad_per_sec * DT;
    let mut prev = c.advance(&m, 0.0).pose.unwrap();
    let (mut held, mut resumed) = (0, false);
    for _ in 0..600 {
        let s = c.advance(&m, DT);
        let p = s.pose.unwrap();
        assert!(pose_distance(&w.params, prev.as_slice(), p.as_slice()) <= bar * (1.0 + 1e-9));
        prev = p;
        if s.looking_at && s.phase == Phase::Dwelling {
            held += 1;
            assert_eq!(
                w.labels.category(s.node as usize),
                w.labels.category(want as usize)
            );
            assert_eq!(s.category as usize, w.labels.category(want as usize));
        }
        if held > 0 && !s.looking_at {
            resumed = true;
        }
    }
    assert!(
        (100..=140).contains(&held),
        "held {held} frames for a 2 s hold"
    );
    assert!(resumed);
    assert!(matches!(
        c.look_at_pose(&m, &[1.0], 1.0),
        Err(IdleError::PoseLength { .. })
    ));
    assert!(matches!(
        c.look_at_pose(&m, &[f64::NAN, 0.0], 1.0),
        Err(IdleError::BadLookAt { .. })
    ));
    assert!(matches!(
        c.look_at_pose(&m, &[0.0, 0.0], -1.0),
        Err(IdleError::BadHold { .. })
    ));
    // Unreachable look-at on a two-component world is counted, not a panic.
    let w2 = grid(-60.0, 60.0, 4.0, 0.0, Some(0.0));
    let m2 = model(&w2, &BehaviourConfig::default());
    let mut c2 = IdleCursor::new(&m2, 1, Personality::default());
    c2.advance(&m2, DT);
    let here = c2.advance(&m2, 0.0).pose.unwrap().as_slice()[0];
    let other = if here < 0.0 {
        [40.0, 0.0]
    } else {
        [-40.0, 0.0]
    };
    assert!(matches!(
        c2.look_at_pose(&m2, &other, 1.0).unwrap(),
        LookAt::Unreachable { .. }
    ));
}

#[test]
fn rebind_to_another_roadmap_continues_without_a_jump() {
    let a = office();
    let b = grid(-60.0, 60.0, 2.5, 1.0, None); // finer, shifted: a different roadmap
    let (ma, mb) = (
        model(&a, &BehaviourConfig::default()),
        model(&b, &BehaviourConfig::default()),
    );
    assert_ne!(ma.fingerprint(), mb.fingerprint());
    let mut c = IdleCursor::new(&ma, 4, Personality::default());
    for _ in 0..100 {
        c.advance(&ma, DT);
    }
    let before = c.advance(&ma, DT).pose.unwrap();
    let bar = ma.config().shift.peak_speed_rad_per_sec * DT;
    let mut prev = before;
    for _ in 0..1200 {
        let s = c.advance(&mb, DT); // hot reload: passing the new model rebinds
        assert!((s.node as usize) < mb.node_count());
        let p = s.pose.unwrap();
        assert!(pose_distance(&a.params, prev.as_slice(), p.as_slice()) <= bar * (1.0 + 1e-9));
        prev = p;
    }
    assert_eq!(c.stats().rebinds, 1);
}

#[test]
fn any_dt_is_safe() {
    let w = office();
    let m = model(&w, &BehaviourConfig::default());
    let mut c = IdleCursor::new(&m, 9, Personality::default());
    let s0 = c.advance(&m, 0.0);
    assert_eq!(c.advance(&m, 0.0), s0);
    assert_eq!(c.advance(&m, f64::NAN), s0);
    assert_eq!(c.advance(&m, -5.0), s0);
    let s = c.advance(&m, 1e12);
    assert!((s.node as usize) < m.node_count());
    assert!(c.stats().skipped_advances == 1);
    for dt in [1e-9, 0.5, 3.0, 17.0, DT] {
        let s = c.advance(&m, dt);
        assert!(s.pose.unwrap().as_slice().iter().all(|x| x.is_finite()));
    }
}

#[test]
fn a_still_head_is_never_frozen() {
    let w = office();
    let mut cfg = BehaviourConfig::default();
    for d in cfg.dwell.values_mut() {
        d.mean_secs = 8.0; // long dwells
    }
    let m = model(&w, &cfg);
    let s = run(&m, 6, 36_000);
    let mut longest = 0;
    let mut run_len = 0;
    for x in s.windows(2) {
        run_len = if x[0].pose == x[1].pose {
            run_len + 1
        } else {
            0
        };
        longest = longest.max(run_len);
    }
    assert!(longest < 5 * 60, "pose frozen for {longest} frames");
}

#[test]
fn config_round_trips_and_errors_name_the_field() {
    let c = BehaviourConfig::default();
    assert_eq!(
        BehaviourConfig::from_ron_str(&c.to_ron_string()).unwrap(),
        c
    );
    let e = BehaviourConfig::from_ron_str("(shift: (base_secs: -1.0))").unwrap_err();
    assert!(
        matches!(&e, IdleError::ConfigValue { field, .. } if field == "shift.base_secs"),
        "{e}"
    );
    let e = BehaviourConfig::from_ron_str("(\n  shiftt: ())").unwrap_err();
    assert!(matches!(&e, IdleError::ConfigSyntax { line: 2, .. }), "{e}");
    assert!(e.to_string().contains("shiftt"), "{e}");
    let c = BehaviourConfig::from_ron_str(
        "(sequence: Markov(transitions: {\"screen\": {\"keyboard\": 1.0}, \"keyboard\": {\"screen\": 1.0}}),
          pair_speed: [(from: \"screen\", to: \"keyboard\", speed_scale: 2.0)])",
    )
    .unwrap();
    let w = office();
    let m = model(&w, &c);
    let shares = m.target_shares();
    let d = m.mean_dwell_secs();
    assert!((shares[0] - d[0] / (d[0] + d[1])).abs() < 1e-9);
    let mut bad = c.clone();
    bad.pair_speed[0].to = "desk".into();
    let e = IdleModel::new(&w.graph, &w.params, Some(&w.poses), &w.labels, &bad).unwrap_err();
    assert!(
        matches!(&e, IdleError::UnknownCategory { name, .. } if name == "desk"),
        "{e}"
    );
    let dead = BehaviourConfig {
        sequence: SequenceModel::Markov {
            transitions: [("screen".to_string(), [("keyboard".to_string(), 1.0)].into())].into(),
        },
        ..BehaviourConfig::default()
    };
    let e = IdleModel::new(&w.graph, &w.params, Some(&w.poses), &w.labels, &dead).unwrap_err();
    assert!(
        matches!(&e, IdleError::DeadEndCategory { category } if category == "keyboard"),
        "{e}"
    );
    let e = IdleModel::new(
        &w.graph,
        &w.params,
        Some(&w.poses[1..]),
        &w.labels,
        &BehaviourConfig::default(),
    )
    .unwrap_err();
    assert!(matches!(e, IdleError::PoseCount { .. }));
}

#[test]
fn flip_book_sets_without_poses_play_too() {
    let w = office();
    // Pose columns without pose values: flip-book only, no pose output.
    let m = IdleModel::new(
        &w.graph,
        &w.params,
        None,
        &w.labels,
        &BehaviourConfig::default(),
    )
    .unwrap();
    let s = run(&m, 1, 6000);
    assert!(s.iter().all(|x| x.pose.is_none()));
    let cap = m.config().shift.peak_hops_per_sec * DT;
    let mut hops_ok = true;
    for x in s.windows(2) {
        if x[0].node != x[1].node {
            hops_ok &= w.graph.edge_weight(x[0].node, x[1].node).is_some() || cap >= 1.0;
        }
    }
    assert!(hops_ok, "a frame jumped across non-adjacent images");
    let mut visited: Vec<NodeId> = s.iter().map(|x| x.node).collect();
    visited.sort_unstable();
    visited.dedup();
    assert!(visited.len() > 50);
}

#[test]
fn model_and_cursor_are_shareable_and_small() {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<IdleModel>();
    send_sync::<IdleCursor>();
    let bytes = std::hint::black_box(IdleCursor::STATE_BYTES);
    assert_eq!(bytes, std::mem::size_of::<IdleCursor>());
    assert!(bytes <= 384, "{bytes}");
}

/// Look-at targets find their node through the model's pose index: the same node as the
/// plain scan over every pose (smallest distance, smallest id on ties), also for targets
/// beyond the grid, across the +-180 yaw seam and exactly between grid nodes.
#[test]
fn nearest_node_equals_the_scan() {
    use rand::{Rng, SeedableRng};
    use visual_roadmap::imageset::pose::nearest_pose;
    let w = office();
    let m = model(&w, &BehaviourConfig::default());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut targets: Vec<[f64; 2]> = (0..2000)
        .map(|_| {
            [
                rng.random_range(-400.0..400.0),
                rng.random_range(-100.0..100.0),
            ]
        })
        .collect();
    // Ties: half-way between grid nodes (3 degrees apart) and on the seam.
    targets.extend([
        [1.5, 0.0],
        [1.5, 1.5],
        [-1.5, -1.5],
        [180.0, 0.0],
        [-180.0, 0.0],
    ]);
    for t in targets {
        let want = nearest_pose(&w.params, &w.poses, &t).unwrap().0;
        assert_eq!(m.nearest_node(&t), Some(want), "target {t:?}");
    }
    assert_eq!(m.nearest_node(&[0.0]), None, "a pose of the wrong length");
}

/// One avatar has no other to correlate with: the report says the between-avatar bar is not
/// measured instead of printing a correlation of 0 as a pass; two avatars measure it.
#[test]
fn one_avatar_does_not_pass_the_correlation_bar_by_default() {
    let w = office();
    let m = model(&w, &BehaviourConfig::default());
    let one = evaluate_idle(&m, 1, 0.5, 3, None).to_string();
    assert!(
        one.contains("not measured (needs 2 or more avatars)"),
        "{one}"
    );
    assert!(!one.contains("between avatars (pooled)"), "{one}");
    let two = evaluate_idle(&m, 2, 0.5, 3, None).to_string();
    assert!(
        two.contains("|corr| between avatars (pooled), yaw_deg"),
        "{two}"
    );
    assert!(!two.contains("not measured"), "{two}");
}

/// Two nodes at yaw 160 and -160 joined by one edge, yaw limited to -165..165 (`wraps`
/// false) or wrapping; the idle cursor shifts between them (two categories).
fn limit_pair(wraps: bool) -> (IdleModel, Vec<PoseParam>) {
    let mut p = PoseParam::from_name("yaw_deg");
    p.wraps = wraps;
    p.limits = (!wraps).then_some([-165.0, 165.0]);
    let params = vec![p];
    let poses = vec![160.0, -160.0];
    let w = params[0].delta(160.0, -160.0).abs().to_radians() as f32;
    let g = Graph::from_edges(2, &[(0, 1, w)]).unwrap();
    let labels = Labels::from_assignment(vec!["a".into(), "b".into()], vec![0, 1]).unwrap();
    let mut cfg = BehaviourConfig::default();
    cfg.micro.enabled = false;
    let m = IdleModel::new(&g, &params, Some(&poses), &labels, &cfg).unwrap();
    (m, params)
}

#[test]
fn a_limited_yaw_moves_through_zero_never_through_its_limit() {
    let (m, _) = limit_pair(false);
    let s = run(&m, 3, 20_000);
    let bar = m.config().shift.peak_speed_rad_per_sec * DT;
    let mut through_zero = 0;
    for w in s.windows(2) {
        let (a, b) = (
            w[0].pose.unwrap().as_slice()[0],
            w[1].pose.unwrap().as_slice()[0],
        );
        // Every frame within the poses' range (inside the limits), small straight steps.
        assert!((-160.0 - 1e-9..=160.0 + 1e-9).contains(&b), "frame at {b}");
        assert!(
            (b - a).abs().to_radians() <= bar * (1.0 + 1e-9),
            "{a} -> {b}"
        );
        through_zero += (a.signum() != b.signum() && a.abs() < 90.0) as usize;
    }
    assert!(through_zero > 0, "the cursor never moved between the nodes");
}

#[test]
fn a_wrapping_yaw_still_takes_the_short_way_through_180() {
    let (m, params) = limit_pair(true);
    let s = run(&m, 3, 20_000);
    let bar = m.config().shift.peak_speed_rad_per_sec * DT;
    let mut crossed = 0;
    for w in s.windows(2) {
        let (a, b) = (
            w[0].pose.unwrap().as_slice()[0],
            w[1].pose.unwrap().as_slice()[0],
        );
        // Never nearer 0 than the nodes: the 40 degree way round through 180.
        assert!(b.abs() >= 160.0 - 1e-9, "frame at {b}");
        assert!(
            params[0].delta(a, b).abs().to_radians() <= bar * (1.0 + 1e-9),
            "{a} -> {b}"
        );
        crossed += ((a - b).abs() > 180.0) as usize;
    }
    assert!(crossed > 0, "the cursor never crossed 180");
}
