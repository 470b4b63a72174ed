//! The grid-convergence study of one case: the case solved on a systematic family of graded
//! meshes (refinements r₁ < r₂ < r₃ of one [`GradedSpec`](super::mesh::GradedSpec)), each
//! figure extrapolated to zero cell size by Richardson extrapolation from the three finest, and
//! every resolution's error against that value (`local2d --grid-study`,
//! `docs/grid-convergence.md`).
//!
//! Extrapolation (Roache's generalised Richardson, constant ratio r = r₂/r₁ = r₃/r₂): with f₁
//! the coarsest and f₃ the finest of the three, the observed order is
//! p = ln((f₂ − f₁)/(f₃ − f₂)) / ln r and f_∞ = f₃ + (f₃ − f₂)/(rᵖ − 1). When the differences
//! change sign (oscillatory convergence) or p falls outside [`ORDER_RANGE`], the observed order
//! is not trusted and the formal order of the P2–P1 pressure, [`FORMAL_ORDER`], is used
//! instead; the row says so.

use super::case::{Case, RunError};
use super::mesh::MeshSpec;
use serde::Serialize;

/// The refinements of the default study: 1 (the default resolution), 1.5 and 2.25.
pub const REFINEMENTS: [f64; 3] = [1.0, 1.5, 2.25];

/// Observed orders outside this range fall back to [`FORMAL_ORDER`].
pub const ORDER_RANGE: (f64, f64) = (0.5, 4.0);

/// The order used when the observed one is not trusted.
pub const FORMAL_ORDER: f64 = 2.0;

/// One resolution of the study.
#[derive(Debug, Clone, Serialize)]
pub struct Resolution {
    /// Refinement factor of the case's mesh spec.
    pub refinement: f64,
    /// Triangles.
    pub cells: usize,
    /// Unknowns.
    pub dofs: usize,
    /// Wall time of the solve [s].
    pub wall_time_s: f64,
    /// Numeric factorisations.
    pub factorizations: u64,
    /// Newton iterations.
    pub newton_iterations: u64,
    /// The figures at this resolution, in the order of [`GridStudy::names`].
    pub values: Vec<Option<f64>>,
}

/// The extrapolation of one figure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Extrapolation {
    /// The grid-converged estimate.
    pub value: f64,
    /// The order used.
    pub order: f64,
    /// Whether that is the observed order (false: [`FORMAL_ORDER`]).
    pub observed: bool,
}

/// The study of one case.
#[derive(Debug, Clone, Serialize)]
pub struct GridStudy {
    /// The figures studied (steady: dp_pa, p_probe_pa, reattachment_d; pulsatile:
    /// dp_mean_pa, dp_peak_pa, p_probe_mean_pa, reattachment_d at the peak inflow).
    pub names: Vec<&'static str>,
    /// The resolutions, coarsest first.
    pub resolutions: Vec<Resolution>,
    /// Per figure, its extrapolation (None: the figure is missing at one of the three finest
    /// resolutions, e.g. no reattachment).
    pub extrapolated: Vec<Option<Extrapolation>>,
}

/// Why a grid study could not be made.
#[derive(Debug, thiserror::Error)]
pub enum GridStudyError {
    /// The refinements are not a constant-ratio family of at least three.
    #[error(
        "grid study: refinements must be ≥ 3 increasing values with a constant ratio, got {0:?}"
    )]
    Refinements(Vec<f64>),
    /// The case's mesh is not the graded layout.
    #[error("grid study: the case must use the graded mesh layout (drop mesh.level)")]
    Layout,
    /// A run failed.
    #[error("grid study at refinement {refinement}: {source}")]
    Run {
        /// The refinement that failed.
        refinement: f64,
        /// Why.
        source: RunError,
    },
}

/// Richardson extrapolation of `f` (coarse to fine, three values) with refinement ratio `r`.
pub fn richardson(f: [f64; 3], r: f64) -> Extrapolation {
    let (d21, d32) = (f[1] - f[0], f[2] - f[1]);
    if d32 == 0.0 {
        // the finest two agree: converged
        return Extrapolation {
            value: f[2],
            order: f64::INFINITY,
            observed: true,
        };
    }
    let q = d21 / d32;
    let p = q.ln() / r.ln();
    if q > 0.0 && (ORDER_RANGE.0..=ORDER_RANGE.1).contains(&p) {
        Extrapolation {
            value: f[2] + d32 / (r.powf(p) - 1.0),
            order: p,
            observed: true,
        }
    } else {
        Extrapolation {
            value: f[2] + d32 / (r.powf(FORMAL_ORDER) - 1.0),
            order: FORMAL_ORDER,
            observed: false,
        }
    }
}

/// Solves `case` at its mesh spec times each of `refinements` and extrapolates.
pub fn run(case: &Case, refinements: &[f64]) -> Result<GridStudy, GridStudyError> {
    let ok = refinements.len() >= 3
        && refinements.windows(2).all(|w| w[1] > w[0] && w[0] > 0.0)
        && refinements
            .windows(3)
            .all(|w| ((w[2] / w[1]) / (w[1] / w[0]) - 1.0).abs() < 1e-9);
    if !ok {
        return Err(GridStudyError::Refinements(refinements.to_vec()));
    }
    if !matches!(case.spec.mesh, MeshSpec::Graded(_)) {
        return Err(GridStudyError::Layout);
    }
    let pulsatile = matches!(case.spec.flow, super::spec::Flow::Waveform(_));
    let names = if pulsatile {
        vec![
            "dp_mean_pa",
            "dp_peak_pa",
            "p_probe_mean_pa",
            "reattachment_d",
        ]
    } else {
        vec!["dp_pa", "p_probe_pa", "reattachment_d"]
    };
    let mut resolutions = Vec::new();
    for &refinement in refinements {
        tracing::info!(refinement, "grid study");
        let r = case
            .run_at(&case.spec.mesh.refined(refinement))
            .map_err(|source| GridStudyError::Run { refinement, source })?;
        let s = &r.summary;
        let values = if pulsatile {
            vec![
                s.dp_mean_pa,
                s.dp_peak_pa,
                s.p_probe_mean_pa,
                s.reattachment_z_over_d,
            ]
        } else {
            vec![Some(s.dp_pa), Some(s.p_probe_pa), s.reattachment_z_over_d]
        };
        resolutions.push(Resolution {
            refinement,
            cells: s.cells,
            dofs: s.dofs,
            wall_time_s: s.wall_time_s,
            factorizations: s.factorizations,
            newton_iterations: s.newton_iterations,
            values,
        });
    }
    let n = resolutions.len();
    let ratio = refinements[n - 1] / refinements[n - 2];
    let extrapolated = (0..names.len())
        .map(|k| {
            let f: Option<Vec<f64>> = resolutions[n - 3..].iter().map(|r| r.values[k]).collect();
            f.map(|f| richardson([f[0], f[1], f[2]], ratio))
        })
        .collect();
    Ok(GridStudy {
        names,
        resolutions,
        extrapolated,
    })
}

impl GridStudy {
    /// The error of resolution `i`'s figure `k` against its extrapolation [%] (None without
    /// either).
    pub fn error_pct(&self, i: usize, k: usize) -> Option<f64> {
        let e = self.extrapolated[k]?;
        let v = self.resolutions[i].values[k]?;
        Some(100.0 * (v - e.value) / e.value)
    }

    /// The study as CSV: a row per resolution and figure.
    pub fn csv(&self) -> String {
        let mut out = String::from(
            "refinement,cells,dofs,wall_time_s,factorizations,newton_iterations,figure,value,extrapolated,order,observed_order,error_pct\n",
        );
        let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
        for (i, r) in self.resolutions.iter().enumerate() {
            for (k, name) in self.names.iter().enumerate() {
                let e = self.extrapolated[k];
                out.push_str(&format!(
                    "{},{},{},{:.3},{},{},{name},{},{},{},{},{}\n",
                    r.refinement,
                    r.cells,
                    r.dofs,
                    r.wall_time_s,
                    r.factorizations,
                    r.newton_iterations,
                    opt(r.values[k]),
                    opt(e.map(|e| e.value)),
                    opt(e.map(|e| e.order)),
                    e.map_or(String::new(), |e| e.observed.to_string()),
                    opt(self.error_pct(i, k)),
                ));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f(h) = f∞ + C h² sampled at h = 1, 1/1.5, 1/2.25: the observed order is 2 and f∞ is
    /// recovered to rounding (analytic).
    #[test]
    fn richardson_recovers_a_second_order_limit() {
        let f = |h: f64| 7.0 + 3.0 * h * h;
        let e = richardson([f(1.0), f(1.0 / 1.5), f(1.0 / 2.25)], 1.5);
        assert!((e.order - 2.0).abs() < 1e-9, "{e:?}");
        assert!(e.observed);
        assert!((e.value - 7.0).abs() < 1e-12, "{e:?}");
    }

    /// Oscillatory differences fall back to the formal order, and say so.
    #[test]
    fn oscillation_uses_the_formal_order() {
        let e = richardson([1.0, 1.2, 1.1], 1.5);
        assert!(!e.observed);
        assert_eq!(e.order, FORMAL_ORDER);
        assert!((e.value - (1.1 - 0.1 / (2.25 - 1.0))).abs() < 1e-12);
    }
}
