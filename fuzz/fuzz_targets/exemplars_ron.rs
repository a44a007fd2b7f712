//! `exemplars.ron` from bytes against a fixed set of image names: an error naming the file,
//! or categories each with at least one exemplar and every image in at most one, never a
//! panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use visual_roadmap::imageset::Exemplars;

fuzz_target!(|data: &[u8]| {
    let names: Vec<String> = (0..6).map(|i| format!("0000{i}.png")).collect();
    match Exemplars::from_bytes(data, Path::new("exemplars.ron"), &names) {
        Ok(ex) => {
            for c in ex.categories() {
                assert!(!c.nodes.is_empty(), "category {} has no exemplar", c.name);
                assert!(c.nodes.iter().all(|&n| n < names.len()));
            }
            let listed: usize = ex.categories().iter().map(|c| c.nodes.len()).sum();
            let owned = (0..names.len()).filter(|&n| ex.category_of(n).is_some()).count();
            assert_eq!(listed, owned, "an image is an exemplar of two categories");
        }
        Err(e) => assert!(e.to_string().contains("exemplars.ron"), "{e}"),
    }
});
