//! The ensemble designs and estimators against independent implementations on the same
//! numbers: the unscrambled Sobol sequence against scipy's `qmc.Sobol` (the same Joe–Kuo
//! direction numbers: bit for bit), and the first- and total-order indices of the Ishigami
//! function against SALib's `sobol.analyze` (to 1e-10) on the same outputs
//! (`tests/python/check_sensitivity.py`; needs `HEMOCOSIM_PYTHON`, set by `tools/test`).

use std::f64::consts::PI;
use std::fmt::Write;

use hemocosim::study::ensemble::indices::{ishigami, saltelli, sobol_indices};
use hemocosim::study::ensemble::sampling::{sobol, MAX_SOBOL_DIM};

use crate::common;

/// Every dimension of 4 096 unscrambled points equals scipy's, and SALib's estimators give
/// the same indices from the same Ishigami outputs.
#[test]
fn designs_and_indices_match_scipy_and_salib() {
    let Some(python) = common::python("the scipy / SALib comparison") else {
        return;
    };
    let dir = common::tmp_dir("sensitivity");
    let pts = sobol(4096, MAX_SOBOL_DIM, 0, None).unwrap();
    let mut csv = String::new();
    for row in &pts {
        let cells: Vec<String> = row.iter().map(|x| format!("{x:?}")).collect();
        writeln!(csv, "{}", cells.join(",")).unwrap();
    }
    std::fs::write(dir.join("sobol.csv"), csv).unwrap();
    let base = sobol(1024, 6, 0, Some(5)).unwrap();
    let design = saltelli(&base, 3);
    let y: Vec<f64> = design
        .points
        .iter()
        .map(|u| ishigami([0, 1, 2].map(|i| -PI + 2.0 * PI * u[i]), 7.0, 0.1))
        .collect();
    let mut out = format!("3,{}\n", design.base);
    for v in &y {
        writeln!(out, "{v:?}").unwrap();
    }
    std::fs::write(dir.join("saltelli.csv"), out).unwrap();
    let idx = sobol_indices(&y, &design, 10, 1.96, 1);
    let rows: Vec<String> = idx
        .iter()
        .map(|i| format!("{:?},{:?}", i.first, i.total))
        .collect();
    std::fs::write(dir.join("indices.csv"), rows.join("\n") + "\n").unwrap();
    common::run_python_check(&python, "check_sensitivity.py", &dir);
}
