//! The lumped heart as the inlet of the 1D arterial network (`hemocosim::heart::HeartInlet`,
//! `hemocosim net1d --inlet heart`): physiological pressures and output on arterial61, mass
//! balance across the interface, the interface gap of the iterated and of the explicit
//! coupling, and the CLI's keys and errors.

use crate::common::{hemocosim, read_json, tmp_dir};
use hemocosim::heart::{
    run_heart_driven, CouplingParams, HeartDrivenConfig, HeartDrivenReport, HeartInlet, HeartParams,
};
use hemocosim::network1d::{builtin, SchemeKind, Simulation, SolverOptions};
use hemocosim::units::MMHG_PA;

/// Beats run. Measured (arterial61, Δx = 4 mm): systolic/diastolic 128.63/78.71 mmHg in beat
/// 1, 126.52/78.66 in beat 2, 126.505/78.611 from beat 3 on (changes < 0.001 mmHg).
const BEATS: usize = 5;

fn print_beats(r: &HeartDrivenReport) {
    for b in &r.beats {
        eprintln!(
            "beat: {:.3}/{:.3} mmHg, SV {:.4} mL, 1D inlet {:.4} mL, gap {:.2e} Pa, {} solves",
            b.indices.p_sys / MMHG_PA,
            b.indices.p_dia / MMHG_PA,
            b.indices.aortic_volume * 1e6,
            b.inlet_volume * 1e6,
            b.max_gap_pa,
            b.max_iterations
        );
    }
}

fn arterial61(coupling: CouplingParams, beats: usize) -> HeartDrivenReport {
    arterial61_with(SchemeKind::Lcg, 4e-3, coupling, beats)
}

fn arterial61_with(
    scheme: SchemeKind,
    dx: f64,
    coupling: CouplingParams,
    beats: usize,
) -> HeartDrivenReport {
    let net = builtin::by_name("arterial61").unwrap();
    let opts = SolverOptions {
        scheme,
        dx: Some(dx),
        ..SolverOptions::default()
    };
    let mut sim = Simulation::new(net, &opts).unwrap();
    let mut heart = HeartInlet::new(HeartParams::default(), coupling).unwrap();
    let cfg = HeartDrivenConfig {
        max_beats: beats,
        tolerance: None,
        samples_per_beat: 100,
        probes: vec![],
    };
    run_heart_driven(&mut sim, &mut heart, &cfg, |_, _| {}).unwrap()
}

/// Heart-driven arterial61 (Δx = 4 mm, LCG, default heart, 5 beats) reaches a normal resting
/// adult: aortic-root pressure 100–140 / 60–90 mmHg (the ESC/ESH 2018 guideline's optimal to
/// high-normal band, < 140/90, widened below to 100/60 as the usual normal lower bound),
/// stroke volume 50–100 mL and cardiac output 4–8 L/min (Guyton & Hall, Textbook of Medical
/// Physiology, ch. 9 and 20), ejection fraction 0.5–0.75 (Lang et al. 2015, J Am Soc
/// Echocardiogr 28:1). Also: the last two beats differ by < 2 mmHg (near periodic), and
/// CO = SV × HR by definition. Measured: 126.5/78.6 mmHg, SV 69.26 mL, CO 5.19 L/min, EF 0.60
/// (the standalone heart against its Windkessel: 121.0/79.2 mmHg, 69.4 mL).
#[test]
fn heart_driven_arterial61_is_physiological() {
    let r = arterial61(CouplingParams::default(), BEATS);
    let s = r.summary;
    print_beats(&r);
    assert!((100.0..140.0).contains(&s.aortic_systolic_mmhg), "{s:?}");
    assert!((60.0..90.0).contains(&s.aortic_diastolic_mmhg), "{s:?}");
    assert!((50.0..100.0).contains(&s.stroke_volume_ml), "{s:?}");
    assert!((4.0..8.0).contains(&s.cardiac_output_l_min), "{s:?}");
    assert!((0.5..0.75).contains(&s.ejection_fraction), "{s:?}");
    assert!((s.cardiac_output_l_min - s.stroke_volume_ml * 75.0 / 1000.0).abs() < 1e-9);
    let n = r.beats.len();
    let (a, b) = (&r.beats[n - 2].indices, &r.beats[n - 1].indices);
    assert!((a.p_sys - b.p_sys).abs() < 2.0 * MMHG_PA, "{a:?} {b:?}");
    assert!((a.p_dia - b.p_dia).abs() < 2.0 * MMHG_PA, "{a:?} {b:?}");
}

/// Mass balance across the interface, each beat: the heart's aortic-valve outflow ∫Q_av dt
/// equals the 1D inlet volume ∫Q dt (the 1D inlet takes the heart's flow as its boundary
/// value; both sums use the same steps; measured equal to the printed 6 digits, asserted to
/// 1e-12 relative). Over the periodic
/// last beat the ventricle's own balance closes too: its volume returns to where the beat
/// started (measured 3e-9 relative, asserted < 1e-7), and ∫Q_mv dt = ∫Q_av dt up to
/// the rectangle-rule sums against the BDF2 volume balance at the steps the heart takes (the
/// inlet vessel's own stable step, which varies from one sample interval to the next; measured
/// 1.5e-4 relative at beat 4, asserted < 5e-4), and
/// EDV − ESV exceeds the stroke volume only by the regurgitation through the closed valves
/// (R_max = 1e10 Pa·s/m³: ~1 mL per beat; measured 70.18 mL against 69.26 mL).
#[test]
fn heart_outflow_equals_the_1d_inlet_volume_each_beat() {
    let r = arterial61(CouplingParams::default(), 4);
    print_beats(&r);
    for b in &r.beats {
        let rel = (b.indices.aortic_volume - b.inlet_volume).abs() / b.inlet_volume;
        assert!(rel < 1e-12, "{b:?}: {rel:e}");
    }
    let last = r.beats.last().unwrap();
    let b = last.indices;
    let (v0, v1) = last.lv_volume_start_end;
    assert!(
        (v1 - v0).abs() < 1e-7 * v0,
        "LV volume not periodic: {v0:e} -> {v1:e}"
    );
    let rel = (b.mitral_volume - b.aortic_volume).abs() / b.aortic_volume;
    assert!(rel < 5e-4, "{rel:e}");
    let swing = b.v_lv.1 - b.v_lv.0;
    assert!(
        swing > b.aortic_volume && swing < 1.03 * b.aortic_volume,
        "{b:?}"
    );
}

/// The interface equation P_heart(Q) = p_1D(Q) at the inlet: iterated (default, Newton on the
/// exact W₂ relation), the aortic pressure of the heart and the pressure the 1D solver has at
/// its inlet after the step differ by less than the tolerance (1e-6 Pa) at every step, within
/// 2 heart solves per step (measured: 2). Explicit (one solve, linearised about the previous
/// flow), the gap is the linearisation error, second order in the flow change of one step:
/// measured 0.016 Pa at most (1.2e-4 mmHg, at valve opening), asserted < 0.1 Pa; the second
/// beat's indices differ from the iterated run's by 2.2e-5 mmHg (systolic), 3e-7 mmHg
/// (diastolic) and 1.1e-6 mL (stroke volume), asserted < 1e-3 mmHg and < 1e-3 mL: the explicit
/// splitting is accurate at the 1D (CFL) time step of ~0.2 ms.
#[test]
fn iterated_coupling_closes_the_interface_and_explicit_is_close() {
    let it = arterial61(CouplingParams::default(), 2);
    print_beats(&it);
    let ex = arterial61(
        CouplingParams {
            max_iterations: 1,
            ..CouplingParams::default()
        },
        2,
    );
    print_beats(&ex);
    for b in &it.beats {
        assert!(b.max_gap_pa <= 1e-6, "{b:?}");
        assert!(b.max_iterations <= 3, "{b:?}");
    }
    for b in &ex.beats {
        assert_eq!(b.max_iterations, 1);
        assert!(b.max_gap_pa > 1e-6 && b.max_gap_pa < 0.1, "{b:?}");
    }
    let (a, b) = (&it.beats[1].indices, &ex.beats[1].indices);
    eprintln!(
        "explicit - iterated: {:.2e} / {:.2e} mmHg, {:.2e} mL",
        (b.p_sys - a.p_sys) / MMHG_PA,
        (b.p_dia - a.p_dia) / MMHG_PA,
        (b.aortic_volume - a.aortic_volume) * 1e6
    );
    assert!((a.p_sys - b.p_sys).abs() < 1e-3 * MMHG_PA, "{a:?} {b:?}");
    assert!((a.p_dia - b.p_dia).abs() < 1e-3 * MMHG_PA, "{a:?} {b:?}");
    assert!(
        (a.aortic_volume - b.aortic_volume).abs() < 1e-9,
        "{a:?} {b:?}"
    );
}

/// `hemocosim net1d ARGS…`, run to its end.
fn net1d(args: &[&str]) -> std::process::Output {
    hemocosim(["net1d"].iter().chain(args))
}

/// `hemocosim net1d arterial61 --inlet heart --heart FILE`: summary.json has the heart keys
/// (values in the ranges of `heart_driven_arterial61_is_physiological`), probes.csv the probe;
/// the file's `[heart]` table is read (a 1 s period gives 60 bpm).
#[test]
fn cli_heart_inlet_writes_the_heart_keys() {
    let dir = tmp_dir("cli");
    let heart = dir.join("heart.toml");
    std::fs::write(&heart, "[inlet]\nmax_iterations = 4\n").unwrap();
    let out_dir = dir.join("out");
    let out = net1d(&[
        "arterial61",
        "--inlet",
        "heart",
        "--heart",
        heart.to_str().unwrap(),
        "--dx-mm",
        "4",
        "--cycles",
        "2",
        "--samples",
        "20",
        "--probe",
        "ascending_aorta.inlet.p",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = read_json(out_dir.join("summary.json"));
    let get = |k: &str| {
        s[k].as_f64()
            .unwrap_or_else(|| panic!("{k} missing in {s}"))
    };
    assert!((100.0..140.0).contains(&get("aortic_systolic_mmhg")), "{s}");
    assert!((60.0..90.0).contains(&get("aortic_diastolic_mmhg")), "{s}");
    assert!((4.0..8.0).contains(&get("cardiac_output_l_min")), "{s}");
    assert!((50.0..100.0).contains(&get("stroke_volume_ml")), "{s}");
    assert_eq!(s["inlet"], "heart");
    assert_eq!(get("cycles_run"), 2.0);
    assert!(get("max_interface_gap_pa") <= 1e-6, "{s}");
    let csv = std::fs::read_to_string(out_dir.join("probes.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap(),
        "time_s,ascending_aorta.inlet.p"
    );
    assert_eq!(csv.lines().count(), 21);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Bad input: a heart field breaking its constraint is named with the constraint, an unknown
/// key is named, and `--heart` without `--inlet heart` is refused; each exits non-zero.
#[test]
fn cli_heart_inlet_rejects_bad_input() {
    let dir = tmp_dir("bad");
    let cases: [(&str, &[&str]); 3] = [
        (
            "[heart.ventricle]\ne_max = -1.0\n",
            &["heart.ventricle.e_max", "> e_min"],
        ),
        ("[inlet]\ntolerance = 1.0\n", &["tolerance"]),
        (
            "[inlet]\nmax_iterations = 0\n",
            &["inlet.max_iterations", ">= 1"],
        ),
    ];
    for (k, (text, words)) in cases.iter().enumerate() {
        let f = dir.join(format!("h{k}.toml"));
        std::fs::write(&f, text).unwrap();
        let out = net1d(&[
            "arterial61",
            "--inlet",
            "heart",
            "--heart",
            f.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{text}");
        for w in *words {
            assert!(err.contains(w), "`{w}` not in: {err}");
        }
    }
    let out = net1d(&["arterial61", "--heart", "x.toml"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--inlet heart"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The heart drives the coronary intramyocardial pressure (Kim et al. 2010: P_im = P_LV for the
/// left coronary beds), which makes the LAD flow diastolic-dominant in time with the heart's own
/// beat. On `arterial61-coronary-kim` (Δx 4 mm, default heart, 4 beats) the distal-LAD
/// diastolic-to-systolic peak velocity ratio (systole = the heart's ejection, aortic-root flow
/// above 1 % of its peak) exceeds 1 (diastolic-dominant) and stays below 3.4, the normal-LAD
/// value 2.08 ± 0.64 plus 2 SD (transthoracic Doppler, PMID 16932084, whose lower 2-SD bound
/// 0.8 is below 1). Second method: the same run with P_im held at 0 through the solver hook
/// loses the diastolic dominance (DSVR < 1), so the shape comes from the LV-driven P_im.
/// Measured: 1.17, with P_im = 0: 0.58. The scales k of
/// the outlets: 1 for the left beds (LAD, LCx; their tables peak at 120 mmHg), 25/120 for the
/// RCA (its right-ventricle-like table). Pressures stay in the ranges of
/// `heart_driven_arterial61_is_physiological`.
#[test]
fn lv_pressure_drives_the_coronary_intramyocardial_pressure() {
    use hemocosim::heart::{intramyocardial_scales, Intramyocardial};
    use hemocosim::network1d::{Probe, Quantity, Site};
    let net = builtin::by_name("arterial61-coronary-kim").unwrap();
    let id = |name: &str| {
        hemocosim::network1d::VesselId(
            net.vessels.iter().position(|v| v.name == name).unwrap() as u32
        )
    };
    let scales = intramyocardial_scales(&net);
    assert_eq!(scales.len(), 3, "{scales:?}");
    for (v, k) in &scales {
        let name = &net.vessels[v.0 as usize].name;
        let expect = if name.starts_with("rca") {
            25.0 / 120.0
        } else {
            1.0
        };
        assert!((k - expect).abs() < 1e-12, "{name}: {k}");
    }
    let (lad, root) = (id("lad_distal"), net.inlet_vessel);
    let opts = SolverOptions {
        dx: Some(4e-3),
        ..SolverOptions::default()
    };
    let probe = |vessel, site, quantity| Probe {
        vessel,
        site,
        quantity,
    };
    let cfg = HeartDrivenConfig {
        max_beats: 4,
        tolerance: None,
        samples_per_beat: 200,
        probes: vec![
            probe(lad, Site::Mid, Quantity::U),
            probe(root, Site::Inlet, Quantity::Q),
            probe(lad, Site::Mid, Quantity::Q),
        ],
    };
    // (DSVR, mean distal-LAD flow, summary) with the LV driving P_im, or with P_im held at 0
    let run = |drive: Intramyocardial| {
        let mut sim = Simulation::new(net.clone(), &opts).unwrap();
        if drive == Intramyocardial::Tables {
            sim.solver.set_intramyocardial_pressure(Some(0.0));
        }
        let coupling = CouplingParams {
            intramyocardial: drive,
            ..CouplingParams::default()
        };
        let mut heart = HeartInlet::new(HeartParams::default(), coupling).unwrap();
        let r = run_heart_driven(&mut sim, &mut heart, &cfg, |_, _| {}).unwrap();
        let (u, q_root, q_lad) = (&r.samples[0], &r.samples[1], &r.samples[2]);
        let q_peak = q_root.iter().cloned().fold(f64::MIN, f64::max);
        let (mut sys, mut dia) = (f64::MIN, f64::MIN);
        for (&v, &q) in u.iter().zip(q_root) {
            if q > 0.01 * q_peak {
                sys = sys.max(v);
            } else {
                dia = dia.max(v);
            }
        }
        let mean_q = q_lad.iter().sum::<f64>() / q_lad.len() as f64;
        (dia / sys, mean_q, r.summary)
    };
    let (dsvr, mean_q, s) = run(Intramyocardial::LeftVentricle);
    let (dsvr0, _, _) = run(Intramyocardial::Tables);
    eprintln!(
        "LV-driven P_im: DSVR {dsvr:.2} (P_im = 0: {dsvr0:.2}), mean distal-LAD flow {:.3} ml/s, \
         aortic {:.1}/{:.1} mmHg",
        mean_q * 1e6,
        s.aortic_systolic_mmhg,
        s.aortic_diastolic_mmhg
    );
    assert!(dsvr > 1.0 && dsvr <= 3.4, "DSVR {dsvr}");
    assert!(dsvr0 < 1.0, "DSVR with P_im = 0: {dsvr0}");
    assert!(mean_q > 0.0);
    assert!((100.0..140.0).contains(&s.aortic_systolic_mmhg), "{s:?}");
    assert!((60.0..90.0).contains(&s.aortic_diastolic_mmhg), "{s:?}");
}

/// The heart at the inlet of the box scheme (second method against LCG): the network is
/// stepped with the heart's trial flow and answers with its inlet pressure and dp/dQ from the
/// tree elimination, the heart steps against that, and the network steps again from the same
/// start until the two inlet pressures agree. Checked: the interface closes to the tolerance
/// (1e-6 Pa) in at most 4 heart solves per step (measured 2); the 1D inlet volume equals the
/// heart's outflow; and the third beat agrees with LCG on a 4× finer grid. Measured: the box
/// scheme (Δx = 4 mm, its 2 ms step) minus LCG at Δx = 1 mm: −0.06 mmHg systolic, +0.36 mmHg
/// diastolic, +0.13 mL stroke volume, in 1 455 steps against 24 905. (LCG at 4 mm is 1.0 / 1.8
/// mmHg below the box scheme; `net1d --inlet heart` moves the box scheme's beat by < 1e-3 mmHg
/// from 4 to 1 mm, and by 0.37 mmHg in diastole from a 2 to a 0.25 ms step.) Asserted:
/// within 0.3 / 0.6 mmHg and 0.5 %.
#[test]
fn the_box_scheme_takes_the_heart_at_its_inlet() {
    let bx = arterial61_with(SchemeKind::Box, 4e-3, CouplingParams::default(), 3);
    print_beats(&bx);
    let lcg = arterial61_with(SchemeKind::Lcg, 1e-3, CouplingParams::default(), 3);
    print_beats(&lcg);
    for b in &bx.beats {
        assert!(b.max_gap_pa <= 1e-6, "{b:?}");
        assert!(b.max_iterations <= 4, "{b:?}");
        let v = b.indices.aortic_volume;
        assert!((b.inlet_volume - v).abs() <= 1e-12 * v, "{b:?}");
    }
    let (a, b) = (&bx.beats[2].indices, &lcg.beats[2].indices);
    eprintln!(
        "box - lcg: {:.3} / {:.3} mmHg, {:.3} mL; steps {} against {}",
        (a.p_sys - b.p_sys) / MMHG_PA,
        (a.p_dia - b.p_dia) / MMHG_PA,
        (a.aortic_volume - b.aortic_volume) * 1e6,
        bx.steps,
        lcg.steps
    );
    assert!((a.p_sys - b.p_sys).abs() < 0.3 * MMHG_PA, "{a:?} {b:?}");
    assert!((a.p_dia - b.p_dia).abs() < 0.6 * MMHG_PA, "{a:?} {b:?}");
    assert!((a.aortic_volume / b.aortic_volume - 1.0).abs() < 0.005);
}
