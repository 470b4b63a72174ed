//! `[sensors]`: where the clinical P_a and P_d of a coupled run are read in the 1D network
//! (a guiding catheter at the ostium, a pressure wire past the lesion;
//! [`crate::network1d::sensor`]).

use super::{bad, ScenarioError};
use serde::{Deserialize, Serialize};

/// `[sensors]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorsInput {
    /// The vessel whose inlet is the ostium where P_a is read (default: found by walking
    /// upstream from the lesion to the branch take-off, `left_main` in the built-in networks).
    pub ostium: Option<String>,
    /// Distance of the P_d sensor past the distal end of the lesion along the main branch [mm],
    /// ≥ 0 (default 25: a pressure wire 2–3 cm distal to the stenosis).
    pub p_d_distance_mm: f64,
}

impl Default for SensorsInput {
    fn default() -> Self {
        Self {
            ostium: None,
            p_d_distance_mm: 25.0,
        }
    }
}

impl SensorsInput {
    /// Checks the fields.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let d = self.p_d_distance_mm;
        if !(d.is_finite() && d >= 0.0) {
            return Err(bad("sensors.p_d_distance_mm", "≥ 0", d));
        }
        if let Some(o) = self.ostium.as_ref().filter(|o| o.trim().is_empty()) {
            return Err(bad("sensors.ostium", "a vessel name", format!("{o:?}")));
        }
        Ok(())
    }
}
