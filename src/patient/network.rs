//! A centerline tree as the left coronary tree of the 1D network: a vessel per branch with the
//! branch's radius profile ([`crate::network1d::vessel::RadiusTable`]), joined as the branches
//! are, the root leaving the aortic root of `arterial69`'s systemic arteries
//! ([`builtin::with_left_tree`]: every terminal a Kim bed sized by Murray's law, P_im the LV
//! pressure; the RCA kept).
//!
//! Vessel `branch_<id>` runs over its branch's samples, from its inlet node (the aortic root
//! for the root, its parent's outlet node otherwise) to node 1000 + its index; the wall E =
//! 0.86 MPa, h = Ø/10 at the mean diameter (Reymond 2009, as `arterial69`'s coronaries), a grid
//! point every [`TREE_DX`] (the radius profile of a lesion needs them; a run's `points` or
//! `dx` option overrides it), the radii those of the lumen at [`IMAGE_PRESSURE`]. A
//! branch begins where its centerline does: the gap a bifurcation piece leaves between a parent
//! and its child is not a vessel (its length is not counted).

use super::centerline::Centerline;
use crate::network1d::builtin;
use crate::network1d::network::{Network, NetworkError};
use crate::network1d::vessel::{RadiusTable, VesselSpec};

/// Grid spacing of the tree's vessels [m]: 0.25 mm, a 10 mm lesion on 40 intervals.
pub const TREE_DX: f64 = 0.25e-3;

/// The pressure at which a centerline's radii are the lumen's [Pa]: the default inlet's
/// diastolic 80 mmHg (coronary CT angiography is gated to diastole, 70–80 % of the R–R
/// interval). The tree's vessels take it as their external pressure, so that their reference
/// area A0 is the imaged one at that pressure (svOneDSolver's reference pressure).
pub const IMAGE_PRESSURE: f64 = 80.0 * crate::units::MMHG_PA;

/// The node of the aortic root in `arterial69` (where the coronaries leave).
pub const AORTIC_ROOT: u32 = 1;

/// The name of the vessel of branch `id`.
pub fn vessel_name(id: u32) -> String {
    format!("branch_{id}")
}

/// The vessels of the left tree (see the module docs).
pub fn left_tree(c: &Centerline) -> Vec<VesselSpec> {
    let node = |k: usize| 1000 + k as u32;
    c.branches
        .iter()
        .enumerate()
        .map(|(k, b)| {
            let from = match b.parent {
                None => AORTIC_ROOT,
                Some(p) => node(
                    c.branches
                        .iter()
                        .position(|o| o.id == p)
                        .expect("a validated tree"),
                ),
            };
            let s0 = b.samples[0].s;
            let x: Vec<f64> = b.samples.iter().map(|p| p.s - s0).collect();
            let r: Vec<f64> = b.samples.iter().map(|p| p.r).collect();
            let length = x[x.len() - 1];
            let mean_d = 2.0 * r.iter().sum::<f64>() / r.len() as f64;
            VesselSpec {
                name: vessel_name(b.id),
                from,
                to: node(k),
                length,
                radius_in: r[0],
                radius_out: Some(r[r.len() - 1]),
                radius_table: Some(RadiusTable { x, r }),
                wall_thickness: Some(0.1 * mean_d),
                young_modulus: builtin::E_CORONARY,
                stiffness: None,
                external_pressure: IMAGE_PRESSURE,
                profile: 2.0,
                points: Some(((length / TREE_DX).ceil() as usize + 1).max(3)),
                stenosis: None,
                outlet: None,
            }
        })
        .collect()
}

/// The whole network: `arterial69`'s systemic arteries and RCA with the centerline as the left
/// coronary tree.
pub fn network(name: &str, c: &Centerline) -> Result<Network, NetworkError> {
    builtin::with_left_tree(name, left_tree(c))
}
