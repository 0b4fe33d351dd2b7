//! The linear solver behind IPOPT's search direction: MUMPS (built into Debian's IPOPT) or
//! this workspace's `dcm-kkt`, which IPOPT loads at run time through its Pardiso interface.
//!
//! IPOPT 3.11's loader has no option for the library's path, and it exits the process if
//! `linear_solver pardiso` is chosen and the library cannot be opened. So the library is
//! loaded here first, by a path found at run time, with IPOPT's own `LSL_loadPardisoLib`; only
//! if that succeeded is `linear_solver pardiso` ever passed to IPOPT. Otherwise MUMPS runs.

use std::ffi::{CString, c_char, c_int};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Environment variable that names the `dcm-kkt` library file explicitly.
pub const KKT_LIBRARY_VARIABLE: &str = "DCM_KKT_LIBRARY";

unsafe extern "C" {
    /// IPOPT's loader (PardisoLoader.c): opens `libname` and resolves the Pardiso symbols;
    /// zero on success, otherwise a message in `msgbuf`.
    fn LSL_loadPardisoLib(libname: *const c_char, msgbuf: *mut c_char, msglen: c_int) -> c_int;
}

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

/// The IPOPT option value for a problem with `n` variables and `m` constraints, whose KKT
/// system has at most `n + 2 m` rows (x, the inequality slacks and both multiplier blocks).
pub(crate) fn ipopt_choice(solver: LinearSolver, n: usize, m: usize) -> Option<&'static str> {
    match solver {
        LinearSolver::Mumps => None,
        LinearSolver::Automatic => {
            let rows = n.saturating_add(m.saturating_mul(2));
            (rows <= dcm_kkt::MAX_DIMENSION && kkt_library().is_ok()).then_some("pardiso")
        }
    }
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
        return Err(format!("{} not found", dcm_kkt::LIBRARY_FILE_NAME));
    };
    let name = CString::new(path.as_os_str().as_encoded_bytes())
        .map_err(|_| format!("{} contains a NUL byte", path.display()))?;
    let mut message = [0 as c_char; 512];
    // SAFETY: name is NUL-terminated; the buffer's length is passed. IPOPT's loader keeps
    // the handle for the process lifetime.
    let rc = unsafe {
        LSL_loadPardisoLib(
            name.as_ptr(),
            message.as_mut_ptr(),
            (message.len() - 1) as c_int,
        )
    };
    if rc == 0 {
        Ok(path)
    } else {
        let bytes: Vec<u8> = message
            .iter()
            .take_while(|&&c| c != 0)
            .map(|&c| c as u8)
            .collect();
        Err(format!(
            "IPOPT could not load {}: {}",
            path.display(),
            String::from_utf8_lossy(&bytes)
        ))
    }
}
