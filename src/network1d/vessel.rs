//! Vessel geometry and wall: the description of one segment as given in a network file
//! ([`VesselSpec`]), the analytic cosine stenosis ([`CosineStenosis`]) and the sampled
//! reference state along the segment ([`VesselProfile`]); hyperaemia of the vessels' outlets
//! ([`dilate`]).

use serde::{Deserialize, Serialize};

use super::boundary::Outlet;
use super::tube;

pub use crate::severity::SeverityKind;

/// Cosine-shaped reduction of the reference radius over part of a (possibly tapered) segment:
/// `r0(x) = r_taper(x) · (1 − δ (1 + cos(2π (x − x_c)/ℓ)) / 2)` for `|x − x_c| ≤ ℓ/2`, where δ is
/// the diameter severity (converted from the area severity by `δ = 1 − √(1 − S_area)`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CosineStenosis {
    /// Position of the throat, measured from the vessel inlet [m], in (0, L).
    pub centre: f64,
    /// Length of the narrowed region ℓ [m], > 0; the region must lie inside the vessel.
    pub length: f64,
    /// Severity as a fraction in [0, 1) of the quantity named by `kind`.
    pub severity: f64,
    /// Whether `severity` is an area or a diameter reduction.
    pub kind: SeverityKind,
}

impl CosineStenosis {
    /// Diameter (equivalently radius) reduction fraction δ at the throat.
    pub fn diameter_severity(&self) -> f64 {
        self.kind.radius_reduction(self.severity)
    }

    /// Area reduction fraction at the throat.
    pub fn area_severity(&self) -> f64 {
        self.kind.area_reduction(self.severity)
    }

    /// Radius factor (≤ 1) at position `x` [m] from the inlet.
    pub fn radius_factor(&self, x: f64) -> f64 {
        let s = x - self.centre;
        if s.abs() > 0.5 * self.length {
            return 1.0;
        }
        let d = self.diameter_severity();
        1.0 - d * 0.5 * (1.0 + (2.0 * std::f64::consts::PI * s / self.length).cos())
    }
}

/// One arterial segment as written in a network file (SI units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VesselSpec {
    /// Unique name, used in probe column names (`<name>.mid.p`).
    pub name: String,
    /// Label of the node at the vessel inlet (x = 0).
    pub from: u32,
    /// Label of the node at the vessel outlet (x = L).
    pub to: u32,
    /// Length L [m], > 0.
    pub length: f64,
    /// Reference (zero transmural pressure) lumen radius at the inlet [m], > 0.
    pub radius_in: f64,
    /// Reference lumen radius at the outlet [m], > 0; defaults to `radius_in` (no taper).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius_out: Option<f64>,
    /// The reference radius along the vessel as a table, linearly interpolated (a centerline's
    /// radius profile) instead of the linear taper; its first radius must be `radius_in` and
    /// its last `radius_out` (or `radius_in` when that is absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius_table: Option<RadiusTable>,
    /// Wall thickness h [m], > 0. When absent, openBF's empirical law
    /// `h = r0 (0.2802 e^(−505.3 r0) + 0.1324 e^(−11.14 r0))` is used along the vessel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_thickness: Option<f64>,
    /// Young's modulus E [Pa], > 0 unless `stiffness` is given (then absent or 0).
    #[serde(default)]
    pub young_modulus: f64,
    /// The wall as a fit of `E h / r0` in the reference radius instead of `young_modulus` and
    /// `wall_thickness` (svOneDSolver's materials).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<StiffnessFit>,
    /// External pressure p_ext [Pa] (default 0).
    #[serde(default)]
    pub external_pressure: f64,
    /// Velocity profile exponent γ (friction K_R = 2π(γ+2)μ/ρ; 2 = Poiseuille, default 2), > 0.
    #[serde(default = "default_profile")]
    pub profile: f64,
    /// Number of grid points along the vessel (≥ 3); overrides the run's default resolution.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<usize>,
    /// Optional analytic stenosis inside the segment.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stenosis: Option<CosineStenosis>,
    /// Outlet condition; required exactly when the outlet node has no other vessel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outlet: Option<Outlet>,
}

/// A radius profile along a vessel: (x [m] from the inlet, r [m]) samples, x from 0 to the
/// vessel's length, strictly increasing; r > 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadiusTable {
    /// Positions [m].
    pub x: Vec<f64>,
    /// Radii [m].
    pub r: Vec<f64>,
}

impl RadiusTable {
    /// The profile over [`a`, `b`] (0 ≤ a < b), positions from `a`: the samples strictly
    /// inside and the interpolated ends.
    pub fn slice(&self, a: f64, b: f64) -> RadiusTable {
        let mut x = vec![0.0];
        let mut r = vec![self.at(a)];
        for (&xi, &ri) in self.x.iter().zip(&self.r) {
            if xi > a && xi < b {
                x.push(xi - a);
                r.push(ri);
            }
        }
        x.push(b - a);
        r.push(self.at(b));
        RadiusTable { x, r }
    }

    /// The radius at `x` [m], linearly interpolated (held at the ends).
    pub fn at(&self, x: f64) -> f64 {
        let k = self.x.partition_point(|&p| p <= x);
        if k == 0 {
            return self.r[0];
        }
        if k >= self.x.len() {
            return self.r[self.r.len() - 1];
        }
        let (x0, x1) = (self.x[k - 1], self.x[k]);
        self.r[k - 1] + (self.r[k] - self.r[k - 1]) * (x - x0) / (x1 - x0)
    }
}

/// The wall stiffness as a function of the reference radius, `E h / r0 = k1 e^(k2 r0) + k3`
/// (Olufsen 1999; svOneDSolver's `OLUFSEN` material, and its `LINEAR` one with k2 = k3 = 0). In
/// the tube law of [`tube`] this is `β = (4/3) (k1 e^(k2 r0) + k3) / √A0`: the same
/// pressure-strain modulus `(4/3) E h / r0` as svOneDSolver's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StiffnessFit {
    /// k1 [Pa]; k1 e^(k2 r0) + k3 > 0 along the vessel.
    pub k1: f64,
    /// k2 [1/m] (default 0).
    #[serde(default)]
    pub k2: f64,
    /// k3 [Pa] (default 0).
    #[serde(default)]
    pub k3: f64,
}

impl StiffnessFit {
    /// `E h / r0` [Pa] at reference radius `r0` [m].
    pub fn eh_over_r0(&self, r0: f64) -> f64 {
        self.k1 * (self.k2 * r0).exp() + self.k3
    }
}

fn default_profile() -> f64 {
    2.0
}

/// openBF's empirical wall thickness [m] for a reference radius `r0` [m].
pub fn empirical_wall_thickness(r0: f64) -> f64 {
    r0 * (0.2802 * (-505.3 * r0).exp() + 0.1324 * (-11.14 * r0).exp())
}

impl VesselSpec {
    /// Reference radius r0(x) [m] at `x` [m] from the inlet: linear taper (or the radius
    /// table) times the stenosis factor.
    pub fn reference_radius(&self, x: f64) -> f64 {
        self.tapered_radius(x) * self.stenosis.map_or(1.0, |s| s.radius_factor(x))
    }

    /// Tapered radius (or the radius table's) without the stenosis (the stenosis' reference
    /// diameter) [m].
    pub fn tapered_radius(&self, x: f64) -> f64 {
        if let Some(t) = &self.radius_table {
            return t.at(x);
        }
        let r_out = self.radius_out.unwrap_or(self.radius_in);
        self.radius_in + (r_out - self.radius_in) * (x / self.length)
    }

    /// Wall thickness h(x) [m].
    pub fn thickness(&self, x: f64) -> f64 {
        self.wall_thickness
            .unwrap_or_else(|| empirical_wall_thickness(self.tapered_radius(x)))
    }

    /// (A0, β) at `x`: reference area [m²] and wall stiffness [Pa/m].
    pub fn wall(&self, x: f64) -> (f64, f64) {
        let r = self.reference_radius(x);
        let a0 = std::f64::consts::PI * r * r;
        match &self.stiffness {
            Some(fit) => (a0, 4.0 / 3.0 * fit.eh_over_r0(r) / a0.sqrt()),
            None => (a0, tube::beta(self.young_modulus, self.thickness(x), a0)),
        }
    }
}

/// Hyperaemia: divides the resistances of every Windkessel (R1, R2) and coronary (R_a,
/// R_a-micro, R_v) outlet by `factor` ([`Outlet::dilate`]) — in the built-in `arterial69`
/// and `arterial61-coronary-*` networks these are exactly the coronary beds (every other
/// outlet is reflection-free). Returns how many outlets were changed.
pub fn dilate(vessels: &mut [VesselSpec], factor: f64) -> usize {
    let mut n = 0;
    for v in vessels.iter_mut() {
        if let Some(o) = &mut v.outlet {
            if o.dilate(factor) {
                n += 1;
            }
        }
    }
    n
}

/// Reference state sampled at the points of a uniform grid and at the element midpoints,
/// with the x-derivatives the tapered-vessel source term needs.
#[derive(Debug, Clone)]
pub struct VesselProfile {
    /// Grid spacing Δx [m].
    pub dx: f64,
    /// Reference area A0 at each point [m²].
    pub a0: Vec<f64>,
    /// √A0 at each point [m].
    pub sqrt_a0: Vec<f64>,
    /// β at each point [Pa/m].
    pub beta: Vec<f64>,
    /// dβ/dx at each point [Pa/m²].
    pub dbeta: Vec<f64>,
    /// d√A0/dx at each point [1].
    pub dsqrt_a0: Vec<f64>,
    /// A0 at the element midpoints (n − 1 values) [m²].
    pub a0_mid: Vec<f64>,
    /// √A0 at the element midpoints [m].
    pub sqrt_a0_mid: Vec<f64>,
    /// β at the element midpoints [Pa/m].
    pub beta_mid: Vec<f64>,
    /// dβ/dx at the element midpoints [Pa/m²].
    pub dbeta_mid: Vec<f64>,
    /// d√A0/dx at the element midpoints [1].
    pub dsqrt_a0_mid: Vec<f64>,
}

impl VesselProfile {
    /// Samples `spec` on `n` ≥ 3 uniformly spaced points. Derivatives are central differences of
    /// the analytic profile with a step of 1e-6 L (round-off ≪ discretisation error).
    pub fn sample(spec: &VesselSpec, n: usize) -> Self {
        let l = spec.length;
        let dx = l / (n - 1) as f64;
        let eps = 1e-6 * l;
        let eval = |x: f64| {
            let (a0, b) = spec.wall(x);
            let (ap, bp) = spec.wall((x + eps).min(l));
            let (am, bm) = spec.wall((x - eps).max(0.0));
            let span = (x + eps).min(l) - (x - eps).max(0.0);
            (a0, b, (bp - bm) / span, (ap.sqrt() - am.sqrt()) / span)
        };
        let mut p = VesselProfile {
            dx,
            a0: Vec::with_capacity(n),
            sqrt_a0: Vec::with_capacity(n),
            beta: Vec::with_capacity(n),
            dbeta: Vec::with_capacity(n),
            dsqrt_a0: Vec::with_capacity(n),
            a0_mid: Vec::with_capacity(n - 1),
            sqrt_a0_mid: Vec::with_capacity(n - 1),
            beta_mid: Vec::with_capacity(n - 1),
            dbeta_mid: Vec::with_capacity(n - 1),
            dsqrt_a0_mid: Vec::with_capacity(n - 1),
        };
        for i in 0..n {
            let (a0, b, db, ds) = eval(i as f64 * dx);
            p.a0.push(a0);
            p.sqrt_a0.push(a0.sqrt());
            p.beta.push(b);
            p.dbeta.push(db);
            p.dsqrt_a0.push(ds);
            if i + 1 < n {
                let (a0, b, db, ds) = eval((i as f64 + 0.5) * dx);
                p.a0_mid.push(a0);
                p.sqrt_a0_mid.push(a0.sqrt());
                p.beta_mid.push(b);
                p.dbeta_mid.push(db);
                p.dsqrt_a0_mid.push(ds);
            }
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Area and diameter severities convert by A ∝ D² (40/50/70 % area ≈ 22.5/29.3/45.2 % diameter).
    #[test]
    fn severity_kinds_convert() {
        let s = |sev, kind| CosineStenosis {
            centre: 0.5,
            length: 0.2,
            severity: sev,
            kind,
        };
        for (area, diam) in [(0.4, 0.2254), (0.5, 0.2929), (0.7, 0.4523)] {
            assert!((s(area, SeverityKind::Area).diameter_severity() - diam).abs() < 1e-4);
            assert!((s(diam, SeverityKind::Diameter).area_severity() - area).abs() < 3e-4);
        }
        let st = s(0.5, SeverityKind::Area);
        assert!((st.radius_factor(0.5).powi(2) - 0.5).abs() < 1e-12);
        assert_eq!(st.radius_factor(0.39), 1.0);
    }
}
