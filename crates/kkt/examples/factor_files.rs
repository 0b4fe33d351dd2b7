//! Times factorizations of matrices IPOPT wrote with `IPOPT_WRITE_MAT=1` (its Pardiso
//! interface's `.iajaa` dumps: n, nnz, one-based ia, ja, values, right-hand side), in the
//! order given and with one [`Factorization`], as IPOPT's iterations would run them.
//!
//! `cargo run --release -p dcm-kkt --example factor_files -- mat-ipopt_*.iajaa`
//!
//! With `FACTOR_REPEAT=k` it then times k more passes over the sequence, each with a fresh
//! [`Factorization`] (as every IPOPT solve starts with one), and prints the median pass and the sum of each factorization's fastest time.

use std::time::{Duration, Instant};

use dcm_kkt::{Analysis, Factorization};

type Matrix = (usize, Vec<i32>, Vec<i32>, Vec<f64>);

fn read(path: &str) -> Result<Matrix, Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string(path)?;
    let mut numbers = text.split_whitespace();
    let mut next = || numbers.next().ok_or("truncated file");
    let n: usize = next()?.parse()?;
    let nnz: usize = next()?.parse()?;
    let mut ints = |count: usize| -> Result<Vec<i32>, Box<dyn std::error::Error>> {
        (0..count).map(|_| Ok(next()?.parse()?)).collect()
    };
    let ia = ints(n + 1)?;
    let ja = ints(nnz)?;
    let a = ja
        .iter()
        .map(|_| -> Result<f64, Box<dyn std::error::Error>> { Ok(next()?.parse()?) })
        .collect::<Result<Vec<f64>, _>>()?;
    Ok((n, ia, ja, a))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let paths: Vec<String> = std::env::args().skip(1).collect();
    let matrices = paths
        .iter()
        .map(|p| read(p))
        .collect::<Result<Vec<_>, _>>()?;
    let Some((n, ia, ja, _)) = matrices.first() else {
        return Err("no files given".into());
    };
    let started = Instant::now();
    let analysis = Analysis::from_one_based_csr(*n, ia, ja)?;
    println!(
        "n {n}, {} entries, analysis {:?}, fill without pivoting {}",
        analysis.entries(),
        started.elapsed(),
        analysis.predicted_fill()
    );
    let mut factor = Factorization::new(&analysis);
    let mut total = Duration::ZERO;
    for (path, (_, _, _, a)) in paths.iter().zip(&matrices) {
        let started = Instant::now();
        let inertia = factor.factor(&analysis, a);
        let numeric = started.elapsed();
        let mut x: Vec<f64> = (0..*n).map(|i| (i as f64).sin()).collect();
        let started = Instant::now();
        let solved = factor.solve(&mut x).is_ok();
        let solve = started.elapsed();
        total += numeric + solve;
        println!(
            "{path}: L {} work {:?} 2x2 {} inertia {inertia:?} | factor {numeric:?} solve {solve:?} {}",
            factor.factor_entries(),
            factor.update_work(),
            factor.two_by_two_pivots(),
            if solved { "" } else { "(no solve)" }
        );
    }
    println!(
        "total {total:?} for {} factorizations and solves ({} replayed, {} fell back)",
        matrices.len(),
        factor.replays(),
        factor.fallbacks()
    );
    let repeat: usize = std::env::var("FACTOR_REPEAT").map_or(Ok(0), |v| v.parse())?;
    if repeat > 0 {
        // Per factorization the fastest of the passes: robust to other load on the machine.
        let mut fastest = vec![Duration::MAX; matrices.len()];
        let mut passes = Vec::with_capacity(repeat);
        for _ in 0..repeat {
            let mut factor = Factorization::new(&analysis);
            let pass = Instant::now();
            for ((_, _, _, a), best) in matrices.iter().zip(&mut fastest) {
                let started = Instant::now();
                // Singular matrices are part of IPOPT's sequences too.
                let _ = factor.factor(&analysis, a);
                *best = (*best).min(started.elapsed());
            }
            passes.push(pass.elapsed());
        }
        passes.sort();
        let count = matrices.len() as u32;
        println!(
            "{repeat} passes: median {:?}, sum of fastest {:?} per factorization",
            passes[repeat / 2] / count,
            fastest.iter().sum::<Duration>() / count
        );
    }
    Ok(())
}
