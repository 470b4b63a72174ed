//! The safe FMU instance: parameters, inputs and outputs by value reference, the FMI state
//! machine, stepping the 2D solver, and snapshots (get/set/serialise FMU state).
//!
//! Stages of a communication step `do_step(t, h)`: check the phase and that `t` is the current
//! time → split `h` into `n = ceil(h / max_step)` equal substeps → if the substep differs from the
//! solver's dt, set the new dt and restart the integrator with one BDF1 step (BDF2 with a changed
//! step would use a history at the wrong spacing) → take the substeps with the inputs held at the
//! values set for the end of the step → update the outputs and the running FFR integrals.

use crate::vars::{self, Causality, Kind, Var, VARS};
use hemocosim::stenosis2d::{
    LesionShape, LesionSpec, LesionState, MeshSpec, Outputs, Rheology, SeverityKind, Simulation,
    Vessel,
};
use hemocosim::units::MM_M;

/// Where an instance is in the FMI life cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// After instantiate: parameters and inputs may be set.
    Instantiated,
    /// Between enter- and exit-initialisation.
    Initialization,
    /// Stepping.
    StepMode,
    /// After terminate.
    Terminated,
    /// A step failed; only free and reset are valid.
    Failed,
}

/// Why a call was refused or failed; each maps to FMI status `Error`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FmuError {
    /// The call is not allowed in the current phase.
    #[error("{call} is not allowed in phase {phase:?}")]
    WrongPhase {
        /// The FMI function.
        call: &'static str,
        /// The current phase.
        phase: Phase,
    },
    /// No variable has this value reference.
    #[error("unknown value reference {0}")]
    UnknownVr(u32),
    /// The variable has another type.
    #[error("variable {name} (vr {vr}) is not of the requested type")]
    WrongType {
        /// Name.
        name: &'static str,
        /// Value reference.
        vr: u32,
    },
    /// The variable cannot be set now (an output, the time, or a parameter after initialisation).
    #[error("variable {name} (vr {vr}) cannot be set in phase {phase:?}")]
    NotSettable {
        /// Name.
        name: &'static str,
        /// Value reference.
        vr: u32,
        /// Phase.
        phase: Phase,
    },
    /// A value outside its declared range, or not finite.
    #[error("value {value} for {name} outside [{lo}, {hi}] or not finite")]
    OutOfRange {
        /// Name.
        name: &'static str,
        /// Value.
        value: f64,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// The model could not be set up from the parameters.
    #[error("model set-up: {0}")]
    Setup(String),
    /// The solver failed.
    #[error("solver: {0}")]
    Solve(String),
    /// A doStep at a time that is not the current one.
    #[error("doStep at t = {given} but the FMU is at t = {current}")]
    TimeMismatch {
        /// The communication point given.
        given: f64,
        /// The FMU's time.
        current: f64,
    },
    /// A step size that is not positive and finite.
    #[error("communication step size {0} is not positive and finite")]
    BadStep(f64),
    /// A serialised state that does not fit this instance.
    #[error("serialised state: {0}")]
    BadState(&'static str),
    /// The host passed a NULL pointer or a too short array.
    #[error("invalid argument: {0}")]
    Argument(&'static str),
}

/// Running time integrals for `FFR_running`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Means {
    /// ∫ P_in dt [Pa·s].
    p_in: f64,
    /// ∫ P_distal dt [Pa·s].
    p_distal: f64,
    /// ∫ dt [s].
    time: f64,
}

/// A snapshot of everything that determines the future of an instance (FMU state).
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    phase: Phase,
    values: Vec<f64>,
    means: Means,
    dt: f64,
    state: Option<LesionState>,
}

const MAGIC: &[u8; 8] = b"HCFMUST1";

impl Snapshot {
    /// Serialises to bytes (little-endian, self-describing lengths).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut b = Vec::new();
        b.extend_from_slice(MAGIC);
        let phase = match self.phase {
            Phase::Instantiated => 0u64,
            Phase::Initialization => 1,
            Phase::StepMode => 2,
            Phase::Terminated => 3,
            Phase::Failed => 4,
        };
        let mut put = |x: u64| b.extend_from_slice(&x.to_le_bytes());
        put(phase);
        put(self.values.len() as u64);
        for v in &self.values {
            put(v.to_bits());
        }
        put(self.means.p_in.to_bits());
        put(self.means.p_distal.to_bits());
        put(self.means.time.to_bits());
        put(self.dt.to_bits());
        match &self.state {
            None => put(u64::MAX),
            Some(s) => {
                put(s.x.len() as u64);
                put(s.t.to_bits());
                put(s.steps);
                for v in s.x.iter().chain(&s.x_prev) {
                    put(v.to_bits());
                }
            }
        }
        b
    }

    /// Reads bytes written by [`Snapshot::to_bytes`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Snapshot, FmuError> {
        if bytes.len() < 8 || &bytes[..8] != MAGIC {
            return Err(FmuError::BadState("not a Stenosis2D state"));
        }
        let mut words = bytes[8..].chunks_exact(8).map(|c| {
            let mut a = [0u8; 8];
            a.copy_from_slice(c);
            u64::from_le_bytes(a)
        });
        if !(bytes.len() - 8).is_multiple_of(8) {
            return Err(FmuError::BadState("length is not a whole number of words"));
        }
        let mut next = || words.next().ok_or(FmuError::BadState("truncated"));
        let phase = match next()? {
            0 => Phase::Instantiated,
            1 => Phase::Initialization,
            2 => Phase::StepMode,
            3 => Phase::Terminated,
            4 => Phase::Failed,
            _ => return Err(FmuError::BadState("unknown phase")),
        };
        let nv = next()?;
        if nv != VARS.len() as u64 {
            return Err(FmuError::BadState("variable count differs"));
        }
        let values = (0..nv)
            .map(|_| next().map(f64::from_bits))
            .collect::<Result<Vec<_>, _>>()?;
        let means = Means {
            p_in: f64::from_bits(next()?),
            p_distal: f64::from_bits(next()?),
            time: f64::from_bits(next()?),
        };
        let dt = f64::from_bits(next()?);
        let n = next()?;
        let state = if n == u64::MAX {
            None
        } else {
            if n > (bytes.len() as u64) / 8 {
                return Err(FmuError::BadState("truncated"));
            }
            let t = f64::from_bits(next()?);
            let steps = next()?;
            let mut read = || {
                (0..n)
                    .map(|_| next().map(f64::from_bits))
                    .collect::<Result<Vec<_>, _>>()
            };
            let x = read()?;
            let x_prev = read()?;
            Some(LesionState {
                t,
                steps,
                x,
                x_prev,
            })
        };
        if words.next().is_some() {
            return Err(FmuError::BadState("trailing bytes"));
        }
        Ok(Snapshot {
            phase,
            values,
            means,
            dt,
            state,
        })
    }
}

/// One FMU instance: the safe type under both C layers.
#[derive(Debug)]
pub struct Instance {
    phase: Phase,
    values: Vec<f64>,
    means: Means,
    t_start: f64,
    sim: Option<Simulation>,
}

impl Default for Instance {
    fn default() -> Self {
        Instance::new()
    }
}

fn index(vr: u32, kind: Kind) -> Result<(usize, &'static Var), FmuError> {
    let (i, v) = vars::lookup(vr).ok_or(FmuError::UnknownVr(vr))?;
    if v.kind != kind {
        return Err(FmuError::WrongType {
            name: v.name,
            vr: v.vr,
        });
    }
    Ok((i, v))
}

fn slot(vr: u32) -> usize {
    vars::lookup(vr).map_or(0, |(i, _)| i)
}

impl Instance {
    /// A fresh instance with every variable at its start value.
    pub fn new() -> Instance {
        Instance {
            phase: Phase::Instantiated,
            values: VARS.iter().map(|v| v.start).collect(),
            means: Means::default(),
            t_start: 0.0,
            sim: None,
        }
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Current simulation time [s].
    pub fn time(&self) -> f64 {
        self.sim.as_ref().map_or(self.t_start, |s| s.time())
    }

    /// Degrees of freedom of the 2D model (0 before initialisation).
    pub fn dofs(&self) -> usize {
        self.sim.as_ref().map_or(0, |s| s.model().dofs())
    }

    fn value(&self, vr: u32) -> f64 {
        self.values[slot(vr)]
    }

    fn check_phase(&self, call: &'static str, ok: &[Phase]) -> Result<(), FmuError> {
        if ok.contains(&self.phase) {
            Ok(())
        } else {
            Err(FmuError::WrongPhase {
                call,
                phase: self.phase,
            })
        }
    }

    /// Reads a variable of type `kind` as f64 (integers and booleans exactly).
    pub fn get(&self, vr: u32, kind: Kind) -> Result<f64, FmuError> {
        let (i, v) = index(vr, kind)?;
        if v.causality == Causality::Independent {
            return Ok(self.time());
        }
        Ok(self.values[i])
    }

    /// Sets a variable of type `kind`: parameters before the end of initialisation, inputs until
    /// termination.
    pub fn set(&mut self, vr: u32, kind: Kind, value: f64) -> Result<(), FmuError> {
        let (i, v) = index(vr, kind)?;
        let allowed = match v.causality {
            Causality::Parameter => {
                matches!(self.phase, Phase::Instantiated | Phase::Initialization)
            }
            Causality::Input => matches!(
                self.phase,
                Phase::Instantiated | Phase::Initialization | Phase::StepMode
            ),
            Causality::Output | Causality::Independent => false,
        };
        if !allowed {
            return Err(FmuError::NotSettable {
                name: v.name,
                vr,
                phase: self.phase,
            });
        }
        let (lo, hi) = v.range.unwrap_or((f64::MIN, f64::MAX));
        if !(value.is_finite() && value >= lo && value <= hi) {
            return Err(FmuError::OutOfRange {
                name: v.name,
                value,
                lo,
                hi,
            });
        }
        self.values[i] = value;
        Ok(())
    }

    /// `EnterInitializationMode` (FMI 2 setupExperiment's start time given here).
    pub fn enter_initialization(&mut self, t_start: f64) -> Result<(), FmuError> {
        self.check_phase("EnterInitializationMode", &[Phase::Instantiated])?;
        if !t_start.is_finite() {
            return Err(FmuError::Argument("start time is not finite"));
        }
        self.t_start = t_start;
        self.phase = Phase::Initialization;
        Ok(())
    }

    /// The 2D case of the parameters (the defaults of a `hemocosim local2d` case file for
    /// everything the FMU does not expose).
    pub fn lesion_spec(&self) -> LesionSpec {
        let r = self.value(vars::VR_RADIUS);
        // R0 = (r·10³)·10⁻³ and Ls = (L / 2r)·2R0, through millimetres and diameters as in a
        // case file: not always r and L bit for bit, and the FMU's results are defined with these.
        let radius = r * 1e3 * MM_M;
        let d = 2.0 * radius;
        let default = LesionSpec::default();
        LesionSpec {
            vessel: Vessel {
                radius,
                outlet_radius: radius,
                upstream: 5.0 * d,
                lesion_length: self.value(vars::VR_LESION_LENGTH) / (2.0 * r) * d,
                downstream: 15.0 * d,
                severity: self.value(vars::VR_SEVERITY),
                severity_kind: if self.value(vars::VR_SEVERITY_KIND) == 0.0 {
                    SeverityKind::Area
                } else {
                    SeverityKind::Diameter
                },
                shape: if self.value(vars::VR_IRREGULAR) != 0.0 {
                    LesionShape::Irregular {
                        amplitude: 0.05,
                        ripples: 6,
                    }
                } else {
                    LesionShape::Cosine
                },
            },
            rheology: [
                Rheology::newtonian(),
                Rheology::power_law(),
                Rheology::carreau_yasuda(),
                Rheology::casson(),
            ][(self.value(vars::VR_RHEOLOGY) as usize).min(3)],
            mesh: match self.value(vars::VR_MESH_LEVEL) {
                // −1: the graded, grid-converged default resolution
                l if l < 0.0 => MeshSpec::default(),
                l => MeshSpec::level(l as u32),
            },
            threads: 1,
            ..default
        }
    }

    /// `ExitInitializationMode`: builds the mesh and solver and solves the steady flow at the
    /// current inputs (the initial condition).
    pub fn exit_initialization(&mut self) -> Result<(), FmuError> {
        self.check_phase("ExitInitializationMode", &[Phase::Initialization])?;
        let spec = self.lesion_spec();
        spec.validate()
            .map_err(|e| FmuError::Setup(e.to_string()))?;
        let model = spec
            .model(&spec.mesh)
            .map_err(|e| FmuError::Setup(e.to_string()))?;
        let dt = self.value(vars::VR_MAX_STEP);
        let mut sim = Simulation::new(model, dt, spec.newton, faer::Par::Seq)
            .map_err(|e| FmuError::Setup(e.to_string()))?;
        let (q, p) = (self.value(vars::VR_Q_IN), self.value(vars::VR_P_OUT));
        sim.start_steady(q, p, self.t_start)
            .map_err(|e| FmuError::Solve(e.to_string()))?;
        let out = sim.outputs();
        self.sim = Some(sim);
        self.means = Means::default();
        self.set_outputs(&out);
        self.phase = Phase::StepMode;
        Ok(())
    }

    fn set_outputs(&mut self, o: &Outputs) {
        self.values[slot(vars::VR_P_IN)] = o.p_in;
        self.values[slot(vars::VR_DP)] = o.dp;
        self.values[slot(vars::VR_P_DISTAL)] = o.p_probe;
        self.values[slot(vars::VR_WSS_MAX)] = o.wss_max;
        let m = &self.means;
        self.values[slot(vars::VR_FFR)] = if m.time > 0.0 {
            m.p_distal / m.p_in
        } else {
            o.p_probe / o.p_in
        };
    }

    /// `DoStep` from `t` to `t + h`.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), FmuError> {
        self.check_phase("DoStep", &[Phase::StepMode])?;
        if !(h > 0.0 && h.is_finite()) {
            return Err(FmuError::BadStep(h));
        }
        let current = self.time();
        if (t - current).abs() > 1e-9 * current.abs().max(1.0) {
            return Err(FmuError::TimeMismatch { given: t, current });
        }
        let max_step = self.value(vars::VR_MAX_STEP);
        let n = ((h / max_step) * (1.0 - 1e-12)).ceil().max(1.0) as u64;
        let sub = h / n as f64;
        let (q, p) = (self.value(vars::VR_Q_IN), self.value(vars::VR_P_OUT));
        let Some(sim) = self.sim.as_mut() else {
            return Err(FmuError::WrongPhase {
                call: "DoStep",
                phase: self.phase,
            });
        };
        // a step size other than the last restarts the integrator (BDF1 first)
        sim.set_dt(sub);
        let mut out = None;
        for _ in 0..n {
            match sim.step(q, p) {
                Ok(rep) => {
                    let o = rep.outputs;
                    self.means.p_in += o.p_in * sub;
                    self.means.p_distal += o.p_probe * sub;
                    self.means.time += sub;
                    out = Some(o);
                }
                Err(e) => {
                    self.phase = Phase::Failed;
                    return Err(FmuError::Solve(e.to_string()));
                }
            }
        }
        // the last substep lands on t + h up to rounding; pin the time to the importer's value
        sim.set_time(t + h);
        if let Some(o) = out {
            self.set_outputs(&o);
        }
        Ok(())
    }

    /// `Terminate`.
    pub fn terminate(&mut self) -> Result<(), FmuError> {
        self.check_phase(
            "Terminate",
            &[Phase::StepMode, Phase::Initialization, Phase::Failed],
        )?;
        self.phase = Phase::Terminated;
        Ok(())
    }

    /// `Reset`: back to a fresh instance (start values, no model).
    pub fn reset(&mut self) {
        *self = Instance::new();
    }

    /// `GetFMUstate`. The solver's Jacobian reuse is reset here (and on restore), so that a run
    /// continued from a snapshot reproduces the run continued after taking it bit for bit.
    pub fn snapshot(&mut self) -> Result<Snapshot, FmuError> {
        self.check_phase(
            "GetFMUstate",
            &[
                Phase::Instantiated,
                Phase::Initialization,
                Phase::StepMode,
                Phase::Terminated,
            ],
        )?;
        let dt = self.sim.as_ref().map_or(0.0, |s| s.dt());
        if let Some(sim) = self.sim.as_mut() {
            sim.reset_solver(dt)
                .map_err(|e| FmuError::Solve(e.to_string()))?;
        }
        Ok(Snapshot {
            phase: self.phase,
            values: self.values.clone(),
            means: self.means,
            dt,
            state: self.sim.as_ref().map(|s| s.checkpoint()),
        })
    }

    /// `SetFMUstate`. A snapshot with a model state needs this instance's model (the same
    /// parameters, so the same number of unknowns); one taken before initialisation resets.
    pub fn restore(&mut self, snap: &Snapshot) -> Result<(), FmuError> {
        if snap.values.len() != VARS.len() {
            return Err(FmuError::BadState("variable count differs"));
        }
        match (&snap.state, self.sim.as_mut()) {
            (None, _) => {
                self.sim = None;
            }
            (Some(st), Some(sim)) => {
                let params_equal = VARS
                    .iter()
                    .zip(snap.values.iter().zip(&self.values))
                    .all(|(v, (a, b))| v.causality != Causality::Parameter || a == b);
                if !params_equal
                    || st.x.len() != sim.model().dofs()
                    || st.x_prev.len() != st.x.len()
                {
                    return Err(FmuError::BadState(
                        "taken with other parameters than this instance's",
                    ));
                }
                sim.reset_solver(snap.dt)
                    .map_err(|e| FmuError::Solve(e.to_string()))?;
                sim.restore(st);
            }
            (Some(_), None) => {
                return Err(FmuError::BadState(
                    "holds a model state but this instance is not initialised",
                ))
            }
        }
        self.phase = snap.phase;
        self.values.clone_from(&snap.values);
        self.means = snap.means;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hemocosim::stenosis2d::LesionSolver;

    fn stepped(inst: &mut Instance, n: usize, h: f64) -> Vec<[f64; 5]> {
        let mut out = Vec::new();
        for k in 0..n {
            let t = inst.time();
            let q = 1e-6 * (1.0 + 0.5 * (k as f64 * 0.7).sin());
            inst.set(vars::VR_Q_IN, Kind::Real, q).unwrap();
            inst.do_step(t, h).unwrap();
            out.push(
                [
                    vars::VR_P_IN,
                    vars::VR_DP,
                    vars::VR_P_DISTAL,
                    vars::VR_WSS_MAX,
                    vars::VR_FFR,
                ]
                .map(|vr| inst.get(vr, Kind::Real).unwrap()),
            );
        }
        out
    }

    fn initialised() -> Instance {
        let mut inst = Instance::new();
        inst.enter_initialization(0.0).unwrap();
        inst.exit_initialization().unwrap();
        inst
    }

    #[test]
    fn outputs_equal_the_solver_called_directly() {
        let mut inst = initialised();
        let fmu = stepped(&mut inst, 6, 5e-3);
        let spec = Instance::new().lesion_spec();
        spec.validate().unwrap();
        let model = spec.model(&spec.mesh).unwrap();
        let mut solver = LesionSolver::new(&model, 5e-3, spec.newton, faer::Par::Seq).unwrap();
        let (mut state, _) = solver.solve_steady(&model, 1e-6, 10000.0, 0.0).unwrap();
        for (k, row) in fmu.iter().enumerate() {
            let q = 1e-6 * (1.0 + 0.5 * (k as f64 * 0.7).sin());
            let rep = solver.step(&model, &mut state, q, 10000.0).unwrap();
            assert_eq!(row[1].to_bits(), rep.outputs.dp.to_bits(), "step {k}");
            assert_eq!(row[2].to_bits(), rep.outputs.p_probe.to_bits(), "step {k}");
        }
    }

    /// The 2D spec of the parameters, built in SI, equals the one of the `local2d` case file
    /// they describe (radius in millimetres, lesion length in diameters, converted by
    /// `CaseFile::validate`), bit for bit, for the start values and other radii and lengths.
    #[test]
    fn lesion_spec_equals_the_case_file_of_the_parameters() {
        use hemocosim::stenosis2d::file::ShapeName;
        use hemocosim::stenosis2d::CaseFile;
        for (r, l, irregular, rheology) in [
            (1.5e-3, 6e-3, 0.0, 0.0),
            (1.7e-3, 9.1e-3, 1.0, 2.0),
            (0.33e-3, 1.234e-3, 0.0, 3.0),
        ] {
            let mut inst = Instance::new();
            inst.set(vars::VR_RADIUS, Kind::Real, r).unwrap();
            inst.set(vars::VR_LESION_LENGTH, Kind::Real, l).unwrap();
            inst.set(vars::VR_IRREGULAR, Kind::Boolean, irregular)
                .unwrap();
            inst.set(vars::VR_RHEOLOGY, Kind::Integer, rheology)
                .unwrap();
            let mut c = CaseFile::default();
            c.vessel.radius_mm = r * 1e3;
            c.vessel.lesion_length_d = l / (2.0 * r);
            c.lesion.severity = Some(0.5);
            c.lesion.severity_kind = Some(SeverityKind::Area);
            if irregular != 0.0 {
                c.lesion.shape = ShapeName::Irregular;
            }
            c.blood.rheology = Some(
                ["newtonian", "power-law", "carreau-yasuda", "casson"][rheology as usize]
                    .to_string(),
            );
            let via_file = c.validate(std::path::Path::new(".")).unwrap().spec;
            assert_eq!(inst.lesion_spec(), via_file, "r = {r}, L = {l}");
        }
    }

    #[test]
    fn snapshot_round_trip_is_bit_for_bit() {
        let mut inst = initialised();
        stepped(&mut inst, 3, 5e-3);
        let snap = inst.snapshot().unwrap();
        let bytes = snap.to_bytes();
        let a = stepped(&mut inst, 4, 5e-3);
        let back = Snapshot::from_bytes(&bytes).unwrap();
        assert_eq!(back, snap);
        inst.restore(&back).unwrap();
        let b = stepped(&mut inst, 4, 5e-3);
        for (x, y) in a.iter().zip(&b) {
            for (u, v) in x.iter().zip(y) {
                assert_eq!(u.to_bits(), v.to_bits());
            }
        }
        assert!(Snapshot::from_bytes(&bytes[..bytes.len() - 8]).is_err());
    }

    #[test]
    fn long_steps_are_split_and_other_sizes_restart_the_integrator() {
        let mut a = initialised();
        let mut b = initialised();
        // 2 max_step = two substeps of the solver's own dt: identical to two doSteps
        a.do_step(0.0, 1e-2).unwrap();
        b.do_step(0.0, 5e-3).unwrap();
        b.do_step(5e-3, 5e-3).unwrap();
        for vr in [vars::VR_DP, vars::VR_P_DISTAL, vars::VR_FFR] {
            let (x, y) = (
                a.get(vr, Kind::Real).unwrap(),
                b.get(vr, Kind::Real).unwrap(),
            );
            assert_eq!(x.to_bits(), y.to_bits());
        }
        // another size: 3 substeps of 4 ms, then back to 5 ms; the time lands on the sum
        a.do_step(1e-2, 1.2e-2).unwrap();
        a.do_step(2.2e-2, 5e-3).unwrap();
        assert_eq!(a.time(), 2.2e-2 + 5e-3);
        assert!(a.get(vars::VR_DP, Kind::Real).unwrap().is_finite());
        assert!(matches!(
            a.do_step(a.time(), 0.0),
            Err(FmuError::BadStep(_))
        ));
    }

    #[test]
    fn model_descriptions_list_the_table() {
        for xml in [
            vars::model_description_fmi2(),
            vars::model_description_fmi3(),
        ] {
            let doc = roxmltree::Document::parse(&xml).unwrap();
            for v in VARS {
                let node = doc
                    .descendants()
                    .find(|n| n.attribute("name") == Some(v.name))
                    .unwrap_or_else(|| panic!("{} missing", v.name));
                assert_eq!(node.attribute("valueReference"), Some(&*v.vr.to_string()));
                let unit = node
                    .attribute("unit")
                    .or_else(|| node.first_element_child().and_then(|c| c.attribute("unit")));
                assert_eq!(unit, v.unit, "{}", v.name);
            }
            assert!(xml.contains(&vars::token()));
        }
    }

    #[test]
    fn misuse_is_refused() {
        let mut inst = Instance::new();
        assert!(matches!(
            inst.do_step(0.0, 1e-3),
            Err(FmuError::WrongPhase { .. })
        ));
        assert_eq!(
            inst.set(999, Kind::Real, 1.0),
            Err(FmuError::UnknownVr(999))
        );
        assert!(inst.set(vars::VR_SEVERITY, Kind::Integer, 1.0).is_err());
        assert!(inst.set(vars::VR_SEVERITY, Kind::Real, 1.5).is_err());
        inst.enter_initialization(0.0).unwrap();
        inst.exit_initialization().unwrap();
        assert!(matches!(
            inst.set(vars::VR_SEVERITY, Kind::Real, 0.6),
            Err(FmuError::NotSettable { .. })
        ));
        assert!(matches!(
            inst.do_step(1.0, 1e-3),
            Err(FmuError::TimeMismatch { .. })
        ));
    }
}
