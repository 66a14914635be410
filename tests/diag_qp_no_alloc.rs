//! `DiagQp::solve` allocates nothing once the solver is built: optimal, infeasible,
//! degenerate and warm-started solves, and every kind of refusal, at up to the capacity
//! given to `DiagQp::new` (and beyond it, where it refuses rather than grow).

use arm8r::{DiagQp, DiagQpError, DiagQpProblem, DiagQpStart};

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocations;

/// A deterministic pseudo-random number in [−1, 1).
fn noise(k: usize) -> f64 {
    let h = (k as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    ((h >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

#[test]
fn solves_allocate_nothing() {
    let (n, m) = (64, 40);
    let d: Vec<f64> = (0..n).map(|i| 1.0 + 0.5 * noise(i).abs()).collect();
    let g: Vec<f64> = (0..n).map(|i| 3.0 * noise(i + 100)).collect();
    let lo = vec![-1.0; n];
    let hi = vec![1.0; n];
    let mut rows: Vec<f64> = (0..m * n).map(|k| noise(k + 1000)).collect();
    // Duplicates and a zero row: the degenerate paths too.
    rows.copy_within(0..n, n);
    rows[2 * n..3 * n].iter_mut().for_each(|v| *v = 0.0);
    let rhs: Vec<f64> = (0..m).map(|j| 0.5 + noise(j + 5000).abs()).collect();
    let eq: Vec<f64> = (0..n).map(|i| noise(i + 7000)).collect();
    let feasible = DiagQpProblem::new(&d, &g, &lo, &hi)
        .with_eq(&eq, &[0.3])
        .with_ineq(&rows, &rhs);
    // Infeasible: the zero row asks 0 ≤ −1.
    let mut bad_rhs = rhs.clone();
    bad_rhs[2] = -1.0;
    let infeasible = DiagQpProblem::new(&d, &g, &lo, &hi).with_ineq(&rows, &bad_rhs);
    let mut nan_g = g.clone();
    nan_g[5] = f64::NAN;
    let invalid = DiagQpProblem::new(&d, &nan_g, &lo, &hi);
    let too_many = DiagQpProblem::new(&d, &g, &lo, &hi)
        .with_eq(&rows[..2 * n], &rhs[..2])
        .with_ineq(&rows, &rhs);

    let mut qp = DiagQp::new(n, m + 1);
    let mut x = vec![0.0; n];
    let before = allocations();
    let mut active = 0;
    for round in 0..20 {
        let start = if round % 2 == 0 {
            DiagQpStart::Cold
        } else {
            DiagQpStart::Warm
        };
        active += qp.solve(&feasible, start, &mut x).unwrap().active_rows;
        assert_eq!(
            qp.solve(&infeasible, start, &mut x),
            Err(DiagQpError::Infeasible)
        );
        assert!(qp.certificate().is_some());
        assert!(matches!(
            qp.solve(&invalid, start, &mut x),
            Err(DiagQpError::Value { field: "g", .. })
        ));
        assert!(matches!(
            qp.solve(&too_many, start, &mut x),
            Err(DiagQpError::Capacity { what: "rows", .. })
        ));
    }
    let after = allocations();
    assert_eq!(after - before, 0, "solve allocated");
    assert!(active > 20, "rows were active ({active})");
}
