//! Property tests of the run-length mask algebra against a dense bitmap oracle: encode /
//! decode round trips, the run invariants, union / intersection / difference / symmetric
//! difference, overlap and penetration counts, translation, and the node-mask byte format.

use proptest::prelude::*;
use visual_roadmap::collision::{NodeMasks, RleMask};

/// A `w x h` bitmap, row-major.
fn bitmap() -> impl Strategy<Value = (u32, u32, Vec<bool>)> {
    (1u32..=13, 1u32..=7).prop_flat_map(|(w, h)| {
        // Sparse, dense and half-filled images all occur.
        (0.0f64..=1.0).prop_flat_map(move |p| {
            proptest::collection::vec(proptest::bool::weighted(p), (w * h) as usize)
                .prop_map(move |bits| (w, h, bits))
        })
    })
}

/// Two bitmaps of the same size.
fn pair() -> impl Strategy<Value = (u32, u32, Vec<bool>, Vec<bool>)> {
    bitmap().prop_flat_map(|(w, h, a)| {
        proptest::collection::vec(any::<bool>(), (w * h) as usize)
            .prop_map(move |b| (w, h, a.clone(), b))
    })
}

/// The runs of a dense bitmap, computed directly.
fn oracle_runs(bits: &[bool]) -> Vec<(u32, u32)> {
    let mut runs = Vec::new();
    let mut i = 0;
    while i < bits.len() {
        if bits[i] {
            let s = i;
            while i < bits.len() && bits[i] {
                i += 1;
            }
            runs.push((s as u32, i as u32));
        } else {
            i += 1;
        }
    }
    runs
}

/// Sorted, disjoint, non-adjacent, non-empty and inside the image.
fn canonical(m: &RleMask) -> bool {
    let n = m.width() * m.height();
    m.runs().iter().all(|&(s, e)| s < e && e <= n) && m.runs().windows(2).all(|p| p[0].1 < p[1].0)
}

fn cases() -> ProptestConfig {
    ProptestConfig::with_cases(256)
}

proptest! {
    #![proptest_config(cases())]

    #[test]
    fn encode_decode_round_trips((w, h, bits) in bitmap()) {
        let m = RleMask::from_bits(w, h, &bits);
        prop_assert!(canonical(&m));
        prop_assert_eq!(m.runs(), &oracle_runs(&bits)[..]);
        prop_assert_eq!(m.to_bits(), bits.clone());
        prop_assert_eq!(m.count(), bits.iter().filter(|&&b| b).count() as u64);
        prop_assert_eq!(m.is_empty(), !bits.contains(&true));
        for y in 0..h {
            for x in 0..w {
                prop_assert_eq!(m.get(x, y), bits[(y * w + x) as usize]);
            }
        }
        let again = RleMask::from_runs(w, h, m.runs().to_vec()).unwrap();
        prop_assert_eq!(&again, &m);
        let gray = m.to_gray();
        prop_assert_eq!(RleMask::from_gray(&gray, 0), m);
    }

    #[test]
    fn from_runs_accepts_exactly_the_canonical_runs(
        w in 1u32..=9, h in 1u32..=5,
        raw in proptest::collection::vec((0u32..50, 0u32..50), 0..6),
    ) {
        let n = w * h;
        let ok = raw.iter().all(|&(s, e)| s < e && e <= n) && raw.windows(2).all(|p| p[0].1 < p[1].0);
        match RleMask::from_runs(w, h, raw.clone()) {
            Ok(m) => {
                prop_assert!(ok, "accepted {:?}", raw);
                prop_assert_eq!(m.runs(), &raw[..]);
            }
            Err(_) => prop_assert!(!ok, "refused canonical runs {:?}", raw),
        }
    }

    #[test]
    fn set_algebra_matches_the_dense_oracle((w, h, a, b) in pair()) {
        let (ma, mb) = (RleMask::from_bits(w, h, &a), RleMask::from_bits(w, h, &b));
        let dense = |f: fn(bool, bool) -> bool| -> Vec<bool> {
            a.iter().zip(&b).map(|(&x, &y)| f(x, y)).collect()
        };
        let ops: [(RleMask, Vec<bool>); 4] = [
            (ma.union(&mb), dense(|x, y| x || y)),
            (ma.intersection(&mb), dense(|x, y| x && y)),
            (ma.difference(&mb), dense(|x, y| x && !y)),
            (ma.symmetric_difference(&mb), dense(|x, y| x != y)),
        ];
        for (got, want) in &ops {
            prop_assert!(canonical(got), "{:?}", got);
            prop_assert_eq!(&got.to_bits(), want);
        }
        let shared = a.iter().zip(&b).filter(|&(&x, &y)| x && y).count() as u64;
        prop_assert_eq!(ma.penetration(&mb), shared);
        prop_assert_eq!(mb.penetration(&ma), shared);
        prop_assert_eq!(ma.overlaps(&mb), shared > 0);
        prop_assert_eq!(mb.overlaps(&ma), shared > 0);
        // |A u B| + |A n B| = |A| + |B|
        prop_assert_eq!(ops[0].0.count() + ops[1].0.count(), ma.count() + mb.count());
    }

    #[test]
    fn translation_matches_the_dense_oracle((w, h, bits) in bitmap(), dx in -15i64..=15, dy in -8i64..=8) {
        let m = RleMask::from_bits(w, h, &bits).translated(dx, dy);
        prop_assert!(canonical(&m), "{:?}", m);
        let (wi, hi) = (i64::from(w), i64::from(h));
        let want: Vec<bool> = (0..hi)
            .flat_map(|y| (0..wi).map(move |x| (x, y)))
            .map(|(x, y)| {
                let (sx, sy) = (x - dx, y - dy);
                (0..wi).contains(&sx) && (0..hi).contains(&sy) && bits[(sy * wi + sx) as usize]
            })
            .collect();
        prop_assert_eq!(m.to_bits(), want);
    }

    #[test]
    fn node_mask_bytes_round_trip(
        sizes in proptest::collection::vec((1u32..=9, 1u32..=6), 1..=3),
        nodes in 0usize..=5,
        seed in any::<u64>(),
    ) {
        // Deterministic pseudo-random bits per (node, view) from the seed.
        let mut state = seed | 1;
        let mut next = move || { state ^= state << 13; state ^= state >> 7; state ^= state << 17; state };
        let per_node: Vec<Vec<RleMask>> = (0..nodes)
            .map(|_| {
                sizes
                    .iter()
                    .map(|&(w, h)| {
                        let bits: Vec<bool> = (0..w * h).map(|_| next() % 3 == 0).collect();
                        RleMask::from_bits(w, h, &bits)
                    })
                    .collect()
            })
            .collect();
        let masks = NodeMasks::new(sizes.clone(), per_node.clone()).unwrap();
        let bytes = masks.to_bytes();
        let back = NodeMasks::from_bytes(&bytes).unwrap();
        prop_assert_eq!(&back, &masks);
        prop_assert_eq!(back.to_bytes(), bytes.clone());
        for (u, list) in per_node.iter().enumerate() {
            prop_assert_eq!(back.node(u as _), &list[..]);
        }
        // Every strict prefix is refused, never a panic.
        for cut in 0..bytes.len() {
            prop_assert!(NodeMasks::from_bytes(&bytes[..cut]).is_err(), "prefix {} loads", cut);
        }
    }
}
