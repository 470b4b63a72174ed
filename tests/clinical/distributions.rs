//! The input distributions against an independent implementation: the quantiles of normal,
//! truncated normal (two-sided, one-sided either way, both bounds above the mean, far in the
//! upper tail), log-normal and truncated log-normal distributions on about 200 probabilities from
//! 1e-12 to 1 − 1e-12, compared with scipy's `norm.ppf`, `truncnorm.ppf` and `lognorm.ppf` to
//! 1e-12 relative (`tests/python/check_distributions.py`; needs `HEMOCOSIM_PYTHON`, set by
//! `tools/test`).

use std::fmt::Write;

use hemocosim::study::ensemble::distribution::Distribution;

use crate::common;

/// The compared distributions, by name: hemodynamic-looking inputs whose values stay positive
/// (so that relative errors mean something) even at u = 1e-12.
fn cases() -> Vec<(&'static str, Distribution)> {
    let normal = |mean, sd, min, max| Distribution::Normal { mean, sd, min, max };
    let lognormal = |median, sigma, min, max| Distribution::LogNormal {
        median,
        sigma,
        min,
        max,
    };
    vec![
        ("normal", normal(3.0, 0.3, None, None)),
        ("truncated-both", normal(3.0, 0.5, Some(2.0), Some(4.5))),
        (
            "truncated-above-mean",
            normal(1.0, 0.2, Some(1.3), Some(2.0)),
        ),
        (
            "truncated-below-mean",
            normal(5.0, 1.0, Some(1.5), Some(4.0)),
        ),
        ("truncated-min", normal(0.8, 0.1, Some(0.6), None)),
        ("truncated-max", normal(10.0, 1.0, None, Some(9.0))),
        ("truncated-far-tail", normal(0.0, 1.0, Some(6.0), None)),
        ("lognormal", lognormal(100.0, 0.3, None, None)),
        (
            "lognormal-truncated",
            lognormal(1.0, 0.5, Some(0.5), Some(3.0)),
        ),
        ("lognormal-min", lognormal(2.0, 0.8, Some(1.0), None)),
        ("lognormal-max", lognormal(2.0, 1.0, Some(0.0), Some(10.0))),
    ]
}

/// The probabilities: 1e-12, 1 − 1e-12 and 1/2, 50 log-spaced in each tail and 100 evenly
/// spaced in between (203 in all).
fn probabilities() -> Vec<f64> {
    let mut u = vec![1e-12, 0.5, 1.0 - 1e-12];
    for i in 0..50 {
        let t = 10f64.powf(-12.0 + 11.0 * f64::from(i) / 49.0); // 1e-12 … 0.1
        u.extend([t, 1.0 - t]);
    }
    u.extend((0..100).map(|i| (f64::from(i) + 0.5) / 100.0));
    u
}

/// An independent implementation check: every quantile of every case equals scipy's to 1e-12
/// relative (the script prints the largest relative error per case).
#[test]
fn quantiles_match_scipy() {
    let Some(python) = common::python("the scipy quantile comparison") else {
        return;
    };
    let dir = common::tmp_dir("distributions");
    let mut csv = String::from("name,kind,loc,scale,min,max,u,x\n");
    let bound = |b: Option<f64>| b.map_or("none".to_string(), |v| format!("{v:?}"));
    for (name, d) in cases() {
        d.validate(name).unwrap();
        let (kind, loc, scale, min, max) = match d {
            Distribution::Normal { mean, sd, min, max } => ("normal", mean, sd, min, max),
            Distribution::LogNormal {
                median,
                sigma,
                min,
                max,
            } => ("log-normal", median, sigma, min, max),
            Distribution::Uniform { .. } => unreachable!("no uniform case"),
        };
        let (min, max) = (bound(min), bound(max));
        for u in probabilities() {
            let x = d.quantile(u);
            writeln!(
                csv,
                "{name},{kind},{loc:?},{scale:?},{min},{max},{u:?},{x:?}"
            )
            .unwrap();
        }
    }
    std::fs::write(dir.join("quantiles.csv"), csv).unwrap();
    common::run_python_check(&python, "check_distributions.py", &dir);
}
