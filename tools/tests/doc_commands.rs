//! Every `roadmap ...` command written in a shell block of the README, docs/ or a crate or
//! asset README parses with the tool's own clap `Cli`: a documented command that names a flag,
//! a value or a subcommand the tool does not have fails here, with its file and line.
//!
//! Shell blocks are fenced ```` ```sh ```` (synopses with `[optional]` parts go in
//! ```` ```text ```` blocks). A block fenced ```` ```sh runnable ```` is also run as written
//! on the bundled assets by `scripts/run-doc-commands.py`, which CI calls.

use clap::Parser;
use std::path::{Path, PathBuf};
use visual_roadmap_tools::cli::{Cli, Command};
use visual_roadmap_tools::commands::plan::LocalPlannerArg;

/// A documented command: its file, first line, and its words from `roadmap` on.
#[derive(Debug)]
struct DocCommand {
    file: PathBuf,
    line: usize,
    words: Vec<String>,
}

/// Splits one shell command line into words (single and double quotes, backslash escapes,
/// `#` comments). `None` when the line uses shell syntax this test does not model (pipes,
/// redirections, variables, substitutions).
fn shell_words(line: &str) -> Option<Vec<String>> {
    let mut words = Vec::new();
    let mut cur = String::new();
    let mut in_word = false;
    let mut chars = line.chars();
    while let Some(c) = chars.next() {
        match c {
            '\'' => {
                in_word = true;
                loop {
                    match chars.next()? {
                        '\'' => break,
                        d => cur.push(d),
                    }
                }
            }
            '"' => {
                in_word = true;
                loop {
                    match chars.next()? {
                        '"' => break,
                        '\\' => cur.push(chars.next()?),
                        '$' | '`' => return None,
                        d => cur.push(d),
                    }
                }
            }
            '\\' => {
                in_word = true;
                cur.push(chars.next()?);
            }
            '#' if !in_word => break,
            '|' | '>' | '<' | ';' | '&' | '$' | '`' => return None,
            c if c.is_whitespace() => {
                if in_word {
                    words.push(std::mem::take(&mut cur));
                    in_word = false;
                }
            }
            c => {
                in_word = true;
                cur.push(c);
            }
        }
    }
    if in_word {
        words.push(cur);
    }
    Some(words)
}

/// The tool's words of a command line that runs it: `roadmap ...`, the same behind
/// `/usr/bin/time -v`, or `cargo run [..] -p visual_roadmap_tools [..] -- ...`.
fn tool_words(words: &[String]) -> Option<Vec<String>> {
    let mut w = words;
    if w.first()
        .is_some_and(|x| x == "/usr/bin/time" || x == "time")
    {
        w = &w[1..];
        while w.first().is_some_and(|x| x.starts_with('-')) {
            w = &w[1..];
        }
    }
    match w.first().map(String::as_str) {
        Some("roadmap") => Some(w.to_vec()),
        Some("cargo") if w.get(1).is_some_and(|x| x == "run") => {
            let tool = w
                .windows(2)
                .any(|p| p[0] == "-p" && p[1] == "visual_roadmap_tools");
            let other_bin = w.iter().any(|x| x == "--bin" || x == "--example");
            if !tool || other_bin {
                return None;
            }
            let sep = w.iter().position(|x| x == "--")?;
            let mut v = vec!["roadmap".to_string()];
            v.extend(w[sep + 1..].iter().cloned());
            Some(v)
        }
        _ => None,
    }
}

/// The documented commands of one Markdown file (continuation lines joined).
fn commands_in(file: &Path) -> Vec<DocCommand> {
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let mut out = Vec::new();
    let mut in_sh = false;
    let mut pending: Option<(usize, String)> = None;
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            let info = line.trim_start().trim_start_matches('`');
            in_sh = !in_sh
                && info
                    .split_whitespace()
                    .next()
                    .is_some_and(|l| l == "sh" || l == "bash");
            pending = None;
            continue;
        }
        if !in_sh {
            continue;
        }
        let (start, mut joined) = pending.take().unwrap_or((i + 1, String::new()));
        if let Some(body) = line.strip_suffix('\\') {
            joined.push_str(body);
            joined.push(' ');
            pending = Some((start, joined));
            continue;
        }
        joined.push_str(line);
        // A pipe or redirection ends the tool's words; a line with a shell variable or a
        // substitution is left out (its words are only known when the shell runs it).
        let command = joined.split(['|', '>', ';']).next().unwrap_or("");
        let command = command.split("&&").next().unwrap_or("");
        let Some(words) = shell_words(command) else {
            continue;
        };
        if let Some(words) = tool_words(&words) {
            out.push(DocCommand {
                file: file.to_path_buf(),
                line: start,
                words,
            });
        }
    }
    out
}

/// README.md, docs/*.md, and the READMEs of the crates and the bundled assets.
fn documentation() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut files = vec![root.join("README.md")];
    for dir in [
        "docs",
        "tools",
        "worlds",
        "plugin",
        "examples",
        "assets/office",
        "assets/robots",
        "assets/body",
    ] {
        let Ok(entries) = std::fs::read_dir(root.join(dir)) else {
            continue;
        };
        let mut md: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "md"))
            .collect();
        md.sort();
        files.extend(md);
    }
    files
}

#[test]
fn shell_words_follow_the_shell() {
    let w = |s: &str| shell_words(s).unwrap();
    assert_eq!(
        w(r#"roadmap bake set --metric "1*pixels + 0.5*pose" # c"#),
        ["roadmap", "bake", "set", "--metric", "1*pixels + 0.5*pose"]
    );
    assert_eq!(w(r"a 'b c' d\ e"), ["a", "b c", "d e"]);
    assert_eq!(w("a#b"), ["a#b"]);
    assert!(shell_words("roadmap inspect x | head").is_none());
    assert!(shell_words("roadmap inspect $X").is_none());
}

#[test]
fn every_documented_command_parses() {
    let mut commands = Vec::new();
    for file in documentation() {
        commands.extend(commands_in(&file));
    }
    // The README alone documents bake, inspect, export, atlas, evaluate, plan, generate,
    // truth: if the scan found fewer commands, it is broken.
    assert!(
        commands.len() >= 30,
        "found only {} commands",
        commands.len()
    );
    let mut failures = Vec::new();
    for c in &commands {
        if let Err(e) = Cli::try_parse_from(&c.words) {
            let first = e.to_string().lines().next().unwrap_or("").to_string();
            failures.push(format!(
                "{}:{}: {}\n    {first}",
                c.file.display(),
                c.line,
                c.words.join(" ")
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "documented commands that do not parse:\n{}",
        failures.join("\n")
    );

    // The README's plan line names its obstacles and endpoints as the README shows them.
    let plan = commands
        .iter()
        .find(|c| c.file.ends_with("README.md") && c.words[1] == "plan")
        .expect("the README shows roadmap plan");
    let Command::Plan(p) = Cli::try_parse_from(&plan.words).unwrap().command else {
        panic!("{:?}", plan.words);
    };
    assert_eq!(p.from.as_deref(), Some("00001.png"));
    assert_eq!(p.to.as_deref(), Some("pose:170,10,10"));
    assert_eq!(p.local_planner, LocalPlannerArg::Lts);
}
