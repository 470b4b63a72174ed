//! The packaged FMUs through the Rust import-side `fmi` crate (as a Rust co-simulation master
//! would load them): `target/fmu/Stenosis2D-fmi2.fmu` and `Stenosis2D-fmi3.fmu` are packed
//! first by the `tools fmu` binary of this package (so the test does not depend on the order
//! of the stages in `tools/test`); each is unzipped, its modelDescription parsed and its shared
//! library loaded by `fmi`, then instantiated for co-simulation, given the inputs, stepped
//! and read, terminated and freed.
//!
//! The FMI 3 modelDescription declares units on its `<Float64>` variables (`unit="Pa"`: the
//! `fmi3RealBaseAttributes` of the FMI 3.0 schema, accepted by FMPy's validation); the
//! `fmi-schema` 0.8 parser behind `fmi` 0.8 rejects that attribute (`UnknownField { name:
//! "FmiFloat64", field: "unit" }`). The FMI 3 test asserts that refusal (so it notices when the
//! parser learns the attribute), then unpacks the FMU itself and hands `fmi` the
//! modelDescription without the variables' `unit` attributes (units do not enter the
//! simulation; everything else, the shared library included, is the packaged file).
//!
//! Reference (an independent path to the same numbers): the 2D lesion solver called directly
//! (`LesionSolver::solve_steady` for the initial condition, then `LesionSolver::step` per
//! communication step, as in the FMU's doStep benchmark) on the case the FMU's parameters
//! describe. Both run the same solver code on the same inputs, so the outputs must agree to
//! rounding (asserted to 1e-12 relative, the tolerance of the FMPy check in
//! `tests/python/test_fmu_fmi.py`; measured: bit for bit equal), and FMI 2 and FMI 3 must agree
//! bit for bit. Measured runtime (debug profile, both tests): 11–13 s, most of it the 2D solves.

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi3::import::Fmi3Import;
use fmi::traits::FmiImport as _;
use hemocosim::stenosis2d::LesionSolver;
use hemocosim_fmu::instance::Instance;
use hemocosim_fmu::vars;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// Communication step [s] (the FMU's default `max_step`: one solver step per doStep).
const H: f64 = 0.005;
/// Communication steps per run.
const STEPS: usize = 8;
/// Distal pressure [Pa].
const P_OUT: f64 = 1.0e4;
/// The outputs read each step, in this order.
const OUTPUTS: [u32; 5] = [
    vars::VR_P_IN,
    vars::VR_DP,
    vars::VR_P_DISTAL,
    vars::VR_WSS_MAX,
    vars::VR_FFR,
];

/// A smooth positive coronary-like inflow [m³/s] at communication point `k`.
fn q_in(k: usize) -> f64 {
    1e-6 * (1.0 + 0.5 * (2.0 * std::f64::consts::PI * k as f64 / STEPS as f64).sin())
}

/// Packs both FMUs once per test process and returns their directory.
fn fmu_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let out = Command::new(env!("CARGO_BIN_EXE_tools"))
            .arg("fmu")
            .output()
            .expect("the tools binary runs");
        assert!(
            out.status.success(),
            "tools fmu failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let target = std::env::var_os("CARGO_TARGET_DIR")
            .map(PathBuf::from)
            .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../target"));
        target.join("fmu")
    })
}

/// The reference: the solver called directly, outputs after each communication step.
fn direct() -> Vec<[f64; 5]> {
    let inst = Instance::new();
    let spec = inst.lesion_spec();
    spec.validate().unwrap();
    let model = spec.model(&spec.mesh).unwrap();
    let mut solver = LesionSolver::new(&model, H, spec.newton, faer::Par::Seq).unwrap();
    let (mut state, _) = solver.solve_steady(&model, q_in(0), P_OUT, 0.0).unwrap();
    let (mut int_in, mut int_distal) = (0.0, 0.0);
    (1..=STEPS)
        .map(|k| {
            let o = solver
                .step(&model, &mut state, q_in(k), P_OUT)
                .unwrap()
                .outputs;
            int_in += o.p_in * H;
            int_distal += o.p_probe * H;
            [o.p_in, o.dp, o.p_probe, o.wss_max, int_distal / int_in]
        })
        .collect()
}

fn assert_close(got: &[[f64; 5]], want: &[[f64; 5]]) {
    assert_eq!(got.len(), want.len());
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        for j in 0..5 {
            let tol = 1e-12 * w[j].abs().max(1e-9);
            assert!(
                (g[j] - w[j]).abs() <= tol,
                "step {k}, output {j}: FMU {} against solver {}",
                g[j],
                w[j]
            );
        }
    }
}

fn run_fmi2(path: &Path) -> Vec<[f64; 5]> {
    use fmi::fmi2::instance::{CoSimulation as _, Common as _};
    let import: Fmi2Import = fmi::import::from_path(path).expect("fmi loads the FMI 2 FMU");
    assert_eq!(import.model_description().fmi_version, "2.0");
    let mut cs = import
        .instantiate_cs("rust-fmi2", false, true)
        .expect("fmi2Instantiate");
    assert_eq!(cs.get_version(), "2.0");
    cs.setup_experiment(None, 0.0, None).unwrap();
    cs.enter_initialization_mode().unwrap();
    cs.set_real(&[vars::VR_Q_IN, vars::VR_P_OUT], &[q_in(0), P_OUT])
        .unwrap();
    cs.exit_initialization_mode().unwrap();
    let mut rows = Vec::new();
    for k in 1..=STEPS {
        cs.set_real(&[vars::VR_Q_IN], &[q_in(k)]).unwrap();
        cs.do_step((k - 1) as f64 * H, H, true).unwrap();
        let mut v = [0.0; 5];
        cs.get_real(&OUTPUTS, &mut v).unwrap();
        rows.push(v);
    }
    // an unknown value reference is refused with an error status, and the instance survives
    let mut x = [0.0];
    assert!(cs.get_real(&[9999], &mut x).is_err());
    cs.terminate().unwrap();
    rows // dropping `cs` calls fmi2FreeInstance
}

/// The modelDescription with the `unit` attribute of each `<Float64>` variable removed, and
/// how many were removed.
fn without_variable_units(xml: &str) -> (String, usize) {
    let mut removed = 0;
    let mut out = String::with_capacity(xml.len());
    for line in xml.lines() {
        let mut line = line.to_owned();
        if line.trim_start().starts_with("<Float64 ") {
            if let Some(at) = line.find(" unit=\"") {
                let end = at + 7 + line[at + 7..].find('"').expect("closing quote");
                line.replace_range(at..=end, "");
                removed += 1;
            }
        }
        out.push_str(&line);
        out.push('\n');
    }
    (out, removed)
}

/// Imports the FMI 3 FMU through `fmi` (see the module docs for the `unit` attributes).
fn import_fmi3(path: &Path) -> Fmi3Import {
    match fmi::import::from_path::<Fmi3Import>(path) {
        Err(fmi::Error::Schema(e)) => {
            let msg = format!("{e:?}");
            assert!(msg.contains("\"unit\""), "unexpected schema error {msg}");
        }
        Err(e) => panic!("fmi could not open the FMI 3 FMU: {e}"),
        Ok(import) => return import,
    }
    let dir = tempfile::tempdir().unwrap();
    zip::ZipArchive::new(std::fs::File::open(path).unwrap())
        .unwrap()
        .extract(dir.path())
        .unwrap();
    let xml = std::fs::read_to_string(dir.path().join("modelDescription.xml")).unwrap();
    let (xml, removed) = without_variable_units(&xml);
    let with_unit = vars::VARS
        .iter()
        .filter(|v| v.kind == vars::Kind::Real && v.unit.is_some())
        .count();
    assert_eq!(removed, with_unit);
    <Fmi3Import as fmi::traits::FmiImport>::new(dir, &xml).expect("fmi parses the FMI 3 FMU")
}

fn run_fmi3(path: &Path) -> Vec<[f64; 5]> {
    use fmi::fmi3::{CoSimulation as _, Common, Fmi3Model as _, GetSet as _};
    let import = import_fmi3(path);
    assert_eq!(import.model_description().fmi_version, "3.0");
    let mut cs = import
        .instantiate_cs("rust-fmi3", false, true, false, false, &[])
        .expect("fmi3InstantiateCoSimulation");
    assert_eq!(fmi::traits::FmiInstance::get_version(&cs), "3.0");
    Common::enter_initialization_mode(&mut cs, None, 0.0, None).unwrap();
    cs.set_float64(&[vars::VR_Q_IN, vars::VR_P_OUT], &[q_in(0), P_OUT])
        .unwrap();
    Common::exit_initialization_mode(&mut cs).unwrap();
    let mut rows = Vec::new();
    for k in 1..=STEPS {
        cs.set_float64(&[vars::VR_Q_IN], &[q_in(k)]).unwrap();
        let (mut event, mut terminate, mut early, mut t_last) = (false, false, false, 0.0);
        cs.do_step(
            (k - 1) as f64 * H,
            H,
            true,
            &mut event,
            &mut terminate,
            &mut early,
            &mut t_last,
        )
        .unwrap();
        assert!(!terminate && !early);
        assert!((t_last - k as f64 * H).abs() < 1e-12);
        let mut v = [0.0; 5];
        cs.get_float64(&OUTPUTS, &mut v).unwrap();
        rows.push(v);
    }
    let mut x = [0.0];
    assert!(cs.get_float64(&[9999], &mut x).is_err());
    Common::terminate(&mut cs).unwrap();
    rows // dropping `cs` calls fmi3FreeInstance
}

/// FMI 2: `fmi` loads, instantiates, sets Q_in / P_out, steps 8 communication steps, reads
/// the five outputs; they equal the solver called directly.
#[test]
fn fmi_crate_steps_the_fmi2_fmu_like_the_solver() {
    let rows = run_fmi2(&fmu_dir().join("Stenosis2D-fmi2.fmu"));
    assert_close(&rows, &direct());
}

/// FMI 3: the same through `fmi3InstantiateCoSimulation` / `fmi3DoStep`; equal to the solver,
/// and bit for bit equal to FMI 2 (one instance type behind both APIs).
#[test]
fn fmi_crate_steps_the_fmi3_fmu_like_the_solver_and_fmi2() {
    let dir = fmu_dir();
    let rows3 = run_fmi3(&dir.join("Stenosis2D-fmi3.fmu"));
    assert_close(&rows3, &direct());
    let rows2 = run_fmi2(&dir.join("Stenosis2D-fmi2.fmu"));
    assert_eq!(rows2, rows3);
}
