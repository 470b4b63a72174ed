//! The patient report in a real browser: a summary with two lesions (FFR 0.76, positive, and
//! 0.91, negative) and hand-made PNG pictures is written as `report.html` and opened by headless
//! Chromium from the file alone. Its screenshot must exist and not be blank (≥ 2 % non-white
//! pixels) and must show the tree picture's own colour — the embedded `data:` image decoded and
//! drawn; its DOM must name both lesions, show both FFR values and their verdicts in words.
//!
//! Skipped with a note when `chromium` is not on the PATH, unless `HEMOCOSIM_REQUIRE_CHROMIUM`
//! is set (`tools/test` sets it): then a missing browser fails the test.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use hemocosim::patient::outcome::{LesionOutcome, PatientSettings, PatientSummary};
use hemocosim::patient::report::report_html;

use crate::common;

/// The colour only the tree picture has, looked for in the screenshot.
const TREE_COLOUR: [u8; 3] = [200, 30, 140];

/// The browser gets this long per run before it is killed.
const BROWSER_TIMEOUT: Duration = Duration::from_secs(60);

/// `chromium` on the PATH; `None` with a note (or a panic when it is required) if absent.
fn chromium() -> Option<PathBuf> {
    let found = std::env::var_os("PATH").and_then(|path| {
        std::env::split_paths(&path)
            .map(|d| d.join("chromium"))
            .find(|p| p.is_file())
    });
    if found.is_none() {
        assert!(
            std::env::var_os("HEMOCOSIM_REQUIRE_CHROMIUM").is_none(),
            "HEMOCOSIM_REQUIRE_CHROMIUM is set but `chromium` is not on the PATH (apt-get install chromium)"
        );
        eprintln!("chromium not on the PATH: skipping the report's browser test");
    }
    found
}

/// Runs headless Chromium with `args` on `url`, stdout to `dir/<name>.out`, killed after
/// [`BROWSER_TIMEOUT`]; its stdout, after checking it exited well.
fn run_chromium(exe: &Path, dir: &Path, name: &str, args: &[String], url: &str) -> String {
    let (out, err) = (
        dir.join(format!("{name}.out")),
        dir.join(format!("{name}.err")),
    );
    let started = Instant::now();
    let mut child = Command::new(exe)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
        ])
        .args(["--disable-dev-shm-usage", "--hide-scrollbars"])
        .arg(format!(
            "--user-data-dir={}",
            dir.join(format!("{name}-profile")).display()
        ))
        .args(args)
        .arg(url)
        .stdin(Stdio::null())
        .stdout(File::create(&out).unwrap())
        .stderr(File::create(&err).unwrap())
        .spawn()
        .expect("start chromium");
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if started.elapsed() > BROWSER_TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "chromium ({name}) still running after {BROWSER_TIMEOUT:?}, killed; stderr:\n{}",
                std::fs::read_to_string(&err).unwrap_or_default()
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    eprintln!("chromium {name}: {:.2} s", started.elapsed().as_secs_f64());
    assert!(
        status.success(),
        "chromium ({name}) failed: {status}; stderr:\n{}",
        std::fs::read_to_string(&err).unwrap_or_default()
    );
    std::fs::read_to_string(&out).unwrap()
}

/// A `w`×`h` RGB PNG, white, with the filled rectangles `(x0, y0, x1, y1, colour)`.
fn png(w: u32, h: u32, rects: &[(u32, u32, u32, u32, [u8; 3])]) -> Vec<u8> {
    let mut data = vec![255u8; (3 * w * h) as usize];
    for &(x0, y0, x1, y1, c) in rects {
        for y in y0..y1.min(h) {
            for x in x0..x1.min(w) {
                let i = (3 * (y * w + x)) as usize;
                data[i..i + 3].copy_from_slice(&c);
            }
        }
    }
    let mut bytes = Vec::new();
    let mut e = png::Encoder::new(&mut bytes, w, h);
    e.set_color(png::ColorType::Rgb);
    e.set_depth(png::BitDepth::Eight);
    e.write_header().unwrap().write_image_data(&data).unwrap();
    bytes
}

/// The decoded screenshot: width, height, RGB pixels.
fn read_rgb(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let mut reader = png::Decoder::new(File::open(path).unwrap())
        .read_info()
        .unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.bit_depth, png::BitDepth::Eight, "{info:?}");
    let n = info.color_type.samples();
    assert!(n >= 3, "{info:?}");
    let pixels = buf[..info.buffer_size()]
        .chunks(n)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    (info.width, info.height, pixels)
}

fn lesion(id: &str, branch: u32, ffr: f64, ifr: f64, ds: f64) -> LesionOutcome {
    LesionOutcome {
        id: id.to_owned(),
        branch,
        vessel: format!("branch_{branch}"),
        start_mm: 15.0,
        end_mm: 25.0,
        mld_position_mm: 20.0,
        mld_mm: 3.2 * (1.0 - ds),
        reference_diameter_mm: 3.2,
        ds,
        area_stenosis: 1.0 - (1.0 - ds) * (1.0 - ds),
        length_mm: 10.0,
        span_mm: [5.0, 35.0],
        p_d_distance_mm: 20.0,
        ffr: Some(ffr),
        ifr: Some(ifr),
        pd_pa_rest: Some(ifr + 0.02),
        dp_rest_mmhg: Some(90.0 * (1.0 - ifr)),
        dp_hyperaemia_mmhg: Some(85.0 * (1.0 - ffr)),
        pa_hyperaemia_mmhg: Some(85.0),
        pd_hyperaemia_mmhg: Some(85.0 * ffr),
        error: None,
    }
}

#[test]
fn the_report_renders_in_a_browser() {
    let Some(exe) = chromium() else {
        return;
    };
    let dir = common::tmp_dir("report");
    let summary = PatientSummary {
        input: "patient_07/centerlines.vtp".to_owned(),
        format: "vtp".to_owned(),
        branches: 5,
        lesions: vec![
            lesion("L1", 2, 0.76, 0.86, 0.499),
            lesion("L2", 4, 0.91, 0.95, 0.32),
        ],
        settings: PatientSettings {
            hyperaemia_factor: 4.0,
            rheology: "carreau".to_owned(),
            mesh: "graded 1".to_owned(),
            cycles: 3,
            warmup_cycles: 2,
            p_d_distance_mm: 20.0,
        },
        ffr_cutoff: 0.80,
        ifr_cutoff: 0.89,
        wall_s: 318.4,
    };
    // a tree: a trunk and two branches; pressure traces: two bands
    let tree = png(
        600,
        300,
        &[
            (40, 140, 300, 160, TREE_COLOUR),
            (300, 60, 560, 80, TREE_COLOUR),
            (300, 220, 560, 240, TREE_COLOUR),
            (290, 60, 310, 240, TREE_COLOUR),
        ],
    );
    let pressure = |c: [u8; 3]| png(600, 200, &[(20, 40, 580, 50, c), (20, 120, 580, 130, c)]);
    let pictures = vec![
        ("L1".to_owned(), pressure([20, 90, 160])),
        ("L2".to_owned(), pressure([20, 140, 60])),
    ];
    let html = report_html(&summary, &tree, &pictures);
    let page = dir.join("report.html");
    std::fs::write(&page, &html).unwrap();
    let url = format!("file://{}", page.display());

    let shot = dir.join("screenshot.png");
    let size = "--window-size=1200,1600".to_owned();
    run_chromium(
        &exe,
        &dir,
        "screenshot",
        &[format!("--screenshot={}", shot.display()), size],
        &url,
    );
    assert!(shot.is_file(), "no screenshot at {}", shot.display());
    let (w, h, pixels) = read_rgb(&shot);
    let non_white = pixels.iter().filter(|p| p.iter().any(|&c| c < 245)).count();
    let fraction = non_white as f64 / pixels.len() as f64;
    let near = |p: &[u8; 3], c: [u8; 3]| p.iter().zip(c).all(|(&a, b)| a.abs_diff(b) <= 8);
    let tree_pixels = pixels.iter().filter(|p| near(p, TREE_COLOUR)).count();
    let mut colours: Vec<[u8; 3]> = pixels.clone();
    colours.sort_unstable();
    colours.dedup();
    eprintln!(
        "screenshot {w}×{h}: {:.1} % non-white, {} colours, {tree_pixels} pixels of the tree's colour ({})",
        100.0 * fraction,
        colours.len(),
        shot.display()
    );
    assert!(fraction >= 0.02, "blank screenshot: {fraction}");
    assert!(colours.len() >= 16, "{} colours", colours.len());
    // the tree picture's four bars cover some 17 000 pixels at 1:1
    assert!(tree_pixels > 1000, "the tree picture is not drawn");

    let dom = run_chromium(&exe, &dir, "dom", &["--dump-dom".to_owned()], &url);
    for want in [
        "L1 on branch 2",
        "L2 on branch 4",
        "FFR 0.76 ≤ 0.80 — functionally significant",
        "FFR 0.91 &gt; 0.80 — not functionally significant",
        "centerlines.vtp",
        "data:image/png;base64,",
    ] {
        assert!(dom.contains(want), "the DOM lacks {want:?}:\n{dom:.2000}");
    }
    assert!(
        dom.contains(">0.76<") && dom.contains(">0.91<"),
        "{dom:.2000}"
    );
}
