//! What the test binaries share: the binary under test, fresh temporary folders, the test data,
//! the Python of the Python-side checks, a test binary re-invoked as a partner process, and the
//! helpers of the co-simulation ([`cosim`]) and transport ([`transport`], [`tls`]) tests.
//!
//! Every binary (`tests/<concern>/main.rs`) includes this module with
//! `#[path = "../common/mod.rs"] mod common;`. The tests of one binary run in one process, in
//! parallel threads, so whatever names a shared resource here — a folder, a run id, a port — is
//! unique per process and per caller: no two tests meet in one, whichever binary they are in.

// Each binary uses only some of these helpers; the others would be dead code in it.
#![allow(dead_code)]

pub mod cosim;
#[cfg(feature = "zenoh")]
pub mod tls;
pub mod transport;

use std::ffi::OsStr;
use std::panic::Location;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The binary under test.
pub const EXE: &str = env!("CARGO_BIN_EXE_hemocosim");

/// A command running the binary under test.
pub fn command() -> Command {
    Command::new(EXE)
}

/// Runs `hemocosim ARGS…` to its end, stdout and stderr captured.
pub fn hemocosim<S: AsRef<OsStr>>(args: impl IntoIterator<Item = S>) -> Output {
    command()
        .args(args)
        .output()
        .expect("the hemocosim binary runs")
}

/// The test data file or folder `tests/data/<rel>` (provenance in the `SOURCE.txt` beside it).
pub fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

/// The JSON document in the file `path` (a `summary.json`, a saved case, …).
pub fn read_json(path: impl AsRef<Path>) -> serde_json::Value {
    let path = path.as_ref();
    let text =
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("parsing {}: {e}", path.display()))
}

/// This process's folder for temporary files: `<tmp>/hemocosim-tests-<pid>`.
fn tmp_root() -> PathBuf {
    std::env::temp_dir().join(format!("hemocosim-tests-{}", std::process::id()))
}

/// The test file that called: `tests/heart/cli.rs` gives `heart-cli`.
#[track_caller]
fn caller_key() -> String {
    let file = Location::caller().file().replace('\\', "/");
    let rel = file.rsplit_once("tests/").map_or(file.as_str(), |(_, r)| r);
    rel.trim_end_matches(".rs").replace('/', "-")
}

/// A fresh, empty temporary folder `<tmp>/hemocosim-tests-<pid>/<test file>/<name>`, removed
/// first if an earlier call left it. The calling test file is part of the path, so `name` need
/// only be unique within that file (and the test of the file that uses it).
#[track_caller]
pub fn tmp_dir(name: &str) -> PathBuf {
    let d = tmp_root().join(caller_key()).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create a temporary folder");
    d
}

/// The path of a temporary file `name` in the calling test file's own folder
/// (`<tmp>/hemocosim-tests-<pid>/<test file>/`, created); the file is not touched.
#[track_caller]
pub fn tmp_path(name: &str) -> PathBuf {
    let d = tmp_root().join(caller_key());
    std::fs::create_dir_all(&d).expect("create a temporary folder");
    d.join(name)
}

/// The Python of the Python-side checks: `HEMOCOSIM_PYTHON`, one with the packages of
/// `tools/requirements-test.txt` (`tools/test` sets it to its `.venv/bin/python`). `None`, with
/// a note on stderr that `what` is skipped, when it is not set.
pub fn python(what: &str) -> Option<String> {
    let python = std::env::var("HEMOCOSIM_PYTHON").ok();
    if python.is_none() {
        eprintln!("HEMOCOSIM_PYTHON not set: skipping {what}");
    }
    python
}

/// Runs the Python check `tests/python/<script> DIR` with `python`; panics with its output if
/// it fails, and shows what it printed.
pub fn run_python_check(python: &str, script: &str, dir: &Path) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/python")
        .join(script);
    let o = Command::new(python)
        .arg(path)
        .arg(dir)
        .output()
        .expect("run the Python check");
    let text = String::from_utf8_lossy(&o.stdout);
    eprintln!("{text}");
    assert!(
        o.status.success(),
        "{script} failed:\n{text}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The reference Python reader (`tests/python/check_mcap.py`: the `mcap` package with
/// `jsonschema`) accepts the recording `mcap`: a channel per topic, valid JSON Schemas, every
/// message valid, `exchanges` interface states and responses. Panics with its output if not.
pub fn check_mcap_with_python(python: &str, mcap: &Path, exchanges: u64) {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/python/check_mcap.py");
    let out = Command::new(python)
        .arg(script)
        .arg(mcap)
        .args(["--exchanges", &exchanges.to_string()])
        .output()
        .expect("run the Python check");
    assert!(
        out.status.success(),
        "Python check failed:\nstdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// This test binary run again as a child process that runs only the test `name` of the module
/// `module` (the caller's `module_path!()`), on one thread, its output not captured: a partner
/// process played by a test that does nothing unless the parent set its environment variable.
pub fn reinvoke(module: &str, name: &str) -> Command {
    // Test names leave out the crate: `record::mcap` holds the test `mcap::<name>`.
    let path = match module.split_once("::") {
        Some((_, inner)) => format!("{inner}::{name}"),
        None => name.to_owned(),
    };
    let mut c = Command::new(std::env::current_exe().expect("the test binary's path"));
    c.args(["--exact", &path, "--nocapture", "--test-threads=1"]);
    c
}
