//! Network files: our TOML format ([`load_toml`], [`parse_toml`]), openBF YAML networks
//! imported as they are ([`parse_openbf_yaml`]) and svOneDSolver input files
//! ([`super::svonedsolver`]).
//!
//! ## The TOML format (SI units)
//! ```toml
//! name = "aortic-bifurcation"
//! [blood]              # optional; defaults ρ = 1060 kg/m³, μ = 4 mPa·s
//! density = 1060.0
//! viscosity = 4.0e-3
//! [inlet]              # flow | flow_file | pressure | sigmoid_pressure | gaussian_flow
//! kind = "flow_file"
//! file = "ibif_inlet.dat"   # two columns t [s], Q [m³/s]; relative to this file
//! [[vessel]]
//! name = "parent"
//! from = 1                  # node labels; the inlet node is the one no vessel ends at
//! to = 2
//! length = 0.086            # m
//! radius_in = 7.581e-3      # m (radius_out for a taper; or a profile:
//!                           # radius_table = { x = [...], r = [...] }, ends = radius_in/out)
//! wall_thickness = 0.9e-3   # m (absent: openBF's empirical h(r0))
//! young_modulus = 5.0e5     # Pa; β = (4/3)√π E h / A0 (Sherwin's convention)
//!                           # or, instead of E and h: stiffness = { k1, k2, k3 },
//!                           # E h / r0 = k1 e^(k2 r0) + k3 [Pa] (svOneDSolver's materials)
//! [[vessel]]
//! name = "d1"
//! from = 2
//! to = 3
//! length = 0.085
//! radius_in = 5.492e-3
//! wall_thickness = 0.68e-3
//! young_modulus = 7.0e5
//! outlet = { kind = "windkessel3", r1 = 6.8123e7, r2 = 3.1013e9, c = 3.6664e-10 }
//! stenosis = { centre = 0.04, length = 0.01, severity = 0.5, kind = "area" }
//! ```
//! Outlet kinds: `reflection` (`rt`), `resistance` (`r`, `p_out`), `windkessel3` (`r1`, `r2`, `c`,
//! `p_v`), `coronary` (Kim et al. 2010: `ra`, `ram`, `rv`, `ca`, `cim`, `p_v`, optional `p_im` table
//! `{ t = [...], v = [...] }`). Unknown keys are errors.
//!
//! ## openBF YAML
//! Keys `label, sn, tn, L, E, R0 | Rp, Rd, h0, M, gamma_profile, Pext, outlet, R1, R2, Cc, Rt` are
//! mapped one to one. openBF's β is `β_openBF = β·√A0` for the same E and h0, so E and h0 are taken
//! as they are and the physics is identical. A `wk3` outlet without `R2` (Matthys 2007) takes R1 as
//! the total peripheral resistance, split into the characteristic impedance ρc0/A0 and the rest;
//! `wk2` is `R1 ∥ Cc` (R1 = 0 in our three-element form); missing `gamma_profile` is openBF's 9.

use std::path::Path;

use serde::Deserialize;

use super::boundary::{Inlet, Outlet, Waveform, WaveformError};
use super::network::{Network, NetworkError, NetworkSpec};
use super::tube::{self, Blood};
use super::vessel::VesselSpec;

/// Why a network file could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file could not be read.
    #[error("cannot read `{path}`: {source}")]
    Io {
        /// Path.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// TOML syntax or schema error (unknown keys included).
    #[error("invalid network TOML: {0}")]
    Toml(#[from] toml::de::Error),
    /// YAML syntax or schema error (unknown keys included).
    #[error("invalid openBF YAML: {0}")]
    Yaml(#[from] serde_yaml::Error),
    /// An openBF feature we do not model.
    #[error("openBF vessel `{vessel}`: {reason}")]
    Unsupported {
        /// Vessel label.
        vessel: String,
        /// What is not supported.
        reason: String,
    },
    /// A bad waveform file.
    #[error("inlet file `{path}`: {source}")]
    Waveform {
        /// Path.
        path: String,
        /// Cause.
        source: WaveformError,
    },
    /// An svOneDSolver input file that could not be read.
    #[error("svOneDSolver file: {0}")]
    SvOneDSolver(#[from] super::svonedsolver::SvError),
    /// The network failed validation.
    #[error(transparent)]
    Network(#[from] NetworkError),
}

fn read(path: &Path) -> Result<String, LoadError> {
    std::fs::read_to_string(path).map_err(|source| LoadError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// Parses TOML text; `flow_file` inlets are read through `read_file(name)`.
pub fn parse_toml(
    text: &str,
    read_file: impl Fn(&str) -> Result<String, LoadError>,
) -> Result<Network, LoadError> {
    let mut spec: NetworkSpec = toml::from_str(text)?;
    if let Inlet::FlowFile { file } = &spec.inlet {
        let waveform = Waveform::parse_two_column(&read_file(file)?).map_err(|source| {
            LoadError::Waveform {
                path: file.clone(),
                source,
            }
        })?;
        spec.inlet = Inlet::Flow { waveform };
    }
    Ok(Network::new(spec)?)
}

/// Loads a network file: `.yaml`/`.yml` as openBF, `.in` as svOneDSolver, anything else as our
/// TOML.
pub fn load(path: &Path) -> Result<Network, LoadError> {
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let text = read(path)?;
    let reader = |name: &str| read(&dir.join(name));
    match path.extension().and_then(|e| e.to_str()) {
        Some("yaml") | Some("yml") => parse_openbf_yaml(&text, reader),
        Some("in") => Ok(Network::new(super::svonedsolver::parse(&text)?.spec)?),
        _ => parse_toml(&text, reader),
    }
}

/// Loads our TOML format from a file.
pub fn load_toml(path: &Path) -> Result<Network, LoadError> {
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    parse_toml(&read(path)?, |name| read(&dir.join(name)))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)]
struct ObfFile {
    project_name: String,
    #[serde(default)]
    inlet_file: Option<String>,
    #[serde(default)]
    write_results: Vec<String>,
    blood: ObfBlood,
    #[serde(default)]
    solver: Option<ObfSolver>,
    network: Vec<ObfVessel>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObfBlood {
    rho: f64,
    mu: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(dead_code, non_snake_case)]
struct ObfSolver {
    Ccfl: Option<f64>,
    cycles: Option<u32>,
    jump: Option<u32>,
    convergence_tolerance: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
struct ObfVessel {
    label: String,
    sn: u32,
    tn: u32,
    L: f64,
    E: f64,
    #[serde(default)]
    M: Option<usize>,
    #[serde(default)]
    R0: Option<f64>,
    #[serde(default)]
    Rp: Option<f64>,
    #[serde(default)]
    Rd: Option<f64>,
    #[serde(default)]
    h0: Option<f64>,
    #[serde(default, alias = "gamma profile")]
    gamma_profile: Option<f64>,
    #[serde(default)]
    Pext: Option<f64>,
    #[serde(default)]
    outlet: Option<String>,
    #[serde(default)]
    R1: Option<f64>,
    #[serde(default)]
    R2: Option<f64>,
    #[serde(default)]
    Cc: Option<f64>,
    #[serde(default)]
    Rt: Option<f64>,
    #[serde(default)]
    inlet_impedance_matching: Option<bool>,
}

/// Imports an openBF YAML network; the inlet file is read through `read_file(name)`.
pub fn parse_openbf_yaml(
    text: &str,
    read_file: impl Fn(&str) -> Result<String, LoadError>,
) -> Result<Network, LoadError> {
    let f: ObfFile = serde_yaml::from_str(text)?;
    let blood = Blood {
        density: f.blood.rho,
        viscosity: f.blood.mu,
    };
    // openBF's default inlet file name is `<project_name>_inlet.dat`
    let inlet_file = f
        .inlet_file
        .clone()
        .unwrap_or_else(|| format!("{}_inlet.dat", f.project_name));
    let waveform = Waveform::parse_two_column(&read_file(&inlet_file)?).map_err(|source| {
        LoadError::Waveform {
            path: inlet_file.clone(),
            source,
        }
    })?;
    let mut vessels = Vec::with_capacity(f.network.len());
    for v in &f.network {
        let unsupported = |reason: &str| LoadError::Unsupported {
            vessel: v.label.clone(),
            reason: reason.into(),
        };
        if v.inlet_impedance_matching == Some(true) {
            return Err(unsupported(
                "inlet_impedance_matching = true is not supported",
            ));
        }
        let (rp, rd) = match (v.R0, v.Rp, v.Rd) {
            (Some(r), None, None) => (r, r),
            (None, Some(p), Some(d)) => (p, d),
            (None, Some(p), None) => (p, p),
            _ => return Err(unsupported("give either R0 or Rp (and Rd)")),
        };
        let mut spec = VesselSpec {
            name: v.label.clone(),
            from: v.sn,
            to: v.tn,
            length: v.L,
            radius_in: rp,
            radius_out: (rd != rp).then_some(rd),
            radius_table: None,
            wall_thickness: v.h0,
            young_modulus: v.E,
            stiffness: None,
            external_pressure: v.Pext.unwrap_or(0.0),
            profile: v.gamma_profile.unwrap_or(9.0),
            points: v.M.map(|m| m.max(3)),
            stenosis: None,
            outlet: None,
        };
        let kind = v.outlet.as_deref().or(if v.R1.is_some() {
            Some("wk3")
        } else if v.Rt.is_some() {
            Some("reflection")
        } else {
            None
        });
        spec.outlet = match kind {
            None => None,
            Some("reflection") => Some(Outlet::Reflection {
                rt: v
                    .Rt
                    .ok_or_else(|| unsupported("reflection outlet needs Rt"))?,
            }),
            Some("wk2") => Some(Outlet::Windkessel3 {
                r1: 0.0,
                r2: v.R1.ok_or_else(|| unsupported("wk2 outlet needs R1"))?,
                c: v.Cc.ok_or_else(|| unsupported("wk2 outlet needs Cc"))?,
                p_v: 0.0,
            }),
            Some("wk3") => {
                let r1 = v.R1.ok_or_else(|| unsupported("wk3 outlet needs R1"))?;
                let c = v.Cc.ok_or_else(|| unsupported("wk3 outlet needs Cc"))?;
                let (r1, r2) = match v.R2 {
                    Some(r2) => (r1, r2),
                    None => {
                        let (a0, b) = spec.wall(spec.length);
                        let z0 = blood.density * tube::wave_speed(a0, b, blood.density) / a0;
                        if z0 >= r1 {
                            return Err(unsupported(
                                "wk3 without R2: R1 is below the characteristic impedance",
                            ));
                        }
                        (z0, r1 - z0)
                    }
                };
                Some(Outlet::Windkessel3 {
                    r1,
                    r2,
                    c,
                    p_v: 0.0,
                })
            }
            Some(other) => {
                return Err(unsupported(&format!(
                    "outlet type `{other}` is not supported"
                )))
            }
        };
        vessels.push(spec);
    }
    Ok(Network::new(NetworkSpec {
        name: f.project_name,
        blood,
        initial_pressure: None,
        inlet: Inlet::Flow { waveform },
        vessels,
        links: Vec::new(),
    })?)
}
