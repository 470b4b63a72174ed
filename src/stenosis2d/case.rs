//! A case of `hemocosim local2d`: the validated [`LesionSpec`] of a case file with the inputs it
//! came from, and the runner that solves it and fills a [`Summary`].
//!
//! Stages of [`Case::run_at`]: build the model at the requested resolution → a [`Simulation`] →
//! steady flow: one steady solve; waveform: [`Simulation::run_periodic`] from the steady
//! solution at t = 0, separation and reattachment at the last cycle's peak inflow → the summary
//! figures of the final state and of the last cycle.

pub use super::file::Case;
use super::mesh::{MeshError, MeshSpec};
use super::model::{LesionModel, LesionState};
use super::simulation::{PeriodicRun, Simulation};
use super::solver::SolveError;
use super::spec::Flow;
use super::summary::{MinimalLumen, Summary, TimeSample};

/// Result of a case run.
#[derive(Debug, Clone)]
pub struct CaseResult {
    /// Summary.
    pub summary: Summary,
    /// The model (mesh etc.) for output.
    pub model: LesionModel,
    /// The final state.
    pub state: LesionState,
    /// Time series of the last cycle (pulsatile).
    pub series: Vec<TimeSample>,
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The mesh could not be built.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The solver.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// The recirculation past the lesion does not reattach inside the domain.
    #[error("the recirculation past the lesion reaches the outlet ({when}: separation {separation_d:.2} D past the lesion centre, the outlet {outlet_d:.2} D past it): the answer would depend on the outlet condition; lengthen vessel.downstream_d")]
    RecirculationAtOutlet {
        /// Steady, or the pulsatile time it was found at.
        when: String,
        /// Separation point past the lesion centre / D.
        separation_d: f64,
        /// Outlet past the lesion centre / D.
        outlet_d: f64,
    },
}

impl Case {
    /// Solves the case at its mesh resolution.
    pub fn run(&self) -> Result<CaseResult, RunError> {
        self.run_at(&self.spec.mesh)
    }

    /// Solves the case at resolution `mesh`.
    pub fn run_at(&self, mesh: &MeshSpec) -> Result<CaseResult, RunError> {
        let t0 = std::time::Instant::now();
        let spec = &self.spec;
        let model = spec.model(mesh)?;
        let d = spec.vessel.diameter();
        let zc = spec.vessel.lesion_centre();
        let (q_mean, dt) = match &spec.flow {
            Flow::Steady { q, .. } => (*q, 0.0),
            Flow::Waveform(w) => (
                w.q.iter().sum::<f64>() / w.q.len() as f64,
                w.period / spec.steps_per_cycle as f64,
            ),
        };
        let mut sim = Simulation::new(model, dt, spec.newton, spec.par())?;
        sim.set_assembly_threads(spec.threads as usize);
        let (iterations, factorizations, ddp_dq, series, separation) = match &spec.flow {
            Flow::Steady { q, p_out } => {
                let stats = sim.start_steady(*q, *p_out, 0.0)?;
                let separation = sim.model().separation(&sim.state().x);
                (
                    u64::from(stats.iterations),
                    u64::from(stats.factorizations),
                    sim.ddp_dq(),
                    Vec::new(),
                    separation,
                )
            }
            Flow::Waveform(w) => {
                let n = u64::from(spec.steps_per_cycle);
                let total = n * u64::from(spec.cycles);
                // Separation and reattachment are reported at the last cycle's peak inflow.
                let k_peak = (total - n + 1..=total)
                    .max_by(|a, b| w.at(*a as f64 * dt).0.total_cmp(&w.at(*b as f64 * dt).0));
                let run = sim.run_periodic(
                    w,
                    &PeriodicRun {
                        t_start: 0.0,
                        cycles: spec.cycles,
                        steps_per_cycle: spec.steps_per_cycle,
                        separation_step: k_peak.map(|k| (k - (total - n)) as u32),
                        periodic_tol: None,
                        // every step as `Simulation::step` takes it: an FMU master loop
                        // reproduces the series bit for bit (tests/python/test_fmu_fmi.py)
                        adaptive_predictor: false,
                    },
                )?;
                (
                    run.iterations,
                    run.factorizations,
                    run.ddp_dq,
                    run.steps().to_vec(),
                    run.separation.unwrap_or((None, None)),
                )
            }
        };
        let out = sim.outputs();
        let (sep, reat) = separation;
        if let (Some(s), None) = (sep, reat) {
            let when = match &spec.flow {
                Flow::Steady { .. } => "steady flow".to_string(),
                Flow::Waveform(_) => "at the last cycle's peak inflow".to_string(),
            };
            return Err(RunError::RecirculationAtOutlet {
                when,
                separation_d: (s - zc) / d,
                outlet_d: (spec.vessel.length() - zc) / d,
            });
        }
        let mean = |f: fn(&TimeSample) -> f64| {
            if series.is_empty() {
                None
            } else {
                Some(series.iter().map(f).sum::<f64>() / series.len() as f64)
            }
        };
        let kind_delta = spec
            .vessel
            .severity_kind
            .radius_reduction(spec.vessel.severity);
        let mu_ref = spec.rheology.mu_reference();
        let r_in = spec.vessel.wall_radius(0.0);
        let u_mean = q_mean / (std::f64::consts::PI * r_in * r_in);
        let (model, state) = sim.into_parts();
        let summary = Summary {
            dp_pa: out.dp,
            cells: model.mesh.cells(),
            dofs: model.dofs(),
            wall_time_s: t0.elapsed().as_secs_f64(),
            reattachment_z_over_d: reat.map(|z| (z - zc) / d),
            separation_z_over_d: sep.map(|z| (z - zc) / d),
            wss_max_pa: if series.is_empty() {
                out.wss_max
            } else {
                series.iter().fold(0.0, |m: f64, s| m.max(s.wss_max))
            },
            wss_throat_pa: out.wss_throat,
            p_in_pa: out.p_in,
            p_out_pa: out.p_out,
            p_probe_pa: out.p_probe,
            probe_z_over_d: (model.probe_z - zc) / d,
            u_axis_max_m_s: out.u_axis_max,
            u_max_m_s: out.u_max,
            ddp_dq_pa_s_m3: ddp_dq,
            reynolds: spec.density * u_mean * 2.0 * r_in / mu_ref,
            newton_iterations: iterations,
            factorizations,
            severity_kind: spec.vessel.severity_kind,
            severity_area: 1.0 - (1.0 - kind_delta).powi(2),
            severity_diameter: kind_delta,
            minimal_lumen: MinimalLumen::of(&spec.vessel),
            mesh_min_angle_deg: model.mesh.quality.min_angle_deg,
            dp_mean_pa: mean(|s| s.dp),
            dp_peak_pa: if series.is_empty() {
                None
            } else {
                Some(series.iter().map(|s| s.dp).fold(f64::MIN, f64::max))
            },
            p_in_mean_pa: mean(|s| s.p_in),
            p_out_mean_pa: mean(|s| s.p_out),
            p_probe_mean_pa: mean(|s| s.p_probe),
            inputs: self.input.clone(),
            rheology: spec.rheology,
        };
        Ok(CaseResult {
            summary,
            model,
            state,
            series,
        })
    }
}
