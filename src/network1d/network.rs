//! The network: the file form ([`NetworkSpec`], serde, SI units) and the validated model
//! ([`Network`]) with typed handles for vessels and nodes. Nothing downstream of
//! [`Network::new`] sees unvalidated input.

use serde::{Deserialize, Serialize};

use super::boundary::{Inlet, Waveform, WaveformError};
use super::lumped::YoungTsai;
use super::tube::Blood;
use super::vessel::{RadiusTable, StiffnessFit, VesselSpec};

/// Index of a vessel in [`Network::vessels`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct VesselId(pub u32);

/// Index of a node in [`Network::nodes`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct NodeId(pub u32);

impl VesselId {
    /// As a slice index.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl NodeId {
    /// As a slice index.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A lumped element replacing the junction at a node with exactly one vessel in and one out.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkSpec {
    /// Label of the node where the element sits.
    pub node: u32,
    /// The element.
    pub model: YoungTsai,
}

/// A network file: blood, inlet, vessels and optional lumped links (SI units throughout).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkSpec {
    /// Name reported in outputs.
    pub name: String,
    /// Blood properties.
    #[serde(default)]
    pub blood: Blood,
    /// Initial (uniform) pressure [Pa]; by default each vessel starts at its external pressure.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_pressure: Option<f64>,
    /// Inlet condition at the root node (the one node that is no vessel's `to`).
    pub inlet: Inlet,
    /// The vessels.
    #[serde(rename = "vessel")]
    pub vessels: Vec<VesselSpec>,
    /// Lumped elements between two vessels.
    #[serde(default, rename = "link", skip_serializing_if = "Vec::is_empty")]
    pub links: Vec<LinkSpec>,
}

/// What a node is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeKind {
    /// The root: the inlet of exactly one vessel, driven by the inlet condition.
    Inlet,
    /// The outlet of exactly one vessel, closed by its outlet condition.
    Terminal,
    /// Two or more vessel ends meeting (splitting, merging or continuing).
    Junction,
    /// A lumped element (index into [`Network::links`]) between one vessel in and one out.
    Link(usize),
}

/// A node of the validated network.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// Label from the network file.
    pub label: u32,
    /// Vessels whose outlet (x = L) is here.
    pub incoming: Vec<VesselId>,
    /// Vessels whose inlet (x = 0) is here.
    pub outgoing: Vec<VesselId>,
    /// Role of the node.
    pub kind: NodeKind,
}

/// The most vessels one junction may join (the junction Newton uses stack matrices up to this size).
pub const MAX_JUNCTION_VESSELS: usize = 8;

/// Why a network was rejected; each names the vessel (or node) and the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NetworkError {
    /// The network has no vessel.
    #[error("the network has no vessels")]
    Empty,
    /// Two vessels with one name.
    #[error("vessel name `{0}` is used twice")]
    DuplicateName(String),
    /// A field outside its valid range.
    #[error("vessel `{vessel}`: field `{field}` {reason}")]
    InvalidField {
        /// Vessel name.
        vessel: String,
        /// Field name.
        field: &'static str,
        /// The broken constraint.
        reason: String,
    },
    /// A global parameter outside its valid range.
    #[error("field `{field}` {reason}")]
    InvalidParameter {
        /// Field name.
        field: &'static str,
        /// The broken constraint.
        reason: String,
    },
    /// A terminal vessel without outlet condition.
    #[error("vessel `{vessel}` ends at node {node} where no other vessel starts, but has no `outlet` condition")]
    MissingOutlet {
        /// Vessel name.
        vessel: String,
        /// Node label.
        node: u32,
    },
    /// An outlet condition on a vessel that continues into others.
    #[error(
        "vessel `{vessel}` has an `outlet` condition but node {node} joins it to other vessels"
    )]
    UnexpectedOutlet {
        /// Vessel name.
        vessel: String,
        /// Node label.
        node: u32,
    },
    /// Not exactly one root node.
    #[error("the network needs exactly one inlet node (a node that is no vessel's `to`), found {count}: {labels:?}")]
    InletCount {
        /// How many root nodes.
        count: usize,
        /// Their labels.
        labels: Vec<u32>,
    },
    /// The root node joins several vessels.
    #[error("inlet node {node} starts {count} vessels; it must start exactly one")]
    InletNotSingle {
        /// Node label.
        node: u32,
        /// Number of vessels starting there.
        count: usize,
    },
    /// A vessel cannot be reached from the inlet.
    #[error("vessel `{vessel}` is not connected to the inlet")]
    Disconnected {
        /// Vessel name.
        vessel: String,
    },
    /// A directed cycle.
    #[error("vessel `{vessel}` is part of a cycle (flow paths must not loop back)")]
    Cycle {
        /// Vessel name.
        vessel: String,
    },
    /// A vessel from a node to itself.
    #[error("vessel `{vessel}`: `from` and `to` are both node {node}")]
    SelfLoop {
        /// Vessel name.
        vessel: String,
        /// Node label.
        node: u32,
    },
    /// Too many vessels at one junction.
    #[error("node {node} joins {count} vessels, more than the supported {MAX_JUNCTION_VESSELS}")]
    JunctionTooLarge {
        /// Node label.
        node: u32,
        /// Number of vessel ends.
        count: usize,
    },
    /// A link at an unsuitable node.
    #[error("link at node {node}: {reason}")]
    InvalidLink {
        /// Node label.
        node: u32,
        /// The broken constraint.
        reason: String,
    },
    /// A bad inlet waveform.
    #[error("inlet waveform: {0}")]
    Waveform(#[from] WaveformError),
    /// An inlet flow file that has not been read (use [`super::io`] to load files).
    #[error("inlet `flow_file` `{0}` must be resolved by loading the network from a file")]
    UnresolvedFile(String),
}

/// A validated network.
#[derive(Debug, Clone, PartialEq)]
pub struct Network {
    /// Name reported in outputs.
    pub name: String,
    /// Blood properties.
    pub blood: Blood,
    /// Initial uniform pressure [Pa], if given.
    pub initial_pressure: Option<f64>,
    /// Inlet condition (flow files resolved).
    pub inlet: Inlet,
    /// The vessel fed by the inlet.
    pub inlet_vessel: VesselId,
    /// Vessels, indexed by [`VesselId`].
    pub vessels: Vec<VesselSpec>,
    /// Nodes, indexed by [`NodeId`].
    pub nodes: Vec<Node>,
    /// Lumped links, indexed as in [`NodeKind::Link`].
    pub links: Vec<LinkSpec>,
    /// Node at each vessel's inlet and outlet, indexed by [`VesselId`].
    pub ends: Vec<(NodeId, NodeId)>,
}

fn invalid(v: &VesselSpec, field: &'static str, reason: String) -> NetworkError {
    NetworkError::InvalidField {
        vessel: v.name.clone(),
        field,
        reason,
    }
}

fn positive(v: &VesselSpec, field: &'static str, x: f64) -> Result<(), NetworkError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(invalid(
            v,
            field,
            format!("must be a finite number > 0, is {x}"),
        ))
    }
}

fn finite(v: &VesselSpec, field: &'static str, x: f64) -> Result<(), NetworkError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(invalid(v, field, format!("must be finite, is {x}")))
    }
}

fn validate_radius_table(v: &VesselSpec, t: &RadiusTable) -> Result<(), NetworkError> {
    let bad = |reason: String| Err(invalid(v, "radius_table", reason));
    if t.x.len() != t.r.len() || t.x.len() < 2 {
        return bad(format!(
            "needs as many radii as positions, at least two ({} and {})",
            t.x.len(),
            t.r.len()
        ));
    }
    if t.x[0] != 0.0 || (t.x[t.x.len() - 1] / v.length - 1.0).abs() > 1e-9 {
        return bad(format!(
            "must run from x = 0 to the length {} m (runs {} to {})",
            v.length,
            t.x[0],
            t.x[t.x.len() - 1]
        ));
    }
    if t.x
        .windows(2)
        .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
    {
        return bad("positions must increase".into());
    }
    if let Some(r) = t.r.iter().find(|r| !(r.is_finite() && **r > 0.0)) {
        return bad(format!("radii must be > 0, one is {r}"));
    }
    let last = v.radius_out.unwrap_or(v.radius_in);
    if t.r[0] != v.radius_in || t.r[t.r.len() - 1] != last {
        return bad(format!(
            "its end radii {} and {} must be radius_in and radius_out ({} and {last})",
            t.r[0],
            t.r[t.r.len() - 1],
            v.radius_in
        ));
    }
    Ok(())
}

/// The fit must be positive over the vessel's range of reference radii. It is monotone in r0,
/// so the range's ends decide: the largest tapered radius (at an end or a table knot, the taper
/// being piecewise linear) and a lower bound of the smallest, the smallest tapered radius
/// narrowed by a stenosis' full diameter reduction.
fn validate_stiffness(v: &VesselSpec, fit: &StiffnessFit) -> Result<(), NetworkError> {
    let bad = |reason: String| Err(invalid(v, "stiffness", reason));
    if v.young_modulus != 0.0 || v.wall_thickness.is_some() {
        return bad("replaces young_modulus and wall_thickness: give one or the other".into());
    }
    if !(fit.k1.is_finite() && fit.k2.is_finite() && fit.k3.is_finite()) {
        return bad("k1, k2 and k3 must be finite".into());
    }
    let knots = [0.0, v.length]
        .into_iter()
        .chain(v.radius_table.iter().flat_map(|t| t.x.iter().copied()));
    let (lo, hi) = knots
        .map(|x| v.tapered_radius(x))
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), r| {
            (lo.min(r), hi.max(r))
        });
    let narrowed = lo * v.stenosis.map_or(1.0, |s| 1.0 - s.diameter_severity());
    for r0 in [narrowed, hi] {
        let f = fit.eh_over_r0(r0);
        if !(f.is_finite() && f > 0.0) {
            return bad(format!(
                "k1 e^(k2 r0) + k3 must be > 0, is {f} Pa at r0 = {r0} m"
            ));
        }
    }
    Ok(())
}

fn validate_vessel(v: &VesselSpec) -> Result<(), NetworkError> {
    positive(v, "length", v.length)?;
    positive(v, "radius_in", v.radius_in)?;
    if let Some(r) = v.radius_out {
        positive(v, "radius_out", r)?;
    }
    if let Some(t) = &v.radius_table {
        validate_radius_table(v, t)?;
    }
    if let Some(h) = v.wall_thickness {
        positive(v, "wall_thickness", h)?;
    }
    if v.stiffness.is_none() {
        positive(v, "young_modulus", v.young_modulus)?;
    }
    positive(v, "profile", v.profile)?;
    finite(v, "external_pressure", v.external_pressure)?;
    if let Some(n) = v.points {
        if n < 3 {
            return Err(invalid(v, "points", format!("must be at least 3, is {n}")));
        }
    }
    if let Some(s) = &v.stenosis {
        let bad = |field, reason: String| Err(invalid(v, field, reason));
        if !(s.severity.is_finite() && (0.0..1.0).contains(&s.severity)) {
            return bad(
                "stenosis.severity",
                format!("must be in [0, 1), is {}", s.severity),
            );
        }
        if !(s.length.is_finite() && s.length > 0.0) {
            return bad("stenosis.length", format!("must be > 0, is {}", s.length));
        }
        if !(s.centre - 0.5 * s.length >= 0.0 && s.centre + 0.5 * s.length <= v.length) {
            return bad(
                "stenosis.centre",
                format!(
                    "narrowing [{}, {}] m lies outside the vessel [0, {}] m",
                    s.centre - 0.5 * s.length,
                    s.centre + 0.5 * s.length,
                    v.length
                ),
            );
        }
    }
    if let Some(fit) = &v.stiffness {
        validate_stiffness(v, fit)?;
    }
    if let Some(o) = &v.outlet {
        o.validate().map_err(|e| invalid(v, e.field, e.reason))?;
    }
    Ok(())
}

fn validate_inlet(inlet: &Inlet) -> Result<(), NetworkError> {
    let bad = |field, reason: String| NetworkError::InvalidParameter { field, reason };
    match inlet {
        Inlet::Flow { waveform } | Inlet::Pressure { waveform } => Waveform::validate(waveform)?,
        Inlet::FlowFile { file } => return Err(NetworkError::UnresolvedFile(file.clone())),
        Inlet::SigmoidPressure(s) => {
            for (name, x) in [
                ("inlet.period", s.period),
                ("inlet.k_on", s.k_on),
                ("inlet.k_off", s.k_off),
                ("inlet.notch_width", s.notch_width),
            ] {
                if !(x.is_finite() && x > 0.0) {
                    return Err(bad(name, format!("must be > 0, is {x}")));
                }
            }
            if s.systolic.is_nan() || s.systolic < s.diastolic {
                return Err(bad("inlet.systolic", "must be ≥ inlet.diastolic".into()));
            }
        }
        Inlet::GaussianFlow {
            q_peak,
            t_peak,
            width,
            period,
        } => {
            if !(q_peak.is_finite() && t_peak.is_finite()) {
                return Err(bad(
                    "inlet.q_peak",
                    "q_peak and t_peak must be finite".into(),
                ));
            }
            if !(width.is_finite() && *width > 0.0) {
                return Err(bad("inlet.width", format!("must be > 0, is {width}")));
            }
            if !(period.is_finite() && *period > 0.0) {
                return Err(bad("inlet.period", format!("must be > 0, is {period}")));
            }
        }
    }
    Ok(())
}

impl Network {
    /// Validates a network file's content.
    pub fn new(spec: NetworkSpec) -> Result<Self, NetworkError> {
        if spec.vessels.is_empty() {
            return Err(NetworkError::Empty);
        }
        let b = spec.blood;
        if !(b.density.is_finite() && b.density > 0.0) {
            return Err(NetworkError::InvalidParameter {
                field: "blood.density",
                reason: format!("must be > 0, is {}", b.density),
            });
        }
        if !(b.viscosity.is_finite() && b.viscosity >= 0.0) {
            return Err(NetworkError::InvalidParameter {
                field: "blood.viscosity",
                reason: format!("must be ≥ 0, is {}", b.viscosity),
            });
        }
        if let Some(p) = spec.initial_pressure {
            if !p.is_finite() {
                return Err(NetworkError::InvalidParameter {
                    field: "initial_pressure",
                    reason: "must be finite".into(),
                });
            }
        }
        validate_inlet(&spec.inlet)?;
        let mut names = std::collections::HashSet::new();
        for v in &spec.vessels {
            validate_vessel(v)?;
            if !names.insert(v.name.as_str()) {
                return Err(NetworkError::DuplicateName(v.name.clone()));
            }
            if v.from == v.to {
                return Err(NetworkError::SelfLoop {
                    vessel: v.name.clone(),
                    node: v.from,
                });
            }
        }
        // nodes in order of first appearance
        let mut labels: Vec<u32> = Vec::new();
        let mut index = std::collections::HashMap::new();
        let mut node_of = |l: u32, labels: &mut Vec<u32>| -> NodeId {
            *index.entry(l).or_insert_with(|| {
                labels.push(l);
                NodeId((labels.len() - 1) as u32)
            })
        };
        let ends: Vec<(NodeId, NodeId)> = spec
            .vessels
            .iter()
            .map(|v| (node_of(v.from, &mut labels), node_of(v.to, &mut labels)))
            .collect();
        let mut nodes: Vec<Node> = labels
            .iter()
            .map(|&label| Node {
                label,
                incoming: vec![],
                outgoing: vec![],
                kind: NodeKind::Junction,
            })
            .collect();
        for (k, &(a, b)) in ends.iter().enumerate() {
            nodes[a.index()].outgoing.push(VesselId(k as u32));
            nodes[b.index()].incoming.push(VesselId(k as u32));
        }
        let roots: Vec<usize> = (0..nodes.len())
            .filter(|&n| nodes[n].incoming.is_empty())
            .collect();
        if roots.len() != 1 {
            return Err(NetworkError::InletCount {
                count: roots.len(),
                labels: roots.iter().map(|&n| nodes[n].label).collect(),
            });
        }
        let root = roots[0];
        if nodes[root].outgoing.len() != 1 {
            return Err(NetworkError::InletNotSingle {
                node: nodes[root].label,
                count: nodes[root].outgoing.len(),
            });
        }
        let inlet_vessel = nodes[root].outgoing[0];
        for (n, node) in nodes.iter_mut().enumerate() {
            let count = node.incoming.len() + node.outgoing.len();
            node.kind = if n == root {
                NodeKind::Inlet
            } else if node.outgoing.is_empty() && node.incoming.len() == 1 {
                NodeKind::Terminal
            } else {
                if count > MAX_JUNCTION_VESSELS {
                    return Err(NetworkError::JunctionTooLarge {
                        node: node.label,
                        count,
                    });
                }
                NodeKind::Junction
            };
        }
        for (k, v) in spec.vessels.iter().enumerate() {
            let end = &nodes[ends[k].1.index()];
            match (end.kind, v.outlet.is_some()) {
                (NodeKind::Terminal, false) => {
                    return Err(NetworkError::MissingOutlet {
                        vessel: v.name.clone(),
                        node: v.to,
                    })
                }
                (NodeKind::Junction, true) => {
                    return Err(NetworkError::UnexpectedOutlet {
                        vessel: v.name.clone(),
                        node: v.to,
                    })
                }
                _ => {}
            }
        }
        for (li, link) in spec.links.iter().enumerate() {
            let Some(&n) = index.get(&link.node) else {
                return Err(NetworkError::InvalidLink {
                    node: link.node,
                    reason: "no such node".into(),
                });
            };
            let node = &mut nodes[n.index()];
            if node.kind != NodeKind::Junction
                || node.incoming.len() != 1
                || node.outgoing.len() != 1
            {
                return Err(NetworkError::InvalidLink {
                    node: link.node,
                    reason: "a link needs exactly one vessel ending and one starting at its node"
                        .into(),
                });
            }
            node.kind = NodeKind::Link(li);
            link.model
                .validate()
                .map_err(|reason| NetworkError::InvalidLink {
                    node: link.node,
                    reason,
                })?;
        }
        // reachability and cycles: depth-first search along flow direction from the root
        let mut state = vec![0u8; nodes.len()]; // 0 new, 1 on stack, 2 done
        let mut stack: Vec<(usize, usize)> = vec![(root, 0)];
        state[root] = 1;
        while let Some(&mut (n, ref mut next)) = stack.last_mut() {
            if let Some(&vid) = nodes[n].outgoing.get(*next) {
                *next += 1;
                let m = ends[vid.index()].1.index();
                match state[m] {
                    0 => {
                        state[m] = 1;
                        stack.push((m, 0));
                    }
                    1 => {
                        return Err(NetworkError::Cycle {
                            vessel: spec.vessels[vid.index()].name.clone(),
                        })
                    }
                    _ => {}
                }
            } else {
                state[n] = 2;
                stack.pop();
            }
        }
        for (k, v) in spec.vessels.iter().enumerate() {
            if state[ends[k].0.index()] != 2 {
                return Err(NetworkError::Disconnected {
                    vessel: v.name.clone(),
                });
            }
        }
        Ok(Network {
            name: spec.name,
            blood: spec.blood,
            initial_pressure: spec.initial_pressure,
            inlet: spec.inlet,
            inlet_vessel,
            vessels: spec.vessels,
            nodes,
            links: spec.links,
            ends,
        })
    }

    /// The specification of this network (flow-file inlets resolved), to change and validate
    /// again with [`Network::new`].
    pub fn into_spec(self) -> NetworkSpec {
        NetworkSpec {
            name: self.name,
            blood: self.blood,
            initial_pressure: self.initial_pressure,
            inlet: self.inlet,
            vessels: self.vessels,
            links: self.links,
        }
    }

    /// Looks a vessel up by name.
    pub fn vessel_id(&self, name: &str) -> Option<VesselId> {
        self.vessels
            .iter()
            .position(|v| v.name == name)
            .map(|k| VesselId(k as u32))
    }

    /// The first node where two or more vessels end (a merge), if any: a network without one is
    /// a tree, as the box scheme needs.
    pub fn merging_node(&self) -> Option<&Node> {
        self.nodes.iter().find(|n| n.incoming.len() > 1)
    }

    /// Number of junction nodes (two or more vessel ends, links excluded).
    pub fn junction_count(&self) -> usize {
        self.nodes
            .iter()
            .filter(|n| n.kind == NodeKind::Junction)
            .count()
    }
}
