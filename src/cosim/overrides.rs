//! What the command line may change in a scenario (`hemocosim run`, and the `--couple` mode of
//! the participants), applied in one place and validated with the scenario.

use super::scenario::{InletKind, Scenario, SchemeName, TransportKind};
use crate::heart::{HeartFileError, HeartInletFile};
use std::path::PathBuf;

/// Changes to a scenario; `None` / `false` / empty keeps the scenario's value. The fields are
/// those of `hemocosim run`'s options of the same names.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    /// The transport between the participants (`--transport`).
    pub transport: Option<TransportKind>,
    /// The coupling scheme (`--coupling`).
    pub coupling: Option<SchemeName>,
    /// One-way coupling (`--one-way`).
    pub one_way: bool,
    /// Hyperaemia: the coronary resistances divided by this factor (`--hyperaemia`).
    pub hyperaemia_factor: Option<f64>,
    /// Coupled cardiac cycles (`--cycles`).
    pub cycles: Option<u32>,
    /// What drives the 1D inlet (`--inlet`).
    pub inlet: Option<InletKind>,
    /// A heart file replacing `[inlet.heart]` and `[inlet.coupling]` (`--heart`; needs the
    /// heart inlet).
    pub heart_file: Option<PathBuf>,
    /// The heart as a participant of its own (`--heart-process`; needs the heart inlet).
    pub heart_process: bool,
    /// zenoh endpoints to listen on (the 1D side; `--zenoh-listen`).
    pub zenoh_listen: Vec<String>,
    /// zenoh endpoints of the partner (the 2D side; `--zenoh-connect`).
    pub zenoh_connect: Vec<String>,
}

/// Why overrides could not be applied.
#[derive(Debug, thiserror::Error)]
pub enum OverrideError {
    /// A heart file without the heart inlet.
    #[error("--heart needs --inlet heart (or [inlet] kind = \"heart\" in the scenario)")]
    HeartFileWithoutHeart,
    /// A heart process without the heart inlet.
    #[error("--heart-process needs --inlet heart (or [inlet] kind = \"heart\" in the scenario)")]
    HeartProcessWithoutHeart,
    /// The heart file is unusable.
    #[error(transparent)]
    HeartFile(#[from] HeartFileError),
}

impl Overrides {
    /// Applies the changes to `s`, in the order of the fields (the inlet before what needs it).
    pub fn apply(&self, s: &mut Scenario) -> Result<(), OverrideError> {
        if let Some(t) = self.transport {
            s.transport.kind = t;
        }
        if let Some(c) = self.coupling {
            s.coupling.scheme = c;
        }
        if let Some(f) = self.hyperaemia_factor {
            s.network.hyperaemia_factor = Some(f);
        }
        if self.one_way {
            s.coupling.one_way = true;
        }
        if let Some(n) = self.cycles {
            s.run.cycles = n;
        }
        if let Some(i) = self.inlet {
            s.inlet.kind = i;
        }
        if let Some(p) = &self.heart_file {
            if s.inlet.kind != InletKind::Heart {
                return Err(OverrideError::HeartFileWithoutHeart);
            }
            let file = HeartInletFile::load(p)?;
            s.inlet.heart = file.heart;
            s.inlet.coupling = file.inlet;
        }
        if self.heart_process {
            if s.inlet.kind != InletKind::Heart {
                return Err(OverrideError::HeartProcessWithoutHeart);
            }
            s.inlet.process = true;
        }
        if !self.zenoh_listen.is_empty() {
            s.transport.zenoh_listen = self.zenoh_listen.clone();
        }
        if !self.zenoh_connect.is_empty() {
            s.transport.zenoh_connect = self.zenoh_connect.clone();
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each override lands on its scenario key; the heart options refuse a network inlet.
    #[test]
    fn overrides_land_and_heart_options_need_the_heart() {
        let mut s = Scenario::default();
        let o = Overrides {
            transport: Some(TransportKind::Zenoh),
            coupling: Some(SchemeName::Implicit),
            one_way: true,
            hyperaemia_factor: Some(4.0),
            cycles: Some(2),
            zenoh_listen: vec!["tcp/127.0.0.1:7447".into()],
            ..Default::default()
        };
        o.apply(&mut s).unwrap();
        assert_eq!(s.transport.kind, TransportKind::Zenoh);
        assert_eq!(s.coupling.scheme, SchemeName::Implicit);
        assert!(s.coupling.one_way);
        assert_eq!(s.network.hyperaemia_factor, Some(4.0));
        assert_eq!(s.run.cycles, 2);
        assert_eq!(
            s.transport.zenoh_listen,
            vec!["tcp/127.0.0.1:7447".to_string()]
        );
        let e = Overrides {
            heart_process: true,
            ..Default::default()
        }
        .apply(&mut Scenario::default())
        .unwrap_err();
        assert!(e
            .to_string()
            .starts_with("--heart-process needs --inlet heart"));
        let mut h = Scenario::default();
        Overrides {
            inlet: Some(InletKind::Heart),
            heart_process: true,
            ..Default::default()
        }
        .apply(&mut h)
        .unwrap();
        assert!(h.inlet.process && h.inlet.kind == InletKind::Heart);
    }
}
