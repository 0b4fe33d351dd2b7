//! The open list shared by best-first searches: a binary min-heap of `(f, g, state)` keys with
//! lazy deletion (stale entries are skipped on pop, which is cheaper than a decrease-key).
//!
//! Kept apart from the [`astar`](mod@crate::astar) module so an anytime variant (ARA*: the
//! same keys with an inflated `f = g + epsilon h`, plus an INCONS list) can reuse it unchanged.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// One open-list entry. Ordering is total and deterministic: lower `f` first; among equal `f`
/// the larger `g` (the entry nearer the goal by the heuristic's estimate, which shortens ties on
/// the final f-plateau); then the smaller state by its `Ord`.
#[derive(Debug, Clone)]
pub struct OpenKey<S> {
    /// Priority `g + h` (or an inflated variant of it).
    pub f: f64,
    /// Cost from the start when the entry was pushed.
    pub g: f64,
    /// The state.
    pub state: S,
    /// Index of the state's record in the search tree.
    pub node: usize,
}

impl<S: Ord> OpenKey<S> {
    /// `Less` means "pop earlier".
    fn priority_cmp(&self, other: &Self) -> Ordering {
        self.f
            .total_cmp(&other.f)
            .then_with(|| other.g.total_cmp(&self.g))
            .then_with(|| self.state.cmp(&other.state))
    }
}

impl<S: Ord> PartialEq for OpenKey<S> {
    fn eq(&self, other: &Self) -> bool {
        self.priority_cmp(other) == Ordering::Equal
    }
}

impl<S: Ord> Eq for OpenKey<S> {}

impl<S: Ord> PartialOrd for OpenKey<S> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl<S: Ord> Ord for OpenKey<S> {
    /// Reversed, so that std's max-heap pops the entry that should go first.
    fn cmp(&self, other: &Self) -> Ordering {
        other.priority_cmp(self)
    }
}

/// A min-heap of [`OpenKey`]s.
#[derive(Debug, Clone)]
pub struct Frontier<S> {
    heap: BinaryHeap<OpenKey<S>>,
}

impl<S: Ord> Default for Frontier<S> {
    fn default() -> Self {
        Self {
            heap: BinaryHeap::new(),
        }
    }
}

impl<S: Ord> Frontier<S> {
    /// Adds an entry.
    pub fn push(&mut self, key: OpenKey<S>) {
        self.heap.push(key);
    }

    /// Removes the entry that goes first (possibly stale: the caller checks).
    pub fn pop(&mut self) -> Option<OpenKey<S>> {
        self.heap.pop()
    }

    /// Number of entries, stale ones included.
    pub fn len(&self) -> usize {
        self.heap.len()
    }

    /// Whether no entry is left.
    pub fn is_empty(&self) -> bool {
        self.heap.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(f: f64, g: f64, state: u32) -> OpenKey<u32> {
        OpenKey {
            f,
            g,
            state,
            node: 0,
        }
    }

    #[test]
    fn pops_by_f_then_larger_g_then_smaller_state() {
        let mut open = Frontier::default();
        for k in [
            key(2.0, 0.5, 7),
            key(1.0, 0.2, 9),
            key(1.0, 0.8, 5),
            key(1.0, 0.8, 3),
            key(0.5, 0.0, 11),
        ] {
            open.push(k);
        }
        let order: Vec<u32> = std::iter::from_fn(|| open.pop().map(|k| k.state)).collect();
        assert_eq!(order, vec![11, 3, 5, 9, 7]);
    }
}
