//! The Pardiso 4 C interface (the subset IPOPT 3.14's `PardisoSolverInterface` uses), so that
//! IPOPT's `linear_solver pardiso` runs [`Analysis`] and [`Factorization`].
//!
//! IPOPT opens the library named by its `pardisolib` option, requires
//! `pardiso_ipopt_newinterface` (which selects the Pardiso >= 4 signatures below) and calls:
//! - `pardisoinit` once per solver instance, which must clear the 64 handle slots `PT`;
//! - `pardiso` with `MTYPE = -2` (real symmetric indefinite) on the upper triangle in one-based
//!   compressed rows, in phase 11 (analysis), 22 (factorization: `IPARM[21]`/`IPARM[22]` are
//!   the numbers of positive/negative eigenvalues, `IPARM[13]` the perturbed pivots, always 0
//!   here; `ERROR = -4` reports a singular matrix, which IPOPT answers by regularizing), 33
//!   (solve, in place when `IPARM[5] = 1`) and -1 (release).
//!
//! The instance lives behind `PT[0]`. Every entry point catches panics, so none unwinds into
//! IPOPT; a panic is reported as error -5.
//!
//! A released instance is kept for the next analysis of the same structure (the last
//! [`MAX_KEPT`] of them, process-wide). IPOPT creates a solver for every solve, and a built
//! HOLM primitive solves one structure again and again: a kept instance skips the analysis, and
//! its first factorization replays the pivots recorded in earlier solves instead of choosing
//! them afresh (which costs about seven replays). So a solve's rounding, though not its
//! accuracy, depends on the solves of the same structure before it in the process.

use std::ffi::{c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Mutex;

use crate::{Analysis, Factorization, KktError};

/// Pardiso's error codes that IPOPT distinguishes.
const OK: c_int = 0;
const INPUT_INCONSISTENT: c_int = -1;
const ZERO_PIVOT: c_int = -4;
const INTERNAL: c_int = -5;

/// `IPARM` and `DPARM` have 64 entries; `PT` has 64 handle slots.
const PARAMETERS: usize = 64;

/// One solver instance: the structure as IPOPT gave it (one-based compressed rows), its
/// analysis and its factorization.
struct Instance {
    ia: Vec<c_int>,
    ja: Vec<c_int>,
    analysis: Analysis,
    factorization: Factorization,
}

impl Instance {
    /// A new instance for the structure `ia`, `ja` (one-based compressed upper rows).
    fn analyse(n: usize, ia: &[c_int], ja: &[c_int]) -> Result<Self, KktError> {
        let analysis = Analysis::from_one_based_csr(n, ia, ja)?;
        Ok(Self {
            ia: ia.to_vec(),
            ja: ja.to_vec(),
            factorization: Factorization::new(&analysis),
            analysis,
        })
    }
}

/// Released instances kept at most: enough for the structures a planner alternates between
/// (the primitive types, mirrored, and IPOPT's restoration phase), each holding its
/// factorization's dense array (`4 n (n + 1)` bytes, 0.4 MB for a 300-row system).
pub const MAX_KEPT: usize = 16;

/// The released instances of the process.
static KEPT: Mutex<Kept> = Mutex::new(Kept(Vec::new()));

/// Released instances, the latest last.
struct Kept(Vec<Instance>);

impl Kept {
    /// Keeps `instance`; the oldest kept one if that made more than [`MAX_KEPT`].
    fn keep(&mut self, instance: Instance) -> Option<Instance> {
        let evicted = (self.0.len() >= MAX_KEPT).then(|| self.0.remove(0));
        self.0.push(instance);
        evicted
    }

    /// The latest kept instance of this structure, taken out of the kept ones.
    fn take(&mut self, ia: &[c_int], ja: &[c_int]) -> Option<Instance> {
        let k = self.0.iter().rposition(|i| i.ia == ia && i.ja == ja)?;
        Some(self.0.remove(k))
    }
}

/// Selects the Pardiso >= 4.0 calling convention in IPOPT's loader; never called.
#[unsafe(no_mangle)]
pub extern "C" fn pardiso_ipopt_newinterface() {}

/// Initialises a solver handle (`PT`, 64 slots) and default parameters.
///
/// # Safety
/// Non-null pointers must point to 64 writable slots (`pt`, `iparm`, `dparm`) or one
/// writable integer (`error`).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn pardisoinit(
    pt: *mut *mut c_void,
    _mtype: *const c_int,
    _solver: *const c_int,
    iparm: *mut c_int,
    dparm: *mut f64,
    error: *mut c_int,
) {
    // SAFETY: the caller guarantees 64 slots behind each non-null array pointer.
    unsafe {
        if !pt.is_null() {
            std::slice::from_raw_parts_mut(pt, PARAMETERS).fill(std::ptr::null_mut());
        }
        if !iparm.is_null() {
            std::slice::from_raw_parts_mut(iparm, PARAMETERS).fill(0);
        }
        if !dparm.is_null() {
            std::slice::from_raw_parts_mut(dparm, PARAMETERS).fill(0.0);
        }
        if !error.is_null() {
            *error = if pt.is_null() { INPUT_INCONSISTENT } else { OK };
        }
    }
}

/// Runs phase `*phase` (11, 12, 13, 22, 23, 33 or -1) on the instance behind `pt[0]`.
///
/// # Safety
/// The pointers must follow the Pardiso 4 contract: `pt` as set by [`pardisoinit`], `ia` of
/// n + 1 and `ja`/`a` of `ia[n] - 1` entries for the phases that read them, `b` and `x` of
/// `n * nrhs` numbers for the solve, `iparm` of 64 integers, `error` one integer.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn pardiso(
    pt: *mut *mut c_void,
    _maxfct: *const c_int,
    _mnum: *const c_int,
    mtype: *const c_int,
    phase: *const c_int,
    n: *const c_int,
    a: *const f64,
    ia: *const c_int,
    ja: *const c_int,
    _perm: *const c_int,
    nrhs: *const c_int,
    iparm: *mut c_int,
    _msglvl: *const c_int,
    b: *mut f64,
    x: *mut f64,
    error: *mut c_int,
    _dparm: *mut f64,
) {
    let call = Call {
        pt,
        mtype,
        phase,
        n,
        a,
        ia,
        ja,
        nrhs,
        iparm,
        b,
        x,
    };
    // SAFETY: forwarded from the caller.
    let code = catch_unwind(AssertUnwindSafe(|| unsafe { call.run() })).unwrap_or(INTERNAL);
    if !error.is_null() {
        // SAFETY: non-null and writable by the contract.
        unsafe { *error = code };
    }
}

/// The arguments of one `pardiso` call that the phases read.
struct Call {
    pt: *mut *mut c_void,
    mtype: *const c_int,
    phase: *const c_int,
    n: *const c_int,
    a: *const f64,
    ia: *const c_int,
    ja: *const c_int,
    nrhs: *const c_int,
    iparm: *mut c_int,
    b: *mut f64,
    x: *mut f64,
}

impl Call {
    /// # Safety
    /// See [`pardiso`].
    unsafe fn run(&self) -> c_int {
        if self.pt.is_null() || self.phase.is_null() || self.iparm.is_null() {
            return INPUT_INCONSISTENT;
        }
        // SAFETY: checked non-null; the contract gives 64 slots.
        let (phase, iparm) = unsafe {
            (
                *self.phase,
                std::slice::from_raw_parts_mut(self.iparm, PARAMETERS),
            )
        };
        if phase == -1 || phase == 0 {
            // SAFETY: pt[0] is null or an instance created below.
            unsafe { self.release() };
            return OK;
        }
        let (start, end) = (phase / 10, phase % 10);
        if !(1..=3).contains(&start) || !(start..=3).contains(&end) {
            return INPUT_INCONSISTENT;
        }
        // SAFETY: read only after the null checks.
        let (mtype, n) = unsafe {
            if self.mtype.is_null() || self.n.is_null() {
                return INPUT_INCONSISTENT;
            }
            (*self.mtype, *self.n)
        };
        let Ok(n) = usize::try_from(n) else {
            return INPUT_INCONSISTENT;
        };
        if mtype != -2 && mtype != 2 {
            return INPUT_INCONSISTENT;
        }
        if start == 1 {
            // SAFETY: ia, ja as in the contract.
            let Some((ia, ja)) = (unsafe { self.structure(n) }) else {
                return INPUT_INCONSISTENT;
            };
            // SAFETY: pt[0] is null or an instance created here.
            unsafe { self.release() };
            let kept = KEPT.lock().ok().and_then(|mut kept| kept.take(ia, ja));
            let Some(instance) = kept.or_else(|| Instance::analyse(n, ia, ja).ok()) else {
                return INPUT_INCONSISTENT;
            };
            // SAFETY: the slot was cleared by the release above.
            unsafe { *self.pt = Box::into_raw(Box::new(instance)).cast() };
        }
        // SAFETY: pt[0] is null or an instance created above, owned by this handle.
        let Some(instance) = (unsafe { self.pt.read().cast::<Instance>().as_mut() }) else {
            return INPUT_INCONSISTENT;
        };
        if instance.analysis.dimension() != n {
            return INPUT_INCONSISTENT;
        }
        if start <= 2 && end >= 2 {
            let entries = instance.analysis.entries();
            if self.a.is_null() && entries > 0 {
                return INPUT_INCONSISTENT;
            }
            let values = if entries == 0 {
                &[][..]
            } else {
                // SAFETY: `a` holds ia[n] - 1 = entries numbers.
                unsafe { std::slice::from_raw_parts(self.a, entries) }
            };
            match instance.factorization.factor(&instance.analysis, values) {
                Ok(inertia) => {
                    iparm[21] = c_int::try_from(inertia.positive).unwrap_or(c_int::MAX);
                    iparm[22] = c_int::try_from(inertia.negative).unwrap_or(c_int::MAX);
                    iparm[13] = 0;
                    iparm[17] = c_int::try_from(instance.factorization.factor_entries() + n)
                        .unwrap_or(c_int::MAX);
                }
                Err(KktError::Singular(_)) => return ZERO_PIVOT,
                Err(_) => return INPUT_INCONSISTENT,
            }
        }
        if end == 3 {
            // SAFETY: b and x as in the contract.
            return unsafe { self.solve(instance, n, iparm) };
        }
        OK
    }

    /// # Safety
    /// `ia` must hold n + 1 and `ja` `ia[n] - 1` integers.
    unsafe fn structure(&self, n: usize) -> Option<(&[c_int], &[c_int])> {
        if self.ia.is_null() || self.ja.is_null() {
            return None;
        }
        // SAFETY: by the contract.
        let ia = unsafe { std::slice::from_raw_parts(self.ia, n + 1) };
        let nnz = usize::try_from(ia[n].checked_sub(1)?).ok()?;
        // SAFETY: by the contract.
        Some((ia, unsafe { std::slice::from_raw_parts(self.ja, nnz) }))
    }

    /// # Safety
    /// `b` (and `x` unless `iparm[5] = 1`) must hold `n * nrhs` numbers.
    unsafe fn solve(&self, instance: &mut Instance, n: usize, iparm: &mut [c_int]) -> c_int {
        if self.nrhs.is_null() || self.b.is_null() {
            return INPUT_INCONSISTENT;
        }
        // SAFETY: checked non-null.
        let Ok(nrhs) = usize::try_from(unsafe { *self.nrhs }) else {
            return INPUT_INCONSISTENT;
        };
        // SAFETY: by the contract.
        let b = unsafe { std::slice::from_raw_parts_mut(self.b, n * nrhs) };
        let target = if iparm[5] == 1 {
            b
        } else {
            if self.x.is_null() {
                return INPUT_INCONSISTENT;
            }
            // SAFETY: by the contract; x and b do not overlap.
            let x = unsafe { std::slice::from_raw_parts_mut(self.x, n * nrhs) };
            x.copy_from_slice(b);
            x
        };
        for column in target.chunks_exact_mut(n) {
            if instance.factorization.solve(column).is_err() {
                return INPUT_INCONSISTENT;
            }
        }
        iparm[6] = 0;
        OK
    }

    /// Keeps the instance behind `pt[0]`, if any, for a later analysis of its structure.
    ///
    /// # Safety
    /// `pt[0]` must be null or an instance created by [`Call::run`].
    unsafe fn release(&self) {
        // SAFETY: by the contract; the slot is cleared so the instance is released once.
        let instance = unsafe {
            let instance = self.pt.read().cast::<Instance>();
            *self.pt = std::ptr::null_mut();
            if instance.is_null() {
                return;
            }
            *Box::from_raw(instance)
        };
        let evicted = KEPT.lock().ok().and_then(|mut kept| kept.keep(instance));
        // Dropped outside the lock: its factorization takes the buffer pool's.
        drop(evicted);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The one-based upper rows of an `n x n` tridiagonal matrix whose off-diagonal entries
    /// (i, i + 1) start at row `first`: a structure of its own for each `n` and `first`.
    fn tridiagonal(n: usize, first: usize) -> (Vec<c_int>, Vec<c_int>) {
        let (mut ia, mut ja) = (vec![1], Vec::new());
        for i in 0..n {
            ja.push(i as c_int + 1);
            if i >= first && i + 1 < n {
                ja.push(i as c_int + 2);
            }
            ia.push(ja.len() as c_int + 1);
        }
        (ia, ja)
    }

    /// Diagonal entry `i` of [`values`]: +-4 alternating.
    fn diagonal(i: usize) -> f64 {
        if i.is_multiple_of(2) { 4.0 } else { -4.0 }
    }

    /// The values of [`tridiagonal`]: the [`diagonal`], off-diagonal `off`, so the inertia
    /// is half positive, half negative for |off| < 2.
    fn values(n: usize, first: usize, off: f64) -> Vec<f64> {
        let mut a = Vec::new();
        for i in 0..n {
            a.push(diagonal(i));
            if i >= first && i + 1 < n {
                a.push(off);
            }
        }
        a
    }

    fn instance(n: usize, first: usize) -> Instance {
        let (ia, ja) = tridiagonal(n, first);
        Instance::analyse(n, &ia, &ja).unwrap()
    }

    #[test]
    fn the_latest_kept_instance_of_a_structure_is_taken_and_only_once() {
        let mut kept = Kept(Vec::new());
        let (ia, ja) = tridiagonal(6, 0);
        let older = instance(6, 0);
        let mut latest = instance(6, 0);
        let a = values(6, 0, 1.0);
        for _ in 0..2 {
            latest.factorization.factor(&latest.analysis, &a).unwrap();
        }
        assert_eq!(latest.factorization.replays(), 1);
        assert!(kept.keep(older).is_none());
        assert!(kept.keep(instance(6, 1)).is_none());
        assert!(kept.keep(latest).is_none());
        let taken = kept.take(&ia, &ja).unwrap();
        assert_eq!(taken.factorization.replays(), 1, "the latest first");
        assert_eq!(kept.take(&ia, &ja).unwrap().factorization.replays(), 0);
        assert!(kept.take(&ia, &ja).is_none());
        let (ia, ja) = tridiagonal(6, 1);
        assert!(kept.take(&ia, &ja).is_some());
        assert!(kept.0.is_empty());
    }

    #[test]
    fn keeping_more_than_the_bound_evicts_the_oldest() {
        let mut kept = Kept(Vec::new());
        for first in 0..MAX_KEPT {
            assert!(kept.keep(instance(MAX_KEPT + 1, first)).is_none());
        }
        let evicted = kept.keep(instance(MAX_KEPT + 1, MAX_KEPT)).unwrap();
        assert_eq!(evicted.ia, tridiagonal(MAX_KEPT + 1, 0).0);
        assert_eq!(kept.0.len(), MAX_KEPT);
        let (ia, ja) = tridiagonal(MAX_KEPT + 1, 0);
        assert!(kept.take(&ia, &ja).is_none());
        let (ia, ja) = tridiagonal(MAX_KEPT + 1, MAX_KEPT);
        assert!(kept.take(&ia, &ja).is_some());
    }

    /// Phases 11, 22 and 33 on a fresh handle, then the release; the instance's replays
    /// after its factorization and the residual of the solve.
    fn factorize_and_solve(n: usize, first: usize, off: f64) -> (usize, f64) {
        let (ia, ja) = tridiagonal(n, first);
        let a = values(n, first, off);
        let mut pt = [std::ptr::null_mut(); PARAMETERS];
        let mut iparm = [0; PARAMETERS];
        iparm[5] = 1; // the solution overwrites the right-hand side
        let b: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        let mut x = b.clone();
        let (one, mtype, n_c) = (1, -2, n as c_int);
        let mut replays = 0;
        for phase in [11, 22, 33, -1] {
            let mut error = 99;
            // SAFETY: every array has the length the phase reads.
            unsafe {
                pardiso(
                    pt.as_mut_ptr(),
                    &one,
                    &one,
                    &mtype,
                    &phase,
                    &n_c,
                    a.as_ptr(),
                    ia.as_ptr(),
                    ja.as_ptr(),
                    std::ptr::null(),
                    &one,
                    iparm.as_mut_ptr(),
                    &0,
                    x.as_mut_ptr(),
                    std::ptr::null_mut(),
                    &mut error,
                    std::ptr::null_mut(),
                );
                assert_eq!(error, OK, "phase {phase}");
                if phase == 22 {
                    let instance = &*pt[0].cast::<Instance>();
                    replays = instance.factorization.replays();
                }
            }
        }
        assert_eq!((iparm[21], iparm[22]), (n as c_int / 2, n as c_int / 2));
        let mut residual: f64 = 0.0;
        for i in 0..n {
            let mut ax = diagonal(i) * x[i];
            if i >= first && i + 1 < n {
                ax += off * x[i + 1];
            }
            if i > first {
                ax += off * x[i - 1];
            }
            residual = residual.max((ax - b[i]).abs());
        }
        (replays, residual)
    }

    #[test]
    fn a_released_instance_serves_the_next_handle_of_its_structure() {
        // A structure no other test uses: the kept instances are process-wide.
        let (n, first) = (10, 3);
        let (replays, residual) = factorize_and_solve(n, first, 1.0);
        assert_eq!(replays, 0, "a fresh instance chooses its pivots");
        assert!(residual < 1e-12, "residual {residual:e}");
        let (replays, residual) = factorize_and_solve(n, first, -1.5);
        assert_eq!(replays, 1, "the kept instance replays the recorded pivots");
        assert!(residual < 1e-12, "residual {residual:e}");
    }
}
