//! The README's Rust block for a game (`rust,ignore` there: the core's doctests, which
//! compile the README, have no Bevy) is the file the plugin compiles as a doctest,
//! `doc-snippets/readme-quickstart.rs`, character for character.

#[test]
fn the_readme_game_snippet_is_the_compiled_one() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("../README.md")).unwrap();
    let compiled = std::fs::read_to_string(root.join("doc-snippets/readme-quickstart.rs")).unwrap();
    let blocks: Vec<&str> = readme
        .split("```rust,ignore\n")
        .skip(1)
        .map(|rest| rest.split("```").next().unwrap())
        .collect();
    assert_eq!(
        blocks.len(),
        1,
        "the README has one `rust,ignore` block (the game snippet); a new one needs its own \
         compiled copy"
    );
    assert_eq!(
        blocks[0], compiled,
        "README.md's game snippet and plugin/doc-snippets/readme-quickstart.rs differ: edit both"
    );
}
