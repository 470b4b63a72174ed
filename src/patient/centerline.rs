//! A coronary tree as centerlines: branches of (arc length, position, radius) samples and the
//! parent of each, read from a CSV table (`branch, parent, s, x, y, z, r`) and validated into a
//! [`Centerline`] (a tree: one root, every parent defined, no cycles; arc length increasing,
//! radius positive).
//!
//! The CSV is in millimetres, a header row naming the seven columns, one row per sample,
//! `parent` empty (or `-1`) on the root branch's rows; `#` starts a comment. Converted to metres
//! on reading.

use std::collections::BTreeMap;

use crate::units::MM_M;

/// One centerline sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Arc length from the branch's first sample [m].
    pub s: f64,
    /// Position [m].
    pub x: [f64; 3],
    /// Lumen radius (maximum inscribed sphere) [m], > 0.
    pub r: f64,
}

/// One branch: from its parent's junction (or the ostium, for the root) to its end.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    /// Branch label.
    pub id: u32,
    /// The branch it leaves from (None: the root).
    pub parent: Option<u32>,
    /// Samples in order of arc length, at least two.
    pub samples: Vec<Sample>,
}

impl Branch {
    /// Length [m].
    pub fn length(&self) -> f64 {
        self.samples.last().map_or(0.0, |p| p.s) - self.samples[0].s
    }
}

/// A validated tree of branches (index 0 the root; parents before children, siblings in label
/// order).
#[derive(Debug, Clone, PartialEq)]
pub struct Centerline {
    /// The branches.
    pub branches: Vec<Branch>,
}

/// Why a centerline was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CenterlineError {
    /// A problem on one line of the CSV.
    #[error("line {line}: {reason}")]
    Line {
        /// 1-based line.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A problem of one branch.
    #[error("branch {branch}: {reason}")]
    Branch {
        /// Branch label.
        branch: u32,
        /// What is wrong.
        reason: String,
    },
    /// A problem of the tree as a whole.
    #[error("{0}")]
    Tree(String),
}

const COLUMNS: [&str; 7] = ["branch", "parent", "s", "x", "y", "z", "r"];

/// Reads the CSV form (millimetres).
pub fn parse_csv(text: &str) -> Result<Centerline, CenterlineError> {
    let line_err = |line, reason: String| CenterlineError::Line { line, reason };
    let mut rows = text
        .lines()
        .enumerate()
        .map(|(k, l)| (k + 1, l.split('#').next().unwrap_or("").trim()))
        .filter(|(_, l)| !l.is_empty());
    let (hline, header) = rows
        .next()
        .ok_or_else(|| CenterlineError::Tree("the file has no header row".into()))?;
    let names: Vec<String> = header.split(',').map(|c| c.trim().to_lowercase()).collect();
    let mut col = [0usize; 7];
    for (k, want) in COLUMNS.iter().enumerate() {
        col[k] = names.iter().position(|n| n == want).ok_or_else(|| {
            line_err(
                hline,
                format!(
                    "the header has no column `{want}` (needs {})",
                    COLUMNS.join(", ")
                ),
            )
        })?;
    }
    let mut branches: BTreeMap<u32, (Option<u32>, usize, Vec<Sample>)> = BTreeMap::new();
    for (line, row) in rows {
        let cells: Vec<&str> = row.split(',').map(str::trim).collect();
        if cells.len() != names.len() {
            return Err(line_err(
                line,
                format!("expected {} cells, found {}", names.len(), cells.len()),
            ));
        }
        let num = |k: usize| -> Result<f64, CenterlineError> {
            let c = cells[col[k]];
            c.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    line_err(
                        line,
                        format!("column `{}` is not a number: `{c}`", COLUMNS[k]),
                    )
                })
        };
        let label = |k: usize| -> Result<Option<u32>, CenterlineError> {
            let c = cells[col[k]];
            if k == 1 && (c.is_empty() || c == "-1") {
                return Ok(None);
            }
            c.parse::<u32>().map(Some).map_err(|_| {
                line_err(
                    line,
                    format!(
                        "column `{}` must be a branch label (an integer ≥ 0): `{c}`",
                        COLUMNS[k]
                    ),
                )
            })
        };
        let id = label(0)?.expect("the branch column is required");
        let parent = label(1)?;
        let r = num(6)?;
        if r <= 0.0 {
            return Err(line_err(line, format!("radius `r` must be > 0, is {r} mm")));
        }
        let sample = Sample {
            s: num(2)? * MM_M,
            x: [num(3)? * MM_M, num(4)? * MM_M, num(5)? * MM_M],
            r: r * MM_M,
        };
        let entry = branches.entry(id).or_insert((parent, line, Vec::new()));
        if entry.0 != parent {
            return Err(line_err(
                line,
                format!(
                    "branch {id} has parent {parent:?} here and {:?} on line {}",
                    entry.0, entry.1
                ),
            ));
        }
        entry.2.push(sample);
    }
    Centerline::new(
        branches
            .into_iter()
            .map(|(id, (parent, _, samples))| Branch {
                id,
                parent,
                samples,
            })
            .collect(),
    )
}

impl Centerline {
    /// Validates `branches` as a tree and orders them root first, parents before children.
    pub fn new(branches: Vec<Branch>) -> Result<Centerline, CenterlineError> {
        if branches.is_empty() {
            return Err(CenterlineError::Tree(
                "the centerline has no branches".into(),
            ));
        }
        for b in &branches {
            let bad = |reason: String| CenterlineError::Branch {
                branch: b.id,
                reason,
            };
            if b.samples.len() < 2 {
                return Err(bad(format!(
                    "needs at least two samples, has {}",
                    b.samples.len()
                )));
            }
            for w in b.samples.windows(2) {
                if w[1].s <= w[0].s {
                    return Err(bad(format!(
                        "arc length must increase along the branch ({} mm after {} mm)",
                        w[1].s / MM_M,
                        w[0].s / MM_M
                    )));
                }
            }
            if let Some(r) = b
                .samples
                .iter()
                .map(|p| p.r)
                .find(|r| !(r.is_finite() && *r > 0.0))
            {
                return Err(bad(format!("radius must be > 0, is {r} m")));
            }
            if let Some(p) = b.parent {
                if p == b.id {
                    return Err(bad("is its own parent".into()));
                }
                if !branches.iter().any(|o| o.id == p) {
                    return Err(bad(format!("parent {p} is not in the centerline")));
                }
            }
            if branches.iter().filter(|o| o.id == b.id).count() > 1 {
                return Err(bad("is given twice".into()));
            }
        }
        let roots: Vec<u32> = branches
            .iter()
            .filter(|b| b.parent.is_none())
            .map(|b| b.id)
            .collect();
        if roots.len() != 1 {
            return Err(CenterlineError::Tree(format!(
                "a tree has one root branch (no parent), this one has {}: {roots:?}",
                roots.len()
            )));
        }
        // breadth-first from the root: what is not reached hangs on a cycle
        let mut order: Vec<Branch> = Vec::with_capacity(branches.len());
        let mut rest = branches;
        rest.sort_by_key(|b| b.id);
        let root = rest
            .iter()
            .position(|b| b.parent.is_none())
            .expect("one root");
        order.push(rest.remove(root));
        let mut k = 0;
        while k < order.len() {
            let id = order[k].id;
            let mut i = 0;
            while i < rest.len() {
                if rest[i].parent == Some(id) {
                    order.push(rest.remove(i));
                } else {
                    i += 1;
                }
            }
            k += 1;
        }
        if let Some(b) = rest.first() {
            return Err(CenterlineError::Branch {
                branch: b.id,
                reason: "is not connected to the root (its parents form a cycle)".into(),
            });
        }
        Ok(Centerline { branches: order })
    }

    /// The branch labelled `id`.
    pub fn branch(&self, id: u32) -> Option<&Branch> {
        self.branches.iter().find(|b| b.id == id)
    }

    /// The children of branch `id`.
    pub fn children(&self, id: u32) -> impl Iterator<Item = &Branch> {
        self.branches.iter().filter(move |b| b.parent == Some(id))
    }
}
