//! Refactorization along a recorded elimination: the pivots and column patterns of a dynamic
//! factorization, redone left-looking for new values of the same structure.
//!
//! IPOPT factorizes one structure with slowly changing values dozens of times per solve, so
//! the previous pivots usually stay acceptable. With the order and every column's pattern
//! known, column `s` of `L` is its column of `A` minus the contributions of the earlier
//! columns that have a row in it, gathered into one dense work vector (a few kilobytes, in
//! the first-level cache) instead of Schur updates scattered over the `n x n` array of the
//! dynamic phase. The flops are the same; the memory traffic is not.

use crate::analysis::Analysis;
use crate::bits::BitMatrix;
use crate::factor::{Inertia, NO_PARTNER, Step, ZERO_PIVOT_RELATIVE, count_two};

/// One recorded step: its pivot, its 2x2 partner ([`NO_PARTNER`] for a 1x1 pivot) and the
/// range of its pattern in [`Plan::rows`].
#[derive(Debug, Clone, Copy)]
struct PlanStep {
    pivot: usize,
    partner: usize,
    start: usize,
    end: usize,
}

/// Where a node appears in an earlier step's pattern: the step, and the node's offset in
/// [`Plan::rows`] (the pattern's rows from there on are the node and rows eliminated after it).
#[derive(Debug, Clone, Copy)]
struct Use {
    step: usize,
    offset: usize,
}

/// A recorded elimination (order, patterns sorted by elimination position, and the indexes
/// the left-looking refactorization reads) and its work vectors.
#[derive(Debug, Clone, Default)]
pub(crate) struct Plan {
    /// The graph of the structure it was recorded on (a replay on another is void).
    structure: BitMatrix,
    steps: Vec<PlanStep>,
    rows: Vec<usize>,
    /// For node `v`, `uses[use_start[v]..use_start[v + 1]]`: the earlier steps with `v` in
    /// their pattern.
    use_start: Vec<usize>,
    uses: Vec<Use>,
    /// For node `v`, `column[column_start[v]..column_start[v + 1]]`: the entries of `A`
    /// (row, index into the values) in column `v` whose row is eliminated with or after `v`.
    column_start: Vec<usize>,
    column: Vec<(usize, usize)>,
    /// The 2x2 block (or `[d, 0, 0]`) of every step, as factorized in this replay.
    blocks: Vec<[f64; 3]>,
    /// Multiply-adds of a refactorization along the plan.
    multiply_adds: usize,
    /// The largest magnitude in each row of `A`, for the zero-pivot test.
    row_scale: Vec<f64>,
    /// The current column(s) being formed, indexed by node; zero between steps.
    work: Vec<f64>,
    work2: Vec<f64>,
}

/// The output of a factorization, shared with the dynamic phase: the steps and their columns
/// of `L` (`rows`, `first`, `second` as in [`Step`]).
pub(crate) struct Factor<'a> {
    pub steps: &'a mut Vec<Step>,
    pub rows: &'a mut Vec<usize>,
    pub first: &'a mut Vec<f64>,
    pub second: &'a mut Vec<f64>,
}

impl Plan {
    /// Records the elimination `steps` (with patterns in `rows`) of a successful
    /// factorization of a matrix of `analysis`.
    pub(crate) fn record(&mut self, analysis: &Analysis, steps: &[Step], rows: &[usize]) {
        let n = analysis.dimension();
        self.structure.copy_from(analysis.adjacency());
        let mut position = vec![0; n];
        let mut next = 0;
        self.steps.clear();
        for step in steps {
            let (pivot, partner, start, end) = match *step {
                Step::One {
                    node, start, end, ..
                } => (node, NO_PARTNER, start, end),
                Step::Two {
                    first,
                    second,
                    start,
                    end,
                    ..
                } => (first, second, start, end),
            };
            position[pivot] = next;
            next += 1;
            if partner != NO_PARTNER {
                position[partner] = next;
                next += 1;
            }
            self.steps.push(PlanStep {
                pivot,
                partner,
                start,
                end,
            });
        }
        self.rows.clear();
        self.rows.extend_from_slice(rows);
        for step in &self.steps {
            self.rows[step.start..step.end].sort_unstable_by_key(|&i| position[i]);
        }
        // Uses, grouped by node (counting sort).
        self.use_start.clear();
        self.use_start.resize(n + 1, 0);
        for &i in &self.rows {
            self.use_start[i + 1] += 1;
        }
        for v in 0..n {
            self.use_start[v + 1] += self.use_start[v];
        }
        self.uses.clear();
        self.uses
            .resize(self.rows.len(), Use { step: 0, offset: 0 });
        let mut fill = self.use_start.clone();
        for (s, step) in self.steps.iter().enumerate() {
            for offset in step.start..step.end {
                let i = self.rows[offset];
                self.uses[fill[i]] = Use { step: s, offset };
                fill[i] += 1;
            }
        }
        // A's entries, each in the column of its node eliminated first.
        let entries = analysis.normalized_entries();
        let owner = |&(hi, lo): &(u32, u32)| {
            let (hi, lo) = (hi as usize, lo as usize);
            if position[hi] < position[lo] {
                (hi, lo)
            } else {
                (lo, hi)
            }
        };
        self.column_start.clear();
        self.column_start.resize(n + 1, 0);
        for entry in entries {
            self.column_start[owner(entry).0 + 1] += 1;
        }
        for v in 0..n {
            self.column_start[v + 1] += self.column_start[v];
        }
        self.column.clear();
        self.column.resize(entries.len(), (0, 0));
        let mut fill = self.column_start.clone();
        for (k, entry) in entries.iter().enumerate() {
            let (col, row) = owner(entry);
            self.column[fill[col]] = (row, k);
            fill[col] += 1;
        }
        self.work.clear();
        self.work.resize(n, 0.0);
        self.work2.clear();
        self.work2.resize(n, 0.0);
        self.multiply_adds = self
            .steps
            .iter()
            .map(|s| {
                let len = s.end - s.start;
                let rank = if s.partner == NO_PARTNER { 1 } else { 2 };
                rank * len * (len + 1) / 2
            })
            .sum();
    }

    /// Multiply-adds of a refactorization along the plan.
    pub(crate) fn cost(&self) -> usize {
        self.multiply_adds
    }

    /// Forgets the plan (it fits no structure until recorded again).
    pub(crate) fn clear(&mut self) {
        self.steps.clear();
    }

    /// True when the plan was recorded on this structure.
    pub(crate) fn fits(&self, analysis: &Analysis) -> bool {
        !self.steps.is_empty() && self.structure == *analysis.adjacency()
    }

    /// Refactorizes `values` along the plan into `out`, testing every pivot with MA27/MA57's
    /// threshold rule at `threshold`; `None` (with `out` partly written and the work vectors
    /// clean) at the first pivot that fails.
    pub(crate) fn replay(
        &mut self,
        analysis: &Analysis,
        values: &[f64],
        threshold: f64,
        out: Factor<'_>,
    ) -> Option<Inertia> {
        out.steps.clear();
        out.rows.clear();
        out.first.clear();
        out.second.clear();
        analysis.row_scales(values, &mut self.row_scale);
        self.blocks.clear();
        let mut inertia = Inertia::default();
        for s in 0..self.steps.len() {
            let step = self.steps[s];
            let pattern = step.start..step.end;
            self.form_column(step.pivot, values, out.first, out.second, false);
            let accepted = if step.partner == NO_PARTNER {
                self.finish_one(step, threshold, &mut inertia)
            } else {
                self.form_column(step.partner, values, out.first, out.second, true);
                self.finish_two(step, threshold, &mut inertia)
            };
            let Some(block) = accepted else {
                self.clear_work(step);
                return None;
            };
            self.blocks.push(block);
            let start = out.rows.len();
            debug_assert_eq!(start, step.start, "patterns are laid out in step order");
            out.rows.extend_from_slice(&self.rows[pattern.clone()]);
            if step.partner == NO_PARTNER {
                let inverse = 1.0 / block[0];
                for &i in &self.rows[pattern] {
                    out.first.push(self.work[i] * inverse);
                    out.second.push(0.0);
                    self.work[i] = 0.0;
                }
                self.work[step.pivot] = 0.0;
                out.steps.push(Step::One {
                    node: step.pivot,
                    inverse,
                    start,
                    end: out.rows.len(),
                });
            } else {
                let [a, b, c] = block;
                let det = a * c - b * b;
                let inverse = [c / det, -b / det, a / det];
                for &i in &self.rows[pattern] {
                    let (c1, c2) = (self.work[i], self.work2[i]);
                    out.first.push(c1 * inverse[0] + c2 * inverse[1]);
                    out.second.push(c1 * inverse[1] + c2 * inverse[2]);
                    self.work[i] = 0.0;
                    self.work2[i] = 0.0;
                }
                for v in [step.pivot, step.partner] {
                    self.work[v] = 0.0;
                    self.work2[v] = 0.0;
                }
                out.steps.push(Step::Two {
                    first: step.pivot,
                    second: step.partner,
                    inverse,
                    start,
                    end: out.rows.len(),
                });
            }
        }
        Some(inertia)
    }

    /// Zeroes the work vectors where `step`'s columns were formed (its pivots and pattern: by
    /// the elimination property nothing else was written).
    fn clear_work(&mut self, step: PlanStep) {
        for k in step.start..step.end {
            let i = self.rows[k];
            self.work[i] = 0.0;
            self.work2[i] = 0.0;
        }
        for v in [step.pivot, step.partner] {
            if v != NO_PARTNER {
                self.work[v] = 0.0;
                self.work2[v] = 0.0;
            }
        }
    }

    /// Forms node `v`'s current column (rows eliminated with or after it) in `work`, or in
    /// `work2` if `second_column`: its entries of `A` minus `L(:, k) D_k L(v, k)^T` of every
    /// earlier step `k` with `v` in its pattern (`first`, `second`: the columns of `L` so far).
    fn form_column(
        &mut self,
        v: usize,
        values: &[f64],
        first: &[f64],
        second: &[f64],
        second_column: bool,
    ) {
        let work = if second_column {
            &mut self.work2
        } else {
            &mut self.work
        };
        for &(row, k) in &self.column[self.column_start[v]..self.column_start[v + 1]] {
            work[row] += values[k];
        }
        for u in &self.uses[self.use_start[v]..self.use_start[v + 1]] {
            let step = self.steps[u.step];
            let [a, b, c] = self.blocks[u.step];
            let rows = &self.rows[u.offset..step.end];
            let l1 = &first[u.offset..step.end];
            if step.partner == NO_PARTNER {
                let coefficient = a * l1[0];
                for (&i, &l) in rows.iter().zip(l1) {
                    // SAFETY: every row index is below n = work.len().
                    unsafe { *work.get_unchecked_mut(i) -= l * coefficient };
                }
            } else {
                let l2 = &second[u.offset..step.end];
                let c1 = a * l1[0] + b * l2[0];
                let c2 = b * l1[0] + c * l2[0];
                for ((&i, &x), &y) in rows.iter().zip(l1).zip(l2) {
                    // SAFETY: as above.
                    unsafe { *work.get_unchecked_mut(i) -= x * c1 + y * c2 };
                }
            }
        }
    }

    /// The 1x1 pivot of `step` from its formed column: its block if it passes the threshold
    /// test, counted into `inertia`.
    fn finish_one(
        &self,
        step: PlanStep,
        threshold: f64,
        inertia: &mut Inertia,
    ) -> Option<[f64; 3]> {
        let d = self.work[step.pivot];
        let lambda = self.peak(&self.work, step);
        let tolerance = ZERO_PIVOT_RELATIVE * self.row_scale[step.pivot];
        if d.abs() <= tolerance || d.abs() < threshold * lambda {
            return None;
        }
        if d > 0.0 {
            inertia.positive += 1;
        } else {
            inertia.negative += 1;
        }
        Some([d, 0.0, 0.0])
    }

    /// The 2x2 pivot of `step` from its two formed columns: its block if it is nonsingular
    /// and passes the threshold test `|D^-1| (lambda_p, lambda_r)^T <= 1 / threshold`,
    /// counted into `inertia`.
    fn finish_two(
        &self,
        step: PlanStep,
        threshold: f64,
        inertia: &mut Inertia,
    ) -> Option<[f64; 3]> {
        let (p, r) = (step.pivot, step.partner);
        let (a, b, c) = (self.work[p], self.work[r], self.work2[r]);
        let det = a * c - b * b;
        let scale = a.abs().max(b.abs()).max(c.abs());
        if det.abs() <= ZERO_PIVOT_RELATIVE * scale * scale {
            return None;
        }
        let (lambda_p, lambda_r) = (self.peak(&self.work, step), self.peak(&self.work2, step));
        let bound = det.abs() / threshold;
        if c.abs() * lambda_p + b.abs() * lambda_r > bound
            || b.abs() * lambda_p + a.abs() * lambda_r > bound
        {
            return None;
        }
        count_two(inertia, a, c, det);
        Some([a, b, c])
    }

    /// The largest magnitude of `work` over the pattern of `step`.
    fn peak(&self, work: &[f64], step: PlanStep) -> f64 {
        self.rows[step.start..step.end]
            .iter()
            .fold(0.0_f64, |m, &i| m.max(work[i].abs()))
    }
}
