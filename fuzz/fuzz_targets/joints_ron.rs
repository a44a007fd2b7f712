//! `joints.ron` from bytes beside a fixed, valid `poses.csv`: an error naming the file, or
//! poses whose parameters hold their samples, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;
use visual_roadmap::imageset::Poses;

const POSES: &[u8] = b"image,q1_deg,q2_deg,x\n00000.png,-170,10,0.5\n00001.png,0,20,1\n00002.png,90,-45,2\n";

fuzz_target!(|data: &[u8]| {
    let names: Vec<String> = (0..3).map(|i| format!("0000{i}.png")).collect();
    let joints = Some((data, Path::new("joints.ron")));
    match Poses::from_bytes(POSES, Path::new("poses.csv"), &names, joints) {
        Ok(p) => assert_eq!(p.params().len(), 3),
        Err(e) => {
            let m = e.to_string();
            assert!(m.contains("joints.ron") || m.contains("poses.csv"), "{m}");
        }
    }
});
