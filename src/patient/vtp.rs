//! VMTK centerlines as VTK XML PolyData (`.vtp`), read into a [`Centerline`].
//!
//! Two stages. [`read_polydata`] reads the file as `vtkXMLPolyDataWriter` writes it — data
//! arrays `ascii`, `binary` (inline base64) or `appended` (base64), uncompressed or
//! `vtkZLibDataCompressor` blocks, `UInt32` or `UInt64` headers, little-endian — into points,
//! polylines and named point and cell arrays. [`from_vmtk`] then builds the tree from the
//! arrays `vmtkbranchextractor` adds: each cell is one tract of one centerline (`CenterlineIds`,
//! `TractIds`), tracts of one `GroupIds` are one branch (the first centerline's tract stands for
//! it), `Blanking` = 1 marks the bifurcation pieces between a branch and its children, and a
//! branch's parent is the group two tracts before it on the same centerline; without
//! `GroupIds`, the paths `vmtkcenterlines` writes are split where they part
//! ([`split_paths`]); SimVascular's centerlines (point arrays `BranchId` and `BifurcationId`)
//! by their branch ids ([`from_simvascular`]). The radius is
//! `MaximumInscribedSphereRadius`. Units: the file's, millimetres as vmtk writes them from a CT
//! image in mm. The bifurcation pieces are not part of any branch.

use std::collections::BTreeMap;
use std::io::Read;

use super::centerline::{Branch, Centerline, CenterlineError, Sample};
use crate::units::MM_M;

/// Why a `.vtp` file was refused.
#[derive(Debug, thiserror::Error)]
pub enum VtpError {
    /// Not XML, or not the PolyData layout.
    #[error("{0}")]
    Format(String),
    /// A data array that cannot be read.
    #[error("data array `{name}`: {reason}")]
    Array {
        /// The array's name.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// The tree the arrays describe is not one.
    #[error(transparent)]
    Tree(#[from] CenterlineError),
}

/// The content of a PolyData file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PolyData {
    /// Point coordinates.
    pub points: Vec<[f64; 3]>,
    /// Polylines, as point indices.
    pub lines: Vec<Vec<usize>>,
    /// Point data arrays by name (first component).
    pub point_data: BTreeMap<String, Vec<f64>>,
    /// Cell data arrays by name (first component), one value per line.
    pub cell_data: BTreeMap<String, Vec<f64>>,
}

fn format_err(reason: impl Into<String>) -> VtpError {
    VtpError::Format(reason.into())
}

/// Base64 decoded quantum by quantum, so that units encoded one after another (each with its
/// padding, as VTK writes a compressed array's header and its blocks) read as one byte stream.
struct Base64<'a> {
    chars: std::str::Bytes<'a>,
    pending: std::collections::VecDeque<u8>,
}

impl<'a> Base64<'a> {
    fn new(text: &'a str) -> Self {
        Base64 {
            chars: text.bytes(),
            pending: Default::default(),
        }
    }

    fn value(c: u8) -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        } as u32)
    }

    fn take(&mut self, n: usize) -> Result<Vec<u8>, String> {
        while self.pending.len() < n {
            let mut quad = [0u8; 4];
            for q in quad.iter_mut() {
                *q = self
                    .chars
                    .find(|c| !c.is_ascii_whitespace())
                    .ok_or("the base64 data end early")?;
            }
            let pad = quad.iter().rev().take_while(|c| **c == b'=').count();
            let mut v = 0u32;
            for &c in &quad[..4 - pad] {
                v = (v << 6)
                    | Self::value(c).ok_or_else(|| format!("`{}` is not base64", c as char))?;
            }
            v <<= 6 * pad as u32;
            let bytes = [(v >> 16) as u8, (v >> 8) as u8, v as u8];
            self.pending.extend(&bytes[..3 - pad]);
        }
        Ok(self.pending.drain(..n).collect())
    }
}

#[derive(Clone, Copy)]
struct Layout {
    header64: bool,
    zlib: bool,
}

fn uint(bytes: &[u8], header64: bool) -> u64 {
    if header64 {
        u64::from_le_bytes(bytes.try_into().expect("8 bytes"))
    } else {
        u64::from(u32::from_le_bytes(bytes.try_into().expect("4 bytes")))
    }
}

/// The raw bytes of one binary array from its base64 text.
fn binary_bytes(text: &str, layout: Layout) -> Result<Vec<u8>, String> {
    let mut b = Base64::new(text);
    let hs = if layout.header64 { 8 } else { 4 };
    if !layout.zlib {
        let n = uint(&b.take(hs)?, layout.header64) as usize;
        return b.take(n);
    }
    let head = b.take(3 * hs)?;
    let blocks = uint(&head[..hs], layout.header64) as usize;
    let block = uint(&head[hs..2 * hs], layout.header64) as usize;
    let last = uint(&head[2 * hs..], layout.header64) as usize;
    let sizes = b.take(blocks * hs)?;
    let mut out = Vec::with_capacity(blocks * block);
    for k in 0..blocks {
        let size = uint(&sizes[k * hs..(k + 1) * hs], layout.header64) as usize;
        let compressed = b.take(size)?;
        let expect = if k + 1 == blocks && last > 0 {
            last
        } else {
            block
        };
        let mut d = flate2::read::ZlibDecoder::new(&compressed[..]);
        let start = out.len();
        d.read_to_end(&mut out)
            .map_err(|e| format!("zlib block {k}: {e}"))?;
        if out.len() - start != expect {
            return Err(format!(
                "zlib block {k} holds {} bytes, its header says {expect}",
                out.len() - start
            ));
        }
    }
    Ok(out)
}

fn decode_values(bytes: &[u8], ty: &str) -> Result<Vec<f64>, String> {
    macro_rules! each {
        ($t:ty) => {
            bytes
                .chunks_exact(std::mem::size_of::<$t>())
                .map(|c| <$t>::from_le_bytes(c.try_into().expect("sized")) as f64)
                .collect()
        };
    }
    Ok(match ty {
        "Float32" => each!(f32),
        "Float64" => each!(f64),
        "Int8" => each!(i8),
        "UInt8" => each!(u8),
        "Int16" => each!(i16),
        "UInt16" => each!(u16),
        "Int32" => each!(i32),
        "UInt32" => each!(u32),
        "Int64" => each!(i64),
        "UInt64" => each!(u64),
        other => return Err(format!("type `{other}` is not supported")),
    })
}

/// Reads a `.vtp` file's text (see the module docs for the layouts read).
pub fn read_polydata(text: &str) -> Result<PolyData, VtpError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| format_err(format!("not XML: {e}")))?;
    let root = doc.root_element();
    if root.tag_name().name() != "VTKFile" || root.attribute("type") != Some("PolyData") {
        return Err(format_err(
            "not a VTK PolyData file (<VTKFile type=\"PolyData\">)",
        ));
    }
    if root.attribute("byte_order").unwrap_or("LittleEndian") != "LittleEndian" {
        return Err(format_err("big-endian data are not supported"));
    }
    let layout = Layout {
        header64: root.attribute("header_type") == Some("UInt64"),
        zlib: match root.attribute("compressor") {
            None => false,
            Some("vtkZLibDataCompressor") => true,
            Some(other) => {
                return Err(format_err(format!(
                    "compressor `{other}` is not supported (vtkZLibDataCompressor or none)"
                )))
            }
        },
    };
    let appended = root
        .children()
        .find(|n| n.has_tag_name("AppendedData"))
        .map(|n| -> Result<&str, VtpError> {
            if n.attribute("encoding") != Some("base64") {
                return Err(format_err(
                    "raw appended data are not supported: write the file with base64 encoding (vtkXMLWriter's default)",
                ));
            }
            let t = n.text().unwrap_or("");
            let start = t.find('_').ok_or_else(|| format_err("appended data without the `_` marker"))?;
            Ok(&t[start + 1..])
        })
        .transpose()?;
    let piece = root
        .descendants()
        .find(|n| n.has_tag_name("Piece"))
        .ok_or_else(|| format_err("no <Piece> in <PolyData>"))?;
    if root
        .descendants()
        .filter(|n| n.has_tag_name("Piece"))
        .count()
        > 1
    {
        return Err(format_err("more than one <Piece>: merge the pieces first"));
    }
    let read = |node: roxmltree::Node| -> Result<(String, usize, Vec<f64>), VtpError> {
        let name = node.attribute("Name").unwrap_or("").to_owned();
        let err = |reason: String| VtpError::Array {
            name: name.clone(),
            reason,
        };
        let ty = node
            .attribute("type")
            .ok_or_else(|| err("no `type`".into()))?;
        let comps: usize = node
            .attribute("NumberOfComponents")
            .unwrap_or("1")
            .parse()
            .map_err(|_| err("NumberOfComponents is not a number".into()))?;
        let values = match node.attribute("format").unwrap_or("ascii") {
            "ascii" => node
                .text()
                .unwrap_or("")
                .split_whitespace()
                .map(|v| {
                    v.parse::<f64>()
                        .map_err(|_| err(format!("`{v}` is not a number")))
                })
                .collect::<Result<Vec<_>, _>>()?,
            "binary" => decode_values(
                &binary_bytes(node.text().unwrap_or(""), layout).map_err(err)?,
                ty,
            )
            .map_err(err)?,
            "appended" => {
                let data = appended
                    .ok_or_else(|| err("format `appended` without <AppendedData>".into()))?;
                let offset: usize = node
                    .attribute("offset")
                    .and_then(|o| o.trim().parse().ok())
                    .ok_or_else(|| err("no `offset`".into()))?;
                let tail = data
                    .get(offset..)
                    .ok_or_else(|| err(format!("offset {offset} is past the data")))?;
                decode_values(&binary_bytes(tail, layout).map_err(err)?, ty).map_err(err)?
            }
            other => return Err(err(format!("format `{other}` is not supported"))),
        };
        Ok((name, comps, values))
    };
    let arrays = |tag: &str| -> Result<Vec<(String, usize, Vec<f64>)>, VtpError> {
        match piece.children().find(|n| n.has_tag_name(tag)) {
            None => Ok(Vec::new()),
            Some(n) => n
                .children()
                .filter(|c| c.has_tag_name("DataArray"))
                .map(read)
                .collect(),
        }
    };
    let count = |attr: &str| -> Result<usize, VtpError> {
        piece
            .attribute(attr)
            .unwrap_or("0")
            .trim()
            .parse()
            .map_err(|_| format_err(format!("<Piece> {attr} is not a number")))
    };
    let (n_points, n_lines) = (count("NumberOfPoints")?, count("NumberOfLines")?);
    let mut out = PolyData::default();
    let pts = arrays("Points")?;
    let (_, comps, xyz) = pts.first().ok_or_else(|| format_err("no <Points> array"))?;
    if *comps != 3 || xyz.len() != 3 * n_points {
        return Err(format_err(format!(
            "<Points> holds {} values in {comps} components, NumberOfPoints is {n_points}",
            xyz.len()
        )));
    }
    out.points = xyz.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let lines = arrays("Lines")?;
    let find = |name: &str| lines.iter().find(|a| a.0 == name).map(|a| &a.2);
    let (Some(conn), Some(offsets)) = (find("connectivity"), find("offsets")) else {
        return Err(format_err(
            "<Lines> needs the `connectivity` and `offsets` arrays",
        ));
    };
    if offsets.len() != n_lines {
        return Err(format_err(format!(
            "{} line offsets, NumberOfLines is {n_lines}",
            offsets.len()
        )));
    }
    let mut start = 0usize;
    for &end in offsets {
        let end = end as usize;
        let ids = conn
            .get(start..end)
            .ok_or_else(|| format_err("a line's offsets run past its connectivity"))?;
        if let Some(bad) = ids.iter().find(|&&i| i < 0.0 || i as usize >= n_points) {
            return Err(format_err(format!(
                "a line names point {bad}, the file has {n_points}"
            )));
        }
        out.lines.push(ids.iter().map(|&i| i as usize).collect());
        start = end;
    }
    for (tag, n, map) in [
        ("PointData", n_points, &mut out.point_data),
        ("CellData", n_lines, &mut out.cell_data),
    ] {
        for (name, comps, v) in arrays(tag)? {
            if v.len() != comps * n {
                return Err(VtpError::Array {
                    name,
                    reason: format!(
                        "holds {} values for {n} {}",
                        v.len(),
                        if tag == "PointData" {
                            "points"
                        } else {
                            "cells"
                        }
                    ),
                });
            }
            map.insert(name, v.iter().step_by(comps).copied().collect());
        }
    }
    Ok(out)
}

/// The tree of a `vmtkbranchextractor` output (see the module docs), lengths in millimetres.
pub fn from_vmtk(p: &PolyData) -> Result<Centerline, VtpError> {
    let radius = p
        .point_data
        .get("MaximumInscribedSphereRadius")
        .ok_or_else(|| {
            format_err(
                "no point array `MaximumInscribedSphereRadius`: the centerline has no radius",
            )
        })?;
    if p.point_data.contains_key("BranchId") {
        return from_simvascular(p, radius);
    }
    if !p.cell_data.contains_key("GroupIds") {
        return split_paths(p, radius);
    }
    let cell = |name: &str| {
        p.cell_data
            .get(name)
            .ok_or_else(|| format_err(format!("no cell array `{name}` beside `GroupIds`")))
    };
    let (cl, tract, group) = (cell("CenterlineIds")?, cell("TractIds")?, cell("GroupIds")?);
    let blank = p.cell_data.get("Blanking");
    let is_blank = |k: usize| blank.is_some_and(|b| b[k] != 0.0);
    // the cell standing for each group: the first centerline's
    let mut rep: BTreeMap<i64, usize> = BTreeMap::new();
    for k in 0..p.lines.len() {
        if is_blank(k) {
            continue;
        }
        let g = group[k] as i64;
        let e = rep.entry(g).or_insert(k);
        if cl[k] < cl[*e] {
            *e = k;
        }
    }
    let cell_at = |c: f64, t: f64| (0..p.lines.len()).find(|&k| cl[k] == c && tract[k] == t);
    let mut branches = Vec::new();
    for (&g, &k) in &rep {
        let label =
            u32::try_from(g).map_err(|_| format_err(format!("GroupIds {g} is negative")))?;
        // the parent: the group two tracts back (past the bifurcation piece), or one back when
        // the file has no bifurcation pieces
        let parent = if tract[k] <= 0.0 {
            None
        } else {
            let back = cell_at(cl[k], tract[k] - 1.0).ok_or_else(|| {
                format_err(format!(
                    "group {g}: centerline {} has no tract {}",
                    cl[k],
                    tract[k] - 1.0
                ))
            })?;
            let up = if is_blank(back) {
                cell_at(cl[k], tract[k] - 2.0).ok_or_else(|| {
                    format_err(format!(
                        "group {g}: no branch before the bifurcation on centerline {}",
                        cl[k]
                    ))
                })?
            } else {
                back
            };
            Some(u32::try_from(group[up] as i64).map_err(|_| format_err("negative GroupIds"))?)
        };
        let ids = &p.lines[k];
        let (pts, arcs) = polyline(p, ids);
        let radii: Vec<f64> = ids.iter().map(|&i| radius[i]).collect();
        let samples = samples(&pts, &arcs, &radii, 0.0, f64::INFINITY);
        branches.push(Branch {
            id: label,
            parent,
            samples,
        });
    }
    Ok(Centerline::new(branches)?)
}

/// The tree of a SimVascular centerline file: the point arrays `BranchId` (a branch per id
/// ≥ 0; −1 on the bifurcation points, which belong to no branch) and `BifurcationId`; the
/// polylines the whole paths from the inlet (the first polyline's first point), their shared
/// points merged by coordinates. A branch's points are ordered by their graph distance from the
/// inlet; its parent is the branch reached walking back from its first point through the
/// bifurcation points.
fn from_simvascular(p: &PolyData, radius: &[f64]) -> Result<Centerline, VtpError> {
    let branch = &p.point_data["BranchId"];
    // one node per distinct position (the paths of a merged file share their points; a file
    // written path by path repeats them)
    let mut node_of = vec![0usize; p.points.len()];
    let mut nodes: Vec<usize> = Vec::new();
    let mut by_pos: BTreeMap<[u64; 3], usize> = BTreeMap::new();
    for (i, x) in p.points.iter().enumerate() {
        let key = x.map(f64::to_bits);
        node_of[i] = *by_pos.entry(key).or_insert_with(|| {
            nodes.push(i);
            nodes.len() - 1
        });
    }
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); nodes.len()];
    for line in &p.lines {
        for w in line.windows(2) {
            let (a, b) = (node_of[w[0]], node_of[w[1]]);
            if a != b && !adj[a].contains(&b) {
                adj[a].push(b);
                adj[b].push(a);
            }
        }
    }
    let inlet = p
        .lines
        .first()
        .and_then(|l| l.first())
        .map(|&i| node_of[i])
        .ok_or_else(|| format_err("no polyline"))?;
    // breadth-first from the inlet: distance (in edges) and predecessor of every node
    let mut dist = vec![usize::MAX; nodes.len()];
    let mut pred = vec![usize::MAX; nodes.len()];
    dist[inlet] = 0;
    let mut queue = std::collections::VecDeque::from([inlet]);
    while let Some(n) = queue.pop_front() {
        for &m in &adj[n] {
            if dist[m] == usize::MAX {
                dist[m] = dist[n] + 1;
                pred[m] = n;
                queue.push_back(m);
            }
        }
    }
    let id_of = |n: usize| branch[nodes[n]];
    let mut members: BTreeMap<i64, Vec<usize>> = BTreeMap::new();
    for (n, &d) in dist.iter().enumerate() {
        let b = id_of(n);
        if b >= 0.0 && d != usize::MAX {
            members.entry(b as i64).or_default().push(n);
        }
    }
    let mut branches = Vec::new();
    for (&b, list) in &mut members {
        list.sort_by_key(|&n| dist[n]);
        let label = u32::try_from(b).map_err(|_| format_err(format!("BranchId {b} too large")))?;
        let mut up = pred[list[0]];
        while up != usize::MAX && id_of(up) < 0.0 {
            up = pred[up];
        }
        let parent = (up != usize::MAX).then(|| id_of(up) as u32);
        let ids: Vec<usize> = list.iter().map(|&n| nodes[n]).collect();
        let (pts, arcs) = polyline(p, &ids);
        let radii: Vec<f64> = ids.iter().map(|&i| radius[i]).collect();
        branches.push(Branch {
            id: label,
            parent,
            samples: samples(&pts, &arcs, &radii, 0.0, f64::INFINITY),
        });
    }
    Ok(Centerline::new(branches)?)
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The points of the polyline `ids` and their arc lengths from its first (the file's units).
fn polyline(p: &PolyData, ids: &[usize]) -> (Vec<[f64; 3]>, Vec<f64>) {
    let pts: Vec<[f64; 3]> = ids.iter().map(|&i| p.points[i]).collect();
    let mut s = 0.0;
    let arcs = (0..pts.len())
        .map(|j| {
            if j > 0 {
                s += distance(pts[j - 1], pts[j]);
            }
            s
        })
        .collect();
    (pts, arcs)
}

/// The samples of a polyline with arc lengths in [`from`, `to`], arc length counted from
/// `from`, millimetres to metres.
fn samples(pts: &[[f64; 3]], arcs: &[f64], radii: &[f64], from: f64, to: f64) -> Vec<Sample> {
    pts.iter()
        .zip(arcs)
        .zip(radii)
        .filter(|((_, s), _)| **s >= from && **s <= to)
        .map(|((x, s), r)| Sample {
            s: (s - from) * MM_M,
            x: x.map(|c| c * MM_M),
            r: r * MM_M,
        })
        .collect()
}

/// Distance from `x` to the polyline through `pts`.
fn to_polyline(x: [f64; 3], pts: &[[f64; 3]]) -> f64 {
    pts.windows(2).fold(f64::INFINITY, |m, w| {
        let d = [w[1][0] - w[0][0], w[1][1] - w[0][1], w[1][2] - w[0][2]];
        let len2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let t = if len2 > 0.0 {
            ((0..3).map(|i| (x[i] - w[0][i]) * d[i]).sum::<f64>() / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        m.min(distance(
            x,
            [w[0][0] + t * d[0], w[0][1] + t * d[1], w[0][2] + t * d[2]],
        ))
    })
}

/// Centerlines `vmtkcenterlines` wrote, not split into branches: each cell a whole path from
/// the common inlet to one outlet. Two paths share their way while each point of one lies
/// within half the local radius of the other; the shared stretch of a set of paths is a branch,
/// and the paths that go on together past it form each child ([`from_vmtk`]'s branch labels are
/// then 0, 1, … depth first). Where a path leaves the others inside a bifurcation depends on
/// that half-radius rule: the parent takes the first part of each bifurcation.
fn split_paths(p: &PolyData, radius: &[f64]) -> Result<Centerline, VtpError> {
    let (shapes, arcs): (Vec<Vec<[f64; 3]>>, Vec<Vec<f64>>) =
        p.lines.iter().map(|ids| polyline(p, ids)).unzip();
    let radii: Vec<Vec<f64>> = p
        .lines
        .iter()
        .map(|ids| ids.iter().map(|&i| radius[i]).collect())
        .collect();
    if shapes.iter().any(|q| q.len() < 2) {
        return Err(format_err("a centerline has fewer than two points"));
    }
    for (k, q) in shapes.iter().enumerate().skip(1) {
        if distance(q[0], shapes[0][0]) > 0.5 * radii[0][0] {
            return Err(format_err(format!(
                "centerline {k} does not start at centerline 0's inlet: the paths must share one inlet"
            )));
        }
    }
    // shared[a][b]: the arc length along a at which a leaves b
    let n = shapes.len();
    let mut shared = vec![vec![f64::INFINITY; n]; n];
    for a in 0..n {
        for b in 0..n {
            if a != b {
                let leave = (0..shapes[a].len())
                    .find(|&i| to_polyline(shapes[a][i], &shapes[b]) > 0.5 * radii[a][i]);
                shared[a][b] = leave.map_or(f64::INFINITY, |i| arcs[a][i]);
            }
        }
    }
    let mut branches = Vec::new();
    // (the paths, the arc length along the first where the branch starts, its parent)
    let mut todo: Vec<(Vec<usize>, f64, Option<u32>)> = vec![((0..n).collect(), 0.0, None)];
    while let Some((set, from, parent)) = todo.pop() {
        let a = set[0];
        let end = set[1..]
            .iter()
            .map(|&b| shared[a][b])
            .fold(f64::INFINITY, f64::min);
        let id = branches.len() as u32;
        branches.push(Branch {
            id,
            parent,
            samples: samples(&shapes[a], &arcs[a], &radii[a], from, end),
        });
        if set.len() == 1 {
            continue;
        }
        // the children: the paths that still go together past `end`
        let mut left = set;
        let mut groups = Vec::new();
        while let Some(first) = left.first().copied() {
            let (group, rest): (Vec<usize>, Vec<usize>) = left
                .iter()
                .partition(|&&b| b == first || shared[first][b] > end + 1e-9);
            groups.push(group);
            left = rest;
        }
        // where the children start: each at its first path's point nearest the split
        let split = arcs[a]
            .iter()
            .position(|&s| s >= end)
            .map_or(shapes[a][shapes[a].len() - 1], |i| shapes[a][i]);
        for g in groups.into_iter().rev() {
            let b = g[0];
            let nearest = (0..shapes[b].len())
                .min_by(|&x, &y| {
                    distance(shapes[b][x], split).total_cmp(&distance(shapes[b][y], split))
                })
                .expect("two points at least");
            todo.push((g, arcs[b][nearest], Some(id)));
        }
    }
    Ok(Centerline::new(branches)?)
}

/// Reads a vmtk centerline file (`read_polydata`, then `from_vmtk`).
pub fn parse_vtp(text: &str) -> Result<Centerline, VtpError> {
    from_vmtk(&read_polydata(text)?)
}
