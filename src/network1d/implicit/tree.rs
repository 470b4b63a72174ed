//! The network as a tree rooted at the inlet node: the order in which the box scheme eliminates
//! (leaves first) and back-substitutes (root first), and each node's vessel ends.

use crate::network1d::network::Network;

/// One vessel end at a node: the vessel and whether it is its outlet end (x = L).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct NodeEnd {
    pub vessel: usize,
    pub outlet_end: bool,
}

/// The network as a tree rooted at the inlet node.
#[derive(Debug, Clone)]
pub(super) struct Tree {
    /// Vessels in breadth-first order from the inlet (parents before children).
    pub order: Vec<usize>,
    /// Per vessel: whether its near end (towards the inlet) is its inlet end x = 0.
    pub near_is_start: Vec<bool>,
    /// Per vessel: the node at its far end.
    pub far_node: Vec<usize>,
    /// Per node: its vessel ends, the parent's (towards the inlet) first.
    pub ends: Vec<Vec<NodeEnd>>,
}

impl Tree {
    /// The tree of `net`.
    pub fn new(net: &Network) -> Self {
        let nv = net.vessels.len();
        let nn = net.nodes.len();
        let mut at_node: Vec<Vec<NodeEnd>> = vec![Vec::new(); nn];
        for (v, &(from, to)) in net.ends.iter().enumerate() {
            at_node[from.index()].push(NodeEnd {
                vessel: v,
                outlet_end: false,
            });
            at_node[to.index()].push(NodeEnd {
                vessel: v,
                outlet_end: true,
            });
        }
        let root = net.ends[net.inlet_vessel.index()].0.index();
        let mut order = Vec::with_capacity(nv);
        let mut near_is_start = vec![true; nv];
        let mut far_node = vec![0; nv];
        let mut ends: Vec<Vec<NodeEnd>> = vec![Vec::new(); nn];
        let mut seen = vec![false; nv];
        ends[root] = at_node[root].clone();
        let mut queue = std::collections::VecDeque::from([root]);
        while let Some(n) = queue.pop_front() {
            for e in &at_node[n] {
                if seen[e.vessel] {
                    continue;
                }
                seen[e.vessel] = true;
                let v = e.vessel;
                order.push(v);
                // reached through its end at n: that end is the near one
                near_is_start[v] = !e.outlet_end;
                let (from, to) = net.ends[v];
                let far = if e.outlet_end { from } else { to }.index();
                far_node[v] = far;
                // its end at the far node is its outlet end iff the near one is its inlet
                let parent = NodeEnd {
                    vessel: v,
                    outlet_end: near_is_start[v],
                };
                let mut list = vec![parent];
                list.extend(at_node[far].iter().filter(|x| x.vessel != v).copied());
                ends[far] = list;
                queue.push_back(far);
            }
        }
        Tree {
            order,
            near_is_start,
            far_node,
            ends,
        }
    }
}
