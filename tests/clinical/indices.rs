//! Clinical indices on synthetic waveforms whose answers are known in closed form (analytic
//! means of sinusoids, constructed dicrotic notches) or by an independent fine quadrature.

use hemocosim::clinical::*;
use hemocosim::units::MMHG_PA;
use std::f64::consts::PI;

const T: f64 = 0.8;
const TN: f64 = 0.35;
const DT: f64 = 1e-3;

/// An aortic-like P_a [mmHg] with a V-shaped dicrotic notch at τ = TN (bump amplitude `b` mmHg;
/// b = 4 gives a true local minimum, b = 2 only a shoulder): systole 80 + 40 sin(πτ/0.4),
/// diastole decaying quadratically to 80 at τ = T, plus a dicrotic bump.
fn aortic_mmhg(t: f64, b: f64) -> f64 {
    let tau = t.rem_euclid(T);
    if tau < TN {
        80.0 + 40.0 * (PI * tau / 0.4).sin()
    } else {
        let pn = 40.0 * (PI * TN / 0.4).sin();
        let decay = 80.0 + pn * ((T - tau) / (T - TN)).powi(2);
        let bump = if tau - TN < 0.15 {
            b * (PI * (tau - TN) / 0.15).sin()
        } else {
            0.0
        };
        decay + bump
    }
}

fn times(t_end: f64) -> Vec<f64> {
    let n = (t_end / DT).round() as usize;
    (0..=n).map(|i| i as f64 * DT).collect()
}

fn sample(t: &[f64], f: impl Fn(f64) -> f64) -> Vec<f64> {
    t.iter().map(|&x| f(x) * MMHG_PA).collect()
}

/// FFR averages whole beats only: with 2.5 periods recorded the half period is left out, so
/// mean P_d / mean P_a of P_a = 100 + 20 sin, P_d = P_a − 10(1 + sin) is exactly 90/100.
#[test]
fn ffr_uses_whole_beats() {
    let t = times(2.5 * T);
    let w = |x: f64| (2.0 * PI * x / T).sin();
    let pa = sample(&t, |x| 100.0 + 20.0 * w(x));
    let pd = sample(&t, |x| 100.0 + 20.0 * w(x) - 10.0 * (1.0 + w(x)));
    let r = Record::new(&t, &pa, &pd, T).unwrap();
    let f = ffr(&r).unwrap();
    assert_eq!(f.beats, 2);
    assert!((f.value - 0.9).abs() < 1e-6, "{}", f.value);
    assert!((f.p_a_mean_pa / MMHG_PA - 100.0).abs() < 1e-4);
    assert!(!f.significant());
}

/// The notch of the constructed waveform is found within one sample in every beat, also when the
/// record ends mid-beat (beat windows then start mid-cycle and are rotated to the foot).
#[test]
fn notch_and_window_are_where_constructed() {
    for t_end in [3.0 * T, 2.6 * T] {
        let t = times(t_end);
        let pa = sample(&t, |x| aortic_mmhg(x, 4.0));
        let r = Record::new(&t, &pa, &pa, T).unwrap();
        let windows = wave_free(&r).unwrap();
        assert_eq!(windows.len(), if t_end > 2.9 * T { 3 } else { 2 });
        for w in windows {
            let cycle = (w.t_foot_s / T).round();
            let tau = |x: f64| x - cycle * T;
            assert!(tau(w.t_foot_s).abs() <= 1.01 * DT, "foot {}", w.t_foot_s);
            assert!((tau(w.t_peak_s) - 0.2).abs() <= 1.01 * DT, "peak {w:?}");
            assert!((tau(w.t_notch_s) - TN).abs() <= 1.01 * DT, "notch {w:?}");
            let ts = TN + START_FRACTION * (T - TN);
            assert!((tau(w.t_start_s) - ts).abs() <= 2.0 * DT, "start {w:?}");
            assert!(
                (tau(w.t_end_s) - (T - END_MARGIN_S)).abs() <= 1.01 * DT,
                "end {w:?}"
            );
        }
    }
}

/// A flat diastole whose lowest point lies mid-diastole (the sigmoid aortic inlet of the 1D
/// networks, 80–120 mmHg, plus a 0.3 mmHg dip at τ = 0.55 s): the foot is the start of the
/// upstroke by intersecting tangents, not the minimum. Analytic: the sigmoid's steepest rise is
/// at t_on (P = 100 mmHg, slope 40/(4 k_on)), so the tangent meets the minimum 79.7 mmHg at
/// t_on − 20.3 mmHg / slope = 0.0496 s; the window then lies in late diastole and ends 5 ms
/// before the next foot.
#[test]
fn foot_of_a_flat_diastole_is_the_upstroke() {
    use hemocosim::network1d::boundary::SigmoidPressure;
    let s = SigmoidPressure::default();
    let period = s.period;
    let pa_at = |x: f64| {
        let tau = x.rem_euclid(period);
        s.eval(x) / MMHG_PA - 0.3 * (-((tau - 0.55) / 0.05).powi(2)).exp()
    };
    let t: Vec<f64> = (0..=3000).map(|i| i as f64 * 1e-3).collect();
    let pa = sample(&t, pa_at);
    let r = Record::new(&t, &pa, &pa, period).unwrap();
    let expected = s.t_on - (100.0 - 79.7) / (40.0 / (4.0 * s.k_on));
    for w in wave_free(&r).unwrap() {
        let foot = w.t_foot_s.rem_euclid(period);
        assert!(
            (foot - expected).abs() < 2e-3,
            "foot {foot} against {expected}"
        );
        assert!(w.t_notch_s.rem_euclid(period) > s.t_off, "{w:?}");
        assert!((w.t_end_s - (w.t_foot_s + period - END_MARGIN_S)).abs() < 1e-12);
        assert!(w.t_start_s.rem_euclid(period) > 0.5, "{w:?}");
    }
}

/// A notch that is only a shoulder (the fall pauses but P_a never rises) is found too.
#[test]
fn shoulder_notch_is_found() {
    let t = times(2.0 * T);
    let pa = sample(&t, |x| aortic_mmhg(x, 2.0));
    // The constructed waveform really has no local minimum after the peak.
    let one: Vec<f64> = pa[200..790].to_vec();
    assert!(one.windows(2).all(|w| w[1] < w[0]));
    let r = Record::new(&t, &pa, &pa, T).unwrap();
    for w in wave_free(&r).unwrap() {
        let tau = w.t_notch_s.rem_euclid(T);
        assert!((tau - TN).abs() <= 3.0 * DT, "notch at τ = {tau}");
    }
}

/// With P_d = 0.7 P_a in diastole and 0.95 P_a in systole, iFR is 0.7 (the window lies inside
/// diastole) and FFR equals the ratio of the integrals, computed here independently by Simpson's
/// rule on the analytic functions with 10⁵ intervals per beat.
#[test]
fn ifr_and_ffr_of_a_known_ratio() {
    let ratio = |x: f64| if x.rem_euclid(T) >= TN { 0.7 } else { 0.95 };
    let t = times(4.0 * T);
    let pa = sample(&t, |x| aortic_mmhg(x, 4.0));
    let pd = sample(&t, |x| ratio(x) * aortic_mmhg(x, 4.0));
    let r = Record::new(&t, &pa, &pd, T).unwrap();
    let i = ifr(&r).unwrap();
    assert_eq!(i.per_beat.len(), 4);
    for v in &i.per_beat {
        assert!((v - 0.7).abs() < 1e-12, "{v}");
    }
    assert!(i.significant());

    let simpson = |f: &dyn Fn(f64) -> f64| {
        let n = 100_000;
        let h = T / n as f64;
        let mut s = f(0.0) + f(T);
        for k in 1..n {
            s += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    };
    let exact = simpson(&|x| ratio(x) * aortic_mmhg(x, 4.0)) / simpson(&|x| aortic_mmhg(x, 4.0));
    let f = ffr(&r).unwrap();
    assert!((f.value - exact).abs() < 5e-4, "{} vs {exact}", f.value);
}

/// ΔP = 5 + 3 cos(2πτ/T) mmHg: mean 5, peak 8, wave-free mean 5 + 3·(sin(2πτe/T) −
/// sin(2πτs/T))·T/(2π(τe − τs)).
#[test]
fn pressure_drop_statistics() {
    let t = times(3.0 * T);
    let dp = |x: f64| 5.0 + 3.0 * (2.0 * PI * x / T).cos();
    let pa = sample(&t, |x| aortic_mmhg(x, 4.0));
    let pd = sample(&t, |x| aortic_mmhg(x, 4.0) - dp(x));
    let r = Record::new(&t, &pa, &pd, T).unwrap();
    let d = pressure_drop(&r).unwrap();
    assert!((d.mean_mmhg() - 5.0).abs() < 1e-6);
    assert!((d.peak_mmhg() - 8.0).abs() < 1e-6);
    let (ts, te) = (TN + START_FRACTION * (T - TN), T - END_MARGIN_S);
    let w = 2.0 * PI / T;
    let exact = 5.0 + 3.0 * ((w * te).sin() - (w * ts).sin()) / (w * (te - ts));
    assert!(
        (d.wave_free_mean_mmhg() - exact).abs() < 2e-3,
        "{} vs {exact}",
        d.wave_free_mean_mmhg()
    );
}

/// A waveform that falls without a pause after systole (no notch), a flat one, and a record
/// shorter than a beat give their errors, naming the beat or the durations.
#[test]
fn edge_cases_give_clear_errors() {
    let t = times(2.0 * T);
    let smooth = |x: f64| {
        let tau = x.rem_euclid(T);
        if tau < 0.2 {
            80.0 + 40.0 * (PI * tau / 0.4).sin()
        } else {
            80.0 + 40.0 * ((T - tau) / (T - 0.2)).powi(2)
        }
    };
    let pa = sample(&t, smooth);
    let r = Record::new(&t, &pa, &pa, T).unwrap();
    let e = ifr(&r).unwrap_err();
    assert!(
        matches!(e, ClinicalError::NoDicroticNotch { beat: 0, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("no dicrotic notch in beat 0"), "{e}");
    assert!(ffr(&r).is_ok(), "FFR needs no notch");

    let flat = vec![100.0 * MMHG_PA; t.len()];
    let r = Record::new(&t, &flat, &flat, T).unwrap();
    assert!(matches!(
        ifr(&r).unwrap_err(),
        ClinicalError::NoDicroticNotch { .. }
    ));

    let short = times(0.5 * T);
    let pa = sample(&short, |x| aortic_mmhg(x, 4.0));
    let e = Record::new(&short, &pa, &pa, T).unwrap_err();
    assert!(
        e.to_string().contains("less than one cardiac period"),
        "{e}"
    );

    let zero = vec![0.0; t.len()];
    let r = Record::new(&t, &zero, &zero, T).unwrap();
    assert!(matches!(
        ffr(&r).unwrap_err(),
        ClinicalError::NonPositivePressure { .. }
    ));
}
