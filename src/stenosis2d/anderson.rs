//! Anderson acceleration of the modified-Newton iteration of [`super::solver::LesionSolver`]
//! (`NewtonParams::anderson_depth`; measured in docs/grid-convergence.md).

/// The largest [`super::solver::NewtonParams::anderson_depth`].
pub const MAX_ANDERSON_DEPTH: u32 = 8;

/// Anderson acceleration (type II, depth m) of the modified-Newton fixed point
/// x ↦ x + f(x), f = −J₀⁻¹ r(x) with a held factorisation J₀: the next iterate is
/// x + f − Σ γᵢ (Δxᵢ + Δfᵢ), γ minimising |f − Σ γᵢ Δfᵢ| over the velocity dofs (the
/// pressures, in other units, follow the velocities), from the last m differences of iterates
/// Δx and corrections Δf. Buffers are allocated once.
#[derive(Debug, Clone)]
pub(super) struct Anderson {
    pub(super) depth: usize,
    nvel: usize,
    /// Ring of Δx and Δf, `len` valid entries, the newest at `head − 1`.
    dx: Vec<Vec<f64>>,
    df: Vec<Vec<f64>>,
    len: usize,
    head: usize,
    x_prev: Vec<f64>,
    f_prev: Vec<f64>,
    has_prev: bool,
}

impl Anderson {
    pub(super) fn new(depth: usize, n: usize, nvel: usize) -> Anderson {
        let prev = if depth > 0 { n } else { 0 };
        Anderson {
            depth,
            nvel,
            dx: vec![vec![0.0; n]; depth],
            df: vec![vec![0.0; n]; depth],
            len: 0,
            head: 0,
            x_prev: vec![0.0; prev],
            f_prev: vec![0.0; prev],
            has_prev: false,
        }
    }

    pub(super) fn reset(&mut self) {
        self.len = 0;
        self.head = 0;
        self.has_prev = false;
    }

    /// Records the iterate `x` and its correction `f` (the differences to the previous pair
    /// join the history).
    pub(super) fn record(&mut self, x: &[f64], f: &[f64]) {
        if self.depth == 0 {
            return;
        }
        if self.has_prev {
            let k = self.head;
            for i in 0..x.len() {
                self.dx[k][i] = x[i] - self.x_prev[i];
                self.df[k][i] = f[i] - self.f_prev[i];
            }
            self.head = (self.head + 1) % self.depth;
            self.len = (self.len + 1).min(self.depth);
        }
        self.x_prev.copy_from_slice(x);
        self.f_prev.copy_from_slice(f);
        self.has_prev = true;
    }

    /// Records (`x`, `f`) and moves `x` to the accelerated iterate (x + f without a history,
    /// or when the least-squares problem is singular).
    pub(super) fn mix(&mut self, x: &mut [f64], f: &[f64]) {
        self.record(x, f);
        let m = self.len;
        let mut gamma = [0.0; MAX_ANDERSON_DEPTH as usize];
        if m == 0 || !self.least_squares(f, &mut gamma[..m]) {
            for (xi, d) in x.iter_mut().zip(f) {
                *xi += d;
            }
            return;
        }
        for i in 0..x.len() {
            let mut v = x[i] + f[i];
            for (k, g) in gamma[..m].iter().enumerate() {
                v -= g * (self.dx[k][i] + self.df[k][i]);
            }
            x[i] = v;
        }
    }

    /// γ minimising |f − ΔF γ| over the velocity dofs, by the normal equations with a
    /// relative Tikhonov term; false if they are singular.
    fn least_squares(&self, f: &[f64], gamma: &mut [f64]) -> bool {
        const M: usize = MAX_ANDERSON_DEPTH as usize;
        let m = gamma.len();
        let mut g = [[0.0f64; M + 1]; M];
        let nv = self.nvel;
        for a in 0..m {
            for b in a..m {
                let v: f64 = self.df[a][..nv]
                    .iter()
                    .zip(&self.df[b][..nv])
                    .map(|(p, q)| p * q)
                    .sum();
                g[a][b] = v;
                g[b][a] = v;
            }
            g[a][m] = self.df[a][..nv]
                .iter()
                .zip(&f[..nv])
                .map(|(p, q)| p * q)
                .sum();
        }
        let trace: f64 = (0..m).map(|a| g[a][a]).sum();
        if !(trace > 0.0 && trace.is_finite()) {
            return false;
        }
        for a in 0..m {
            g[a][a] += 1e-12 * trace;
        }
        // Gaussian elimination with partial pivoting on [G | b]
        for c in 0..m {
            let p = (c..m)
                .max_by(|&i, &j| g[i][c].abs().total_cmp(&g[j][c].abs()))
                .unwrap_or(c);
            if !(g[p][c].abs() > 1e-14 * trace) {
                return false;
            }
            g.swap(c, p);
            for r in c + 1..m {
                let l = g[r][c] / g[c][c];
                for k in c..=m {
                    g[r][k] -= l * g[c][k];
                }
            }
        }
        for c in (0..m).rev() {
            let mut v = g[c][m];
            for k in c + 1..m {
                v -= g[c][k] * gamma[k];
            }
            gamma[c] = v / g[c][c];
        }
        gamma.iter().all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs the fixed point x = M x + b (M symmetric tridiagonal, diagonal 0.55 and 0.2 off
    /// it: a contraction of spectral radius ≈ 0.95; the correction f(x) = M x + b − x) from 0
    /// to max|f| ≤ 1e-10, with Anderson at `depth`; returns the iterations and the largest
    /// relative error against the x* that b was made from (b = x* − M x*).
    fn iterate(depth: usize) -> (usize, f64) {
        let n = 40;
        let m_times = |x: &[f64], out: &mut [f64]| {
            for i in 0..n {
                let l = if i > 0 { x[i - 1] } else { 0.0 };
                let r = if i + 1 < n { x[i + 1] } else { 0.0 };
                out[i] = 0.55 * x[i] + 0.2 * (l + r);
            }
        };
        let exact: Vec<f64> = (0..n).map(|i| 1.0 + (0.3 * i as f64).sin()).collect();
        let mut b = vec![0.0; n];
        m_times(&exact, &mut b);
        for i in 0..n {
            b[i] = exact[i] - b[i];
        }
        let mut aa = Anderson::new(depth, n, n);
        let mut x = vec![0.0; n];
        let mut f = vec![0.0; n];
        for it in 1..=5000 {
            m_times(&x, &mut f);
            for i in 0..n {
                f[i] += b[i] - x[i];
            }
            if f.iter().fold(0.0f64, |m, v| m.max(v.abs())) <= 1e-10 {
                let err = x
                    .iter()
                    .zip(&exact)
                    .fold(0.0f64, |m, (a, e)| m.max((a - e).abs() / e.abs()));
                return (it, err);
            }
            aa.mix(&mut x, &f);
        }
        (usize::MAX, f64::INFINITY)
    }

    /// Anderson acceleration on a linear contraction (exact answer by substitution): it
    /// converges to the same fixed point as the plain iteration, in far fewer iterations.
    #[test]
    fn anderson_reaches_the_fixed_point_faster() {
        let (plain, e0) = iterate(0);
        let (accel, e4) = iterate(4);
        assert!(e0 < 1e-6 && e4 < 1e-6, "errors {e0:e} {e4:e}");
        assert!(plain > 200, "plain iteration took {plain}");
        // measured: 388 plain, 93 with depth 4
        assert!(accel * 3 < plain, "Anderson took {accel}, plain {plain}");
    }
}
