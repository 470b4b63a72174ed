//! Lesion geometry: the wall radius R(z) of an axisymmetric vessel with a stenosis.
//!
//! The vessel runs along z from the inlet (z = 0) to the outlet (z = L). It has a straight
//! (optionally linearly tapered) part of radius R0, a lesion of length Ls centred at zc, and
//! straight lengths upstream and downstream. Three lesion shapes:
//! - `cosine`: R = R0 [1 − δ ½(1 + cos(2π(z − zc)/Ls))], δ from the severity and its kind
//!   (`area`: δ = 1 − √(1 − S); `diameter`: δ = S);
//! - `irregular`: the cosine lesion minus a periodic ripple under the same envelope,
//!   ε R0 ½(1 + cos(2π(z − zc)/Ls)) sin(2πN(z − zc)/Ls). The seed paper calibrates the ripple height
//!   to a coronary cast and assumes a periodic shape; the defaults ε = 0.05, N = 6 follow it;
//! - `table`: a measured radius profile R(z) (e.g. from CT), linearly interpolated.

use std::f64::consts::PI;

pub use crate::severity::SeverityKind;

/// Lesion shape.
#[derive(Debug, Clone, PartialEq)]
pub enum LesionShape {
    /// Smooth cosine lesion.
    Cosine,
    /// Cosine lesion with a periodic surface irregularity.
    Irregular {
        /// Ripple amplitude ε as a fraction of R0 (dimensionless).
        amplitude: f64,
        /// Number of ripples N over the lesion length.
        ripples: u32,
    },
    /// Tabulated wall radius: (z [m] from the inlet, R [m]) pairs, strictly increasing in z and
    /// covering the whole vessel; linearly interpolated.
    Table(Vec<(f64, f64)>),
}

/// An axisymmetric vessel with one lesion. All lengths in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct Vessel {
    /// Inlet radius R0 [m].
    pub radius: f64,
    /// Outlet radius of the straight vessel (taper) [m]; equal to `radius` for no taper.
    pub outlet_radius: f64,
    /// Straight length before the lesion [m].
    pub upstream: f64,
    /// Lesion length Ls [m].
    pub lesion_length: f64,
    /// Straight length after the lesion [m].
    pub downstream: f64,
    /// Severity S (0 < S < 1), see `severity_kind`.
    pub severity: f64,
    /// Meaning of `severity`.
    pub severity_kind: SeverityKind,
    /// Lesion shape.
    pub shape: LesionShape,
}

/// Why a geometry is not usable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// A length or radius is not positive and finite.
    #[error("{field} must be positive and finite, got {value}")]
    NotPositive {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// The severity is outside (0, 1).
    #[error("severity must be in (0, 1), got {0}")]
    Severity(f64),
    /// The irregularity makes the radius non-positive somewhere.
    #[error("irregularity_amplitude {0} closes the lumen (radius ≤ 0 in the lesion)")]
    Irregularity(f64),
    /// The table is not a single-valued function of z.
    #[error("radius table is not single-valued: z must increase strictly (row {row}, z = {z} m)")]
    TableNotSingleValued {
        /// Row index (0-based).
        row: usize,
        /// z at that row [m].
        z: f64,
    },
    /// The table has too few rows or non-positive radii.
    #[error("radius table: {0}")]
    Table(String),
}

impl Vessel {
    /// Total length L [m].
    pub fn length(&self) -> f64 {
        match &self.shape {
            LesionShape::Table(t) => t.last().map_or(0.0, |p| p.0) - t.first().map_or(0.0, |p| p.0),
            _ => self.upstream + self.lesion_length + self.downstream,
        }
    }

    /// Lesion centre zc [m] from the inlet (for a table: the position of the smallest radius).
    pub fn lesion_centre(&self) -> f64 {
        match &self.shape {
            LesionShape::Table(t) => {
                let z0 = t[0].0;
                t.iter()
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map_or(0.0, |p| p.0 - z0)
            }
            _ => self.upstream + 0.5 * self.lesion_length,
        }
    }

    /// Checks every field; the error names the field and the broken constraint.
    pub fn validate(&self) -> Result<(), GeometryError> {
        let pos = |field, value: f64| {
            if value > 0.0 && value.is_finite() {
                Ok(())
            } else {
                Err(GeometryError::NotPositive { field, value })
            }
        };
        let nonneg = |field, value: f64| {
            if value >= 0.0 && value.is_finite() {
                Ok(())
            } else {
                Err(GeometryError::NotPositive { field, value })
            }
        };
        if let LesionShape::Table(t) = &self.shape {
            if t.len() < 2 {
                return Err(GeometryError::Table("needs at least two rows".into()));
            }
            for (k, w) in t.windows(2).enumerate() {
                if !(w[1].0 > w[0].0) {
                    return Err(GeometryError::TableNotSingleValued {
                        row: k + 1,
                        z: w[1].0,
                    });
                }
            }
            if let Some((k, p)) = t
                .iter()
                .enumerate()
                .find(|(_, p)| !(p.1 > 0.0 && p.1.is_finite()))
            {
                return Err(GeometryError::Table(format!(
                    "radius must be positive (row {k}, R = {} m)",
                    p.1
                )));
            }
            return Ok(());
        }
        pos("radius", self.radius)?;
        pos("outlet_radius", self.outlet_radius)?;
        nonneg("upstream", self.upstream)?;
        pos("lesion_length", self.lesion_length)?;
        nonneg("downstream", self.downstream)?;
        if !(self.severity > 0.0 && self.severity < 1.0) {
            return Err(GeometryError::Severity(self.severity));
        }
        if let LesionShape::Irregular { amplitude, .. } = self.shape {
            if !(amplitude >= 0.0 && amplitude.is_finite()) {
                return Err(GeometryError::NotPositive {
                    field: "irregularity_amplitude",
                    value: amplitude,
                });
            }
            let n = 2000;
            for k in 0..=n {
                let z = self.upstream + self.lesion_length * k as f64 / n as f64;
                if self.wall_radius(z) <= 0.0 {
                    return Err(GeometryError::Irregularity(amplitude));
                }
            }
        }
        Ok(())
    }

    /// Wall radius R(z) [m] at axial position z [m] from the inlet.
    pub fn wall_radius(&self, z: f64) -> f64 {
        if let LesionShape::Table(t) = &self.shape {
            let z = z + t[0].0;
            let k = t.partition_point(|p| p.0 <= z).clamp(1, t.len() - 1);
            let (a, b) = (t[k - 1], t[k]);
            let s = ((z - a.0) / (b.0 - a.0)).clamp(0.0, 1.0);
            return a.1 + s * (b.1 - a.1);
        }
        let l = self.length();
        let base = self.radius + (self.outlet_radius - self.radius) * (z / l).clamp(0.0, 1.0);
        let x = z - self.lesion_centre();
        if x.abs() > 0.5 * self.lesion_length {
            return base;
        }
        let envelope = 0.5 * (1.0 + (2.0 * PI * x / self.lesion_length).cos());
        let delta = self.severity_kind.radius_reduction(self.severity);
        let mut r = base - self.radius * delta * envelope;
        if let LesionShape::Irregular { amplitude, ripples } = self.shape {
            r -= amplitude
                * self.radius
                * envelope
                * (2.0 * PI * ripples as f64 * x / self.lesion_length).sin();
        }
        r
    }

    /// The minimal lumen: where the wall radius is smallest and that radius [m]. Cosine: the
    /// throat. Irregular: the ripple cuts below the throat beside it, found by sampling the
    /// lesion at 64 points per ripple and refining the best sample by golden-section search
    /// (to 1e-12 of the lesion length). Table: its smallest row.
    pub fn minimal_lumen(&self) -> (f64, f64) {
        match &self.shape {
            LesionShape::Table(t) => {
                let z0 = t[0].0;
                t.iter()
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map_or((0.0, 0.0), |p| (p.0 - z0, p.1))
            }
            LesionShape::Cosine => {
                let zc = self.lesion_centre();
                (zc, self.wall_radius(zc))
            }
            LesionShape::Irregular { ripples, .. } => {
                let (z0, ls) = (self.upstream, self.lesion_length);
                let n = 64 * (*ripples).max(1) as usize;
                let h = ls / n as f64;
                let best = (0..=n)
                    .map(|k| z0 + k as f64 * h)
                    .min_by(|a, b| self.wall_radius(*a).total_cmp(&self.wall_radius(*b)))
                    .unwrap_or(z0);
                let (mut a, mut b) = ((best - h).max(z0), (best + h).min(z0 + ls));
                let g = 0.5 * (5f64.sqrt() - 1.0);
                while b - a > 1e-12 * ls {
                    let (c, d) = (b - g * (b - a), a + g * (b - a));
                    if self.wall_radius(c) < self.wall_radius(d) {
                        b = d;
                    } else {
                        a = c;
                    }
                }
                let z = 0.5 * (a + b);
                (z, self.wall_radius(z))
            }
        }
    }

    /// The irregular lesion with its envelope made shallower so that its minimal lumen equals
    /// the smooth lesion's throat R0 (1 − δ) (`irregularity_reference = "mla"`): the ripple
    /// stays, the severity (in its kind) becomes the envelope's whose ripple's narrowest lumen
    /// is the smooth throat, found by bisection to 1e-13 R0. Any other shape comes back as it
    /// is.
    pub fn with_smooth_minimal_lumen(&self) -> Vessel {
        if !matches!(self.shape, LesionShape::Irregular { .. }) {
            return self.clone();
        }
        let delta = self.severity_kind.radius_reduction(self.severity);
        let target = self.radius * (1.0 - delta);
        let with_delta = |d: f64| {
            let mut v = self.clone();
            v.severity = match self.severity_kind {
                SeverityKind::Diameter => d,
                SeverityKind::Area => 1.0 - (1.0 - d) * (1.0 - d),
            };
            v
        };
        // the minimal lumen shrinks as δ grows: bisect on δ ∈ (0, δ]
        let (mut lo, mut hi) = (0.0, delta);
        while hi - lo > 1e-13 {
            let mid = 0.5 * (lo + hi);
            if with_delta(mid).minimal_lumen().1 > target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        with_delta(0.5 * (lo + hi))
    }

    /// Reference diameter D = 2 R0 [m] (for a table: twice the inlet radius).
    pub fn diameter(&self) -> f64 {
        match &self.shape {
            LesionShape::Table(t) => 2.0 * t[0].1,
            _ => 2.0 * self.radius,
        }
    }

    /// Reads a radius table from CSV text: two columns z [m], R [m] (a header line is skipped).
    pub fn parse_table(text: &str) -> Result<Vec<(f64, f64)>, GeometryError> {
        let mut rows = Vec::new();
        for (k, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let mut it = line.split([',', ';', '\t', ' ']).filter(|s| !s.is_empty());
            let a = it.next().and_then(|s| s.trim().parse::<f64>().ok());
            let b = it.next().and_then(|s| s.trim().parse::<f64>().ok());
            match (a, b) {
                (Some(z), Some(r)) => rows.push((z, r)),
                _ if k == 0 && rows.is_empty() => continue,
                _ => {
                    return Err(GeometryError::Table(format!(
                        "line {} is not two numbers z, R",
                        k + 1
                    )))
                }
            }
        }
        Ok(rows)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vessel(kind: SeverityKind, s: f64, shape: LesionShape) -> Vessel {
        Vessel {
            radius: 1.5e-3,
            outlet_radius: 1.5e-3,
            upstream: 15e-3,
            lesion_length: 6e-3,
            downstream: 45e-3,
            severity: s,
            severity_kind: kind,
            shape,
        }
    }

    /// The minimal lumen: the throat of a cosine lesion; for the seed's irregular lesion
    /// (ε = 0.05, N = 6) the golden-section value against a brute-force scan of 10⁶ points (a
    /// second method), below the throat radius — its minimal lumen area is 11–15 % under the
    /// smooth lesion's at 40/50/70 % area (the figure the physiology issue quotes) — and never
    /// more than 1e-12 R0 above any scanned point.
    #[test]
    fn minimal_lumen_of_smooth_and_irregular_lesions() {
        let v = vessel(SeverityKind::Area, 0.7, LesionShape::Cosine);
        let (z, r) = v.minimal_lumen();
        assert_eq!(z, v.lesion_centre());
        assert!((r / 1.5e-3 - 0.3f64.sqrt()).abs() < 1e-14);
        for s in [0.4, 0.5, 0.7] {
            let smooth = vessel(SeverityKind::Area, s, LesionShape::Cosine)
                .minimal_lumen()
                .1;
            let shape = LesionShape::Irregular {
                amplitude: 0.05,
                ripples: 6,
            };
            let v = vessel(SeverityKind::Area, s, shape);
            let (z, r) = v.minimal_lumen();
            let n = 1_000_000;
            let scan = (0..=n)
                .map(|k| v.wall_radius(v.upstream + v.lesion_length * k as f64 / n as f64))
                .fold(f64::INFINITY, f64::min);
            assert!(r <= scan + 1e-12 * 1.5e-3, "{s}: {r} vs scan {scan}");
            assert!(r > scan - 1e-9 * 1.5e-3, "{s}: {r} vs scan {scan}");
            assert!((v.wall_radius(z) - r).abs() < 1e-18);
            let mla_ratio = (r / smooth).powi(2);
            assert!(
                (0.85..0.89).contains(&mla_ratio),
                "{s}: MLA ratio {mla_ratio}"
            );
        }
    }

    /// `irregularity_reference = "mla"`: the irregular lesion made to the smooth lesion's
    /// minimal lumen (to 1e-9 R0), with a shallower envelope and the same ripple; a cosine
    /// lesion is unchanged.
    #[test]
    fn an_irregular_lesion_matched_to_the_smooth_minimal_lumen() {
        for (kind, s) in [(SeverityKind::Area, 0.7), (SeverityKind::Diameter, 0.5)] {
            let smooth = vessel(kind, s, LesionShape::Cosine);
            assert_eq!(smooth.with_smooth_minimal_lumen(), smooth);
            let shape = LesionShape::Irregular {
                amplitude: 0.05,
                ripples: 6,
            };
            let v = vessel(kind, s, shape.clone()).with_smooth_minimal_lumen();
            let r = v.minimal_lumen().1;
            assert!((r - smooth.minimal_lumen().1).abs() < 1e-9 * 1.5e-3, "{r}");
            assert!(v.severity < s && v.severity_kind == kind && v.shape == shape);
        }
    }

    /// Throat radius from the definitions: area severity 0.75 halves the radius; diameter
    /// severity 0.293 gives ≈ 50 % area (analytic).
    #[test]
    fn throat_radius_matches_severity_definition() {
        let v = vessel(SeverityKind::Area, 0.75, LesionShape::Cosine);
        let zc = v.lesion_centre();
        assert!((v.wall_radius(zc) - 0.75e-3).abs() < 1e-15);
        assert_eq!(v.wall_radius(1e-3), 1.5e-3);
        let v = vessel(SeverityKind::Diameter, 0.2929, LesionShape::Cosine);
        let area = (v.wall_radius(zc) / 1.5e-3).powi(2);
        assert!((1.0 - area - 0.5).abs() < 1e-3);
    }

    /// The ripple vanishes at the centre and the ends, so the throat and straight parts are the
    /// same as the smooth lesion, and it is nonzero in between.
    #[test]
    fn irregular_shares_envelope() {
        let c = vessel(SeverityKind::Area, 0.5, LesionShape::Cosine);
        let i = vessel(
            SeverityKind::Area,
            0.5,
            LesionShape::Irregular {
                amplitude: 0.05,
                ripples: 6,
            },
        );
        let zc = c.lesion_centre();
        assert!((c.wall_radius(zc) - i.wall_radius(zc)).abs() < 1e-15);
        assert!((c.wall_radius(zc + 3e-3) - i.wall_radius(zc + 3e-3)).abs() < 1e-15);
        let zq = zc + 0.25e-3;
        assert!((c.wall_radius(zq) - i.wall_radius(zq)).abs() > 1e-6);
    }

    /// A linear taper runs from R0 at the inlet to the outlet radius, with the lesion cut into
    /// the local radius (R0 δ deep).
    #[test]
    fn taper_is_linear() {
        let mut v = vessel(SeverityKind::Area, 0.75, LesionShape::Cosine);
        v.outlet_radius = 1.2e-3;
        let l = v.length();
        assert!((v.wall_radius(l) - 1.2e-3).abs() < 1e-15);
        assert!((v.wall_radius(0.5 * l) - 1.35e-3).abs() < 1e-15);
        let zc = v.lesion_centre();
        let base = 1.5e-3 + (1.2e-3 - 1.5e-3) * zc / l;
        assert!((v.wall_radius(zc) - (base - 0.75e-3)).abs() < 1e-15);
    }

    /// Validation names the broken constraint; a table with decreasing z is rejected.
    #[test]
    fn validation() {
        assert_eq!(
            vessel(SeverityKind::Area, 1.0, LesionShape::Cosine).validate(),
            Err(GeometryError::Severity(1.0))
        );
        let t = Vessel::parse_table("z,R\n0,1e-3\n1e-3,0.9e-3\n0.5e-3,1e-3\n").unwrap();
        let v = vessel(SeverityKind::Area, 0.5, LesionShape::Table(t));
        assert!(matches!(
            v.validate(),
            Err(GeometryError::TableNotSingleValued { row: 2, .. })
        ));
        let t = Vessel::parse_table("0,1e-3\n1e-3,0.5e-3\n2e-3,1e-3\n").unwrap();
        let v = vessel(SeverityKind::Area, 0.5, LesionShape::Table(t));
        v.validate().unwrap();
        assert!((v.wall_radius(0.5e-3) - 0.75e-3).abs() < 1e-15);
        assert!((v.lesion_centre() - 1e-3).abs() < 1e-15);
    }
}
