//! A lesion given by a vessel's radius table (a patient tree's branch) and its `[lesion]
//! span_mm`, coupled two-way: the same lesion written as a cosine stenosis gives the same
//! answer (an independent second description of one geometry), and the span is checked.

use crate::common::cosim::*;
use crate::common::tmp_dir;
use hemocosim::cosim::{run_in_process, Net1dOptions, Scenario};
use hemocosim::msgs::RunId;
use hemocosim::network1d::builtin;
use hemocosim::network1d::vessel::RadiusTable;
use hemocosim::severity::SeverityKind;

/// `arterial61-coronary-wk` with an untapered proximal LAD (r = 1.7165 mm, 15 mm) and a 50 %
/// diameter cosine stenosis, 10 mm long at its centre; `as_table`: the stenosis replaced by
/// the radius table of the same lumen sampled every 0.05 mm. Written as a network file in `dir`.
fn network_file(dir: &std::path::Path, as_table: bool) -> std::path::PathBuf {
    let mut spec = builtin::by_name("arterial61-coronary-wk")
        .unwrap()
        .into_spec();
    let lad = spec
        .vessels
        .iter_mut()
        .find(|v| v.name == "lad_proximal")
        .unwrap();
    lad.radius_in = 1.7165e-3;
    lad.radius_out = Some(1.7165e-3);
    let st = lad.stenosis.as_mut().unwrap();
    st.severity = 0.5;
    st.kind = SeverityKind::Diameter;
    if as_table {
        let n = 300;
        let x: Vec<f64> = (0..=n).map(|k| lad.length * k as f64 / n as f64).collect();
        let r: Vec<f64> = x.iter().map(|&x| lad.reference_radius(x)).collect();
        lad.radius_table = Some(RadiusTable { x, r });
        lad.stenosis = None;
    }
    let path = dir.join(if as_table {
        "table.toml"
    } else {
        "cosine.toml"
    });
    std::fs::write(&path, toml::to_string(&spec).unwrap()).unwrap();
    path
}

fn scenario(net: &std::path::Path) -> Scenario {
    let mut s = fast_scenario();
    s.network.name = net.display().to_string();
    s.network.hyperaemia_factor = Some(4.0);
    s.lesion.rheology = "newtonian".into();
    s
}

/// Hyperaemic FFR and mean ΔP of the table lesion (span 2.5–12.5 mm, the cosine's extent)
/// equal the cosine stenosis' within 2e-4 and 0.2 % (the 2D walls differ only by the table's
/// linear interpolation; the 1D pieces and meshes are the same). Measured: FFR 0.87472 and
/// 0.87473, ΔP 11.208 and 11.207 mmHg.
#[test]
fn a_radius_table_lesion_matches_the_same_cosine_lesion() {
    let dir = tmp_dir("table");
    let mut cos = scenario(&network_file(&dir, false));
    cos.lesion.severity = 0.5;
    cos.lesion.severity_kind = Some(SeverityKind::Diameter);
    let mut tab = scenario(&network_file(&dir, true));
    tab.lesion.span_mm = Some([2.5, 12.5]);
    let run = |s: &Scenario, tag: &str| {
        s.validate().unwrap();
        let id = RunId::new(&run_id(tag)).unwrap();
        run_in_process(s, id, &Net1dOptions::new(dir.join(tag)))
            .unwrap()
            .0
    };
    let a = run(&cos, "cosine");
    let b = run(&tab, "table");
    eprintln!(
        "cosine: FFR {:.5}, dP {:.4} mmHg, R {:.4} mm; table: FFR {:.5}, dP {:.4} mmHg, R {:.4} mm",
        a.ffr,
        a.dp_mean_pa / 133.322,
        a.lesion_radius_m * 1e3,
        b.ffr,
        b.dp_mean_pa / 133.322,
        b.lesion_radius_m * 1e3
    );
    assert!((a.lesion_length_m - b.lesion_length_m).abs() < 1e-12);
    assert!((a.ffr - b.ffr).abs() < 2e-4, "{} vs {}", a.ffr, b.ffr);
    assert!((a.dp_mean_pa - b.dp_mean_pa).abs() < 2e-3 * a.dp_mean_pa);
}

/// A radius-table vessel without a span, a span outside the vessel, and a span given with a
/// severity or for a cosine stenosis are each refused, naming the field.
#[test]
fn a_table_lesion_needs_a_valid_span() {
    let dir = tmp_dir("span");
    let table = network_file(&dir, true);
    let cosine = network_file(&dir, false);
    let err = |s: &Scenario| match s.validate() {
        Err(e) => e.to_string(),
        Ok(()) => hemocosim::cosim::setup::coupled_network(s)
            .unwrap_err()
            .to_string(),
    };
    let s = scenario(&table);
    assert!(
        err(&s).contains("lesion.span_mm") && err(&s).contains("radius table"),
        "{}",
        err(&s)
    );
    let mut s = scenario(&table);
    s.lesion.span_mm = Some([2.5, 15.0]);
    assert!(
        err(&s).contains("must end inside the vessel"),
        "{}",
        err(&s)
    );
    let mut s = scenario(&table);
    s.lesion.span_mm = Some([2.5, 12.5]);
    s.lesion.severity = 0.5;
    s.lesion.severity_kind = Some(SeverityKind::Diameter);
    assert!(err(&s).contains("lesion.severity"), "{}", err(&s));
    let mut s = scenario(&cosine);
    s.lesion.span_mm = Some([2.5, 12.5]);
    assert!(
        err(&s).contains("span is for a radius table"),
        "{}",
        err(&s)
    );
}
