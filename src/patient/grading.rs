//! Lesion grading of a centerline, the way quantitative coronary angiography (QCA) grades a
//! vessel: a reference diameter fitted over the healthy part of each branch, the minimal lumen
//! diameter (MLD) against it, diameter and area stenosis, the lesion's extent and position.
//!
//! Stages per branch: (1) the reference radius, a straight line in arc length (the taper)
//! fitted robustly — least squares, then the samples far below the line (the lesions) and far
//! above it (ectasia, the radius jump at a bifurcation) left out, refitted until the set of
//! healthy samples stops changing ([`reference`]); (2) the lesions, the maximal runs of samples
//! whose lumen lies below the reference by more than a threshold (the larger of `shoulder` of
//! the reference and three times the scatter of the healthy samples about it), their ends
//! interpolated between samples ([`grade_branch`]); (3) each run's MLD, reference diameter at the
//! MLD, %DS = 1 − MLD / RD, %AS = 1 − (1 − DS)², and its length between the ends; runs below
//! `min_ds` are not lesions.

use super::centerline::{Branch, Centerline};

/// How lesions are found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GradingOptions {
    /// Smallest diameter stenosis reported as a lesion, in (0, 1) (default 0.2).
    pub min_ds: f64,
    /// A lesion's ends: where the lumen comes back within this fraction of the reference radius
    /// (default 0.005), or within three times the healthy samples' scatter if that is larger.
    pub shoulder: f64,
    /// Healthy samples lie within this many scatters of the reference line (default 2.5)…
    pub outlier_k: f64,
    /// …plus this fraction of the reference radius below it (default 0.02)…
    pub below: f64,
    /// …and this fraction above it (default 0.05).
    pub above: f64,
}

impl Default for GradingOptions {
    fn default() -> Self {
        GradingOptions {
            min_ds: 0.2,
            shoulder: 0.005,
            outlier_k: 2.5,
            below: 0.02,
            above: 0.05,
        }
    }
}

/// The reference radius of a branch, `r_ref(s) = a + b s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// Radius at s = 0 [m].
    pub a: f64,
    /// Taper dr/ds [1].
    pub b: f64,
    /// Scatter of the healthy samples about the line (1.4826 × their median absolute
    /// deviation) [m].
    pub scatter: f64,
    /// Samples counted healthy.
    pub healthy: usize,
}

impl Reference {
    /// r_ref at arc length `s` [m].
    pub fn at(&self, s: f64) -> f64 {
        self.a + self.b * s
    }
}

/// One graded lesion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lesion {
    /// The branch it lies on.
    pub branch: u32,
    /// Arc length of its proximal end [m].
    pub s_start: f64,
    /// Arc length of its distal end [m].
    pub s_end: f64,
    /// Arc length of the minimal lumen [m].
    pub s_mld: f64,
    /// Position of the minimal lumen [m].
    pub x_mld: [f64; 3],
    /// Minimal lumen diameter [m].
    pub mld: f64,
    /// Reference diameter at the minimal lumen [m].
    pub reference_diameter: f64,
    /// Diameter stenosis 1 − MLD / RD.
    pub ds: f64,
    /// Area stenosis 1 − (1 − DS)².
    pub area_stenosis: f64,
}

impl Lesion {
    /// Length between its ends [m].
    pub fn length(&self) -> f64 {
        self.s_end - self.s_start
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn line_fit(pts: impl Iterator<Item = (f64, f64)>) -> Option<(f64, f64)> {
    let (mut n, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (x, y) in pts {
        n += 1.0;
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
    }
    if n < 2.0 {
        return None;
    }
    let det = n * sxx - sx * sx;
    if det.abs() <= 1e-30 * n * sxx.max(1e-300) {
        return Some((sy / n, 0.0));
    }
    let b = (n * sxy - sx * sy) / det;
    Some(((sy - b * sx) / n, b))
}

/// The robust reference line of `branch` (stage 1).
pub fn reference(branch: &Branch, o: &GradingOptions) -> Reference {
    let p = &branch.samples;
    let s0 = p[0].s;
    let mut healthy = vec![true; p.len()];
    let mut fit = line_fit(p.iter().map(|q| (q.s - s0, q.r))).expect("two samples");
    let mut scatter = 0.0;
    let min_healthy = 3.max(p.len() / 5);
    for _ in 0..50 {
        let res: Vec<f64> = p
            .iter()
            .map(|q| q.r - (fit.0 + fit.1 * (q.s - s0)))
            .collect();
        let mut abs: Vec<f64> = res
            .iter()
            .zip(&healthy)
            .filter(|(_, h)| **h)
            .map(|(r, _)| r.abs())
            .collect();
        scatter = 1.4826 * median(&mut abs);
        let next: Vec<bool> = res
            .iter()
            .zip(p)
            .map(|(r, q)| {
                let base = fit.0 + fit.1 * (q.s - s0);
                *r >= -(o.outlier_k * scatter + o.below * base)
                    && *r <= o.outlier_k * scatter + o.above * base
            })
            .collect();
        if next == healthy || next.iter().filter(|h| **h).count() < min_healthy {
            break;
        }
        healthy = next;
        fit = line_fit(
            p.iter()
                .zip(&healthy)
                .filter(|(_, h)| **h)
                .map(|(q, _)| (q.s - s0, q.r)),
        )
        .expect("at least three healthy samples");
    }
    Reference {
        a: fit.0 - fit.1 * s0,
        b: fit.1,
        scatter,
        healthy: healthy.iter().filter(|h| **h).count(),
    }
}

/// The lesions of one branch (stages 2 and 3), proximal first.
pub fn grade_branch(branch: &Branch, o: &GradingOptions) -> (Reference, Vec<Lesion>) {
    let rf = reference(branch, o);
    let p = &branch.samples;
    // the depth below the reference beyond the threshold, > 0 inside a lesion
    let excess: Vec<f64> = p
        .iter()
        .map(|q| {
            let r_ref = rf.at(q.s);
            (r_ref - q.r) - (o.shoulder * r_ref).max(3.0 * rf.scatter)
        })
        .collect();
    let mut lesions = Vec::new();
    let mut i = 0;
    while i < p.len() {
        if excess[i] <= 0.0 {
            i += 1;
            continue;
        }
        let start = i;
        while i < p.len() && excess[i] > 0.0 {
            i += 1;
        }
        let end = i - 1;
        // the ends where the excess crosses zero, linearly between samples
        let cross = |a: usize, b: usize| {
            let (ea, eb) = (excess[a], excess[b]);
            p[a].s + (p[b].s - p[a].s) * ea / (ea - eb)
        };
        let s_start = if start > 0 {
            cross(start - 1, start)
        } else {
            p[0].s
        };
        let s_end = if end + 1 < p.len() {
            cross(end, end + 1)
        } else {
            p[end].s
        };
        let k = (start..=end)
            .min_by(|&a, &b| (p[a].r / rf.at(p[a].s)).total_cmp(&(p[b].r / rf.at(p[b].s))))
            .expect("a non-empty run");
        let rd = 2.0 * rf.at(p[k].s);
        let mld = 2.0 * p[k].r;
        let ds = 1.0 - mld / rd;
        if ds >= o.min_ds {
            lesions.push(Lesion {
                branch: branch.id,
                s_start,
                s_end,
                s_mld: p[k].s,
                x_mld: p[k].x,
                mld,
                reference_diameter: rd,
                ds,
                area_stenosis: 1.0 - (1.0 - ds) * (1.0 - ds),
            });
        }
    }
    (rf, lesions)
}

/// Every lesion of the tree, branch by branch (root first), proximal first on each.
pub fn grade(c: &Centerline, o: &GradingOptions) -> Vec<Lesion> {
    c.branches
        .iter()
        .flat_map(|b| grade_branch(b, o).1)
        .collect()
}
