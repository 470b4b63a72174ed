//! `hemocosim ensemble`: ensemble files and their errors, local runs (resume, failed and
//! missing tasks, cohorts, the Saltelli design's indices), and the same tasks on a real
//! single-node Slurm cluster.
//!
//! One test binary, a module per file: `cargo test --test ensemble [FILTER]`.

#[path = "../common/mod.rs"]
mod common;

mod local;
mod slurm;

use std::path::Path;

/// The coarse 2D and 1D settings of every test ensemble (a task takes about 2 s in a debug
/// build): the uniform level-0 mesh, 20 steps per cycle, 2 cycles, 40 waveform samples.
pub const COARSE: &str = r#"
[lesion2d]
mesh = "uniform"
mesh_level = 0
steps_per_cycle = 20
cycles = 2

[network1d]
samples_per_cycle = 40
"#;

/// Writes `name` in `dir` with `body` and the coarse settings; returns its path.
pub fn ensemble_file(dir: &Path, name: &str, body: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, format!("{body}\n{COARSE}")).unwrap();
    p
}

/// Runs `hemocosim -q ensemble FILE --out DIR --jobs 2`, which must succeed.
pub fn run_ensemble(file: &Path, dir: &Path) {
    let out = common::hemocosim([
        "-q".as_ref(),
        "ensemble".as_ref(),
        file.as_os_str(),
        "--out".as_ref(),
        dir.as_os_str(),
        "--jobs".as_ref(),
        "2".as_ref(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
}

/// `samples.csv` without its `wall_s` column (the one column that differs between runs).
pub fn samples_without_wall(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    text.lines()
        .map(|l| l.rsplit_once(',').unwrap().0.to_owned() + "\n")
        .collect()
}
