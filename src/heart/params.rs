//! Parameters of the lumped heart and of its Windkessel load: serde input structs with literature
//! defaults, validated once by `validate()` (nothing downstream sees unvalidated input).
//!
//! All fields are SI (Pa, m³, s); the doc comment of each default gives the clinical value.

use super::activation::Activation;
use crate::units::{ML_M3, MMHG_PA};
use serde::{Deserialize, Serialize};

/// A parameter that breaks its constraint: names the field (as in the scenario file), its value
/// and the rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("heart parameter {field} = {value} is invalid: it must be {constraint}")]
pub struct ParamError {
    /// Dotted path of the field in the scenario file, e.g. `heart.ventricle.e_max`.
    pub field: String,
    /// The offending value.
    pub value: f64,
    /// The constraint it breaks.
    pub constraint: &'static str,
}

fn check(field: &str, value: f64, ok: bool, constraint: &'static str) -> Result<(), ParamError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(ParamError {
            field: field.to_owned(),
            value,
            constraint,
        })
    }
}

fn positive(field: &str, v: f64) -> Result<(), ParamError> {
    check(field, v, v > 0.0, "finite and > 0")
}

fn non_negative(field: &str, v: f64) -> Result<(), ParamError> {
    check(field, v, v >= 0.0, "finite and >= 0")
}

/// Time-varying elastance left ventricle with outflow inertance (svZeroDSolver
/// `ChamberElastanceInductor`): P_lv = E(t)·(V − V_rest(t)),
/// E(t) = E_min + (E_max − E_min)·A(t), V_rest(t) = V_rs + (1 − A(t))·(V_rd − V_rs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Ventricle {
    /// End-systolic (maximal) elastance E_max [Pa/m³], > E_min. Default 4.0e8 (3.0 mmHg/mL;
    /// normal human end-systolic elastance is 2–4 mmHg/mL, Senzaki, Chen & Kass 1996,
    /// Circulation 94:2497; `E_lv` of the reference `heart_kim_lit.csv` is 2.0 mmHg/mL, which
    /// against a lumped Windkessel gives only ~100 mmHg systolic).
    pub e_max: f64,
    /// Diastolic (minimal) elastance E_min [Pa/m³], > 0. Default 8.0e6 (0.06 mmHg/mL; same source).
    pub e_min: f64,
    /// Rest (unstressed) volume in diastole V_rd [m³], ≥ 0. Default 10 mL.
    pub v_rest_diastolic: f64,
    /// Rest (unstressed) volume in systole V_rs [m³], ≥ 0. Default 10 mL (a single V₀, as in
    /// Suga & Sagawa 1974).
    pub v_rest_systolic: f64,
    /// Outflow inertance L [Pa·s²/m³], ≥ 0 (svZeroDSolver `Impedance`). Default 6.5e4
    /// (`L_lv_aorta` of `heart_kim_lit.csv`).
    pub inductance: f64,
    /// The activation function A(t).
    pub activation: Activation,
}

impl Default for Ventricle {
    fn default() -> Self {
        Ventricle {
            e_max: 3.0 * MMHG_PA / ML_M3,
            e_min: 8.0e6,
            v_rest_diastolic: 10.0 * ML_M3,
            v_rest_systolic: 10.0 * ML_M3,
            inductance: 6.5e4,
            activation: Activation::mynard2012(DEFAULT_PERIOD),
        }
    }
}

/// A valve as a smooth diode (svZeroDSolver `ValveTanh`, Pfaller et al. 2019, Biomech Model
/// Mechanobiol 18:503): with ΔP = P_upstream − P_downstream,
/// ΔP = Q·R(ΔP), R(ΔP) = R_min + (R_max − R_min)·½[1 + tanh(−k·ΔP)],
/// i.e. open (R → R_min) for ΔP ≫ 1/k, closed (R → R_max) for ΔP ≪ −1/k. Q(ΔP) = ΔP/R(ΔP) is
/// strictly increasing, so the law can be solved for ΔP given Q and vice versa.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Valve {
    /// Open resistance R_min [Pa·s/m³], > 0.
    pub r_min: f64,
    /// Closed resistance R_max [Pa·s/m³], > R_min.
    pub r_max: f64,
    /// Steepness k of the opening law [1/Pa], > 0.
    pub steepness: f64,
}

impl Valve {
    /// Aortic valve default: R_min = 1e6 Pa·s/m³ (`R_lv_aorta` of `heart_kim_lit.csv`),
    /// R_max = 1e10 Pa·s/m³ (closed leak ≈ 1 mL/s at 100 mmHg, < 1 % of the stroke volume),
    /// k = 0.01 /Pa (opening over ≈ ±0.75 mmHg). Stiffer valves (larger R_max/R_min or k) make
    /// svZeroDSolver 3.2's Newton fail, so these are the values the cross-check can use.
    pub fn aortic() -> Self {
        Valve {
            r_min: 1.0e6,
            r_max: 1.0e10,
            steepness: 0.01,
        }
    }

    /// Mitral valve default: R_min = 5e5 Pa·s/m³ (`R_la` of `heart_kim_lit.csv`), R_max and k as
    /// the aortic valve.
    pub fn mitral() -> Self {
        Valve {
            r_min: 5.0e5,
            ..Valve::aortic()
        }
    }

    /// Resistance R(ΔP) [Pa·s/m³] and its derivative dR/dΔP.
    pub fn resistance(&self, dp: f64) -> (f64, f64) {
        let th = (-self.steepness * dp).tanh();
        let half = 0.5 * (self.r_max - self.r_min);
        (
            self.r_min + half * (1.0 + th),
            -half * self.steepness * (1.0 - th * th),
        )
    }

    /// Flow Q(ΔP) = ΔP/R(ΔP) [m³/s] and dQ/dΔP.
    pub fn flow(&self, dp: f64) -> (f64, f64) {
        let (r, dr) = self.resistance(dp);
        (dp / r, (r - dp * dr) / (r * r))
    }

    fn validate(&self, name: &str) -> Result<(), ParamError> {
        positive(&format!("{name}.r_min"), self.r_min)?;
        check(
            &format!("{name}.r_max"),
            self.r_max,
            self.r_max > self.r_min,
            "finite and > r_min",
        )?;
        positive(&format!("{name}.steepness"), self.steepness)
    }
}

impl Default for Valve {
    fn default() -> Self {
        Valve::aortic()
    }
}

/// Left-atrial filling: a constant left-atrial pressure behind the mitral valve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Atrium {
    /// Left-atrial pressure P_la [Pa] (gauge), ≥ 0. Default 8.8 mmHg: within the normal mean
    /// LA pressure of 4–12 mmHg (e.g. Guyton & Hall, Textbook of Medical Physiology), chosen so
    /// that the default heart fills to ≈ 117 mL and ejects ≈ 70 mL.
    pub pressure: f64,
}

impl Default for Atrium {
    fn default() -> Self {
        Atrium {
            pressure: 8.8 * MMHG_PA,
        }
    }
}

/// Default cardiac period [s] (75 bpm).
pub const DEFAULT_PERIOD: f64 = 0.8;

/// The lumped heart: left atrium → mitral valve → time-varying elastance ventricle (+ outflow
/// inertance) → aortic valve → aortic root. TOML: the `[heart]` table of a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HeartParams {
    /// Cardiac period T [s], > 0. Default 0.8 s (75 bpm). The activation's times are in
    /// seconds, not fractions of T: change them with the period (the defaults are
    /// [`Activation::mynard2012`]`(0.8)`).
    pub period: f64,
    /// The left ventricle.
    pub ventricle: Ventricle,
    /// The mitral valve (left atrium → ventricle).
    pub mitral_valve: Valve,
    /// The aortic valve (ventricle outflow → aortic root).
    pub aortic_valve: Valve,
    /// The left atrium.
    pub atrium: Atrium,
}

impl Default for HeartParams {
    fn default() -> Self {
        HeartParams {
            period: DEFAULT_PERIOD,
            ventricle: Ventricle::default(),
            mitral_valve: Valve::mitral(),
            aortic_valve: Valve::aortic(),
            atrium: Atrium::default(),
        }
    }
}

impl HeartParams {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("heart.period", self.period)?;
        let v = &self.ventricle;
        positive("heart.ventricle.e_min", v.e_min)?;
        check(
            "heart.ventricle.e_max",
            v.e_max,
            v.e_max > v.e_min,
            "finite and > e_min",
        )?;
        non_negative("heart.ventricle.v_rest_diastolic", v.v_rest_diastolic)?;
        non_negative("heart.ventricle.v_rest_systolic", v.v_rest_systolic)?;
        non_negative("heart.ventricle.inductance", v.inductance)?;
        let t = self.period;
        match v.activation {
            Activation::DoubleHill {
                t_shift,
                tau_1,
                tau_2,
                m1,
                m2,
            } => {
                let f = "heart.ventricle.activation";
                check(
                    &format!("{f}.t_shift"),
                    t_shift,
                    (0.0..t).contains(&t_shift),
                    "in [0, period)",
                )?;
                positive(&format!("{f}.tau_1"), tau_1)?;
                check(
                    &format!("{f}.tau_2"),
                    tau_2,
                    tau_2 > tau_1 && tau_2 < t,
                    "> tau_1 and < period",
                )?;
                positive(&format!("{f}.m1"), m1)?;
                positive(&format!("{f}.m2"), m2)?;
            }
            Activation::HalfCosine { t_active, t_twitch } => {
                let f = "heart.ventricle.activation";
                check(
                    &format!("{f}.t_active"),
                    t_active,
                    (0.0..t).contains(&t_active),
                    "in [0, period)",
                )?;
                check(
                    &format!("{f}.t_twitch"),
                    t_twitch,
                    t_twitch > 0.0 && t_active + t_twitch <= t,
                    "> 0 with t_active + t_twitch <= period",
                )?;
            }
        }
        self.mitral_valve.validate("heart.mitral_valve")?;
        self.aortic_valve.validate("heart.aortic_valve")?;
        non_negative("heart.atrium.pressure", self.atrium.pressure)
    }
}

/// Three-element Windkessel (RCR) load on the aortic root, for running the heart standalone:
/// P_ao − P_c = R_p·Q, C·dP_c/dt = Q − (P_c − P_d)/R_d (svZeroDSolver `RCR`). TOML: `[windkessel]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Windkessel3 {
    /// Proximal (characteristic) resistance R_p [Pa·s/m³], ≥ 0. Default 5.33e6
    /// (0.04 mmHg·s/mL, aortic characteristic impedance; Westerhof et al. 2009, Med Biol Eng
    /// Comput 47:131).
    pub r_proximal: f64,
    /// Compliance C [m³/Pa], > 0. Default 1.2e-8 (1.6 mL/mmHg; total arterial compliance
    /// of young adults 1–2 mL/mmHg, Stergiopulos, Westerhof & Westerhof 1999, Am J Physiol
    /// 276:H81).
    pub compliance: f64,
    /// Distal (peripheral) resistance R_d [Pa·s/m³], > 0. Default 1.47e8 (1.1 mmHg·s/mL; total
    /// peripheral resistance ≈ MAP/CO ≈ 95 mmHg / 87 mL/s).
    pub r_distal: f64,
    /// Distal (venous) pressure P_d [Pa], finite. Default 0.
    pub p_distal: f64,
}

impl Default for Windkessel3 {
    fn default() -> Self {
        Windkessel3 {
            r_proximal: 0.04 * MMHG_PA / ML_M3,
            compliance: 1.6 * ML_M3 / MMHG_PA,
            r_distal: 1.1 * MMHG_PA / ML_M3,
            p_distal: 0.0,
        }
    }
}

impl Windkessel3 {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ParamError> {
        non_negative("windkessel.r_proximal", self.r_proximal)?;
        positive("windkessel.compliance", self.compliance)?;
        positive("windkessel.r_distal", self.r_distal)?;
        check("windkessel.p_distal", self.p_distal, true, "finite")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The valve law: open/closed limits (k·ΔP = ±50), Q·R = ΔP, and dQ/dΔP against a central
    /// difference.
    #[test]
    fn valve_law_limits_and_derivative() {
        let v = Valve::aortic();
        let (r_open, _) = v.resistance(5000.0);
        let (r_closed, _) = v.resistance(-5000.0);
        assert!((r_open - v.r_min).abs() / v.r_min < 1e-12);
        assert!((r_closed - v.r_max).abs() / v.r_max < 1e-12);
        for dp in [-300.0, -20.0, -1.0, 0.0, 3.0, 40.0, 2000.0] {
            let (q, dq) = v.flow(dp);
            assert!((q * v.resistance(dp).0 - dp).abs() <= 1e-9 * dp.abs().max(1.0));
            let h = 1e-4;
            let fd = (v.flow(dp + h).0 - v.flow(dp - h).0) / (2.0 * h);
            assert!((fd - dq).abs() <= 1e-5 * dq.abs(), "{dp}: {fd} vs {dq}");
            assert!(dq > 0.0, "monotone at {dp}");
        }
    }

    #[test]
    fn defaults_are_valid() {
        HeartParams::default().validate().unwrap();
        Windkessel3::default().validate().unwrap();
    }
}
