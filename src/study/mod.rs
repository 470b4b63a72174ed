//! The seed's study (issue #5): FFR, iFR and pressure drop of a stenosed proximal LAD over
//! severities × blood rheologies × smooth / irregular lesions, one-way 1D → 2D as in the seed.
//!
//! Stages of [`run_study`], for a validated [`Study`]:
//! 1. **1D stage**, one job per severity and state (rest, hyperaemia): the built-in `arterial61`
//!    network with that proximal-LAD stenosis ([`crate::network1d::builtin::arterial61`]) runs to
//!    periodic convergence; the lesion's inlet flow (`lad_proximal.inlet.q`) and outlet pressure
//!    (`lad_proximal.outlet.p`) over the last cycle become the 2D boundary waveforms (the seed's
//!    Fig. 5 and Table 1).
//! 2. **2D stage**, one job per case (severity × rheology × geometry): the pulsatile 2D lesion
//!    model runs on the rest waveforms (→ iFR, resting ΔP) and on the hyperaemic waveforms
//!    (→ FFR, hyperaemic ΔP), from a steady solution at the waveform sample nearest the mean
//!    flow (which cuts the start-up transient) for [`Lesion2dSettings::cycles`] cycles; the last
//!    cycle is analysed. A run that diverges is redone at twice the steps per cycle, at most
//!    [`MAX_STEP_DOUBLINGS`] times. With [`CoupledSettings::enabled`] (`--coupled`) this stage
//!    runs each case two-way through the co-simulation instead ([`coupled`]).
//! 3. **Outputs**: each finished job is saved at once (`network1d/<id>.json`, `cases/<id>.json`)
//!    with a hash of its inputs, so a rerun skips it when the inputs are unchanged and redoes it
//!    otherwise; at the end [`write_study_outputs`] writes `study.csv`, `table1.csv` and the
//!    figures.
//!
//! Jobs run on `jobs` scoped threads pulling from one queue (the 1D and 2D solvers are
//! single-threaded); events go to the caller's callback on the calling thread.
//!
//! ## Hyperaemia
//! The seed's outlets have zero reflection (R_t = 0) and so no resistance to lower. Here the
//! three coronary outlets (LAD, LCx, RCA) are the Windkessels of Reymond et al. 2009
//! ([`CoronaryOutlets::Windkessel`]) in both states; in hyperaemia their resistances R1 and R2
//! (the microvascular resistance) are divided by [`Study::hyperaemia_factor`] (default 4,
//! literature 3–5 at maximal hyperaemia), the compliance is unchanged. Every other outlet keeps
//! R_t = 0 as in the seed.
//!
//! ## Pressures
//! P_a is the area-averaged pressure of the 2D inlet section, P_d the area-averaged pressure of
//! the section [`Lesion2dSettings::probe_d`] diameters past the lesion centre (default 15 D, past
//! the recirculation: the reattachment at the last cycle's peak inflow is saved per case and
//! state, `reattachment_z_over_d`, and is at most ≈ 11 D, at the 70 % irregular lesion in
//! hyperaemia). The 2D vessel is straight
//! with the radius of the 1D proximal LAD at the lesion centre and the 1D lesion length.
//!
//! In `study.csv`, `dp_mean_mmhg`, `dp_peak_mmhg`, `pa_mean_mmhg` and `pd_mean_mmhg` are those of
//! the hyperaemic run (the state of FFR = pd/pa); the resting figures, the wave-free ΔP and the
//! detected wave-free windows are in `cases/<id>.json`.

pub mod coupled;
pub mod ensemble;
pub mod output;
mod queue;
mod records;
mod settings;
mod stages;

pub use coupled::{CoupledCaseInputs, CoupledCaseRecord, CoupledSettings};
use queue::*;
pub use records::*;
pub use settings::*;
use settings::{field_err, SAVE_VERSION};
use stages::pct_label;
pub use stages::*;

use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;

use self::output::{write_study_outputs, StudyCase, Table1Row};

/// Runs a validated study into `dir` on `jobs` threads (see the module docs), resuming saved
/// jobs whose inputs are unchanged.
pub fn run_study(
    study: &Study,
    dir: &Path,
    jobs: usize,
    mut on_event: impl FnMut(&StudyEvent),
) -> Result<StudyReport, StudyError> {
    study.validate()?;
    let (severities, kind) = study.severities()?;
    let cases = study.cases()?;
    let dir_1d = dir.join("network1d");
    let dir_cases = dir.join(if study.coupled.enabled {
        "cases-coupled"
    } else {
        "cases"
    });
    for d in [&dir_1d, &dir_cases] {
        std::fs::create_dir_all(d).map_err(|e| StudyError::Save {
            path: d.clone(),
            reason: e.to_string(),
        })?;
    }

    // Plan: which jobs have a save with the same inputs.
    let inputs_1d: Vec<Network1dInputs> = severities
        .iter()
        .flat_map(|&s| {
            [CardiacState::Rest, CardiacState::Hyperaemia].map(|state| Network1dInputs {
                version: SAVE_VERSION,
                severity: s,
                severity_kind: kind,
                state,
                resistance_divisor: match state {
                    CardiacState::Rest => 1.0,
                    CardiacState::Hyperaemia => study.hyperaemia_factor,
                },
                settings: study.network1d.clone(),
            })
        })
        .collect();
    let mut done_1d: Vec<Option<Network1dRecord>> =
        load_saved(&dir_1d, &inputs_1d, Network1dInputs::id);
    let coupled = study.coupled.enabled;
    let inputs_2d: Vec<CaseInputs> = cases
        .iter()
        .map(|c| CaseInputs {
            version: SAVE_VERSION,
            case: *c,
            hyperaemia_factor: study.hyperaemia_factor,
            network1d: study.network1d.clone(),
            lesion2d: {
                // saved with the layout it resolves to: a changed default reruns the case
                let mut l = study.lesion2d.clone();
                let (mesh, level) = l.layout(false);
                l.mesh = Some(mesh);
                l.mesh_level = (mesh == crate::cosim::MeshLayout::Uniform).then_some(level);
                l
            },
        })
        .collect();
    let inputs_c: Vec<CoupledCaseInputs> = cases
        .iter()
        .map(|c| CoupledCaseInputs::new(study, *c))
        .collect();
    let (mut done_2d, mut done_c): (Vec<Option<CaseRecord>>, Vec<Option<CoupledCaseRecord>>) =
        if coupled {
            let d = load_saved(&dir_cases, &inputs_c, |i| i.case.id());
            (vec![None; cases.len()], d)
        } else {
            let d = load_saved(&dir_cases, &inputs_2d, |i| i.case.id());
            (d, vec![None; cases.len()])
        };
    let todo_1d = todo(&done_1d);
    let todo_2d = if coupled {
        todo(&done_c)
    } else {
        todo(&done_2d)
    };
    let cases_resumed: Vec<String> = (0..cases.len())
        .filter(|i| !todo_2d.contains(i))
        .map(|i| cases[i].id())
        .collect();
    on_event(&StudyEvent::Planned {
        network1d_runs: todo_1d.len(),
        network1d_resumed: inputs_1d.len() - todo_1d.len(),
        cases: todo_2d.len(),
        cases_resumed: cases_resumed.len(),
    });

    // 1D stage (only the runs missing; a resumed study whose cases are all done still needs
    // the 1D records for Table 1 and Fig. 5, which are saved too).
    let t1 = Instant::now();
    let network1d_ran = run_saved(
        &todo_1d,
        &inputs_1d,
        jobs,
        &dir_1d,
        Network1dInputs::id,
        run_network1d,
        |id, rec| {
            on_event(&StudyEvent::Network1dDone {
                id: id.to_owned(),
                wall_s: rec.wall_s,
            })
        },
        &mut done_1d,
    )?;
    let wall_1d_s = t1.elapsed().as_secs_f64();
    let records_1d: Vec<Network1dRecord> = done_1d
        .into_iter()
        .map(|r| r.expect("every 1D run done"))
        .collect();
    let by_key: HashMap<(u64, CardiacState), &Network1dRecord> = records_1d
        .iter()
        .map(|r| ((r.inputs.severity.to_bits(), r.inputs.state), r))
        .collect();

    // 2D stage.
    let t2 = Instant::now();
    let cases_ran = if coupled {
        run_saved(
            &todo_2d,
            &inputs_c,
            jobs,
            &dir_cases,
            |i| i.case.id(),
            |inp| coupled::run_case(study, inp, dir),
            |id, rec| {
                on_event(&StudyEvent::CaseDone {
                    id: id.to_owned(),
                    wall_s: rec.wall_s,
                })
            },
            &mut done_c,
        )?
    } else {
        run_saved(
            &todo_2d,
            &inputs_2d,
            jobs,
            &dir_cases,
            |i| i.case.id(),
            |inp| {
                let bits = inp.case.severity.to_bits();
                run_case(
                    study,
                    inp,
                    by_key[&(bits, CardiacState::Rest)],
                    by_key[&(bits, CardiacState::Hyperaemia)],
                )
            },
            |id, rec| {
                on_event(&StudyEvent::CaseDone {
                    id: id.to_owned(),
                    wall_s: rec.wall_s,
                })
            },
            &mut done_2d,
        )?
    };
    let wall_2d_s = t2.elapsed().as_secs_f64();
    let records: Vec<CaseRecord> = done_2d.into_iter().flatten().collect();
    let coupled_records: Vec<CoupledCaseRecord> = done_c.into_iter().flatten().collect();

    // Outputs.
    let t3 = Instant::now();
    let rows: Vec<StudyCase> = if coupled {
        coupled_records.iter().map(|r| r.row).collect()
    } else {
        records.iter().map(|r| r.row).collect()
    };
    debug_assert_eq!(rows.len(), cases.len());
    let table1: Vec<Table1Row> = records_1d
        .iter()
        .filter(|r| r.inputs.state == CardiacState::Rest)
        .map(|r| Table1Row {
            severity: r.inputs.severity,
            severity_kind: r.inputs.severity_kind,
            outlet_pressure_mmhg: r.p_out_mean_mmhg,
            inlet_flow_mean_ml_s: r.q_mean_ml_s,
        })
        .collect();
    let waveforms: Vec<(String, Vec<(f64, f64)>)> = records_1d
        .iter()
        .map(|r| {
            (
                format!(
                    "{} {}, {}",
                    pct_label(r.inputs.severity),
                    r.inputs.severity_kind.name(),
                    r.inputs.state.name()
                ),
                r.t_s
                    .iter()
                    .copied()
                    .zip(r.q_in_m3_s.iter().copied())
                    .collect(),
            )
        })
        .collect();
    let outputs = write_study_outputs(dir, &rows, &table1, &waveforms)?;
    Ok(StudyReport {
        cases: rows,
        records,
        coupled_records,
        table1,
        network1d: records_1d,
        network1d_ran,
        cases_ran,
        cases_resumed,
        wall_1d_s,
        wall_2d_s,
        wall_output_s: t3.elapsed().as_secs_f64(),
        outputs,
    })
}

#[cfg(test)]
mod tests {
    use super::output::SeverityKind;
    use super::*;
    use crate::network1d::boundary::Outlet;

    /// The default is the seed's 24 cases, 40/50/70 % by area.
    #[test]
    fn default_is_the_seeds_24_cases() {
        let s = Study::default();
        s.validate().unwrap();
        let cases = s.cases().unwrap();
        assert_eq!(cases.len(), 24);
        assert!(cases.iter().all(|c| c.severity_kind == SeverityKind::Area));
        assert_eq!(cases[0].id(), "area40-newtonian-smooth");
        let ids: std::collections::HashSet<String> = cases.iter().map(|c| c.id()).collect();
        assert_eq!(ids.len(), 24);
    }

    /// Bad input names the field and the constraint.
    #[test]
    fn bad_input_names_the_field() {
        let cases = [
            ("rheologies = [\"maxwell\"]", "rheologies"),
            ("severities = [0.4]", "severity_kind"),
            ("severities = [1.0]\nseverity_kind = \"area\"", "severities"),
            ("geometries = [\"rough\"]", "geometries"),
            ("hyperaemia_factor = 0.5", "hyperaemia_factor"),
            ("[network1d]\ndx_mm = 0", "network1d.dx_mm"),
            ("[lesion2d]\ncycles = 1", "lesion2d.cycles"),
            ("[lesion2d]\nprobe_d = 40", "lesion2d.probe_d"),
            (
                "[lesion2d]\nperiodic_tol_mmhg = -1",
                "lesion2d.periodic_tol_mmhg",
            ),
            ("[lesion2d]\nmesh_level = 7", "lesion2d.mesh_level"),
        ];
        for (text, field) in cases {
            let e = Study::parse(text).and_then(|s| s.validate()).unwrap_err();
            let msg = e.to_string();
            assert!(msg.contains(&format!("`{field}`")), "{text}: {msg}");
        }
        let e = Study::parse("severity = 0.4").unwrap_err().to_string();
        assert!(e.contains("severity"), "{e}");
    }

    /// The mesh the 2D runs use: as given; not given, uniform at a given level, else graded
    /// one-way and uniform level 0 coupled.
    #[test]
    fn mesh_layout_resolves_the_defaults() {
        use crate::cosim::MeshLayout::{Graded, Uniform};
        let l = |text: &str| Study::parse(text).unwrap().lesion2d;
        let d = l("");
        assert_eq!(
            (d.layout(false), d.layout(true)),
            ((Graded, 0), (Uniform, 0))
        );
        let u = l("[lesion2d]\nmesh_level = 2");
        assert_eq!(
            (u.layout(false), u.layout(true)),
            ((Uniform, 2), (Uniform, 2))
        );
        let z = l("[lesion2d]\nmesh_level = 0");
        assert_eq!(z.layout(false), (Uniform, 0));
        let g = l("[lesion2d]\nmesh = \"graded\"");
        assert_eq!(
            (g.layout(false), g.layout(true)),
            ((Graded, 0), (Graded, 0))
        );
        let e = Study::parse("[lesion2d]\nmesh = \"graded\"\nmesh_level = 0")
            .and_then(|s| s.validate())
            .unwrap_err();
        assert!(e.to_string().contains("`lesion2d.mesh_level`"), "{e}");
    }

    /// The hash changes with any input and is stable (a fixed value for a fixed input).
    #[test]
    fn inputs_hash_is_stable_and_sensitive() {
        assert_eq!(inputs_hash(&"abc"), inputs_hash(&"abc"));
        // FNV-1a 64 of the 5 bytes `"abc"` (quotes included), computed independently.
        assert_eq!(inputs_hash(&"abc"), format!("{:016x}", fnv(b"\"abc\"")));
        let mut s = Study::default();
        let a = inputs_hash(&s);
        s.lesion2d.steps_per_cycle += 1;
        assert_ne!(a, inputs_hash(&s));
    }

    fn fnv(bytes: &[u8]) -> u64 {
        bytes.iter().fold(14695981039346656037u64, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(1099511628211)
        })
    }

    /// Hyperaemia divides exactly the coronary Windkessel resistances.
    #[test]
    fn hyperaemia_divides_the_coronary_resistances() {
        let rest = study_network(0.5, SeverityKind::Area, 1.0, 2e-3, 0.25e-3);
        let hyp = study_network(0.5, SeverityKind::Area, 4.0, 2e-3, 0.25e-3);
        let mut seen = 0;
        for (a, b) in rest.vessels.iter().zip(&hyp.vessels) {
            match (&a.outlet, &b.outlet) {
                (
                    Some(Outlet::Windkessel3 { r1, r2, c, .. }),
                    Some(Outlet::Windkessel3 {
                        r1: h1,
                        r2: h2,
                        c: hc,
                        ..
                    }),
                ) => {
                    assert_eq!(*h1, r1 / 4.0);
                    assert_eq!(*h2, r2 / 4.0);
                    assert_eq!(c, hc);
                    seen += 1;
                }
                (x, y) => assert_eq!(x, y),
            }
        }
        assert_eq!(seen, 3);
    }

    /// Each case's 2D spec, built in SI, equals the one the `local2d` case file of the same
    /// inputs gives (radius and lengths in millimetres and diameters, converted by
    /// `CaseFile::validate`), bit for bit — here for the default cases and a longer, thinner
    /// vessel.
    #[test]
    fn lesion_spec_equals_the_case_file_of_its_inputs() {
        use super::output::Geometry;
        use crate::stenosis2d::file::{
            BloodInput, FlowInput, LesionInput, MeshInput, OutputInput, ShapeName, VesselInput,
        };
        use crate::stenosis2d::CaseFile;
        let mut thin = Study::default();
        thin.lesion2d.radius_mm = 1.1234567;
        thin.lesion2d.lesion_length_mm = 7.654321;
        thin.lesion2d.downstream_d = 23.0;
        for study in [Study::default(), thin] {
            for c in study.cases().unwrap() {
                let l = &study.lesion2d;
                let file = CaseFile {
                    vessel: VesselInput {
                        radius_mm: l.radius_mm,
                        outlet_radius_mm: None,
                        upstream_d: l.upstream_d,
                        lesion_length_d: l.lesion_length_mm / (2.0 * l.radius_mm),
                        downstream_d: l.downstream_d,
                    },
                    lesion: LesionInput {
                        severity: Some(c.severity),
                        severity_kind: Some(c.severity_kind),
                        shape: match c.geometry {
                            Geometry::Smooth => ShapeName::Cosine,
                            Geometry::Irregular => ShapeName::Irregular,
                        },
                        irregularity_amplitude: l.irregularity_amplitude,
                        irregularity_ripples: l.irregularity_ripples,
                        irregularity_reference: match c.geometry {
                            Geometry::Smooth => Default::default(),
                            Geometry::Irregular => l.irregularity_reference,
                        },
                        profile_csv: None,
                    },
                    blood: BloodInput {
                        rheology: Some(c.rheology.name().to_owned()),
                        density: Some(BLOOD_DENSITY),
                        ..BloodInput::default()
                    },
                    flow: FlowInput {
                        cycles: l.cycles,
                        steps_per_cycle: l.steps_per_cycle,
                        ..FlowInput::default()
                    },
                    mesh: match l.layout(false) {
                        (crate::cosim::MeshLayout::Uniform, level) => MeshInput {
                            level: Some(level),
                            ..MeshInput::default()
                        },
                        (crate::cosim::MeshLayout::Graded, _) => MeshInput::default(),
                    },
                    solver: Default::default(),
                    output: OutputInput {
                        probe_d: l.probe_d,
                        vtk: false,
                    },
                };
                let via_file = file.validate(Path::new(".")).unwrap().spec;
                assert_eq!(study.lesion_spec(&c).unwrap(), via_file, "{}", c.id());
            }
        }
    }
}
