//! Building both models of a scenario: the 1D network with the coupled link, and the 2D lesion
//! whose geometry matches the replaced piece of the 1D vessel.

use super::scenario::{LesionGeometry, Scenario};
use super::CosimError;
use crate::network1d::lumped::{PressureDrop, YoungTsai};
use crate::network1d::network::LinkSpec;
use crate::network1d::{builtin, io, Network, SolverOptions};
use crate::stenosis2d::case::{self, CaseFile, ShapeName};
use crate::stenosis2d::{LesionModel, LesionSolver};
use std::f64::consts::PI;
use std::path::Path;

/// The coupled vessel's lesion as seen by both sides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LesionSite {
    /// Unobstructed (tapered) radius of the 1D vessel at the lesion centre [m]: the 2D radius.
    pub radius: f64,
    /// Length of the narrowed region [m], from the 1D vessel's cosine stenosis.
    pub length: f64,
    /// Index of the coupled link in the network's links.
    pub link: usize,
    /// The Young–Tsai model of the lesion, used by the 1D side before the first 2D answer and
    /// during warm-up (and throughout with one-way coupling).
    pub young_tsai: YoungTsai,
}

/// The 1D network of a scenario with the coupled vessel split at its stenosis: the part before
/// the narrowed region, a lumped link (Young–Tsai until the 2D model answers), and the part after
/// it (named `<vessel>_post`, keeping the vessel's outlet). The narrowed length itself leaves the
/// 1D model: the 2D model stands in for it.
pub fn coupled_network(s: &Scenario) -> Result<(Network, LesionSite), CosimError> {
    let name = s.network.name.as_str();
    let net = match builtin::by_name(name) {
        Some(n) => n,
        None => io::load(Path::new(name)).map_err(|e| CosimError::Setup {
            field: "network.name",
            detail: format!("{name:?} is no built-in network and cannot be loaded: {e}"),
        })?,
    };
    let vi = net
        .vessels
        .iter()
        .position(|v| v.name == s.network.vessel)
        .ok_or_else(|| CosimError::Setup {
            field: "network.vessel",
            detail: format!("network {} has no vessel {:?}", net.name, s.network.vessel),
        })?;
    let v = net.vessels[vi].clone();
    let st = v.stenosis.ok_or_else(|| CosimError::Setup {
        field: "network.vessel",
        detail: format!(
            "vessel {:?} has no stenosis to replace by the 2D lesion",
            v.name
        ),
    })?;
    let (za, zb) = (st.centre - 0.5 * st.length, st.centre + 0.5 * st.length);
    if za <= 0.0 || zb >= v.length {
        return Err(CosimError::Setup {
            field: "network.vessel",
            detail: format!(
                "the stenosis of {:?} must end inside the vessel to leave a 1D piece on each side",
                v.name
            ),
        });
    }
    let node = net
        .vessels
        .iter()
        .flat_map(|v| [v.from, v.to])
        .max()
        .unwrap_or(0)
        + 1;
    let radius = v.tapered_radius(st.centre);
    let area_sev = s.severity_kind().area_reduction(s.lesion.severity);
    let a0 = PI * radius * radius;
    let young_tsai = YoungTsai {
        reference_area: a0,
        throat_area: (1.0 - area_sev) * a0,
        length: st.length,
        kt: 1.52,
        ku: 1.2,
    };
    let mut before = v.clone();
    before.to = node;
    before.length = za;
    before.radius_out = Some(v.tapered_radius(za));
    before.stenosis = None;
    before.outlet = None;
    before.points = None;
    let mut after = v.clone();
    after.name = format!("{}_post", v.name);
    after.from = node;
    after.length = v.length - zb;
    after.radius_in = v.tapered_radius(zb);
    after.stenosis = None;
    after.points = None;
    let mut spec = net.clone().into_spec();
    spec.name = format!("{}+2d:{}", net.name, v.name);
    spec.vessels.splice(vi..=vi, [before, after]);
    if let Some(factor) = s.network.hyperaemia_factor {
        if crate::network1d::vessel::dilate(&mut spec.vessels, factor) == 0 {
            return Err(CosimError::Setup {
                field: "network.hyperaemia_factor",
                detail: format!(
                    "network {} has no Windkessel or coronary outlet whose resistance \
                     hyperaemia could lower (use arterial61-coronary-wk or \
                     arterial61-coronary-kim)",
                    net.name
                ),
            });
        }
    }
    spec.links.push(LinkSpec {
        node,
        model: young_tsai,
    });
    let link = spec.links.len() - 1;
    let coupled = Network::new(spec).map_err(|e| CosimError::Setup {
        field: "network.vessel",
        detail: format!("splitting {:?} at its stenosis: {e}", v.name),
    })?;
    Ok((
        coupled,
        LesionSite {
            radius,
            length: st.length,
            link,
            young_tsai,
        },
    ))
}

/// The 1D solver options of a scenario.
pub fn solver_options(s: &Scenario) -> SolverOptions {
    SolverOptions {
        scheme: s.network.scheme,
        cfl: s.network.cfl,
        points: None,
        dx: Some(s.network.dx_mm * 1e-3),
        ..Default::default()
    }
}

/// The 2D case of a scenario: radius and lesion length from the 1D vessel ([`LesionSite`]),
/// severity, rheology, outline and mesh from `[lesion]`, density from the network's blood.
pub fn lesion_case(
    s: &Scenario,
    site: &LesionSite,
    density: f64,
) -> Result<case::Case, CosimError> {
    let l = &s.lesion;
    let d = 2.0 * site.radius;
    let file = CaseFile {
        vessel: case::VesselInput {
            radius_mm: site.radius * 1e3,
            outlet_radius_mm: None,
            upstream_d: l.upstream_d,
            lesion_length_d: site.length / d,
            downstream_d: l.downstream_d,
        },
        lesion: case::LesionInput {
            severity: Some(l.severity),
            severity_kind: Some(s.severity_kind()),
            shape: match l.geometry {
                LesionGeometry::Smooth => ShapeName::Cosine,
                LesionGeometry::Irregular => ShapeName::Irregular,
            },
            ..Default::default()
        },
        blood: case::BloodInput {
            rheology: Some(l.rheology.clone()),
            density: Some(density),
            ..Default::default()
        },
        mesh: case::MeshInput {
            level: l.mesh_level,
            cells_per_d: l.cells_per_d,
            radial_cells: l.radial_cells,
        },
        solver: case::SolverInput {
            tol: l.newton_tol,
            ..Default::default()
        },
        output: case::OutputInput {
            vtk: false,
            ..Default::default()
        },
        ..Default::default()
    };
    file.validate(Path::new(".")).map_err(CosimError::Case)
}

/// The 2D model and its stepper at the scenario's 2D time step.
pub fn lesion_model(s: &Scenario) -> Result<(LesionModel, LesionSolver), CosimError> {
    let (net, site) = coupled_network(s)?;
    let case = lesion_case(s, &site, net.blood.density)?;
    let model = case.model(&case.mesh).map_err(CosimError::Case)?;
    let solver = LesionSolver::new(&model, s.lesion.dt_s, case.newton, faer::Par::Seq)
        .map_err(|source| CosimError::Solve2d { source })?;
    Ok((model, solver))
}

/// The Young–Tsai linearisation at flow `q` [m³/s] in the coupling vector's units
/// (see [`super::net1d`]): `[ΔP [Pa], Q [mL/s], dΔP/dQ [Pa·s/mL]]`.
pub(crate) fn young_tsai_x(site: &LesionSite, net: &Network, q: f64) -> [f64; 3] {
    let (dp, slope) = site.young_tsai.pressure_drop(q, 0.0, &net.blood);
    [dp, q * 1e6, slope * 1e-6]
}
