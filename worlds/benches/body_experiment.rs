//! `roadmap experiment body-schema` in a release build, timed (docs/body-schema.md): the
//! swatting table (100 / 1,000 / 10,000 poses, four manifolds) and the growing-body table at
//! 10,000 poses, generated into a temporary folder from seed 0. Prints the tables and the
//! wall and process CPU time.
//!
//! `cargo bench -p visual_roadmap_worlds --bench body_experiment` (`-- 3000` for a smaller
//! largest size, `-- growing` for the growing-body table alone, `-- swatting` for the
//! swatting table alone).

use std::time::Instant;

use visual_roadmap_worlds::body::experiment::{
    BodyExperimentOptions, format_report, run_body_experiment,
};

fn main() {
    let n: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(10_000);
    let tmp = tempfile::tempdir().expect("temp dir");
    // `-- growing`: the growing-body table alone.
    let growing_only = std::env::args().any(|a| a == "growing");
    // `-- swatting`: the swatting table alone.
    let swatting_only = std::env::args().any(|a| a == "swatting");
    let mut sizes = if growing_only {
        Vec::new()
    } else {
        vec![100, 1000, n]
    };
    sizes.dedup();
    let o = BodyExperimentOptions {
        work: tmp.path().join("work"),
        sizes,
        growing: if swatting_only { 0 } else { n },
        ..BodyExperimentOptions::default()
    };
    let t = Instant::now();
    let r = run_body_experiment(&o, &|line| {
        eprintln!("[{:6.1} s] {line}", t.elapsed().as_secs_f64());
    })
    .expect("experiment");
    print!("{}", format_report(&r));
    println!(
        "total {:.1} s wall on {} threads",
        t.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
}
