//! The discrete lesion problem ([`LesionModel`]) and what is read off a solution of it.
//!
//! The model is immutable data: the vessel, the mesh, the Taylor–Hood pattern and element
//! geometry ([`Assembler`]), the physics, the inlet profile, the Dirichlet rows and the distal
//! probe's quadrature points, all set up once by [`LesionModel::new`]. A solution is a plain
//! vector of unknowns (nodal u_r, u_z then vertex pressures) held by a [`LesionState`] with its
//! time and the previous vector the BDF2 history needs.
//!
//! Read off a solution: section-averaged pressures, peak velocities and wall shear
//! ([`LesionModel::outputs`]), the wall shear along the wall, the separation and reattachment
//! points of the main recirculation, and nodal pressure and viscosity fields for output.

use super::assembly::{eval_point, Assembler, Physics, GAUSS3};
use super::geometry::Vessel;
use super::mesh::Mesh;
use super::womersley::Womersley;
use std::f64::consts::PI;

/// The inlet velocity profile.
#[derive(Debug, Clone)]
pub enum InletProfile {
    /// Poiseuille profile u_z = 2Q/(πR²)(1 − r²/R²) for the instantaneous Q.
    Parabolic,
    /// Womersley profile of a known periodic waveform; a flow different from the waveform's
    /// at the same time adds a parabolic correction, so the flux is always the Q given.
    Womersley(Box<Womersley>),
}

/// Wall-shear, pressure and velocity figures of one solution.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Outputs {
    /// Area-averaged inlet pressure [Pa].
    pub p_in: f64,
    /// Area-averaged outlet pressure [Pa].
    pub p_out: f64,
    /// p_in − p_out [Pa].
    pub dp: f64,
    /// Area-averaged pressure at the distal probe section [Pa].
    pub p_probe: f64,
    /// Largest |WSS| along the wall [Pa].
    pub wss_max: f64,
    /// WSS at the throat (smallest wall radius) [Pa].
    pub wss_throat: f64,
    /// Largest axial velocity on the axis [m/s].
    pub u_axis_max: f64,
    /// Largest velocity magnitude anywhere [m/s].
    pub u_max: f64,
}

/// The state of a lesion simulation: plain data. Checkpoint = `clone()`, restore = `clone_from`.
#[derive(Debug, Clone, PartialEq)]
pub struct LesionState {
    /// Time [s].
    pub t: f64,
    /// Steps taken.
    pub steps: u64,
    /// Unknowns at t: nodal (u_r, u_z) [m/s] then vertex pressures [Pa].
    pub x: Vec<f64>,
    /// Unknowns at t − dt (valid when `steps ≥ 1`).
    pub x_prev: Vec<f64>,
}

/// The discrete lesion problem: geometry, mesh, pattern, physics and boundary data.
#[derive(Debug, Clone)]
pub struct LesionModel {
    /// The vessel.
    pub vessel: Vessel,
    /// The mesh.
    pub mesh: Mesh,
    /// The assembler (pattern and geometry).
    pub asm: Assembler,
    /// Physics.
    pub phys: Physics,
    /// Inlet profile.
    pub inlet: InletProfile,
    /// Distal probe position [m] from the inlet.
    pub probe_z: f64,
    /// Unknowns fixed by Dirichlet conditions.
    pub(super) dirichlet: Vec<usize>,
    /// Jacobian slots in Dirichlet rows.
    pub(super) dir_slots: Vec<usize>,
    /// Diagonal slots of the Dirichlet rows.
    pub(super) dir_diag: Vec<usize>,
    /// Inlet u_z unknowns with the Poiseuille shape per unit flow [1/m²].
    pub(super) inlet_uz: Vec<(usize, f64)>,
    /// Probe section quadrature: element, barycentric point, weight.
    probe: Vec<(usize, [f64; 3], f64)>,
}

/// The throat Reynolds number 4ρ|q|/(π D_t μ) of flow `q` [m³/s] through a throat of radius
/// `r_throat` [m] (D_t = 2 r_throat) for density `density` and viscosity `mu`.
pub fn throat_reynolds(density: f64, q: f64, r_throat: f64, mu: f64) -> f64 {
    4.0 * density * q.abs() / (std::f64::consts::PI * 2.0 * r_throat * mu)
}

impl LesionModel {
    /// Sets up the problem. `probe_z` [m] from the inlet is clamped into the vessel.
    pub fn new(
        vessel: Vessel,
        mesh: Mesh,
        phys: Physics,
        inlet: InletProfile,
        probe_z: f64,
    ) -> LesionModel {
        let asm = Assembler::new(&mesh);
        let n = asm.pattern.n;
        let mut is_dir = vec![false; n];
        for nd in mesh.inlet_nodes().chain(mesh.wall_nodes()) {
            is_dir[2 * nd] = true;
            is_dir[2 * nd + 1] = true;
        }
        // axis: u_r = 0; outlet: u_r = 0 (parallel outflow), the normal traction is P_out
        for nd in mesh.axis_nodes().chain(mesh.outlet_nodes()) {
            is_dir[2 * nd] = true;
        }
        let dirichlet: Vec<usize> = (0..n).filter(|&i| is_dir[i]).collect();
        let p = &asm.pattern;
        let mut dir_slots = Vec::new();
        let mut dir_diag = vec![0; n];
        for c in 0..n {
            for k in p.col_ptr[c]..p.col_ptr[c + 1] {
                let r = p.row_idx[k];
                if is_dir[r] {
                    dir_slots.push(k);
                    if r == c {
                        dir_diag[r] = k;
                    }
                }
            }
        }
        let dir_diag = dirichlet.iter().map(|&d| dir_diag[d]).collect();
        let r_in = mesh.nodes[mesh.node(0, 2 * mesh.nr)][0];
        let inlet_uz = mesh
            .inlet_nodes()
            .map(|nd| {
                let r = mesh.nodes[nd][0] / r_in;
                (2 * nd + 1, 2.0 / (PI * r_in * r_in) * (1.0 - r * r))
            })
            .collect();
        let l = vessel.length();
        let probe_z = probe_z.clamp(0.0, l);
        let rw = wall_radius_mesh(&mesh, probe_z);
        let mut probe = Vec::new();
        let ns = 2 * mesh.nr;
        for s in 0..ns {
            let (ra, rb) = (rw * s as f64 / ns as f64, rw * (s + 1) as f64 / ns as f64);
            for &(g, w) in &GAUSS3 {
                let r = ra + g * (rb - ra);
                if let Some((k, lam)) = mesh.locate(r, probe_z) {
                    probe.push((k, lam, w * (rb - ra) * r / (0.5 * rw * rw)));
                }
            }
        }
        LesionModel {
            vessel,
            mesh,
            asm,
            phys,
            inlet,
            probe_z,
            dirichlet,
            dir_slots,
            dir_diag,
            inlet_uz,
            probe,
        }
    }

    /// Number of unknowns.
    pub fn dofs(&self) -> usize {
        self.asm.pattern.n
    }

    /// Inlet radius [m].
    pub fn inlet_radius(&self) -> f64 {
        self.mesh.nodes[self.mesh.node(0, 2 * self.mesh.nr)][0]
    }

    /// The throat Reynolds number 4ρ|q|/(π D_t μ_ref) at flow `q` [m³/s], D_t the smallest
    /// wall diameter of the mesh.
    pub fn throat_reynolds(&self, q: f64) -> f64 {
        let r_t = self
            .mesh
            .wall_nodes()
            .map(|n| self.mesh.nodes[n][0])
            .fold(f64::INFINITY, f64::min);
        throat_reynolds(self.phys.density, q, r_t, self.phys.rheology.mu_reference())
    }

    /// A state at time `t` with zero velocity and pressure.
    pub fn zero_state(&self, t: f64) -> LesionState {
        LesionState {
            t,
            steps: 0,
            x: vec![0.0; self.dofs()],
            x_prev: vec![0.0; self.dofs()],
        }
    }

    /// Sets the Dirichlet values of `x` for flow `q` at time `t`.
    pub(super) fn set_dirichlet(&self, x: &mut [f64], q: f64, t: f64) {
        for &d in &self.dirichlet {
            x[d] = 0.0;
        }
        let nnodes = self.mesh.nodes.len();
        match &self.inlet {
            InletProfile::Parabolic => {
                for &(d, shape) in &self.inlet_uz {
                    x[d] = q * shape;
                }
            }
            InletProfile::Womersley(w) => {
                let dq = q - w.flow(t);
                for &(d, shape) in &self.inlet_uz {
                    let nd = (d - 1) / 2;
                    debug_assert!(nd < nnodes);
                    let r = self.mesh.nodes[nd][0];
                    x[d] = w.velocity(r, t) + dq * shape;
                }
            }
        }
        // the wall corner stays at rest
        let corner = 2 * self.mesh.node(0, 2 * self.mesh.nr) + 1;
        x[corner] = 0.0;
    }

    /// Pressure, velocity and wall-shear outputs of the unknowns `x`.
    pub fn outputs(&self, x: &[f64]) -> Outputs {
        let p_in = self.asm.section_pressure(&self.mesh, x, false);
        let p_out = self.asm.section_pressure(&self.mesh, x, true);
        let mut p_probe = 0.0;
        for &(k, lam, w) in &self.probe {
            p_probe += w * eval_point(
                &self.mesh,
                &self.asm.pattern,
                &self.asm.geom()[k],
                k,
                lam,
                x,
            )
            .p;
        }
        let u_axis_max = self
            .mesh
            .axis_nodes()
            .map(|n| x[2 * n + 1])
            .fold(f64::MIN, f64::max);
        let u_max = (0..self.mesh.nodes.len())
            .map(|n| x[2 * n].hypot(x[2 * n + 1]))
            .fold(0.0, f64::max);
        let wss = self.wall_shear(x);
        let wss_max = wss.iter().map(|w| w.1.abs()).fold(0.0, f64::max);
        let throat = wss
            .iter()
            .min_by(|a, b| a.2.total_cmp(&b.2))
            .map_or(0.0, |w| w.1);
        Outputs {
            p_in,
            p_out,
            dp: p_in - p_out,
            p_probe,
            wss_max,
            wss_throat: throat,
            u_axis_max,
            u_max,
        }
    }

    /// Wall shear stress along the wall at each wall-edge midpoint: (z [m], WSS [Pa], R [m]).
    /// Positive for forward (+z) flow.
    pub fn wall_shear(&self, x: &[f64]) -> Vec<(f64, f64, f64)> {
        let m = &self.mesh;
        (0..m.nz)
            .map(|ic| {
                // lower triangle of the last radial cell has its edge v1 v2 on the wall
                let k = 2 * (ic * m.nr + m.nr - 1);
                let g = &self.asm.geom()[k];
                let pv = eval_point(m, &self.asm.pattern, g, k, [0.0, 0.5, 0.5], x);
                let (a, b) = (g.p[1], g.p[2]);
                let (dr, dz) = (b[0] - a[0], b[1] - a[1]);
                let len = dr.hypot(dz);
                let t = [dr / len, dz / len];
                let n = [dz / len, -dr / len];
                let (mu, _) = self.phys.rheology.viscosity(pv.gamma);
                let drr = pv.grad[0];
                let dzz = pv.grad[3];
                let drz = 0.5 * (pv.grad[1] + pv.grad[2]);
                let tr = 2.0 * mu * (drr * n[0] + drz * n[1]);
                let tz = 2.0 * mu * (drz * n[0] + dzz * n[1]);
                // force of the fluid on the wall is −traction; sign so forward flow gives > 0
                let wss = -(tr * t[0] + tz * t[1]);
                (0.5 * (a[1] + b[1]), wss, 0.5 * (a[0] + b[0]))
            })
            .collect()
    }

    /// Axial velocity at distance `delta` [m] inside the wall, sampled at `z` [m]; `None`
    /// outside the mesh.
    pub fn near_wall_velocity(&self, x: &[f64], z: f64, delta: f64) -> Option<f64> {
        let r = wall_radius_mesh(&self.mesh, z) - delta;
        let (k, lam) = self.mesh.locate(r.max(0.0), z)?;
        Some(
            eval_point(
                &self.mesh,
                &self.asm.pattern,
                &self.asm.geom()[k],
                k,
                lam,
                x,
            )
            .u[1],
        )
    }

    /// Separation and reattachment points [m from the inlet] of the main recirculation: the
    /// longest stretch past the lesion start where u_z at 0.002 D from the wall is negative
    /// (sign changes located by linear interpolation between samples 0.002 D apart).
    pub fn separation(&self, x: &[f64]) -> (Option<f64>, Option<f64>) {
        let d = self.vessel.diameter();
        let delta = 0.002 * d;
        let zc = self.vessel.lesion_centre();
        let z0 = (zc - 0.5 * self.vessel.lesion_length).max(0.0);
        let l = self.vessel.length();
        let dz = 0.002 * d;
        let mut best: (Option<f64>, Option<f64>, f64) = (None, None, 0.0);
        let mut start: Option<f64> = None;
        let mut prev: Option<(f64, f64)> = None;
        let mut z = z0;
        while z <= l - dz {
            if let Some(u) = self.near_wall_velocity(x, z, delta) {
                if let Some((zp, up)) = prev {
                    let cross = if up != u {
                        zp + (z - zp) * up / (up - u)
                    } else {
                        z
                    };
                    if start.is_none() && up > 0.0 && u <= 0.0 {
                        start = Some(cross);
                    } else if let (Some(s), true) = (start, up < 0.0 && u >= 0.0) {
                        if cross - s > best.2 {
                            best = (Some(s), Some(cross), cross - s);
                        }
                        start = None;
                    }
                }
                prev = Some((z, u));
            }
            z += dz;
        }
        if let Some(s) = start {
            // recirculation reaching the outlet: no reattachment
            if l - s > best.2 {
                return (Some(s), None);
            }
        }
        (best.0, best.1)
    }

    /// The viscosity and shear rate at each node (averaged over the elements sharing it).
    pub fn nodal_viscosity(&self, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let nn = self.mesh.nodes.len();
        let mut mu = vec![0.0; nn];
        let mut gam = vec![0.0; nn];
        let mut cnt = vec![0.0; nn];
        const LAM: [[f64; 3]; 6] = [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.5, 0.5],
            [0.5, 0.0, 0.5],
            [0.5, 0.5, 0.0],
        ];
        for (k, e) in self.mesh.elements.iter().enumerate() {
            let g = &self.asm.geom()[k];
            for (a, lam) in LAM.iter().enumerate() {
                let pv = eval_point(&self.mesh, &self.asm.pattern, g, k, *lam, x);
                gam[e[a]] += pv.gamma;
                mu[e[a]] += self.phys.rheology.viscosity(pv.gamma).0;
                cnt[e[a]] += 1.0;
            }
        }
        for n in 0..nn {
            mu[n] /= cnt[n];
            gam[n] /= cnt[n];
        }
        (mu, gam)
    }

    /// Nodal pressure (P2 nodes get the average of their edge's vertex pressures) [Pa].
    pub fn nodal_pressure(&self, x: &[f64]) -> Vec<f64> {
        let nn = self.mesh.nodes.len();
        let mut p = vec![0.0; nn];
        for e in &self.mesh.elements {
            let pv = |a: usize| x[2 * nn + self.mesh.vertex_index[e[a]]];
            for a in 0..3 {
                p[e[a]] = pv(a);
            }
            p[e[3]] = 0.5 * (pv(1) + pv(2));
            p[e[4]] = 0.5 * (pv(2) + pv(0));
            p[e[5]] = 0.5 * (pv(0) + pv(1));
        }
        p
    }
}

/// Wall radius of the mesh (piecewise linear between vertex columns) at z [m].
pub fn wall_radius_mesh(mesh: &Mesh, z: f64) -> f64 {
    let zs = &mesh.z_vertices;
    let i = zs.partition_point(|&v| v <= z).clamp(1, mesh.nz);
    let (za, zb) = (zs[i - 1], zs[i]);
    let ra = mesh.nodes[mesh.node(2 * (i - 1), 2 * mesh.nr)][0];
    let rb = mesh.nodes[mesh.node(2 * i, 2 * mesh.nr)][0];
    ra + (rb - ra) * ((z - za) / (zb - za)).clamp(0.0, 1.0)
}
