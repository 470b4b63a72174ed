//! Built-in networks, embedded in the binary (sources in `src/network1d/builtin/SOURCE.txt`).
//!
//! | name | what | source |
//! |---|---|---|
//! | `arterial61` | 55-artery Stergiopulos/Sherwin network + 6 coronary segments, stenosed proximal LAD | table of Sherwin et al. 2003 (via pylsewave); coronary dimensions from Reymond et al. 2009 (via first_blood) |
//! | `arterial69` | the same 55 arteries + a physiological coronary tree (LAD with septal and diagonals, LCx with marginals, RCA), Kim beds with P_im on every terminal, 50 % DS proximal-LAD stenosis | [`coronary`]: Dodge et al. 1992 diameters, Murray-law beds (docs/coronary-physiology.md) |
//! | `boileau-single-pulse` | Boileau 2015 case 1: 10 m straight tube, Gaussian flow pulse, non-reflecting outlet | Boileau et al. 2015, Nektar++ `singlePulse.xml` parameters |
//! | `boileau-cca`, `boileau-uta`, `boileau-aortic-bifurcation` | Boileau 2015 cases 2–4 | openBF `models/boileau2015` |
//! | `matthys37` | Matthys 2007 in-vitro 37 silicone tubes | openBF `models/matthys2007` |
//! | `adan56` | Boileau 2015 case 6, ADAN56 (77 segments) | openBF `models/boileau2015/adan56` |
//!
//! `arterial61`: the 55 segments of `Arterial_Network_55.txt` joined as in Sherwin et al. 2003
//! (Fig. 2 of that paper), wall E and h from the table. The coronary tree takes off at the end of
//! the ascending aorta (the aortic root in a 4 cm ascending segment): left main (5 mm,
//! Ø 4.9→4.7 mm, E 0.773 MPa), proximal LAD (15 mm, Ø 3.8→3.07 mm) with a cosine stenosis of
//! 50 % *area* centred in it over 10 mm, distal LAD (32 mm, Ø 3.07→1.5 mm), LCx (26 mm,
//! Ø 3.5→3.1 mm), proximal and distal RCA (26.85 mm each, Ø 3.6→3.1→2.6 mm), E 0.86 MPa and
//! h = Ø/10 as in Reymond 2009. Inlet: the default [`SigmoidPressure`] (120/80 mmHg, 60 bpm);
//! every outlet R_t = 0 (the seed's zero reflection), relative to the initial state at the
//! diastolic pressure of 80 mmHg. Blood ρ = 1060 kg/m³, μ = 3.5 mPa·s. `arterial61-coronary-wk` is
//! the same network with Reymond's coronary Windkessels ([`CoronaryOutlets::Windkessel`]),
//! `arterial61-coronary-kim` with Kim et al. 2010 open-loop coronary beds at rest
//! ([`CoronaryOutlets::Kim`]).

use super::boundary::{Coronary, Inlet, Outlet, SigmoidPressure, Waveform};
use super::io::{parse_openbf_yaml, parse_toml, LoadError};
use super::network::{Network, NetworkSpec};
use super::tube::Blood;
use super::vessel::{CosineStenosis, SeverityKind, VesselSpec};
use crate::units::MMHG_PA;

mod coronary;
pub use coronary::{
    arterial69, with_left_tree, Segment, CORONARY_TREE, E_CORONARY, LAD_TERRITORY, REST_LEFT_FLOW,
};

/// Names of the built-in networks.
pub const NAMES: &[&str] = &[
    "arterial61",
    "arterial69",
    "boileau-single-pulse",
    "boileau-cca",
    "boileau-uta",
    "boileau-aortic-bifurcation",
    "matthys37",
    "adan56",
];

const SINGLE_PULSE: &str = r#"
name = "boileau-single-pulse"
[blood]
density = 1050.0
viscosity = 0.0
[inlet]
kind = "gaussian_flow"
q_peak = 1.0e-6
t_peak = 0.05
width = 0.01
period = 2.0
[[vessel]]
name = "tube"
from = 1
to = 2
length = 10.0
radius_in = 0.01
wall_thickness = 1.5e-3
young_modulus = 4.0e5
points = 1001
outlet = { kind = "reflection", rt = 0.0 }
"#;

/// The single-pulse case as TOML text (Boileau 2015 case 1: L = 10 m, r0 = 1 cm, E = 400 kPa,
/// h = 1.5 mm, ρ = 1050 kg/m³, inviscid, Q(t) = 10⁻⁶ exp(−10⁴ (t − 0.05)²) m³/s, R_t = 0).
pub fn single_pulse_toml() -> &'static str {
    SINGLE_PULSE
}

fn openbf(yaml: &str, inlet_name: &str, inlet: &str) -> Result<Network, LoadError> {
    parse_openbf_yaml(yaml, |name| {
        if name == inlet_name {
            Ok(inlet.to_string())
        } else {
            Err(LoadError::Unsupported {
                vessel: String::new(),
                reason: format!("built-in inlet file `{name}` unknown"),
            })
        }
    })
}

/// Table 55 connectivity: (id, parent id); 0 = the inlet.
const PARENT_55: [(u32, u32); 55] = [
    (1, 0),
    (2, 1),
    (3, 1),
    (4, 3),
    (5, 3),
    (6, 4),
    (7, 4),
    (8, 7),
    (9, 7),
    (10, 9),
    (11, 9),
    (12, 5),
    (13, 5),
    (14, 2),
    (15, 2),
    (16, 15),
    (17, 15),
    (18, 14),
    (19, 14),
    (20, 19),
    (21, 19),
    (22, 21),
    (23, 21),
    (24, 23),
    (25, 23),
    (26, 18),
    (27, 18),
    (28, 27),
    (29, 27),
    (30, 29),
    (31, 29),
    (32, 30),
    (33, 30),
    (34, 28),
    (35, 28),
    (36, 35),
    (37, 35),
    (38, 37),
    (39, 37),
    (40, 39),
    (41, 39),
    (42, 41),
    (43, 41),
    (44, 43),
    (45, 43),
    (46, 44),
    (47, 44),
    (48, 46),
    (49, 46),
    (50, 42),
    (51, 42),
    (52, 50),
    (53, 50),
    (54, 52),
    (55, 52),
];

fn snake(name: &str) -> String {
    name.replace("\\;", " ")
        .replace('.', " ")
        .split_whitespace()
        .map(|w| w.to_lowercase())
        .collect::<Vec<_>>()
        .join("_")
}

/// Outlet models of the three coronary outlets of `arterial61`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CoronaryOutlets {
    /// R_t = 0 like every other outlet (the seed's choice).
    Reflection,
    /// Three-element Windkessels of Reymond et al. 2009 (first_blood `Abel_ref1` p1–p3):
    /// RCA R1 1.48e9, R2 5.93e9 Pa·s/m³, C 1.99e-12 m³/Pa; LAD and LCx R1 1.20e9, R2 4.81e9,
    /// C 1.99e-12.
    Windkessel,
    /// Open-loop coronary beds of Kim et al. 2010 ([`Outlet::Coronary`]), at rest. Each bed's
    /// total resistance is that of the Reymond Windkessel above (LAD, LCx: 6.01e9 Pa·s/m³; RCA
    /// 7.41e9), split as in Kim et al. 2010 (the proportions of svOneDSolver's coronary case
    /// `RCR_lc1_TABLE`): R_a 32 %, R_am 52 %, R_v 16 %. The compliances keep that case's time
    /// constants (C_a = 8.288e-12, C_im = 6.706e-11 m³/Pa at its total resistance 3.189e10
    /// Pa·s/m³, scaled by 3.189e10 / R; R_v·C_im ≈ 0.34 s): Reymond's 1.99e-12 m³/Pa would give
    /// the intramyocardial capacitor a 2 ms time constant and no diastolic dominance. p_v = 0.
    /// P_im(t) (Kim et al.: the left-ventricular pressure for the left coronary arteries, the
    /// right-ventricular for the right) is tabulated from the inlet's systolic gate
    /// ([`SigmoidPressure::systolic_gate`], its upstroke [`ISOVOLUMIC_CONTRACTION`] = 50 ms
    /// before the aortic one) times 120 mmHg (LV systolic = the inlet's aortic
    /// systolic pressure) for `lad_distal` and `lcx`, times 25 mmHg (a normal RV systolic
    /// pressure) for `rca_distal`; a coupled heart model replaces it through
    /// [`crate::network1d::Solver::set_intramyocardial_pressure`].
    Kim,
}

/// Isovolumic contraction time [s]: ventricular pressure rises this long before ejection (the
/// aortic upstroke t_on); 50 ms, a resting value (40–60 ms).
pub const ISOVOLUMIC_CONTRACTION: f64 = 0.05;

/// The Kim et al. 2010 coronary bed for total resistance `r` [Pa·s/m³] with the time constants of
/// svOneDSolver's `RCR_lc1_TABLE` (see [`CoronaryOutlets::Kim`]), P_im(t) = `p_im_peak` [Pa] ×
/// the systolic gate of `inlet` started [`ISOVOLUMIC_CONTRACTION`] earlier (201 samples a period).
pub fn kim_coronary(r: f64, p_im_peak: f64, inlet: &SigmoidPressure) -> Coronary {
    // svOneDSolver RCR_lc1_TABLE (CGS): Ra1 102060.056, Ra2 165847.591, Rv 51030.028 dyn·s/cm⁵
    // (0.32 : 0.52 : 0.16 of 318937.675 dyn·s/cm⁵ = 3.189e10 Pa·s/m³), Ca 8.28802e-7,
    // Cc 6.705759e-6 cm⁵/dyn (× 1e-5 m³/Pa)
    let scale = 3.18937675e10 / r;
    let n = 201;
    let t: Vec<f64> = (0..n)
        .map(|k| inlet.period * k as f64 / (n - 1) as f64)
        .collect();
    // the ventricle contracts isovolumically before ejection (≈ 50 ms at rest)
    let lv = SigmoidPressure {
        t_on: inlet.t_on - ISOVOLUMIC_CONTRACTION,
        ..*inlet
    };
    let v = t.iter().map(|&t| p_im_peak * lv.systolic_gate(t)).collect();
    Coronary {
        ra: 0.32 * r,
        ram: 0.52 * r,
        rv: 0.16 * r,
        ca: 8.28802e-12 * scale,
        cim: 6.705759e-11 * scale,
        p_v: 0.0,
        p_im: Some(Waveform { t, v }),
    }
}

/// The 55 arteries of `Arterial_Network_55.txt` joined as in Sherwin et al. 2003, every outlet
/// R_t = 0; node 1 is the end of the ascending aorta, where the coronaries take off.
fn systemic55() -> Vec<VesselSpec> {
    let table = include_str!("builtin/Arterial_Network_55.txt");
    let mut vessels = Vec::with_capacity(70);
    let mut has_child = [false; 56];
    for &(_, p) in &PARENT_55 {
        has_child[p as usize] = true;
    }
    for line in table.lines().filter(|l| !l.trim().is_empty()) {
        let f: Vec<&str> = line.split('&').map(str::trim).collect();
        let id: u32 = f[0].parse().expect("built-in table id");
        let num = |k: usize| -> f64 { f[k].parse().expect("built-in table number") };
        vessels.push(VesselSpec {
            name: snake(f[1]),
            from: PARENT_55[id as usize - 1].1,
            to: id,
            length: num(2) * 1e-2,
            radius_in: num(3) * 1e-2,
            radius_out: Some(num(4) * 1e-2),
            radius_table: None,
            wall_thickness: Some(num(5) * 1e-2),
            young_modulus: num(6) * 1e6,
            stiffness: None,
            external_pressure: 0.0,
            profile: 2.0,
            points: None,
            stenosis: None,
            outlet: if has_child[id as usize] {
                None
            } else {
                Some(Outlet::Reflection { rt: 0.0 })
            },
        });
    }
    vessels
}

/// A coronary segment `l_mm` long from Ø `d_in_mm` to `d_out_mm`, wall h = Ø/10 (Reymond 2009),
/// Young's modulus `e` [Pa], ending in `outlet` if it is terminal.
#[allow(clippy::too_many_arguments)]
fn coronary_segment(
    name: &str,
    from: u32,
    to: u32,
    l_mm: f64,
    d_in_mm: f64,
    d_out_mm: f64,
    e: f64,
    outlet: Option<Outlet>,
) -> VesselSpec {
    VesselSpec {
        name: name.into(),
        from,
        to,
        length: l_mm * 1e-3,
        radius_in: 0.5 * d_in_mm * 1e-3,
        radius_out: Some(0.5 * d_out_mm * 1e-3),
        radius_table: None,
        wall_thickness: Some(0.05 * (d_in_mm + d_out_mm) * 1e-3),
        young_modulus: e,
        stiffness: None,
        external_pressure: 0.0,
        profile: 2.0,
        points: None,
        stenosis: None,
        outlet,
    }
}

/// Builds `arterial61` with a proximal-LAD stenosis of `severity` (fraction) of kind `kind`.
pub fn arterial61(severity: f64, kind: SeverityKind, coronary: CoronaryOutlets) -> Network {
    let inlet = SigmoidPressure::default();
    let mut vessels = systemic55();
    let rt0 = || Some(Outlet::Reflection { rt: 0.0 });
    let cor = |name: &str, from, to, l_mm, d_in_mm, d_out_mm, e, terminal: bool| {
        coronary_segment(
            name,
            from,
            to,
            l_mm,
            d_in_mm,
            d_out_mm,
            e,
            if terminal { rt0() } else { None },
        )
    };
    // coronaries: node 1 is the end of the ascending aorta
    vessels.push(cor("left_main", 1, 101, 5.0, 4.9, 4.7, 7.73e5, false));
    let mut lad = cor("lad_proximal", 101, 102, 15.0, 3.8, 3.066, 8.6e5, false);
    lad.stenosis = Some(CosineStenosis {
        centre: 7.5e-3,
        length: 10e-3,
        severity,
        kind,
    });
    vessels.push(lad);
    vessels.push(cor("lad_distal", 102, 103, 32.0, 3.066, 1.5, 8.6e5, true));
    vessels.push(cor("lcx", 101, 104, 26.0, 3.5, 3.1, 8.6e5, true));
    vessels.push(cor("rca_proximal", 1, 105, 26.85, 3.6, 3.1, 8.6e5, false));
    vessels.push(cor("rca_distal", 105, 106, 26.85, 3.1, 2.6, 8.6e5, true));
    if coronary == CoronaryOutlets::Kim {
        for v in vessels.iter_mut() {
            let (r, p_im_peak) = match v.name.as_str() {
                "rca_distal" => (1.48e9 + 5.93e9, 25.0 * MMHG_PA),
                "lad_distal" | "lcx" => (1.20e9 + 4.81e9, inlet.systolic),
                _ => continue,
            };
            v.outlet = Some(Outlet::Coronary(kim_coronary(r, p_im_peak, &inlet)));
        }
    }
    if coronary == CoronaryOutlets::Windkessel {
        for v in vessels.iter_mut() {
            let (r1, r2) = match v.name.as_str() {
                "rca_distal" => (1.48e9, 5.93e9),
                "lad_distal" | "lcx" => (1.20e9, 4.81e9),
                _ => continue,
            };
            v.outlet = Some(Outlet::Windkessel3 {
                r1,
                r2,
                c: 1.99e-12,
                p_v: 0.0,
            });
        }
    }
    sherwin_network("arterial61", inlet, vessels)
}

/// A network of the Sherwin family: blood ρ = 1060 kg/m³, μ = 3.5 mPa·s, the sigmoid aortic
/// inlet, starting at rest at its diastolic pressure.
fn sherwin_network(name: &str, inlet: SigmoidPressure, vessels: Vec<VesselSpec>) -> Network {
    try_sherwin_network(name, inlet, vessels)
        .unwrap_or_else(|e| panic!("built-in {name} is valid: {e}"))
}

/// [`sherwin_network`] for vessels from outside: their errors are the caller's.
fn try_sherwin_network(
    name: &str,
    inlet: SigmoidPressure,
    vessels: Vec<VesselSpec>,
) -> Result<Network, super::network::NetworkError> {
    Network::new(NetworkSpec {
        name: name.into(),
        blood: Blood {
            density: 1060.0,
            viscosity: 3.5e-3,
        },
        initial_pressure: Some(inlet.diastolic),
        inlet: Inlet::SigmoidPressure(inlet),
        vessels,
        links: Vec::new(),
    })
}

/// A built-in network by name.
pub fn by_name(name: &str) -> Option<Network> {
    let net = match name {
        "arterial61" => Ok(arterial61(
            0.5,
            SeverityKind::Area,
            CoronaryOutlets::Reflection,
        )),
        "arterial61-coronary-wk" => Ok(arterial61(
            0.5,
            SeverityKind::Area,
            CoronaryOutlets::Windkessel,
        )),
        "arterial61-coronary-kim" => Ok(arterial61(0.5, SeverityKind::Area, CoronaryOutlets::Kim)),
        "arterial69" => Ok(arterial69(0.5, SeverityKind::Diameter)),
        "boileau-single-pulse" => parse_toml(SINGLE_PULSE, |_| unreachable!("no files")),
        "boileau-cca" => openbf(
            include_str!("builtin/cca.yaml"),
            "cca_inlet.dat",
            include_str!("builtin/cca_inlet.dat"),
        ),
        "boileau-uta" => openbf(
            include_str!("builtin/uta.yaml"),
            "uta_inlet.dat",
            include_str!("builtin/uta_inlet.dat"),
        ),
        "boileau-aortic-bifurcation" => openbf(
            include_str!("builtin/ibif.yaml"),
            "ibif_inlet.dat",
            include_str!("builtin/ibif_inlet.dat"),
        ),
        "matthys37" => openbf(
            include_str!("builtin/invitro_model.yaml"),
            "invitro_model_inlet.dat",
            include_str!("builtin/invitro_model_inlet.dat"),
        ),
        "adan56" => openbf(
            include_str!("builtin/adan56.yaml"),
            "adan56_inlet.dat",
            include_str!("builtin/adan56_inlet.dat"),
        ),
        _ => return None,
    };
    Some(net.expect("built-in networks are valid"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every built-in network loads and validates; arterial61 has 61 segments and a stenosis.
    #[test]
    fn builtins_load() {
        for n in NAMES {
            let net = by_name(n).unwrap_or_else(|| panic!("{n}"));
            assert!(!net.vessels.is_empty());
        }
        let a = by_name("arterial61").unwrap();
        let w = by_name("arterial61-coronary-wk").unwrap();
        let k = by_name("arterial61-coronary-kim").unwrap();
        for name in ["lad_distal", "lcx", "rca_distal"] {
            let v = k.vessel_id(name).unwrap();
            assert!(matches!(
                k.vessels[v.index()].outlet,
                Some(Outlet::Coronary(_))
            ));
        }
        let lad = w.vessel_id("lad_distal").unwrap();
        assert!(matches!(
            w.vessels[lad.index()].outlet,
            Some(Outlet::Windkessel3 { .. })
        ));
        assert_eq!(a.vessels.len(), 61);
        assert!(a.vessels.iter().any(|v| v.stenosis.is_some()));
        assert_eq!(by_name("adan56").unwrap().vessels.len(), 77);
        assert_eq!(by_name("matthys37").unwrap().vessels.len(), 37);
    }
}
