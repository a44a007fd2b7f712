//! `poses.csv` from bytes against a fixed set of image names: an error naming the file, or
//! poses with one finite row per image, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use visual_roadmap::imageset::Poses;

fuzz_target!(|data: &[u8]| {
    let names: Vec<String> = (0..4).map(|i| format!("0000{i}.png")).collect();
    match Poses::from_bytes(data, Path::new("poses.csv"), &names, None) {
        Ok(p) => {
            assert_eq!(p.len(), names.len());
            assert!(p.values().iter().all(|v| v.is_finite()));
        }
        Err(e) => assert!(e.to_string().contains("poses.csv"), "{e}"),
    }
});
