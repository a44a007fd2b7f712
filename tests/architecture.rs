//! The core's layout has no import cycles: neither between its top-level modules (the stages
//! listed in `src/lib.rs`) nor between the files inside one module.
//!
//! Every `src/**/*.rs` is read (comments and string literals stripped) and each path that
//! starts with `crate::`, `super::` or `self::` (in `use` trees, `use crate::{..}` included,
//! and in expressions or types) is resolved to the file that defines it. A name a `mod.rs`
//! (or `lib.rs`) re-exports from one of its child files (`pub use child::Name`) resolves to
//! that child, so `super::Name` counts as a use of the sibling that defines `Name`.
//! Declarations and re-exports in a module's own `mod.rs` are its public face, not uses.
//!
//! Only the standard library is used, so the check builds with the tests and needs nothing.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// A module path below the crate root: `[]` is `lib.rs`, `["idle", "config"]` is
/// `src/idle/config.rs`.
type ModPath = Vec<String>;

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    PathSep,
    Punct(char),
}

/// Tokens of `src` with their line numbers; comments, strings and char literals removed.
fn tokenize(src: &str) -> Vec<(Tok, usize)> {
    let c: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let (mut i, mut line) = (0, 1);
    while i < c.len() {
        let ch = c[i];
        let next = c.get(i + 1).copied();
        if ch == '\n' {
            line += 1;
            i += 1;
        } else if ch.is_whitespace() {
            i += 1;
        } else if ch == '/' && next == Some('/') {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if ch == '/' && next == Some('*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    if c[i] == '\n' {
                        line += 1;
                    }
                    i += 1;
                }
            }
        } else if ch == '"' || (ch == 'b' && next == Some('"')) {
            i += if ch == 'b' { 2 } else { 1 };
            while i < c.len() && c[i] != '"' {
                if c[i] == '\\' {
                    i += 1;
                }
                if c.get(i) == Some(&'\n') {
                    line += 1;
                }
                i += 1;
            }
            i += 1;
        } else if let Some((start, hashes)) = raw_string_at(&c, i) {
            i = start + 1 + hashes + 1;
            while i < c.len() {
                if c[i] == '"' && (0..hashes).all(|h| c.get(i + 1 + h) == Some(&'#')) {
                    i += 1 + hashes;
                    break;
                }
                if c[i] == '\n' {
                    line += 1;
                }
                i += 1;
            }
        } else if ch == '\'' {
            // A char literal ('x', '\n', '\u{..}') or a lifetime ('a).
            if next == Some('\\') {
                i += 2;
                while i < c.len() && c[i] != '\'' {
                    i += 1;
                }
                i += 1;
            } else if c.get(i + 2) == Some(&'\'') {
                i += 3;
            } else {
                i += 1;
            }
        } else if ch.is_alphanumeric() || ch == '_' {
            let start = i;
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            let word: String = c[start..i].iter().collect();
            let word = word.strip_prefix("r#").map(str::to_string).unwrap_or(word);
            out.push((Tok::Ident(word), line));
        } else if ch == ':' && next == Some(':') {
            out.push((Tok::PathSep, line));
            i += 2;
        } else {
            out.push((Tok::Punct(ch), line));
            i += 1;
        }
    }
    out
}

/// Where the `r` of a raw string literal (`r"`, `r#"`, `br"`, ...) starting at `i` is, and
/// its number of `#`s. `i` is where a token starts.
fn raw_string_at(c: &[char], i: usize) -> Option<(usize, usize)> {
    let r = if c[i] == 'b' { i + 1 } else { i };
    if c.get(r) != Some(&'r') || (i > 0 && (c[i - 1].is_alphanumeric() || c[i - 1] == '_')) {
        return None;
    }
    let mut j = r + 1;
    while c.get(j) == Some(&'#') {
        j += 1;
    }
    (c.get(j) == Some(&'"')).then_some((r, j - r - 1))
}

/// One path a file names: its segments as written (starting with `crate`, `super` or
/// `self`) and the line.
#[derive(Debug)]
struct Ref {
    segs: Vec<String>,
    line: usize,
}

/// What one file says: the paths it names (with the inline module they sit in), the child
/// modules it declares and the names it re-exports from them.
#[derive(Debug, Default)]
struct FileFacts {
    refs: Vec<(ModPath, Ref)>,
    children: BTreeSet<String>,
    /// Re-exported name -> the child module it comes from (`pub use child::..::Name`).
    reexports: BTreeMap<String, String>,
}

/// Expands a `use` tree starting at `toks[*i]`, appending every full path to `out`.
fn use_tree(toks: &[(Tok, usize)], i: &mut usize, prefix: &[String], out: &mut Vec<Vec<String>>) {
    let mut path = prefix.to_vec();
    loop {
        match toks.get(*i).map(|t| &t.0) {
            Some(Tok::Ident(w)) if w == "as" => {
                *i += 2; // `as name`
                let mut p = path.clone();
                if let Some(Tok::Ident(alias)) = toks.get(*i - 1).map(|t| &t.0) {
                    p.push(format!("as {alias}"));
                }
                out.push(p);
                return;
            }
            Some(Tok::Ident(w)) => {
                if !(w == "self" && !path.is_empty() && !prefix.is_empty()) {
                    path.push(w.clone());
                }
                *i += 1;
            }
            Some(Tok::PathSep) => *i += 1,
            Some(Tok::Punct('*')) => {
                *i += 1;
                out.push(path);
                return;
            }
            Some(Tok::Punct('{')) => {
                *i += 1;
                loop {
                    match toks.get(*i).map(|t| &t.0) {
                        Some(Tok::Punct('}')) => {
                            *i += 1;
                            return;
                        }
                        Some(Tok::Punct(',')) => *i += 1,
                        None => return,
                        _ => use_tree(toks, i, &path, out),
                    }
                }
            }
            _ => {
                out.push(path);
                return;
            }
        }
    }
}

fn facts(src: &str) -> FileFacts {
    let toks = tokenize(src);
    let mut f = FileFacts::default();
    // Inline modules (`mod tests { .. }`) open at a brace depth.
    let mut inline: Vec<(String, usize)> = Vec::new();
    let mut depth = 0usize;
    let mut i = 0;
    let is = |i: usize, w: &str| matches!(toks.get(i), Some((Tok::Ident(x), _)) if x == w);
    while i < toks.len() {
        let line = toks[i].1;
        match &toks[i].0 {
            Tok::Punct('{') => {
                depth += 1;
                i += 1;
            }
            Tok::Punct('}') => {
                if inline.last().is_some_and(|(_, d)| *d == depth) {
                    inline.pop();
                }
                depth = depth.saturating_sub(1);
                i += 1;
            }
            Tok::Ident(w) if w == "mod" => {
                if let Some((Tok::Ident(name), _)) = toks.get(i + 1) {
                    match toks.get(i + 2).map(|t| &t.0) {
                        Some(Tok::Punct('{')) => {
                            inline.push((name.clone(), depth + 1));
                        }
                        Some(Tok::Punct(';')) if inline.is_empty() => {
                            f.children.insert(name.clone());
                        }
                        _ => {}
                    }
                }
                i += 2;
            }
            Tok::Ident(w) if w == "use" => {
                let public =
                    i > 0 && (is(i - 1, "pub") || matches!(toks[i - 1].0, Tok::Punct(')')));
                i += 1;
                let mut paths = Vec::new();
                use_tree(&toks, &mut i, &[], &mut paths);
                let here: ModPath = inline.iter().map(|(n, _)| n.clone()).collect();
                for mut p in paths {
                    let alias = p
                        .last()
                        .and_then(|s| s.strip_prefix("as "))
                        .map(str::to_string);
                    if alias.is_some() {
                        p.pop();
                    }
                    let Some(first) = p.first().cloned() else {
                        continue;
                    };
                    if ["crate", "super", "self"].contains(&first.as_str()) {
                        f.refs.push((
                            here.clone(),
                            Ref {
                                segs: p.clone(),
                                line,
                            },
                        ));
                    }
                    if public && inline.is_empty() && p.len() >= 2 {
                        // `pub use child::..::Name`; `self::child::..` too.
                        let (child, rest) = if first == "self" {
                            (p.get(1).cloned(), p.len() >= 3)
                        } else {
                            (Some(first.clone()), true)
                        };
                        if let (Some(child), true) = (child, rest) {
                            let name = alias.unwrap_or_else(|| p.last().unwrap().clone());
                            f.reexports.insert(name, child);
                        }
                    }
                }
            }
            Tok::Ident(w)
                if ["crate", "super", "self"].contains(&w.as_str())
                    && matches!(toks.get(i + 1), Some((Tok::PathSep, _)))
                    && !(i > 0 && matches!(toks[i - 1].0, Tok::PathSep)) =>
            {
                let mut segs = vec![w.clone()];
                i += 1;
                while matches!(toks.get(i), Some((Tok::PathSep, _))) {
                    match toks.get(i + 1) {
                        Some((Tok::Ident(s), _)) => {
                            segs.push(s.clone());
                            i += 2;
                        }
                        _ => break,
                    }
                }
                let here: ModPath = inline.iter().map(|(n, _)| n.clone()).collect();
                f.refs.push((here, Ref { segs, line }));
            }
            _ => i += 1,
        }
    }
    // Children that are re-exported count only when they are declared child modules.
    let children = f.children.clone();
    f.reexports.retain(|_, c| children.contains(c));
    f
}

/// Every `.rs` file under `dir`, with its module path.
fn source_files(src: &Path) -> BTreeMap<ModPath, PathBuf> {
    fn walk(dir: &Path, prefix: &ModPath, out: &mut BTreeMap<ModPath, PathBuf>) {
        let mut entries: Vec<_> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        entries.sort();
        for p in entries {
            let name = p.file_stem().unwrap().to_string_lossy().to_string();
            if p.is_dir() {
                let mut sub = prefix.clone();
                sub.push(name);
                walk(&p, &sub, out);
            } else if p.extension().is_some_and(|e| e == "rs") {
                let mut m = prefix.clone();
                if name != "mod" && name != "lib" {
                    m.push(name);
                }
                out.insert(m, p);
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(src, &Vec::new(), &mut out);
    out
}

/// The file a path (absolute segments below the crate root) lives in: the deepest file
/// module among its prefixes, following re-exports of child modules.
fn resolve(abs: &[String], files: &BTreeMap<ModPath, FileFacts>) -> ModPath {
    let mut at: ModPath = Vec::new();
    let mut k = 0;
    while k < abs.len() {
        let mut deeper = at.clone();
        deeper.push(abs[k].clone());
        if files.contains_key(&deeper) {
            at = deeper;
            k += 1;
            continue;
        }
        // `Name` re-exported by this file's `pub use child::Name`.
        match files.get(&at).and_then(|f| f.reexports.get(&abs[k])) {
            Some(child) => {
                let mut c = at.clone();
                c.push(child.clone());
                if files.contains_key(&c) && c != deeper {
                    at = c;
                    // Keep resolving `abs[k]` inside the child (it may re-export it again).
                    continue;
                }
                break;
            }
            None => break,
        }
    }
    at
}

/// A dependency edge with where it was first seen (`file:line`).
type Edges = BTreeMap<String, BTreeMap<String, String>>;

/// The module-level and file-level dependency graphs of the crate at `src`.
fn dependency_graphs(src: &Path) -> (Edges, Edges) {
    let paths = source_files(src);
    let files: BTreeMap<ModPath, FileFacts> = paths
        .iter()
        .map(|(m, p)| (m.clone(), facts(&fs::read_to_string(p).unwrap())))
        .collect();
    let show = |m: &ModPath| {
        if m.is_empty() {
            "crate".to_string()
        } else {
            m.join("::")
        }
    };
    let (mut modules, mut within) = (Edges::new(), Edges::new());
    for (from, f) in &files {
        if from.is_empty() {
            continue; // lib.rs: the crate's face, it declares and re-exports the stages
        }
        let rel = paths[from].strip_prefix(src.parent().unwrap()).unwrap();
        for (inline, r) in &f.refs {
            let mut here = from.clone();
            here.extend(inline.iter().cloned());
            let mut abs: ModPath;
            let mut segs = r.segs.iter().peekable();
            match segs.next().map(String::as_str) {
                Some("crate") => abs = Vec::new(),
                Some("self") => abs = here.clone(),
                Some("super") => {
                    abs = here.clone();
                    abs.pop();
                    while segs.peek().is_some_and(|s| *s == "super") {
                        segs.next();
                        abs.pop();
                    }
                }
                _ => continue,
            }
            abs.extend(segs.cloned());
            let to = resolve(&abs, &files);
            if to.is_empty() || &to == from {
                continue;
            }
            let at = format!("{}:{}", rel.display(), r.line);
            if to[0] != from[0] {
                modules
                    .entry(from[0].clone())
                    .or_default()
                    .entry(to[0].clone())
                    .or_insert(at);
            } else {
                within
                    .entry(show(from))
                    .or_default()
                    .entry(show(&to))
                    .or_insert(at);
            }
        }
    }
    (modules, within)
}

/// A cycle in a directed graph, as its nodes with the first one repeated at the end
/// (`[a, b, a]`), or `None` when the graph is acyclic. Deterministic: nodes are visited in
/// order.
fn find_cycle(edges: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    #[derive(Clone, Copy, PartialEq)]
    enum State {
        Open,
        Done,
    }
    fn dfs(
        n: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, State>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_string(), State::Open);
        stack.push(n.to_string());
        for m in edges.get(n).into_iter().flatten() {
            match state.get(m.as_str()) {
                Some(State::Open) => {
                    let start = stack.iter().position(|s| s == m).unwrap();
                    let mut cycle = stack[start..].to_vec();
                    cycle.push(m.clone());
                    return Some(cycle);
                }
                Some(State::Done) => {}
                None => {
                    if let Some(c) = dfs(m, edges, state, stack) {
                        return Some(c);
                    }
                }
            }
        }
        stack.pop();
        state.insert(n.to_string(), State::Done);
        None
    }
    let mut state = BTreeMap::new();
    for n in edges.keys() {
        if !state.contains_key(n.as_str())
            && let Some(c) = dfs(n, edges, &mut state, &mut Vec::new())
        {
            return Some(c);
        }
    }
    None
}

fn plain(edges: &Edges) -> BTreeMap<String, BTreeSet<String>> {
    edges
        .iter()
        .map(|(a, bs)| (a.clone(), bs.keys().cloned().collect()))
        .collect()
}

/// `a -> b (src/a.rs:3) -> a (src/b.rs:9)`: the cycle with where each edge is.
fn describe(cycle: &[String], edges: &Edges) -> String {
    let mut s = cycle[0].clone();
    for w in cycle.windows(2) {
        s += &format!(" -> {} ({})", w[1], edges[&w[0]][&w[1]]);
    }
    s
}

fn src_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

#[test]
fn no_import_cycle_between_core_modules() {
    let (modules, _) = dependency_graphs(&src_dir());
    assert!(
        modules.len() >= 5,
        "the scan found too few module dependencies to be trusted: {modules:?}"
    );
    if let Some(c) = find_cycle(&plain(&modules)) {
        panic!(
            "import cycle between core modules: {}",
            describe(&c, &modules)
        );
    }
}

#[test]
fn no_import_cycle_between_files_of_a_module() {
    let (_, within) = dependency_graphs(&src_dir());
    assert!(
        !within.is_empty(),
        "the scan found no file dependencies inside modules"
    );
    if let Some(c) = find_cycle(&plain(&within)) {
        panic!(
            "import cycle between files of a module: {}",
            describe(&c, &within)
        );
    }
}

fn graph(edges: &[(&str, &str)]) -> BTreeMap<String, BTreeSet<String>> {
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (a, b) in edges {
        g.entry(a.to_string()).or_default().insert(b.to_string());
    }
    g
}

#[test]
fn cycle_finder_on_hand_made_graphs() {
    // A diamond and a chain: no cycle.
    let dag = graph(&[("a", "b"), ("a", "c"), ("b", "d"), ("c", "d"), ("d", "e")]);
    assert_eq!(find_cycle(&dag), None);
    assert_eq!(find_cycle(&BTreeMap::new()), None);
    // a -> b -> c -> a, reached from the first node in order.
    let g = graph(&[("a", "b"), ("b", "c"), ("c", "a"), ("c", "d")]);
    assert_eq!(find_cycle(&g).unwrap(), ["a", "b", "c", "a"]);
    // A cycle not through the first node, behind an acyclic part.
    let g = graph(&[("a", "b"), ("b", "c"), ("c", "d"), ("d", "c")]);
    assert_eq!(find_cycle(&g).unwrap(), ["c", "d", "c"]);
    // Two nodes pointing at each other.
    let g = graph(&[("x", "y"), ("y", "x")]);
    assert_eq!(find_cycle(&g).unwrap(), ["x", "y", "x"]);
}

#[test]
fn scanner_resolves_paths_and_reexports() {
    let dir = std::env::temp_dir().join(format!("arch-scan-{}", std::process::id()));
    let src = dir.join("src");
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(src.join("a")).unwrap();
    fs::create_dir_all(src.join("b")).unwrap();
    fs::write(src.join("lib.rs"), "pub mod a;\npub mod b;\npub mod c;\n").unwrap();
    fs::write(
        src.join("a/mod.rs"),
        "mod x;\nmod y;\npub use x::{X, Xs as Renamed};\npub use y::Y;\npub struct AErr;\n",
    )
    .unwrap();
    // x names y through the parent's re-export, in a nested use tree.
    fs::write(
        src.join("a/x.rs"),
        "use super::{AErr, Y};\n// use crate::c::C; (a comment)\npub struct X;\n",
    )
    .unwrap();
    fs::write(
        src.join("a/y.rs"),
        "pub struct Y;\nfn f() -> crate::b::B { let _s = \"crate::c::C\"; todo!() }\n\
         #[cfg(test)]\nmod tests { use super::*; use crate::a::Renamed; }\n",
    )
    .unwrap();
    fs::write(
        src.join("b/mod.rs"),
        "pub struct B;\nuse crate::{c::C, a::{self}};\n",
    )
    .unwrap();
    fs::write(
        src.join("c.rs"),
        "pub struct C<'a>(&'a u8);\nconst Q: char = '\"';\n",
    )
    .unwrap();
    let (modules, within) = dependency_graphs(&src);
    let _ = fs::remove_dir_all(&dir);
    assert_eq!(
        plain(&modules),
        graph(&[("a", "b"), ("b", "a"), ("b", "c")]),
        "{modules:?}"
    );
    assert_eq!(
        plain(&within),
        graph(&[("a::x", "a"), ("a::x", "a::y"), ("a::y", "a::x")]),
        "{within:?}"
    );
    assert_eq!(within["a::x"]["a::y"], "src/a/x.rs:1");
    assert_eq!(within["a::y"]["a::x"], "src/a/y.rs:4");
    assert_eq!(
        describe(&find_cycle(&plain(&modules)).unwrap(), &modules),
        "a -> b (src/a/y.rs:2) -> a (src/b/mod.rs:2)"
    );
}
