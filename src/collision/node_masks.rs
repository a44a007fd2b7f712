//! [`NodeMasks`]: the robot foreground of every roadmap node in every view, as RLE masks. This
//! is what the baked roadmap stores so that a game can test new obstacles at runtime without
//! the images.

use super::{CollisionError, RleMask};
use crate::graph::NodeId;
use serde::{Deserialize, Serialize};

/// Per node, per view, the robot's foreground [`RleMask`]. Views are in the roadmap's view
/// order; every mask of a view has that view's size.
///
/// Two encodings: serde (RON / JSON; the masks as run lists) and the compact
/// [`NodeMasks::to_bytes`] (runs delta-encoded as LEB128 varints, about 3 bytes per run),
/// measured in `docs/collision.md`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "RawNodeMasks")]
pub struct NodeMasks {
    sizes: Vec<(u32, u32)>,
    /// Node-major: node `u`'s view `v` is `masks[u * views + v]`.
    masks: Vec<RleMask>,
}

#[derive(Deserialize)]
struct RawNodeMasks {
    sizes: Vec<(u32, u32)>,
    masks: Vec<RleMask>,
}

impl TryFrom<RawNodeMasks> for NodeMasks {
    type Error = CollisionError;
    fn try_from(r: RawNodeMasks) -> Result<NodeMasks, CollisionError> {
        NodeMasks::from_flat(r.sizes, r.masks)
    }
}

const MAGIC: &[u8; 4] = b"VRNM";
const VERSION: u8 = 1;

impl NodeMasks {
    /// From per-node lists of per-view masks; `sizes` gives each view's `(width, height)`.
    ///
    /// # Errors
    /// [`CollisionError::NodeViewCount`] when a node has the wrong number of masks,
    /// [`CollisionError::ViewSize`] when a mask has the wrong size for its view.
    pub fn new(
        sizes: Vec<(u32, u32)>,
        per_node: Vec<Vec<RleMask>>,
    ) -> Result<NodeMasks, CollisionError> {
        let views = sizes.len();
        let mut masks = Vec::with_capacity(per_node.len() * views);
        for (node, list) in per_node.into_iter().enumerate() {
            if list.len() != views {
                return Err(CollisionError::NodeViewCount {
                    node,
                    expected: views,
                    got: list.len(),
                });
            }
            masks.extend(list);
        }
        NodeMasks::from_flat(sizes, masks)
    }

    /// From masks in node-major order (`masks[u * views + v]`).
    ///
    /// # Errors
    /// As [`NodeMasks::new`].
    pub fn from_flat(
        sizes: Vec<(u32, u32)>,
        masks: Vec<RleMask>,
    ) -> Result<NodeMasks, CollisionError> {
        let views = sizes.len();
        if let Some(&(width, height)) = sizes
            .iter()
            .find(|&&(w, h)| u64::from(w) * u64::from(h) > u64::from(u32::MAX))
        {
            return Err(CollisionError::MaskTooLarge { width, height });
        }
        if views == 0 {
            if !masks.is_empty() {
                return Err(CollisionError::NodeViewCount {
                    node: 0,
                    expected: 0,
                    got: masks.len(),
                });
            }
        } else if !masks.len().is_multiple_of(views) {
            let node = masks.len() / views;
            return Err(CollisionError::NodeViewCount {
                node,
                expected: views,
                got: masks.len() % views,
            });
        }
        for (k, m) in masks.iter().enumerate() {
            let view = k % views;
            let (want_w, want_h) = sizes[view];
            if (m.width(), m.height()) != (want_w, want_h) {
                return Err(CollisionError::ViewSize {
                    view,
                    want_w,
                    want_h,
                    got_w: m.width(),
                    got_h: m.height(),
                });
            }
        }
        Ok(NodeMasks { sizes, masks })
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        if self.sizes.is_empty() {
            0
        } else {
            self.masks.len() / self.sizes.len()
        }
    }

    /// Number of views.
    pub fn view_count(&self) -> usize {
        self.sizes.len()
    }

    /// `(width, height)` of each view.
    pub fn sizes(&self) -> &[(u32, u32)] {
        &self.sizes
    }

    /// The masks of node `u`, one per view.
    #[inline]
    pub fn node(&self, u: NodeId) -> &[RleMask] {
        let v = self.sizes.len();
        &self.masks[u as usize * v..(u as usize + 1) * v]
    }

    /// Node `u`'s mask in `view`.
    #[inline]
    pub fn get(&self, u: NodeId, view: usize) -> &RleMask {
        &self.masks[u as usize * self.sizes.len() + view]
    }

    /// Total number of runs over all masks (storage is about proportional to it).
    pub fn run_count(&self) -> usize {
        self.masks.iter().map(|m| m.runs().len()).sum()
    }

    /// The compact encoding: `"VRNM"`, version byte, then LEB128 varints: view count, each
    /// view's width and height, node count, and per mask its run count followed by, per run,
    /// the gap from the previous run's end (0 at the mask start) and the run length.
    ///
    /// # Complexity
    /// O(total runs) time; about 3 bytes per run for 100x100 robot masks.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(16 + self.run_count() * 3 + self.masks.len());
        out.extend_from_slice(MAGIC);
        out.push(VERSION);
        put_varint(&mut out, self.sizes.len() as u64);
        for &(w, h) in &self.sizes {
            put_varint(&mut out, u64::from(w));
            put_varint(&mut out, u64::from(h));
        }
        put_varint(&mut out, self.node_count() as u64);
        for m in &self.masks {
            put_varint(&mut out, m.runs().len() as u64);
            let mut prev = 0u32;
            for &(s, e) in m.runs() {
                put_varint(&mut out, u64::from(s - prev));
                put_varint(&mut out, u64::from(e - s));
                prev = e;
            }
        }
        out
    }

    /// Decodes [`NodeMasks::to_bytes`], checking every invariant.
    ///
    /// # Errors
    /// [`CollisionError::CorruptBytes`] (with the byte offset) on truncated or malformed data,
    /// or the errors of [`RleMask::from_runs`] / [`NodeMasks::from_flat`].
    pub fn from_bytes(bytes: &[u8]) -> Result<NodeMasks, CollisionError> {
        let corrupt = |offset, reason| CollisionError::CorruptBytes { offset, reason };
        if bytes.len() < 5 || &bytes[..4] != MAGIC {
            return Err(corrupt(0, "missing the \"VRNM\" header"));
        }
        if bytes[4] != VERSION {
            return Err(corrupt(4, "unknown version (this build reads version 1)"));
        }
        let mut r = Reader { bytes, pos: 5 };
        let views = r.small("view count")?;
        let mut sizes = Vec::with_capacity(views.min(64));
        for _ in 0..views {
            let w = r.u32("view width")?;
            let h = r.u32("view height")?;
            sizes.push((w, h));
        }
        let nodes = r.small("node count")?;
        let mut masks = Vec::with_capacity(nodes.saturating_mul(views).min(1 << 24));
        for k in 0..nodes.saturating_mul(views) {
            let (w, h) = sizes[k % views];
            let count = r.small("run count")?;
            let mut runs = Vec::with_capacity(count.min(1 << 16));
            let mut prev = 0u64;
            for _ in 0..count {
                let s = prev.saturating_add(r.varint("run gap")?);
                let e = s.saturating_add(r.varint("run length")?);
                if e > u64::from(u32::MAX) {
                    return Err(corrupt(r.pos, "run beyond 2^32"));
                }
                runs.push((s as u32, e as u32));
                prev = e;
            }
            masks.push(RleMask::from_runs(w, h, runs)?);
        }
        if r.pos != bytes.len() {
            return Err(corrupt(r.pos, "trailing bytes after the last mask"));
        }
        NodeMasks::from_flat(sizes, masks)
    }
}

fn put_varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn varint(&mut self, what: &'static str) -> Result<u64, CollisionError> {
        let (mut v, mut shift) = (0u64, 0u32);
        loop {
            let Some(&b) = self.bytes.get(self.pos) else {
                return Err(CollisionError::CorruptBytes {
                    offset: self.pos,
                    reason: what,
                });
            };
            self.pos += 1;
            if shift >= 64 {
                return Err(CollisionError::CorruptBytes {
                    offset: self.pos,
                    reason: what,
                });
            }
            // Only the canonical encoding is accepted: no bits beyond 64, no zero final
            // byte after a continuation (so every value has exactly one byte form).
            if (shift == 63 && b & 0x7e != 0) || (shift > 0 && b == 0) {
                return Err(CollisionError::CorruptBytes {
                    offset: self.pos - 1,
                    reason: what,
                });
            }
            v |= u64::from(b & 0x7f) << shift;
            if b & 0x80 == 0 {
                return Ok(v);
            }
            shift += 7;
        }
    }
    fn u32(&mut self, what: &'static str) -> Result<u32, CollisionError> {
        let at = self.pos;
        u32::try_from(self.varint(what)?).map_err(|_| CollisionError::CorruptBytes {
            offset: at,
            reason: what,
        })
    }
    /// A count, bounded by the bytes left (each counted item takes at least one byte).
    fn small(&mut self, what: &'static str) -> Result<usize, CollisionError> {
        let at = self.pos;
        let v = self.varint(what)?;
        if v > (self.bytes.len() - self.pos) as u64 + 1 {
            return Err(CollisionError::CorruptBytes {
                offset: at,
                reason: what,
            });
        }
        Ok(v as usize)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> NodeMasks {
        let a = RleMask::from_runs(4, 3, vec![(0, 2), (5, 12)]).unwrap();
        let b = RleMask::from_runs(2, 2, vec![(3, 4)]).unwrap();
        let e = RleMask::empty(4, 3);
        NodeMasks::new(
            vec![(4, 3), (2, 2)],
            vec![vec![a, b.clone()], vec![e, RleMask::full(2, 2)]],
        )
        .unwrap()
    }

    #[test]
    fn bytes_and_ron_round_trip() {
        let m = sample();
        assert_eq!(NodeMasks::from_bytes(&m.to_bytes()).unwrap(), m);
        let text = ron::to_string(&m).unwrap();
        assert_eq!(ron::from_str::<NodeMasks>(&text).unwrap(), m);
        assert_eq!(m.node_count(), 2);
        assert_eq!(m.get(1, 1).count(), 4);
    }

    #[test]
    fn corrupt_bytes_are_errors_not_panics() {
        let bytes = sample().to_bytes();
        for cut in 0..bytes.len() {
            assert!(
                matches!(
                    NodeMasks::from_bytes(&bytes[..cut]),
                    Err(CollisionError::CorruptBytes { .. })
                ),
                "truncated at {cut}"
            );
        }
        let mut extra = bytes.clone();
        extra.push(0);
        assert!(matches!(
            NodeMasks::from_bytes(&extra),
            Err(CollisionError::CorruptBytes { .. })
        ));
        let mut bad = bytes.clone();
        bad[4] = 9;
        assert!(matches!(
            NodeMasks::from_bytes(&bad),
            Err(CollisionError::CorruptBytes { offset: 4, .. })
        ));
    }

    #[test]
    fn decoding_is_canonical_under_every_bit_flip() {
        // Whatever a one-bit flip decodes to re-encodes to exactly the flipped bytes: the
        // decoder accepts one byte form per value (no overlong varints, runs in order and
        // inside the image, no trailing bytes), so damage never passes as other data.
        let bytes = sample().to_bytes();
        let mut decoded = 0;
        for i in 0..bytes.len() * 8 {
            let mut b = bytes.clone();
            b[i / 8] ^= 1 << (i % 8);
            if let Ok(m) = NodeMasks::from_bytes(&b) {
                decoded += 1;
                assert_eq!(m.to_bytes(), b, "bit {i}");
                for k in 0..m.node_count() {
                    for v in 0..m.sizes().len() {
                        let mask = m.get(k as NodeId, v);
                        let n = mask.width() * mask.height();
                        assert!(mask.runs().windows(2).all(|w| w[0].1 < w[1].0));
                        assert!(mask.runs().iter().all(|&(s, e)| s < e && e <= n));
                    }
                }
            }
        }
        assert!(decoded < bytes.len() * 8);
        // Overlong forms of a valid value are refused.
        let mut over = bytes[..5].to_vec();
        over.extend([0x82, 0x00]); // 2 views, written in two bytes
        assert!(NodeMasks::from_bytes(&over).is_err());
    }

    #[test]
    fn wrong_sizes_and_view_counts_are_rejected() {
        let a = RleMask::empty(4, 3);
        assert!(matches!(
            NodeMasks::new(vec![(4, 3)], vec![vec![a.clone(), a.clone()]]),
            Err(CollisionError::NodeViewCount {
                node: 0,
                expected: 1,
                got: 2
            })
        ));
        assert!(matches!(
            NodeMasks::new(vec![(4, 4)], vec![vec![a]]),
            Err(CollisionError::ViewSize { .. })
        ));
    }
}
