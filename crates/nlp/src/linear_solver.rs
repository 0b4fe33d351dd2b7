//! The linear solver behind IPOPT's search direction: MUMPS (built into the project's IPOPT) or
//! this workspace's `dcm-kkt`, which IPOPT loads at run time through its Pardiso interface.
//!
//! IPOPT 3.14 opens the library named by its `pardisolib` option at the start of every solve
//! and closes it at the end. The library is opened here first, once, by a path found at run
//! time, and kept open for the process: so a missing or broken library is known before any
//! solve (MUMPS then runs), and IPOPT's per-solve open and close find it already loaded
//! instead of mapping and unmapping it every time.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Environment variable that names the `dcm-kkt` library file explicitly.
pub const KKT_LIBRARY_VARIABLE: &str = "DCM_KKT_LIBRARY";

/// The symbols IPOPT 3.14's Pardiso interface resolves in the library.
const PARDISO_SYMBOLS: [&str; 3] = ["pardisoinit", "pardiso", "pardiso_ipopt_newinterface"];

/// Which sparse symmetric-indefinite solver factorizes IPOPT's KKT systems.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinearSolver {
    /// `dcm-kkt` when its library is found and the KKT system is at most
    /// `dcm_kkt::MAX_DIMENSION` rows, MUMPS otherwise: MUMPS's fixed cost per call dominates
    /// small systems, which `dcm-kkt` factorizes in a fraction of the time.
    #[default]
    Automatic,
    /// Always MUMPS.
    Mumps,
}

/// Where `dcm-kkt` was loaded from, or why it was not (loaded at most once per process).
pub fn kkt_library() -> Result<&'static Path, &'static str> {
    static LOADED: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    LOADED
        .get_or_init(load_kkt_library)
        .as_ref()
        .map(PathBuf::as_path)
        .map_err(String::as_str)
}

/// Which solver factorizes the KKT systems of IPOPT's small problems in this process, in words
/// for a log: `dcm-kkt (PATH)`, or `MUMPS, because dcm-kkt is unavailable: REASON`. A binary
/// copied away from its build directory finds no `dcm-kkt` and runs several times slower on
/// MUMPS, which this line shows.
pub fn kkt_solver_description() -> String {
    match kkt_library() {
        Ok(path) => format!("dcm-kkt ({})", path.display()),
        Err(reason) => format!("MUMPS, because dcm-kkt is unavailable: {reason}"),
    }
}

/// IPOPT's `linear_solver` for a problem with `n` variables and `m` constraints, whose KKT
/// system has at most `n + 2 m` rows (x, the inequality slacks and both multiplier blocks),
/// and for `pardiso` the `pardisolib` file.
pub(crate) fn ipopt_choice(
    solver: LinearSolver,
    n: usize,
    m: usize,
) -> (&'static str, Option<&'static Path>) {
    let rows = n.saturating_add(m.saturating_mul(2));
    if solver == LinearSolver::Automatic
        && rows <= dcm_kkt::MAX_DIMENSION
        && let Ok(path) = kkt_library()
    {
        return ("pardiso", Some(path));
    }
    ("mumps", None)
}

/// Candidate files: the environment variable, else where cargo puts the library for the
/// running binary: `target/<profile>/deps/` beside binaries in `target/<profile>/`, examples
/// in `examples/` and tests in `deps/` itself; else next to the binary (an installed layout).
/// `deps/` comes first: building a binary refreshes the library there, while the copy in
/// `target/<profile>/` is refreshed only by building `dcm-kkt` itself and may be stale.
fn candidates() -> Vec<PathBuf> {
    if let Some(path) = std::env::var_os(KKT_LIBRARY_VARIABLE) {
        return vec![PathBuf::from(path)];
    }
    let Some(dir) = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(Path::to_path_buf))
    else {
        return Vec::new();
    };
    let mut dirs = vec![dir.join("deps")];
    if let Some(parent) = dir.parent() {
        dirs.push(parent.join("deps"));
    }
    dirs.push(dir);
    dirs.into_iter()
        .map(|d| d.join(dcm_kkt::LIBRARY_FILE_NAME))
        .collect()
}

fn load_kkt_library() -> Result<PathBuf, String> {
    let found = candidates().into_iter().find(|p| p.is_file());
    let Some(path) = found else {
        return Err(format!(
            "{} not found in the binary's directory or its `deps/` (set {KKT_LIBRARY_VARIABLE} to its path)",
            dcm_kkt::LIBRARY_FILE_NAME
        ));
    };
    // SAFETY: the library is this workspace's `dcm-kkt`, whose initializers only set up Rust
    // statics; it is never unloaded (the handle is leaked below).
    let library = unsafe { libloading::Library::new(&path) }
        .map_err(|e| format!("could not load {}: {e}", path.display()))?;
    for symbol in PARDISO_SYMBOLS {
        // SAFETY: only the symbol's presence is checked; nothing is called through it.
        unsafe { library.get::<unsafe extern "C" fn()>(symbol.as_bytes()) }
            .map_err(|e| format!("{} lacks `{symbol}`: {e}", path.display()))?;
    }
    // Open for the rest of the process, under IPOPT's own opens and closes.
    std::mem::forget(library);
    Ok(path)
}
