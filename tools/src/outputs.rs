//! Output paths checked before any work: no two outputs of one command the same file, none
//! equal to an input or inside an input folder (an image set, an obstacle folder), each in
//! an existing folder and not an existing folder itself.

use anyhow::{Result, bail};
use std::path::{Component, Path, PathBuf};

/// `p` made absolute and normalised without requiring it to exist: the longest existing
/// ancestor is canonicalised (symlinks resolved), the rest appended with `.`/`..` folded.
pub fn normalise(p: &Path) -> PathBuf {
    let abs = if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().unwrap_or_default().join(p)
    };
    let mut existing = abs.clone();
    let mut rest = Vec::new();
    while !existing.exists() {
        match (
            existing.file_name().map(|n| n.to_os_string()),
            existing.parent(),
        ) {
            (Some(name), Some(parent)) => {
                rest.push(name);
                existing = parent.to_path_buf();
            }
            _ => break,
        }
    }
    let mut out = std::fs::canonicalize(&existing).unwrap_or(existing);
    for name in rest.into_iter().rev() {
        for c in Path::new(&name).components() {
            match c {
                Component::ParentDir => {
                    out.pop();
                }
                Component::CurDir => {}
                other => out.push(other),
            }
        }
    }
    out
}

/// Checks `outputs` (`(flag, path)`) against each other and against `inputs`
/// (`(what, path)`; a folder input covers everything inside it).
///
/// # Errors
/// The first clash, naming both flags and the path.
pub fn check(outputs: &[(&str, &PathBuf)], inputs: &[(&str, PathBuf)]) -> Result<()> {
    let norm: Vec<PathBuf> = outputs.iter().map(|(_, p)| normalise(p)).collect();
    for (i, (flag, path)) in outputs.iter().enumerate() {
        for (j, (other, _)) in outputs.iter().enumerate().take(i) {
            if norm[i] == norm[j] {
                bail!(
                    "{other} and {flag} are the same file {}: give each output its own path",
                    path.display()
                );
            }
        }
        for (what, input) in inputs {
            let inp = normalise(input);
            if norm[i] == inp {
                bail!(
                    "{flag} {} is {what}, an input of this command: writing it would destroy the input; choose another path",
                    path.display()
                );
            }
            if input.is_dir() && norm[i].starts_with(&inp) {
                bail!(
                    "{flag} {} is inside {what} {}, an input of this command: choose a path outside it",
                    path.display(),
                    input.display()
                );
            }
        }
        if path.is_dir() {
            bail!("{flag} {} is a folder: give a file path", path.display());
        }
        let parent = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        if !parent.is_dir() {
            bail!(
                "{flag} {}: folder {} does not exist: create it or choose another path",
                path.display(),
                parent.display()
            );
        }
    }
    Ok(())
}
