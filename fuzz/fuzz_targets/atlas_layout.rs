//! The atlas layout file from bytes: an error naming the file, or a layout whose every tile
//! lies inside the atlas, never a panic (no overflow in the grid arithmetic).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use visual_roadmap::atlas::AtlasLayout;

fuzz_target!(|data: &[u8]| {
    match AtlasLayout::from_bytes(data, Path::new("a.atlas.ron")) {
        Ok(l) => {
            let (w, h) = l.size();
            for i in 0..l.names.len().min(100_000) {
                let (x, y) = l.tile_origin(i);
                assert!(u64::from(x) + u64::from(l.tile_width) <= u64::from(w));
                assert!(u64::from(y) + u64::from(l.tile_height) <= u64::from(h));
            }
        }
        Err(e) => assert!(e.to_string().contains("a.atlas.ron"), "{e}"),
    }
});
