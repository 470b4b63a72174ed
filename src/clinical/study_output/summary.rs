//! The one-screen summary table printed at the end of a study.

use std::fmt::Write as _;

use super::types::{percent_label, Geometry, Rheology, StudyCase};
use crate::clinical::{FFR_CUTOFF, IFR_CUTOFF};

/// `true` when an FFR is functionally significant (≤ [`FFR_CUTOFF`]).
pub fn ffr_flagged(ffr: f64) -> bool {
    ffr <= FFR_CUTOFF
}

/// `true` when an iFR is functionally significant (≤ [`IFR_CUTOFF`]).
pub fn ifr_flagged(ifr: f64) -> bool {
    ifr <= IFR_CUTOFF
}

/// A fixed-width plain-text table of every case, sorted by severity, rheology and geometry:
/// FFR, iFR and mean ΔP, with `*` after an FFR ≤ 0.80 or an iFR ≤ 0.89. One line per case plus
/// four lines of header and footer, so the default 24-case study fits a screen.
pub fn summary_table(cases: &[StudyCase]) -> String {
    let mut sorted: Vec<&StudyCase> = cases.iter().collect();
    sorted.sort_by(|a, b| {
        a.severity_kind
            .cmp(&b.severity_kind)
            .then(a.severity.total_cmp(&b.severity))
            .then(rank(Rheology::ALL, a.rheology).cmp(&rank(Rheology::ALL, b.rheology)))
            .then(rank(Geometry::ALL, a.geometry).cmp(&rank(Geometry::ALL, b.geometry)))
    });
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<10} {:<10} {:<15} {:<10} {:>8} {:>8} {:>15}",
        "severity", "kind", "rheology", "geometry", "FFR", "iFR", "ΔP mean [mmHg]"
    );
    let _ = writeln!(out, "{}", "-".repeat(82));
    for c in sorted {
        let _ = writeln!(
            out,
            "{:<10} {:<10} {:<15} {:<10} {:>8} {:>8} {:>15.2}",
            percent_label(c.severity),
            c.severity_kind.name(),
            c.rheology.name(),
            c.geometry.name(),
            flagged(c.ffr, ffr_flagged(c.ffr)),
            flagged(c.ifr, ifr_flagged(c.ifr)),
            c.dp_mean_mmhg
        );
    }
    let _ = writeln!(out, "{}", "-".repeat(82));
    let _ = writeln!(
        out,
        "* functionally significant: FFR ≤ {FFR_CUTOFF:.2}, iFR ≤ {IFR_CUTOFF:.2} ({} case(s))",
        cases
            .iter()
            .filter(|c| ffr_flagged(c.ffr) || ifr_flagged(c.ifr))
            .count()
    );
    out
}

fn flagged(value: f64, flag: bool) -> String {
    format!("{value:.3}{}", if flag { "*" } else { " " })
}

fn rank<T: PartialEq>(all: &[T], x: T) -> usize {
    all.iter().position(|y| *y == x).unwrap_or(all.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cut_offs_are_inclusive() {
        assert!(ffr_flagged(FFR_CUTOFF));
        assert!(!ffr_flagged(0.800_000_1));
        assert!(ifr_flagged(IFR_CUTOFF));
        assert!(!ifr_flagged(0.890_000_1));
        assert!(!ffr_flagged(f64::NAN));
    }
}
