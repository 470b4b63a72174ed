//! Data provenance check: every data file below a data root needs a SOURCE note at or above it.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// Names accepted as a provenance note.
const NOTE_NAMES: [&str; 2] = ["SOURCE.txt", "SOURCE.md"];

/// Outcome of [`check`].
#[derive(Debug, Default)]
pub struct Report {
    /// Data roots found.
    pub roots: usize,
    /// Data files checked.
    pub files: usize,
    /// Provenance notes found.
    pub notes: usize,
    /// Data files without a note.
    pub missing: Vec<PathBuf>,
}

/// Data roots: `tests/data` and every folder named `builtin` below `src`.
fn roots(repo: &Path) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let td = repo.join("tests/data");
    if td.is_dir() {
        out.push(td);
    }
    let mut stack = vec![repo.join("src")];
    while let Some(dir) = stack.pop() {
        if !dir.is_dir() {
            continue;
        }
        for e in std::fs::read_dir(&dir).with_context(|| format!("reading {}", dir.display()))? {
            let p = e?.path();
            if p.is_dir() {
                if p.file_name().is_some_and(|n| n == "builtin") {
                    out.push(p);
                } else {
                    stack.push(p);
                }
            }
        }
    }
    Ok(out)
}

fn has_note(dir: &Path) -> bool {
    NOTE_NAMES.iter().any(|n| {
        let p = dir.join(n);
        p.is_file() && std::fs::metadata(&p).map(|m| m.len() > 0).unwrap_or(false)
    })
}

/// Walks every data root of the repository at `repo`.
pub fn check(repo: &Path) -> Result<Report> {
    let mut report = Report::default();
    for root in roots(repo)? {
        report.roots += 1;
        let mut stack = vec![root.clone()];
        while let Some(dir) = stack.pop() {
            for e in
                std::fs::read_dir(&dir).with_context(|| format!("reading {}", dir.display()))?
            {
                let p = e?.path();
                if p.is_dir() {
                    stack.push(p);
                    continue;
                }
                let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
                if NOTE_NAMES.contains(&name) {
                    report.notes += 1;
                    continue;
                }
                if name.ends_with(".rs") {
                    continue; // code that embeds the data, not data
                }
                report.files += 1;
                let covered = p
                    .ancestors()
                    .skip(1)
                    .take_while(|a| a.starts_with(&root))
                    .any(has_note);
                if !covered {
                    report.missing.push(p);
                }
            }
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file below a folder with a note passes; one beside no note is reported; an empty note
    /// does not count.
    #[test]
    fn notes_cover_their_subtree_only() {
        let base = std::env::temp_dir().join(format!("hemocosim-prov-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let a = base.join("tests/data/a/deep");
        let b = base.join("tests/data/b");
        let c = base.join("src/net/builtin");
        for d in [&a, &b, &c] {
            std::fs::create_dir_all(d).unwrap();
        }
        std::fs::write(base.join("tests/data/a/SOURCE.txt"), "from x").unwrap();
        std::fs::write(a.join("x.csv"), "1").unwrap();
        std::fs::write(b.join("y.csv"), "1").unwrap();
        std::fs::write(c.join("SOURCE.md"), "").unwrap();
        std::fs::write(c.join("net.toml"), "").unwrap();
        let r = check(&base).unwrap();
        std::fs::remove_dir_all(&base).unwrap();
        assert_eq!(r.roots, 2);
        assert_eq!(r.files, 3);
        let mut missing: Vec<_> = r
            .missing
            .iter()
            .map(|p| p.file_name().unwrap().to_str().unwrap().to_string())
            .collect();
        missing.sort();
        assert_eq!(missing, ["net.toml", "y.csv"]);
    }
}
