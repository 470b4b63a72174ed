//! Sobol sensitivity indices from the Saltelli design: for k inputs, base matrices A and B (the
//! first and last k columns of a 2k-dimensional design) and, for each input i, A with column i
//! taken from B (AB_i); the model is run on every row of A, B and the AB_i, N (k + 2) runs.
//!
//! Estimators (Saltelli et al. 2010, as SALib's `sobol.analyze` without second order):
//! first order S_i = mean((f(B) − f̄) (f(AB_i) − f(A))) / V, total order (Jansen 1999)
//! S_Ti = mean((f(A) − f(AB_i))²) / (2V), V the variance of f over A and B together and f̄ the
//! mean of every run (centring f(B) removes the term c · mean(f(AB_i) − f(A)) a finite sample
//! leaves; SALib centres the outputs the same way). Their
//! confidence intervals: a bootstrap over the N base rows, the half-width z · sd of the
//! resampled estimates (z of the confidence level, 1.96 for 95 %).

use super::sampling::SplitMix64;

/// The run layout of [`saltelli`]: row blocks A, AB_1 … AB_k, B, each N rows.
#[derive(Debug, Clone, PartialEq)]
pub struct SaltelliDesign {
    /// Inputs k.
    pub inputs: usize,
    /// Base rows N.
    pub base: usize,
    /// The N (k + 2) points in [0, 1)^k, in the block order above.
    pub points: Vec<Vec<f64>>,
}

/// The Saltelli design from `base` rows of a 2k-dimensional unit design (A its first k
/// columns, B the last k).
pub fn saltelli(design_2k: &[Vec<f64>], inputs: usize) -> SaltelliDesign {
    let k = inputs;
    let n = design_2k.len();
    let a = |r: usize| design_2k[r][..k].to_vec();
    let b = |r: usize| design_2k[r][k..2 * k].to_vec();
    let mut points = Vec::with_capacity(n * (k + 2));
    points.extend((0..n).map(a));
    for i in 0..k {
        points.extend((0..n).map(|r| {
            let mut p = a(r);
            p[i] = design_2k[r][k + i];
            p
        }));
    }
    points.extend((0..n).map(b));
    SaltelliDesign {
        inputs: k,
        base: n,
        points,
    }
}

/// One input's indices with their confidence half-widths.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Index {
    /// First-order index S_i.
    pub first: f64,
    /// Its half-width.
    pub first_conf: f64,
    /// Total-order index S_Ti.
    pub total: f64,
    /// Its half-width.
    pub total_conf: f64,
}

fn estimates(y: &[f64], k: usize, n: usize, rows: &[usize], centre: f64) -> Vec<(f64, f64)> {
    let block = |j: usize, r: usize| y[j * n + r];
    let (fa, fb) = (0, k + 1);
    let m = rows.len() as f64;
    let mean = rows
        .iter()
        .map(|&r| block(fa, r) + block(fb, r))
        .sum::<f64>()
        / (2.0 * m);
    let var = rows
        .iter()
        .map(|&r| (block(fa, r) - mean).powi(2) + (block(fb, r) - mean).powi(2))
        .sum::<f64>()
        / (2.0 * m);
    (0..k)
        .map(|i| {
            let (mut s1, mut st) = (0.0, 0.0);
            for &r in rows {
                let (a, b, ab) = (block(fa, r), block(fb, r), block(1 + i, r));
                s1 += (b - centre) * (ab - a);
                st += (a - ab).powi(2);
            }
            (s1 / m / var, 0.5 * st / m / var)
        })
        .collect()
}

/// The indices of each input from the model outputs `y` on a [`SaltelliDesign`]'s points
/// (same order), with `resamples` bootstrap resamples (seeded) for the half-widths at
/// `z` standard deviations.
pub fn sobol_indices(
    y: &[f64],
    design: &SaltelliDesign,
    resamples: usize,
    z: f64,
    seed: u64,
) -> Vec<Index> {
    let (k, n) = (design.inputs, design.base);
    assert_eq!(y.len(), n * (k + 2), "one output per design point");
    let all: Vec<usize> = (0..n).collect();
    let centre = y.iter().sum::<f64>() / y.len() as f64;
    let point = estimates(y, k, n, &all, centre);
    let mut rng = SplitMix64::new(seed);
    let mut boot: Vec<Vec<(f64, f64)>> = Vec::with_capacity(resamples);
    let mut rows = vec![0usize; n];
    for _ in 0..resamples {
        for r in rows.iter_mut() {
            *r = (rng.next_u64() % n as u64) as usize;
        }
        boot.push(estimates(y, k, n, &rows, centre));
    }
    let sd = |v: &mut dyn Iterator<Item = f64>| {
        let v: Vec<f64> = v.collect();
        let m = v.iter().sum::<f64>() / v.len().max(1) as f64;
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len().max(2) - 1) as f64).sqrt()
    };
    point
        .iter()
        .enumerate()
        .map(|(i, &(first, total))| Index {
            first,
            first_conf: z * sd(&mut boot.iter().map(|b| b[i].0)),
            total,
            total_conf: z * sd(&mut boot.iter().map(|b| b[i].1)),
        })
        .collect()
}

/// The Ishigami function `sin x1 + a sin² x2 + b x3⁴ sin x1` on [−π, π]³ (a = 7, b = 0.1 in
/// the literature), the benchmark of sensitivity estimators.
pub fn ishigami(x: [f64; 3], a: f64, b: f64) -> f64 {
    x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
}

/// The Ishigami function's analytic first- and total-order indices (Homma & Saltelli 1996).
pub fn ishigami_indices(a: f64, b: f64) -> ([f64; 3], [f64; 3]) {
    use std::f64::consts::PI;
    let v1 = 0.5 * (1.0 + b * PI.powi(4) / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = b * b * PI.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
    let v = v1 + v2 + v13;
    ([v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v])
}
