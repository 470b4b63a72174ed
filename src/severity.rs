//! Stenosis severity: a number is meaningless without its kind. A 40/50/70 % *area* reduction is a
//! 22.5/29.3/45.2 % *diameter* reduction, so every input that takes a severity also takes a
//! [`SeverityKind`], and every output echoes it. One type serves the 1D network, the 2D lesion
//! model and the study tables.

use serde::{Deserialize, Serialize};

/// Which quantity a stenosis severity S refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SeverityKind {
    /// Fraction of lumen area removed at the throat: S = 1 − A_min/A_ref = 1 − (R_min/R0)².
    Area,
    /// Fraction of lumen diameter removed at the throat: S = 1 − D_min/D_ref = 1 − R_min/R0.
    Diameter,
}

impl SeverityKind {
    /// Relative radius (= diameter) reduction δ = 1 − R_min/R0 at the throat for severity `s`.
    pub fn radius_reduction(self, s: f64) -> f64 {
        match self {
            SeverityKind::Area => 1.0 - (1.0 - s).sqrt(),
            SeverityKind::Diameter => s,
        }
    }

    /// Relative area reduction 1 − A_min/A_ref at the throat for severity `s`.
    pub fn area_reduction(self, s: f64) -> f64 {
        let d = self.radius_reduction(s);
        1.0 - (1.0 - d) * (1.0 - d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The conversions quoted in the module docs: 40/50/70 % area ≈ 22.5/29.3/45.2 % diameter,
    /// and both directions are inverse to each other.
    #[test]
    fn area_and_diameter_conversions() {
        for (a, d) in [(0.4, 0.2254), (0.5, 0.2929), (0.7, 0.4523)] {
            assert!((SeverityKind::Area.radius_reduction(a) - d).abs() < 1e-4);
            let back =
                SeverityKind::Diameter.area_reduction(SeverityKind::Area.radius_reduction(a));
            assert!((back - a).abs() < 1e-12);
        }
        assert_eq!(SeverityKind::Diameter.radius_reduction(0.3), 0.3);
        assert_eq!(
            serde_json::to_string(&SeverityKind::Diameter).unwrap(),
            "\"diameter\""
        );
    }
}
