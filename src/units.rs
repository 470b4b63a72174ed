//! Unit conversions. hemocosim is SI inside (m, s, kg, Pa, m³/s); these constants convert at the
//! edges — input files, printed tables, plots — and nowhere else.

/// One millimetre of mercury in pascal (conventional mmHg, 13.5951 g/cm³ · 9.80665 m/s² · 1 mm).
pub const MMHG_PA: f64 = 133.322_387_415;

/// One dyne per square centimetre in pascal.
pub const DYN_PER_CM2_PA: f64 = 0.1;

/// One millilitre in cubic metres.
pub const ML_M3: f64 = 1e-6;

/// One millimetre in metres.
pub const MM_M: f64 = 1e-3;

/// One centimetre in metres.
pub const CM_M: f64 = 1e-2;

/// One poise in pascal-seconds.
pub const POISE_PA_S: f64 = 0.1;

/// Pressure in pascal → mmHg.
pub fn pa_to_mmhg(p_pa: f64) -> f64 {
    p_pa / MMHG_PA
}

/// Pressure in mmHg → pascal.
pub fn mmhg_to_pa(p_mmhg: f64) -> f64 {
    p_mmhg * MMHG_PA
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Conversions against their definitions: conventional mmHg = ρ_Hg g · 1 mm with
    /// ρ_Hg = 13 595.1 kg/m³, g = 9.806 65 m/s²; 760 mmHg is 1 atm (101 325 Pa) to 0.15 ppm
    /// (the torr, 1/760 atm, differs from the mmHg by that much).
    #[test]
    fn conversions_match_definitions() {
        assert!((MMHG_PA - 13_595.1 * 9.806_65 * 1e-3).abs() < 1e-9);
        assert!((mmhg_to_pa(760.0) - 101_325.0).abs() < 0.02);
        assert!((pa_to_mmhg(mmhg_to_pa(93.303)) - 93.303).abs() < 1e-12);
        // 1 dyn/cm² = 1e-5 N / 1e-4 m²
        assert!((DYN_PER_CM2_PA - 1e-5 / 1e-4).abs() < 1e-15);
    }
}
