//! Taylor–Hood P2–P1 assembly of the axisymmetric Navier–Stokes residual and Newton Jacobian.
//!
//! Weak form with the r dr dz measure (the 2π dropped): for test functions (v, q),
//! ρ(∂t u + u·∇u)·v + 2μ(γ̇) D(u):D(v) − p div v − q div u, where D includes the hoop component
//! D_θθ = u_r/r (so the viscous term carries 2μ u_r v_r / r²), div u = ∂r u_r + u_r/r + ∂z u_z and
//! γ̇ = √(2 D:D). The Jacobian is the exact derivative, including the convective terms and the
//! dμ/dγ̇ term 4μ'/γ̇ (D(u):D(δu))(D(u):D(v)). Outlet: u_r = 0 (parallel outflow, a Dirichlet
//! condition set by the solver) and normal traction −P_out plus the backflow stabilisation
//! −β ρ/2 min(u·n, 0) u (its min factor lagged in the Jacobian). With u_r = 0 there, the
//! developed Poiseuille and Womersley flows are exact solutions of the discrete problem.
//!
//! Stages: the sparsity pattern and each element's slots in it are built once ([`Pattern`]);
//! each Newton iteration fills the values in place ([`Assembler::assemble`]), then Dirichlet rows
//! are replaced by identity rows.

use super::mesh::Mesh;
use super::rheology::Rheology;

mod element;
use element::{element, ElemMat, ElemVec};
pub use element::{p2_grads, p2_values, ElemGeom, PointValues, GAUSS3, NLOC};

/// Sparsity pattern of the global matrix and each element's slots in it.
#[derive(Debug, Clone)]
pub struct Pattern {
    /// Number of unknowns.
    pub n: usize,
    /// CSC column pointers.
    pub col_ptr: Vec<usize>,
    /// CSC row indices (sorted within each column).
    pub row_idx: Vec<usize>,
    /// For each element, the value slot of each local (row, col) pair, row-major.
    pub slots: Vec<u32>,
    /// Global dofs of each element.
    pub dofs: Vec<[usize; NLOC]>,
}

impl Pattern {
    /// Builds the pattern for `mesh`: velocity dof of node n, component c is 2n + c; pressure
    /// of vertex v is 2 N_nodes + v.
    pub fn new(mesh: &Mesh) -> Pattern {
        let nn = mesh.nodes.len();
        let n = 2 * nn + mesh.n_vertices;
        let dofs: Vec<[usize; NLOC]> = mesh
            .elements
            .iter()
            .map(|e| {
                let mut d = [0; NLOC];
                for a in 0..6 {
                    d[2 * a] = 2 * e[a];
                    d[2 * a + 1] = 2 * e[a] + 1;
                }
                for k in 0..3 {
                    d[12 + k] = 2 * nn + mesh.vertex_index[e[k]];
                }
                d
            })
            .collect();
        // per column: rows, via a list of (col, row) pairs sorted
        let mut pairs: Vec<u64> = Vec::with_capacity(dofs.len() * NLOC * NLOC);
        for d in &dofs {
            for &c in d {
                for &r in d {
                    pairs.push(((c as u64) << 32) | r as u64);
                }
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = Vec::with_capacity(pairs.len());
        for &p in &pairs {
            col_ptr[(p >> 32) as usize + 1] += 1;
            row_idx.push((p & 0xffff_ffff) as usize);
        }
        for c in 0..n {
            col_ptr[c + 1] += col_ptr[c];
        }
        let mut slots = Vec::with_capacity(dofs.len() * NLOC * NLOC);
        for d in &dofs {
            for &r in d {
                for &c in d {
                    let rows = &row_idx[col_ptr[c]..col_ptr[c + 1]];
                    let k = rows.binary_search(&r).unwrap_or(0);
                    slots.push((col_ptr[c] + k) as u32);
                }
            }
        }
        Pattern {
            n,
            col_ptr,
            row_idx,
            slots,
            dofs,
        }
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }
}

/// Time-derivative data for one BDF step: ρ(a0 u + h) is added to the momentum residual, with
/// `a0` [1/s] and the history `h` [m/s²] (same layout as the unknowns).
#[derive(Debug, Clone, Copy)]
pub struct TimeTerm<'a> {
    /// Coefficient of the new velocity [1/s].
    pub a0: f64,
    /// History part of ∂t u [m/s²].
    pub history: &'a [f64],
}

/// The physics needed by the element kernel.
#[derive(Debug, Clone, Copy)]
pub struct Physics {
    /// Density ρ [kg/m³].
    pub density: f64,
    /// Blood model.
    pub rheology: Rheology,
    /// Backflow stabilisation β (dimensionless, 0 = off).
    pub backflow_beta: f64,
}

/// What one assembly reads: the mesh, the physics, the state, the time term and the outlet
/// pressure.
#[derive(Debug, Clone, Copy)]
pub struct AssemblyInput<'a> {
    /// The mesh.
    pub mesh: &'a Mesh,
    /// The physics.
    pub phys: &'a Physics,
    /// The state (velocities then pressures).
    pub x: &'a [f64],
    /// The BDF time term (None: steady).
    pub time: Option<TimeTerm<'a>>,
    /// The outlet pressure [Pa].
    pub p_out: f64,
}

/// The element vectors and matrices that [`Assembler::assemble_on`]'s helper threads compute,
/// kept between calls so that an assembly allocates nothing.
#[derive(Debug, Clone, Default)]
pub struct AssemblyScratch {
    re: Vec<ElemVec>,
    ke: Vec<ElemMat>,
}

/// Assembles residual and Jacobian into a fixed pattern. Holds no per-iteration allocation.
#[derive(Debug, Clone)]
pub struct Assembler {
    /// The pattern.
    pub pattern: Pattern,
    geom: Vec<ElemGeom>,
    outlet_edges: Vec<[usize; 3]>,
    inlet_edges: Vec<[usize; 3]>,
    n_nodes: usize,
}

/// Evaluate the field of element `k` at barycentric λ.
pub fn eval_point(
    mesh: &Mesh,
    pattern: &Pattern,
    g: &ElemGeom,
    k: usize,
    lam: [f64; 3],
    x: &[f64],
) -> PointValues {
    let d = &pattern.dofs[k];
    let _ = mesh;
    let phi = p2_values(lam);
    let dphi = p2_grads(lam, &g.grad);
    let mut pv = PointValues::default();
    for a in 0..6 {
        let (ur, uz) = (x[d[2 * a]], x[d[2 * a + 1]]);
        pv.u[0] += phi[a] * ur;
        pv.u[1] += phi[a] * uz;
        pv.grad[0] += dphi[a][0] * ur;
        pv.grad[1] += dphi[a][1] * ur;
        pv.grad[2] += dphi[a][0] * uz;
        pv.grad[3] += dphi[a][1] * uz;
    }
    for kk in 0..3 {
        pv.p += lam[kk] * x[d[12 + kk]];
    }
    let r = g.point(lam)[0];
    let tt = if r > 1e-14 { pv.u[0] / r } else { pv.grad[0] };
    let rz = pv.grad[1] + pv.grad[2];
    pv.gamma = (2.0 * (pv.grad[0].powi(2) + tt * tt + pv.grad[3].powi(2)) + rz * rz).sqrt();
    pv
}

impl Assembler {
    /// Precomputes the pattern, element geometry and boundary edges.
    pub fn new(mesh: &Mesh) -> Assembler {
        let pattern = Pattern::new(mesh);
        let geom = mesh
            .elements
            .iter()
            .map(|e| ElemGeom::new(mesh, e))
            .collect();
        let edges = |i: usize| -> Vec<[usize; 3]> {
            (0..mesh.nr)
                .map(|jc| {
                    [
                        mesh.node(i, 2 * jc),
                        mesh.node(i, 2 * jc + 1),
                        mesh.node(i, 2 * jc + 2),
                    ]
                })
                .collect()
        };
        Assembler {
            pattern,
            geom,
            outlet_edges: edges(2 * mesh.nz),
            inlet_edges: edges(0),
            n_nodes: mesh.nodes.len(),
        }
    }

    /// Element geometry.
    pub fn geom(&self) -> &[ElemGeom] {
        &self.geom
    }

    /// Fills `res` with the residual and, if given, `jac` (pattern values) with the Jacobian, on
    /// the calling thread ([`Assembler::assemble_on`] with one thread).
    #[allow(clippy::too_many_arguments)]
    pub fn assemble(
        &self,
        mesh: &Mesh,
        phys: &Physics,
        x: &[f64],
        time: Option<TimeTerm<'_>>,
        p_out: f64,
        res: &mut [f64],
        jac: Option<&mut [f64]>,
    ) {
        let input = AssemblyInput {
            mesh,
            phys,
            x,
            time,
            p_out,
        };
        self.assemble_on(1, &mut AssemblyScratch::default(), &input, res, jac);
    }

    /// [`Assembler::assemble`] on `threads` threads, the same values bit for bit for any count:
    /// the calling thread computes and adds the first part of the elements while the others
    /// compute the element vectors (and matrices) of the rest into `scratch`; these are then
    /// added in element order, the order of the one-thread loop.
    pub fn assemble_on(
        &self,
        threads: usize,
        scratch: &mut AssemblyScratch,
        input: &AssemblyInput<'_>,
        res: &mut [f64],
        mut jac: Option<&mut [f64]>,
    ) {
        res.fill(0.0);
        if let Some(j) = jac.as_deref_mut() {
            j.fill(0.0);
        }
        let want_jac = jac.is_some();
        let n = self.geom.len();
        let threads = threads.clamp(1, n.max(1));
        let own = n.div_ceil(threads);
        let rest = n - own;
        scratch.re.resize(rest, ElemVec::zeros());
        if want_jac {
            scratch.ke.resize(rest, ElemMat::zeros());
        }
        let per = rest.div_ceil((threads - 1).max(1)).max(1);
        let (re_all, ke_all) = (&mut scratch.re[..rest], &mut scratch.ke);
        std::thread::scope(|s| {
            let mut ke_chunks = ke_all.chunks_mut(per);
            let handles: Vec<_> = re_all
                .chunks_mut(per)
                .enumerate()
                .map(|(c, re_chunk)| {
                    let mut ke_chunk = if want_jac { ke_chunks.next() } else { None };
                    let first = own + c * per;
                    s.spawn(move || {
                        for (i, re) in re_chunk.iter_mut().enumerate() {
                            let (r, k) = self.element_of(first + i, input, want_jac);
                            *re = r;
                            if let Some(kc) = ke_chunk.as_deref_mut() {
                                kc[i] = k;
                            }
                        }
                    })
                })
                .collect();
            for k in 0..own {
                let (re, ke) = self.element_of(k, input, want_jac);
                self.scatter(k, &re, want_jac.then_some(&ke), res, jac.as_deref_mut());
            }
            for h in handles {
                if let Err(e) = h.join() {
                    std::panic::resume_unwind(e);
                }
            }
        });
        for i in 0..rest {
            let ke = want_jac.then(|| &scratch.ke[i]);
            self.scatter(own + i, &scratch.re[i], ke, res, jac.as_deref_mut());
        }
        self.outlet_terms(input, res, jac);
    }

    /// The vector (and, if `want_jac`, the matrix) of element `k`.
    fn element_of(
        &self,
        k: usize,
        input: &AssemblyInput<'_>,
        want_jac: bool,
    ) -> (ElemVec, ElemMat) {
        let d = &self.pattern.dofs[k];
        let mut xe = [0.0; NLOC];
        for (l, &gd) in d.iter().enumerate() {
            xe[l] = input.x[gd];
        }
        let mut he = [0.0; 12];
        let a0 = if let Some(t) = input.time {
            for l in 0..12 {
                he[l] = t.history[d[l]];
            }
            t.a0
        } else {
            0.0
        };
        let phys = input.phys;
        element(
            &self.geom[k],
            &xe,
            &he,
            a0,
            phys.density,
            &phys.rheology,
            want_jac,
        )
    }

    /// Adds element `k`'s vector (and matrix) into the global ones.
    fn scatter(
        &self,
        k: usize,
        re: &ElemVec,
        ke: Option<&ElemMat>,
        res: &mut [f64],
        jac: Option<&mut [f64]>,
    ) {
        let d = &self.pattern.dofs[k];
        for l in 0..NLOC {
            res[d[l]] += re[l];
        }
        if let (Some(j), Some(ke)) = (jac, ke) {
            let s = &self.pattern.slots[k * NLOC * NLOC..(k + 1) * NLOC * NLOC];
            for a in 0..NLOC {
                for b in 0..NLOC {
                    j[s[a * NLOC + b] as usize] += ke[(a, b)];
                }
            }
        }
    }

    /// The outlet's traction and backflow stabilisation, added to `res` (and `jac`).
    fn outlet_terms(
        &self,
        input: &AssemblyInput<'_>,
        res: &mut [f64],
        mut jac: Option<&mut [f64]>,
    ) {
        let (mesh, phys, x, p_out) = (input.mesh, input.phys, input.x, input.p_out);
        let rho = phys.density;
        // n = +e_z
        for e in &self.outlet_edges {
            let (ra, rb) = (mesh.nodes[e[0]][0], mesh.nodes[e[2]][0]);
            let len = rb - ra;
            for &(s, w) in &GAUSS3 {
                let r = ra + s * len;
                let phi = [
                    (1.0 - s) * (1.0 - 2.0 * s),
                    4.0 * s * (1.0 - s),
                    s * (2.0 * s - 1.0),
                ];
                let ww = w * len * r;
                let mut u = [0.0; 2];
                for a in 0..3 {
                    u[0] += phi[a] * x[2 * e[a]];
                    u[1] += phi[a] * x[2 * e[a] + 1];
                }
                let neg = u[1].min(0.0);
                let c = -phys.backflow_beta * 0.5 * rho * neg;
                for a in 0..3 {
                    res[2 * e[a] + 1] += ww * p_out * phi[a];
                    res[2 * e[a]] += ww * c * u[0] * phi[a];
                    res[2 * e[a] + 1] += ww * c * u[1] * phi[a];
                }
                if c != 0.0 {
                    if let Some(j) = jac.as_deref_mut() {
                        for a in 0..3 {
                            for b in 0..3 {
                                for comp in 0..2 {
                                    let (row, col) = (2 * e[a] + comp, 2 * e[b] + comp);
                                    if let Some(pos) = self.slot(row, col) {
                                        j[pos] += ww * c * phi[a] * phi[b];
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
    }

    fn slot(&self, row: usize, col: usize) -> Option<usize> {
        let p = &self.pattern;
        let rows = &p.row_idx[p.col_ptr[col]..p.col_ptr[col + 1]];
        rows.binary_search(&row).ok().map(|k| p.col_ptr[col] + k)
    }

    /// Area-averaged pressure over the inlet (`outlet = false`) or the outlet section [Pa].
    pub fn section_pressure(&self, mesh: &Mesh, x: &[f64], outlet: bool) -> f64 {
        let edges = if outlet {
            &self.outlet_edges
        } else {
            &self.inlet_edges
        };
        let mut num = 0.0;
        let mut den = 0.0;
        for e in edges {
            let (ra, rb) = (mesh.nodes[e[0]][0], mesh.nodes[e[2]][0]);
            let pa = x[2 * self.n_nodes + mesh.vertex_index[e[0]]];
            let pb = x[2 * self.n_nodes + mesh.vertex_index[e[2]]];
            for &(s, w) in &GAUSS3 {
                let r = ra + s * (rb - ra);
                let ww = w * (rb - ra) * r;
                num += ww * (pa + s * (pb - pa));
                den += ww;
            }
        }
        num / den
    }

    /// Gradient of [`Self::section_pressure`] with respect to the unknowns, added with `scale`.
    pub fn section_pressure_weights(&self, mesh: &Mesh, outlet: bool, scale: f64, out: &mut [f64]) {
        let edges = if outlet {
            &self.outlet_edges
        } else {
            &self.inlet_edges
        };
        let mut den = 0.0;
        for e in edges {
            let (ra, rb) = (mesh.nodes[e[0]][0], mesh.nodes[e[2]][0]);
            den += 0.5 * (rb * rb - ra * ra);
        }
        for e in edges {
            let (ra, rb) = (mesh.nodes[e[0]][0], mesh.nodes[e[2]][0]);
            let ia = 2 * self.n_nodes + mesh.vertex_index[e[0]];
            let ib = 2 * self.n_nodes + mesh.vertex_index[e[2]];
            for &(s, w) in &GAUSS3 {
                let r = ra + s * (rb - ra);
                let ww = w * (rb - ra) * r / den * scale;
                out[ia] += ww * (1.0 - s);
                out[ib] += ww * s;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stenosis2d::geometry::{LesionShape, SeverityKind, Vessel};
    use crate::stenosis2d::mesh::{MeshSpec, UniformSpec};

    /// A small lesion mesh, its assembler, a random state and a random BDF history.
    fn fixture() -> (Mesh, Assembler, Vec<f64>, Vec<f64>) {
        let v = Vessel {
            radius: 1.5e-3,
            outlet_radius: 1.5e-3,
            upstream: 3e-3,
            lesion_length: 6e-3,
            downstream: 3e-3,
            severity: 0.5,
            severity_kind: SeverityKind::Area,
            shape: LesionShape::Cosine,
        };
        let spec = MeshSpec::Uniform(UniformSpec {
            cells_per_d: 2,
            radial_cells: 3,
            ..UniformSpec::level(0)
        });
        let mesh = Mesh::build(&v, &spec).unwrap();
        let asm = Assembler::new(&mesh);
        let n = asm.pattern.n;
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let x: Vec<f64> = (0..n)
            .map(|i| {
                if i < 2 * mesh.nodes.len() {
                    0.2 * rnd()
                } else {
                    50.0 * rnd()
                }
            })
            .collect();
        let hist: Vec<f64> = (0..n).map(|_| rnd()).collect();
        (mesh, asm, x, hist)
    }

    /// The assembled Jacobian equals a finite-difference derivative of the residual (independent
    /// check of the Newton linearisation), for a shear-thinning model with convection and a
    /// time term, on a small lesion mesh with a random state.
    #[test]
    fn jacobian_matches_finite_differences() {
        let (mesh, asm, x, hist) = fixture();
        let n = asm.pattern.n;
        for rheo in [Rheology::carreau_yasuda(), Rheology::newtonian()] {
            let phys = Physics {
                density: 1060.0,
                rheology: rheo,
                backflow_beta: 0.0,
            };
            let t = Some(TimeTerm {
                a0: 300.0,
                history: &hist,
            });
            let mut res = vec![0.0; n];
            let mut jac = vec![0.0; asm.pattern.nnz()];
            asm.assemble(&mesh, &phys, &x, t, 10.0, &mut res, Some(&mut jac));
            let mut rp = vec![0.0; n];
            let mut rm = vec![0.0; n];
            let mut worst: f64 = 0.0;
            let mut scale: f64 = 0.0;
            for col in (0..n).step_by(7) {
                let h = 1e-6 * x[col].abs().max(1e-3);
                let mut xp = x.clone();
                xp[col] += h;
                asm.assemble(&mesh, &phys, &xp, t, 10.0, &mut rp, None);
                xp[col] -= 2.0 * h;
                asm.assemble(&mesh, &phys, &xp, t, 10.0, &mut rm, None);
                let p = &asm.pattern;
                for k in p.col_ptr[col]..p.col_ptr[col + 1] {
                    let row = p.row_idx[k];
                    let fd = (rp[row] - rm[row]) / (2.0 * h);
                    worst = worst.max((fd - jac[k]).abs());
                    scale = scale.max(jac[k].abs());
                }
            }
            assert!(worst < 1e-5 * scale, "{} {worst} {scale}", rheo.name());
        }
    }

    /// Assembly on several threads gives the one-thread residual and Jacobian bit for bit
    /// (the helpers' element vectors are added in element order), with the scratch reused
    /// between a Jacobian and a residual-only assembly.
    #[test]
    fn threads_do_not_change_a_bit() {
        let (mesh, asm, x, hist) = fixture();
        let n = asm.pattern.n;
        let phys = Physics {
            density: 1060.0,
            rheology: Rheology::carreau_yasuda(),
            backflow_beta: 1.0,
        };
        let input = AssemblyInput {
            mesh: &mesh,
            phys: &phys,
            x: &x,
            time: Some(TimeTerm {
                a0: 300.0,
                history: &hist,
            }),
            p_out: 10.0,
        };
        let mut res1 = vec![0.0; n];
        let mut jac1 = vec![0.0; asm.pattern.nnz()];
        asm.assemble(
            &mesh,
            &phys,
            &x,
            input.time,
            10.0,
            &mut res1,
            Some(&mut jac1),
        );
        let mut scratch = AssemblyScratch::default();
        for threads in [2, 3, 5] {
            let mut res = vec![1.0; n];
            let mut jac = vec![1.0; asm.pattern.nnz()];
            asm.assemble_on(threads, &mut scratch, &input, &mut res, Some(&mut jac));
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&res), bits(&res1), "{threads} threads: residual");
            assert_eq!(bits(&jac), bits(&jac1), "{threads} threads: Jacobian");
            let mut res = vec![1.0; n];
            asm.assemble_on(threads, &mut scratch, &input, &mut res, None);
            assert_eq!(bits(&res), bits(&res1), "{threads} threads: residual alone");
        }
    }
}
