//! From cards to a [`NetworkSpec`]: the references between cards resolved (segments to
//! materials, tables and nodes; joints to segments), CGS converted to SI, each boundary condition
//! and the `STENOSIS` loss mapped to its model here.

use std::collections::{BTreeMap, HashMap};

use super::cards::{Cards, Material, Segment, Table};
use super::{SegmentGeometry, SvError, SvModel, SvSolverOptions};
use crate::network1d::boundary::{Coronary, Inlet, Outlet, Waveform};
use crate::network1d::lumped::YoungTsai;
use crate::network1d::network::{LinkSpec, NetworkSpec};
use crate::network1d::tube::Blood;
use crate::network1d::vessel::{StiffnessFit, VesselSpec};
use crate::units::{CM_M, DYN_PER_CM2_PA, ML_M3, POISE_PA_S};

/// dyn·s/cm⁵ → Pa·s/m³.
const RESISTANCE_SI: f64 = DYN_PER_CM2_PA / ML_M3;
/// cm⁵/dyn → m³/Pa.
const COMPLIANCE_SI: f64 = ML_M3 / DYN_PER_CM2_PA;
/// cm² → m².
const AREA_SI: f64 = CM_M * CM_M;

/// Young–Tsai turbulent loss coefficient svOneDSolver's `STENOSIS` loss uses.
const STENOSIS_KT: f64 = 1.52;
/// Young–Tsai inertance coefficient.
const STENOSIS_KU: f64 = 1.2;

fn radius_m(area_cm2: f64) -> f64 {
    (area_cm2 * AREA_SI / std::f64::consts::PI).sqrt()
}

/// Converts the cards of one file.
pub fn convert(cards: Cards) -> Result<SvModel, SvError> {
    let solver = cards
        .solver
        .clone()
        .ok_or_else(|| SvError::file("the file has no SOLVEROPTIONS card"))?;
    if cards.segments.is_empty() {
        return Err(SvError::file("the file has no SEGMENT card"));
    }
    let tables = index_tables(&cards.tables)?;
    let materials = index_materials(&cards.materials)?;
    let nodes = index_nodes(&cards)?;
    let mut by_id: HashMap<i64, &Segment> = HashMap::new();
    for s in &cards.segments {
        if by_id.insert(s.id, s).is_some() {
            return Err(SvError::at(
                s.line,
                format!("SEGMENT {}: ID {} is used twice", s.name, s.id),
            ));
        }
    }
    let ends = connect(&cards, &by_id)?;

    let mut used: Vec<&Material> = Vec::new();
    let mut vessels = Vec::new();
    let mut stenoses = Vec::new();
    for s in &cards.segments {
        let m = *materials.get(s.material.as_str()).ok_or_else(|| {
            SvError::at(
                s.line,
                format!(
                    "SEGMENT {}: material `{}` is not defined",
                    s.name, s.material
                ),
            )
        })?;
        if !used.iter().any(|u| u.name == m.name) {
            used.push(m);
        }
        for (node, which) in [(s.in_node, "inlet"), (s.out_node, "outlet")] {
            if !nodes.contains_key(&node) {
                return Err(SvError::at(
                    s.line,
                    format!("SEGMENT {}: {which} node {node} has no NODE card", s.name),
                ));
            }
        }
        check_segment(s)?;
        match s.loss.as_str() {
            "NONE" => {}
            "STENOSIS" => {
                stenoses.push(s);
                continue;
            }
            other => {
                return Err(SvError::at(
                    s.line,
                    format!(
                        "SEGMENT {}: loss type `{other}` is not supported (NONE or STENOSIS)",
                        s.name
                    ),
                ))
            }
        }
        vessels.push(vessel(s, ends[&s.id], m, outlet(s, &tables)?)?);
    }
    let blood = blood(&used)?;
    let links = stenosis_links(&stenoses, &by_id, &ends, &mut vessels)?;
    let inlet = inlet(&solver, &tables)?;
    let spec = NetworkSpec {
        name: cards.model.clone().unwrap_or_else(|| "svonedsolver".into()),
        blood,
        initial_pressure: None,
        inlet,
        vessels,
        links,
    };
    let at = |n: i64| nodes[&n].1.map(|c| c * CM_M);
    let geometry = cards
        .segments
        .iter()
        .map(|s| SegmentGeometry {
            name: s.name.clone(),
            inlet: at(s.in_node),
            outlet: at(s.out_node),
        })
        .collect();
    Ok(SvModel {
        spec,
        geometry,
        options: SvSolverOptions {
            time_step: solver.time_step,
            steps: solver.steps,
            save_every: solver.save_every,
        },
    })
}

fn index_tables(tables: &[Table]) -> Result<HashMap<&str, &Table>, SvError> {
    let mut out = HashMap::new();
    for t in tables {
        if out.insert(t.name.as_str(), t).is_some() {
            return Err(SvError::at(
                t.line,
                format!("DATATABLE {}: name is used twice", t.name),
            ));
        }
    }
    Ok(out)
}

fn index_materials(materials: &[Material]) -> Result<HashMap<&str, &Material>, SvError> {
    let mut out = HashMap::new();
    for m in materials {
        let bad = |reason: String| SvError::at(m.line, format!("MATERIAL {}: {reason}", m.name));
        if out.insert(m.name.as_str(), m).is_some() {
            return Err(bad("name is used twice".into()));
        }
        if m.density <= 0.0 {
            return Err(bad(format!("density must be > 0, is {}", m.density)));
        }
        if m.viscosity <= 0.0 {
            return Err(bad(format!("viscosity must be > 0, is {}", m.viscosity)));
        }
        if m.exponent <= 0.0 {
            return Err(bad(format!(
                "profile exponent must be > 0, is {}",
                m.exponent
            )));
        }
    }
    Ok(out)
}

fn index_nodes(cards: &Cards) -> Result<BTreeMap<i64, (usize, [f64; 3])>, SvError> {
    let mut out = BTreeMap::new();
    for &(line, id, x) in &cards.nodes {
        if id < 0 || id > i64::from(u32::MAX) {
            return Err(SvError::at(
                line,
                format!("NODE {id}: the node number must be in [0, 2³²)"),
            ));
        }
        if out.insert(id, (line, x)).is_some() {
            return Err(SvError::at(line, format!("NODE {id} is defined twice")));
        }
    }
    Ok(out)
}

/// The network's node labels of each segment's (inlet, outlet), by segment ID. svOneDSolver
/// connects segments by their joints' lists alone (a segment's own node numbers place it in
/// space: a branch may start at its own node next to the joint's), so the joints make the
/// network's nodes, labelled 0, 1, … in file order; each free end (the root's inlet, a
/// terminal's outlet) gets a node of its own after them.
fn connect(
    cards: &Cards,
    by_id: &HashMap<i64, &Segment>,
) -> Result<HashMap<i64, (u32, u32)>, SvError> {
    let mut inlet_at: HashMap<i64, u32> = HashMap::new();
    let mut outlet_at: HashMap<i64, u32> = HashMap::new();
    for (k, j) in cards.joints.iter().enumerate() {
        if !cards.nodes.iter().any(|n| n.1 == j.node) {
            return Err(SvError::at(
                j.line,
                format!("JOINT {}: node {} has no NODE card", j.name, j.node),
            ));
        }
        for (lists, name, kind, ends) in [
            (&cards.joint_inlets, &j.inlets, "JOINTINLET", &mut outlet_at),
            (
                &cards.joint_outlets,
                &j.outlets,
                "JOINTOUTLET",
                &mut inlet_at,
            ),
        ] {
            let list = lists.iter().find(|(n, _)| n == name).ok_or_else(|| {
                SvError::at(
                    j.line,
                    format!("JOINT {}: {kind} `{name}` is not defined", j.name),
                )
            })?;
            for id in &list.1.segments {
                if !by_id.contains_key(id) {
                    return Err(SvError::at(
                        list.1.line,
                        format!("{kind} {name}: segment {id} is not defined"),
                    ));
                }
                if ends.insert(*id, k as u32).is_some() {
                    return Err(SvError::at(
                        list.1.line,
                        format!(
                            "{kind} {name}: segment {id} is listed at two joints' {}",
                            if kind == "JOINTINLET" {
                                "inlets"
                            } else {
                                "outlets"
                            }
                        ),
                    ));
                }
            }
        }
    }
    let mut next = cards.joints.len() as u32;
    let mut free = || {
        next += 1;
        next - 1
    };
    let mut out = HashMap::new();
    for s in &cards.segments {
        let from = inlet_at.get(&s.id).copied().unwrap_or_else(&mut free);
        let to = outlet_at.get(&s.id).copied().unwrap_or_else(&mut free);
        out.insert(s.id, (from, to));
    }
    Ok(out)
}

fn check_segment(s: &Segment) -> Result<(), SvError> {
    let bad = |reason: String| SvError::at(s.line, format!("SEGMENT {}: {reason}", s.name));
    if s.length <= 0.0 {
        return Err(bad(format!("length must be > 0, is {}", s.length)));
    }
    if s.area_in <= 0.0 {
        return Err(bad(format!("inlet area must be > 0, is {}", s.area_in)));
    }
    if s.area_out <= 0.0 {
        return Err(bad(format!("outlet area must be > 0, is {}", s.area_out)));
    }
    if s.elements < 2 {
        return Err(bad(format!(
            "needs at least 2 finite elements, has {}",
            s.elements
        )));
    }
    for (node, which) in [(s.in_node, "inlet"), (s.out_node, "outlet")] {
        if node < 0 || node > i64::from(u32::MAX) {
            return Err(bad(format!("{which} node must be in [0, 2³²), is {node}")));
        }
    }
    if s.in_node == s.out_node {
        return Err(bad(format!("starts and ends at node {}", s.in_node)));
    }
    Ok(())
}

fn vessel(
    s: &Segment,
    (from, to): (u32, u32),
    m: &Material,
    outlet: Option<Outlet>,
) -> Result<VesselSpec, SvError> {
    let (r_in, r_out) = (radius_m(s.area_in), radius_m(s.area_out));
    Ok(VesselSpec {
        name: s.name.clone(),
        from,
        to,
        length: s.length * CM_M,
        radius_in: r_in,
        radius_out: (r_out != r_in).then_some(r_out),
        radius_table: None,
        wall_thickness: None,
        young_modulus: 0.0,
        stiffness: Some(StiffnessFit {
            k1: m.k1 * DYN_PER_CM2_PA,
            k2: m.k2 / CM_M,
            k3: m.k3 * DYN_PER_CM2_PA,
        }),
        external_pressure: m.p_ref * DYN_PER_CM2_PA,
        profile: m.exponent,
        points: Some(s.elements + 1),
        stenosis: None,
        outlet,
    })
}

/// One blood for the network: every material used must agree on density and viscosity.
fn blood(used: &[&Material]) -> Result<Blood, SvError> {
    let first = used[0];
    for m in &used[1..] {
        if m.density != first.density || m.viscosity != first.viscosity {
            return Err(SvError::at(
                m.line,
                format!(
                    "MATERIAL {}: density and viscosity differ from MATERIAL {} (line {}); the network has one blood",
                    m.name, first.name, first.line
                ),
            ));
        }
    }
    Ok(Blood {
        density: first.density * 1e3,
        viscosity: first.viscosity * POISE_PA_S,
    })
}

fn table<'a>(
    tables: &HashMap<&str, &'a Table>,
    name: &str,
    line: usize,
    user: &str,
) -> Result<&'a Table, SvError> {
    tables
        .get(name)
        .copied()
        .ok_or_else(|| SvError::at(line, format!("{user}: data table `{name}` is not defined")))
}

/// A table of (t, value) as a periodic [`Waveform`] in SI (`scale` converts the values).
fn waveform(rows: &[(usize, f64, f64)], scale: f64, t: &Table) -> Result<Waveform, SvError> {
    let w = Waveform {
        t: rows.iter().map(|r| r.1).collect(),
        v: rows.iter().map(|r| r.2 * scale).collect(),
    };
    if w.t.first() != Some(&0.0) {
        return Err(SvError::at(
            rows.first().map_or(t.line, |r| r.0),
            format!("DATATABLE {}: a waveform's first time must be 0", t.name),
        ));
    }
    w.validate().map_err(|e| {
        let line = match e {
            crate::network1d::boundary::WaveformError::NotIncreasing { line }
            | crate::network1d::boundary::WaveformError::NotFinite { line } => {
                rows.get(line.saturating_sub(1)).map_or(t.line, |r| r.0)
            }
            _ => t.line,
        };
        SvError::at(line, format!("DATATABLE {}: {e}", t.name))
    })?;
    Ok(w)
}

fn inlet(
    o: &super::cards::SolverOptionsCard,
    tables: &HashMap<&str, &Table>,
) -> Result<Inlet, SvError> {
    let t = table(tables, &o.inlet_table, o.line, "SOLVEROPTIONS")?;
    match o.inlet_kind.as_str() {
        "FLOW" => Ok(Inlet::Flow {
            waveform: waveform(&t.rows, ML_M3, t)?,
        }),
        "PRESSURE_WAVE" => Ok(Inlet::Pressure {
            waveform: waveform(&t.rows, DYN_PER_CM2_PA, t)?,
        }),
        other => Err(SvError::at(
            o.line,
            format!("SOLVEROPTIONS: inlet type `{other}` is not supported (FLOW or PRESSURE_WAVE)"),
        )),
    }
}

fn outlet(s: &Segment, tables: &HashMap<&str, &Table>) -> Result<Option<Outlet>, SvError> {
    let user = format!("SEGMENT {}", s.name);
    let values = |kind: &str, allowed: &[usize], fields: &str| -> Result<Vec<f64>, SvError> {
        let t = table(tables, &s.outlet_table, s.line, &user)?;
        if !allowed.contains(&t.rows.len()) {
            return Err(SvError::at(
                t.line,
                format!(
                    "DATATABLE {} ({kind} outlet of segment {}): expected {} rows ({fields}), found {}",
                    t.name,
                    s.name,
                    allowed.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(" or "),
                    t.rows.len()
                ),
            ));
        }
        Ok(t.rows.iter().map(|r| r.2).collect())
    };
    Ok(match s.outlet.as_str() {
        "NOBOUND" => None,
        "RESISTANCE" => {
            let v = values("RESISTANCE", &[1, 2], "R, optionally the distal pressure")?;
            Some(Outlet::Resistance {
                r: v[0] * RESISTANCE_SI,
                p_out: v.get(1).map_or(0.0, |p| p * DYN_PER_CM2_PA),
            })
        }
        "RCR" => {
            let v = values("RCR", &[3, 4], "R_p, C, R_d, optionally the distal pressure")?;
            Some(Outlet::Windkessel3 {
                r1: v[0] * RESISTANCE_SI,
                c: v[1] * COMPLIANCE_SI,
                r2: v[2] * RESISTANCE_SI,
                p_v: v.get(3).map_or(0.0, |p| p * DYN_PER_CM2_PA),
            })
        }
        "CORONARY" => Some(Outlet::Coronary(coronary(s, tables)?)),
        other => {
            return Err(SvError::at(
                s.line,
                format!(
                    "SEGMENT {}: outlet condition `{other}` is not supported (NOBOUND, RESISTANCE, RCR, CORONARY)",
                    s.name
                ),
            ))
        }
    })
}

/// svOneDSolver's coronary table: six rows with a negative time, R_a1, R_a2, C_a, C_c (= C_im),
/// R_v1, P_v, then the (t, P_im) rows.
fn coronary(s: &Segment, tables: &HashMap<&str, &Table>) -> Result<Coronary, SvError> {
    let t = table(
        tables,
        &s.outlet_table,
        s.line,
        &format!("SEGMENT {}", s.name),
    )?;
    let params = t.rows.iter().take_while(|r| r.1 < 0.0).count();
    if params != 6 || t.rows.len() < 8 {
        return Err(SvError::at(
            t.line,
            format!(
                "DATATABLE {} (CORONARY outlet of segment {}): expected six rows with a negative time (R_a1, R_a2, C_a, C_c, R_v1, P_v) then at least two (t, P_im) rows, found {params} and {}",
                t.name,
                s.name,
                t.rows.len() - params
            ),
        ));
    }
    let v: Vec<f64> = t.rows.iter().map(|r| r.2).collect();
    Ok(Coronary {
        ra: v[0] * RESISTANCE_SI,
        ram: v[1] * RESISTANCE_SI,
        ca: v[2] * COMPLIANCE_SI,
        cim: v[3] * COMPLIANCE_SI,
        rv: v[4] * RESISTANCE_SI,
        p_v: v[5] * DYN_PER_CM2_PA,
        p_im: Some(waveform(&t.rows[6..], DYN_PER_CM2_PA, t)?),
    })
}

/// Each `STENOSIS` segment becomes a Young–Tsai link where it starts: the segment is removed and
/// the vessels that started at its outlet node start at its inlet node. The reference area is
/// the upstream segment's outlet area, the throat the segment's smaller area, the length its own.
fn stenosis_links(
    stenoses: &[&Segment],
    by_id: &HashMap<i64, &Segment>,
    ends: &HashMap<i64, (u32, u32)>,
    vessels: &mut [VesselSpec],
) -> Result<Vec<LinkSpec>, SvError> {
    let mut links = Vec::new();
    for s in stenoses {
        let bad = |reason: String| {
            SvError::at(s.line, format!("SEGMENT {} (STENOSIS): {reason}", s.name))
        };
        if s.outlet != "NOBOUND" {
            return Err(bad(
                "a stenosis must lie between two segments (outlet condition NOBOUND)".into(),
            ));
        }
        let up = by_id
            .get(&s.upstream)
            .ok_or_else(|| bad(format!("upstream segment {} is not defined", s.upstream)))?;
        let (from, to) = ends[&s.id];
        if ends[&up.id].1 != from {
            return Err(bad(format!(
                "upstream segment {} ({}) does not end at this segment's inlet joint",
                up.id, up.name
            )));
        }
        let downstream = vessels.iter().filter(|v| v.from == to).count();
        if downstream != 1 {
            return Err(bad(format!(
                "needs exactly one segment after it at its outlet joint, has {downstream}"
            )));
        }
        for v in vessels.iter_mut().filter(|v| v.from == to) {
            v.from = from;
        }
        let model = YoungTsai {
            reference_area: up.area_out * AREA_SI,
            throat_area: s.area_in.min(s.area_out) * AREA_SI,
            length: s.length * CM_M,
            kt: STENOSIS_KT,
            ku: STENOSIS_KU,
        };
        model.validate().map_err(bad)?;
        links.push(LinkSpec { node: from, model });
    }
    Ok(links)
}
