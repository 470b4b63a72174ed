//! `tools fmu`: builds the FMU library and packs `target/fmu/Stenosis2D-fmi2.fmu` (library in
//! `binaries/linux64/`) and `target/fmu/Stenosis2D-fmi3.fmu` (`binaries/x86_64-linux/`).
//!
//! Stages: `cargo build -p hemocosim-fmu` (release or debug) → a staging tree per FMI version with
//! the modelDescription.xml generated from the crate's variable table and the shared library
//! copied as `Stenosis2D.so` → zipped with the system `zip` tool.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Builds and packs both FMUs; returns their paths.
pub fn build(root: &Path, release: bool) -> Result<Vec<PathBuf>> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.current_dir(root)
        .args(["build", "-q", "-p", "hemocosim-fmu", "--lib"]);
    if release {
        cmd.arg("--release");
    }
    let status = cmd
        .status()
        .context("running cargo build for the FMU library")?;
    if !status.success() {
        bail!("cargo build -p hemocosim-fmu failed ({status})");
    }
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"));
    let lib = target
        .join(if release { "release" } else { "debug" })
        .join("libhemocosim_fmu.so");
    if !lib.is_file() {
        bail!("the FMU library {} was not built", lib.display());
    }
    let out = target.join("fmu");
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut written = Vec::new();
    for (version, platform, xml) in [
        (
            "fmi2",
            "linux64",
            hemocosim_fmu::vars::model_description_fmi2(),
        ),
        (
            "fmi3",
            "x86_64-linux",
            hemocosim_fmu::vars::model_description_fmi3(),
        ),
    ] {
        let stage = out.join(format!("stage-{version}"));
        if stage.exists() {
            std::fs::remove_dir_all(&stage)?;
        }
        let bin = stage.join("binaries").join(platform);
        std::fs::create_dir_all(&bin)?;
        std::fs::write(stage.join("modelDescription.xml"), xml)?;
        std::fs::copy(&lib, bin.join("Stenosis2D.so"))
            .with_context(|| format!("copying {}", lib.display()))?;
        let fmu = out.join(format!("Stenosis2D-{version}.fmu"));
        if fmu.exists() {
            std::fs::remove_file(&fmu)?;
        }
        let status = Command::new("zip")
            .current_dir(&stage)
            .args(["-q", "-r", "-X"])
            .arg(&fmu)
            .args(["modelDescription.xml", "binaries"])
            .status()
            .context("running zip (install the `zip` package)")?;
        if !status.success() {
            bail!("zip failed for {}", fmu.display());
        }
        std::fs::remove_dir_all(&stage)?;
        written.push(fmu);
    }
    Ok(written)
}
