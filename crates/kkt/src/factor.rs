//! The numeric phase: `P A P^T = L D L^T` with Bunch-Kaufman 1x1/2x2 pivots chosen by
//! minimum degree (Bunch & Kaufman 1977, with the 1x1 test relaxed to a pivot threshold as in
//! MA57), the inertia of `D`, and solves with the factor.

use std::sync::Mutex;

use crate::KktError;
use crate::analysis::{Analysis, eliminate};
use crate::bits::{BitMatrix, push_ones};
use crate::buckets::Buckets;
use crate::replay::{Factor, Plan};

/// Bunch-Kaufman's `alpha = (1 + sqrt 17) / 8`, which minimises the worst-case element growth
/// of the 2x2 pivoting rules.
const BUNCH_KAUFMAN_ALPHA: f64 = 0.640_388_203_202_208_4;

/// Smallest clique worth the dense tail factorization.
const DENSE_TAIL_MIN: usize = 8;

/// Adds the inertia of the symmetric 2x2 block `[a, b; b, c]` with determinant `det`.
pub(crate) fn count_two(inertia: &mut Inertia, a: f64, c: f64, det: f64) {
    if det < 0.0 {
        inertia.positive += 1;
        inertia.negative += 1;
    } else if a + c > 0.0 {
        inertia.positive += 2;
    } else {
        inertia.negative += 2;
    }
}

/// Swaps rows and columns `i` and `j` of the full symmetric `m x m` matrix `t`.
fn swap_symmetric(t: &mut [f64], m: usize, i: usize, j: usize) {
    if i == j {
        return;
    }
    for col in 0..m {
        t.swap(i * m + col, j * m + col);
    }
    for row in 0..m {
        t.swap(row * m + i, row * m + j);
    }
}

/// Where row `i` of the packed lower triangle starts: entry (i, j), j <= i, is at
/// `triangle_row(i) + j`.
#[inline(always)]
fn triangle_row(i: usize) -> usize {
    i * (i + 1) / 2
}

/// The buffers of the last dropped factorizations, for the next ones of the process: IPOPT
/// starts every solve with a new factorization, whose first elimination paid more for the
/// first touch of fresh pages (the dense array's, and the plans' once the allocator keeps
/// these in pages of their own) than for its arithmetic.
static SPARES: Mutex<Vec<Spare>> = Mutex::new(Vec::new());

/// Spare buffer sets kept at most: a few cover the systems of different sizes a process
/// alternates between (IPOPT's and its restoration phase's, several primitives'), while
/// bounding the memory the pool holds on to.
const MAX_SPARES: usize = 4;

/// The buffers a factorization leaves to the next: its dense array, zero, and its plans,
/// cleared (a recording overwrites all of a plan).
#[derive(Default)]
struct Spare {
    dense: Vec<f64>,
    plans: [Plan; 2],
}

impl Spare {
    /// The first spare set whose dense array can hold `len` values, else a new one; its array
    /// zero and `len` long. A new array is zeroed by writing, not by a zeroing allocation:
    /// reading a fresh page maps the shared zero page, and the first write faults again.
    fn take(len: usize) -> Self {
        let spare = SPARES.lock().ok().and_then(|mut spares| {
            let k = spares.iter().position(|s| s.dense.capacity() >= len)?;
            Some(spares.swap_remove(k))
        });
        let mut spare = spare.unwrap_or_else(|| Self {
            dense: Vec::with_capacity(len),
            ..Self::default()
        });
        // A spare array is zero up to its length.
        spare.dense.truncate(len);
        spare.dense.resize(len, 0.0);
        spare
    }
}

/// Earlier recordings a factorization keeps at most besides its two plans. The pivots IPOPT's
/// systems accept change over a solve (late, small barrier parameters need 2x2 pivots early
/// ones do not), and the solves of one structure go through similar stages: with only the
/// cheapest and the last recording kept, a stage whose recording a later one had displaced
/// fell back to a dynamic choice (some 30 replays' worth) again when it came back. On the
/// Table I tasks (callgrind, per type) this took 0.6 / 0.8 / 2.0 / 0.6 / 9.0 / 0.9% off the
/// instructions of a solve; 8 did no better.
const MAX_OLDER: usize = 4;

/// Marks a 1x1 pivot in a recorded step.
pub(crate) const NO_PARTNER: usize = usize::MAX;

/// The threshold at which the dynamic choice accepts a 1x1 pivot: IPOPT's `ma57_pivtolmax`,
/// the strictest it ever asks of MA27 or MA57. With MA57's own default of 0.01 the barrier
/// diagonal of nearly fixed variables (1e-3..1e-7 of their Jacobian entries late in a solve)
/// failed so many candidates that minimum degree ran out of acceptable ones: the orders it
/// recorded cost up to 16 times the flops of the first (a Cnt&Cnt solve: 45 k multiply-adds at
/// its first factorization, 720 k at some later ones).
pub const DYNAMIC_PIVOT_THRESHOLD: f64 = 1e-4;

/// The threshold a recorded pivot must still pass for a replay to keep it, a thousandth of
/// IPOPT's default `ma27_pivtol` = `ma57_pivtol` (1e-8). By default IPOPT measures the
/// residual of every search direction and refines it while the residual is above
/// `residual_ratio_max` (1e-10), which takes care of the larger growth this admits (and it
/// perturbs the system when refinement fails). The HOLM solves turn that check off
/// (`fast_step_computation`, see `dcm_holm::benchmark`): a less accurate direction there
/// costs iterations, not accuracy, since IPOPT's convergence test and the plans' verifier
/// measure the NLP itself, and their iterations stayed the same. Keeping a pivot only while
/// Bunch-Kaufman at the dynamic threshold chose it again made 98 of 100 refactorizations of a
/// Cnt2Cnt solve fall back to the dynamic choice. At 1e-8 nearly every replay that still
/// failed (178 of 179 on the Cnt2Cnt tasks) failed on a 1x1 pivot below the threshold, the
/// barrier diagonal of variables near a bound late in a solve, and each dynamic elimination
/// costs about seven replays. At 1e-11 the Table I solves keep their iterations (the same
/// medians on two sets of tasks, 0..15 and 60..120), and per type their dynamic eliminations
/// per solve fall from 3.1-5.1 to 1.8-3.5 (the first of each solve included) and their
/// instructions per solve by 6-14%.
pub const REPLAY_PIVOT_THRESHOLD: f64 = 1e-11;

/// A pivot whose magnitude and coupling are both below this fraction of the largest entry of
/// its original row is taken as zero: the matrix is singular to working precision.
pub(crate) const ZERO_PIVOT_RELATIVE: f64 = 1e-14;

/// Numbers of positive and negative eigenvalues (the factorization fails on a zero one).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Inertia {
    /// Positive eigenvalues.
    pub positive: usize,
    /// Negative eigenvalues.
    pub negative: usize,
}

/// What Bunch-Kaufman's rules pick for a candidate.
#[derive(Debug, Clone, Copy)]
enum Choice {
    One(usize),
    Two(usize, usize),
}

/// One elimination step: its pivot node(s), the inverse of its `D` block and the range of its
/// column(s) of `L` in the factor arrays.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Step {
    One {
        node: usize,
        inverse: f64,
        start: usize,
        end: usize,
    },
    /// `inverse` is `D^{-1}` of the block `[a_pp, a_pr; a_pr, a_rr]` as `[pp, pr, rr]`.
    Two {
        first: usize,
        second: usize,
        inverse: [f64; 3],
        start: usize,
        end: usize,
    },
}

/// A reusable numeric factorization for matrices of one [`Analysis`].
///
/// Work arrays are allocated once, or taken over from a dropped factorization; a dynamic
/// factorization zeroes the entries of the dense array it touched when it is done, so the
/// next one starts from a clean array.
#[derive(Debug, Clone)]
pub struct Factorization {
    n: usize,
    /// The active matrix's lower triangle, packed by rows (see [`triangle_row`]): half the
    /// pages of a square array to touch, which a fresh factorization's first elimination
    /// paid for more than for its arithmetic.
    dense: Vec<f64>,
    /// True when `dense` may not be zero (during a dynamic elimination and after a failed one).
    dirty: bool,
    graph: BitMatrix,
    eliminated: Vec<bool>,
    /// The nodes not yet eliminated, as bits.
    active: Vec<u64>,
    /// Current degree of every node in the elimination graph.
    degree: Vec<usize>,
    /// Failed the 1x1 tests since its column last changed.
    failed: Vec<bool>,
    /// Largest off-diagonal magnitude of each column and its row, NaN when not known for
    /// the column's current values: Bunch-Kaufman's lambda and sigma, asked again and again
    /// for nodes that keep failing and for hubs coupled to many candidates.
    column_max: Vec<(f64, usize)>,
    /// For a failed node: the fill and partner of the 2x2 pivot Bunch-Kaufman proposed.
    two_by_two: Vec<Option<(usize, usize)>>,
    /// Untried or retried nodes by degree.
    singles: Buckets,
    /// Failed nodes with a proposed 2x2 pivot, by that pivot's fill.
    pairs: Buckets,
    /// Nodes eliminated so far in this factorization.
    done: usize,
    /// Set when the remaining nodes form a clique: the rest is factorized densely.
    complete: bool,
    /// The dense tail: its nodes and their contiguous `m x m` matrix.
    tail_nodes: Vec<usize>,
    tail: Vec<f64>,
    row_scale: Vec<f64>,
    steps: Vec<Step>,
    rows: Vec<usize>,
    first: Vec<f64>,
    second: Vec<f64>,
    /// The recorded elimination whose patterns `rows` holds (see [`Factor::patterns`]).
    patterns: u64,
    inertia: Option<Inertia>,
    pivot_threshold: f64,
    neighbours: Vec<usize>,
    words: Vec<u64>,
    column: Vec<f64>,
    column2: Vec<f64>,
    /// The cheapest elimination a dynamic factorization of this structure has recorded, and
    /// the last one if it was dearer (or the older one that served last): replays try them
    /// in this order.
    lean: Plan,
    plan: Plan,
    /// Earlier recordings `plan` and `lean` gave way to, the most recent last, at most
    /// [`MAX_OLDER`]: replays try them, the most recent first, only once both of those
    /// failed, before the dynamic choice.
    older: Vec<Plan>,
    /// Factorizations that replayed a recorded elimination to the end, and those that fell
    /// back to the dynamic choice because every recorded one met a failing pivot.
    replays: usize,
    fallbacks: usize,
}

impl Drop for Factorization {
    /// Leaves the dense array (zeroed after a failure) and the plans to the next
    /// factorization.
    fn drop(&mut self) {
        // Readied before taking the lock, which other solves' factorizations wait for.
        if self.dirty {
            self.dense.fill(0.0);
        }
        debug_assert!(
            self.dense.iter().all(|x| x.to_bits() == 0),
            "a clean dense array is zero"
        );
        self.lean.clear();
        self.plan.clear();
        let Ok(mut spares) = SPARES.lock() else {
            return;
        };
        if spares.len() >= MAX_SPARES {
            return;
        }
        spares.push(Spare {
            dense: std::mem::take(&mut self.dense),
            plans: [
                std::mem::take(&mut self.lean),
                std::mem::take(&mut self.plan),
            ],
        });
    }
}

impl Factorization {
    /// Work space for matrices of `analysis`, accepting a 1x1 pivot whose magnitude is at least
    /// [`DYNAMIC_PIVOT_THRESHOLD`] times the largest entry of its column (Bunch-Kaufman's rules
    /// decide otherwise).
    pub fn new(analysis: &Analysis) -> Self {
        let n = analysis.dimension();
        // The first recording goes to `plan`: it takes the buffers of the last lean plan.
        let Spare {
            dense,
            plans: [plan, lean],
        } = Spare::take(triangle_row(n));
        Self {
            n,
            dense,
            dirty: false,
            graph: analysis.adjacency().clone(),
            eliminated: vec![false; n],
            active: vec![0; n.div_ceil(64)],
            degree: vec![0; n],
            failed: vec![false; n],
            column_max: vec![(f64::NAN, usize::MAX); n],
            two_by_two: vec![None; n],
            singles: Buckets::new(n, n),
            pairs: Buckets::new(n, n),
            done: 0,
            complete: false,
            tail_nodes: Vec::with_capacity(n),
            tail: Vec::new(),
            row_scale: vec![0.0; n],
            steps: Vec::with_capacity(n),
            rows: Vec::new(),
            first: Vec::new(),
            second: Vec::new(),
            patterns: 0,
            inertia: None,
            pivot_threshold: DYNAMIC_PIVOT_THRESHOLD,
            neighbours: Vec::with_capacity(n),
            words: Vec::new(),
            column: Vec::with_capacity(n),
            column2: Vec::with_capacity(n),
            lean,
            plan,
            older: Vec::new(),
            replays: 0,
            fallbacks: 0,
        }
    }

    /// Sets the relative threshold in `(0, 1]` for accepting a diagonal pivot before the
    /// Bunch-Kaufman tests (smaller: less fill, larger: more stable).
    pub fn with_pivot_threshold(mut self, threshold: f64) -> Self {
        self.pivot_threshold = threshold.clamp(f64::MIN_POSITIVE, 1.0);
        self
    }

    /// The inertia of the last successful factorization.
    pub fn inertia(&self) -> Option<Inertia> {
        self.inertia
    }

    /// Entries of `L` outside `D`'s blocks in the last factorization.
    pub fn factor_entries(&self) -> usize {
        self.steps
            .iter()
            .map(|step| match *step {
                Step::One { start, end, .. } => end - start,
                Step::Two { start, end, .. } => 2 * (end - start),
            })
            .sum()
    }

    /// Multiply-adds of the last factorization's rank-1/rank-2 updates (one triangle), the
    /// measure of its cost, and the largest column of `L`.
    pub fn update_work(&self) -> (usize, usize) {
        let mut work = 0;
        let mut widest = 0;
        for step in &self.steps {
            let (len, rank) = match *step {
                Step::One { start, end, .. } => (end - start, 1),
                Step::Two { start, end, .. } => (end - start, 2),
            };
            work += rank * len * (len + 1) / 2;
            widest = widest.max(len);
        }
        (work, widest)
    }

    /// Number of 2x2 pivots in the last factorization.
    pub fn two_by_two_pivots(&self) -> usize {
        self.steps
            .iter()
            .filter(|s| matches!(s, Step::Two { .. }))
            .count()
    }

    /// Where entry (i, j) = (j, i) lives in `dense`: in the row of the larger index.
    #[inline]
    fn index(&self, i: usize, j: usize) -> usize {
        triangle_row(i.max(j)) + i.min(j)
    }

    #[inline]
    fn at(&self, i: usize, j: usize) -> f64 {
        self.dense[self.index(i, j)]
    }

    /// Zeroes entry (i, j) = (j, i).
    fn zero(&mut self, i: usize, j: usize) {
        let k = self.index(i, j);
        self.dense[k] = 0.0;
    }

    /// Factorizes the matrix whose entries (in the order of `analysis`) are `values`.
    pub fn factor(&mut self, analysis: &Analysis, values: &[f64]) -> Result<Inertia, KktError> {
        if values.len() != analysis.entries() {
            return Err(KktError::ValueCount {
                got: values.len(),
                expected: analysis.entries(),
            });
        }
        if let Some(k) = values.iter().position(|v| !v.is_finite()) {
            return Err(KktError::NonFinite(k));
        }
        if analysis.dimension() != self.n {
            *self = Self::new(analysis).with_pivot_threshold(self.pivot_threshold);
        }
        self.inertia = None;
        let older_count = self.older.len();
        let plans = [&mut self.lean, &mut self.plan]
            .into_iter()
            .chain(self.older.iter_mut().rev());
        let mut served = None;
        for (k, plan) in plans.enumerate() {
            if !plan.fits(analysis) {
                continue;
            }
            let out = Factor {
                steps: &mut self.steps,
                rows: &mut self.rows,
                first: &mut self.first,
                second: &mut self.second,
                patterns: &mut self.patterns,
            };
            if let Some(inertia) = plan.replay(analysis, values, REPLAY_PIVOT_THRESHOLD, out) {
                served = Some((k, inertia));
                break;
            }
        }
        if let Some((k, inertia)) = served {
            // An older recording that served takes `plan`'s place, which takes its.
            if let Some(back) = k.checked_sub(2) {
                std::mem::swap(&mut self.older[older_count - 1 - back], &mut self.plan);
            }
            self.replays += 1;
            self.inertia = Some(inertia);
            return Ok(inertia);
        }
        if self.lean.fits(analysis) {
            self.fallbacks += 1;
        }
        if self.dirty {
            self.dense.fill(0.0);
        }
        self.steps.clear();
        self.rows.clear();
        self.first.clear();
        self.second.clear();
        self.patterns = 0;
        // Until the elimination's entries are zeroed again, which a failure (or a panic) skips.
        self.dirty = true;
        self.scatter(analysis, values);
        let result = self.eliminate_all(analysis);
        if result.is_err() {
            self.steps.clear();
        }
        let inertia = result?;
        self.zero_dense();
        self.dirty = false;
        if self.plan.fits(analysis) {
            self.retire_plan();
        }
        self.plan.record(analysis, &self.steps, &self.rows);
        if !self.lean.fits(analysis) || self.plan.cost() < self.lean.cost() {
            std::mem::swap(&mut self.lean, &mut self.plan);
            if self.plan.fits(analysis) {
                self.retire_plan();
            }
        }
        self.inertia = Some(inertia);
        Ok(inertia)
    }

    /// Moves `plan` to the older recordings, leaving it the buffers of the oldest one past
    /// [`MAX_OLDER`] (or none).
    fn retire_plan(&mut self) {
        let retired = std::mem::take(&mut self.plan);
        self.older.push(retired);
        if self.older.len() > MAX_OLDER {
            self.plan = self.older.remove(0);
            self.plan.clear();
        }
    }

    /// The cheapest recorded elimination, which replays try first.
    #[cfg(test)]
    pub(crate) fn lean_plan(&self) -> &Plan {
        &self.lean
    }

    /// Factorizations that replayed a recorded dynamic one's pivots and patterns to the end.
    pub fn replays(&self) -> usize {
        self.replays
    }

    /// Factorizations whose replays each met a pivot that failed the threshold test (or was
    /// zero) and that chose their pivots dynamically instead.
    pub fn fallbacks(&self) -> usize {
        self.fallbacks
    }

    /// Writes `values` into the (zeroed) dense array and their row scales; marks every node
    /// active.
    fn scatter(&mut self, analysis: &Analysis, values: &[f64]) {
        analysis.row_scales(values, &mut self.row_scale);
        for (&(hi, lo), &v) in analysis.normalized_entries().iter().zip(values) {
            let k = self.index(hi as usize, lo as usize);
            self.dense[k] += v;
        }
        self.eliminated.fill(false);
        self.active.fill(u64::MAX);
    }

    /// The largest magnitude in column `q` over the rows given as set bits (word by word),
    /// and its row: the lowest of equal ones, `usize::MAX` if all are zero.
    #[inline(always)]
    fn peak_over(&self, q: usize, words: impl Iterator<Item = u64>) -> (f64, usize) {
        let (mut peak, mut row) = (0.0_f64, usize::MAX);
        let column = triangle_row(q);
        for (w, word) in words.enumerate() {
            let mut bits = word;
            while bits != 0 {
                let i = w * 64 + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                // Entry (q, i) is in the row of the larger index.
                let k = if i < q {
                    column + i
                } else {
                    triangle_row(i) + q
                };
                let v = self.dense[k].abs();
                if v > peak {
                    peak = v;
                    row = i;
                }
            }
        }
        (peak, row)
    }

    /// Zeroes what the dynamic factorization's steps left in the dense array, so that it is
    /// clean for the next one (a replay in between does not use it).
    fn zero_dense(&mut self) {
        for s in 0..self.steps.len() {
            match self.steps[s] {
                Step::One {
                    node, start, end, ..
                } => {
                    self.zero(node, node);
                    for k in start..end {
                        self.zero(self.rows[k], node);
                    }
                }
                Step::Two {
                    first,
                    second,
                    start,
                    end,
                    ..
                } => {
                    self.zero(first, first);
                    self.zero(second, second);
                    self.zero(first, second);
                    for k in start..end {
                        self.zero(self.rows[k], first);
                        self.zero(self.rows[k], second);
                    }
                }
            }
        }
    }

    /// Minimum degree among the acceptable pivots: each round takes the node of least current
    /// degree that has not failed Bunch-Kaufman's 1x1 tests since its column last changed, or
    /// a remembered 2x2 pivot if that creates less fill. A failed node is retried once an
    /// elimination touches it; every pivot is re-checked with fresh values before use.
    fn eliminate_all(&mut self, analysis: &Analysis) -> Result<Inertia, KktError> {
        let n = self.n;
        let mut inertia = Inertia::default();
        self.column_max.fill((f64::NAN, usize::MAX));
        self.done = 0;
        self.complete = false;
        self.graph.copy_from(analysis.adjacency());
        let mut remaining = n;
        self.failed.fill(false);
        self.two_by_two.fill(None);
        self.singles.clear();
        self.pairs.clear();
        for i in 0..n {
            self.degree[i] = self.graph.count_row(i);
            self.singles.insert(i, self.degree[i]);
        }
        while remaining > 0 {
            let (single, single_degree) = match self.singles.lowest() {
                Some((p, d)) => (Some(p), d),
                None => (None, usize::MAX),
            };
            let (pair, pair_degree) = match self.pairs.lowest() {
                Some((p, d)) => (Some(p), d),
                None => (None, usize::MAX),
            };
            let eliminated = if let Some(p) = single.filter(|_| single_degree <= pair_degree) {
                match self.bunch_kaufman(p)? {
                    Choice::One(q) if q == p => self.eliminate_one(p, &mut inertia),
                    Choice::One(_) => {
                        self.failed[p] = true;
                        self.singles.remove(p);
                        0
                    }
                    Choice::Two(a, b) => {
                        self.failed[p] = true;
                        self.singles.remove(p);
                        let other = if a == p { b } else { a };
                        let cost = self.union_degree(p, other);
                        self.two_by_two[p] = Some((cost, other));
                        self.pairs.insert(p, cost);
                        0
                    }
                }
            } else if let Some(p) = pair {
                self.eliminate_choice(p, &mut inertia)?
            } else {
                let p = (0..n)
                    .filter(|&i| !self.eliminated[i])
                    .min_by_key(|&i| self.degree[i])
                    .ok_or(KktError::Singular(self.steps.len()))?;
                self.eliminate_choice(p, &mut inertia)?
            };
            remaining -= eliminated;
            if self.complete {
                self.factor_dense_tail(&mut inertia)?;
                break;
            }
        }
        Ok(inertia)
    }

    /// Eliminates whatever Bunch-Kaufman's rules choose for candidate `p`; returns the number
    /// of nodes eliminated.
    fn eliminate_choice(&mut self, p: usize, inertia: &mut Inertia) -> Result<usize, KktError> {
        Ok(match self.bunch_kaufman(p)? {
            Choice::One(q) => self.eliminate_one(q, inertia),
            Choice::Two(a, b) => self.eliminate_two(a, b, inertia),
        })
    }

    /// Active neighbours of the pair `p`, `r` besides themselves.
    fn union_degree(&self, p: usize, r: usize) -> usize {
        self.graph.count_union(p, r).saturating_sub(2)
    }

    /// Bunch-Kaufman's pivot for candidate `p`, with the 1x1 test relaxed to the pivot
    /// threshold; an error if `p`'s diagonal and coupling are both zero.
    fn bunch_kaufman(&mut self, p: usize) -> Result<Choice, KktError> {
        let (lambda, r) = self.column_peak(p);
        self.bunch_kaufman_rules(p, lambda, r, |s| s.column_peak(r).0)
    }

    /// Bunch-Kaufman's rules for candidate `p` whose column peak is `lambda` in row `r`;
    /// `sigma` gives the peak of column `r`, asked only when the 1x1 tests need it.
    fn bunch_kaufman_rules(
        &mut self,
        p: usize,
        lambda: f64,
        r: usize,
        sigma: impl FnOnce(&mut Self) -> f64,
    ) -> Result<Choice, KktError> {
        let step = self.steps.len();
        let app = self.at(p, p).abs();
        let tolerance = ZERO_PIVOT_RELATIVE * self.row_scale[p];
        if lambda <= tolerance {
            if app <= tolerance {
                return Err(KktError::Singular(step));
            }
            return Ok(Choice::One(p));
        }
        if app >= self.pivot_threshold * lambda {
            return Ok(Choice::One(p));
        }
        let sigma = sigma(self);
        Ok(if app * sigma >= BUNCH_KAUFMAN_ALPHA * lambda * lambda {
            Choice::One(p)
        } else if self.at(r, r).abs() >= BUNCH_KAUFMAN_ALPHA * sigma {
            Choice::One(r)
        } else {
            Choice::Two(p, r)
        })
    }

    /// The largest off-diagonal magnitude in column `q` among the active nodes, and its row
    /// (`usize::MAX` for an empty column).
    fn column_peak(&mut self, q: usize) -> (f64, usize) {
        let cached = self.column_max[q];
        if !cached.0.is_nan() {
            return cached;
        }
        let (peak, row) = self.peak_over(q, self.graph.row(q).iter().copied());
        self.column_max[q] = (peak, row);
        (peak, row)
    }

    /// Takes the pivot `q` out of the queues and marks its neighbours as changed.
    fn touch_neighbours(&mut self, q: usize) {
        for &i in &self.neighbours {
            self.column_max[i].0 = f64::NAN;
        }
        self.singles.remove(q);
        self.pairs.remove(q);
        for &i in &self.neighbours {
            self.degree[i] = self.graph.count_row(i);
            self.failed[i] = false;
            self.two_by_two[i] = None;
            self.pairs.remove(i);
            self.singles.remove(i);
            self.singles.insert(i, self.degree[i]);
        }
    }

    /// Eliminates `q` with a 1x1 pivot; returns 1.
    fn eliminate_one(&mut self, q: usize, inertia: &mut Inertia) -> usize {
        self.neighbours.clear();
        push_ones(self.graph.row(q), &mut self.neighbours);
        self.update_one(q, inertia);
        eliminate(&mut self.graph, q, &self.neighbours, &mut self.words);
        self.touch_neighbours(q);
        self.note_elimination(1);
        1
    }

    /// The numeric part of a 1x1 elimination of `q` whose active neighbours are
    /// `self.neighbours` (ascending): the column of `L`, the Schur update and the step.
    fn update_one(&mut self, q: usize, inertia: &mut Inertia) {
        let d = self.at(q, q);
        if d > 0.0 {
            inertia.positive += 1;
        } else {
            inertia.negative += 1;
        }
        let inverse = 1.0 / d;
        let start = self.rows.len();
        self.gather(q);
        self.rows.extend_from_slice(&self.neighbours);
        self.first.extend(self.column.iter().map(|&c| c * inverse));
        self.second.resize(self.rows.len(), 0.0);
        let ls = &self.first[start..];
        for (a, &ia) in self.neighbours.iter().enumerate() {
            let la = ls[a];
            if la == 0.0 {
                continue;
            }
            // Neighbours are sorted: the first a + 1 are the row's lower-triangle part.
            let row = &mut self.dense[triangle_row(ia)..triangle_row(ia + 1)];
            for (&ib, &c) in self.neighbours[..=a].iter().zip(&self.column) {
                // SAFETY: the neighbours are ascending, so ib <= ia < row.len().
                unsafe { *row.get_unchecked_mut(ib) -= la * c };
            }
        }
        self.eliminated[q] = true;
        self.active[q / 64] &= !(1 << (q % 64));
        self.steps.push(Step::One {
            node: q,
            inverse,
            start,
            end: self.rows.len(),
        });
    }

    /// Reads column `q` at `self.neighbours` into `self.column`.
    fn gather(&mut self, q: usize) {
        self.column.clear();
        let column = triangle_row(q);
        for &i in &self.neighbours {
            self.column.push(
                self.dense[if i > q {
                    triangle_row(i) + q
                } else {
                    column + i
                }],
            );
        }
    }

    /// Eliminates `p` and `r` together with the 2x2 pivot `[a_pp, a_pr; a_pr, a_rr]`;
    /// returns 2.
    fn eliminate_two(&mut self, p: usize, r: usize, inertia: &mut Inertia) -> usize {
        self.pattern_two(p, r);
        self.update_two(p, r, inertia);
        self.merge_two(p, r);
        self.singles.remove(r);
        self.pairs.remove(r);
        self.touch_neighbours(p);
        self.note_elimination(2);
        2
    }

    /// The active neighbours of `p` and `r` besides themselves, as bits in `self.words` and
    /// listed in `self.neighbours`.
    fn pattern_two(&mut self, p: usize, r: usize) {
        self.words.clear();
        self.words.extend_from_slice(self.graph.row(p));
        for (w, &o) in self.words.iter_mut().zip(self.graph.row(r)) {
            *w |= o;
        }
        self.words[p / 64] &= !(1 << (p % 64));
        self.words[r / 64] &= !(1 << (r % 64));
        self.neighbours.clear();
        push_ones(&self.words, &mut self.neighbours);
    }

    /// Removes `p` and `r` (whose neighbours [`Self::pattern_two`] listed) from the graph and
    /// makes their neighbours a clique.
    fn merge_two(&mut self, p: usize, r: usize) {
        for &i in &self.neighbours {
            self.graph.or_row(i, &self.words);
            self.graph.clear(i, i);
            self.graph.clear(i, p);
            self.graph.clear(i, r);
        }
    }

    /// The numeric part of a 2x2 elimination of `p`, `r` whose other active neighbours are
    /// `self.neighbours` (ascending): the columns of `L`, the Schur update and the step.
    fn update_two(&mut self, p: usize, r: usize, inertia: &mut Inertia) {
        let (a, b, c) = (self.at(p, p), self.at(p, r), self.at(r, r));
        let det = a * c - b * b;
        count_two(inertia, a, c, det);
        let inverse = [c / det, -b / det, a / det];
        let start = self.rows.len();
        self.gather(p);
        std::mem::swap(&mut self.column, &mut self.column2);
        self.gather(r);
        std::mem::swap(&mut self.column, &mut self.column2);
        self.rows.extend_from_slice(&self.neighbours);
        for (&c1, &c2) in self.column.iter().zip(&self.column2) {
            self.first.push(c1 * inverse[0] + c2 * inverse[1]);
            self.second.push(c1 * inverse[1] + c2 * inverse[2]);
        }
        let (l1, l2) = (&self.first[start..], &self.second[start..]);
        for (k, &ia) in self.neighbours.iter().enumerate() {
            let (la1, la2) = (l1[k], l2[k]);
            let row = &mut self.dense[triangle_row(ia)..triangle_row(ia + 1)];
            for ((&ib, &c1), &c2) in self.neighbours[..=k]
                .iter()
                .zip(&self.column)
                .zip(&self.column2)
            {
                // SAFETY: the neighbours are ascending, so ib <= ia < row.len().
                unsafe { *row.get_unchecked_mut(ib) -= la1 * c1 + la2 * c2 };
            }
        }
        self.eliminated[p] = true;
        self.eliminated[r] = true;
        self.active[p / 64] &= !(1 << (p % 64));
        self.active[r / 64] &= !(1 << (r % 64));
        self.steps.push(Step::Two {
            first: p,
            second: r,
            inverse,
            start,
            end: self.rows.len(),
        });
    }

    /// Counts eliminated nodes; when the last pivot was coupled to every remaining node, its
    /// elimination made them a clique, and a dense factorization of the rest is cheaper than
    /// indexed sparse updates.
    fn note_elimination(&mut self, count: usize) {
        self.done += count;
        let remaining = self.n - self.done;
        if remaining >= DENSE_TAIL_MIN && self.neighbours.len() == remaining {
            self.complete = true;
        }
    }

    /// Factorizes the remaining nodes (a clique, listed in `self.neighbours`) with dense
    /// Bunch-Kaufman pivoting on a contiguous copy, and records the steps like sparse ones.
    fn factor_dense_tail(&mut self, inertia: &mut Inertia) -> Result<(), KktError> {
        let n = self.n;
        self.tail_nodes.clear();
        self.tail_nodes.extend_from_slice(&self.neighbours);
        let m = self.tail_nodes.len();
        self.tail.clear();
        self.tail.resize(m * m, 0.0);
        for (a, &i) in self.tail_nodes.iter().enumerate() {
            for (b, &j) in self.tail_nodes.iter().enumerate() {
                self.tail[a * m + b] = self.at(i, j);
            }
        }
        let t = &mut self.tail;
        let nodes = &mut self.tail_nodes;
        let mut k = 0;
        while k < m {
            let (mut lambda, mut r) = (0.0_f64, k);
            for i in k + 1..m {
                let v = t[i * m + k].abs();
                if v > lambda {
                    lambda = v;
                    r = i;
                }
            }
            let akk = t[k * m + k].abs();
            let tolerance = ZERO_PIVOT_RELATIVE * self.row_scale[nodes[k]];
            let two = if lambda <= tolerance {
                if akk <= tolerance {
                    return Err(KktError::Singular(self.steps.len()));
                }
                false
            } else if akk >= BUNCH_KAUFMAN_ALPHA * lambda {
                false
            } else {
                let mut sigma = 0.0_f64;
                for i in k..m {
                    if i != r {
                        sigma = sigma.max(t[i * m + r].abs());
                    }
                }
                if akk * sigma >= BUNCH_KAUFMAN_ALPHA * lambda * lambda {
                    false
                } else if t[r * m + r].abs() >= BUNCH_KAUFMAN_ALPHA * sigma {
                    swap_symmetric(t, m, k, r);
                    nodes.swap(k, r);
                    false
                } else {
                    swap_symmetric(t, m, k + 1, r);
                    nodes.swap(k + 1, r);
                    true
                }
            };
            let start = self.rows.len();
            if two {
                let (a, b, c) = (t[k * m + k], t[(k + 1) * m + k], t[(k + 1) * m + k + 1]);
                let det = a * c - b * b;
                count_two(inertia, a, c, det);
                let inverse = [c / det, -b / det, a / det];
                for i in k + 2..m {
                    let (c1, c2) = (t[i * m + k], t[i * m + k + 1]);
                    let (l1, l2) = (
                        c1 * inverse[0] + c2 * inverse[1],
                        c1 * inverse[1] + c2 * inverse[2],
                    );
                    self.rows.push(nodes[i]);
                    self.first.push(l1);
                    self.second.push(l2);
                }
                for (offset, i) in (k + 2..m).enumerate() {
                    let (l1, l2) = (self.first[start + offset], self.second[start + offset]);
                    let (upper, lower) = t.split_at_mut(i * m);
                    let pivot_rows = &upper[k * m..(k + 2) * m];
                    let row = &mut lower[..m];
                    for j in k + 2..m {
                        row[j] -= l1 * pivot_rows[j] + l2 * pivot_rows[m + j];
                    }
                }
                self.steps.push(Step::Two {
                    first: nodes[k],
                    second: nodes[k + 1],
                    inverse,
                    start,
                    end: self.rows.len(),
                });
                k += 2;
            } else {
                let d = t[k * m + k];
                if d > 0.0 {
                    inertia.positive += 1;
                } else {
                    inertia.negative += 1;
                }
                let inverse = 1.0 / d;
                for i in k + 1..m {
                    self.rows.push(nodes[i]);
                    self.first.push(t[i * m + k] * inverse);
                    self.second.push(0.0);
                }
                for (offset, i) in (k + 1..m).enumerate() {
                    let l = self.first[start + offset];
                    if l == 0.0 {
                        continue;
                    }
                    let (upper, lower) = t.split_at_mut(i * m);
                    let pivot_row = &upper[k * m..(k + 1) * m];
                    let row = &mut lower[..m];
                    for j in k + 1..m {
                        row[j] -= l * pivot_row[j];
                    }
                }
                self.steps.push(Step::One {
                    node: nodes[k],
                    inverse,
                    start,
                    end: self.rows.len(),
                });
                k += 1;
            }
        }
        for &i in self.tail_nodes.iter() {
            self.eliminated[i] = true;
        }
        self.done = n;
        Ok(())
    }

    /// Overwrites `rhs` (length n) with the solution of `A x = rhs`.
    pub fn solve(&mut self, rhs: &mut [f64]) -> Result<(), KktError> {
        if self.inertia.is_none() {
            return Err(KktError::Solve("no successful factorization".into()));
        }
        if rhs.len() != self.n {
            return Err(KktError::Solve(format!(
                "right-hand side of length {} for n = {}",
                rhs.len(),
                self.n
            )));
        }
        self.substitute(rhs);
        Ok(())
    }

    /// Forward substitution with `L`, the `D` solve and back substitution with `L^T`.
    fn substitute(&self, rhs: &mut [f64]) {
        for step in &self.steps {
            match *step {
                Step::One {
                    node,
                    inverse,
                    start,
                    end,
                } => {
                    let x = rhs[node];
                    for (&row, &l) in self.rows[start..end].iter().zip(&self.first[start..end]) {
                        rhs[row] -= l * x;
                    }
                    rhs[node] = x * inverse;
                }
                Step::Two {
                    first,
                    second,
                    inverse,
                    start,
                    end,
                } => {
                    let (x, y) = (rhs[first], rhs[second]);
                    let columns = self.first[start..end].iter().zip(&self.second[start..end]);
                    for (&row, (&l1, &l2)) in self.rows[start..end].iter().zip(columns) {
                        rhs[row] -= l1 * x + l2 * y;
                    }
                    rhs[first] = inverse[0] * x + inverse[1] * y;
                    rhs[second] = inverse[1] * x + inverse[2] * y;
                }
            }
        }
        for step in self.steps.iter().rev() {
            match *step {
                Step::One {
                    node, start, end, ..
                } => {
                    let mut x = rhs[node];
                    for (&row, &l) in self.rows[start..end].iter().zip(&self.first[start..end]) {
                        x -= l * rhs[row];
                    }
                    rhs[node] = x;
                }
                Step::Two {
                    first,
                    second,
                    start,
                    end,
                    ..
                } => {
                    let (mut x, mut y) = (rhs[first], rhs[second]);
                    let columns = self.first[start..end].iter().zip(&self.second[start..end]);
                    for (&row, (&l1, &l2)) in self.rows[start..end].iter().zip(columns) {
                        let v = rhs[row];
                        x -= l1 * v;
                        y -= l2 * v;
                    }
                    rhs[first] = x;
                    rhs[second] = y;
                }
            }
        }
    }
}
