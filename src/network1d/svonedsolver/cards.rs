//! The card layer: an svOneDSolver input file split into typed cards, each with the line it
//! came from. Only the syntax is checked here (the card names, their arity, numbers where numbers
//! belong, data tables closed); what the cards mean together is [`super::convert`]'s.

use super::SvError;

/// One `SEGMENT` card (CGS, as written).
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Line of the card (1-based).
    pub line: usize,
    /// Segment name.
    pub name: String,
    /// Segment ID.
    pub id: i64,
    /// Length [cm].
    pub length: f64,
    /// Finite elements along the segment.
    pub elements: usize,
    /// Inlet node.
    pub in_node: i64,
    /// Outlet node.
    pub out_node: i64,
    /// Inlet area [cm²].
    pub area_in: f64,
    /// Outlet area [cm²].
    pub area_out: f64,
    /// Material name.
    pub material: String,
    /// Minor loss type (`NONE`, `STENOSIS`, …).
    pub loss: String,
    /// Upstream segment ID (used by the `STENOSIS` loss).
    pub upstream: i64,
    /// Outlet boundary condition type (`NOBOUND`, `RESISTANCE`, `RCR`, `CORONARY`, …).
    pub outlet: String,
    /// Data table of the outlet condition (`NONE` for none).
    pub outlet_table: String,
}

/// One `MATERIAL` card (CGS, as written).
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// Line of the card.
    pub line: usize,
    /// Material name.
    pub name: String,
    /// `OLUFSEN` or `LINEAR`.
    pub kind: String,
    /// Density [g/cm³].
    pub density: f64,
    /// Dynamic viscosity [P].
    pub viscosity: f64,
    /// Reference pressure, where the area is the segment's [dyn/cm²].
    pub p_ref: f64,
    /// Velocity profile exponent.
    pub exponent: f64,
    /// k1 [dyn/cm²] (`LINEAR`: E h / r0).
    pub k1: f64,
    /// k2 [1/cm] (0 for `LINEAR`).
    pub k2: f64,
    /// k3 [dyn/cm²] (0 for `LINEAR`).
    pub k3: f64,
}

/// One `DATATABLE … LIST` … `ENDDATATABLE` block.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Line of the `DATATABLE` card.
    pub line: usize,
    /// Table name.
    pub name: String,
    /// (time, value) rows, each with its line.
    pub rows: Vec<(usize, f64, f64)>,
}

/// The `SOLVEROPTIONS` card.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverOptionsCard {
    /// Line of the card.
    pub line: usize,
    /// Time step [s].
    pub time_step: f64,
    /// Steps between saved results.
    pub save_every: u64,
    /// Number of time steps.
    pub steps: u64,
    /// Quadrature points per element.
    pub quadrature: u64,
    /// Data table of the inlet condition.
    pub inlet_table: String,
    /// `FLOW` or `PRESSURE_WAVE`.
    pub inlet_kind: String,
    /// Convergence tolerance of the nonlinear iteration.
    pub tolerance: f64,
    /// 0 advective, 1 conservative.
    pub formulation: u64,
    /// 0 without, 1 with stabilisation.
    pub stabilisation: u64,
}

/// A `JOINTINLET` or `JOINTOUTLET` list.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentList {
    /// Line of the card.
    pub line: usize,
    /// Segment IDs.
    pub segments: Vec<i64>,
}

/// A `JOINT` card.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Line of the card.
    pub line: usize,
    /// Joint name.
    pub name: String,
    /// The node it sits at.
    pub node: i64,
    /// Name of its `JOINTINLET` list.
    pub inlets: String,
    /// Name of its `JOINTOUTLET` list.
    pub outlets: String,
}

/// Everything a file holds, card by card.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Cards {
    /// `MODEL` name.
    pub model: Option<String>,
    /// `NODE` cards: (line, node, x, y, z [cm]).
    pub nodes: Vec<(usize, i64, [f64; 3])>,
    /// `JOINT` cards.
    pub joints: Vec<Joint>,
    /// `JOINTINLET` lists by name.
    pub joint_inlets: Vec<(String, SegmentList)>,
    /// `JOINTOUTLET` lists by name.
    pub joint_outlets: Vec<(String, SegmentList)>,
    /// `SEGMENT` cards.
    pub segments: Vec<Segment>,
    /// `MATERIAL` cards.
    pub materials: Vec<Material>,
    /// `DATATABLE` blocks.
    pub tables: Vec<Table>,
    /// The `SOLVEROPTIONS` card.
    pub solver: Option<SolverOptionsCard>,
}

/// The fields of one card after its keyword, with the line for errors.
struct Fields<'a> {
    line: usize,
    card: &'a str,
    f: Vec<&'a str>,
}

impl<'a> Fields<'a> {
    fn err(&self, reason: impl Into<String>) -> SvError {
        SvError::at(self.line, format!("{}: {}", self.card, reason.into()))
    }

    fn arity(&self, allowed: &[usize], what: &str) -> Result<(), SvError> {
        if allowed.contains(&self.f.len()) {
            return Ok(());
        }
        Err(self.err(format!(
            "expected {} fields ({what}), found {}",
            allowed
                .iter()
                .map(|n| n.to_string())
                .collect::<Vec<_>>()
                .join(" or "),
            self.f.len()
        )))
    }

    fn num(&self, i: usize, name: &str) -> Result<f64, SvError> {
        let s = self.f[i];
        s.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| self.err(format!("field {} ({name}) is not a number: `{s}`", i + 1)))
    }

    fn int(&self, i: usize, name: &str) -> Result<i64, SvError> {
        let x = self.num(i, name)?;
        if x.fract() != 0.0 || x.abs() > 1e15 {
            return Err(self.err(format!(
                "field {} ({name}) must be an integer, is `{}`",
                i + 1,
                self.f[i]
            )));
        }
        Ok(x as i64)
    }

    fn count(&self, i: usize, name: &str) -> Result<u64, SvError> {
        let x = self.int(i, name)?;
        u64::try_from(x)
            .map_err(|_| self.err(format!("field {} ({name}) must be ≥ 0, is {x}", i + 1)))
    }
}

const SEGMENT_FIELDS: &str = "name, ID, length, elements, inlet node, outlet node, inlet area, \
    outlet area, initial flow, material, loss type, branch angle, upstream segment, branch \
    segment, outlet condition, data table";

/// Splits `text` into cards. Comments run from `#` to the end of the line.
pub fn parse(text: &str) -> Result<Cards, SvError> {
    let mut cards = Cards::default();
    let mut table: Option<Table> = None;
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let body = raw.split('#').next().unwrap_or("");
        let mut tokens = body.split_whitespace();
        let Some(card) = tokens.next() else { continue };
        let f = Fields {
            line,
            card,
            f: tokens.collect(),
        };
        if let Some(t) = &mut table {
            if card == "ENDDATATABLE" {
                cards.tables.push(table.take().expect("open table"));
                continue;
            }
            let row: Vec<&str> = body.split_whitespace().collect();
            if row.len() != 2 {
                return Err(SvError::at(
                    line,
                    format!(
                        "DATATABLE {}: expected a row `time value` or ENDDATATABLE, found `{}`",
                        t.name,
                        body.trim()
                    ),
                ));
            }
            let parse = |s: &str| s.parse::<f64>().ok().filter(|x| x.is_finite());
            let (Some(a), Some(b)) = (parse(row[0]), parse(row[1])) else {
                return Err(SvError::at(
                    line,
                    format!("DATATABLE {}: `{}` is not two numbers", t.name, body.trim()),
                ));
            };
            t.rows.push((line, a, b));
            continue;
        }
        match card {
            "MODEL" => {
                f.arity(&[1], "model name")?;
                cards.model = Some(f.f[0].to_owned());
            }
            "NODE" => {
                f.arity(&[4], "node, x, y, z")?;
                cards.nodes.push((
                    line,
                    f.int(0, "node")?,
                    [f.num(1, "x")?, f.num(2, "y")?, f.num(3, "z")?],
                ));
            }
            "JOINT" => {
                f.arity(&[4], "name, node, inlet list, outlet list")?;
                cards.joints.push(Joint {
                    line,
                    name: f.f[0].to_owned(),
                    node: f.int(1, "node")?,
                    inlets: f.f[2].to_owned(),
                    outlets: f.f[3].to_owned(),
                });
            }
            "JOINTINLET" | "JOINTOUTLET" => {
                if f.f.len() < 2 {
                    return Err(f.err("expected a name, a count and the segment IDs"));
                }
                let n = f.count(1, "number of segments")? as usize;
                f.arity(&[2 + n], "name, count and that many segment IDs")?;
                let segments = (0..n)
                    .map(|i| f.int(2 + i, "segment ID"))
                    .collect::<Result<Vec<_>, _>>()?;
                let list = (f.f[0].to_owned(), SegmentList { line, segments });
                if card == "JOINTINLET" {
                    cards.joint_inlets.push(list);
                } else {
                    cards.joint_outlets.push(list);
                }
            }
            "SEGMENT" => {
                f.arity(&[16], SEGMENT_FIELDS)?;
                cards.segments.push(Segment {
                    line,
                    name: f.f[0].to_owned(),
                    id: f.int(1, "segment ID")?,
                    length: f.num(2, "length")?,
                    elements: f.count(3, "elements")? as usize,
                    in_node: f.int(4, "inlet node")?,
                    out_node: f.int(5, "outlet node")?,
                    area_in: f.num(6, "inlet area")?,
                    area_out: f.num(7, "outlet area")?,
                    material: f.f[9].to_owned(),
                    loss: f.f[10].to_owned(),
                    upstream: f.int(12, "upstream segment")?,
                    outlet: f.f[14].to_owned(),
                    outlet_table: f.f[15].to_owned(),
                });
                f.num(8, "initial flow")?;
                f.num(11, "branch angle")?;
                f.int(13, "branch segment")?;
            }
            "MATERIAL" => {
                let kind = f.f.get(1).copied().unwrap_or("");
                let (k2, k3) = match kind {
                    "OLUFSEN" => {
                        f.arity(&[9], "name, OLUFSEN, density, viscosity, reference pressure, exponent, k1, k2, k3")?;
                        (f.num(7, "k2")?, f.num(8, "k3")?)
                    }
                    "LINEAR" => {
                        f.arity(&[7, 9], "name, LINEAR, density, viscosity, reference pressure, exponent, k1 (= E h / r0)")?;
                        (0.0, 0.0)
                    }
                    other => {
                        return Err(f.err(format!(
                            "material type `{other}` is not supported (OLUFSEN or LINEAR)"
                        )))
                    }
                };
                cards.materials.push(Material {
                    line,
                    name: f.f[0].to_owned(),
                    kind: kind.to_owned(),
                    density: f.num(2, "density")?,
                    viscosity: f.num(3, "viscosity")?,
                    p_ref: f.num(4, "reference pressure")?,
                    exponent: f.num(5, "exponent")?,
                    k1: f.num(6, "k1")?,
                    k2,
                    k3,
                });
            }
            "DATATABLE" => {
                f.arity(&[2], "name, type")?;
                if f.f[1] != "LIST" {
                    return Err(f.err(format!("table type `{}` is not supported (LIST)", f.f[1])));
                }
                table = Some(Table {
                    line,
                    name: f.f[0].to_owned(),
                    rows: Vec::new(),
                });
            }
            "ENDDATATABLE" => return Err(f.err("no DATATABLE is open")),
            "SOLVEROPTIONS" => {
                f.arity(&[9], "time step, steps between saves, steps, quadrature points, inlet table, inlet type, tolerance, formulation, stabilisation")?;
                if cards.solver.is_some() {
                    return Err(f.err("given twice"));
                }
                cards.solver = Some(SolverOptionsCard {
                    line,
                    time_step: f.num(0, "time step")?,
                    save_every: f.count(1, "steps between saves")?,
                    steps: f.count(2, "steps")?,
                    quadrature: f.count(3, "quadrature points")?,
                    inlet_table: f.f[4].to_owned(),
                    inlet_kind: f.f[5].to_owned(),
                    tolerance: f.num(6, "tolerance")?,
                    formulation: f.count(7, "formulation")?,
                    stabilisation: f.count(8, "stabilisation")?,
                });
            }
            "OUTPUT" => f.arity(&[1, 2], "format, VTK option")?,
            "INCLUDE" => {
                return Err(f.err("is not supported: merge the included file into this one"))
            }
            other => {
                return Err(SvError::at(line, format!("unknown card `{other}`")));
            }
        }
    }
    if let Some(t) = table {
        return Err(SvError::at(
            t.line,
            format!("DATATABLE {} has no ENDDATATABLE", t.name),
        ));
    }
    Ok(cards)
}
