//! Exhaustive single-source Dijkstra: the cost of the cheapest path from one start to every
//! reachable state. It ignores the heuristic and the goal test on purpose, so it shares no
//! decision with [`astar`](fn@crate::astar) and serves as the oracle the tests compare A*
//! against (both the optimal cost and the true cost-to-go that bounds the heuristic).

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

use crate::astar::SearchProblem;
use crate::error::SearchError;

/// Cheapest costs from one start to every state it reaches.
#[derive(Debug, Clone)]
pub struct Distances<S> {
    cost: HashMap<S, f64>,
}

impl<S: Clone + Eq + std::hash::Hash + Ord> Distances<S> {
    /// Cheapest cost to `state`, `None` when unreachable.
    pub fn to(&self, state: &S) -> Option<f64> {
        self.cost.get(state).copied()
    }

    /// Number of reachable states (the start included).
    pub fn reachable(&self) -> usize {
        self.cost.len()
    }

    /// The cheapest reachable goal state of `problem` and its cost (the smallest state on ties).
    pub fn cheapest_goal<P: SearchProblem<State = S>>(&self, problem: &P) -> Option<(S, f64)> {
        self.cost
            .iter()
            .filter(|(s, _)| problem.is_goal(s))
            .min_by(|a, b| a.1.total_cmp(b.1).then_with(|| a.0.cmp(b.0)))
            .map(|(s, c)| (s.clone(), *c))
    }
}

struct Entry<S> {
    cost: f64,
    state: S,
}

impl<S: Ord> PartialEq for Entry<S> {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl<S: Ord> Eq for Entry<S> {}
impl<S: Ord> PartialOrd for Entry<S> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl<S: Ord> Ord for Entry<S> {
    /// Reversed for a min-heap on cost.
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .cost
            .total_cmp(&self.cost)
            .then_with(|| other.state.cmp(&self.state))
    }
}

/// Sweeps the whole graph reachable from `start`.
pub fn dijkstra<P: SearchProblem>(
    problem: &P,
    start: P::State,
) -> Result<Distances<P::State>, SearchError> {
    let mut settled: HashMap<P::State, f64> = HashMap::new();
    let mut best: HashMap<P::State, f64> = HashMap::new();
    let mut heap = BinaryHeap::new();
    let mut successors = Vec::new();
    best.insert(start.clone(), 0.0);
    heap.push(Entry {
        cost: 0.0,
        state: start,
    });
    while let Some(Entry { cost, state }) = heap.pop() {
        if settled.contains_key(&state) {
            continue;
        }
        settled.insert(state.clone(), cost);
        successors.clear();
        problem.successors(&state, &mut successors);
        for (next, step) in successors.drain(..) {
            if !(step.is_finite() && step >= 0.0) {
                return Err(SearchError::BadTransitionCost { cost: step });
            }
            let candidate = cost + step;
            if settled.contains_key(&next) {
                continue;
            }
            if best.get(&next).is_none_or(|known| candidate < *known) {
                best.insert(next.clone(), candidate);
                heap.push(Entry {
                    cost: candidate,
                    state: next,
                });
            }
        }
    }
    Ok(Distances { cost: settled })
}
