//! The network as a tree rooted at the inlet node: the order in which the box scheme eliminates
//! (leaves first) and back-substitutes (root first), and each node's vessel ends.

use crate::network1d::network::Network;
use crate::network1d::options::OptionsError;

/// One vessel end at a node: the vessel and whether it is its outlet end (x = L).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct NodeEnd {
    pub vessel: usize,
    pub outlet_end: bool,
}

/// The network as a tree rooted at the inlet node. Every vessel runs away from the inlet: its
/// near end (towards the inlet) is its inlet end x = 0, its far end its outlet end x = L.
#[derive(Debug, Clone)]
pub(super) struct Tree {
    /// Vessels in breadth-first order from the inlet (parents before children).
    pub order: Vec<usize>,
    /// Per vessel: the node at its far end (its outlet end).
    pub far_node: Vec<usize>,
    /// Per node: its vessel ends, the parent's (its outlet end) first, then the children's
    /// (their inlet ends) in vessel order.
    pub ends: Vec<Vec<NodeEnd>>,
}

impl Tree {
    /// The tree of `net`.
    ///
    /// The invariant: a validated network has one inlet node (the one node no vessel ends at),
    /// every vessel is reachable from it along the flow direction and there are no directed
    /// cycles; with no node where two vessels end (refused here: a merge closes a loop the tree
    /// elimination cannot solve) every node but the inlet has exactly one vessel ending at it,
    /// so every vessel is reached through its inlet end, and runs away from the inlet.
    pub fn new(net: &Network) -> Result<Self, OptionsError> {
        if let Some(node) = net.merging_node() {
            return Err(OptionsError::BoxNeedsTree {
                node: node.label,
                count: node.incoming.len(),
            });
        }
        let nv = net.vessels.len();
        let nn = net.nodes.len();
        let children = |n: usize| {
            net.nodes[n].outgoing.iter().map(|v| NodeEnd {
                vessel: v.index(),
                outlet_end: false,
            })
        };
        let root = net.ends[net.inlet_vessel.index()].0.index();
        let mut order = Vec::with_capacity(nv);
        let mut far_node = vec![0; nv];
        let mut ends: Vec<Vec<NodeEnd>> = vec![Vec::new(); nn];
        ends[root] = children(root).collect();
        let mut queue = std::collections::VecDeque::from([root]);
        while let Some(n) = queue.pop_front() {
            for v in &net.nodes[n].outgoing {
                let v = v.index();
                order.push(v);
                let far = net.ends[v].1.index();
                far_node[v] = far;
                let parent = NodeEnd {
                    vessel: v,
                    outlet_end: true,
                };
                ends[far] = std::iter::once(parent).chain(children(far)).collect();
                queue.push_back(far);
            }
        }
        Ok(Tree {
            order,
            far_node,
            ends,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network1d::builtin;
    use crate::network1d::network::NetworkSpec;

    /// Against the tree's definition, on every built-in network: each vessel once, a parent
    /// before its children (a vessel's inlet node is the root or the far node of a vessel
    /// earlier in the order), each node's ends the vessel ending there then those starting there.
    #[test]
    fn builtin_networks_are_trees_rooted_at_the_inlet() {
        for name in builtin::NAMES {
            let net = builtin::by_name(name).unwrap();
            let tree = Tree::new(&net).unwrap();
            let mut seen = vec![false; net.vessels.len()];
            let root = net.ends[net.inlet_vessel.index()].0.index();
            for &v in &tree.order {
                assert!(!seen[v], "{name}: vessel {v} twice");
                let from = net.ends[v].0.index();
                assert!(
                    from == root
                        || tree
                            .order
                            .iter()
                            .any(|&p| seen[p] && tree.far_node[p] == from),
                    "{name}: vessel {v} before its parent"
                );
                seen[v] = true;
                assert_eq!(tree.far_node[v], net.ends[v].1.index());
            }
            assert!(seen.iter().all(|&s| s), "{name}: a vessel missing");
            for (n, node) in net.nodes.iter().enumerate().filter(|&(n, _)| n != root) {
                let ends = &tree.ends[n];
                assert_eq!(ends[0].vessel, node.incoming[0].index());
                assert!(ends[0].outlet_end && ends[1..].iter().all(|e| !e.outlet_end));
                let starting: Vec<usize> = ends[1..].iter().map(|e| e.vessel).collect();
                let outgoing: Vec<usize> = node.outgoing.iter().map(|v| v.index()).collect();
                assert_eq!(starting, outgoing, "{name}: node {n}");
            }
        }
    }

    /// A network where two vessels end at one node (a valid network for the explicit schemes)
    /// is refused, naming the node.
    #[test]
    fn merging_vessels_are_refused() {
        let spec: NetworkSpec = toml::from_str(
            r#"
            name = "diamond"
            inlet = { kind = "gaussian_flow", q_peak = 1e-5, t_peak = 0.1, width = 0.02, period = 1.0 }
            [[vessel]]
            name = "a"
            from = 1
            to = 2
            length = 0.1
            radius_in = 0.005
            young_modulus = 4e5
            [[vessel]]
            name = "b"
            from = 2
            to = 3
            length = 0.1
            radius_in = 0.003
            young_modulus = 4e5
            [[vessel]]
            name = "c"
            from = 2
            to = 3
            length = 0.1
            radius_in = 0.003
            young_modulus = 4e5
            [[vessel]]
            name = "d"
            from = 3
            to = 4
            length = 0.1
            radius_in = 0.004
            young_modulus = 4e5
            outlet = { kind = "reflection", rt = 0.0 }
            "#,
        )
        .unwrap();
        let net = Network::new(spec).unwrap();
        assert_eq!(
            Tree::new(&net).unwrap_err(),
            OptionsError::BoxNeedsTree { node: 3, count: 2 }
        );
    }
}
