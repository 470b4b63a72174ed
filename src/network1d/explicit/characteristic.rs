//! The outgoing characteristic at a vessel end, traced back to its foot: what the explicit
//! schemes' node conditions (inlet, outlets, junctions, links) know of a vessel at the new time.

use crate::network1d::grid::VesselGrid;
use crate::network1d::tube;

/// Characteristic traced back to its foot at an end of vessel grid `g` in state (a, q): W1 at
/// the outlet end (`outlet_end`), W2 at the inlet end, at the time `dt` [s] after the state's.
///
/// Along dx/dt = λ the outgoing W = u ± 4c obeys dW/dt = S_W with (from the non-conservative
/// equations, β and A0 varying in x)
/// `S_W = −K_R u/A − (1/ρ)[β′(√A − √A0) − β(√A0)′] ± 2cλ β′/β`:
/// W at the end at t + Δt is W at the foot at t (linear interpolation) plus Δt·S_W at the end
/// point at t. A tapered vessel at rest stays exactly at rest: the interpolation error of the
/// rest state's W (O(Δx²)) is subtracted. Second order in Δx and Δt with tapering.
pub fn outgoing_characteristic(
    g: &VesselGrid,
    a: &[f64],
    q: &[f64],
    outlet_end: bool,
    dt: f64,
    rho: f64,
) -> f64 {
    let p = &g.profile;
    let n = g.n;
    let (i0, i1) = if outlet_end { (n - 1, n - 2) } else { (0, 1) };
    let sign = if outlet_end { 1.0 } else { -1.0 };
    let w = |i: usize| {
        let ai = a[g.offset + i];
        let u = q[g.offset + i] / ai;
        u + sign * 4.0 * tube::wave_speed(ai, p.beta[i], rho)
    };
    let a_end = a[g.offset + i0];
    let u_end = q[g.offset + i0] / a_end;
    let c_end = tube::wave_speed(a_end, p.beta[i0], rho);
    // speed of the outgoing characteristic towards the end
    let lambda = c_end + sign * u_end;
    let theta = (lambda * dt / p.dx).clamp(0.0, 1.0);
    let wf = (1.0 - theta) * w(i0) + theta * w(i1);
    let (b, db, sa0, dsa0) = (p.beta[i0], p.dbeta[i0], p.sqrt_a0[i0], p.dsqrt_a0[i0]);
    // taper part of S_W at a state (√A, c, signed speed u ± c)
    let taper = |sa: f64, c: f64, speed: f64| {
        -(db * (sa - sa0) - b * dsa0) / rho + sign * 2.0 * c * speed * db / b
    };
    let s_w = taper(a_end.sqrt(), c_end, u_end + sign * c_end) - g.kr * u_end / a_end;
    // the same at the rest state (u = 0, c = c_ref, √A = 2ρc_ref²/β) and its interpolation error
    let (cr0, cr1) = (g.c_ref[i0], g.c_ref[i1]);
    let theta_rest = (cr0 * dt / p.dx).clamp(0.0, 1.0);
    let s_rest = taper(2.0 * rho * cr0 * cr0 / b, cr0, sign * cr0);
    let rest_error = sign * 4.0 * theta_rest * (cr0 - cr1) - dt * s_rest;
    wf + dt * s_w + rest_error
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network1d::options::SolverOptions;
    use crate::network1d::{builtin, grid};

    /// A tapered vessel at rest (the initial state, friction on): the traced characteristics
    /// are the rest state's, W = ±4c_ref at each end (closed form), to round-off — for a foot
    /// inside the first cell and for one at its far point (θ clamped to 1).
    #[test]
    fn tapered_vessel_at_rest_stays_at_rest() {
        let net = builtin::by_name("arterial61").unwrap();
        let opts = SolverOptions {
            points: Some(11),
            ..Default::default()
        };
        let grids = grid::build(&net, &opts);
        let rho = net.blood.density;
        let v = net
            .vessels
            .iter()
            .position(|v| v.radius_out.is_some_and(|r| r != v.radius_in))
            .expect("a tapered vessel");
        let g = &grids[v];
        let n = grid::total_points(&grids);
        let (mut a, q) = (vec![0.0; n], vec![0.0; n]);
        for (i, c) in g.c_ref.iter().enumerate() {
            // the rest area from its wave speed, c² = β√A/(2ρ)
            let sa = 2.0 * rho * c * c / g.profile.beta[i];
            a[g.offset + i] = sa * sa;
        }
        for dt in [1e-6, 1.0] {
            let w1 = outgoing_characteristic(g, &a, &q, true, dt, rho);
            let w2 = outgoing_characteristic(g, &a, &q, false, dt, rho);
            let (c_out, c_in) = (g.c_ref[g.n - 1], g.c_ref[0]);
            assert!((w1 / (4.0 * c_out) - 1.0).abs() < 1e-12, "{dt}: W1 {w1}");
            assert!((w2 / (-4.0 * c_in) - 1.0).abs() < 1e-12, "{dt}: W2 {w2}");
        }
    }

    /// A uniform state in an untapered vessel without friction: the Riemann invariants are
    /// constant along the characteristics (closed form), so the traced W1, W2 are the state's
    /// u ± 4c.
    #[test]
    fn riemann_invariants_of_a_uniform_state_are_kept() {
        let (net, grids) = crate::network1d::explicit::frictionless_cca();
        let g = &grids[0];
        let rho = net.blood.density;
        let a_uniform = 1.1 * g.profile.a0[0];
        let u = 0.3;
        let n = grid::total_points(&grids);
        let (a, q) = (vec![a_uniform; n], vec![a_uniform * u; n]);
        let (w1, w2) = tube::characteristics(a_uniform, u, g.profile.beta[0], rho);
        for dt in [1e-5, 1e-4] {
            let t1 = outgoing_characteristic(g, &a, &q, true, dt, rho);
            let t2 = outgoing_characteristic(g, &a, &q, false, dt, rho);
            assert!((t1 - w1).abs() < 1e-13 * w1.abs(), "{dt}: W1 {t1} vs {w1}");
            assert!((t2 - w2).abs() < 1e-13 * w2.abs(), "{dt}: W2 {t2} vs {w2}");
        }
    }
}
