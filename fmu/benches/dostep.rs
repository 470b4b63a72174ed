//! doStep overhead of the FMU against calling the solver directly
//! (`cargo bench -p hemocosim-fmu --bench dostep`): the same steps, the same inputs, once through
//! `fmi2SetReal` + `fmi2DoStep` + `fmi2GetReal` and once as `LesionSolver::step`; prints both
//! wall times and the overhead. Environment: `FMU_BENCH_LEVEL` (mesh level, default 0),
//! `FMU_BENCH_STEPS` (default 100), `FMU_BENCH_REPEAT` (alternating repeats, default 3; the
//! fastest of each is reported). Measured at level 1, 100 steps, on the shared 2-core machine:
//! solver 18.63 s, through FMI 2 18.42 s (−1.1 %, i.e. below the timing noise); level 0:
//! 3.213 s against 3.239 s (+0.8 %).

use hemocosim::stenosis2d::LesionSolver;
use hemocosim_fmu::fmi2;
use hemocosim_fmu::instance::Instance;
use hemocosim_fmu::vars;
use std::ffi::CString;
use std::time::Instant;

fn env<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(d)
}

fn q(k: usize) -> f64 {
    1e-6 * (1.0 + 0.5 * (k as f64 * 0.3).sin())
}

fn direct(level: u32, steps: usize, dt: f64) -> f64 {
    let mut inst = Instance::new();
    inst.set(vars::VR_MESH_LEVEL, vars::Kind::Integer, f64::from(level))
        .unwrap();
    let spec = inst.lesion_spec();
    spec.validate().unwrap();
    let model = spec.model(&spec.mesh).unwrap();
    let mut solver = LesionSolver::new(&model, dt, spec.newton, faer::Par::Seq).unwrap();
    let (mut state, _) = solver.solve_steady(&model, 1e-6, 1e4, 0.0).unwrap();
    let t0 = Instant::now();
    for k in 0..steps {
        let rep = solver.step(&model, &mut state, q(k), 1e4).unwrap();
        std::hint::black_box(rep.outputs.dp);
    }
    t0.elapsed().as_secs_f64()
}

fn through_fmi2(level: u32, steps: usize, dt: f64) -> f64 {
    let guid = CString::new(vars::token()).unwrap();
    let name = CString::new("bench").unwrap();
    // SAFETY: valid NUL-terminated strings; NULL callbacks are accepted (no logging); the
    // component is used only on this thread and freed once at the end.
    unsafe {
        let c = fmi2::fmi2Instantiate(
            name.as_ptr(),
            1,
            guid.as_ptr(),
            std::ptr::null(),
            std::ptr::null(),
            0,
            0,
        );
        assert!(!c.is_null());
        let lvl = [level as i32];
        assert_eq!(
            fmi2::fmi2SetInteger(c, &vars::VR_MESH_LEVEL, 1, lvl.as_ptr()),
            0
        );
        let ms = [dt];
        assert_eq!(fmi2::fmi2SetReal(c, &vars::VR_MAX_STEP, 1, ms.as_ptr()), 0);
        assert_eq!(fmi2::fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), 0);
        assert_eq!(fmi2::fmi2EnterInitializationMode(c), 0);
        assert_eq!(fmi2::fmi2ExitInitializationMode(c), 0);
        let outs = [
            vars::VR_P_IN,
            vars::VR_DP,
            vars::VR_P_DISTAL,
            vars::VR_WSS_MAX,
        ];
        let mut vals = [0.0; 4];
        let t0 = Instant::now();
        for k in 0..steps {
            let qk = [q(k)];
            assert_eq!(fmi2::fmi2SetReal(c, &vars::VR_Q_IN, 1, qk.as_ptr()), 0);
            assert_eq!(fmi2::fmi2DoStep(c, k as f64 * dt, dt, 1), 0);
            assert_eq!(fmi2::fmi2GetReal(c, outs.as_ptr(), 4, vals.as_mut_ptr()), 0);
            std::hint::black_box(vals);
        }
        let wall = t0.elapsed().as_secs_f64();
        fmi2::fmi2FreeInstance(c);
        wall
    }
}

fn main() {
    let level = env("FMU_BENCH_LEVEL", 0u32);
    let steps = env("FMU_BENCH_STEPS", 100usize);
    let repeat = env("FMU_BENCH_REPEAT", 3usize);
    let dt = 5e-3;
    let (mut d, mut f) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..repeat {
        d = d.min(direct(level, steps, dt));
        f = f.min(through_fmi2(level, steps, dt));
    }
    println!(
        "level {level}, {steps} steps of {dt} s: solver {:.4} s, FMI 2 doStep {:.4} s, \
         overhead {:+.2} %",
        d,
        f,
        100.0 * (f / d - 1.0)
    );
}
