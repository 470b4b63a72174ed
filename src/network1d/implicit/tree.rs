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
        if let Some(node) = net.nodes.iter().find(|n| n.incoming.len() > 1) {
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
