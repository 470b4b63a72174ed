//! Probes: one sampled quantity (pressure, flow, area or velocity) at the inlet, middle or outlet
//! of a vessel, named `<vessel>.<inlet|mid|outlet>.<p|q|a|u>` ([`Probe::name`], [`Probe::parse`])
//! and read from a state on the vessel's grid ([`Probe::value`]).

use super::grid::VesselGrid;
use super::network::{Network, VesselId};
use super::state::State;

/// Where on a vessel a probe sits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Site {
    /// x = 0.
    Inlet,
    /// The middle point (point (n−1)/2; exact for odd n).
    Mid,
    /// x = L.
    Outlet,
}

/// What a probe measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Pressure p [Pa].
    P,
    /// Flow Q [m³/s].
    Q,
    /// Area A [m²].
    A,
    /// Velocity u [m/s].
    U,
}

/// One sampled quantity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Probe {
    /// The vessel.
    pub vessel: VesselId,
    /// Where on it.
    pub site: Site,
    /// What.
    pub quantity: Quantity,
}

impl Probe {
    /// Column name `<vessel>.<inlet|mid|outlet>.<p|q|a|u>`.
    pub fn name(&self, net: &Network) -> String {
        let s = match self.site {
            Site::Inlet => "inlet",
            Site::Mid => "mid",
            Site::Outlet => "outlet",
        };
        let q = match self.quantity {
            Quantity::P => "p",
            Quantity::Q => "q",
            Quantity::A => "a",
            Quantity::U => "u",
        };
        format!("{}.{s}.{q}", net.vessels[self.vessel.index()].name)
    }

    /// Parses `<vessel>.<site>.<quantity>` against a network.
    pub fn parse(s: &str, net: &Network) -> Result<Self, String> {
        let mut parts = s.rsplitn(3, '.');
        let (Some(q), Some(site), Some(v)) = (parts.next(), parts.next(), parts.next()) else {
            return Err(format!(
                "probe `{s}` is not `<vessel>.<inlet|mid|outlet>.<p|q|a|u>`"
            ));
        };
        let vessel = net
            .vessel_id(v)
            .ok_or_else(|| format!("probe `{s}`: no vessel named `{v}`"))?;
        let site = match site {
            "inlet" => Site::Inlet,
            "mid" => Site::Mid,
            "outlet" => Site::Outlet,
            _ => return Err(format!("probe `{s}`: site must be inlet, mid or outlet")),
        };
        let quantity = match q {
            "p" => Quantity::P,
            "q" => Quantity::Q,
            "a" => Quantity::A,
            "u" => Quantity::U,
            _ => return Err(format!("probe `{s}`: quantity must be p, q, a or u")),
        };
        Ok(Probe {
            vessel,
            site,
            quantity,
        })
    }

    /// The probe's value in state `st`, `g` being the grid of its vessel.
    pub fn value(&self, g: &VesselGrid, st: &State) -> f64 {
        let i = match self.site {
            Site::Inlet => 0,
            Site::Mid => (g.n - 1) / 2,
            Site::Outlet => g.n - 1,
        };
        let a = st.a[g.offset + i];
        let q = st.q[g.offset + i];
        match self.quantity {
            Quantity::A => a,
            Quantity::Q => q,
            Quantity::U => q / a,
            Quantity::P => g.pressure(&st.a, i),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network1d::builtin;

    /// Names and parsing are inverse (a round trip over every site and quantity), and a bad name
    /// says which part is wrong.
    #[test]
    fn names_parse_back() {
        let net = builtin::by_name("boileau-aortic-bifurcation").unwrap();
        for site in [Site::Inlet, Site::Mid, Site::Outlet] {
            for quantity in [Quantity::P, Quantity::Q, Quantity::A, Quantity::U] {
                let p = Probe {
                    vessel: VesselId(1),
                    site,
                    quantity,
                };
                assert_eq!(Probe::parse(&p.name(&net), &net), Ok(p));
            }
        }
        let bad = Probe::parse("nowhere.mid.p", &net).unwrap_err();
        assert!(bad.contains("no vessel named `nowhere`"), "{bad}");
        let bad = Probe::parse(&format!("{}.top.p", net.vessels[0].name), &net).unwrap_err();
        assert!(bad.contains("site"), "{bad}");
    }
}
