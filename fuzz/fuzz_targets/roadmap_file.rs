//! The baked roadmap loader on arbitrary bytes: an error or a roadmap, never a panic; a
//! roadmap that loads writes back to a file that loads equal. The input is loaded as it is
//! (the checksum line catches almost every mutation) and, when it is text, once more sealed
//! with its correct checksum so the mutations reach the RON parser and the validation.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use visual_roadmap::roadmap::{CHECKSUM_PREFIX, Roadmap, seal};

fn check(bytes: &[u8]) {
    let path = Path::new("fuzz.roadmap.ron");
    if let Ok(r) = Roadmap::from_bytes(bytes, path) {
        let text = r.to_ron_string().expect("a loaded roadmap serialises");
        let back = Roadmap::from_bytes(text.as_bytes(), path).expect("its own file loads");
        assert!(back == r, "write -> load changed the roadmap");
    }
}

fuzz_target!(|data: &[u8]| {
    check(data);
    if let Ok(text) = std::str::from_utf8(data) {
        // The body after a checksum line, or the whole text when it has none.
        let body = match text.split_once('\n') {
            Some((first, rest)) if first.starts_with(CHECKSUM_PREFIX) => rest,
            _ => text,
        };
        check(seal(body).as_bytes());
    }
});
