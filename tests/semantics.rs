//! Semantics: k-nearest-exemplar labels against a brute-force oracle, tie rule, errors,
//! probabilities, truth accuracy, CSV export and serde.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use visual_roadmap::kernels::Metric;
use visual_roadmap::semantics::{Labels, SemanticsError, TruthLabels, learn_labels};

struct Points(Vec<[f32; 2]>);
impl Metric for Points {
    fn len(&self) -> usize {
        self.0.len()
    }
    fn distance(&self, i: usize, j: usize) -> f32 {
        let (a, b) = (self.0[i], self.0[j]);
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
    }
}

/// Oracle: full sort of all exemplars, BTreeMap tallies, ties by summed distance then order.
fn oracle(m: &Points, ex: &[(String, Vec<usize>)], k: usize) -> Vec<(usize, f32)> {
    let mut all: Vec<(usize, usize)> = Vec::new();
    for (c, (_, nodes)) in ex.iter().enumerate() {
        for &e in nodes {
            all.push((e, c));
        }
    }
    (0..m.len())
        .map(|i| {
            if let Some(&(_, c)) = all.iter().find(|(e, _)| *e == i) {
                return (c, 1.0);
            }
            let mut d: Vec<(f32, usize, usize)> =
                all.iter().map(|&(e, c)| (m.distance(i, e), e, c)).collect();
            d.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let kk = k.min(d.len());
            let mut t: BTreeMap<usize, (usize, f64)> = BTreeMap::new();
            for &(dist, _, c) in &d[..kk] {
                let e = t.entry(c).or_insert((0, 0.0));
                e.0 += 1;
                e.1 += dist as f64;
            }
            let best = t
                .iter()
                .max_by(|a, b| {
                    a.1.0
                        .cmp(&b.1.0)
                        .then(b.1.1.total_cmp(&a.1.1))
                        .then(b.0.cmp(a.0))
                })
                .unwrap();
            (*best.0, best.1.0 as f32 / kk as f32)
        })
        .collect()
}

#[test]
fn labels_match_brute_force_oracle_on_random_sets() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for round in 0..40 {
        let n = rng.random_range(5..300);
        // Integer coordinates make distance ties common, exercising the tie rule.
        let pts: Vec<[f32; 2]> = (0..n)
            .map(|_| {
                [
                    rng.random_range(0..12) as f32,
                    rng.random_range(0..12) as f32,
                ]
            })
            .collect();
        let m = Points(pts);
        let cats = rng.random_range(1..6).min(n);
        let mut pool: Vec<usize> = (0..n).collect();
        let mut ex = Vec::new();
        for c in 0..cats {
            let take = rng.random_range(1..5).min(pool.len() - (cats - c - 1));
            let nodes: Vec<usize> = (0..take)
                .map(|_| pool.swap_remove(rng.random_range(0..pool.len())))
                .collect();
            ex.push((format!("cat{c}"), nodes));
        }
        let k = rng.random_range(1..9);
        let got = learn_labels(&m, &ex, k).unwrap();
        let want = oracle(&m, &ex, k);
        for (i, w) in want.iter().enumerate() {
            assert_eq!(
                (got.category(i), got.confidence(i)),
                *w,
                "round {round} node {i}"
            );
        }
        let p = got.probabilities();
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        for (c, &pc) in p.iter().enumerate() {
            let count = (0..n).filter(|&i| want[i].0 == c).count();
            assert_eq!(pc, count as f64 / n as f64);
        }
    }
}

#[test]
fn two_clusters_are_labelled_exactly_and_ties_follow_the_documented_rule() {
    // Cluster A around x = 0, cluster B around x = 100.
    let pts: Vec<[f32; 2]> = (0..20)
        .map(|i| [if i < 10 { i as f32 } else { 100.0 + i as f32 }, 0.0])
        .collect();
    let m = Points(pts);
    let ex = vec![
        ("a".to_string(), vec![0, 1]),
        ("b".to_string(), vec![18, 19]),
    ];
    let l = learn_labels(&m, &ex, 3).unwrap();
    for i in 0..20 {
        assert_eq!(l.category_name(i), if i < 10 { "a" } else { "b" });
    }
    assert_eq!(l.confidence(5), 2.0 / 3.0);
    assert!(l.is_exemplar(0) && !l.is_exemplar(5));
    let truth = TruthLabels {
        per_node: (0..20)
            .map(|i| Some(if i < 10 { "a" } else { "b" }.to_string()))
            .collect(),
    };
    let acc = l.accuracy_against(&truth).unwrap();
    assert_eq!(
        (acc.accuracy, acc.non_exemplar_accuracy, acc.compared),
        (1.0, 1.0, 20)
    );
    assert_eq!(acc.truth_probabilities, vec![0.5, 0.5]);
    let mut wrong = truth.clone();
    wrong.per_node[5] = Some("b".to_string());
    wrong.per_node[6] = None;
    let acc = l.accuracy_against(&wrong).unwrap();
    assert_eq!((acc.accuracy, acc.compared), (18.0 / 19.0, 19));

    // Tie: a point at 5 with exemplars at 4 (a) and 6 (b), k = 2: one vote each, equal
    // summed distance -> the category listed first.
    let m = Points(vec![[4.0, 0.0], [5.0, 0.0], [6.0, 0.0], [5.5, 0.0]]);
    let ex = vec![("a".to_string(), vec![0]), ("b".to_string(), vec![2])];
    let l = learn_labels(&m, &ex, 2).unwrap();
    assert_eq!(l.category_name(1), "a");
    // Equal votes, b nearer in sum -> b.
    assert_eq!(l.category_name(3), "b");
    let ex = vec![("b".to_string(), vec![2]), ("a".to_string(), vec![0])];
    assert_eq!(learn_labels(&m, &ex, 2).unwrap().category_name(1), "b");
}

#[test]
fn bad_exemplars_are_errors_naming_the_entry() {
    let m = Points(vec![[0.0, 0.0]; 5]);
    let e = |v: Vec<(&str, Vec<usize>)>| {
        v.into_iter()
            .map(|(s, n)| (s.to_string(), n))
            .collect::<Vec<_>>()
    };
    let err = learn_labels(&m, &e(vec![("a", vec![0]), ("b", vec![])]), 1).unwrap_err();
    assert!(
        matches!(&err, SemanticsError::EmptyCategory { category } if category == "b"),
        "{err}"
    );
    let err = learn_labels(&m, &e(vec![("a", vec![0, 3]), ("b", vec![3])]), 1).unwrap_err();
    assert!(
        matches!(&err, SemanticsError::NodeInTwoCategories { node: 3, first, second }
        if first == "a" && second == "b")
    );
    assert!(err.to_string().contains("image 3"), "{err}");
    let err = learn_labels(&m, &e(vec![("a", vec![7])]), 1).unwrap_err();
    assert!(matches!(
        err,
        SemanticsError::NodeOutOfRange { node: 7, n: 5, .. }
    ));
    assert!(matches!(
        learn_labels(&m, &e(vec![("a", vec![0])]), 0),
        Err(SemanticsError::ZeroK)
    ));
    assert!(matches!(
        learn_labels(&m, &e(vec![]), 1),
        Err(SemanticsError::NoCategories)
    ));
    assert!(matches!(
        learn_labels(&m, &e(vec![("a", vec![0]), ("a", vec![1])]), 1),
        Err(SemanticsError::DuplicateCategory { .. })
    ));
    assert!(matches!(
        learn_labels(&m, &e(vec![("a", vec![1, 1])]), 1),
        Err(SemanticsError::DuplicateExemplar { node: 1, .. })
    ));
}

#[test]
fn csv_table_and_serde_round_trip() {
    let m = Points(vec![[0.0, 0.0], [1.0, 0.0], [9.0, 0.0], [10.0, 0.0]]);
    let ex = vec![
        ("screen".to_string(), vec![0]),
        ("desk".to_string(), vec![3]),
    ];
    let l = learn_labels(&m, &ex, 2).unwrap();
    let names: Vec<String> = (0..4).map(|i| format!("{i:04}.png")).collect();
    let mut out = Vec::new();
    l.write_csv(&names, &mut out).unwrap();
    assert_eq!(
        String::from_utf8(out).unwrap(),
        "image,category,confidence\n0000.png,screen,1.0000\n0001.png,screen,0.5000\n\
         0002.png,desk,0.5000\n0003.png,desk,1.0000\n"
    );
    assert!(matches!(
        l.write_csv(&names[..2], Vec::new()),
        Err(SemanticsError::NameCount { names: 2, n: 4 })
    ));
    let table = l.probability_table();
    assert!(
        table.contains("screen") && table.contains("0.454308") && table.contains("0.500000"),
        "{table}"
    );
    let text = ron::to_string(&l).unwrap();
    let back: Labels = ron::from_str(&text).unwrap();
    assert_eq!(back, l);
    back.validate().unwrap();
    assert!(matches!(
        Labels::from_assignment(vec!["a".into()], vec![0, 1]),
        Err(SemanticsError::Inconsistent { .. })
    ));
}
