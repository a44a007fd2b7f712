//! Bounded max-heaps of `(distance, index)` keys, one per row, in flat arrays.

/// Packs `(d, j)` into a `u64` whose integer order is `(d.total_cmp, j)`.
#[inline]
pub(crate) fn key(d: f32, j: u32) -> u64 {
    let b = d.to_bits();
    let ord = if b >> 31 == 1 { !b } else { b | 0x8000_0000 };
    ((ord as u64) << 32) | j as u64
}

/// Inverse of [`key`].
#[inline]
pub(crate) fn unkey(k: u64) -> (f32, u32) {
    let ord = (k >> 32) as u32;
    let b = if ord >> 31 == 1 {
        ord & 0x7fff_ffff
    } else {
        !ord
    };
    (f32::from_bits(b), k as u32)
}

/// `n` heaps of capacity `k`; each keeps the `k` smallest keys offered.
pub(crate) struct TopK {
    k: usize,
    len: Vec<u32>,
    heap: Vec<u64>,
}

impl TopK {
    pub(crate) fn new(n: usize, k: usize) -> TopK {
        TopK {
            k,
            len: vec![0; n],
            heap: vec![u64::MAX; n * k],
        }
    }

    /// The key a new one must beat to enter row `i` (`u64::MAX` while not full).
    #[inline]
    pub(crate) fn bound(&self, i: usize) -> u64 {
        if self.len[i] as usize == self.k {
            self.heap[i * self.k]
        } else {
            u64::MAX
        }
    }

    /// Offers `key` to row `i`.
    #[inline]
    pub(crate) fn push(&mut self, i: usize, key: u64) {
        let k = self.k;
        let h = &mut self.heap[i * k..(i + 1) * k];
        let len = self.len[i] as usize;
        if len < k {
            // Sift up.
            let mut c = len;
            h[c] = key;
            while c > 0 {
                let p = (c - 1) / 2;
                if h[p] >= h[c] {
                    break;
                }
                h.swap(p, c);
                c = p;
            }
            self.len[i] += 1;
        } else if key < h[0] {
            // Replace the root and sift down.
            h[0] = key;
            let mut p = 0;
            loop {
                let l = 2 * p + 1;
                if l >= k {
                    break;
                }
                let r = l + 1;
                let c = if r < k && h[r] > h[l] { r } else { l };
                if h[p] >= h[c] {
                    break;
                }
                h.swap(p, c);
                p = c;
            }
        }
    }

    /// Row `i`'s keys (heap order).
    pub(crate) fn row(&self, i: usize) -> &[u64] {
        &self.heap[i * self.k..i * self.k + self.len[i] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_order_is_distance_then_index_and_round_trips() {
        let vals = [
            0.0f32,
            -0.0,
            1e-30,
            0.5,
            1.0,
            1.0000001,
            3e38,
            f32::INFINITY,
        ];
        for &a in &vals {
            for &b in &vals {
                for (i, j) in [(0u32, 1u32), (7, 3), (5, 5)] {
                    let want = a.total_cmp(&b).then(i.cmp(&j));
                    assert_eq!(key(a, i).cmp(&key(b, j)), want, "{a} {i} vs {b} {j}");
                }
            }
            let (d, j) = unkey(key(a, 42));
            assert_eq!((d.to_bits(), j), (a.to_bits(), 42));
        }
    }

    #[test]
    fn heap_keeps_the_k_smallest() {
        let mut t = TopK::new(2, 3);
        let offered = [9u64, 4, 7, 1, 8, 2, 6, 3, 5, 0];
        for &x in &offered {
            t.push(1, x);
        }
        let mut r = t.row(1).to_vec();
        r.sort();
        assert_eq!(r, vec![0, 1, 2]);
        assert_eq!(t.bound(1), 2);
        assert_eq!(t.row(0), &[] as &[u64]);
        assert_eq!(t.bound(0), u64::MAX);
    }
}
