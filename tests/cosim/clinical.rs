//! The clinical run: `hemocosim run` at rest and in hyperaemia, its `summary.json` and
//! `waveforms.png`.

use crate::common::cosim::*;
use crate::common::{read_json, tmp_dir};
use hemocosim::cosim::{Summary, Waveform};
use std::path::Path;
use std::time::Duration;

fn run(dir: &Path, extra: &[&str]) -> std::process::Output {
    let mut s = fast_scenario();
    s.transport.kind = hemocosim::cosim::TransportKind::InProcess;
    let scenario = write_scenario(dir, &s);
    let mut args = vec![
        "run",
        scenario.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = wait_with_timeout(spawn(&args), Duration::from_secs(600));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

/// The red, green and blue of the PNG's pixels, and its size.
fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap();
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// `hemocosim run` (the fast scenario, in-process) runs both states at once into DIR/rest and
/// DIR/hyperaemia, each with its recording, summary and last-beat waveform. DIR/summary.json
/// takes FFR from the hyperaemic run and iFR and the resting Pd/Pa from the resting one (the
/// same bits as their own summaries), grades each against its cut-off, and gives CFR as the
/// ratio of the mean lesion flows — checked against the trapezoidal mean recomputed here from
/// each `waveform.csv` (9 digits: to 1e-7). The hyperaemic state lowers Pd/Pa and raises the
/// flow. `waveforms.png` has its size and its curves (blue P_d and green flow pixels in both
/// columns). `--state hyperaemia` alone gives the two-state run's hyperaemic numbers bit for
/// bit (same inputs; its 2D side assembles on another number of threads, which changes no
/// bit), into DIR itself. A run id too long for the state suffix is refused naming `--run-id`.
#[test]
fn the_clinical_run_reports_ffr_ifr_and_cfr() {
    let dir = tmp_dir("clinical-both");
    let out = run(&dir, &[]);
    let text = String::from_utf8_lossy(&out.stdout);
    eprintln!("{text}");
    assert!(
        text.contains("FFR (hyperaemia ×4)") && text.contains("iFR (rest)"),
        "{text}"
    );
    let rest = Summary::read(&dir.join("rest/summary.json")).unwrap();
    let hyp = Summary::read(&dir.join("hyperaemia/summary.json")).unwrap();
    assert!(rest.physiological_state.starts_with("rest"));
    assert!(hyp.physiological_state.starts_with("hyperaemia"));
    for state in ["rest", "hyperaemia"] {
        assert!(dir.join(state).join("run.mcap").is_file(), "{state}");
    }
    let j = read_json(dir.join("summary.json"));
    let ffr = &j["ffr"];
    assert_eq!(ffr["value"].as_f64().unwrap().to_bits(), hyp.ffr.to_bits());
    assert_eq!(ffr["cutoff"].as_f64(), Some(0.80));
    assert_eq!(ffr["significant"].as_bool(), Some(hyp.ffr <= 0.80));
    let ifr = &j["ifr"];
    assert_eq!(
        ifr["value"].as_f64().unwrap().to_bits(),
        rest.ifr.unwrap().to_bits()
    );
    assert_eq!(ifr["cutoff"].as_f64(), Some(0.89));
    assert_eq!(
        j["resting_pd_pa"].as_f64().unwrap().to_bits(),
        rest.ffr.to_bits()
    );
    assert_eq!(j["hyperaemia_factor"].as_f64(), Some(4.0));
    let q = |state: &str| {
        Waveform::read_csv(&dir.join(state).join("waveform.csv"))
            .unwrap()
            .q_mean_m3_s()
    };
    let cfr = j["cfr"].as_f64().unwrap();
    assert!(
        (cfr / (q("hyperaemia") / q("rest")) - 1.0).abs() < 1e-7,
        "{cfr}"
    );
    assert!(
        cfr > 1.5 && hyp.ffr < rest.ffr - 0.03,
        "{cfr} {} {}",
        hyp.ffr,
        rest.ffr
    );
    let l = &j["lesion"];
    assert!((l["area_stenosis"].as_f64().unwrap() - 0.7).abs() < 1e-12);
    let ds = l["diameter_stenosis"].as_f64().unwrap();
    assert!((ds - (1.0 - 0.3f64.sqrt())).abs() < 1e-12, "{ds}");

    let (w, h, rgb) = decode(&dir.join("waveforms.png"));
    assert_eq!((w, h), (1920, 1240));
    let count = |x0: u32, x1: u32, hit: &dyn Fn(&[u8]) -> bool| {
        (0..h)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|(x, y)| hit(&rgb[4 * (*y * w + *x) as usize..][..4]))
            .count()
    };
    let blue = |p: &[u8]| p[2] > 150 && p[0] < 40 && p[1] < 140;
    let green = |p: &[u8]| p[1] > 130 && p[0] < 40 && p[2] < 140;
    for (x0, x1) in [(0, w / 2), (w / 2, w)] {
        assert!(
            count(x0, x1, &blue) > 500,
            "P_d curve in columns {x0}..{x1}"
        );
        assert!(
            count(x0, x1, &green) > 500,
            "flow curve in columns {x0}..{x1}"
        );
    }

    let one = tmp_dir("clinical-hyperaemia");
    run(&one, &["--state", "hyperaemia"]);
    let alone = Summary::read(&one.join("summary.json")).unwrap();
    assert_eq!(alone.ffr.to_bits(), hyp.ffr.to_bits());
    assert_eq!(alone.dp_mean_pa.to_bits(), hyp.dp_mean_pa.to_bits());
    assert!(one.join("run.mcap").is_file() && one.join("waveforms.png").is_file());

    // 31 characters: a valid id alone, one too many with the state suffix `-r`
    let id = "abcdefghijklmnopqrstuvwxyz01234";
    assert_eq!(id.len(), 31);
    let bad = tmp_dir("clinical-bad");
    let o = wait_with_timeout(
        spawn(&["run", "--run-id", id, "--out", bad.to_str().unwrap()]),
        Duration::from_secs(60),
    );
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("--run-id"), "{e}");
}
