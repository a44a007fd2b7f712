//! The experiment sees the same obstacles as `roadmap plan` / `roadmap export --free`: on the
//! bundled arm3 set and its baked roadmap, a node is free in the experiment's inputs exactly
//! when the roadmap's free-space export says so.

use std::path::Path;
use visual_roadmap::collision::DEFAULT_THRESHOLD;
use visual_roadmap::graph::NodeId;
use visual_roadmap::imageset::ImageSet;
use visual_roadmap::roadmap::Roadmap;
use visual_roadmap_worlds::experiment::load_inputs;

#[test]
fn free_nodes_equal_the_roadmaps_free_space_export() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let set = ImageSet::open(root.join("assets/robots/arm3")).unwrap();
    let n = 400;
    let inputs = load_inputs(&set, Some("boxes"), n, false, DEFAULT_THRESHOLD).unwrap();
    assert_eq!(inputs.masks.node_count(), n);
    let r = Roadmap::load(root.join("assets/robots/arm3.roadmap.ron")).unwrap();
    let scene = root.join("assets/robots/arm3/scenes/boxes");
    let (csv, _) = visual_roadmap::export::free_csv(&r, &[scene]).unwrap();
    let export: std::collections::HashMap<&str, bool> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let (name, free) = l.split_once(',').unwrap();
            (name, free == "true")
        })
        .collect();
    let mut colliding = 0;
    for (u, name) in set.names()[..n].iter().enumerate() {
        let free = !inputs.obstacle.collides(inputs.masks.node(u as NodeId));
        assert_eq!(free, export[name.as_str()], "{name}");
        colliding += usize::from(!free);
    }
    // The scene really blocks part of the set (not a vacuous agreement).
    assert!(colliding > 20 && colliding < n - 20, "{colliding}");
}
