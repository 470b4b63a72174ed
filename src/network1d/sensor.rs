//! Clinical pressure sensors on the 1D network: the pressure at any distance along a vessel
//! ([`Sensor`]), and the two places an FFR measurement reads it, found from the lesion's vessel:
//! the ostium of the branch, where a guiding catheter reads P_a ([`ostium`]), and a point a
//! given distance past the lesion along the main branch, where a pressure wire reads P_d
//! ([`downstream`]).
//!
//! The ostium is the inlet of the first vessel, walking upstream from the lesion's vessel, whose
//! inlet diameter is below [`OSTIUM_RATIO`] of its parent's outlet diameter: a side-branch
//! take-off such as the left main from the aorta (Ø 4.6 mm against ≈ 29 mm, 0.16), not a division
//! of the coronary tree (the LAD from the left main: 3.7 against 4.4 mm; the first septal from
//! the LAD, the narrowest take-off of `arterial69`: 1.6 against 3.4 mm, 0.47). Walking downstream, the
//! wire follows the main branch: at a division, the child of the largest inlet diameter (the
//! mid LAD, not a diagonal or septal branch).

use super::grid::VesselGrid;
use super::network::{Network, NodeKind, VesselId};
use super::state::State;

/// A branch take-off: a vessel whose inlet diameter is below this fraction of its parent's
/// outlet diameter starts at an ostium.
pub const OSTIUM_RATIO: f64 = 0.3;

/// A pressure sensor at distance `x` [m] from the inlet of `vessel`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensor {
    /// The vessel.
    pub vessel: VesselId,
    /// Distance from its inlet [m], in [0, L].
    pub x: f64,
}

/// Why a sensor position could not be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensorError {
    /// The upstream walk reached the network's inlet (or a merge) without a branch take-off.
    #[error("no ostium upstream of vessel `{vessel}`: the walk reached {reached} without a vessel narrower than {OSTIUM_RATIO} × its parent")]
    NoOstium {
        /// Where the walk started.
        vessel: String,
        /// What stopped it.
        reached: String,
    },
    /// The main branch ends before the distance.
    #[error("the main branch past vessel `{vessel}` ends at the outlet of `{last}`, {short_mm:.1} mm short of the sensor distance")]
    PathTooShort {
        /// Where the walk started.
        vessel: String,
        /// The terminal vessel it reached.
        last: String,
        /// Missing length [mm].
        short_mm: f64,
    },
    /// The distance or position is not a number ≥ 0, or lies outside the vessel.
    #[error("sensor position {x} m on vessel `{vessel}` is outside [0, {length}] m, or the distance is negative")]
    Outside {
        /// The vessel.
        vessel: String,
        /// The position [m].
        x: f64,
        /// Its length [m].
        length: f64,
    },
}

impl Sensor {
    /// The pressure [Pa] in state `st`, `g` being the grid of the sensor's vessel (`length` its
    /// length): linear between the two grid points around `x`.
    pub fn pressure(&self, g: &VesselGrid, length: f64, st: &State) -> f64 {
        let p = |i: usize| g.pressure(&st.a, i);
        let s = (self.x / length).clamp(0.0, 1.0) * (g.n - 1) as f64;
        let i = (s.floor() as usize).min(g.n - 2);
        let w = s - i as f64;
        (1.0 - w) * p(i) + w * p(i + 1)
    }

    /// `"<vessel> at <x> mm"`.
    pub fn label(&self, net: &Network) -> String {
        format!(
            "{} at {:.1} mm",
            net.vessels[self.vessel.index()].name,
            self.x * 1e3
        )
    }
}

/// The vessel whose inlet is the ostium of the branch that holds `vessel` (see the module
/// documentation); `vessel` itself when it takes off from a wider parent.
pub fn ostium(net: &Network, vessel: VesselId) -> Result<VesselId, SensorError> {
    let mut v = vessel;
    loop {
        let node = &net.nodes[net.ends[v.index()].0.index()];
        let parent = match (node.kind, node.incoming.as_slice()) {
            (NodeKind::Junction | NodeKind::Link(_), [p]) => *p,
            (kind, incoming) => {
                return Err(SensorError::NoOstium {
                    vessel: net.vessels[vessel.index()].name.clone(),
                    reached: match kind {
                        NodeKind::Inlet => "the network's inlet".to_string(),
                        _ => format!("node {} where {} vessels merge", node.label, incoming.len()),
                    },
                })
            }
        };
        let (spec, up) = (&net.vessels[v.index()], &net.vessels[parent.index()]);
        if spec.radius_in < OSTIUM_RATIO * up.tapered_radius(up.length) {
            return Ok(v);
        }
        v = parent;
    }
}

/// The sensor `distance` [m] past the point `x` [m] of `vessel`, along the main branch.
pub fn downstream(
    net: &Network,
    vessel: VesselId,
    x: f64,
    distance: f64,
) -> Result<Sensor, SensorError> {
    let start = &net.vessels[vessel.index()];
    if !(x >= 0.0 && x <= start.length && distance >= 0.0) {
        return Err(SensorError::Outside {
            vessel: start.name.clone(),
            x,
            length: start.length,
        });
    }
    let (mut v, mut x, mut left) = (vessel, x, distance);
    loop {
        let length = net.vessels[v.index()].length;
        if x + left <= length {
            return Ok(Sensor {
                vessel: v,
                x: x + left,
            });
        }
        left -= length - x;
        let node = &net.nodes[net.ends[v.index()].1.index()];
        let main = node.outgoing.iter().copied().max_by(|a, b| {
            net.vessels[a.index()]
                .radius_in
                .total_cmp(&net.vessels[b.index()].radius_in)
        });
        match main {
            Some(next) => (v, x) = (next, 0.0),
            None => {
                return Err(SensorError::PathTooShort {
                    vessel: start.name.clone(),
                    last: net.vessels[v.index()].name.clone(),
                    short_mm: left * 1e3,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network1d::builtin;
    use crate::network1d::{tube, Simulation, SolverOptions};

    fn id(net: &Network, name: &str) -> VesselId {
        net.vessel_id(name).unwrap()
    }

    /// The left main is the ostium of every left-coronary vessel of `arterial69`, and the RCA's
    /// own; an aortic vessel has none (the walk reaches the inlet).
    #[test]
    fn the_ostium_is_the_branch_take_off() {
        let net = builtin::by_name("arterial69").unwrap();
        for v in [
            "lad_proximal",
            "lad_distal",
            "septal_1",
            "diagonal_2",
            "lcx_mid",
            "left_main",
        ] {
            assert_eq!(ostium(&net, id(&net, v)), Ok(id(&net, "left_main")), "{v}");
        }
        assert_eq!(
            ostium(&net, id(&net, "rca_distal")),
            Ok(id(&net, "rca_proximal"))
        );
        let aorta = net.inlet_vessel;
        assert!(matches!(
            ostium(&net, aorta),
            Err(SensorError::NoOstium { .. })
        ));
    }

    /// 25 mm past the end of the proximal LAD's lesion (at 15 mm of 20) lands 20 mm into the
    /// mid LAD, the widest child at the first division; a distance beyond the LAD's end says
    /// how much is missing, and a position off the vessel is refused.
    #[test]
    fn the_wire_follows_the_main_branch() {
        let net = builtin::by_name("arterial69").unwrap();
        let lad = id(&net, "lad_proximal");
        let s = downstream(&net, lad, 15e-3, 25e-3).unwrap();
        assert_eq!(s.vessel, id(&net, "lad_mid"));
        assert!((s.x - 20e-3).abs() < 1e-12, "{s:?}");
        assert_eq!(s.label(&net), "lad_mid at 20.0 mm");
        let within = downstream(&net, lad, 5e-3, 10e-3).unwrap();
        assert_eq!((within.vessel, within.x), (lad, 15e-3));
        // proximal 5 mm left + mid 35 + distal 45 = 85 mm: 100 mm is 15 mm short
        match downstream(&net, lad, 15e-3, 100e-3) {
            Err(SensorError::PathTooShort { last, short_mm, .. }) => {
                assert_eq!(last, "lad_distal");
                assert!((short_mm - 15.0).abs() < 1e-9, "{short_mm}");
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            downstream(&net, lad, 21e-3, 1e-3),
            Err(SensorError::Outside { .. })
        ));
    }

    /// At a grid point the sensor reads that point's tube-law pressure; half-way between two
    /// points it reads their mean (checked on a perturbed state, so the points differ).
    #[test]
    fn a_sensor_interpolates_between_points() {
        let net = builtin::by_name("arterial69").unwrap();
        let lad = id(&net, "lad_proximal");
        let mut sim = Simulation::new(net, &SolverOptions::default()).unwrap();
        let g = sim.solver.grid(lad).clone();
        let length = sim.network.vessels[lad.index()].length;
        for (k, a) in sim.state.a[g.offset..g.offset + g.n].iter_mut().enumerate() {
            *a *= 1.0 + 0.01 * k as f64;
        }
        let p = |i: usize| {
            g.p_ext
                + tube::transmural_pressure(
                    sim.state.a[g.offset + i],
                    g.profile.a0[i],
                    g.profile.beta[i],
                )
        };
        let dx = length / (g.n - 1) as f64;
        let at = |x: f64| Sensor { vessel: lad, x }.pressure(&g, length, &sim.state);
        assert!((at(3.0 * dx) - p(3)).abs() < 1e-9 * p(3).abs());
        assert!((at(3.5 * dx) - 0.5 * (p(3) + p(4))).abs() < 1e-9 * p(3).abs());
        assert!((at(length) - p(g.n - 1)).abs() < 1e-9 * p(3).abs());
    }
}
