//! The case file: defaults, conversions to SI, the examples, and each refused key.

use super::*;
use crate::stenosis2d::rheology::Rheology;

fn example(name: &str) -> Case {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    CaseFile::load(&dir.join(name)).unwrap()
}

/// `irregularity_reference = "mla"`: the irregular lesion's minimal lumen is the smooth
/// lesion's throat of the given severity; `envelope` (the default) keeps the seed's outline.
#[test]
fn mla_reference_matches_the_smooth_minimal_lumen() {
    let spec = |text: &str| {
        CaseFile::parse(text)
            .unwrap()
            .validate(Path::new("."))
            .unwrap()
            .spec
    };
    let base = "[lesion]\nseverity = 0.7\nseverity_kind = \"diameter\"\n";
    let smooth = spec(base).vessel.minimal_lumen().1;
    let envelope = spec(&format!("{base}shape = \"irregular\"\n"));
    let mla = spec(&format!(
        "{base}shape = \"irregular\"\nirregularity_reference = \"mla\"\n"
    ));
    assert!(envelope.vessel.minimal_lumen().1 < 0.95 * smooth);
    assert!((mla.vessel.minimal_lumen().1 / smooth - 1.0).abs() < 1e-9);
    assert!(mla.vessel.severity < 0.7);
}

/// An empty case file is the default spec: the defaults documented on [`CaseFile`]'s keys
/// and on [`LesionSpec`]'s fields agree bit for bit.
#[test]
fn empty_file_is_the_default_spec() {
    let case = CaseFile::parse("")
        .unwrap()
        .validate(Path::new("."))
        .unwrap();
    assert_eq!(case.spec, LesionSpec::default());
}

/// `examples/lesion_steady.toml` converts to the spec written directly in SI (its keys by
/// hand: R0 = 1.5 mm, lengths of 5, 2 and 15 diameters, Carreau–Yasuda blood, 2 ml/s).
#[test]
fn steady_example_equals_the_spec_built_in_si() {
    let radius = 1.5 * MM_M;
    let d = 2.0 * radius;
    let si = LesionSpec {
        vessel: Vessel {
            radius,
            outlet_radius: radius,
            upstream: 5.0 * d,
            lesion_length: 2.0 * d,
            downstream: 15.0 * d,
            severity: 0.5,
            severity_kind: SeverityKind::Area,
            shape: LesionShape::Cosine,
        },
        rheology: Rheology::carreau_yasuda(),
        density: 1060.0,
        flow: Flow::Steady {
            q: 2.0 * ML_M3,
            p_out: 0.0,
        },
        mesh: MeshSpec::default(),
        ..LesionSpec::default()
    };
    assert_eq!(example("lesion_steady.toml").spec, si);
}

/// `examples/lesion_pulsatile.toml` converts to the spec written directly in SI: the
/// waveform as read from its CSV, the Womersley inlet with the default 16 harmonics, 2
/// cycles of 100 steps at mesh level 1.
#[test]
fn pulsatile_example_equals_the_spec_built_in_si() {
    let csv = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/coronary_waveform.csv");
    let w = Waveform::parse_csv(&std::fs::read_to_string(csv).unwrap()).unwrap();
    let si = LesionSpec {
        rheology: Rheology::carreau_yasuda(),
        flow: Flow::Waveform(w),
        inlet: InletSpec::Womersley { harmonics: 16 },
        cycles: 2,
        steps_per_cycle: 100,
        mesh: MeshSpec::level(1),
        ..LesionSpec::default()
    };
    assert_eq!(example("lesion_pulsatile.toml").spec, si);
}

/// A broken key is reported by its name in the file, whether the file's conversion or the
/// spec finds it.
#[test]
fn validate_names_the_file_key() {
    for (text, key) in [
        ("[vessel]\nradius_mm = -1.0", "vessel.radius_mm"),
        ("[flow]\nflow_ml_s = 0.0", "flow.flow_ml_s"),
        (
            "[flow]\ninlet_profile = \"womersley\"",
            "flow.inlet_profile",
        ),
        ("[flow]\ncycles = 0", "flow.cycles"),
        ("[blood]\ndensity = -1.0", "blood.density"),
        ("[blood]\nmu = -1.0", "blood.mu"),
        ("[blood]\nrheology = \"casson\"\nmu = 1.0", "blood.mu"),
        ("[mesh]\nlevel = 7", "mesh.level"),
        ("[mesh]\nradial_cells = 1", "mesh.radial_cells"),
        ("[solver]\ntol = 0.5", "solver.tol"),
        ("[solver]\nthreads = 0", "solver.threads"),
        ("[solver]\nstep_tol = -1.0", "solver.step_tol"),
        ("[output]\nprobe_d = inf", "output.probe_d"),
        (
            "[lesion]\nirregularity_reference = \"mla\"",
            "lesion.irregularity_reference",
        ),
    ] {
        let e = CaseFile::parse(text)
            .unwrap()
            .validate(Path::new("."))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(key), "{text}: {e}");
    }
}
