//! `arterial69`: the 55 systemic arteries of `arterial61` with a physiological left coronary
//! tree — the left main, the LAD with its first septal and two diagonal branches, the LCx with
//! two obtuse marginals — and the right coronary artery, every coronary terminal a Kim et al.
//! 2010 bed with intramyocardial pressure.
//!
//! Why: `arterial61`'s `lad_distal` is one 32 mm segment tapering to Ø 1.5 mm that carries all
//! the LAD's flow; at hyperaemia its losses, not the microvasculature, limit the flow. Here each
//! territory drains through a branch of its own size, so the epicardial arteries are nearly
//! lossless without a stenosis and the microvascular resistance sets the flow, as in a normal
//! heart.
//!
//! - **Diameters** after Dodge et al. 1992 (QCA of 83 normal arteriograms; right-dominant men):
//!   left main 4.5 ± 0.5 mm, proximal LAD 3.7 ± 0.4, distal LAD 1.9 ± 0.4, proximal LCx
//!   3.4 ± 0.5 mm; mid LAD after Vieweg et al. 1976 (2.3–2.5 mm); the branches so that each
//!   bifurcation keeps Murray's d³ sum within 10 % (checked by a test).
//! - **Lengths** after the image-based left coronary tree of svOneDSolver's test case
//!   (LAD 107 mm, LCx 147 mm, side branches 30–49 mm), rounded.
//! - **Beds**: [`super::kim_coronary`] (R_a : R_am : R_v = 32 : 52 : 16 %, the time constants of
//!   svOneDSolver's coronary case, P_im = the LV pressure for the left beds, the RV pressure for
//!   the right). Each bed's total resistance gives it a resting flow in proportion to the cube of
//!   its terminal branch's inlet diameter (Murray's law) at the inlet's mean pressure, scaled so
//!   that the left beds take [`REST_LEFT_FLOW`]; the RCA (`arterial61`'s two unbranched
//!   segments) gets its bed by the same rule.
//! - **Stenosis**: the proximal LAD (20 mm) holds a cosine stenosis centred at 10 mm over
//!   10 mm, 50 % by diameter unless told otherwise.

use super::{coronary_segment, kim_coronary, systemic55, try_sherwin_network};
use crate::network1d::boundary::{Outlet, SigmoidPressure};
use crate::network1d::network::{Network, NetworkError};
use crate::network1d::vessel::{CosineStenosis, SeverityKind, VesselSpec};
use crate::units::{ML_M3, MMHG_PA};

/// The left coronary artery's resting flow [m³/s] that the beds are sized for: 2 mL/s
/// (120 mL/min; resting myocardial blood flow ≈ 1 mL/min/g, Uren et al. 1994, over the ≈ 120 g
/// of left-ventricular myocardium a right-dominant left coronary perfuses). The flow the model
/// gives is lower: the intramyocardial pressure impedes systolic inflow.
pub const REST_LEFT_FLOW: f64 = 2.0 * ML_M3;

/// One coronary segment.
#[derive(Debug, Clone, Copy)]
pub struct Segment {
    /// Vessel name.
    pub name: &'static str,
    /// Node it starts at (1: the aortic root).
    pub from: u32,
    /// Node it ends at.
    pub to: u32,
    /// Length [mm].
    pub length_mm: f64,
    /// Inlet diameter [mm].
    pub d_in_mm: f64,
    /// Outlet diameter [mm].
    pub d_out_mm: f64,
    /// Whether it ends in a coronary bed.
    pub terminal: bool,
    /// Left coronary (P_im = the LV pressure) or right (the RV pressure).
    pub left: bool,
}

impl Segment {
    /// The segment as a vessel of Young's modulus `e` [Pa] (wall h = Ø/10), ending in
    /// `outlet`.
    fn vessel(&self, e: f64, outlet: Option<Outlet>) -> VesselSpec {
        coronary_segment(
            self.name,
            self.from,
            self.to,
            self.length_mm,
            self.d_in_mm,
            self.d_out_mm,
            e,
            outlet,
        )
    }
}

const fn seg(
    name: &'static str,
    from: u32,
    to: u32,
    length_mm: f64,
    d: (f64, f64),
    terminal: bool,
    left: bool,
) -> Segment {
    Segment {
        name,
        from,
        to,
        length_mm,
        d_in_mm: d.0,
        d_out_mm: d.1,
        terminal,
        left,
    }
}

/// The coronary tree: the left tree, then the RCA (`arterial61`'s two segments, Reymond 2009).
pub const CORONARY_TREE: [Segment; 14] = [
    seg("left_main", 1, 101, 10.0, (4.6, 4.4), false, true),
    seg("lad_proximal", 101, 102, 20.0, (3.7, 3.4), false, true),
    seg("septal_1", 102, 110, 30.0, (1.6, 1.2), true, true),
    seg("diagonal_1", 102, 111, 40.0, (2.3, 1.6), true, true),
    seg("lad_mid", 102, 103, 35.0, (2.9, 2.6), false, true),
    seg("diagonal_2", 103, 112, 35.0, (1.9, 1.4), true, true),
    seg("lad_distal", 103, 113, 45.0, (2.2, 1.8), true, true),
    seg("lcx_proximal", 101, 104, 20.0, (3.4, 3.2), false, true),
    seg("marginal_1", 104, 114, 40.0, (2.4, 1.8), true, true),
    seg("lcx_mid", 104, 105, 25.0, (2.7, 2.6), false, true),
    seg("marginal_2", 105, 115, 35.0, (2.0, 1.5), true, true),
    seg("lcx_distal", 105, 116, 35.0, (2.1, 1.7), true, true),
    seg("rca_proximal", 1, 106, 26.85, (3.6, 3.1), false, false),
    seg("rca_distal", 106, 107, 26.85, (3.1, 2.6), true, false),
];

/// The segments of the LAD's territory (their beds' flows sum to the proximal LAD's).
pub const LAD_TERRITORY: [&str; 4] = ["septal_1", "diagonal_1", "diagonal_2", "lad_distal"];

/// Young's modulus of the left main [Pa] (Reymond 2009) and of the other coronaries.
const E_LEFT_MAIN: f64 = 7.73e5;
/// Young's modulus of the coronaries but the left main [Pa] (Reymond 2009).
pub const E_CORONARY: f64 = 8.6e5;

/// Peak right-ventricular pressure [Pa]: the right bed's P_im (a normal RV systolic pressure).
const RV_SYSTOLIC: f64 = 25.0 * MMHG_PA;

/// The inlet's mean pressure [Pa] over one period (trapezoid, 2 000 intervals).
fn mean_pressure(inlet: &SigmoidPressure) -> f64 {
    let n = 2000;
    let h = inlet.period / n as f64;
    let sum: f64 = (0..n)
        .map(|k| 0.5 * (inlet.eval(k as f64 * h) + inlet.eval((k + 1) as f64 * h)))
        .sum();
    sum / n as f64
}

/// Builds `arterial69` with a proximal-LAD stenosis of `severity` (fraction) of kind `kind`.
pub fn arterial69(severity: f64, kind: SeverityKind) -> Network {
    let left = CORONARY_TREE
        .iter()
        .filter(|s| s.left)
        .map(|s| {
            let e = if s.name == "left_main" {
                E_LEFT_MAIN
            } else {
                E_CORONARY
            };
            let mut v = s.vessel(e, None);
            if s.name == "lad_proximal" {
                v.stenosis = Some(CosineStenosis {
                    centre: 10e-3,
                    length: 10e-3,
                    severity,
                    kind,
                });
            }
            v
        })
        .collect();
    with_left_tree("arterial69", left)
        .unwrap_or_else(|e| panic!("built-in arterial69 is valid: {e}"))
}

/// `arterial69`'s systemic arteries and RCA with `left` as the left coronary tree (its root
/// leaves node 1, the aortic root; its own node labels above 1 000). Each terminal vessel of
/// `left` without an outlet gets a Kim bed by `arterial69`'s rule: a resting flow in proportion
/// to the cube of its inlet diameter (Murray's law) at the inlet's mean pressure, the left beds
/// taking [`REST_LEFT_FLOW`], P_im the LV pressure; the RCA's bed by the same rule with the RV
/// pressure (its wall E 0.86 MPa, h = Ø/10). A tree whose every terminal has an outlet
/// leaves nothing to size the beds by and is refused.
pub fn with_left_tree(name: &str, mut left: Vec<VesselSpec>) -> Result<Network, NetworkError> {
    let inlet = SigmoidPressure::default();
    let p = mean_pressure(&inlet);
    let sized: Vec<bool> = left
        .iter()
        .map(|v| v.outlet.is_none() && !left.iter().any(|o| o.from == v.to))
        .collect();
    // inlet diameters in mm (only their ratios count)
    let d3 = |v: &VesselSpec| (2e3 * v.tapered_radius(0.0)).powi(3);
    let left_sum: f64 = left
        .iter()
        .zip(&sized)
        .filter(|(_, s)| **s)
        .map(|(v, _)| d3(v))
        .sum();
    if left_sum == 0.0 {
        return Err(NetworkError::InvalidParameter {
            field: "left coronary tree",
            reason: "has no terminal vessel without an outlet to size the beds by".into(),
        });
    }
    // the bed of a terminal of inlet diameter cubed `c`: the mean pressure over its share of
    // the resting left flow
    let bed = |c: f64| p / (REST_LEFT_FLOW * c / left_sum);
    for (v, s) in left.iter_mut().zip(&sized) {
        if *s {
            let r = bed(d3(v));
            v.outlet = Some(Outlet::Coronary(kim_coronary(r, inlet.systolic, &inlet)));
        }
    }
    let mut vessels = systemic55();
    vessels.extend(left);
    for s in CORONARY_TREE.iter().filter(|s| !s.left) {
        let outlet = s.terminal.then(|| {
            let r = bed(s.d_in_mm.powi(3));
            Outlet::Coronary(kim_coronary(r, RV_SYSTOLIC, &inlet))
        });
        vessels.push(s.vessel(E_CORONARY, outlet));
    }
    try_sherwin_network(name, inlet, vessels)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each bifurcation of the left tree keeps Murray's law: the parent's outlet d³ within 10 %
    /// of the sum of its daughters' inlet d³.
    #[test]
    fn bifurcations_keep_murrays_law() {
        let mut checked = 0;
        for p in CORONARY_TREE.iter().filter(|s| s.left) {
            let daughters: f64 = CORONARY_TREE
                .iter()
                .filter(|d| d.from == p.to)
                .map(|d| d.d_in_mm.powi(3))
                .sum();
            if daughters == 0.0 {
                assert!(p.terminal, "{} ends without a bed", p.name);
                continue;
            }
            let parent = p.d_out_mm.powi(3);
            assert!(
                (daughters / parent - 1.0).abs() < 0.1,
                "{}: d³ {parent:.1} against daughters {daughters:.1}",
                p.name
            );
            checked += 1;
        }
        assert_eq!(checked, 5);
    }

    /// The left beds' conductances at the mean inlet pressure add up to the resting left flow,
    /// in proportion to their terminals' inlet diameters cubed, and the network has the 14
    /// coronary segments and eight coronary beds.
    #[test]
    fn beds_share_the_resting_left_flow() {
        let p = mean_pressure(&SigmoidPressure::default());
        let net = arterial69(0.5, SeverityKind::Diameter);
        let left: Vec<(f64, f64)> = CORONARY_TREE
            .iter()
            .filter(|s| s.terminal && s.left)
            .map(|s| {
                let v = &net.vessels[net.vessel_id(s.name).unwrap().index()];
                let Some(Outlet::Coronary(c)) = &v.outlet else {
                    panic!("{} has no Kim bed", s.name)
                };
                (p / (c.ra + c.ram + c.rv), s.d_in_mm.powi(3))
            })
            .collect();
        let q: f64 = left.iter().map(|b| b.0).sum();
        assert!((q / REST_LEFT_FLOW - 1.0).abs() < 1e-12);
        let d3: f64 = left.iter().map(|b| b.1).sum();
        for (qi, ci) in &left {
            assert!((qi / q / (ci / d3) - 1.0).abs() < 1e-12);
        }
        let net = arterial69(0.5, SeverityKind::Diameter);
        assert_eq!(net.vessels.len(), 69);
        let beds = net
            .vessels
            .iter()
            .filter(|v| matches!(v.outlet, Some(Outlet::Coronary(_))))
            .count();
        assert_eq!(beds, 8);
        let lad = &net.vessels[net.vessel_id("lad_proximal").unwrap().index()];
        assert_eq!(lad.stenosis.unwrap().kind, SeverityKind::Diameter);
    }
}
