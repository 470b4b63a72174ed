//! Edits of a validated network that return a network validated again: what a command line or
//! a study changes in a built-in model.

use super::network::{Network, NetworkError};
use crate::severity::SeverityKind;

/// Why an edit was refused.
#[derive(Debug, thiserror::Error)]
pub enum EditError {
    /// The network has no stenosed vessel to edit.
    #[error("network `{0}` has no stenosed vessel")]
    NoStenosis(String),
    /// The edited network is invalid (e.g. a severity out of range).
    #[error(transparent)]
    Invalid(#[from] NetworkError),
}

/// `net` with the severity of every stenosis set to `severity` of kind `kind`.
pub fn set_stenosis_severity(
    net: Network,
    severity: f64,
    kind: SeverityKind,
) -> Result<Network, EditError> {
    let mut spec = net.into_spec();
    let mut any = false;
    for v in spec.vessels.iter_mut() {
        if let Some(s) = v.stenosis.as_mut() {
            s.severity = severity;
            s.kind = kind;
            any = true;
        }
    }
    if !any {
        return Err(EditError::NoStenosis(spec.name));
    }
    Ok(Network::new(spec)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The built-in `arterial61` has one stenosis (the proximal LAD): it takes the new
    /// severity and kind; an out-of-range severity and a network without a stenosis are
    /// refused.
    #[test]
    fn sets_every_stenosis_or_refuses() {
        let net = super::super::builtin::by_name("arterial61").unwrap();
        let edited = set_stenosis_severity(net.clone(), 0.5, SeverityKind::Diameter).unwrap();
        let s: Vec<_> = edited.vessels.iter().filter_map(|v| v.stenosis).collect();
        assert_eq!(s.len(), 1);
        assert_eq!((s[0].severity, s[0].kind), (0.5, SeverityKind::Diameter));
        assert!(set_stenosis_severity(net, 1.5, SeverityKind::Area).is_err());
        let plain = super::super::builtin::by_name("boileau-cca").unwrap();
        let e = set_stenosis_severity(plain, 0.5, SeverityKind::Area).unwrap_err();
        assert!(e.to_string().contains("has no stenosed vessel"));
    }
}
