//! The rows of the study's result tables.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

pub use crate::severity::SeverityKind;

/// Blood rheology of a 2D lesion run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Rheology {
    /// Constant viscosity.
    Newtonian,
    /// Power-law shear thinning.
    PowerLaw,
    /// Carreau–Yasuda shear thinning.
    CarreauYasuda,
    /// Casson yield-stress fluid.
    Casson,
}

/// Lesion surface of a 2D lesion run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Geometry {
    /// Smooth analytical profile.
    Smooth,
    /// The smooth profile with periodic surface irregularities.
    Irregular,
}

/// An unknown name given for one of the enums above.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{found}` is not one of {expected}")]
pub struct UnknownName {
    /// The text that was given.
    pub found: String,
    /// The accepted names, comma separated.
    pub expected: &'static str,
}

macro_rules! named_enum {
    ($ty:ident, $expected:literal, [$(($var:ident, $name:literal, $label:literal)),+ $(,)?]) => {
        impl $ty {
            /// Every variant, in the order tables and figures use.
            pub const ALL: &'static [$ty] = &[$($ty::$var),+];

            /// The name used in CSV files and config (the serde name).
            pub fn name(self) -> &'static str {
                match self { $($ty::$var => $name),+ }
            }

            /// The name used in figure legends and axis titles.
            pub fn label(self) -> &'static str {
                match self { $($ty::$var => $label),+ }
            }
        }

        impl fmt::Display for $ty {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.name())
            }
        }

        impl FromStr for $ty {
            type Err = UnknownName;

            fn from_str(s: &str) -> Result<Self, Self::Err> {
                match s {
                    $($name => Ok($ty::$var),)+
                    _ => Err(UnknownName { found: s.to_owned(), expected: $expected }),
                }
            }
        }
    };
}

named_enum!(
    SeverityKind,
    "area, diameter",
    [
        (Area, "area", "area reduction"),
        (Diameter, "diameter", "diameter reduction"),
    ]
);
named_enum!(
    Rheology,
    "newtonian, power-law, carreau-yasuda, casson",
    [
        (Newtonian, "newtonian", "Newtonian"),
        (PowerLaw, "power-law", "Power law"),
        (CarreauYasuda, "carreau-yasuda", "Carreau–Yasuda"),
        (Casson, "casson", "Casson"),
    ]
);
named_enum!(
    Geometry,
    "smooth, irregular",
    [
        (Smooth, "smooth", "smooth"),
        (Irregular, "irregular", "irregular"),
    ]
);

/// The result of one study case: one severity, rheology and lesion geometry.
///
/// Pressures are in mmHg because this is a presentation row (the column names say so); the
/// solvers work in Pa and convert with [`crate::units::pa_to_mmhg`] when filling it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StudyCase {
    /// Stenosis severity as a fraction in [0, 1) (0.4 for 40 %).
    pub severity: f64,
    /// What [`Self::severity`] measures.
    pub severity_kind: SeverityKind,
    /// Blood rheology of the 2D run.
    pub rheology: Rheology,
    /// Lesion surface of the 2D run.
    pub geometry: Geometry,
    /// Fractional flow reserve, hyperaemic mean P_d / mean P_a (dimensionless).
    pub ffr: f64,
    /// Instantaneous wave-free ratio at rest (dimensionless).
    pub ifr: f64,
    /// Mean pressure drop P_a − P_d over whole beats [mmHg].
    pub dp_mean_mmhg: f64,
    /// Peak pressure drop P_a − P_d [mmHg].
    pub dp_peak_mmhg: f64,
    /// Mean proximal pressure P_a [mmHg].
    pub pa_mean_mmhg: f64,
    /// Mean distal pressure P_d [mmHg].
    pub pd_mean_mmhg: f64,
    /// The minimal lumen of the 2D lesion: its diameter [mm] and area [mm²] and the diameter
    /// and area stenosis they give against the vessel's reference diameter (for an irregular
    /// lesion tighter than its outline's severity; see
    /// [`MinimalLumen`](crate::stenosis2d::MinimalLumen)).
    pub lumen: Lumen,
    /// Wall-clock time the case took [s].
    pub wall_s: f64,
}

/// The minimal lumen columns of `study.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Lumen {
    /// Minimal lumen diameter MLD [mm].
    pub mld_mm: f64,
    /// Minimal lumen area MLA [mm²].
    pub mla_mm2: f64,
    /// Diameter stenosis of the minimal lumen, 1 − MLD / D (fraction).
    pub mld_diameter_stenosis: f64,
    /// Area stenosis of the minimal lumen, 1 − MLA / A0 (fraction).
    pub mla_area_stenosis: f64,
}

impl From<crate::stenosis2d::MinimalLumen> for Lumen {
    fn from(m: crate::stenosis2d::MinimalLumen) -> Self {
        Lumen {
            mld_mm: m.mld_mm,
            mla_mm2: m.mla_mm2,
            mld_diameter_stenosis: m.diameter_stenosis,
            mla_area_stenosis: m.area_stenosis,
        }
    }
}

impl StudyCase {
    /// What identifies the case in a study (severity, its kind, rheology, geometry), e.g. to
    /// skip cases already in a saved `study.csv` when a study resumes.
    pub fn key(&self) -> CaseKey {
        CaseKey::new(
            self.severity,
            self.severity_kind,
            self.rheology,
            self.geometry,
        )
    }
}

/// The identity of a study case; equal when the severity is the same f64 (bit for bit, with
/// `-0.0` taken as `0.0`) and kind, rheology and geometry match. Hashable, for sets of done cases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct CaseKey {
    severity_bits: u64,
    /// What the severity measures.
    pub severity_kind: SeverityKind,
    /// Blood rheology.
    pub rheology: Rheology,
    /// Lesion surface.
    pub geometry: Geometry,
}

impl CaseKey {
    /// The key of a case with these parameters (severity as a fraction).
    pub fn new(
        severity: f64,
        severity_kind: SeverityKind,
        rheology: Rheology,
        geometry: Geometry,
    ) -> Self {
        let severity = if severity == 0.0 { 0.0 } else { severity };
        CaseKey {
            severity_bits: severity.to_bits(),
            severity_kind,
            rheology,
            geometry,
        }
    }

    /// The severity as a fraction.
    pub fn severity(&self) -> f64 {
        f64::from_bits(self.severity_bits)
    }
}

/// One row of the seed's Table 1: what the 1D network gives the lesion model at one severity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Table1Row {
    /// Stenosis severity as a fraction in [0, 1).
    pub severity: f64,
    /// What [`Self::severity`] measures.
    pub severity_kind: SeverityKind,
    /// Mean pressure at the lesion outlet from the 1D model [mmHg] (the 2D outlet condition).
    pub outlet_pressure_mmhg: f64,
    /// Mean flow at the lesion inlet from the 1D model [mL/s].
    pub inlet_flow_mean_ml_s: f64,
}

/// Severity as a percentage string for labels: 0.4 → "40 %", 0.425 → "42.5 %".
pub(crate) fn percent_label(severity: f64) -> String {
    let pct = severity * 100.0;
    let rounded = (pct * 10.0).round() / 10.0;
    if (rounded - rounded.round()).abs() < 1e-9 {
        format!("{:.0} %", rounded)
    } else {
        format!("{:.1} %", rounded)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_match_serde() {
        for r in Rheology::ALL {
            assert_eq!(r.name().parse::<Rheology>().unwrap(), *r);
            assert_eq!(
                serde_json::to_string(r).unwrap(),
                format!("\"{}\"", r.name())
            );
        }
        for g in Geometry::ALL {
            assert_eq!(g.name().parse::<Geometry>().unwrap(), *g);
            assert_eq!(
                serde_json::to_string(g).unwrap(),
                format!("\"{}\"", g.name())
            );
        }
        for k in SeverityKind::ALL {
            assert_eq!(k.name().parse::<SeverityKind>().unwrap(), *k);
            assert_eq!(
                serde_json::to_string(k).unwrap(),
                format!("\"{}\"", k.name())
            );
        }
        let e = "Power-Law".parse::<Rheology>().unwrap_err();
        assert_eq!(e.found, "Power-Law");
    }

    #[test]
    fn case_keys_identify_cases() {
        use std::collections::HashSet;
        let a = CaseKey::new(0.4, SeverityKind::Area, Rheology::Casson, Geometry::Smooth);
        let b = CaseKey::new(
            0.4,
            SeverityKind::Area,
            Rheology::Casson,
            Geometry::Irregular,
        );
        let c = CaseKey::new(0.5, SeverityKind::Area, Rheology::Casson, Geometry::Smooth);
        let set: HashSet<CaseKey> = [a, b, a].into_iter().collect();
        assert_eq!(set.len(), 2);
        assert!(!set.contains(&c));
        assert_eq!(a.severity(), 0.4);
        let z = CaseKey::new(-0.0, SeverityKind::Area, Rheology::Casson, Geometry::Smooth);
        assert_eq!(
            z,
            CaseKey::new(0.0, SeverityKind::Area, Rheology::Casson, Geometry::Smooth)
        );
    }

    #[test]
    fn percent_labels() {
        assert_eq!(percent_label(0.4), "40 %");
        assert_eq!(percent_label(0.7), "70 %");
        assert_eq!(percent_label(0.425), "42.5 %");
    }
}
