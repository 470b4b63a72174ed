//! The connectivity of `arterial61`'s 55 systemic segments against an independent table: the
//! 116-artery network of Mynard & Smolich 2015 as distributed with the pulse wave database
//! (`tests/data/network1d/pwdb_116_artery_model.txt`, SOURCE.txt beside it), whose segments 1–55
//! are the Stergiopulos 1992 / Sherwin 2003 arteries in the same numbering with inlet and outlet
//! nodes; and the six coronary segments against Reymond 2009's layout.

use crate::common::data;
use hemocosim::network1d::{builtin, Network, VesselId};

/// Parent of every segment 1–55 in the reference file (0 = the inlet), from its node columns.
fn reference_parents() -> Vec<u32> {
    let text = std::fs::read_to_string(data("network1d/pwdb_116_artery_model.txt")).unwrap();
    let mut rows = Vec::new();
    for line in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let f: Vec<&str> = line.split('\t').collect();
        let id: u32 = f[0].trim().parse().unwrap();
        let (from, to): (u32, u32) = (f[1].trim().parse().unwrap(), f[2].trim().parse().unwrap());
        rows.push((id, from, to));
    }
    assert!(rows.len() >= 55, "reference rows {}", rows.len());
    (1..=55)
        .map(|k| {
            let (_, from, _) = rows[k - 1];
            rows.iter()
                .filter(|r| r.0 <= 55)
                .find(|r| r.2 == from)
                .map_or(0, |r| r.0)
        })
        .collect()
}

/// Parent vessel of `v` in `net` (the incoming vessel at its inlet node), `None` at the inlet.
fn parent(net: &Network, v: VesselId) -> Option<VesselId> {
    let node = net.nodes.iter().find(|n| n.outgoing.contains(&v))?;
    node.incoming.first().copied()
}

/// Every one of the 55 segments (built in table order, vessel k − 1 = segment k) has the
/// reference's parent, up to the reference's labels of the two common iliacs (42 = Left there,
/// R. Common Iliac in the 55-artery table; identical dimensions): with 42 and 43 exchanged in the
/// reference, all 55 parents agree; the terminal segments agree too.
#[test]
fn arterial61_connectivity_matches_the_55_artery_reference() {
    let net = builtin::by_name("arterial61").unwrap();
    let swap = |k: u32| match k {
        42 => 43,
        43 => 42,
        k => k,
    };
    let reference = reference_parents();
    // the reference numbering, relabelled to the 55-artery table's: segment k's parent
    let mut expected = vec![0u32; 55];
    for k in 1..=55u32 {
        expected[swap(k) as usize - 1] = swap(reference[k as usize - 1]);
    }
    let v42 = &net.vessels[41];
    let v43 = &net.vessels[42];
    assert_eq!(
        (
            v42.length,
            v42.radius_in,
            v42.radius_out,
            v42.wall_thickness
        ),
        (
            v43.length,
            v43.radius_in,
            v43.radius_out,
            v43.wall_thickness
        )
    );
    let mut mismatches = Vec::new();
    for k in 1..=55u32 {
        let v = VesselId(k - 1);
        let ours = parent(&net, v).map_or(0, |p| p.0 + 1);
        if ours != expected[k as usize - 1] {
            mismatches.push((
                k,
                net.vessels[v.index()].name.clone(),
                ours,
                expected[k as usize - 1],
            ));
        }
        let terminal_ours = net.vessels[v.index()].outlet.is_some();
        let terminal_ref = !expected.contains(&k);
        assert_eq!(terminal_ours, terminal_ref, "segment {k} terminal");
    }
    assert!(
        mismatches.is_empty(),
        "(segment, name, ours, reference): {mismatches:?}"
    );
}

/// The coronary segments: left main and proximal RCA leave the end of the ascending aorta
/// (segment 1) with the arch and the brachiocephalic; the LAD (proximal → distal) and the LCx
/// leave the left main; the distal RCA continues the proximal (Reymond et al. 2009).
#[test]
fn arterial61_coronaries_branch_as_in_reymond() {
    let net = builtin::by_name("arterial61").unwrap();
    let id = |n: &str| net.vessel_id(n).unwrap();
    let parent_name = |n: &str| parent(&net, id(n)).map(|p| net.vessels[p.index()].name.clone());
    let aorta = Some(net.vessels[0].name.clone());
    assert_eq!(parent_name("left_main"), aorta);
    assert_eq!(parent_name("rca_proximal"), aorta);
    assert_eq!(parent_name("lad_proximal").as_deref(), Some("left_main"));
    assert_eq!(parent_name("lcx").as_deref(), Some("left_main"));
    assert_eq!(parent_name("lad_distal").as_deref(), Some("lad_proximal"));
    assert_eq!(parent_name("rca_distal").as_deref(), Some("rca_proximal"));
    assert_eq!(net.vessels.len(), 61);
}
