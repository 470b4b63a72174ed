//! The designs and estimators against analytic answers: the Sobol sequence's first points
//! (the known binary fractions), the equidistribution of its 2^m-point blocks (a (t, m, s)-net
//! property), the Latin hypercube's strata, and the Ishigami function's analytic indices.

use super::indices::{ishigami, ishigami_indices, saltelli, sobol_indices};
use super::sampling::{latin_hypercube, sobol, DesignError, MAX_SOBOL_DIM};
use std::f64::consts::PI;

/// The first points of the unscrambled sequence: 0, ½, then ¾ / ¼ by dimension, as every
/// Sobol generator in Gray-code order gives them (scipy's `qmc.Sobol(scramble=False)` too).
#[test]
fn the_first_points_are_the_known_fractions() {
    let p = sobol(4, 3, 0, None).unwrap();
    assert_eq!(p[0], vec![0.0; 3]);
    assert_eq!(p[1], vec![0.5; 3]);
    assert_eq!(p[2], vec![0.75, 0.25, 0.25]);
    assert_eq!(p[3], vec![0.25, 0.75, 0.75]);
    // skipping gives the same points as generating through
    let all = sobol(64, MAX_SOBOL_DIM, 0, None).unwrap();
    assert_eq!(
        sobol(16, MAX_SOBOL_DIM, 48, None).unwrap(),
        all[48..].to_vec()
    );
    assert_eq!(sobol(1, 0, 0, None), Err(DesignError::Dimensions(0)));
    assert_eq!(
        sobol(1, MAX_SOBOL_DIM + 1, 0, None),
        Err(DesignError::Dimensions(MAX_SOBOL_DIM + 1))
    );
}

/// Every dimension's first 2^m points put exactly one point in each of the 2^m intervals
/// [j/2^m, (j+1)/2^m) (each one-dimensional projection of a Sobol net is a (0, m, 1)-net),
/// scrambled or not.
#[test]
fn each_dimension_is_stratified() {
    for scramble in [None, Some(7)] {
        let m = 10;
        let p = sobol(1 << m, MAX_SOBOL_DIM, 0, scramble).unwrap();
        for d in 0..MAX_SOBOL_DIM {
            let mut hit = vec![0u32; 1 << m];
            for row in &p {
                hit[(row[d] * f64::from(1u32 << m)) as usize] += 1;
            }
            assert!(
                hit.iter().all(|&h| h == 1),
                "dimension {d}, scramble {scramble:?}"
            );
        }
    }
    // a scramble changes the points and is reproducible
    let (a, b) = (
        sobol(8, 4, 0, Some(1)).unwrap(),
        sobol(8, 4, 0, Some(1)).unwrap(),
    );
    assert_eq!(a, b);
    assert_ne!(a, sobol(8, 4, 0, None).unwrap());
}

/// A Latin hypercube hits each of its n strata once per dimension, and a seed repeats it.
#[test]
fn a_latin_hypercube_hits_each_stratum_once() {
    let p = latin_hypercube(50, 4, 3);
    for d in 0..4 {
        let mut hit = [false; 50];
        for row in &p {
            hit[(row[d] * 50.0) as usize] = true;
        }
        assert!(hit.iter().all(|h| *h));
    }
    assert_eq!(p, latin_hypercube(50, 4, 3));
}

/// The Ishigami function (a = 7, b = 0.1) on 2^13 scrambled Sobol base rows: every first- and
/// total-order index within 0.02 of the analytic one (S1 = 0.314, 0.442, 0; ST = 0.558, 0.442,
/// 0.244), and each within its own 95 % bootstrap interval of it.
#[test]
fn ishigami_indices_match_the_analytic_ones() {
    let (a, b) = (7.0, 0.1);
    let (s1, st) = ishigami_indices(a, b);
    assert!((s1[0] - 0.3139).abs() < 1e-4 && (st[2] - 0.2437).abs() < 1e-4);
    let base = sobol(1 << 13, 6, 0, Some(2026)).unwrap();
    let design = saltelli(&base, 3);
    let y: Vec<f64> = design
        .points
        .iter()
        .map(|u| ishigami([0, 1, 2].map(|i| -PI + 2.0 * PI * u[i]), a, b))
        .collect();
    let idx = sobol_indices(&y, &design, 200, 1.96, 11);
    for (i, x) in idx.iter().enumerate() {
        eprintln!(
            "x{}: S1 {:.4} ± {:.4} (analytic {:.4}), ST {:.4} ± {:.4} (analytic {:.4})",
            i + 1,
            x.first,
            x.first_conf,
            s1[i],
            x.total,
            x.total_conf,
            st[i]
        );
        assert!((x.first - s1[i]).abs() < 0.02 && (x.total - st[i]).abs() < 0.02);
        assert!((x.first - s1[i]).abs() < x.first_conf.max(1e-3) * 1.5);
        assert!((x.total - st[i]).abs() < x.total_conf.max(1e-3) * 1.5);
    }
}
