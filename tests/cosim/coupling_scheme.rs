//! Coupling windows on a problem with a closed-form monolithic solution: a compliance C filled
//! at a constant inflow Q_in and drained through a resistance R, split into two participants —
//! the compliance (receives the outflow Q, answers its pressure p = V / C) and the resistance
//! (receives p, answers Q = p / R). Backward Euler on the monolithic system gives
//! V_{n+1} = (V_n + h Q_in) / (1 + h / (R C)), the reference every implicit run must match.

// One group of one component: the lint mistakes `&[0..1]` for a range meant as a list.
#![allow(clippy::single_range_in_vec_init)]

use hemocosim::coupling::*;
use std::convert::Infallible;

const C: f64 = 1.0e-8; // m³/Pa
const R: f64 = 1.0e8; // Pa·s/m³  (RC = 1 s)
const Q_IN: f64 = 1.0e-6; // m³/s

/// The compliance, stepping `substeps` backward-Euler steps per window with Q interpolated in
/// time (subcycling).
#[derive(Debug)]
struct Compliance {
    v: f64,
    substeps: usize,
}

impl Participant for Compliance {
    type Checkpoint = f64;
    type Error = Infallible;
    fn advance(&mut self, input: &WindowInterpolant, out: &mut [f64]) -> Result<(), Infallible> {
        let h = input.dt() / self.substeps as f64;
        for m in 1..=self.substeps {
            let q = input.at(0, input.t0 + m as f64 * h);
            self.v += h * (Q_IN - q);
        }
        out[0] = self.v / C;
        Ok(())
    }
    fn checkpoint(&self) -> f64 {
        self.v
    }
    fn restore(&mut self, v: &f64) {
        self.v = *v;
    }
}

#[derive(Debug)]
struct Resistance;

impl Participant for Resistance {
    type Checkpoint = ();
    type Error = Infallible;
    fn advance(&mut self, input: &WindowInterpolant, out: &mut [f64]) -> Result<(), Infallible> {
        out[0] = input.end[0] / R;
        Ok(())
    }
    fn checkpoint(&self) {}
    fn restore(&mut self, _: &()) {}
}

fn implicit(accelerator: AcceleratorKind) -> CouplingScheme {
    CouplingScheme::Implicit {
        accelerator,
        convergence: Convergence {
            rel_tol: 1e-12,
            abs_floor: 1e-30,
            max_iterations: 60,
        },
    }
}

fn run(
    scheme: CouplingScheme,
    h: f64,
    windows: usize,
    substeps: usize,
) -> Result<(f64, u32), CouplingError> {
    let mut a = Compliance { v: 0.0, substeps };
    let mut b = Resistance;
    let mut c = Coupler::new(
        scheme,
        ["compliance", "resistance"],
        vec![0.0],
        vec![0.0],
        &[0..1],
    );
    let mut iters = 0;
    for n in 0..windows {
        iters += c.step(&mut a, &mut b, n as f64 * h, h)?.iterations;
    }
    Ok((a.v, iters))
}

fn monolithic(h: f64, windows: usize) -> f64 {
    (0..windows).fold(0.0, |v, _| (v + h * Q_IN) / (1.0 + h / (R * C)))
}

/// With h = 2 RC the partitioned fixed point has contraction factor h/(RC) = 2: plain iteration
/// diverges; Aitken and IQN-ILS converge to the monolithic backward-Euler solution.
#[test]
fn implicit_coupling_matches_monolithic_where_plain_iteration_diverges() {
    let h = 2.0;
    let exact = monolithic(h, 10);
    let err = run(implicit(AcceleratorKind::Constant { omega: 1.0 }), h, 10, 1).unwrap_err();
    assert!(
        matches!(err, CouplingError::NotConverged { iterations: 60, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("t = 2.000000 s"), "{err}");
    for kind in [
        AcceleratorKind::Aitken {
            omega0: 0.5,
            omega_max: 2.0,
        },
        AcceleratorKind::IqnIls {
            omega0: 0.5,
            reuse: 0,
            filter: 1e-12,
        },
    ] {
        let (v, iters) = run(implicit(kind), h, 10, 1).unwrap();
        assert!(
            (v - exact).abs() < 1e-10 * exact,
            "{kind:?}: {v} vs {exact}"
        );
        assert!(iters < 10 * 10, "{kind:?} took {iters} iterations");
    }
    // Constant under-relaxation ω = 1/3 makes the map contractive (|1 − ω(1 + 2)| = 0).
    let (v, _) = run(
        implicit(AcceleratorKind::Constant { omega: 1.0 / 3.0 }),
        h,
        10,
        1,
    )
    .unwrap();
    assert!((v - exact).abs() < 1e-10 * exact);
}

/// Explicit serial coupling is first order: halving the window halves the error against the
/// monolithic solution at the same window (observed order within 0.9–1.1).
#[test]
fn explicit_coupling_is_first_order() {
    let t_end = 1.0;
    let err = |n: usize| {
        let h = t_end / n as f64;
        let (v, iters) = run(CouplingScheme::Explicit, h, n, 1).unwrap();
        assert_eq!(iters as usize, n);
        (v - monolithic(h, n)).abs()
    };
    let (e1, e2) = (err(40), err(80));
    let order = (e1 / e2).log2();
    assert!((0.9..1.1).contains(&order), "order {order} ({e1}, {e2})");
}

/// Subcycling: the compliance takes 4 substeps per window with Q linear in time. The implicit
/// result equals the monolithic solution of the same substep scheme, solved in closed form:
/// V_4 = V_0 + h/4 Σ_m (Q_in − Q_0 − m/4 (Q_1 − Q_0)) with Q_1 = V_4 / (R C), linear in Q_1.
#[test]
fn subcycling_matches_its_monolithic_scheme() {
    let (h, windows) = (0.5, 8);
    let mut v = 0.0;
    let mut q0 = 0.0;
    for _ in 0..windows {
        // V4 = v + h(Q_in − q0) − (h/4)(q1 − q0)·(1+2+3+4)/4, q1 = V4/(RC)
        let k = h / 4.0 * 10.0 / 4.0;
        let v4 = (v + h * (Q_IN - q0) + k * q0) / (1.0 + k / (R * C));
        v = v4;
        q0 = v4 / (R * C);
    }
    let kind = AcceleratorKind::IqnIls {
        omega0: 0.5,
        reuse: 1,
        filter: 1e-12,
    };
    let (vc, _) = run(implicit(kind), h, windows, 4).unwrap();
    assert!((vc - v).abs() < 1e-10 * v, "{vc} vs {v}");
}

/// NaN from a participant is reported with its name and the window time.
#[test]
fn non_finite_data_are_reported() {
    #[derive(Debug)]
    struct Broken;
    impl Participant for Broken {
        type Checkpoint = ();
        type Error = Infallible;
        fn advance(&mut self, _: &WindowInterpolant, out: &mut [f64]) -> Result<(), Infallible> {
            out[0] = f64::NAN;
            Ok(())
        }
        fn checkpoint(&self) {}
        fn restore(&mut self, _: &()) {}
    }
    let mut a = Compliance {
        v: 0.0,
        substeps: 1,
    };
    let mut c = Coupler::new(
        CouplingScheme::Explicit,
        ["compliance", "broken"],
        vec![0.0],
        vec![0.0],
        &[0..1],
    );
    let e = c.step(&mut a, &mut Broken, 0.0, 0.1).unwrap_err();
    assert!(
        e.to_string()
            .contains("interface data of broken are not finite"),
        "{e}"
    );
}
