//! The mask run decoder (`NodeMasks::from_bytes`, the roadmap file's mask blob): an error or
//! masks whose runs are in order and inside their view, and which encode back to the same
//! bytes, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use visual_roadmap::collision::NodeMasks;

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = NodeMasks::from_bytes(data) {
        let again = NodeMasks::from_bytes(&m.to_bytes()).expect("its own bytes decode");
        assert!(again == m, "decode -> encode -> decode changed the masks");
    }
});
