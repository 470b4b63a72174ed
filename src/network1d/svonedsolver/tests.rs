//! The parser on small files written here: the CGS → SI conversion of each card and one error
//! per kind of bad input, each naming its line. The svOneDSolver test cases themselves run in
//! `tests/network1d/svonedsolver.rs`.

use super::*;
use crate::network1d::boundary::{Inlet, Outlet};
use crate::network1d::Network;

/// A two-segment tube: a joint, a LINEAR material, an RCR outlet.
const TUBE: &str = "\
MODEL tube # a comment
NODE 0 0.0 0.0 0.0
NODE 1 0.0 0.0 5.0
NODE 2 0.0 0.0 10.0
JOINT J0 1 IN0 OUT0
JOINTINLET IN0 1 0
JOINTOUTLET OUT0 1 1
SEGMENT s0 0 5.0 10 0 1 2.0 2.0 0.0 MAT NONE 0.0 0 0 NOBOUND NONE
SEGMENT s1 1 5.0 10 1 2 2.0 1.0 0.0 MAT NONE 0.0 0 0 RCR OUT
DATATABLE IN LIST
0.0 10.0
1.0 10.0
ENDDATATABLE
DATATABLE OUT LIST
0.0 100.0
0.0 1e-4
0.0 1000.0
ENDDATATABLE
SOLVEROPTIONS 0.001 10 1000 2 IN FLOW 1.0e-8 1 1
MATERIAL MAT LINEAR 1.06 0.04 1000.0 2.0 1.0e6
OUTPUT TEXT
";

fn line_of(text: &str) -> usize {
    match parse(text).unwrap_err() {
        SvError::Line { line, .. } => line,
        e => panic!("expected a line error, got {e}"),
    }
}

fn message(text: &str) -> String {
    parse(text).unwrap_err().to_string()
}

/// Each card's CGS values arrive in SI: 1 cm = 1e-2 m, 1 cm² = 1e-4 m², 1 mL/s = 1e-6 m³/s,
/// 1 dyn/cm² = 0.1 Pa, 1 dyn·s/cm⁵ = 1e5 Pa·s/m³, 1 cm⁵/dyn = 1e-5 m³/Pa, 1 P = 0.1 Pa·s.
#[test]
fn cards_arrive_in_si() {
    let m = parse(TUBE).unwrap();
    assert_eq!(m.spec.name, "tube");
    assert_eq!(m.geometry[1].outlet, [0.0, 0.0, 0.1]);
    assert!((m.options.duration() - 1.0).abs() < 1e-12);
    assert_eq!(m.spec.blood.density, 1060.0);
    assert!((m.spec.blood.viscosity - 4e-3).abs() < 1e-15);
    let v = &m.spec.vessels[1];
    // the joint is node 0, the free ends 1 (s0's inlet) and 2 (s1's outlet)
    assert_eq!((m.spec.vessels[0].from, m.spec.vessels[0].to), (1, 0));
    assert_eq!((v.from, v.to, v.points), (0, 2, Some(11)));
    assert!((v.length - 0.05).abs() < 1e-15);
    assert!((v.radius_in - (2e-4 / std::f64::consts::PI).sqrt()).abs() < 1e-15);
    assert!((v.radius_out.unwrap() - (1e-4 / std::f64::consts::PI).sqrt()).abs() < 1e-15);
    assert!((v.external_pressure - 100.0).abs() < 1e-12);
    let fit = v.stiffness.unwrap();
    assert_eq!((fit.k1, fit.k2, fit.k3), (1e5, 0.0, 0.0));
    // G = (4/3) E h / r0 at A0: β √A0 = G
    let (a0, beta) = v.wall(0.0);
    assert!((beta * a0.sqrt() - 4.0 / 3.0 * 1e5).abs() < 1e-6);
    match v.outlet.as_ref().unwrap() {
        Outlet::Windkessel3 { r1, r2, c, p_v } => {
            assert!((r1 - 1e7).abs() < 1e-6 && (r2 - 1e8).abs() < 1e-5);
            assert!((c - 1e-9).abs() < 1e-24 && *p_v == 0.0);
        }
        o => panic!("{o:?}"),
    }
    match &m.spec.inlet {
        Inlet::Flow { waveform } => {
            assert!(waveform.v.iter().all(|q| (q - 1e-5).abs() < 1e-20));
            assert_eq!(waveform.t, vec![0.0, 1.0]);
        }
        i => panic!("{i:?}"),
    }
    Network::new(m.spec).unwrap();
}

/// A STENOSIS segment becomes a Young–Tsai link at its inlet node and the segment after it is
/// reconnected there.
#[test]
fn a_stenosis_segment_becomes_a_link() {
    let text = TUBE.replace(
        "SEGMENT s1 1 5.0 10 1 2 2.0 1.0 0.0 MAT NONE 0.0 0 0 RCR OUT",
        "SEGMENT s1 1 5.0 10 1 2 1.0 1.0 0.0 MAT STENOSIS 0.0 0 0 NOBOUND NONE\n\
             SEGMENT s2 2 5.0 10 2 3 2.0 2.0 0.0 MAT NONE 0.0 0 0 RCR OUT\n\
             NODE 3 0.0 0.0 15.0\n\
             JOINT J1 2 IN1 OUT1\nJOINTINLET IN1 1 1\nJOINTOUTLET OUT1 1 2",
    );
    let m = parse(&text).unwrap();
    assert_eq!(m.spec.vessels.len(), 2);
    // s2 starts where the stenosis did, at the first joint (node 0)
    assert_eq!(
        (m.spec.vessels[1].name.as_str(), m.spec.vessels[1].from),
        ("s2", 0)
    );
    let link = &m.spec.links[0];
    assert_eq!(link.node, 0);
    assert!((link.model.reference_area - 2e-4).abs() < 1e-18);
    assert!((link.model.throat_area - 1e-4).abs() < 1e-18);
    let net = Network::new(m.spec).unwrap();
    assert_eq!(net.links.len(), 1);
}

/// The coronary table: six parameter rows at a negative time, then P_im(t).
#[test]
fn a_coronary_table_gives_the_kim_bed() {
    let text = TUBE.replace("RCR OUT", "CORONARY COR").replace(
        "OUTPUT TEXT",
        "DATATABLE COR LIST\n-1 1e3\n-1 2e3\n-1 1e-6\n-1 2e-6\n-1 3e3\n-1 100\n0 0\n0.5 1e4\n1 0\nENDDATATABLE",
    );
    let m = parse(&text).unwrap();
    match m.spec.vessels[1].outlet.as_ref().unwrap() {
        Outlet::Coronary(c) => {
            assert!((c.ra - 1e8).abs() < 1e-4 && (c.ram - 2e8).abs() < 1e-4);
            assert!((c.rv - 3e8).abs() < 1e-4);
            assert!((c.ca - 1e-11).abs() < 1e-26 && (c.cim - 2e-11).abs() < 1e-26);
            assert!((c.p_v - 10.0).abs() < 1e-12);
            assert!((c.p_im(0.5) - 1e3).abs() < 1e-9);
        }
        o => panic!("{o:?}"),
    }
}

/// Unknown and malformed cards name their line and what is expected.
#[test]
fn bad_cards_name_the_line() {
    // an unknown card
    let t = TUBE.replace("OUTPUT TEXT", "OUTLET TEXT");
    assert_eq!(line_of(&t), 21);
    assert!(
        message(&t).contains("unknown card `OUTLET`"),
        "{}",
        message(&t)
    );
    // a card of the wrong arity
    let t = TUBE.replace("NODE 1 0.0 0.0 5.0", "NODE 1 0.0 5.0");
    assert_eq!(line_of(&t), 3);
    assert!(message(&t).contains("expected 4 fields"), "{}", message(&t));
    let t = TUBE.replace("RCR OUT", "RCR");
    assert_eq!(line_of(&t), 9);
    assert!(
        message(&t).contains("expected 16 fields"),
        "{}",
        message(&t)
    );
    // a number that is not one
    let t = TUBE.replace("SEGMENT s0 0 5.0", "SEGMENT s0 0 5.O");
    assert!(
        message(&t).contains("field 3 (length) is not a number: `5.O`"),
        "{}",
        message(&t)
    );
    // a table row
    let t = TUBE.replace("1.0 10.0", "1.0 ten");
    assert_eq!(line_of(&t), 12);
    // an unclosed table
    let t = TUBE.replace("ENDDATATABLE\nDATATABLE OUT", "DATATABLE OUT");
    assert!(message(&t).contains("expected a row `time value` or ENDDATATABLE"));
    let t = format!("{TUBE}DATATABLE X LIST\n0 1\n");
    assert!(
        message(&t).contains("DATATABLE X has no ENDDATATABLE"),
        "{}",
        message(&t)
    );
    // INCLUDE
    let t = format!("INCLUDE other.in TRUE\n{TUBE}");
    assert_eq!(line_of(&t), 1);
}

/// References between cards and the values' ranges.
#[test]
fn bad_references_and_values_name_the_line() {
    let cases = [
        // a negative area
        (
            TUBE.replace("0 1 2.0 2.0 0.0 MAT", "0 1 -2.0 2.0 0.0 MAT"),
            8,
            "inlet area must be > 0",
        ),
        // an undefined material
        (
            TUBE.replace(
                "0.0 MAT NONE 0.0 0 0 NOBOUND",
                "0.0 MAT2 NONE 0.0 0 0 NOBOUND",
            ),
            8,
            "material `MAT2` is not defined",
        ),
        // an undefined table
        (
            TUBE.replace("RCR OUT", "RCR OUTX"),
            9,
            "data table `OUTX` is not defined",
        ),
        // a node without its NODE card
        (
            TUBE.replace("NODE 2 0.0 0.0 10.0\n", "NODE 5 0.0 0.0 10.0\n"),
            9,
            "outlet node 2 has no NODE card",
        ),
        // a joint list naming a segment that is not there
        (
            TUBE.replace("JOINTINLET IN0 1 0", "JOINTINLET IN0 1 7"),
            6,
            "segment 7 is not defined",
        ),
        // a segment at two joints' inlets
        (
            format!("{TUBE}JOINT J1 2 IN0 OUT0"),
            6,
            "segment 0 is listed at two joints' inlets",
        ),
        // a joint at a node without its NODE card
        (
            TUBE.replace("JOINT J0 1 IN0", "JOINT J0 9 IN0"),
            5,
            "node 9 has no NODE card",
        ),
        // an RCR table of the wrong length
        (TUBE.replace("0.0 1000.0\n", ""), 14, "expected 3 or 4 rows"),
        // an unsupported outlet
        (
            TUBE.replace("RCR OUT", "IMPEDANCE OUT"),
            9,
            "outlet condition `IMPEDANCE` is not supported",
        ),
        // an unsupported material
        (
            TUBE.replace("MAT LINEAR", "MAT NEOHOOKEAN"),
            20,
            "material type `NEOHOOKEAN`",
        ),
        // a waveform that does not start at 0
        (
            TUBE.replace("0.0 10.0\n1.0 10.0", "0.5 10.0\n1.0 10.0"),
            11,
            "first time must be 0",
        ),
    ];
    for (text, line, what) in cases {
        let msg = message(&text);
        assert!(msg.contains(what), "{msg}");
        assert_eq!(line_of(&text), line, "{msg}");
    }
}

/// A file without SOLVEROPTIONS, and a tree the network refuses (two inlets: a disconnected
/// segment).
#[test]
fn bad_files_are_refused() {
    let t = TUBE.replace("SOLVEROPTIONS 0.001 10 1000 2 IN FLOW 1.0e-8 1 1\n", "");
    assert_eq!(message(&t), "the file has no SOLVEROPTIONS card");
    let t = TUBE.replace(
        "OUTPUT TEXT",
        "NODE 7 0 0 0\nNODE 8 0 0 1\nSEGMENT lost 9 1.0 10 7 8 1.0 1.0 0.0 MAT NONE 0.0 0 0 RCR OUT",
    );
    let m = parse(&t).unwrap();
    let e = Network::new(m.spec).unwrap_err().to_string();
    assert!(e.contains("inlet"), "{e}");
}
