//! Refactorization along a recorded elimination: the pivots and column patterns of a dynamic
//! factorization, redone for new values of the same structure.
//!
//! IPOPT factorizes one structure with slowly changing values dozens of times per solve, so
//! the previous pivots usually stay acceptable. With the order and every column's pattern
//! known, each column is formed in place: its entries of `A` and the updates of the earlier
//! columns go straight to where its values wait for their step, through indexes computed once
//! per recorded elimination, instead of Schur updates scattered over the packed lower
//! triangle of the dynamic phase.
//!
//! Consecutive steps whose patterns nest form a supernode: their columns share one row list,
//! so once the last of them is done they update each later column together, one short dot
//! product per row over the supernode's columns of `L`, instead of one pass per step. The
//! columns of a supernode take the updates of its earlier columns the same way when their
//! step comes. The updates read the columns where the steps leave them, in the factor and in
//! the formed columns (zeroed once the supernode is done), not from copies.

use std::sync::atomic::{AtomicU64, Ordering};

use crate::analysis::Analysis;
use crate::factor::{Inertia, NO_PARTNER, Step, ZERO_PIVOT_RELATIVE, count_two};
#[cfg(target_arch = "x86_64")]
use crate::lanes::Avx2;
use crate::lanes::{Lanes, Portable};

/// One recorded step: its pivot, its 2x2 partner ([`NO_PARTNER`] for a 1x1 pivot), the
/// range of its pattern in [`Plan::rows`], its supernode, the position of its (first) pivot
/// among the supernode's columns, where its pivot's formed column starts in [`Plan::formed`]
/// (its partner's follows) and whether it completes its supernode.
#[derive(Debug, Clone, Copy)]
struct PlanStep {
    pivot: usize,
    partner: usize,
    start: usize,
    end: usize,
    supernode: usize,
    column: usize,
    formed: usize,
    last: bool,
}

impl PlanStep {
    /// Its number of pivots.
    fn rank(&self) -> usize {
        if self.partner == NO_PARTNER { 1 } else { 2 }
    }

    /// Its number of pattern rows.
    fn len(&self) -> usize {
        self.end - self.start
    }
}

/// Consecutive steps, each of whose patterns is the next one's pivots followed by the next
/// one's pattern. Its rows, `Plan::lists[list..list + len]`, are its `width` pivots (its
/// columns) in order, then the last step's pattern; its columns are described from
/// `columns` in [`Plan::columns`]. Its steps' formed columns, `Plan::formed[formed..end]`,
/// keep their values (`L D` before scaling by `D^-1`) until the supernode is done, for the
/// updates to read with its columns of `L`. `targets` is where the indexes of its updates
/// of later columns start in [`Plan::targets`].
#[derive(Debug, Clone, Copy)]
struct Supernode {
    list: usize,
    len: usize,
    width: usize,
    columns: usize,
    formed: usize,
    end: usize,
    targets: usize,
}

/// A column of a supernode, read by the updates straight from where its step leaves it:
/// its entries of `L` at row `offset` and below start at `factor` in [`Factor::first`] (in
/// [`Factor::second`] for the second column of a 2x2 step), its formed values at those rows
/// at `formed` in [`Plan::formed`]. Copies in blocks of their own cost two stores an entry,
/// as many as the rest of keeping a pivot.
#[derive(Debug, Clone, Copy)]
struct Column {
    second: bool,
    factor: usize,
    formed: usize,
    offset: usize,
}

/// The identity of the next recorded elimination (0 stands for none).
static NEXT_PLAN: AtomicU64 = AtomicU64::new(1);

/// A recorded elimination (order, patterns sorted by elimination position, supernodes and
/// the indexes a refactorization follows) and its work space.
///
/// Every node's formed column (its rows eliminated with or after it: itself, for the first
/// pivot of a 2x2 step its partner, then its step's pattern) has a place in `formed`, from
/// `formed_start[node]`; the places are zero between refactorizations.
#[derive(Debug, Clone, Default)]
pub(crate) struct Plan {
    /// The identity of the analysis it was recorded on, and its dimension and entries, which
    /// decide the places of the values: a replay on another structure is void.
    analysis: u64,
    dimension: usize,
    entries: Vec<(u32, u32)>,
    /// Its identity, new at every recording (see [`Factor::patterns`]).
    id: u64,
    steps: Vec<PlanStep>,
    rows: Vec<usize>,
    supernodes: Vec<Supernode>,
    /// The row lists of the supernodes, concatenated.
    lists: Vec<usize>,
    formed_start: Vec<usize>,
    formed: Vec<f64>,
    /// For every value of `A`, its place in `formed` (entries of one place are summed).
    entry_places: Vec<u32>,
    /// For every supernode, the places its updates go to: for each of its rows `q` after its
    /// columns, those of rows `q..` in the formed column of row `q`'s node.
    targets: Vec<u32>,
    /// The supernodes' columns, concatenated.
    columns: Vec<Column>,
    /// Multiply-adds of a refactorization along the plan.
    multiply_adds: usize,
}

/// The output of a factorization, shared with the dynamic phase: the steps and their columns
/// of `L` (`rows`, `first`, `second` as in [`Step`]).
pub(crate) struct Factor<'a> {
    pub steps: &'a mut Vec<Step>,
    pub rows: &'a mut Vec<usize>,
    pub first: &'a mut Vec<f64>,
    pub second: &'a mut Vec<f64>,
    /// The plan whose patterns `rows` holds, with `second` zero at its 1x1 steps (0 for
    /// none): its replays leave them as they are, the other writers set this.
    pub patterns: &'a mut u64,
}

/// The matrix being refactorized, for the zero-pivot test.
struct Values<'a> {
    analysis: &'a Analysis,
    values: &'a [f64],
    /// [`ZERO_PIVOT_RELATIVE`] times the largest magnitude of all values: at least every
    /// row's zero-pivot tolerance.
    tolerance: f64,
}

impl Values<'_> {
    /// True when the pivot `d` of node `v` is zero to working precision: at most
    /// [`ZERO_PIVOT_RELATIVE`] times its row's scale, which is computed only when `d` is that
    /// small against the largest value.
    fn zero_pivot(&self, d: f64, v: usize) -> bool {
        d.abs() <= self.tolerance
            && d.abs() <= ZERO_PIVOT_RELATIVE * self.analysis.row_scale(v, self.values)
    }
}

impl Plan {
    /// Records the elimination `steps` (with patterns in `rows`) of a successful
    /// factorization of a matrix of `analysis`.
    pub(crate) fn record(&mut self, analysis: &Analysis, steps: &[Step], rows: &[usize]) {
        let n = analysis.dimension();
        self.analysis = analysis.id();
        self.dimension = n;
        self.entries.clear();
        self.entries
            .extend_from_slice(analysis.normalized_entries());
        self.id = NEXT_PLAN.fetch_add(1, Ordering::Relaxed);
        let mut position = vec![0; n];
        let mut step_of = vec![0; n];
        let mut order = Vec::with_capacity(n);
        let mut next = 0;
        self.steps.clear();
        for (s, step) in steps.iter().enumerate() {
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
            for v in [pivot, partner] {
                if v != NO_PARTNER {
                    position[v] = next;
                    step_of[v] = s;
                    order.push(v);
                    next += 1;
                }
            }
            self.steps.push(PlanStep {
                pivot,
                partner,
                start,
                end,
                supernode: 0,
                column: 0,
                formed: 0,
                last: false,
            });
        }
        self.sort_patterns(rows, &position, &order);
        self.group_supernodes();
        self.lay_out_formed(n);
        // Refilled in place: a fresh allocation of the larger plans' indexes is fresh pages.
        let mut entry_places = std::mem::take(&mut self.entry_places);
        let mut targets = std::mem::take(&mut self.targets);
        let places = Places {
            plan: self,
            position: &position,
            step_of: &step_of,
        };
        places.fill(analysis, &mut entry_places, &mut targets);
        self.entry_places = entry_places;
        self.targets = targets;
        self.multiply_adds = self
            .steps
            .iter()
            .map(|s| s.rank() * s.len() * (s.len() + 1) / 2)
            .sum();
    }

    /// Copies `rows` into [`Self::rows`] with every step's pattern sorted by elimination
    /// `position` (`order` lists the nodes by it): the nodes are dealt, in that order, to the
    /// patterns that hold them, in time linear in the patterns (a sort of each took a quarter
    /// of the recording).
    fn sort_patterns(&mut self, rows: &[usize], position: &[usize], order: &[usize]) {
        // The steps whose patterns hold each position's node, grouped by position from
        // `holders_start[p]` (a counting sort).
        let mut holders_start = vec![0; order.len() + 1];
        for &v in rows {
            holders_start[position[v] + 1] += 1;
        }
        for p in 0..order.len() {
            holders_start[p + 1] += holders_start[p];
        }
        let mut fill = holders_start.clone();
        let mut holders = vec![0; rows.len()];
        for (s, step) in self.steps.iter().enumerate() {
            for &v in &rows[step.start..step.end] {
                let slot = &mut fill[position[v]];
                holders[*slot] = s;
                *slot += 1;
            }
        }
        let mut ends: Vec<usize> = self.steps.iter().map(|step| step.start).collect();
        // Every entry is written below.
        self.rows.clear();
        self.rows.resize(rows.len(), 0);
        for (p, &v) in order.iter().enumerate() {
            for &s in &holders[holders_start[p]..holders_start[p + 1]] {
                self.rows[ends[s]] = v;
                ends[s] += 1;
            }
        }
    }

    /// True when the sorted pattern of `previous` is `step`'s pivots followed by its pattern.
    fn nests(&self, previous: PlanStep, step: PlanStep) -> bool {
        let rank = step.rank();
        let earlier = &self.rows[previous.start..previous.end];
        earlier.len() == rank + step.len()
            && earlier[0] == step.pivot
            && (rank == 1 || earlier[1] == step.partner)
            && earlier[rank..] == self.rows[step.start..step.end]
    }

    /// Groups the steps into supernodes (maximal runs whose patterns nest) and lists their
    /// rows.
    fn group_supernodes(&mut self) {
        self.supernodes.clear();
        self.lists.clear();
        for s in 0..self.steps.len() {
            let step = self.steps[s];
            if s == 0 || !self.nests(self.steps[s - 1], step) {
                let list = self.lists.len();
                self.lists.push(step.pivot);
                if step.partner != NO_PARTNER {
                    self.lists.push(step.partner);
                }
                self.lists
                    .extend_from_slice(&self.rows[step.start..step.end]);
                self.supernodes.push(Supernode {
                    list,
                    len: self.lists.len() - list,
                    width: 0,
                    columns: 0,
                    formed: 0,
                    end: 0,
                    targets: 0,
                });
            }
            if s > 0 {
                self.steps[s - 1].last = self.steps[s - 1].supernode != self.supernodes.len() - 1;
            }
            let index = self.supernodes.len() - 1;
            let supernode = &mut self.supernodes[index];
            self.steps[s].supernode = index;
            self.steps[s].column = supernode.width;
            supernode.width += step.rank();
        }
        if let Some(step) = self.steps.last_mut() {
            step.last = true;
        }
        // Each row q after the columns updates the rows from q on (see `Places::fill`).
        let mut targets = 0;
        for supernode in &mut self.supernodes {
            supernode.targets = targets;
            let later = supernode.len - supernode.width;
            targets += later * (later + 1) / 2;
        }
    }

    /// Places every node's formed column in `formed` (zeroed), in step order, and describes
    /// the supernodes' columns.
    fn lay_out_formed(&mut self, n: usize) {
        self.formed_start.clear();
        self.formed_start.resize(n, 0);
        self.columns.clear();
        let mut next = 0;
        for step in &mut self.steps {
            let supernode = &mut self.supernodes[step.supernode];
            if step.column == 0 {
                supernode.columns = self.columns.len();
                supernode.formed = next;
            }
            // The nesting the updates' unchecked reads rely on: every step's pivots and
            // pattern make up the supernode's rows from its column on.
            assert_eq!(
                step.column + step.rank() + step.len(),
                supernode.len,
                "a step's pattern ends with its supernode's"
            );
            step.formed = next;
            self.formed_start[step.pivot] = next;
            let offset = step.column + step.rank();
            self.columns.push(Column {
                second: false,
                factor: step.start,
                formed: next + step.rank(),
                offset,
            });
            next += step.rank() + step.len();
            if step.partner != NO_PARTNER {
                self.formed_start[step.partner] = next;
                self.columns.push(Column {
                    second: true,
                    factor: step.start,
                    formed: next + 1,
                    offset,
                });
                next += 1 + step.len();
            }
            supernode.end = next;
        }
        self.formed.clear();
        self.formed.resize(next, 0.0);
    }

    /// Multiply-adds of a refactorization along the plan.
    pub(crate) fn cost(&self) -> usize {
        self.multiply_adds
    }

    /// Forgets the plan (it fits no structure until recorded again).
    pub(crate) fn clear(&mut self) {
        self.steps.clear();
    }

    /// True when the plan was recorded on this structure: on this analysis (or a clone), or
    /// on another of the same entries in the same order, which decide the graph and the
    /// places of the values (another order of them would put the values in wrong places).
    pub(crate) fn fits(&self, analysis: &Analysis) -> bool {
        !self.steps.is_empty()
            && (self.analysis == analysis.id()
                || (self.dimension == analysis.dimension()
                    && self.entries == analysis.normalized_entries()))
    }

    /// Refactorizes `values` along the plan into `out`, testing every pivot with MA27/MA57's
    /// threshold rule at `threshold`; `None` (with `out` partly written and the work space
    /// clean) at the first pivot that fails.
    ///
    /// Compiled for AVX2 too where the processor has it, with the inner loops on four rows
    /// in one register ([`Avx2`]): the default x86-64 target's two-operand SSE2 code takes a
    /// register copy for most products, and its vectors are half as wide. The same
    /// operations in the same order either way (no fused multiply-add), so the same results
    /// bit for bit.
    pub(crate) fn replay(
        &mut self,
        analysis: &Analysis,
        values: &[f64],
        threshold: f64,
        out: Factor<'_>,
    ) -> Option<Inertia> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2.
            return unsafe { self.replay_avx2(analysis, values, threshold, out) };
        }
        self.replay_along::<Portable>(analysis, values, threshold, out)
    }

    /// [`Self::replay`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn replay_avx2(
        &mut self,
        analysis: &Analysis,
        values: &[f64],
        threshold: f64,
        out: Factor<'_>,
    ) -> Option<Inertia> {
        self.replay_along::<Avx2>(analysis, values, threshold, out)
    }

    /// The body of [`Self::replay`], with everything it calls inlined into both versions,
    /// its inner loops on `L`'s lanes.
    #[inline(always)]
    fn replay_along<L: Lanes>(
        &mut self,
        analysis: &Analysis,
        values: &[f64],
        threshold: f64,
        mut out: Factor<'_>,
    ) -> Option<Inertia> {
        // Every entry is written by its step (the patterns are laid out in step order), its
        // pattern and a 1x1 step's zero second column only when `out` holds another plan's.
        let len = self.rows.len();
        let fresh = *out.patterns != self.id;
        out.steps.clear();
        out.first.resize(len, 0.0);
        if fresh {
            *out.patterns = 0;
            out.rows.resize(len, 0);
            out.second.resize(len, 0.0);
        }
        // A local slice: stores through `self.formed` would reload its pointer every value.
        let formed = self.formed.as_mut_slice();
        let mut largest = 0.0;
        for (&place, &v) in self.entry_places.iter().zip(values) {
            // SAFETY: `Places::fill` checks every place against the length of `formed`.
            unsafe { *formed.get_unchecked_mut(place as usize) += v };
            largest = larger(largest, v.abs());
        }
        let matrix = Values {
            analysis,
            values,
            tolerance: ZERO_PIVOT_RELATIVE * largest,
        };
        let mut inertia = Inertia::default();
        for s in 0..self.steps.len() {
            let step = self.steps[s];
            let supernode = self.supernodes[step.supernode];
            if step.column > 0 {
                self.update_within::<L>(supernode, step, step.formed, step.column, &out);
            }
            let kept = if step.partner == NO_PARTNER {
                self.finish_one::<L>(step, threshold, &matrix, &mut inertia, &mut out, fresh)
            } else {
                if step.column > 0 {
                    let partner = step.formed + 2 + step.len();
                    self.update_within::<L>(supernode, step, partner, step.column + 1, &out);
                }
                self.finish_two::<L>(step, threshold, &mut inertia, &mut out, fresh)
            };
            let Some(kept) = kept else {
                // The earlier supernodes' places are zero already.
                self.formed[supernode.formed..].fill(0.0);
                return None;
            };
            out.steps.push(kept);
            if step.last {
                self.update_later::<L>(supernode, &out);
                self.formed[supernode.formed..supernode.end].fill(0.0);
            }
        }
        *out.patterns = self.id;
        Some(inertia)
    }

    /// Subtracts from the formed column at `start`, of the node at position `q` in
    /// `supernode` (of `step`), the contributions of the supernode's columns before `step`:
    /// its rows are the supernode's rows from `q` on.
    #[inline(always)]
    fn update_within<L: Lanes>(
        &mut self,
        supernode: Supernode,
        step: PlanStep,
        start: usize,
        q: usize,
        out: &Factor<'_>,
    ) {
        let count = supernode.len - q;
        assert!(start + count <= self.formed.len());
        let columns = &self.columns[supernode.columns..supernode.columns + step.column];
        let factor = [out.first.as_ptr(), out.second.as_ptr()];
        // SAFETY: the columns before `step` hold the supernode's rows from q on (their
        // patterns end with the supernode's, asserted by `lay_out_formed`), and so does the
        // formed column at `start` (asserted above).
        unsafe {
            subtract_columns::<L>(
                self.formed.as_mut_ptr(),
                count,
                Adjacent(start),
                columns,
                q,
                factor,
            );
        }
    }

    /// Subtracts the contributions of the completed `supernode` from the formed columns of
    /// its later rows, eight of its columns at a time (each eight's sum subtracted on its own,
    /// in order, as [`subtract_columns`] does).
    #[inline(always)]
    fn update_later<L: Lanes>(&mut self, supernode: Supernode, out: &Factor<'_>) {
        let columns = supernode.columns..supernode.columns + supernode.width;
        for first in columns.step_by(8) {
            match (supernode.columns + supernode.width - first).min(8) {
                1 => self.update_later_piece::<L, 1>(supernode, first, out),
                2 => self.update_later_piece::<L, 2>(supernode, first, out),
                3 => self.update_later_piece::<L, 3>(supernode, first, out),
                4 => self.update_later_piece::<L, 4>(supernode, first, out),
                5 => self.update_later_piece::<L, 5>(supernode, first, out),
                6 => self.update_later_piece::<L, 6>(supernode, first, out),
                7 => self.update_later_piece::<L, 7>(supernode, first, out),
                _ => self.update_later_piece::<L, 8>(supernode, first, out),
            }
        }
    }

    /// [`Self::update_later`] for the `W` columns of `supernode` from `first` in
    /// [`Self::columns`].
    #[inline(always)]
    fn update_later_piece<L: Lanes, const W: usize>(
        &mut self,
        supernode: Supernode,
        first: usize,
        out: &Factor<'_>,
    ) {
        let len = supernode.len;
        let later = len - supernode.width;
        let columns: &[Column; W] = (self.columns[first..first + W])
            .try_into()
            .expect("W columns");
        let targets = &self.targets[supernode.targets..supernode.targets + later * (later + 1) / 2];
        let formed = self.formed.as_mut_ptr();
        let bases = Bases::new(columns, [out.first.as_ptr(), out.second.as_ptr()], formed);
        let mut at = 0;
        for q in supernode.width..len {
            let count = len - q;
            // SAFETY: the rows after the supernode's columns take `len - q` targets each,
            // `targets.len()` together; the columns hold the rows from q on (asserted by
            // `lay_out_formed`); every target is a place in `formed` (`Places::fill` finds each
            // among its column's rows).
            unsafe {
                let targets = targets.get_unchecked(at..at + count);
                let (rows, coefficients) = bases.at(q);
                subtract::<L, W>(formed, count, Scattered(targets), &rows, &coefficients);
            }
            at += count;
        }
    }

    /// The 1x1 pivot of `step` from its formed column, kept if it is not zero and passes the
    /// threshold test, counted into `inertia`. The threshold test follows the keeping, whose
    /// pass over the column finds its peak too; a failing pivot's column stays in `out`,
    /// which the abandoned replay does not read.
    #[inline(always)]
    fn finish_one<L: Lanes>(
        &mut self,
        step: PlanStep,
        threshold: f64,
        matrix: &Values<'_>,
        inertia: &mut Inertia,
        out: &mut Factor<'_>,
        fresh: bool,
    ) -> Option<Step> {
        let d = self.formed[step.formed];
        if matrix.zero_pivot(d, step.pivot) {
            return None;
        }
        let (kept, lambda) = self.keep_one::<L>(step, d, out, fresh);
        if d.abs() < threshold * lambda {
            return None;
        }
        if d > 0.0 {
            inertia.positive += 1;
        } else {
            inertia.negative += 1;
        }
        Some(kept)
    }

    /// The 2x2 pivot of `step` from its two formed columns, kept if it is nonsingular and
    /// passes the threshold test `|D^-1| (lambda_p, lambda_r)^T <= 1 / threshold`, counted
    /// into `inertia`.
    #[inline(always)]
    fn finish_two<L: Lanes>(
        &mut self,
        step: PlanStep,
        threshold: f64,
        inertia: &mut Inertia,
        out: &mut Factor<'_>,
        fresh: bool,
    ) -> Option<Step> {
        let (p, r) = (step.formed, step.formed + 2 + step.len());
        let (a, b, c) = (self.formed[p], self.formed[p + 1], self.formed[r]);
        let det = a * c - b * b;
        let scale = a.abs().max(b.abs()).max(c.abs());
        if det.abs() <= ZERO_PIVOT_RELATIVE * scale * scale {
            return None;
        }
        let len = step.len();
        let lambda_p = peak::<L>(&self.formed[p + 2..p + 2 + len]);
        let lambda_r = peak::<L>(&self.formed[r + 1..r + 1 + len]);
        let bound = det.abs() / threshold;
        if c.abs() * lambda_p + b.abs() * lambda_r > bound
            || b.abs() * lambda_p + a.abs() * lambda_r > bound
        {
            return None;
        }
        count_two(inertia, a, c, det);
        Some(self.keep_two(step, [a, b, c], out, fresh))
    }

    /// Keeps the 1x1 pivot `d` of `step`: its column of `L` into `out` (with its pattern if
    /// `fresh`); returns the step and the largest magnitude in its formed column (below the
    /// pivot), which stays for the updates until its supernode is done.
    #[inline(always)]
    fn keep_one<L: Lanes>(
        &mut self,
        step: PlanStep,
        d: f64,
        out: &mut Factor<'_>,
        fresh: bool,
    ) -> (Step, f64) {
        let inverse = 1.0 / d;
        let pattern = step.start..step.end;
        let start = step.formed;
        let formed = &self.formed[start + 1..start + 1 + step.len()];
        let first = &mut out.first[pattern.clone()];
        let lambda = scale_column::<L>(formed, first, inverse);
        if fresh {
            out.rows[pattern.clone()].copy_from_slice(&self.rows[pattern.clone()]);
            out.second[pattern].fill(0.0);
        }
        let kept = Step::One {
            node: step.pivot,
            inverse,
            start: step.start,
            end: step.end,
        };
        (kept, lambda)
    }

    /// Keeps the accepted 2x2 pivot `[a, b, c]` of `step` like [`Self::keep_one`].
    #[inline(always)]
    fn keep_two(
        &mut self,
        step: PlanStep,
        [a, b, c]: [f64; 3],
        out: &mut Factor<'_>,
        fresh: bool,
    ) -> Step {
        let det = a * c - b * b;
        let inverse = [c / det, -b / det, a / det];
        let len = step.len();
        let (p, r) = (step.formed, step.formed + 2 + len);
        let pattern = step.start..step.end;
        let columns =
            (self.formed[p + 2..p + 2 + len].iter()).zip(&self.formed[r + 1..r + 1 + len]);
        let factor = (out.first[pattern.clone()].iter_mut()).zip(&mut out.second[pattern.clone()]);
        for ((l1, l2), (&c1, &c2)) in factor.zip(columns) {
            *l1 = c1 * inverse[0] + c2 * inverse[1];
            *l2 = c1 * inverse[1] + c2 * inverse[2];
        }
        if fresh {
            out.rows[pattern.clone()].copy_from_slice(&self.rows[pattern]);
        }
        Step::Two {
            first: step.pivot,
            second: step.partner,
            inverse,
            start: step.start,
            end: step.end,
        }
    }
}

/// The places of a plan's values in its formed columns, computed when it is recorded.
struct Places<'a> {
    plan: &'a Plan,
    position: &'a [usize],
    step_of: &'a [usize],
}

impl Places<'_> {
    /// The place of every value of `A` (in the formed column of its node eliminated first)
    /// into `entries`, and those every supernode's updates go to (see [`Plan::targets`]) into
    /// `targets`, in supernode order. The rows of a supernode from `q` on are among those of
    /// the formed column of row `q`'s node (the elimination made them its neighbours), in the
    /// same order.
    ///
    /// Node by node, the offsets of its formed column's rows are laid out once for every value
    /// and supernode row that looks them up: a search of the column for each walked it once per
    /// supernode row, a fifth of the dynamic factorization's time.
    fn fill(&self, analysis: &Analysis, entries: &mut Vec<u32>, targets: &mut Vec<u32>) {
        let plan = self.plan;
        let n = plan.formed_start.len();
        let values = analysis.normalized_entries();
        let earlier: Vec<usize> = (values.iter())
            .map(|&(hi, lo)| {
                let (hi, lo) = (hi as usize, lo as usize);
                if self.position[hi] < self.position[lo] {
                    hi
                } else {
                    lo
                }
            })
            .collect();
        // Every supernode row after its columns, as (supernode, row); sized first, as a
        // collected `flat_map` grows by copies.
        let count = (plan.supernodes.iter())
            .map(|supernode| supernode.len - supernode.width)
            .sum();
        let mut later_rows = Vec::with_capacity(count);
        for (s, supernode) in plan.supernodes.iter().enumerate() {
            later_rows.extend((supernode.width..supernode.len).map(|q| (s, q)));
        }
        let row_node = |&(s, q): &(usize, usize)| plan.lists[plan.supernodes[s].list + q];
        let (value_start, value_order) = group_by(n, &earlier);
        let nodes: Vec<usize> = later_rows.iter().map(row_node).collect();
        let (row_start, row_order) = group_by(n, &nodes);
        entries.clear();
        entries.resize(values.len(), 0);
        targets.clear();
        targets.resize(
            plan.supernodes.last().map_or(0, |last| {
                let later = last.len - last.width;
                last.targets + later * (later + 1) / 2
            }),
            0,
        );
        // For each row, the node whose formed column was laid out last (high half) and the
        // row's place there (low half): one load and test per lookup.
        let mut place_of = vec![u64::MAX; n];
        for v in 0..n {
            let (own_values, own_rows) = (
                &value_order[value_start[v]..value_start[v + 1]],
                &row_order[row_start[v]..row_start[v + 1]],
            );
            if own_values.is_empty() && own_rows.is_empty() {
                continue;
            }
            let step = plan.steps[self.step_of[v]];
            let leading = if v == step.pivot { step.rank() } else { 1 };
            let start = plan.formed_start[v];
            let pattern = &plan.rows[step.start..step.end];
            assert!(start + leading + pattern.len() <= plan.formed.len());
            // Fit u32: the formed columns hold at most n + n^2 values, n <= MAX_DIMENSION.
            let owned = |k: usize| ((v as u64) << 32) | (start + k) as u64;
            place_of[v] = owned(0);
            if leading == 2 {
                place_of[step.partner] = owned(1);
            }
            for (k, &row) in pattern.iter().enumerate() {
                place_of[row] = owned(leading + k);
            }
            let place = |row: usize| {
                let owned = place_of[row];
                assert_eq!(
                    owned >> 32,
                    v as u64,
                    "the elimination puts every later neighbour in the pattern"
                );
                owned as u32
            };
            for &e in own_values {
                let (hi, lo) = values[e];
                entries[e] = place(hi as usize + lo as usize - v);
            }
            for &r in own_rows {
                let (s, q) = later_rows[r];
                let supernode = plan.supernodes[s];
                let (later, t) = (supernode.len - supernode.width, q - supernode.width);
                // Row q's targets follow those of the t rows before it, later - t' each.
                let at = supernode.targets + t * later - t * t.saturating_sub(1) / 2;
                let list = &plan.lists[supernode.list + q..supernode.list + supernode.len];
                for (target, &row) in targets[at..at + list.len()].iter_mut().zip(list) {
                    *target = place(row);
                }
            }
        }
    }
}

/// The indexes of `keys` (each below `n`) grouped by key, in increasing order within a group
/// (a counting sort): the group of key `k` is `order[start[k]..start[k + 1]]`.
fn group_by(n: usize, keys: &[usize]) -> (Vec<usize>, Vec<usize>) {
    let mut start = vec![0; n + 1];
    for &k in keys {
        start[k + 1] += 1;
    }
    for k in 0..n {
        start[k + 1] += start[k];
    }
    let mut next = start.clone();
    let mut order = vec![0; keys.len()];
    for (i, &k) in keys.iter().enumerate() {
        order[next[k]] = i;
        next[k] += 1;
    }
    (start, order)
}

/// The larger of `m` and `x`, `m` if `x` is NaN like [`f64::max`]; cheaper than it since `m`
/// is never NaN here.
#[inline(always)]
fn larger(m: f64, x: f64) -> f64 {
    if x > m { x } else { m }
}

/// `target[r] -= sum` over the rows `r` in `0..count` from row `q` on, with `sum` the
/// products of the `columns`' entries of `L` in row `q + r` and their formed values in row
/// `q` (the coefficients), eight columns at a time (each eight's sum subtracted on its own,
/// in order). `factor` is [`Factor::first`] and [`Factor::second`].
///
/// # Safety
///
/// Every column holds the rows `q..q + count` (`offset <= q`, its entries of `L` and formed
/// values that far within their arrays), no target is among them, and every target is a
/// place in `formed`; `L`'s operations run on this processor.
#[inline(always)]
unsafe fn subtract_columns<L: Lanes>(
    formed: *mut f64,
    count: usize,
    target: impl Targets,
    columns: &[Column],
    q: usize,
    factor: [*const f64; 2],
) {
    for columns in columns.chunks(8) {
        // SAFETY: by the caller's promise.
        unsafe {
            match columns.len() {
                1 => subtract_piece::<L, 1>(formed, count, target, columns, q, factor),
                2 => subtract_piece::<L, 2>(formed, count, target, columns, q, factor),
                3 => subtract_piece::<L, 3>(formed, count, target, columns, q, factor),
                4 => subtract_piece::<L, 4>(formed, count, target, columns, q, factor),
                5 => subtract_piece::<L, 5>(formed, count, target, columns, q, factor),
                6 => subtract_piece::<L, 6>(formed, count, target, columns, q, factor),
                7 => subtract_piece::<L, 7>(formed, count, target, columns, q, factor),
                _ => subtract_piece::<L, 8>(formed, count, target, columns, q, factor),
            }
        }
    }
}

/// [`subtract_columns`] for a piece of `W` columns.
///
/// # Safety
///
/// As for [`subtract_columns`].
#[inline(always)]
unsafe fn subtract_piece<L: Lanes, const W: usize>(
    formed: *mut f64,
    count: usize,
    target: impl Targets,
    columns: &[Column],
    q: usize,
    factor: [*const f64; 2],
) {
    let columns: &[Column; W] = columns.try_into().expect("W columns");
    // SAFETY: by the caller's promise.
    unsafe {
        let (rows, coefficients) = Bases::new(columns, factor, formed).at(q);
        subtract::<L, W>(formed, count, target, &rows, &coefficients);
    }
}

/// For `W` columns, where their entries of `L` and their formed values of row 0 of their
/// supernode would be (outside the arrays above a column's rows, hence wrapping pointers):
/// every row's are a fixed offset from these.
struct Bases<const W: usize> {
    rows: [*const f64; W],
    formed: [*const f64; W],
}

impl<const W: usize> Bases<W> {
    /// The bases of `columns`, with `factor` [`Factor::first`] and [`Factor::second`].
    #[inline(always)]
    fn new(columns: &[Column; W], factor: [*const f64; 2], formed: *const f64) -> Self {
        Self {
            rows: std::array::from_fn(|k| {
                let column = columns[k];
                (factor[column.second as usize].wrapping_add(column.factor))
                    .wrapping_sub(column.offset)
            }),
            formed: std::array::from_fn(|k| {
                let column = columns[k];
                formed
                    .wrapping_add(column.formed)
                    .wrapping_sub(column.offset)
            }),
        }
    }

    /// Where the columns' entries of `L` from row `q` on start, and their formed values in
    /// row `q`.
    ///
    /// # Safety
    ///
    /// Every column holds row `q`.
    #[inline(always)]
    unsafe fn at(&self, q: usize) -> ([*const f64; W], [f64; W]) {
        // SAFETY: by the caller's promise, row q of every column is within its arrays.
        unsafe {
            (
                std::array::from_fn(|k| self.rows[k].wrapping_add(q)),
                std::array::from_fn(|k| *self.formed[k].wrapping_add(q)),
            )
        }
    }
}

/// The places in `formed` a [`subtract`] takes its rows' sums from.
///
/// # Safety
///
/// The methods write `formed` at the places of the rows they are given, which the caller
/// promises are within it.
trait Targets: Copy {
    /// `formed[place(r + i)] -= sums[i]` for the four rows from `r` on.
    unsafe fn subtract_four<L: Lanes>(self, formed: *mut f64, r: usize, sums: L::V);

    /// `formed[place(r)] -= sum`.
    unsafe fn subtract_one(self, formed: *mut f64, r: usize, sum: f64);
}

/// Rows in adjacent places from the one given: a formed column taking the updates of its
/// supernode's earlier columns.
#[derive(Clone, Copy)]
struct Adjacent(usize);

impl Targets for Adjacent {
    #[inline(always)]
    unsafe fn subtract_four<L: Lanes>(self, formed: *mut f64, r: usize, sums: L::V) {
        // SAFETY: by the caller's promise, the four places are within `formed`.
        unsafe {
            let place = formed.add(self.0 + r);
            L::store(place, L::sub(L::load(place), sums));
        }
    }

    #[inline(always)]
    unsafe fn subtract_one(self, formed: *mut f64, r: usize, sum: f64) {
        // SAFETY: by the caller's promise.
        unsafe { *formed.add(self.0 + r) -= sum };
    }
}

/// Rows whose places are listed ([`Plan::targets`]): a completed supernode's update of a later
/// column.
#[derive(Clone, Copy)]
struct Scattered<'a>(&'a [u32]);

impl Targets for Scattered<'_> {
    #[inline(always)]
    unsafe fn subtract_four<L: Lanes>(self, formed: *mut f64, r: usize, sums: L::V) {
        // SAFETY: by the caller's promise, rows r..r + 4 are listed and their places within
        // `formed`.
        unsafe {
            for (i, sum) in L::lanes(sums).into_iter().enumerate() {
                *formed.add(*self.0.get_unchecked(r + i) as usize) -= sum;
            }
        }
    }

    #[inline(always)]
    unsafe fn subtract_one(self, formed: *mut f64, r: usize, sum: f64) {
        // SAFETY: by the caller's promise.
        unsafe { *formed.add(*self.0.get_unchecked(r) as usize) -= sum };
    }
}

/// `target[r] -= rows[0][r] * coefficients[0] + rows[1][r] * coefficients[1] + ...` (summed
/// left to right) for `r` in `0..count`, four rows at a time in `L`'s lanes.
///
/// # Safety
///
/// Every row pointer reads `count` values, none a target, every target is a place in
/// `formed`, and `L`'s operations run on this processor.
#[inline(always)]
unsafe fn subtract<L: Lanes, const W: usize>(
    formed: *mut f64,
    count: usize,
    target: impl Targets,
    rows: &[*const f64; W],
    coefficients: &[f64; W],
) {
    let groups = count / 4 * 4;
    // SAFETY: by the caller's promise: r + 3 < count in the groups, r < count after them.
    unsafe {
        let splats: [L::V; W] = std::array::from_fn(|k| L::splat(coefficients[k]));
        let mut r = 0;
        while r < groups {
            let mut sums = L::mul(L::load(rows[0].add(r)), splats[0]);
            for k in 1..W {
                sums = L::add(sums, L::mul(L::load(rows[k].add(r)), splats[k]));
            }
            target.subtract_four::<L>(formed, r, sums);
            r += 4;
        }
        for r in groups..count {
            let mut sum = *rows[0].add(r) * coefficients[0];
            for k in 1..W {
                sum += *rows[k].add(r) * coefficients[k];
            }
            target.subtract_one(formed, r, sum);
        }
    }
}

/// `first = formed * inverse`, entry by entry; returns the largest magnitude in `formed`
/// as [`peak`] does.
#[inline(always)]
fn scale_column<L: Lanes>(formed: &[f64], first: &mut [f64], inverse: f64) -> f64 {
    assert_eq!(formed.len(), first.len());
    let groups = formed.len() / 4 * 4;
    // SAFETY: both slices hold `groups` values and more; `L`'s operations run on this
    // processor by the promise of `Plan::replay_along`'s callers.
    let peaks = unsafe {
        let (scale, mut peaks) = (L::splat(inverse), L::splat(0.0));
        for r in (0..groups).step_by(4) {
            let x = L::load(formed.as_ptr().add(r));
            peaks = L::larger_abs(peaks, x);
            L::store(first.as_mut_ptr().add(r), L::mul(x, scale));
        }
        L::lanes(peaks)
    };
    let mut lambda = peaks.into_iter().fold(0.0, larger);
    for (&x, first) in formed[groups..].iter().zip(&mut first[groups..]) {
        lambda = larger(lambda, x.abs());
        *first = x * inverse;
    }
    lambda
}

/// The largest magnitude in `x` (0 for none), NaN ignored, as a fold of [`larger`] would
/// find it: a maximum of values that are not NaN does not depend on the order they come in.
#[inline(always)]
fn peak<L: Lanes>(x: &[f64]) -> f64 {
    let groups = x.len() / 4 * 4;
    // SAFETY: `x` holds `groups` values and more; `L`'s operations run on this processor by
    // the promise of `Plan::replay_along`'s callers.
    let peaks = unsafe {
        let mut peaks = L::splat(0.0);
        for r in (0..groups).step_by(4) {
            peaks = L::larger_abs(peaks, L::load(x.as_ptr().add(r)));
        }
        L::lanes(peaks)
    };
    (x[groups..].iter()).fold(peaks.into_iter().fold(0.0, larger), |m, v| {
        larger(m, v.abs())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Factorization, REPLAY_PIVOT_THRESHOLD};

    /// Deterministic numbers in [-1, 1).
    fn numbers(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed;
        move || {
            state = (state.wrapping_mul(6_364_136_223_846_793_005))
                .wrapping_add(1_442_695_040_888_963_407);
            2.0 * ((state >> 11) as f64 / (1u64 << 53) as f64) - 1.0
        }
    }

    /// The upper triangle of the symmetric `n x n` row-major `a` as entries and values.
    fn upper(a: &[f64], n: usize) -> (Vec<(usize, usize)>, Vec<f64>) {
        let entries: Vec<_> = (0..n).flat_map(|i| (i..n).map(move |j| (i, j))).collect();
        let values = entries.iter().map(|&(i, j)| a[i * n + j]).collect();
        (entries, values)
    }

    /// The relative residual `|A x - b| / (|A| |x| + |b|)` (max norms) of the factorization's
    /// solution for a right-hand side of `seed`.
    fn residual(factor: &mut Factorization, a: &[f64], n: usize, seed: u64) -> f64 {
        let b: Vec<f64> = (0..n)
            .map({
                let mut next = numbers(seed);
                move |_| next()
            })
            .collect();
        let mut x = b.clone();
        factor.solve(&mut x).unwrap();
        let amax = |v: &[f64]| v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        let r: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| a[i * n + j] * x[j]).sum::<f64>() - b[i])
            .collect();
        amax(&r) / (amax(a) * amax(&x) + amax(&b))
    }

    /// The AVX2 build of a replay computes bit for bit what the portable one does (every
    /// step's inverse pivot block and every entry of `L`), with
    /// supernodes wider than a piece of eight columns that update later rows, and 2x2
    /// pivots: ten nodes coupled to each other and to five hubs, which also couple to each
    /// other and to twenty more (the ten are eliminated first, together); half of the
    /// diagonal is zero.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx2_replay_is_the_portable_one_bit_for_bit() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let n = 35;
        let coupled = |i: usize, j: usize| i < 10 && j < 15 || (10..15).contains(&i) || i >= 15;
        let entries: Vec<(usize, usize)> = (0..n)
            .flat_map(|i| (i..n).map(move |j| (i, j)))
            .filter(|&(i, j)| coupled(i, j))
            .collect();
        let mut next = numbers(17);
        let mut values: Vec<f64> = (entries.iter())
            .map(|&(i, j)| {
                if i != j {
                    next()
                } else if i % 2 == 0 {
                    0.0
                } else {
                    4.0
                }
            })
            .collect();
        let analysis = Analysis::new(n, &entries).unwrap();
        let mut factor = Factorization::new(&analysis);
        factor.factor(&analysis, &values).unwrap();
        let plan = factor.lean_plan().clone();
        assert!(
            plan.supernodes
                .iter()
                .any(|s| s.width > 8 && s.len > s.width)
        );
        assert!(plan.steps.iter().any(|s| s.partner != NO_PARTNER));
        for v in &mut values {
            *v *= 1.0 + 1e-3 * next();
        }
        let replay = |avx2: bool| {
            let mut plan = plan.clone();
            let (mut steps, mut rows, mut first, mut second, mut patterns) =
                (Vec::new(), Vec::new(), Vec::new(), Vec::new(), 0);
            let out = Factor {
                steps: &mut steps,
                rows: &mut rows,
                first: &mut first,
                second: &mut second,
                patterns: &mut patterns,
            };
            let inertia = if avx2 {
                // SAFETY: the processor has AVX2.
                unsafe { plan.replay_avx2(&analysis, &values, REPLAY_PIVOT_THRESHOLD, out) }
            } else {
                plan.replay_along::<Portable>(&analysis, &values, REPLAY_PIVOT_THRESHOLD, out)
            };
            let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            // Debug prints every f64 exactly (the shortest text that reads back to it).
            (inertia, format!("{steps:?}"), bits(&first), bits(&second))
        };
        let portable = replay(false);
        assert!(portable.0.is_some());
        assert_eq!(portable, replay(true));
    }

    /// A dense matrix with a zero diagonal goes through Bunch-Kaufman's 2x2 pivots: its
    /// elimination is one supernode (every pattern is the rest of the clique) with a 2x2
    /// step after its first columns, and a refactorization of nearby values replays it to
    /// the inertia of a fresh factorization and an accurate solution.
    #[test]
    fn a_supernode_takes_two_by_two_pivots_inside() {
        let n = 12;
        let mut next = numbers(3);
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in i + 1..n {
                a[i * n + j] = next();
                a[j * n + i] = a[i * n + j];
            }
        }
        let (entries, mut values) = upper(&a, n);
        let analysis = Analysis::new(n, &entries).unwrap();
        let mut factor = Factorization::new(&analysis);
        factor.factor(&analysis, &values).unwrap();
        let plan = factor.lean_plan();
        assert_eq!(plan.supernodes.len(), 1);
        assert!(
            (plan.steps.iter()).any(|s| s.partner != NO_PARTNER && s.column > 0),
            "{:?}",
            plan.steps
        );
        for (v, &(i, j)) in values.iter_mut().zip(&entries) {
            *v *= 1.0 + 1e-3 * next();
            a[i * n + j] = *v;
            a[j * n + i] = *v;
        }
        let inertia = factor.factor(&analysis, &values).unwrap();
        assert_eq!((factor.replays(), factor.fallbacks()), (1, 0));
        let fresh = Factorization::new(&analysis).factor(&analysis, &values);
        assert_eq!(Ok(inertia), fresh);
        let residual = residual(&mut factor, &a, n, 5);
        assert!(residual < 1e-12, "relative residual {residual:e}");
    }

    /// A replay that meets a failing pivot in the middle of a supernode leaves its formed
    /// columns zero: the dynamic factorization it falls back to is exact, and the plan still
    /// replays the next values. Along the recorded order, the matrix is `L D L^T` for the
    /// first half of the steps plus a trailing block whose first diagonal entry is far below
    /// the threshold against its column.
    #[test]
    fn a_replay_failing_inside_a_supernode_leaves_its_work_space_clean() {
        let n = 12;
        let mut next = numbers(7);
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            a[i * n + i] = 20.0 + next();
            for j in i + 1..n {
                a[i * n + j] = next();
                a[j * n + i] = a[i * n + j];
            }
        }
        let (entries, values) = upper(&a, n);
        let analysis = Analysis::new(n, &entries).unwrap();
        let mut factor = Factorization::new(&analysis);
        factor.factor(&analysis, &values).unwrap();
        let plan = factor.lean_plan();
        assert_eq!((plan.supernodes.len(), plan.steps.len()), (1, n));
        let order: Vec<usize> = plan.steps.iter().map(|s| s.pivot).collect();
        let failing = n / 2;
        // In elimination order: the first `failing` columns of a unit lower L and signs D,
        // then the trailing block.
        let mut b = vec![0.0; n * n];
        let l: Vec<f64> = (0..n * failing).map(|_| 0.5 * next()).collect();
        for k in 0..failing {
            let d = next().signum();
            let column = |i: usize| {
                if i == k {
                    1.0
                } else if i > k {
                    l[i * failing + k]
                } else {
                    0.0
                }
            };
            for i in k..n {
                for j in k..n {
                    b[i * n + j] += column(i) * d * column(j);
                }
            }
        }
        for i in failing..n {
            b[i * n + i] += if i == failing { 1e-12 } else { 20.0 + next() };
            for j in i + 1..n {
                let v = next();
                b[i * n + j] += v;
                b[j * n + i] += v;
            }
        }
        let mut permuted = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                permuted[order[i] * n + order[j]] = b[i * n + j];
            }
        }
        let (_, failing_values) = upper(&permuted, n);
        let inertia = factor.factor(&analysis, &failing_values).unwrap();
        assert_eq!((factor.replays(), factor.fallbacks()), (0, 1));
        assert!(factor.lean_plan().formed.iter().all(|&x| x == 0.0));
        let eigenvalues =
            nalgebra::DMatrix::from_row_slice(n, n, &permuted).symmetric_eigenvalues();
        let negative = eigenvalues.iter().filter(|&&e| e < 0.0).count();
        assert_eq!(
            (inertia.positive, inertia.negative),
            (n - negative, negative)
        );
        let residual_b = residual(&mut factor, &permuted, n, 11);
        assert!(residual_b < 1e-12, "relative residual {residual_b:e}");
        factor.factor(&analysis, &values).unwrap();
        assert_eq!((factor.replays(), factor.fallbacks()), (1, 1));
        let residual_a = residual(&mut factor, &a, n, 13);
        assert!(residual_a < 1e-12, "relative residual {residual_a:e}");
    }
}
