//! Benchmark of the 2D lesion solver (`cargo bench --bench local2d`): prints dofs, symbolic and
//! numeric factorisation times, assembly time, Newton iterations and wall times for
//! 1. the steady coronary lesion (D = 3 mm, 50 % area, 2 ml/s, Carreau–Yasuda),
//! 2. the steady Varghese 75 % area case at Re 500 (the reference comparison),
//! 3. one pulsatile cycle (T = 0.8 s) of the coronary lesion, Womersley inlet,
//! 4. the steady irregular 70 % diameter lesion (Newtonian, 2 ml/s, 50 D downstream), the
//!    hardest case of the grid study.
//!
//! Environment: `LOCAL2D_LEVEL` (the uniform layout at this level; default: the graded
//! default resolution), `LOCAL2D_STEPS` (steps per cycle,
//! default 100), `LOCAL2D_THREADS` (LU threads, default 1), `LOCAL2D_ASM_THREADS` (element
//! assembly threads, default 1), `LOCAL2D_ANDERSON` (the Newton
//! Anderson depth, default the solver's; 0 = plain modified Newton), `LOCAL2D_REFACTOR`,
//! `LOCAL2D_STEP_TOL` (the refactor ratio and time-step tolerance), `LOCAL2D_SINGLE` (1 / 0:
//! pulsatile steps factorise in single / double precision), `LOCAL2D_SKIP` (comma list
//! of 1,2,3,4).

use hemocosim::stenosis2d::assembly::Physics;
use hemocosim::stenosis2d::*;
use std::path::Path;
use std::time::Instant;

fn env<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(d)
}

/// The Newton controls of `base`, overridden by `LOCAL2D_ANDERSON` (Anderson depth),
/// `LOCAL2D_REFACTOR` (refactor ratio), `LOCAL2D_STEP_TOL` (time-step tolerance) and
/// `LOCAL2D_SINGLE` (1 / 0: time steps factorise in single / double precision).
fn newton(base: NewtonParams) -> NewtonParams {
    NewtonParams {
        single_precision_steps: env("LOCAL2D_SINGLE", u32::from(base.single_precision_steps)) == 1,
        anderson_depth: env("LOCAL2D_ANDERSON", base.anderson_depth),
        refactor_ratio: env("LOCAL2D_REFACTOR", base.refactor_ratio),
        step_tol: env("LOCAL2D_STEP_TOL", base.step_tol),
        ..base
    }
}

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM")).map(|l| {
                l.split_whitespace()
                    .nth(1)
                    .unwrap_or("0")
                    .parse::<f64>()
                    .unwrap_or(0.0)
                    / 1024.0
            })
        })
        .unwrap_or(f64::NAN)
}

fn report(name: &str, model: &LesionModel, solver: &LesionSolver, stats: &str, wall: f64) {
    println!("{name}");
    println!(
        "  cells {}  dofs {}  nnz {}",
        model.mesh.cells(),
        model.dofs(),
        model.asm.pattern.nnz()
    );
    println!("  {stats}");
    println!(
        "  symbolic LU {:.3} s, assembly {:.3} s, numeric LU {:.3} s, solves {:.3} s, wall {:.2} s, peak RSS {:.0} MB",
        solver.time_symbolic, solver.time_assembly, solver.time_factor, solver.time_solve, wall, peak_rss_mb()
    );
}

/// Solves the steady `text` case (Q = 2 ml/s, P_out = 0) from scratch and reports it.
fn steady(name: &str, text: &str, par: faer::Par) {
    let case = CaseFile::parse(text)
        .unwrap()
        .validate(Path::new("."))
        .unwrap();
    let t0 = Instant::now();
    let model = case.spec.model(&case.spec.mesh).unwrap();
    let mut solver = LesionSolver::new(&model, 0.0, newton(case.spec.newton), par).unwrap();
    solver.assembly_threads = env("LOCAL2D_ASM_THREADS", 1);
    let (_, stats) = solver.solve_steady(&model, 2e-6, 0.0, 0.0).unwrap();
    let wall = t0.elapsed().as_secs_f64();
    let f = format!(
        "Newton iterations {}, factorisations {}, continuation steps {}",
        stats.iterations, stats.factorizations, stats.continuation_steps
    );
    report(name, &model, &solver, &f, wall);
    println!(
        "  per factorisation {:.3} s",
        solver.time_factor / stats.factorizations.max(1) as f64
    );
}

fn main() {
    let level: Option<u32> = std::env::var("LOCAL2D_LEVEL")
        .ok()
        .and_then(|v| v.parse().ok());
    let mesh_toml = level.map_or(String::new(), |l| format!("[mesh]\nlevel = {l}\n"));
    let mesh_spec = level.map_or(MeshSpec::default(), MeshSpec::level);
    let steps: u32 = env("LOCAL2D_STEPS", 100);
    let threads: usize = env("LOCAL2D_THREADS", 1);
    let skip: String = env("LOCAL2D_SKIP", String::new());
    let par = if threads > 1 {
        faer::Par::rayon(threads)
    } else {
        faer::Par::Seq
    };
    println!(
        "local2d benchmark: mesh {}, {threads} LU threads, {} assembly threads",
        level.map_or("graded (default)".to_string(), |l| format!(
            "uniform level {l}"
        )),
        env("LOCAL2D_ASM_THREADS", 1usize)
    );
    let coronary = format!(
        "[lesion]\nseverity = 0.5\nseverity_kind = \"area\"\n[blood]\nrheology = \"carreau-yasuda\"\n[flow]\nflow_ml_s = 2.0\n{mesh_toml}"
    );
    if !skip.contains('1') {
        steady(
            "1. steady coronary lesion, 50 % area, Carreau-Yasuda, 2 ml/s",
            &coronary,
            par,
        );
    }
    if !skip.contains('2') {
        let t0 = Instant::now();
        let v = Vessel {
            radius: 0.5,
            outlet_radius: 0.5,
            upstream: 2.0,
            lesion_length: 2.0,
            downstream: 19.0,
            severity: 0.75,
            severity_kind: SeverityKind::Area,
            shape: LesionShape::Cosine,
        };
        let mesh = Mesh::build(&v, &mesh_spec).unwrap();
        let phys = Physics {
            density: 1.0,
            rheology: Rheology::Newtonian { mu: 1.0 / 500.0 },
            backflow_beta: 1.0,
        };
        let model = LesionModel::new(v, mesh, phys, InletProfile::Parabolic, 13.0);
        let mut solver =
            LesionSolver::new(&model, 0.0, newton(NewtonParams::default()), par).unwrap();
        solver.assembly_threads = env("LOCAL2D_ASM_THREADS", 1);
        let (_, stats) = solver
            .solve_steady(&model, std::f64::consts::PI * 0.25, 0.0, 0.0)
            .unwrap();
        let wall = t0.elapsed().as_secs_f64();
        let f = format!(
            "Newton iterations {}, factorisations {}, continuation steps {}",
            stats.iterations, stats.factorizations, stats.continuation_steps
        );
        report(
            "2. steady Varghese 75 % area, Re 500",
            &model,
            &solver,
            &f,
            wall,
        );
    }
    if !skip.contains('3') {
        let dir = std::env::temp_dir().join(format!("local2d-bench-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut csv = String::from("t,q,p\n");
        for k in 0..=64 {
            let t = 0.8 * k as f64 / 64.0;
            let w = 2.0 * std::f64::consts::PI * t / 0.8;
            csv.push_str(&format!(
                "{t},{},{}\n",
                1.5e-6 * (1.0 + 0.5 * w.sin() + 0.2 * (2.0 * w).cos()),
                12000.0
            ));
        }
        std::fs::write(dir.join("wave.csv"), csv).unwrap();
        let text = format!(
            "[lesion]\nseverity = 0.5\nseverity_kind = \"area\"\n[blood]\nrheology = \"carreau-yasuda\"\n[flow]\nmode = \"waveform\"\nwaveform_csv = \"wave.csv\"\ninlet_profile = \"womersley\"\ncycles = 1\nsteps_per_cycle = {steps}\n{mesh_toml}"
        );
        let case = CaseFile::parse(&text).unwrap().validate(&dir).unwrap();
        let model = case.spec.model(&case.spec.mesh).unwrap();
        let mut solver =
            LesionSolver::new(&model, 0.8 / steps as f64, newton(case.spec.newton), par).unwrap();
        solver.assembly_threads = env("LOCAL2D_ASM_THREADS", 1);
        let (mut state, s0) = solver
            .solve_steady(&model, 1.5e-6 * 1.2, 12000.0, 0.0)
            .unwrap();
        let t0 = Instant::now();
        let (mut it, mut fac) = (0u64, 0u64);
        let mut per_step = [0u32; 26];
        let (mut dp_sum, mut dp_peak) = (0.0f64, f64::NEG_INFINITY);
        let wave = case.spec.flow.clone();
        for k in 1..=steps {
            let t = k as f64 * 0.8 / steps as f64;
            let (q, p) = match &wave {
                Flow::Waveform(w) => w.at(t),
                _ => unreachable!(),
            };
            let rep = solver.step(&model, &mut state, q, p).unwrap();
            it += rep.stats.iterations as u64;
            per_step[(rep.stats.iterations as usize).min(25)] += 1;
            dp_sum += rep.outputs.dp;
            dp_peak = dp_peak.max(rep.outputs.dp);
            fac += rep.stats.factorizations as u64;
        }
        let wall = t0.elapsed().as_secs_f64();
        let f = format!(
            "initial steady: {} iterations; cycle: {steps} BDF2 steps, Newton iterations {it} ({:.2}/step), factorisations {fac}",
            s0.iterations,
            it as f64 / steps as f64
        );
        report(
            "3. one pulsatile cycle (T = 0.8 s), coronary lesion, Womersley inlet",
            &model,
            &solver,
            &f,
            wall,
        );
        let hist: Vec<String> = per_step
            .iter()
            .enumerate()
            .filter(|(_, &c)| c > 0)
            .map(|(k, c)| format!("{k}: {c}"))
            .collect();
        println!("  steps by Newton iterations: {}", hist.join(", "));
        println!(
            "  mean ΔP {:.9e} Pa, peak ΔP {:.9e} Pa",
            dp_sum / steps as f64,
            dp_peak
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
    if !skip.contains('4') {
        steady(
            "4. steady irregular 70 % diameter, Newtonian, 2 ml/s, 50 D downstream",
            &format!(
                "[vessel]\ndownstream_d = 50.0\n[lesion]\nseverity = 0.7\nseverity_kind = \"diameter\"\nshape = \"irregular\"\n[flow]\nflow_ml_s = 2.0\n{mesh_toml}"
            ),
            par,
        );
    }
}
