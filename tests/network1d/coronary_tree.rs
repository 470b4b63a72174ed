//! The physiological left coronary tree of `arterial69` against the physiology it must show:
//! resting LAD flow, the distal LAD's diastolic dominance, the coronary flow reserve at the
//! default hyperaemia, and no unphysiological velocity outside the lesion. The ranges and their
//! sources are in `docs/coronary-physiology.md`.

use hemocosim::checkup::DEFAULT_HYPERAEMIA_FACTOR;
use hemocosim::network1d::builtin::{self, CORONARY_TREE, LAD_TERRITORY};
use hemocosim::network1d::vessel::{dilate, SeverityKind};
use hemocosim::network1d::{Network, SchemeKind, Simulation, SolverOptions, StepStats, VesselId};
use hemocosim::units::ML_M3;

/// Cycles run before the one sampled: the beds' slowest time constant (R_v·C_im ≈ 0.3–0.5 s)
/// has decayed to < 1e-4 of the pressure change by then (box scheme, Δt = 2 ms).
const WARM_UP_CYCLES: usize = 7;
/// Samples of the last cycle.
const SAMPLES: usize = 250;

/// `arterial69` without stenosis (`severity` = None) or with the proximal-LAD one, at rest or
/// with the beds' resistances divided by `hyperaemia`.
fn tree(severity: Option<f64>, hyperaemia: Option<f64>) -> Network {
    let net = builtin::arterial69(severity.unwrap_or(0.5), SeverityKind::Diameter);
    let mut spec = net.into_spec();
    if severity.is_none() {
        for v in spec.vessels.iter_mut() {
            v.stenosis = None;
        }
    }
    if let Some(f) = hyperaemia {
        assert_eq!(dilate(&mut spec.vessels, f), 8);
    }
    Network::new(spec).unwrap()
}

/// Over the last of `WARM_UP_CYCLES + 1` cycles: for each vessel of `names`, the mean flow
/// [m³/s], the mean velocity at its middle in systole and in diastole [m/s] (systole = the LV
/// pressure's systolic phase, 0.03–0.33 s: isovolumic contraction and ejection) and the largest
/// time-mean velocity over its grid points [m/s], skipping points inside its stenosis.
fn last_cycle(net: Network, names: &[&str]) -> Vec<(f64, f64, f64, f64)> {
    let opts = SolverOptions {
        scheme: SchemeKind::Box,
        ..Default::default()
    };
    let mut sim = Simulation::new(net, &opts).unwrap();
    let period = sim.period();
    let mut acc = StepStats::default();
    sim.advance_to(WARM_UP_CYCLES as f64 * period, &mut acc)
        .unwrap();
    let ids: Vec<VesselId> = names
        .iter()
        .map(|n| sim.network.vessel_id(n).unwrap())
        .collect();
    let mut flow = vec![0.0; ids.len()];
    let (mut sys, mut dia, mut ns, mut nd) = (vec![0.0; ids.len()], vec![0.0; ids.len()], 0, 0);
    let mut u_mean: Vec<Vec<f64>> = ids
        .iter()
        .map(|&v| vec![0.0; sim.solver.grid(v).n])
        .collect();
    let t0 = sim.state.t;
    for k in 1..=SAMPLES {
        sim.advance_to(t0 + period * k as f64 / SAMPLES as f64, &mut acc)
            .unwrap();
        let tau = (sim.state.t - t0).rem_euclid(period);
        let systole = (0.03..=0.33).contains(&tau);
        if systole {
            ns += 1;
        } else {
            nd += 1;
        }
        for (j, &v) in ids.iter().enumerate() {
            let g = sim.solver.grid(v);
            let mid = g.offset + (g.n - 1) / 2;
            let u = sim.state.q[mid] / sim.state.a[mid];
            flow[j] += sim.state.q[mid] / SAMPLES as f64;
            if systole {
                sys[j] += u;
            } else {
                dia[j] += u;
            }
            for (i, m) in u_mean[j].iter_mut().enumerate() {
                *m += sim.state.q[g.offset + i] / sim.state.a[g.offset + i] / SAMPLES as f64;
            }
        }
    }
    ids.iter()
        .enumerate()
        .map(|(j, &v)| {
            let spec = &sim.network.vessels[v.index()];
            let g = sim.solver.grid(v);
            let dx = spec.length / (g.n - 1) as f64;
            let outside = |i: usize| {
                spec.stenosis
                    .is_none_or(|s| ((i as f64 * dx) - s.centre).abs() > 0.5 * s.length)
            };
            let u_max = u_mean[j]
                .iter()
                .enumerate()
                .filter(|&(i, _)| outside(i))
                .map(|(_, &u)| u.abs())
                .fold(0.0, f64::max);
            (flow[j], sys[j] / ns as f64, dia[j] / nd as f64, u_max)
        })
        .collect()
}

/// Resting LAD flow in 0.6–1.6 mL/s and the distal LAD's diastolic-to-systolic mean velocity
/// ratio in 1.5–2.5 (normal heart, no stenosis). Both are the model's own outcome: the beds are
/// sized from a resting left-coronary flow of 2 mL/s shared by Murray's law and take the LV
/// pressure as intramyocardial pressure; neither target was fitted. Second check: the flows of
/// the LAD's four beds add up to the proximal LAD's (mass over a periodic cycle, to 1e-3).
#[test]
fn resting_lad_flow_and_diastolic_dominance_are_physiological() {
    let mut names = vec!["lad_proximal"];
    names.extend(LAD_TERRITORY);
    let r = last_cycle(tree(None, None), &names);
    let lad = r[0].0;
    let territory: f64 = r[1..].iter().map(|x| x.0).sum();
    let distal = r[names.iter().position(|&n| n == "lad_distal").unwrap()];
    let dsvr = distal.2 / distal.1;
    eprintln!(
        "rest: LAD {:.3} mL/s (territory {:.3}), distal LAD DSVR {dsvr:.2} (systole {:.3}, \
         diastole {:.3} m/s)",
        lad / ML_M3,
        territory / ML_M3,
        distal.1,
        distal.2
    );
    assert!((0.6..=1.6).contains(&(lad / ML_M3)), "LAD flow {lad}");
    assert!(
        (territory / lad - 1.0).abs() < 1e-3,
        "{territory} against {lad}"
    );
    assert!((1.5..=2.5).contains(&dsvr), "DSVR {dsvr}");
}

/// Coronary flow reserve without stenosis (hyperaemic over resting mean LAD flow, the default
/// hyperaemia: every coronary bed's resistances divided by 4) in 3–4.5.
#[test]
fn coronary_flow_reserve_is_physiological() {
    let rest = last_cycle(tree(None, None), &["lad_proximal"])[0].0;
    let hyp = last_cycle(
        tree(None, Some(DEFAULT_HYPERAEMIA_FACTOR)),
        &["lad_proximal"],
    )[0]
    .0;
    let cfr = hyp / rest;
    eprintln!(
        "CFR {cfr:.2} (LAD {:.3} → {:.3} mL/s)",
        rest / ML_M3,
        hyp / ML_M3
    );
    assert!((3.0..=4.5).contains(&cfr), "CFR {cfr}");
}

/// At hyperaemia with the default 50 % DS proximal-LAD stenosis, the time-mean velocity stays
/// ≤ 1 m/s at every grid point of every coronary segment outside the lesion.
#[test]
fn no_coronary_segment_is_too_narrow_for_hyperaemic_flow() {
    let names: Vec<&str> = CORONARY_TREE.iter().map(|s| s.name).collect();
    let r = last_cycle(tree(Some(0.5), Some(DEFAULT_HYPERAEMIA_FACTOR)), &names);
    for (n, x) in names.iter().zip(&r) {
        eprintln!("{n:14} Q {:.3} mL/s, mean u ≤ {:.3} m/s", x.0 / ML_M3, x.3);
    }
    for (n, x) in names.iter().zip(&r) {
        assert!(x.3 <= 1.0, "{n}: mean velocity {} m/s", x.3);
    }
}
