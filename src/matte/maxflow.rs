//! Minimum s-t cut by the Boykov-Kolmogorov max-flow algorithm.
//!
//! GrabCut labels every pixel by one minimum cut of a graph with a node per pixel, an arc
//! pair per neighbouring pixel pair and terminal arcs to the source (foreground) and the sink
//! (background). Boykov and Kolmogorov's algorithm ("An experimental comparison of min-cut/
//! max-flow algorithms for energy minimization in vision", PAMI 2004) grows two search trees,
//! one from each terminal, and reuses them after every augmentation instead of searching
//! from scratch; on such grid graphs it is several times faster than push-relabel.
//!
//! Arcs are stored in pairs (`a` and `a ^ 1` are each other's reverse), each node's arcs in a
//! singly linked list, capacities as `f32` residuals.

use std::collections::VecDeque;

/// No arc / no parent: the node is free (in neither search tree).
const NONE: u32 = u32::MAX;
/// The node's parent is its terminal (source for the source tree, sink for the sink tree).
const TERMINAL: u32 = u32::MAX - 1;
/// The node lost its parent arc during an augmentation and awaits adoption.
const ORPHAN: u32 = u32::MAX - 2;
/// Distance used for "no path to a terminal" during adoption.
const INFINITE_DIST: u32 = u32::MAX;

/// A flow network with a source and a sink, solved once by [`Graph::maxflow`].
#[derive(Debug, Default)]
pub struct Graph {
    first: Vec<u32>,
    head: Vec<u32>,
    next: Vec<u32>,
    r_cap: Vec<f32>,
    /// Residual terminal capacity: positive from the source, negative to the sink.
    tr_cap: Vec<f32>,
    flow: f64,
    parent: Vec<u32>,
    in_sink_tree: Vec<bool>,
    timestamp: Vec<u32>,
    dist: Vec<u32>,
    queued: Vec<bool>,
    active: VecDeque<u32>,
    orphans: VecDeque<u32>,
    time: u32,
}

impl Graph {
    /// An empty graph with room for `nodes` nodes and `edges` edges (arc pairs).
    pub fn with_capacity(nodes: usize, edges: usize) -> Self {
        Graph {
            first: Vec::with_capacity(nodes),
            head: Vec::with_capacity(2 * edges),
            next: Vec::with_capacity(2 * edges),
            r_cap: Vec::with_capacity(2 * edges),
            tr_cap: Vec::with_capacity(nodes),
            ..Graph::default()
        }
    }

    /// Adds `n` nodes without terminal arcs and returns the index of the first.
    pub fn add_nodes(&mut self, n: usize) -> usize {
        let start = self.first.len();
        self.first.resize(start + n, NONE);
        self.tr_cap.resize(start + n, 0.0);
        start
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.first.len()
    }

    /// Adds an arc `u -> v` of capacity `cap` and its reverse `v -> u` of capacity `rev_cap`.
    /// Capacities must be finite and non-negative.
    pub fn add_edge(&mut self, u: usize, v: usize, cap: f32, rev_cap: f32) {
        debug_assert!(u != v && cap >= 0.0 && rev_cap >= 0.0);
        let a = self.head.len() as u32;
        self.head.push(v as u32);
        self.next.push(self.first[u]);
        self.r_cap.push(cap);
        self.first[u] = a;
        self.head.push(u as u32);
        self.next.push(self.first[v]);
        self.r_cap.push(rev_cap);
        self.first[v] = a + 1;
    }

    /// Adds capacity from the source to `u` and from `u` to the sink. Only the difference
    /// needs an arc: the common part is flow that any cut pays.
    pub fn add_terminal(&mut self, u: usize, source_cap: f32, sink_cap: f32) {
        debug_assert!(source_cap >= 0.0 && sink_cap >= 0.0);
        let (mut s, mut t) = (source_cap, sink_cap);
        let old = self.tr_cap[u];
        if old > 0.0 {
            s += old;
        } else {
            t -= old;
        }
        self.flow += s.min(t) as f64;
        self.tr_cap[u] = s - t;
    }

    /// Computes the maximum flow (equal to the minimum cut's capacity) and leaves the
    /// partition readable through [`Graph::is_source_side`].
    pub fn maxflow(&mut self) -> f64 {
        let n = self.first.len();
        self.parent = vec![NONE; n];
        self.in_sink_tree = vec![false; n];
        self.timestamp = vec![0; n];
        self.dist = vec![0; n];
        self.queued = vec![false; n];
        self.active.clear();
        self.orphans.clear();
        self.time = 0;
        for i in 0..n {
            let c = self.tr_cap[i];
            if c != 0.0 {
                self.in_sink_tree[i] = c < 0.0;
                self.parent[i] = TERMINAL;
                self.dist[i] = 1;
                self.set_active(i as u32);
            }
        }
        while let Some(meet) = self.grow() {
            self.time += 1;
            self.augment(meet);
            self.adopt_orphans();
        }
        self.flow
    }

    /// After [`Graph::maxflow`]: whether `u` is on the source side of a minimum cut (the
    /// nodes still reachable from the source in the residual graph).
    pub fn is_source_side(&self, u: usize) -> bool {
        self.parent[u] != NONE && !self.in_sink_tree[u]
    }

    fn set_active(&mut self, i: u32) {
        if !self.queued[i as usize] {
            self.queued[i as usize] = true;
            self.active.push_back(i);
        }
    }

    fn tail(&self, a: u32) -> u32 {
        self.head[(a ^ 1) as usize]
    }

    /// Grows both trees from active nodes until they touch; returns the arc from the source
    /// tree into the sink tree, or `None` when no augmenting path is left.
    fn grow(&mut self) -> Option<u32> {
        while let Some(i) = self.active.pop_front() {
            let iu = i as usize;
            self.queued[iu] = false;
            if self.parent[iu] == NONE {
                continue;
            }
            let sink = self.in_sink_tree[iu];
            let mut a = self.first[iu];
            while a != NONE {
                let au = a as usize;
                let j = self.head[au] as usize;
                let residual = if sink {
                    self.r_cap[au ^ 1]
                } else {
                    self.r_cap[au]
                };
                if residual > 0.0 {
                    if self.parent[j] == NONE {
                        self.in_sink_tree[j] = sink;
                        self.parent[j] = a ^ 1;
                        self.timestamp[j] = self.timestamp[iu];
                        self.dist[j] = self.dist[iu] + 1;
                        self.set_active(j as u32);
                    } else if self.in_sink_tree[j] != sink {
                        // Keep scanning this node after the augmentation.
                        self.queued[iu] = true;
                        self.active.push_front(i);
                        return Some(if sink { a ^ 1 } else { a });
                    } else if self.timestamp[j] <= self.timestamp[iu]
                        && self.dist[j] > self.dist[iu]
                    {
                        // A shorter path to the terminal: reparent (keeps trees shallow).
                        self.parent[j] = a ^ 1;
                        self.timestamp[j] = self.timestamp[iu];
                        self.dist[j] = self.dist[iu] + 1;
                    }
                }
                a = self.next[au];
            }
        }
        None
    }

    /// Pushes the bottleneck flow along source -> ... -> meet -> ... -> sink and orphans
    /// every node whose parent arc saturated.
    fn augment(&mut self, meet: u32) {
        let mut bottleneck = self.r_cap[meet as usize];
        let mut i = self.tail(meet) as usize;
        loop {
            let a = self.parent[i];
            if a == TERMINAL {
                bottleneck = bottleneck.min(self.tr_cap[i]);
                break;
            }
            bottleneck = bottleneck.min(self.r_cap[(a ^ 1) as usize]);
            i = self.head[a as usize] as usize;
        }
        let mut i = self.head[meet as usize] as usize;
        loop {
            let a = self.parent[i];
            if a == TERMINAL {
                bottleneck = bottleneck.min(-self.tr_cap[i]);
                break;
            }
            bottleneck = bottleneck.min(self.r_cap[a as usize]);
            i = self.head[a as usize] as usize;
        }

        self.r_cap[meet as usize] -= bottleneck;
        self.r_cap[(meet ^ 1) as usize] += bottleneck;
        let mut i = self.tail(meet) as usize;
        loop {
            let a = self.parent[i];
            if a == TERMINAL {
                self.tr_cap[i] -= bottleneck;
                if self.tr_cap[i] <= 0.0 {
                    self.make_orphan(i);
                }
                break;
            }
            self.r_cap[a as usize] += bottleneck;
            self.r_cap[(a ^ 1) as usize] -= bottleneck;
            if self.r_cap[(a ^ 1) as usize] <= 0.0 {
                self.make_orphan(i);
            }
            i = self.head[a as usize] as usize;
        }
        let mut i = self.head[meet as usize] as usize;
        loop {
            let a = self.parent[i];
            if a == TERMINAL {
                self.tr_cap[i] += bottleneck;
                if self.tr_cap[i] >= 0.0 {
                    self.make_orphan(i);
                }
                break;
            }
            self.r_cap[(a ^ 1) as usize] += bottleneck;
            self.r_cap[a as usize] -= bottleneck;
            if self.r_cap[a as usize] <= 0.0 {
                self.make_orphan(i);
            }
            i = self.head[a as usize] as usize;
        }
        self.flow += bottleneck as f64;
    }

    fn make_orphan(&mut self, i: usize) {
        self.parent[i] = ORPHAN;
        self.orphans.push_back(i as u32);
    }

    fn adopt_orphans(&mut self) {
        while let Some(i) = self.orphans.pop_front() {
            self.adopt(i as usize);
        }
    }

    /// Finds an orphan a new parent in its own tree whose path reaches the terminal (the
    /// shortest such), or frees it and orphans its children.
    fn adopt(&mut self, i: usize) {
        let sink = self.in_sink_tree[i];
        let mut best = NONE;
        let mut best_dist = INFINITE_DIST;
        let mut a = self.first[i];
        while a != NONE {
            let au = a as usize;
            // The parent arc goes i -> j; flow runs j -> i in the source tree.
            let residual = if sink {
                self.r_cap[au]
            } else {
                self.r_cap[au ^ 1]
            };
            let j = self.head[au] as usize;
            if residual > 0.0 && self.parent[j] != NONE && self.in_sink_tree[j] == sink {
                let d = self.distance_to_terminal(j);
                if d != INFINITE_DIST {
                    if d < best_dist {
                        best = a;
                        best_dist = d;
                    }
                    self.mark_path(j, d);
                }
            }
            a = self.next[au];
        }
        if best != NONE {
            self.parent[i] = best;
            self.timestamp[i] = self.time;
            self.dist[i] = best_dist + 1;
            return;
        }
        self.parent[i] = NONE;
        let mut a = self.first[i];
        while a != NONE {
            let au = a as usize;
            let j = self.head[au] as usize;
            let pj = self.parent[j];
            if pj != NONE && self.in_sink_tree[j] == sink {
                let residual = if sink {
                    self.r_cap[au]
                } else {
                    self.r_cap[au ^ 1]
                };
                if residual > 0.0 {
                    self.set_active(j as u32);
                }
                if pj != TERMINAL && pj != ORPHAN && self.head[pj as usize] as usize == i {
                    self.make_orphan(j);
                }
            }
            a = self.next[au];
        }
    }

    /// Length of `j`'s path to its terminal, or `INFINITE_DIST` if it runs into an orphan.
    /// Nodes checked in this adoption round (same timestamp) shortcut the walk.
    fn distance_to_terminal(&mut self, mut j: usize) -> u32 {
        let mut d = 0u32;
        loop {
            if self.timestamp[j] == self.time {
                return d + self.dist[j];
            }
            let a = self.parent[j];
            d += 1;
            if a == TERMINAL {
                self.timestamp[j] = self.time;
                self.dist[j] = 1;
                return d;
            }
            if a == ORPHAN {
                return INFINITE_DIST;
            }
            j = self.head[a as usize] as usize;
        }
    }

    /// Stamps the nodes of a verified path with their distances, so later checks stop early.
    fn mark_path(&mut self, mut j: usize, mut d: u32) {
        while self.timestamp[j] != self.time {
            self.timestamp[j] = self.time;
            self.dist[j] = d;
            d -= 1;
            j = self.head[self.parent[j] as usize] as usize;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A small network: terminal capacities per node and directed edges with capacities.
    #[derive(Debug, Clone)]
    struct Net {
        terminals: Vec<(u8, u8)>,
        edges: Vec<(usize, usize, u8, u8)>,
    }

    fn net() -> impl Strategy<Value = Net> {
        (2usize..=9).prop_flat_map(|n| {
            let terminals = proptest::collection::vec((0u8..12, 0u8..12), n);
            let edges = proptest::collection::vec((0..n, 0..n, 0u8..12, 0u8..12), 0..3 * n);
            (terminals, edges).prop_map(|(terminals, edges)| Net {
                terminals,
                edges: edges.into_iter().filter(|e| e.0 != e.1).collect(),
            })
        })
    }

    /// Capacity of the cut with `source_side[u]` nodes with the source.
    fn cut_cost(net: &Net, source_side: &[bool]) -> f64 {
        let mut cost = 0.0;
        for (u, &(s, t)) in net.terminals.iter().enumerate() {
            cost += if source_side[u] { t } else { s } as f64;
        }
        for &(u, v, c, rc) in &net.edges {
            if source_side[u] && !source_side[v] {
                cost += c as f64;
            }
            if source_side[v] && !source_side[u] {
                cost += rc as f64;
            }
        }
        cost
    }

    fn brute_force_min_cut(net: &Net) -> f64 {
        let n = net.terminals.len();
        (0..1u32 << n)
            .map(|mask| {
                let side: Vec<bool> = (0..n).map(|u| mask & (1 << u) != 0).collect();
                cut_cost(net, &side)
            })
            .fold(f64::INFINITY, f64::min)
    }

    fn solve(net: &Net) -> (f64, Vec<bool>) {
        let n = net.terminals.len();
        let mut g = Graph::with_capacity(n, net.edges.len());
        g.add_nodes(n);
        for (u, &(s, t)) in net.terminals.iter().enumerate() {
            g.add_terminal(u, s as f32, t as f32);
        }
        for &(u, v, c, rc) in &net.edges {
            g.add_edge(u, v, c as f32, rc as f32);
        }
        let flow = g.maxflow();
        (flow, (0..n).map(|u| g.is_source_side(u)).collect())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        #[test]
        fn maxflow_equals_brute_force_min_cut(net in net()) {
            let (flow, side) = solve(&net);
            let best = brute_force_min_cut(&net);
            prop_assert_eq!(flow, best);
            // The reported partition is itself a minimum cut.
            prop_assert_eq!(cut_cost(&net, &side), best);
        }
    }

    #[test]
    fn repeated_terminal_capacity_accumulates() {
        let mut g = Graph::with_capacity(1, 0);
        g.add_nodes(1);
        g.add_terminal(0, 5.0, 2.0);
        g.add_terminal(0, 0.0, 4.0);
        // Source 5, sink 6 in all: the cheaper cut pays 5.
        assert_eq!(g.maxflow(), 5.0);
        assert!(!g.is_source_side(0));
    }

    #[test]
    fn chain_cut_at_the_weakest_link() {
        let mut g = Graph::with_capacity(4, 3);
        g.add_nodes(4);
        g.add_terminal(0, 10.0, 0.0);
        g.add_terminal(3, 0.0, 10.0);
        g.add_edge(0, 1, 7.0, 0.0);
        g.add_edge(1, 2, 2.0, 0.0);
        g.add_edge(2, 3, 9.0, 0.0);
        assert_eq!(g.maxflow(), 2.0);
        let side: Vec<bool> = (0..4).map(|u| g.is_source_side(u)).collect();
        assert_eq!(side, [true, true, false, false]);
    }
}
