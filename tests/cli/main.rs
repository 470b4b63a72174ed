//! The command-line frame: help, version, exit codes and the `schema` subcommand, run as a real
//! process the way a user runs it. The commands' own tests are with their concern
//! (`tests/network1d/cli.rs`, `tests/stenosis2d/cli.rs`, `tests/heart/cli.rs`, …).

#[path = "../common/mod.rs"]
mod common;

use crate::common::{hemocosim, tmp_dir};

#[test]
fn help_and_version() {
    let out = hemocosim(["--help"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("Usage: hemocosim"), "{text}");
    assert!(text.contains("schema"), "{text}");
    let out = hemocosim(["--version"]);
    assert!(out.status.success());
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        format!("hemocosim {}", env!("CARGO_PKG_VERSION"))
    );
}

/// Usage errors exit with 2 (clap's convention), with a message on stderr.
#[test]
fn usage_errors_exit_2() {
    for args in [&["no-such-command"][..], &["schema", "--no-such-flag"], &[]] {
        let out = hemocosim(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(!out.stderr.is_empty());
    }
}

/// Runtime errors exit with 1 and one sentence naming what failed.
#[test]
fn runtime_errors_exit_1_with_one_sentence() {
    let dir = tmp_dir("runtime-error");
    let blocker = dir.join("a-file");
    std::fs::write(&blocker, "x").unwrap();
    let target = blocker.join("sub");
    let out = hemocosim(["schema", "--out", target.to_str().unwrap()]);
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("error: cannot create output folder"),
        "{err}"
    );
}

#[test]
fn schema_document_lists_every_type() {
    let out = hemocosim(["schema"]);
    assert!(out.status.success());
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["schema_version"], hemocosim::msgs::SCHEMA_VERSION);
    let types = doc["types"].as_object().unwrap();
    for t in [
        "hemocosim::InterfaceState",
        "hemocosim::LesionResponse",
        "hemocosim::RunHeader",
        "hemocosim::CouplingIteration",
        "hemocosim::StepTiming",
        "hemocosim::HeartLoad",
        "hemocosim::HeartOutput",
    ] {
        assert!(types.contains_key(t), "{t}");
    }
}
