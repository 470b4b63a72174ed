//! The element kernel of the assembly: the P2 basis, the quadrature rules, an element's
//! geometry and its residual and exact Jacobian at one state.

use crate::stenosis2d::mesh::Mesh;
use crate::stenosis2d::rheology::Rheology;
use nalgebra::{SMatrix, SVector};

/// Local dofs of one element: 6 nodes × (u_r, u_z) then 3 pressures.
pub const NLOC: usize = 15;
pub(super) type ElemMat = SMatrix<f64, NLOC, NLOC>;
pub(super) type ElemVec = SVector<f64, NLOC>;

/// Degree-5 seven-point rule on the triangle: barycentric (λ0, λ1, λ2) and weight / area.
const QUAD: [([f64; 3], f64); 7] = {
    const A1: f64 = 0.059_715_871_789_770;
    const B1: f64 = 0.470_142_064_105_115;
    const W1: f64 = 0.132_394_152_788_506;
    const A2: f64 = 0.797_426_985_353_087;
    const B2: f64 = 0.101_286_507_323_456;
    const W2: f64 = 0.125_939_180_544_827;
    [
        ([1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0], 0.225),
        ([A1, B1, B1], W1),
        ([B1, A1, B1], W1),
        ([B1, B1, A1], W1),
        ([A2, B2, B2], W2),
        ([B2, A2, B2], W2),
        ([B2, B2, A2], W2),
    ]
};

/// Three-point Gauss–Legendre on [0, 1]: (s, weight).
pub const GAUSS3: [(f64, f64); 3] = [
    (0.112_701_665_379_258_31, 5.0 / 18.0),
    (0.5, 8.0 / 18.0),
    (0.887_298_334_620_741_7, 5.0 / 18.0),
];

/// P2 basis values at barycentric λ, node order (v0, v1, v2, m12, m20, m01).
#[inline]
pub fn p2_values(l: [f64; 3]) -> [f64; 6] {
    [
        l[0] * (2.0 * l[0] - 1.0),
        l[1] * (2.0 * l[1] - 1.0),
        l[2] * (2.0 * l[2] - 1.0),
        4.0 * l[1] * l[2],
        4.0 * l[2] * l[0],
        4.0 * l[0] * l[1],
    ]
}

/// P2 basis gradients (∂r, ∂z) at λ given the barycentric gradients.
#[inline]
pub fn p2_grads(l: [f64; 3], g: &[[f64; 2]; 3]) -> [[f64; 2]; 6] {
    let mut out = [[0.0; 2]; 6];
    for d in 0..2 {
        out[0][d] = (4.0 * l[0] - 1.0) * g[0][d];
        out[1][d] = (4.0 * l[1] - 1.0) * g[1][d];
        out[2][d] = (4.0 * l[2] - 1.0) * g[2][d];
        out[3][d] = 4.0 * (l[1] * g[2][d] + l[2] * g[1][d]);
        out[4][d] = 4.0 * (l[2] * g[0][d] + l[0] * g[2][d]);
        out[5][d] = 4.0 * (l[0] * g[1][d] + l[1] * g[0][d]);
    }
    out
}

/// Geometry of one affine triangle: area [m²] and barycentric gradients [1/m].
#[derive(Debug, Clone, Copy)]
pub struct ElemGeom {
    /// Area [m²].
    pub area: f64,
    /// ∇λ_k = (∂r, ∂z).
    pub grad: [[f64; 2]; 3],
    /// Vertex coordinates (r, z) [m].
    pub p: [[f64; 2]; 3],
}

impl ElemGeom {
    /// Geometry of element `e` of `mesh`.
    pub fn new(mesh: &Mesh, e: &[usize; 6]) -> ElemGeom {
        let p = [mesh.nodes[e[0]], mesh.nodes[e[1]], mesh.nodes[e[2]]];
        let (r10, z10) = (p[1][0] - p[0][0], p[1][1] - p[0][1]);
        let (r20, z20) = (p[2][0] - p[0][0], p[2][1] - p[0][1]);
        let det = r10 * z20 - r20 * z10;
        let g1 = [z20 / det, -r20 / det];
        let g2 = [-z10 / det, r10 / det];
        let g0 = [-g1[0] - g2[0], -g1[1] - g2[1]];
        ElemGeom {
            area: 0.5 * det,
            grad: [g0, g1, g2],
            p,
        }
    }
    /// Position (r, z) at barycentric λ.
    #[inline]
    pub fn point(&self, l: [f64; 3]) -> [f64; 2] {
        [
            l[0] * self.p[0][0] + l[1] * self.p[1][0] + l[2] * self.p[2][0],
            l[0] * self.p[0][1] + l[1] * self.p[1][1] + l[2] * self.p[2][1],
        ]
    }
}

/// Velocity, its gradient, pressure, shear rate and viscosity at a point of an element.
#[derive(Debug, Clone, Copy, Default)]
pub struct PointValues {
    /// (u_r, u_z) [m/s].
    pub u: [f64; 2],
    /// ∂u_r/∂r, ∂u_r/∂z, ∂u_z/∂r, ∂u_z/∂z [1/s].
    pub grad: [f64; 4],
    /// Pressure [Pa].
    pub p: f64,
    /// Shear rate γ̇ = √(2D:D) [1/s].
    pub gamma: f64,
}

/// Element residual and Jacobian.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(super) fn element(
    g: &ElemGeom,
    xe: &[f64; NLOC],
    he: &[f64; 12],
    a0: f64,
    rho: f64,
    rheo: &Rheology,
    want_jac: bool,
) -> (ElemVec, ElemMat) {
    let mut re = ElemVec::zeros();
    let mut ke = ElemMat::zeros();
    for &(lam, wq) in &QUAD {
        let phi = p2_values(lam);
        let dphi = p2_grads(lam, &g.grad);
        let r = g.point(lam)[0];
        let w = wq * g.area * r;
        let inv_r = 1.0 / r;
        let (mut ur, mut uz, mut hr, mut hz) = (0.0, 0.0, 0.0, 0.0);
        let (mut urr, mut urz, mut uzr, mut uzz) = (0.0, 0.0, 0.0, 0.0);
        for a in 0..6 {
            let (xr, xz) = (xe[2 * a], xe[2 * a + 1]);
            ur += phi[a] * xr;
            uz += phi[a] * xz;
            hr += phi[a] * he[2 * a];
            hz += phi[a] * he[2 * a + 1];
            urr += dphi[a][0] * xr;
            urz += dphi[a][1] * xr;
            uzr += dphi[a][0] * xz;
            uzz += dphi[a][1] * xz;
        }
        let p = lam[0] * xe[12] + lam[1] * xe[13] + lam[2] * xe[14];
        // D(u) as (rr, zz, tt, rz)
        let du = [urr, uzz, ur * inv_r, 0.5 * (urz + uzr)];
        let gamma2 = 2.0 * (du[0] * du[0] + du[1] * du[1] + du[2] * du[2]) + 4.0 * du[3] * du[3];
        let gamma = gamma2.sqrt();
        let (mu, dmu) = rheo.viscosity(gamma);
        let div = urr + ur * inv_r + uzz;
        let cr = ur * urr + uz * urz;
        let cz = ur * uzr + uz * uzz;
        let fr = rho * (a0 * ur + hr + cr);
        let fz = rho * (a0 * uz + hz + cz);
        // test-function data for the 12 velocity dofs
        let mut ev = [[0.0; 4]; 12];
        let mut dv = [0.0; 12];
        for a in 0..6 {
            ev[2 * a] = [dphi[a][0], 0.0, phi[a] * inv_r, 0.5 * dphi[a][1]];
            ev[2 * a + 1] = [0.0, dphi[a][1], 0.0, 0.5 * dphi[a][0]];
            dv[2 * a] = dphi[a][0] + phi[a] * inv_r;
            dv[2 * a + 1] = dphi[a][1];
        }
        let inner = |a: &[f64; 4], b: &[f64; 4]| {
            a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + 2.0 * a[3] * b[3]
        };
        let mut dud = [0.0; 12];
        for l in 0..12 {
            dud[l] = inner(&du, &ev[l]);
        }
        for a in 0..6 {
            re[2 * a] += w * (fr * phi[a] + 2.0 * mu * dud[2 * a] - p * dv[2 * a]);
            re[2 * a + 1] += w * (fz * phi[a] + 2.0 * mu * dud[2 * a + 1] - p * dv[2 * a + 1]);
        }
        for kk in 0..3 {
            re[12 + kk] -= w * lam[kk] * div;
        }
        if !want_jac {
            continue;
        }
        let nl = if gamma > 1e-12 {
            4.0 * dmu / gamma
        } else {
            0.0
        };
        for b in 0..6 {
            // derivative of (fr, fz) w.r.t. u_r (b) and u_z (b)
            let adv = ur * dphi[b][0] + uz * dphi[b][1];
            let m = rho * (a0 * phi[b] + adv);
            let dfr_dbr = m + rho * phi[b] * urr;
            let dfz_dbr = rho * phi[b] * uzr;
            let dfr_dbz = rho * phi[b] * urz;
            let dfz_dbz = m + rho * phi[b] * uzz;
            for a in 0..6 {
                let wa = w * phi[a];
                ke[(2 * a, 2 * b)] += wa * dfr_dbr;
                ke[(2 * a + 1, 2 * b)] += wa * dfz_dbr;
                ke[(2 * a, 2 * b + 1)] += wa * dfr_dbz;
                ke[(2 * a + 1, 2 * b + 1)] += wa * dfz_dbz;
            }
        }
        for lb in 0..12 {
            for la in 0..12 {
                ke[(la, lb)] += w * (2.0 * mu * inner(&ev[la], &ev[lb]) + nl * dud[la] * dud[lb]);
            }
            for kk in 0..3 {
                let v = -w * lam[kk] * dv[lb];
                ke[(12 + kk, lb)] += v;
                ke[(lb, 12 + kk)] += v;
            }
        }
    }
    (re, ke)
}
