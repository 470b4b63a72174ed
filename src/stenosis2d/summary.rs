//! The figures of a solved case: [`Summary`] (written as `summary.json`) and the [`TimeSample`]s
//! of a pulsatile run (written as `series.csv`), both serialised as they are.

use super::file::CaseFile;
use super::geometry::SeverityKind;
use super::model::Outputs;
use super::rheology::Rheology;
use serde::Serialize;

/// Figures of a solved case, written as summary.json.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Inlet minus outlet pressure, area-averaged [Pa] (pulsatile: at the end of the run).
    pub dp_pa: f64,
    /// Triangles.
    pub cells: usize,
    /// Unknowns.
    pub dofs: usize,
    /// Wall time of the solve [s].
    pub wall_time_s: f64,
    /// Reattachment point past the lesion centre / D (pulsatile: at the last cycle's peak
    /// inflow; null without separation).
    pub reattachment_z_over_d: Option<f64>,
    /// Separation point past the lesion centre / D (pulsatile: at the last cycle's peak inflow).
    pub separation_z_over_d: Option<f64>,
    /// Largest |WSS| along the wall [Pa] (pulsatile: over the last cycle).
    pub wss_max_pa: f64,
    /// WSS at the throat [Pa].
    pub wss_throat_pa: f64,
    /// Area-averaged inlet pressure [Pa].
    pub p_in_pa: f64,
    /// Area-averaged outlet pressure [Pa].
    pub p_out_pa: f64,
    /// Area-averaged pressure at the distal probe [Pa].
    pub p_probe_pa: f64,
    /// Distal probe position past the lesion centre / D.
    pub probe_z_over_d: f64,
    /// Largest axial velocity on the axis [m/s].
    pub u_axis_max_m_s: f64,
    /// Largest velocity magnitude [m/s].
    pub u_max_m_s: f64,
    /// ∂ΔP/∂Q [Pa·s/m³].
    pub ddp_dq_pa_s_m3: f64,
    /// Reynolds number ρ U D / μ_ref at the inlet (mean flow; μ_ref the high-shear viscosity).
    pub reynolds: f64,
    /// Newton iterations (total).
    pub newton_iterations: u64,
    /// Numeric LU factorisations (total).
    pub factorizations: u64,
    /// Severity kind as given, echoed.
    pub severity_kind: SeverityKind,
    /// The same severity as an area fraction.
    pub severity_area: f64,
    /// The same severity as a diameter fraction.
    pub severity_diameter: f64,
    /// The lumen where it is narrowest (for the irregular lesion below the throat: the
    /// ripple cuts deeper beside it).
    pub minimal_lumen: MinimalLumen,
    /// Mesh quality: smallest angle [degrees].
    pub mesh_min_angle_deg: f64,
    /// Pulsatile: mean ΔP over the last cycle [Pa].
    pub dp_mean_pa: Option<f64>,
    /// Pulsatile: peak ΔP over the last cycle [Pa].
    pub dp_peak_pa: Option<f64>,
    /// Pulsatile: mean inlet pressure over the last cycle [Pa].
    pub p_in_mean_pa: Option<f64>,
    /// Pulsatile: mean outlet pressure over the last cycle [Pa].
    pub p_out_mean_pa: Option<f64>,
    /// Pulsatile: mean probe pressure over the last cycle [Pa].
    pub p_probe_mean_pa: Option<f64>,
    /// The inputs with all defaults filled in.
    pub inputs: CaseFile,
    /// The resolved rheology parameters.
    pub rheology: Rheology,
}

/// The minimal lumen of a lesion, graded against the reference diameter D = 2 R0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct MinimalLumen {
    /// Its position past the lesion centre / D.
    pub z_over_d: f64,
    /// Minimal lumen diameter [mm].
    pub mld_mm: f64,
    /// Minimal lumen area [mm²].
    pub mla_mm2: f64,
    /// Diameter stenosis 1 − MLD / D.
    pub diameter_stenosis: f64,
    /// Area stenosis 1 − MLA / (π D² / 4).
    pub area_stenosis: f64,
}

impl MinimalLumen {
    /// The minimal lumen of `v` ([`Vessel::minimal_lumen`](super::geometry::Vessel::minimal_lumen)).
    pub fn of(v: &super::geometry::Vessel) -> Self {
        let (z, r) = v.minimal_lumen();
        let d = v.diameter();
        let mm = crate::units::MM_M;
        Self {
            z_over_d: (z - v.lesion_centre()) / d,
            mld_mm: 2.0 * r / mm,
            mla_mm2: std::f64::consts::PI * r * r / (mm * mm),
            diameter_stenosis: 1.0 - 2.0 * r / d,
            area_stenosis: 1.0 - (2.0 * r / d).powi(2),
        }
    }
}

/// One time sample of a pulsatile run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TimeSample {
    /// Time [s].
    pub t: f64,
    /// Q [m³/s].
    pub q: f64,
    /// Area-averaged inlet pressure [Pa].
    pub p_in: f64,
    /// Area-averaged outlet pressure [Pa].
    pub p_out: f64,
    /// ΔP = p_in − p_out [Pa].
    pub dp: f64,
    /// Area-averaged pressure at the distal probe [Pa].
    pub p_probe: f64,
    /// Max WSS [Pa].
    pub wss_max: f64,
    /// Newton iterations.
    pub iterations: u32,
}

impl TimeSample {
    /// The sample of the outputs `o` at time `t` [s] and flow `q` [m³/s], reached in
    /// `iterations` Newton iterations.
    pub fn new(t: f64, q: f64, o: &Outputs, iterations: u32) -> TimeSample {
        TimeSample {
            t,
            q,
            p_in: o.p_in,
            p_out: o.p_out,
            dp: o.dp,
            p_probe: o.p_probe,
            wss_max: o.wss_max,
            iterations,
        }
    }
}
