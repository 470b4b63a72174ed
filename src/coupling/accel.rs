//! Fixed-point acceleration of the interface data: constant, Aitken, IQN-ILS.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// The acceleration scheme and its parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum AcceleratorKind {
    /// `x_{k+1} = x_k + ω (x̃_k − x_k)` with a fixed ω ∈ (0, 1].
    Constant {
        /// Relaxation factor ω (dimensionless, 0 < ω ≤ 1).
        omega: f64,
    },
    /// Aitken's Δ² dynamic relaxation (Küttler & Wall 2008): ω adapts every iteration from the
    /// change of the residual; the first iteration of every window uses `omega0`.
    Aitken {
        /// First relaxation factor of each window (0 < ω₀ ≤ 1).
        omega0: f64,
        /// Bound on |ω| (≥ ω₀), against blow-up when residual differences are tiny.
        omega_max: f64,
    },
    /// IQN-ILS (Degroote, Bathe & Vierendeels 2009): a least-squares Jacobian model from the
    /// iterations of the current window and of the last `reuse` windows.
    IqnIls {
        /// Relaxation of the first iteration when no history exists (0 < ω₀ ≤ 1).
        omega0: f64,
        /// Windows whose iterations are kept (0 = this window only).
        reuse: usize,
        /// Columns whose least-squares diagonal falls below `filter` × the largest are dropped
        /// (QR filter, dimensionless, ≥ 0).
        filter: f64,
    },
}

impl Default for AcceleratorKind {
    fn default() -> Self {
        AcceleratorKind::Aitken {
            omega0: 0.5,
            omega_max: 2.0,
        }
    }
}

impl AcceleratorKind {
    /// Checks every parameter's range; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let unit = |name: &str, w: f64| {
            if w.is_finite() && w > 0.0 && w <= 1.0 {
                Ok(())
            } else {
                Err(format!("{name} must lie in (0, 1], got {w}"))
            }
        };
        match *self {
            AcceleratorKind::Constant { omega } => unit("omega", omega),
            AcceleratorKind::Aitken { omega0, omega_max } => {
                unit("omega0", omega0)?;
                if omega_max.is_finite() && omega_max >= omega0 {
                    Ok(())
                } else {
                    Err(format!(
                        "omega_max must be ≥ omega0 ({omega0}), got {omega_max}"
                    ))
                }
            }
            AcceleratorKind::IqnIls { omega0, filter, .. } => {
                unit("omega0", omega0)?;
                if filter.is_finite() && filter >= 0.0 {
                    Ok(())
                } else {
                    Err(format!("filter must be ≥ 0, got {filter}"))
                }
            }
        }
    }
}

/// Convergence test on relative residuals, per group of interface components (e.g. flow and
/// pressure are judged separately, so a large pressure does not hide a flow mismatch).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Convergence {
    /// Relative tolerance on ‖x̃ − x‖ / max(‖x̃‖, floor) of each group (dimensionless, > 0).
    pub rel_tol: f64,
    /// Absolute floor of the norm in the denominator, so that a zero signal converges
    /// (same unit as the data, ≥ 0).
    pub abs_floor: f64,
    /// Most iterations per window (≥ 1).
    pub max_iterations: u32,
}

impl Default for Convergence {
    fn default() -> Self {
        Self {
            rel_tol: 1e-6,
            abs_floor: 1e-12,
            max_iterations: 50,
        }
    }
}

impl Convergence {
    /// Relative residual of each group: `groups[i]` is the half-open index range of group i.
    pub fn residuals(
        &self,
        x: &[f64],
        x_tilde: &[f64],
        groups: &[std::ops::Range<usize>],
    ) -> Vec<f64> {
        groups
            .iter()
            .map(|g| {
                let (mut num, mut den) = (0.0, 0.0);
                for i in g.clone() {
                    num += (x_tilde[i] - x[i]).powi(2);
                    den += x_tilde[i].powi(2);
                }
                num.sqrt() / den.sqrt().max(self.abs_floor)
            })
            .collect()
    }
}

/// Stateful accelerator over the interface vector of one coupled run.
#[derive(Debug, Clone)]
pub struct Accelerator {
    kind: AcceleratorKind,
    /// Aitken: residual of the previous iteration and the current ω.
    prev_residual: Option<Vec<f64>>,
    omega: f64,
    /// IQN-ILS: previous x̃ and residual in this window, and difference columns (ΔR, ΔX̃) of this
    /// window and of the kept past windows (newest first).
    prev_x_tilde: Option<Vec<f64>>,
    window_cols: Vec<(Vec<f64>, Vec<f64>)>,
    past_windows: Vec<Vec<(Vec<f64>, Vec<f64>)>>,
}

impl Accelerator {
    /// A fresh accelerator; `kind` must be valid (see [`AcceleratorKind::validate`]).
    pub fn new(kind: AcceleratorKind) -> Self {
        let omega = match kind {
            AcceleratorKind::Constant { omega } => omega,
            AcceleratorKind::Aitken { omega0, .. } | AcceleratorKind::IqnIls { omega0, .. } => {
                omega0
            }
        };
        Self {
            kind,
            prev_residual: None,
            omega,
            prev_x_tilde: None,
            window_cols: Vec::new(),
            past_windows: Vec::new(),
        }
    }

    /// The scheme.
    pub fn kind(&self) -> AcceleratorKind {
        self.kind
    }

    /// The relaxation factor used in the last update (Aitken: the adapted ω).
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// Called when a window is accepted: Aitken restarts from ω₀, IQN-ILS files this window's
    /// columns into its history.
    pub fn end_window(&mut self) {
        self.prev_residual = None;
        self.prev_x_tilde = None;
        match self.kind {
            AcceleratorKind::Aitken { omega0, .. } => self.omega = omega0,
            AcceleratorKind::IqnIls { reuse, .. } => {
                let cols = std::mem::take(&mut self.window_cols);
                if reuse > 0 && !cols.is_empty() {
                    self.past_windows.insert(0, cols);
                    self.past_windows.truncate(reuse);
                }
            }
            AcceleratorKind::Constant { .. } => {}
        }
    }

    /// The next iterate from the current one `x` and the partner's answer `x_tilde`; written into
    /// `x` in place.
    pub fn update(&mut self, x: &mut [f64], x_tilde: &[f64]) {
        let r: Vec<f64> = x_tilde.iter().zip(x.iter()).map(|(a, b)| a - b).collect();
        match self.kind {
            AcceleratorKind::Constant { omega } => relax(x, &r, omega),
            AcceleratorKind::Aitken { omega_max, .. } => {
                if let Some(prev) = &self.prev_residual {
                    // ω_k = −ω_{k−1} (r_{k−1} · (r_k − r_{k−1})) / ‖r_k − r_{k−1}‖²
                    let (mut num, mut den) = (0.0, 0.0);
                    for (rk, rp) in r.iter().zip(prev) {
                        let d = rk - rp;
                        num += rp * d;
                        den += d * d;
                    }
                    if den > 0.0 {
                        self.omega = (-self.omega * num / den).clamp(-omega_max, omega_max);
                    }
                }
                relax(x, &r, self.omega);
                self.prev_residual = Some(r);
            }
            AcceleratorKind::IqnIls { omega0, filter, .. } => {
                if let (Some(prev_xt), Some(prev_r)) = (&self.prev_x_tilde, &self.prev_residual) {
                    let dr: Vec<f64> = r.iter().zip(prev_r).map(|(a, b)| a - b).collect();
                    let dxt: Vec<f64> = x_tilde.iter().zip(prev_xt).map(|(a, b)| a - b).collect();
                    self.window_cols.insert(0, (dr, dxt));
                }
                self.prev_x_tilde = Some(x_tilde.to_vec());
                self.prev_residual = Some(r.clone());
                let cols: Vec<&(Vec<f64>, Vec<f64>)> = self
                    .window_cols
                    .iter()
                    .chain(self.past_windows.iter().flatten())
                    .collect();
                if cols.is_empty() {
                    self.omega = omega0;
                    relax(x, &r, omega0);
                } else {
                    self.omega = 1.0;
                    iqn_step(x, x_tilde, &r, &cols, filter);
                }
            }
        }
    }
}

fn relax(x: &mut [f64], r: &[f64], omega: f64) {
    for (xi, ri) in x.iter_mut().zip(r) {
        *xi += omega * ri;
    }
}

/// x_{k+1} = x̃_k + W c with c = argmin ‖V c + r_k‖ (V = ΔR columns, W = ΔX̃ columns), solved by
/// QR with the columns whose |R_ii| falls below `filter · max |R_jj|` dropped.
fn iqn_step(
    x: &mut [f64],
    x_tilde: &[f64],
    r: &[f64],
    cols: &[&(Vec<f64>, Vec<f64>)],
    filter: f64,
) {
    let n = r.len();
    // More columns than unknowns cannot be independent: keep the newest n.
    let mut keep: Vec<usize> = (0..cols.len().min(n)).collect();
    loop {
        let v = DMatrix::from_fn(n, keep.len(), |i, j| cols[keep[j]].0[i]);
        let qr = v.clone().qr();
        let rr = qr.r();
        let diag_max = (0..keep.len())
            .map(|j| rr[(j, j)].abs())
            .fold(0.0, f64::max);
        let weak =
            (0..keep.len()).find(|&j| rr[(j, j)].abs() <= filter * diag_max || rr[(j, j)] == 0.0);
        if let Some(j) = weak {
            keep.remove(j);
            if keep.is_empty() {
                x.copy_from_slice(x_tilde);
                return;
            }
            continue;
        }
        let rhs = -(qr.q().transpose() * DVector::from_column_slice(r));
        let c = rr
            .solve_upper_triangular(&rhs)
            .unwrap_or_else(|| DVector::zeros(keep.len()));
        for (i, xi) in x.iter_mut().enumerate() {
            let mut w = 0.0;
            for (j, &k) in keep.iter().enumerate() {
                w += cols[k].1[i] * c[j];
            }
            *xi = x_tilde[i] + w;
        }
        return;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The linear fixed point x = A x + b with an eigenvalue near −1.5 (plain
    /// iteration diverges); solution x* = (I − A)⁻¹ b solved independently by LU.
    fn problem() -> (DMatrix<f64>, DVector<f64>, DVector<f64>) {
        let a = DMatrix::from_row_slice(3, 3, &[-1.5, 0.2, 0.0, 0.1, 0.3, 0.2, 0.0, 0.3, -0.4]);
        let b = DVector::from_column_slice(&[1.0, -2.0, 0.5]);
        let xs = (DMatrix::identity(3, 3) - &a).lu().solve(&b).unwrap();
        (a, b, xs)
    }

    fn iterate(kind: AcceleratorKind, max: usize) -> (usize, f64) {
        let (a, b, xs) = problem();
        let mut acc = Accelerator::new(kind);
        let mut x = vec![0.0; 3];
        for k in 0..max {
            let xt = &a * DVector::from_column_slice(&x) + &b;
            let err = (DVector::from_column_slice(&x) - &xs).norm() / xs.norm();
            if err < 1e-10 {
                return (k, err);
            }
            acc.update(&mut x, xt.as_slice());
        }
        (
            max,
            (DVector::from_column_slice(&x) - &xs).norm() / xs.norm(),
        )
    }

    /// IQN-ILS solves a linear n-dimensional fixed point in at most n + 2 evaluations (as GMRES
    /// would), where plain iteration diverges.
    #[test]
    fn iqn_ils_solves_linear_problem_in_n_plus_two() {
        let kind = AcceleratorKind::IqnIls {
            omega0: 0.1,
            reuse: 0,
            filter: 1e-12,
        };
        let (k, err) = iterate(kind, 50);
        assert!(k <= 5, "took {k} iterations, error {err}");
    }

    /// Constant relaxation with ω small enough converges (slowly) where ω = 1 diverges; Aitken
    /// converges much faster than the constant ω.
    #[test]
    fn constant_and_aitken_converge() {
        let (kc, _) = iterate(AcceleratorKind::Constant { omega: 0.5 }, 2000);
        assert!(kc < 2000, "constant ω = 0.5 did not converge");
        let (k1, _) = iterate(AcceleratorKind::Constant { omega: 1.0 }, 200);
        assert_eq!(k1, 200, "ω = 1 should diverge on this problem");
        let (ka, err) = iterate(
            AcceleratorKind::Aitken {
                omega0: 0.5,
                omega_max: 4.0,
            },
            2000,
        );
        assert!(ka < kc, "Aitken {ka} (err {err}) vs constant {kc}");
    }

    /// Reusing past windows lets IQN-ILS converge in fewer iterations on the next window of a
    /// slowly changing problem (same A, new b).
    #[test]
    fn iqn_reuse_speeds_up_next_window() {
        let (a, _, _) = problem();
        let run = |reuse: usize| {
            let mut acc = Accelerator::new(AcceleratorKind::IqnIls {
                omega0: 0.1,
                reuse,
                filter: 1e-12,
            });
            let mut counts = Vec::new();
            for w in 0..3 {
                let b = DVector::from_column_slice(&[1.0 + 0.1 * w as f64, -2.0, 0.5]);
                let xs = (DMatrix::identity(3, 3) - &a).lu().solve(&b).unwrap();
                let mut x = vec![0.0; 3];
                let mut k = 0;
                while (DVector::from_column_slice(&x) - &xs).norm() > 1e-10 * xs.norm() && k < 50 {
                    let xt = &a * DVector::from_column_slice(&x) + &b;
                    acc.update(&mut x, xt.as_slice());
                    k += 1;
                }
                acc.end_window();
                counts.push(k);
            }
            counts
        };
        let fresh = run(0);
        let reused = run(2);
        assert!(reused[2] < fresh[2], "reuse {reused:?} vs fresh {fresh:?}");
    }

    #[test]
    fn residual_groups_are_separate() {
        let c = Convergence::default();
        let r = c.residuals(&[1.0, 1e5], &[1.1, 1e5], &[0..1, 1..2]);
        assert!((r[0] - 0.1 / 1.1).abs() < 1e-15);
        assert_eq!(r[1], 0.0);
        assert!(AcceleratorKind::Constant { omega: 0.0 }
            .validate()
            .unwrap_err()
            .contains("omega"));
        assert!(AcceleratorKind::Aitken {
            omega0: 0.5,
            omega_max: 0.1
        }
        .validate()
        .unwrap_err()
        .contains("omega_max"));
    }
}
