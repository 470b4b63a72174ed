//! The one-screen summary table printed at the end of a study.

use std::fmt::Write as _;

use super::types::{percent_label, Geometry, Rheology, StudyCase, Table1Row};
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
/// four lines of header and footer, so the default 24-case study fits a screen. The flags test
/// the unrounded value: 0.8004 prints as `0.800` unflagged, 0.7996 as `0.800*`.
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

/// The seed's Table 1 as fixed-width text: per severity, the 1D model's outlet pressure (the
/// 2D outlet condition) and mean inlet flow, sorted by severity.
pub fn table1_text(rows: &[Table1Row]) -> String {
    let mut sorted: Vec<&Table1Row> = rows.iter().collect();
    sorted.sort_by(|a, b| {
        a.severity_kind
            .cmp(&b.severity_kind)
            .then(a.severity.total_cmp(&b.severity))
    });
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<10} {:<20} {:>22} {:>22}",
        "severity", "kind", "outlet pressure [mmHg]", "mean inlet flow [mL/s]"
    );
    let _ = writeln!(out, "{}", "-".repeat(77));
    for r in sorted {
        let _ = writeln!(
            out,
            "{:<10} {:<20} {:>22.3} {:>22.3}",
            percent_label(r.severity),
            r.severity_kind.label(),
            r.outlet_pressure_mmhg,
            r.inlet_flow_mean_ml_s
        );
    }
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
    fn table1_text_is_sorted_by_severity() {
        use crate::study::output::SeverityKind;
        let row = |severity, p| Table1Row {
            severity,
            severity_kind: SeverityKind::Area,
            outlet_pressure_mmhg: p,
            inlet_flow_mean_ml_s: 1.0,
        };
        let text = table1_text(&[row(0.7, 93.303), row(0.4, 106.154)]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4);
        assert!(
            lines[2].starts_with("40 %") && lines[2].contains("106.154"),
            "{text}"
        );
        assert!(
            lines[3].starts_with("70 %") && lines[3].contains("93.303"),
            "{text}"
        );
        assert!(lines[3].contains("area reduction"));
    }

    #[test]
    fn cut_offs_are_inclusive() {
        assert!(ffr_flagged(FFR_CUTOFF));
        assert!(!ffr_flagged(0.800_000_1));
        assert!(ifr_flagged(IFR_CUTOFF));
        assert!(!ifr_flagged(0.890_000_1));
        assert!(!ffr_flagged(f64::NAN));
    }
}
