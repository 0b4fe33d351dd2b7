//! A `dcm-kkt` library that cannot serve IPOPT is refused with the reason, before any solve,
//! and IPOPT solves with MUMPS instead. One test: the library is loaded once per process.

mod common;

use common::HS071_F_STAR;
use dcm_nlp::{Hs071, IpoptOptions, IpoptSolver, KKT_LIBRARY_VARIABLE, SolveStatus, kkt_library};

#[test]
fn a_library_without_the_pardiso_symbols_is_refused_and_mumps_solves() {
    // libm is a loadable shared library that exports none of IPOPT's Pardiso entry points.
    let impostor = [
        "/lib/x86_64-linux-gnu/libm.so.6",
        "/usr/lib/x86_64-linux-gnu/libm.so.6",
    ]
    .into_iter()
    .find(|p| std::path::Path::new(p).is_file())
    .expect("libm.so.6 on a Debian system");
    // SAFETY: set before any thread of this test binary reads the environment.
    unsafe { std::env::set_var(KKT_LIBRARY_VARIABLE, impostor) };
    let reason = kkt_library().expect_err("libm is no Pardiso library");
    assert!(
        reason.contains(impostor) && reason.contains("lacks `pardisoinit`"),
        "{reason}"
    );
    let solution = IpoptSolver::new(IpoptOptions::default())
        .solve(&mut Hs071::default())
        .unwrap();
    assert_eq!(solution.status, SolveStatus::Success);
    assert!(
        (solution.objective - HS071_F_STAR).abs() <= 1e-6,
        "{}",
        solution.objective
    );
}
