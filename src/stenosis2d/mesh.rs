//! Body-fitted structured mesh of the (r, z) half-plane section, cut into P2 triangles.
//!
//! A mapped grid of `nz × nr` quadrilaterals follows the wall: vertex column `i` sits at `z_i`,
//! vertex row `j` at `r = η_j R(z_i)` with η clustered towards the wall. Each quad is cut along
//! the diagonal (i, j)–(i+1, j+1). The P2 nodes form the `(2nz+1) × (2nr+1)` grid of vertices and
//! edge midpoints, placed at the true midpoints so the triangles are straight-sided (affine): the
//! wall is resolved by its vertices only. Boundaries are topological: row 0 is the axis, row
//! `2nr` the wall, column 0 the inlet, column `2nz` the outlet.
//!
//! Two axial layouts ([`MeshSpec`]):
//! - [`GradedSpec`], the default: a target cell size h(z) that is smallest over the lesion (and
//!   at least `wall_points_per_ripple` wall vertices per ripple wavelength of an irregular
//!   lesion), grows geometrically away from it, is capped in the jet downstream, and the
//!   vertices equidistributed in ∫dz/h. `refinement` scales every count, so three refinements
//!   of one spec are a systematic family for Richardson extrapolation (`docs/grid-convergence.md`).
//! - [`UniformSpec`] (the levels 0–6): uniform `cells_per_d` per diameter from 1.5 D before to
//!   8 D after the lesion centre, growing geometrically (ratio 1.05) outside — the layout of the
//!   scikit-fem reference.

use super::geometry::{LesionShape, Vessel};
use serde::Serialize;

/// Mesh resolution: the graded default or the uniform reference layout.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "layout", rename_all = "snake_case")]
pub enum MeshSpec {
    /// Graded to the lesion and its jet (the default).
    Graded(GradedSpec),
    /// Uniform refined zone (the reference layout, levels 0–6).
    Uniform(UniformSpec),
}

impl Default for MeshSpec {
    fn default() -> Self {
        MeshSpec::Graded(GradedSpec::default())
    }
}

/// The graded layout: cells where the lesion and its jet are.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GradedSpec {
    /// Axial cells per diameter over the lesion (≥ 4).
    pub lesion_cells_per_d: f64,
    /// Wall vertices per ripple wavelength Ls/N of an irregular lesion (≥ 8: fewer
    /// underestimates the irregular effect severalfold).
    pub wall_points_per_ripple: f64,
    /// Axial cells per diameter at least, in the jet zone past the lesion (≥ 1).
    pub jet_cells_per_d: f64,
    /// Length of the jet zone past the lesion end, in diameters (≥ 0).
    pub jet_d: f64,
    /// Largest axial cell anywhere, in diameters (> 0, ≤ 5).
    pub max_cell_d: f64,
    /// Geometric growth ratio of neighbouring axial cells away from the lesion (1 < g ≤ 1.5).
    pub growth: f64,
    /// Radial cells from axis to wall (≥ 2).
    pub radial_cells: u32,
    /// Wall clustering β of the radial map η = tanh(βξ)/tanh(β) (0 = uniform, ≤ 3).
    pub wall_clustering: f64,
    /// Multiplies every cell count, axial and radial (in [0.25, 8]; 1 is the default
    /// resolution, the grid study uses 1, 1.5 and 2.25).
    pub refinement: f64,
}

impl Default for GradedSpec {
    /// The default resolution, chosen by the grid study of `docs/grid-convergence.md`: the
    /// lesion's axial resolution dominates the ΔP error (at 70 % diameter, 16 → 32 cells/D
    /// moved ΔP by 1.2 %, the jet and radial counts by < 0.1 % each for a smooth lesion), the
    /// ripple of an irregular one needs ≫ 8 points per wavelength and 16 radial cells.
    fn default() -> Self {
        GradedSpec {
            lesion_cells_per_d: 40.0,
            wall_points_per_ripple: 32.0,
            jet_cells_per_d: 3.0,
            jet_d: 10.0,
            max_cell_d: 1.0,
            growth: 1.12,
            radial_cells: 16,
            wall_clustering: 1.0,
            refinement: 1.0,
        }
    }
}

/// The uniform reference layout.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct UniformSpec {
    /// Axial cells per diameter in the refined zone (≥ 1).
    pub cells_per_d: u32,
    /// Radial cells from axis to wall (≥ 2).
    pub radial_cells: u32,
    /// Geometric growth ratio of the axial cells outside the refined zone (1 ≤ g ≤ 1.5).
    pub growth: f64,
    /// Wall clustering β of the radial map η = tanh(βξ)/tanh(β) (0 = uniform, ≤ 3).
    pub wall_clustering: f64,
    /// Refined zone start relative to the lesion centre, in diameters (≤ 0).
    pub refine_from_d: f64,
    /// Refined zone end relative to the lesion centre, in diameters (≥ 0).
    pub refine_to_d: f64,
}

/// Why a mesh spec or mesh is not usable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// A parameter is outside its range.
    #[error("mesh.{field} must be {constraint}, got {value}")]
    Param {
        /// The field.
        field: &'static str,
        /// The constraint.
        constraint: &'static str,
        /// Its value.
        value: f64,
    },
    /// An element is inverted or degenerate.
    #[error("mesh quality: element {element} has non-positive area {area:e} m² at z = {z} m")]
    Degenerate {
        /// Element index.
        element: usize,
        /// Its signed area [m²].
        area: f64,
        /// Its axial position [m].
        z: f64,
    },
}

fn param(field: &'static str, constraint: &'static str, value: f64) -> Result<(), MeshError> {
    Err(MeshError::Param {
        field,
        constraint,
        value,
    })
}

/// The radial fractions η_j = tanh(βξ_j)/tanh(β), ξ_j = j/nr (uniform for β → 0).
fn radial_map(nr: usize, beta: f64) -> Vec<f64> {
    (0..=nr)
        .map(|j| {
            let xi = j as f64 / nr as f64;
            if beta < 1e-6 {
                xi
            } else {
                (beta * xi).tanh() / beta.tanh()
            }
        })
        .collect()
}

impl MeshSpec {
    /// The uniform reference layout at a documented level (see [`UniformSpec::level`]).
    pub fn level(level: u32) -> MeshSpec {
        MeshSpec::Uniform(UniformSpec::level(level))
    }

    /// Checks every field that does not depend on the vessel.
    pub fn validate(&self) -> Result<(), MeshError> {
        match self {
            MeshSpec::Graded(g) => g.validate(),
            MeshSpec::Uniform(u) => u.validate(),
        }
    }

    /// The same layout with every cell count multiplied by `factor` (the grid study's family).
    pub fn refined(&self, factor: f64) -> MeshSpec {
        match *self {
            MeshSpec::Graded(g) => MeshSpec::Graded(GradedSpec {
                refinement: g.refinement * factor,
                ..g
            }),
            MeshSpec::Uniform(u) => MeshSpec::Uniform(UniformSpec {
                cells_per_d: ((u.cells_per_d as f64 * factor).round() as u32).max(1),
                radial_cells: ((u.radial_cells as f64 * factor).round() as u32).max(2),
                ..u
            }),
        }
    }
}

impl GradedSpec {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), MeshError> {
        let g = self;
        if !(g.lesion_cells_per_d >= 4.0 && g.lesion_cells_per_d <= 1000.0) {
            return param("lesion_cells_per_d", "in [4, 1000]", g.lesion_cells_per_d);
        }
        if !(g.wall_points_per_ripple >= 8.0 && g.wall_points_per_ripple <= 1000.0) {
            return param(
                "wall_points_per_ripple",
                "in [8, 1000] (fewer underestimates the irregular effect)",
                g.wall_points_per_ripple,
            );
        }
        if !(g.jet_cells_per_d >= 1.0 && g.jet_cells_per_d <= g.lesion_cells_per_d) {
            return param(
                "jet_cells_per_d",
                "in [1, lesion_cells_per_d]",
                g.jet_cells_per_d,
            );
        }
        if !(g.jet_d >= 0.0 && g.jet_d <= 1000.0) {
            return param("jet_d", "in [0, 1000]", g.jet_d);
        }
        if !(g.max_cell_d > 0.0 && g.max_cell_d <= 5.0) {
            return param("max_cell_d", "in (0, 5]", g.max_cell_d);
        }
        if !(g.growth > 1.0 && g.growth <= 1.5) {
            return param("growth", "in (1, 1.5]", g.growth);
        }
        if g.radial_cells < 2 || g.radial_cells > 1000 {
            return param("radial_cells", "in [2, 1000]", g.radial_cells as f64);
        }
        if !(0.0..=3.0).contains(&g.wall_clustering) {
            return param("wall_clustering", "in [0, 3]", g.wall_clustering);
        }
        if !(0.25..=8.0).contains(&g.refinement) {
            return param("refinement", "in [0.25, 8]", g.refinement);
        }
        Ok(())
    }

    /// The axial span [z0, z1] of the lesion [m]: the cosine envelope, or for a table the
    /// stretch narrower than 98 % of the larger end radius.
    fn lesion_span(vessel: &Vessel) -> (f64, f64) {
        match &vessel.shape {
            LesionShape::Table(t) => {
                let z0 = t[0].0;
                let r_ref = t[0].1.max(t[t.len() - 1].1);
                let inside: Vec<f64> = t
                    .iter()
                    .filter(|p| p.1 < 0.98 * r_ref)
                    .map(|p| p.0 - z0)
                    .collect();
                match (inside.first(), inside.last()) {
                    (Some(&a), Some(&b)) => (a, b),
                    _ => {
                        let zc = vessel.lesion_centre();
                        (zc, zc)
                    }
                }
            }
            _ => {
                let zc = vessel.lesion_centre();
                (
                    zc - 0.5 * vessel.lesion_length,
                    zc + 0.5 * vessel.lesion_length,
                )
            }
        }
    }

    /// The target axial cell size over the lesion [m], before `refinement`.
    pub fn lesion_cell(&self, vessel: &Vessel) -> f64 {
        let d = vessel.diameter();
        let mut h = d / self.lesion_cells_per_d;
        if let LesionShape::Irregular { ripples, .. } = vessel.shape {
            if ripples > 0 {
                h = h.min(vessel.lesion_length / ripples as f64 / self.wall_points_per_ripple);
            }
        }
        h
    }

    /// The target axial cell size h(z) [m] before `refinement`, its vessel-dependent constants
    /// (the lesion span, the lesion, jet and largest cells) computed once.
    fn cell_size(&self, vessel: &Vessel) -> impl Fn(f64) -> f64 {
        let d = vessel.diameter();
        let (a, b) = GradedSpec::lesion_span(vessel);
        let h0 = self.lesion_cell(vessel);
        let hmax = self.max_cell_d * d;
        let hjet = (d / self.jet_cells_per_d).min(hmax).max(h0);
        let rate = self.growth - 1.0;
        let zjet = b + self.jet_d * d;
        move |z| {
            if z < a {
                (h0 + rate * (a - z)).min(hmax)
            } else if z <= b {
                h0
            } else if z <= zjet {
                (h0 + rate * (z - b)).min(hjet)
            } else {
                ((h0 + rate * (z - b)).min(hjet) + rate * (z - zjet)).min(hmax)
            }
        }
    }

    /// Axial vertex positions [m]: the cells equidistributed in ∫dz/h(z), their count
    /// `refinement` × that integral, rounded up.
    pub fn axial_vertices(&self, vessel: &Vessel) -> Vec<f64> {
        let l = vessel.length();
        let m = 20_000;
        let dz = l / m as f64;
        // cumulative ∫ dz/h, trapezoidal on a fine sampling
        let h = self.cell_size(vessel);
        let mut cum = vec![0.0; m + 1];
        let mut prev = 1.0 / h(0.0);
        for k in 1..=m {
            let w = 1.0 / h(k as f64 * dz);
            cum[k] = cum[k - 1] + 0.5 * (prev + w) * dz;
            prev = w;
        }
        let total = cum[m];
        let n = ((self.refinement * total).ceil() as usize).max(1);
        let mut z = Vec::with_capacity(n + 1);
        z.push(0.0);
        let mut k = 0;
        for i in 1..n {
            let target = total * i as f64 / n as f64;
            while cum[k + 1] < target {
                k += 1;
            }
            let f = (target - cum[k]) / (cum[k + 1] - cum[k]);
            z.push((k as f64 + f) * dz);
        }
        z.push(l);
        z
    }

    /// The radial fractions.
    pub fn radial_map(&self) -> Vec<f64> {
        let nr = ((self.radial_cells as f64 * self.refinement).round() as usize).max(2);
        radial_map(nr, self.wall_clustering)
    }
}

impl UniformSpec {
    /// The documented resolution levels: 0 (5/D, 6 radial), 1 (10/D, 12), 2 (20/D, 24 — the
    /// reference `n20_24`), 3 (40/D, 40 — the reference `n40_40`), 4 (60/D, 56); higher levels
    /// keep growing by 1.5×.
    pub fn level(level: u32) -> UniformSpec {
        let (cells_per_d, radial_cells) = match level {
            0 => (5, 6),
            1 => (10, 12),
            2 => (20, 24),
            3 => (40, 40),
            4 => (60, 56),
            l => {
                let f = 1.5f64.powi(l as i32 - 4);
                ((60.0 * f) as u32, (56.0 * f) as u32)
            }
        };
        UniformSpec {
            cells_per_d,
            radial_cells,
            growth: 1.05,
            wall_clustering: 1.0,
            refine_from_d: -1.5,
            refine_to_d: 8.0,
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), MeshError> {
        if self.cells_per_d < 1 {
            return param("cells_per_d", "≥ 1", self.cells_per_d as f64);
        }
        if self.radial_cells < 2 {
            return param("radial_cells", "≥ 2", self.radial_cells as f64);
        }
        if !(1.0..=1.5).contains(&self.growth) {
            return param("growth", "in [1, 1.5]", self.growth);
        }
        if !(0.0..=3.0).contains(&self.wall_clustering) {
            return param("wall_clustering", "in [0, 3]", self.wall_clustering);
        }
        if !(self.refine_from_d <= 0.0) {
            return param("refine_from_d", "≤ 0", self.refine_from_d);
        }
        if !(self.refine_to_d >= 0.0) {
            return param("refine_to_d", "≥ 0", self.refine_to_d);
        }
        Ok(())
    }

    /// Axial vertex positions [m].
    pub fn axial_vertices(&self, vessel: &Vessel) -> Vec<f64> {
        let spec = self;
        let d = vessel.diameter();
        let l = vessel.length();
        let zc = vessel.lesion_centre();
        let h = d / spec.cells_per_d as f64;
        let a = (zc + spec.refine_from_d * d).clamp(0.0, l);
        let b = (zc + spec.refine_to_d * d).clamp(0.0, l);
        let n_fine = (((b - a) / h).round() as usize).max(1);
        let mut z = vec![0.0];
        let mut up = graded(a, h, spec.growth);
        up.reverse();
        for c in up {
            let last = z[z.len() - 1];
            z.push(last + c);
        }
        z.pop();
        z.push(a);
        if b > a {
            for k in 1..=n_fine {
                z.push(a + (b - a) * k as f64 / n_fine as f64);
            }
        }
        for c in graded(l - b, (b - a) / n_fine as f64, spec.growth) {
            let last = z[z.len() - 1];
            z.push(last + c);
        }
        let last = z.len() - 1;
        z[last] = l;
        z.dedup_by(|x, y| (*x - *y).abs() < 1e-12 * l);
        z
    }

    /// The radial fractions.
    pub fn radial_map(&self) -> Vec<f64> {
        radial_map(self.radial_cells as usize, self.wall_clustering)
    }
}

/// Mesh quality figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeshQuality {
    /// Smallest interior angle of any triangle [degrees].
    pub min_angle_deg: f64,
    /// Largest ratio longest edge / shortest altitude.
    pub max_aspect: f64,
}

/// A P2 triangle mesh of the vessel section.
#[derive(Debug, Clone)]
pub struct Mesh {
    /// Axial cells.
    pub nz: usize,
    /// Radial cells.
    pub nr: usize,
    /// Node coordinates (r, z) [m], node index `i (2nr+1) + j`.
    pub nodes: Vec<[f64; 2]>,
    /// Triangles: 3 vertex nodes (counter-clockwise in (r, z)) then the edge midpoints
    /// (v1v2, v2v0, v0v1).
    pub elements: Vec<[usize; 6]>,
    /// Pressure (vertex) index of each node, `usize::MAX` for edge midpoints.
    pub vertex_index: Vec<usize>,
    /// Number of vertices.
    pub n_vertices: usize,
    /// Axial vertex positions z_i [m].
    pub z_vertices: Vec<f64>,
    /// Quality figures.
    pub quality: MeshQuality,
}

fn graded(len: f64, h0: f64, growth: f64) -> Vec<f64> {
    // cell sizes growing from h0, scaled to fill `len` exactly
    if len <= 0.0 {
        return Vec::new();
    }
    let mut cells = Vec::new();
    let mut h = h0;
    let mut sum = 0.0;
    while sum < len * (1.0 - 1e-9) {
        cells.push(h);
        sum += h;
        h *= growth;
    }
    cells.iter().map(|c| c * len / sum).collect()
}

impl Mesh {
    /// Builds the mesh for `vessel` at resolution `spec` and checks its quality.
    pub fn build(vessel: &Vessel, spec: &MeshSpec) -> Result<Mesh, MeshError> {
        spec.validate()?;
        let (z, eta) = match spec {
            MeshSpec::Graded(g) => (g.axial_vertices(vessel), g.radial_map()),
            MeshSpec::Uniform(u) => (u.axial_vertices(vessel), u.radial_map()),
        };
        Mesh::from_axes(vessel, z, &eta)
    }

    /// The mesh on axial vertex positions `z` (increasing, from 0 to L) and radial fractions
    /// `eta` (increasing, from 0 at the axis to 1 at the wall).
    pub fn from_axes(vessel: &Vessel, z: Vec<f64>, eta: &[f64]) -> Result<Mesh, MeshError> {
        let nz = z.len() - 1;
        let nr = eta.len() - 1;
        let nj = 2 * nr + 1;
        let ni = 2 * nz + 1;
        let mut nodes = vec![[0.0; 2]; ni * nj];
        let mut vertex_index = vec![usize::MAX; ni * nj];
        let mut nv = 0;
        for i in 0..=nz {
            let rw = vessel.wall_radius(z[i]);
            for (j, e) in eta.iter().enumerate() {
                let n = (2 * i) * nj + 2 * j;
                nodes[n] = [e * rw, z[i]];
                vertex_index[n] = nv;
                nv += 1;
            }
        }
        // midpoints: average of the two vertices of the edge they sit on
        let mid = |nodes: &mut Vec<[f64; 2]>, n: usize, a: usize, b: usize| {
            nodes[n] = [
                0.5 * (nodes[a][0] + nodes[b][0]),
                0.5 * (nodes[a][1] + nodes[b][1]),
            ];
        };
        let id = |i: usize, j: usize| i * nj + j;
        for i in 0..ni {
            for j in 0..nj {
                match (i % 2, j % 2) {
                    (0, 0) => {}
                    (0, 1) => mid(&mut nodes, id(i, j), id(i, j - 1), id(i, j + 1)),
                    (1, 0) => mid(&mut nodes, id(i, j), id(i - 1, j), id(i + 1, j)),
                    _ => mid(&mut nodes, id(i, j), id(i - 1, j - 1), id(i + 1, j + 1)),
                }
            }
        }
        let mut elements = Vec::with_capacity(2 * nz * nr);
        for ic in 0..nz {
            for jc in 0..nr {
                let (i, j) = (2 * ic, 2 * jc);
                // (r, z) axes: r along j, z along i. Counter-clockwise in (r, z):
                // lower triangle: (i,j), (i,j+2), (i+2,j+2)
                let (v0, v1, v2) = (id(i, j), id(i, j + 2), id(i + 2, j + 2));
                elements.push([v0, v1, v2, id(i + 1, j + 2), id(i + 1, j + 1), id(i, j + 1)]);
                // upper triangle: (i,j), (i+2,j+2), (i+2,j)
                let (v0, v1, v2) = (id(i, j), id(i + 2, j + 2), id(i + 2, j));
                elements.push([v0, v1, v2, id(i + 2, j + 1), id(i + 1, j), id(i + 1, j + 1)]);
            }
        }
        let mut min_angle = f64::INFINITY;
        let mut max_aspect: f64 = 0.0;
        for (k, e) in elements.iter().enumerate() {
            let p = [nodes[e[0]], nodes[e[1]], nodes[e[2]]];
            let area = 0.5
                * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1])
                    - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]));
            if !(area > 0.0) {
                return Err(MeshError::Degenerate {
                    element: k,
                    area,
                    z: p[0][1],
                });
            }
            let len =
                |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            let l = [len(p[1], p[2]), len(p[2], p[0]), len(p[0], p[1])];
            let lmax = l.iter().cloned().fold(0.0, f64::max);
            max_aspect = max_aspect.max(lmax * lmax / (2.0 * area));
            for t in 0..3 {
                let (a, b, c) = (l[t], l[(t + 1) % 3], l[(t + 2) % 3]);
                let cos = ((b * b + c * c - a * a) / (2.0 * b * c)).clamp(-1.0, 1.0);
                min_angle = min_angle.min(cos.acos().to_degrees());
            }
        }
        let z_vertices = z;
        Ok(Mesh {
            nz,
            nr,
            nodes,
            elements,
            vertex_index,
            n_vertices: nv,
            z_vertices,
            quality: MeshQuality {
                min_angle_deg: min_angle,
                max_aspect,
            },
        })
    }

    /// Node index of grid position (i, j), 0 ≤ i ≤ 2nz, 0 ≤ j ≤ 2nr.
    pub fn node(&self, i: usize, j: usize) -> usize {
        i * (2 * self.nr + 1) + j
    }

    /// Nodes on the inlet (z = 0), from axis to wall.
    pub fn inlet_nodes(&self) -> impl Iterator<Item = usize> + '_ {
        (0..=2 * self.nr).map(move |j| self.node(0, j))
    }

    /// Nodes on the outlet (z = L), from axis to wall.
    pub fn outlet_nodes(&self) -> impl Iterator<Item = usize> + '_ {
        (0..=2 * self.nr).map(move |j| self.node(2 * self.nz, j))
    }

    /// Nodes on the wall, inlet to outlet.
    pub fn wall_nodes(&self) -> impl Iterator<Item = usize> + '_ {
        (0..=2 * self.nz).map(move |i| self.node(i, 2 * self.nr))
    }

    /// Nodes on the axis, inlet to outlet.
    pub fn axis_nodes(&self) -> impl Iterator<Item = usize> + '_ {
        (0..=2 * self.nz).map(move |i| self.node(i, 0))
    }

    /// Number of triangles.
    pub fn cells(&self) -> usize {
        self.elements.len()
    }

    /// The element containing (r, z) and the barycentric coordinates there, if inside.
    pub fn locate(&self, r: f64, z: f64) -> Option<(usize, [f64; 3])> {
        let zs = &self.z_vertices;
        let ic = zs.partition_point(|&x| x <= z).clamp(1, self.nz) - 1;
        for jc in 0..self.nr {
            for t in 0..2 {
                let k = 2 * (ic * self.nr + jc) + t;
                let e = &self.elements[k];
                let lam = self.barycentric(e, r, z);
                if lam.iter().all(|&l| l >= -1e-10) {
                    return Some((k, lam));
                }
            }
        }
        None
    }

    fn barycentric(&self, e: &[usize; 6], r: f64, z: f64) -> [f64; 3] {
        let p = [self.nodes[e[0]], self.nodes[e[1]], self.nodes[e[2]]];
        let det =
            (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
        let l1 = ((r - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (z - p[0][1])) / det;
        let l2 = ((p[1][0] - p[0][0]) * (z - p[0][1]) - (r - p[0][0]) * (p[1][1] - p[0][1])) / det;
        [1.0 - l1 - l2, l1, l2]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stenosis2d::geometry::{LesionShape, SeverityKind};

    fn varghese() -> Vessel {
        Vessel {
            radius: 0.5,
            outlet_radius: 0.5,
            upstream: 2.0,
            lesion_length: 2.0,
            downstream: 19.0,
            severity: 0.75,
            severity_kind: SeverityKind::Area,
            shape: LesionShape::Cosine,
        }
    }

    /// A table lesion (the cosine profile sampled every 0.1 mm) gets its finest cells where the
    /// table narrows below 98 % of its end radii, as the cosine lesion gets them over its
    /// envelope: the smallest axial cell of both meshes is the lesion cell D/40 (to the
    /// equidistribution's rounding), and both have it at the throat.
    #[test]
    fn graded_table_lesion_is_refined_where_it_narrows() {
        let cosine = Vessel {
            radius: 1.5e-3,
            outlet_radius: 1.5e-3,
            upstream: 15e-3,
            lesion_length: 6e-3,
            downstream: 30e-3,
            severity: 0.5,
            severity_kind: SeverityKind::Area,
            shape: LesionShape::Cosine,
        };
        let l = cosine.length();
        let table: Vec<(f64, f64)> = (0..=(l / 1e-4).round() as usize)
            .map(|k| {
                let z = (k as f64 * 1e-4).min(l);
                (z, cosine.wall_radius(z))
            })
            .collect();
        let tabled = Vessel {
            shape: LesionShape::Table(table),
            ..cosine.clone()
        };
        let g = GradedSpec::default();
        for v in [&cosine, &tabled] {
            let z = g.axial_vertices(v);
            let (k, h) = z
                .windows(2)
                .enumerate()
                .map(|(k, w)| (k, w[1] - w[0]))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            let d = v.diameter();
            assert!((h - d / 40.0).abs() < 0.05 * d / 40.0, "{h}");
            let zc = v.lesion_centre();
            let near = z.iter().any(|&x| (x - zc).abs() < 0.5 * d);
            assert!(near && (z[k] - zc).abs() < 1.5 * d, "{} vs {zc}", z[k]);
        }
    }

    /// Level 2 reproduces the reference mesh counts (12 576 triangles, 262 × 24 cells, from the
    /// reference summary.json) and the wall nodes lie on R(z).
    #[test]
    fn level2_matches_reference_counts() {
        let v = varghese();
        let m = Mesh::build(&v, &MeshSpec::level(2)).unwrap();
        assert_eq!(m.cells(), 12576);
        for n in m.wall_nodes().step_by(2) {
            let [r, z] = m.nodes[n];
            assert!((r - v.wall_radius(z)).abs() < 1e-14);
        }
        assert!(m.quality.min_angle_deg > 0.5);
        // locate finds a point near the wall inside the throat
        let zc = v.lesion_centre();
        let (k, lam) = m.locate(0.25 - 0.002, zc).unwrap();
        assert!(lam.iter().all(|&l| l >= -1e-10), "{k}");
    }
}
