//! Input validation: every bad input gives one clear error naming the vessel and the field.

use hemocosim::network1d::io::{parse_toml, LoadError};
use hemocosim::network1d::network::NetworkError;

const GOOD: &str = r#"
name = "t"
[inlet]
kind = "flow_file"
file = "q.dat"
[[vessel]]
name = "parent"
from = 1
to = 2
length = 0.1
radius_in = 5e-3
wall_thickness = 5e-4
young_modulus = 4e5
[[vessel]]
name = "d1"
from = 2
to = 3
length = 0.1
radius_in = 3e-3
wall_thickness = 3e-4
young_modulus = 4e5
outlet = { kind = "resistance", r = 1e9 }
[[vessel]]
name = "d2"
from = 2
to = 4
length = 0.1
radius_in = 3e-3
wall_thickness = 3e-4
young_modulus = 4e5
outlet = { kind = "windkessel3", r1 = 1e8, r2 = 1e9, c = 1e-10 }
"#;

const FLOW: &str = "0 0\n0.5 1e-5\n1.0 0\n";

fn load(text: &str) -> Result<hemocosim::network1d::Network, LoadError> {
    parse_toml(text, |_| Ok(FLOW.to_string()))
}

fn err(text: &str) -> String {
    let e = load(text).expect_err("must be rejected");
    e.to_string()
}

/// The reference network loads (so each failure below is due to its one change).
#[test]
fn good_network_loads() {
    let net = load(GOOD).unwrap();
    assert_eq!(net.vessels.len(), 3);
    assert_eq!(net.junction_count(), 1);
}

/// Zero or negative radius and length, E ≤ 0: the error names vessel and field.
#[test]
fn bad_numbers_name_vessel_and_field() {
    let m = err(&GOOD.replacen("radius_in = 3e-3", "radius_in = 0.0", 1));
    assert!(m.contains("`d1`") && m.contains("radius_in"), "{m}");
    let m = err(&GOOD.replacen("length = 0.1", "length = -0.1", 1));
    assert!(m.contains("`parent`") && m.contains("length"), "{m}");
    let m = err(&GOOD.replacen(
        "young_modulus = 4e5\noutlet = { kind = \"windkessel3\"",
        "young_modulus = 0.0\noutlet = { kind = \"windkessel3\"",
        1,
    ));
    assert!(m.contains("`d2`") && m.contains("young_modulus"), "{m}");
    let m = err(&GOOD.replacen("r2 = 1e9", "r2 = -1.0", 1));
    assert!(m.contains("`d2`") && m.contains("outlet.r2"), "{m}");
}

/// The wall as a stiffness fit instead of E and h: it loads, gives β = (4/3) G / √A0 with
/// G = k1 e^(k2 r0) + k3, and is refused beside `young_modulus`, without it when E is missing,
/// and where the fit is not positive.
#[test]
fn stiffness_fit_replaces_young_modulus() {
    let fit = "wall_thickness = 3e-4\nyoung_modulus = 4e5\noutlet = { kind = \"resistance\"";
    let with = |s: &str| GOOD.replacen(fit, &format!("{s}\noutlet = {{ kind = \"resistance\""), 1);
    let net = load(&with("stiffness = { k1 = 2e6, k2 = -100.0, k3 = 8e4 }")).unwrap();
    let d1 = &net.vessels[1];
    let (a0, beta) = d1.wall(0.0);
    let g = 2e6 * (-100.0f64 * 3e-3).exp() + 8e4;
    assert!((beta * a0.sqrt() / (4.0 / 3.0 * g) - 1.0).abs() < 1e-12);
    let m = err(&with("young_modulus = 4e5\nstiffness = { k1 = 2e6 }"));
    assert!(m.contains("`d1`") && m.contains("stiffness"), "{m}");
    let m = err(&with("wall_thickness = 3e-4"));
    assert!(m.contains("`d1`") && m.contains("young_modulus"), "{m}");
    let m = err(&with("stiffness = { k1 = -2e6, k3 = 1e5 }"));
    assert!(m.contains("`d1`") && m.contains("must be > 0"), "{m}");
    // a fit positive at the ends (r0 = 3 mm) but not at a narrow knot of a radius table
    // (0.05 mm, below the fit's zero at ln(1.2)/2000 m = 0.09 mm)
    let m = err(&with(
        "radius_table = { x = [0.0, 0.05, 0.1], r = [3e-3, 5e-5, 3e-3] }\nstiffness = { k1 = 1e5, k2 = 2000.0, k3 = -1.2e5 }",
    ));
    assert!(
        m.contains("`d1`") && m.contains("stiffness") && m.contains("r0 = 0.00005"),
        "{m}"
    );
    load(&with(
        "radius_table = { x = [0.0, 0.05, 0.1], r = [3e-3, 5e-4, 3e-3] }\nstiffness = { k1 = 1e5, k2 = 2000.0, k3 = -1.2e5 }",
    ))
    .unwrap();
}

/// A radius profile instead of the taper: it loads and is interpolated, and is refused where it
/// does not span the vessel, does not increase, or its ends are not radius_in and radius_out.
#[test]
fn radius_table_replaces_the_taper() {
    let plain = "radius_in = 3e-3\nwall_thickness = 3e-4\nyoung_modulus = 4e5\noutlet = { kind = \"resistance\"";
    let with = |t: &str| {
        GOOD.replacen(
            plain,
            &format!("radius_in = 3e-3\nradius_out = 2e-3\nradius_table = {t}\nwall_thickness = 3e-4\nyoung_modulus = 4e5\noutlet = {{ kind = \"resistance\""),
            1,
        )
    };
    let net = load(&with("{ x = [0.0, 0.05, 0.1], r = [3e-3, 1e-3, 2e-3] }")).unwrap();
    let d1 = &net.vessels[1];
    assert!((d1.reference_radius(0.025) - 2e-3).abs() < 1e-15);
    assert!((d1.reference_radius(0.075) - 1.5e-3).abs() < 1e-15);
    for (t, what) in [
        (
            "{ x = [0.01, 0.1], r = [3e-3, 2e-3] }",
            "must run from x = 0",
        ),
        (
            "{ x = [0.0, 0.05], r = [3e-3, 2e-3] }",
            "must run from x = 0",
        ),
        (
            "{ x = [0.0, 0.06, 0.05, 0.1], r = [3e-3, 1e-3, 1e-3, 2e-3] }",
            "positions must increase",
        ),
        (
            "{ x = [0.0, 0.1], r = [3e-3, 2.5e-3] }",
            "must be radius_in and radius_out",
        ),
        (
            "{ x = [0.0, 0.05, 0.1], r = [3e-3, -1e-3, 2e-3] }",
            "radii must be > 0",
        ),
    ] {
        let m = err(&with(t));
        assert!(
            m.contains("`d1`") && m.contains("radius_table") && m.contains(what),
            "{m}"
        );
    }
}

/// A terminal vessel without an outlet condition.
#[test]
fn missing_outlet_is_an_error() {
    let text = GOOD.replacen("outlet = { kind = \"resistance\", r = 1e9 }\n", "", 1);
    let e = load(&text).unwrap_err();
    assert!(
        matches!(e, LoadError::Network(NetworkError::MissingOutlet { ref vessel, node: 3 }) if vessel == "d1"),
        "{e}"
    );
}

/// A vessel not connected to the rest (a second root) and a directed cycle.
#[test]
fn disconnected_and_cyclic_graphs_are_errors() {
    let text = GOOD.replacen("from = 2\nto = 4", "from = 7\nto = 4", 1);
    let e = load(&text).unwrap_err();
    assert!(
        matches!(
            e,
            LoadError::Network(NetworkError::InletCount { count: 2, .. })
        ),
        "{e}"
    );
    // d2 loops back from node 2 to node 1 … and an island 5 → 6 → 5 not reachable
    let cyc = GOOD.to_string()
        + r#"
[[vessel]]
name = "loop_a"
from = 5
to = 6
length = 0.1
radius_in = 3e-3
young_modulus = 4e5
[[vessel]]
name = "loop_b"
from = 6
to = 5
length = 0.1
radius_in = 3e-3
young_modulus = 4e5
"#;
    let e = load(&cyc).unwrap_err();
    assert!(
        matches!(e, LoadError::Network(NetworkError::Disconnected { ref vessel }) if vessel == "loop_a"),
        "{e}"
    );
    let cyc2 = GOOD
        .replacen("from = 2\nto = 4", "from = 2\nto = 5", 1)
        .replacen(
            "outlet = { kind = \"windkessel3\", r1 = 1e8, r2 = 1e9, c = 1e-10 }\n",
            "",
            1,
        )
        + r#"
[[vessel]]
name = "back"
from = 5
to = 2
length = 0.1
radius_in = 3e-3
young_modulus = 4e5
"#;
    let e = load(&cyc2).unwrap_err();
    assert!(
        matches!(e, LoadError::Network(NetworkError::Cycle { .. })),
        "{e}"
    );
}

/// Unknown keys are errors, at top level, in a vessel and in an outlet.
#[test]
fn unknown_keys_are_errors() {
    for text in [
        GOOD.replacen("name = \"t\"", "name = \"t\"\nfoo = 1", 1),
        GOOD.replacen("young_modulus = 4e5", "young_modulus = 4e5\nyoungs = 3", 1),
        GOOD.replacen("r = 1e9", "r = 1e9, rr = 2", 1),
    ] {
        let m = err(&text);
        assert!(m.contains("unknown field"), "{m}");
    }
}

/// NaN in a waveform file names the line.
#[test]
fn nan_in_waveform_file_is_an_error() {
    let e = parse_toml(GOOD, |_| Ok("0 0\n0.5 nan\n1 0\n".into())).unwrap_err();
    let m = e.to_string();
    assert!(m.contains("q.dat") && m.contains("line 2"), "{m}");
}

/// A stenosis with a missing severity kind does not parse (the kind is required), and one outside
/// the vessel is rejected.
#[test]
fn stenosis_kind_is_required_and_must_fit() {
    let s = GOOD.replacen("young_modulus = 4e5\n[[vessel]]\nname = \"d1\"", "young_modulus = 4e5\nstenosis = { centre = 0.05, length = 0.02, severity = 0.5 }\n[[vessel]]\nname = \"d1\"", 1);
    assert!(err(&s).contains("kind"));
    let s = GOOD.replacen("young_modulus = 4e5\n[[vessel]]\nname = \"d1\"", "young_modulus = 4e5\nstenosis = { centre = 0.095, length = 0.02, severity = 0.5, kind = \"area\" }\n[[vessel]]\nname = \"d1\"", 1);
    let m = err(&s);
    assert!(
        m.contains("`parent`") && m.contains("stenosis.centre"),
        "{m}"
    );
}

/// openBF YAML with an unknown key is rejected; the bundled openBF files import (checked in the
/// built-in tests).
#[test]
fn openbf_unknown_key_is_an_error() {
    let y = "project_name: x\nblood:\n  rho: 1060.0\n  mu: 0.004\nnetwork:\n  - label: a\n    sn: 1\n    tn: 2\n    L: 0.1\n    E: 4.0e5\n    R0: 0.005\n    Rt: 0.0\n    bogus: 1\n";
    let e = hemocosim::network1d::io::parse_openbf_yaml(y, |_| Ok(FLOW.into())).unwrap_err();
    assert!(e.to_string().contains("bogus"), "{e}");
    let ok = y.replace("    bogus: 1\n", "");
    let net = hemocosim::network1d::io::parse_openbf_yaml(&ok, |_| Ok(FLOW.into())).unwrap();
    assert_eq!(net.vessels[0].name, "a");
}
