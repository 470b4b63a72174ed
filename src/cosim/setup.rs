//! Building both models of a scenario: the 1D network with the coupled link, and the 2D lesion
//! whose geometry matches the replaced piece of the 1D vessel.

use super::scenario::{InletKind, IrregularityReference, LesionGeometry, MeshLayout, Scenario};
use super::CosimError;
use crate::network1d::lumped::YoungTsai;
use crate::network1d::network::LinkSpec;
use crate::network1d::sensor::{self, Sensor};
use crate::network1d::vessel::{RadiusTable, VesselSpec};
use crate::network1d::{builtin, io, Network, SolverOptions};
use crate::stenosis2d::{
    LesionShape, LesionSpec, MeshSpec, NewtonParams, Rheology, Simulation, UniformSpec, Vessel,
};
use crate::units::MM_M;
use std::f64::consts::PI;
use std::path::Path;

/// The coupled vessel's lesion as seen by both sides.
#[derive(Debug, Clone, PartialEq)]
pub struct LesionSite {
    /// Unobstructed (tapered) radius of the 1D vessel at the lesion centre [m]: the 2D radius
    /// (a radius-table lesion: the mean of the span's end radii).
    pub radius: f64,
    /// Length of the narrowed region [m], from the 1D vessel's cosine stenosis (or the span).
    pub length: f64,
    /// A radius-table lesion's wall over its span: (z [m] from the span's start, r [m]).
    pub table: Option<Vec<(f64, f64)>>,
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
    let cut = match &v.radius_table {
        Some(t) => table_cut(s, &v, t)?,
        None => cosine_cut(s, &v)?,
    };
    let (za, zb) = (cut.za, cut.zb);
    if za <= 0.0 || zb >= v.length {
        return Err(CosimError::Setup {
            field: "network.vessel",
            detail: format!(
                "the lesion of {:?} must end inside the vessel to leave a 1D piece on each side",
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
    let a0 = PI * cut.radius * cut.radius;
    let young_tsai = YoungTsai {
        reference_area: a0,
        throat_area: cut.throat_area,
        length: zb - za,
        kt: 1.52,
        ku: 1.2,
    };
    let mut before = v.clone();
    before.to = node;
    before.length = za;
    before.radius_out = Some(v.tapered_radius(za));
    before.radius_table = v.radius_table.as_ref().map(|t| t.slice(0.0, za));
    before.stenosis = None;
    before.outlet = None;
    before.points = None;
    let mut after = v.clone();
    after.name = format!("{}_post", v.name);
    after.from = node;
    after.length = v.length - zb;
    after.radius_in = v.tapered_radius(zb);
    after.radius_table = v.radius_table.as_ref().map(|t| t.slice(zb, v.length));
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
                     hyperaemia could lower (use arterial69, arterial61-coronary-wk or \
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
            radius: cut.radius,
            length: zb - za,
            table: cut.table,
            link,
            young_tsai,
        },
    ))
}

/// Where the coupled vessel is cut and what the 2D model stands in for.
struct Cut {
    za: f64,
    zb: f64,
    radius: f64,
    throat_area: f64,
    table: Option<Vec<(f64, f64)>>,
}

/// The cosine stenosis of a tapered vessel: its extent, the tapered radius at its centre and
/// the scenario's severity.
fn cosine_cut(s: &Scenario, v: &VesselSpec) -> Result<Cut, CosimError> {
    let st = v.stenosis.ok_or_else(|| CosimError::Setup {
        field: "network.vessel",
        detail: format!(
            "vessel {:?} has no stenosis to replace by the 2D lesion",
            v.name
        ),
    })?;
    if s.lesion.span_mm.is_some() {
        return Err(CosimError::Setup {
            field: "lesion.span_mm",
            detail: format!(
                "given for {:?}, a vessel with a cosine stenosis: the span is for a radius table",
                v.name
            ),
        });
    }
    let radius = v.tapered_radius(st.centre);
    let area_sev = s.severity_kind().area_reduction(s.lesion.severity);
    Ok(Cut {
        za: st.centre - 0.5 * st.length,
        zb: st.centre + 0.5 * st.length,
        radius,
        throat_area: (1.0 - area_sev) * PI * radius * radius,
        table: None,
    })
}

/// A radius-table vessel's `[lesion] span_mm`: the table over the span is the 2D wall, the
/// reference radius the mean of the span's end radii, the throat the table's narrowest point.
fn table_cut(s: &Scenario, v: &VesselSpec, t: &RadiusTable) -> Result<Cut, CosimError> {
    let [a, b] = s.lesion.span_mm.ok_or_else(|| CosimError::Setup {
        field: "lesion.span_mm",
        detail: format!(
            "{:?} has a radius table: give the stretch [from, to] (mm) the 2D model replaces",
            v.name
        ),
    })?;
    let (za, zb) = (a * MM_M, b * MM_M);
    let part = t.slice(za, zb);
    let table: Vec<(f64, f64)> = part.x.iter().copied().zip(part.r.iter().copied()).collect();
    let r_min = part.r.iter().copied().fold(f64::INFINITY, f64::min);
    Ok(Cut {
        za,
        zb,
        radius: 0.5 * (t.at(za) + t.at(zb)),
        throat_area: PI * r_min * r_min,
        table: Some(table),
    })
}

/// The clinical pressure sensors of a coupled network (as [`coupled_network`] builds it): P_a
/// at the ostium of the lesion's branch (`[sensors] ostium`, or found upstream), P_d
/// `[sensors] p_d_distance_mm` past the lesion's distal end (the `<vessel>_post` inlet) along
/// the main branch ([`crate::network1d::sensor`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClinicalSensors {
    /// Where P_a is read.
    pub p_a: Sensor,
    /// Where P_d is read.
    pub p_d: Sensor,
}

impl ClinicalSensors {
    /// The sensors of scenario `s` in its coupled network `net`.
    pub fn new(s: &Scenario, net: &Network) -> Result<Self, CosimError> {
        let post = format!("{}_post", s.network.vessel);
        let (before, after) = match (net.vessel_id(&s.network.vessel), net.vessel_id(&post)) {
            (Some(b), Some(a)) => (b, a),
            _ => {
                return Err(CosimError::Setup {
                    field: "network.vessel",
                    detail: format!("{} is not split at {:?}", net.name, s.network.vessel),
                })
            }
        };
        let ostium = match &s.sensors.ostium {
            Some(name) => net.vessel_id(name).ok_or_else(|| CosimError::Setup {
                field: "sensors.ostium",
                detail: format!("network {} has no vessel {name:?}", net.name),
            })?,
            None => sensor::ostium(net, before).map_err(|e| CosimError::Setup {
                field: "sensors.ostium",
                detail: format!("{e}; name the ostium's vessel"),
            })?,
        };
        let p_d =
            sensor::downstream(net, after, 0.0, s.sensors.p_d_distance_mm * 1e-3).map_err(|e| {
                CosimError::Setup {
                    field: "sensors.p_d_distance_mm",
                    detail: e.to_string(),
                }
            })?;
        Ok(Self {
            p_a: Sensor {
                vessel: ostium,
                x: 0.0,
            },
            p_d,
        })
    }

    /// (P_a, P_d) [Pa] in the simulation's current state.
    pub fn sample(&self, sim: &crate::network1d::Simulation) -> (f64, f64) {
        let p = |c: &Sensor| {
            c.pressure(
                sim.solver.grid(c.vessel),
                sim.network.vessels[c.vessel.index()].length,
                &sim.state,
            )
        };
        (p(&self.p_a), p(&self.p_d))
    }
}

/// The cardiac period [s] of scenario `s` on its network `net`: the heart's with the heart
/// inlet (a heart participant beats with `[inlet.heart] period` too), else the network's inlet
/// period.
pub fn cardiac_period(s: &Scenario, net: &Network) -> f64 {
    match s.inlet.kind {
        InletKind::Heart => s.inlet.heart.period,
        InletKind::Network => net.inlet.period(),
    }
}

/// Coupling windows per cardiac cycle of scenario `s` ([`cardiac_period`]), at least 1. The
/// 1D side refuses a period that is not a whole number of windows.
pub fn windows_per_cycle(s: &Scenario) -> Result<u64, CosimError> {
    let period = cardiac_period(s, &coupled_network(s)?.0);
    Ok(((period / s.coupling.window_s).round() as u64).max(1))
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
pub fn lesion_spec(
    s: &Scenario,
    site: &LesionSite,
    density: f64,
) -> Result<LesionSpec, CosimError> {
    let l = &s.lesion;
    // R0 = (r·10³)·10⁻³ and Ls = (L / 2r)·2R0, through millimetres and diameters as in a case
    // file: not always r and L bit for bit, and the coupled results are defined with these.
    let radius = site.radius * 1e3 * MM_M;
    let d = 2.0 * radius;
    let rheology = Rheology::by_name(&l.rheology).ok_or_else(|| CosimError::Setup {
        field: "lesion.rheology",
        detail: format!("{:?} is no rheology", l.rheology),
    })?;
    let mesh = match l.layout() {
        MeshLayout::Graded => MeshSpec::default(),
        MeshLayout::Uniform => {
            let mut uniform = UniformSpec::level(l.mesh_level.unwrap_or(0));
            if let Some(c) = l.cells_per_d {
                uniform.cells_per_d = c;
            }
            if let Some(c) = l.radial_cells {
                uniform.radial_cells = c;
            }
            MeshSpec::Uniform(uniform)
        }
    };
    let vessel = match &site.table {
        Some(t) => table_vessel(s, t),
        None => lesion_vessel(s, radius, site.length / (2.0 * site.radius) * d),
    };
    let spec = LesionSpec {
        vessel,
        rheology: rheology.scaled(l.viscosity_scale),
        density,
        mesh,
        newton: NewtonParams {
            tol: l.newton_tol,
            step_tol: l.step_tol,
            ..NewtonParams::default()
        },
        vtk: false,
        ..LesionSpec::default()
    };
    spec.validate().map_err(CosimError::Case)?;
    Ok(spec)
}

/// The 2D domain's vessel of scenario `s` at radius `radius` [m] with a lesion of length
/// `lesion_length` [m]: straight extensions of `[lesion] upstream_d` and `downstream_d`, the
/// scenario's severity and outline (the irregular ripple: ε = 0.05 R0, 6 ripples; with
/// `irregularity_reference = "mla"` under the envelope that gives the smooth minimal lumen).
pub fn lesion_vessel(s: &Scenario, radius: f64, lesion_length: f64) -> Vessel {
    let l = &s.lesion;
    let d = 2.0 * radius;
    let v = Vessel {
        radius,
        outlet_radius: radius,
        upstream: l.upstream_d * d,
        lesion_length,
        downstream: l.downstream_d * d,
        severity: l.severity,
        severity_kind: s.severity_kind(),
        shape: match l.geometry {
            LesionGeometry::Smooth => LesionShape::Cosine,
            LesionGeometry::Irregular => LesionShape::Irregular {
                amplitude: 0.05,
                ripples: 6,
            },
        },
    };
    match l.irregularity_reference {
        IrregularityReference::Envelope => v,
        IrregularityReference::Mla => v.with_smooth_minimal_lumen(),
    }
}

/// The 2D domain's vessel of a radius-table lesion: the span's wall `table` (z from the span's
/// start) between straight extensions of `[lesion] upstream_d` and `downstream_d` (diameters of
/// the span's end radii) at the end radii; severity by diameter, against the mean end radius.
pub fn table_vessel(s: &Scenario, table: &[(f64, f64)]) -> Vessel {
    let l = &s.lesion;
    let (ra, rb) = (table[0].1, table[table.len() - 1].1);
    let ls = table[table.len() - 1].0;
    let up = l.upstream_d * 2.0 * ra;
    let down = l.downstream_d * 2.0 * rb;
    let mut wall = Vec::with_capacity(table.len() + 2);
    if up > 0.0 {
        wall.push((0.0, ra));
    }
    wall.extend(table.iter().map(|&(z, r)| (z + up, r)));
    if down > 0.0 {
        wall.push((up + ls + down, rb));
    }
    let r_min = table.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let r_ref = 0.5 * (ra + rb);
    Vessel {
        radius: ra,
        outlet_radius: rb,
        upstream: up,
        lesion_length: ls,
        downstream: down,
        severity: (1.0 - r_min / r_ref).clamp(1e-9, 1.0 - 1e-9),
        severity_kind: crate::severity::SeverityKind::Diameter,
        shape: LesionShape::Table(wall),
    }
}

/// The 2D simulation of a scenario at its 2D time step.
pub fn lesion_simulation(s: &Scenario) -> Result<Simulation, CosimError> {
    let (net, site) = coupled_network(s)?;
    let spec = lesion_spec(s, &site, net.blood.density)?;
    let model = spec
        .model(&spec.mesh)
        .map_err(|e| CosimError::Case(e.into()))?;
    let mut sim = Simulation::new(model, s.lesion.dt_s, spec.newton, faer::Par::Seq)
        .map_err(|source| CosimError::Solve2d { source })?;
    sim.set_assembly_threads(assembly_threads(s));
    Ok(sim)
}

/// Most threads the 2D side's element assembly takes by default: the gain flattens beyond
/// (the calling thread adds the helpers' element vectors in order).
pub const MAX_DEFAULT_ASSEMBLY_THREADS: usize = 4;

/// The 2D side's assembly threads: `[lesion] threads`, or the host's cores up to
/// [`MAX_DEFAULT_ASSEMBLY_THREADS`].
pub fn assembly_threads(s: &Scenario) -> usize {
    s.lesion.threads.map_or_else(
        || {
            std::thread::available_parallelism()
                .map_or(1, usize::from)
                .min(MAX_DEFAULT_ASSEMBLY_THREADS)
        },
        |t| t as usize,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default scenario and `[lesion] mesh = "graded"` give the 2D side `local2d`'s
    /// default resolution; a key of the uniform layout alone, or `mesh = "uniform"`, the
    /// uniform layout with its level and overrides.
    #[test]
    fn the_scenario_chooses_the_2d_mesh_layout() {
        let (net, site) = coupled_network(&Scenario::default()).unwrap();
        let mesh = |text: &str| {
            let s = Scenario::parse(text).unwrap();
            s.validate().unwrap();
            lesion_spec(&s, &site, net.blood.density).unwrap().mesh
        };
        assert_eq!(mesh(""), MeshSpec::default());
        assert_eq!(mesh("[lesion]\nmesh = \"graded\"\n"), MeshSpec::default());
        let mut expect = UniformSpec::level(1);
        expect.radial_cells = 9;
        assert_eq!(
            mesh("[lesion]\nmesh_level = 1\nradial_cells = 9\n"),
            MeshSpec::Uniform(expect)
        );
        let mut expect = UniformSpec::level(0);
        expect.cells_per_d = 3;
        assert_eq!(
            mesh("[lesion]\ncells_per_d = 3\n"),
            MeshSpec::Uniform(expect)
        );
        assert_eq!(
            mesh("[lesion]\nmesh = \"uniform\"\n"),
            MeshSpec::Uniform(UniformSpec::level(0))
        );
    }
    /// The clinical sensors of the split network: on `arterial69`, P_a at the left-main
    /// ostium and P_d 25 mm past the lesion's end (5 mm of `lad_proximal_post`, then 20 mm
    /// into `lad_mid`); a named ostium is taken as given; a wire beyond the LAD's end or an
    /// unknown ostium is refused naming the field.
    #[test]
    fn the_sensors_sit_at_the_ostium_and_past_the_lesion() {
        let mut s = Scenario::default();
        s.network.name = "arterial69".into();
        let (net, _) = coupled_network(&s).unwrap();
        let c = ClinicalSensors::new(&s, &net).unwrap();
        assert_eq!(c.p_a.label(&net), "left_main at 0.0 mm");
        assert_eq!(c.p_d.label(&net), "lad_mid at 20.0 mm");
        s.sensors.ostium = Some("lad_proximal".into());
        s.sensors.p_d_distance_mm = 2.0;
        let c = ClinicalSensors::new(&s, &net).unwrap();
        assert_eq!(c.p_a.label(&net), "lad_proximal at 0.0 mm");
        assert_eq!(c.p_d.label(&net), "lad_proximal_post at 2.0 mm");
        s.sensors.p_d_distance_mm = 200.0;
        let e = ClinicalSensors::new(&s, &net).unwrap_err().to_string();
        assert!(
            e.contains("sensors.p_d_distance_mm") && e.contains("lad_distal"),
            "{e}"
        );
        s.sensors = Default::default();
        s.sensors.ostium = Some("nowhere".into());
        let e = ClinicalSensors::new(&s, &net).unwrap_err().to_string();
        assert!(e.contains("sensors.ostium") && e.contains("nowhere"), "{e}");
    }
}
