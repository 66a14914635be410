//! Random problems of the project's shapes and nastier ones, solved by this solver and by
//! clarabel (interior point) or the dense Goldfarb–Idnani solver. Every answer of this
//! solver is checked on its own (KKT, or the infeasibility certificate) by
//! `solve_checked`; the references check that the optimum or the verdict is the same.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus,
    SupportedConeT::{NonnegativeConeT, ZeroConeT},
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{solve_checked, Owned, INF};
use crate::controller::dense_qp::{DenseQp, DenseQpError};
use crate::controller::diag_qp::{DiagQp, DiagQpError, DiagQpStart};

/// Which family of random problems.
#[derive(Debug, Clone, Copy)]
enum Shape {
    /// D = I, no equality (the safety filter).
    Filter,
    /// Random D over 8 decades, equality rows too.
    General,
}

/// A random problem; with `degenerate`, rows are duplicated, scaled, negated into thin
/// or empty slabs, zeroed, or put on pinned variables.
fn random_problem(seed: u64, shape: Shape, degenerate: bool) -> Owned {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = rng.gen_range(1..=12);
    let d: Vec<f64> = match shape {
        Shape::Filter => vec![1.0; n],
        Shape::General => (0..n)
            .map(|_| 10f64.powf(rng.gen_range(-4.0..4.0)))
            .collect(),
    };
    let g: Vec<f64> = (0..n).map(|i| d[i] * rng.gen_range(-3.0..3.0)).collect();
    let (mut lo, mut hi) = (vec![0.0; n], vec![0.0; n]);
    for i in 0..n {
        let (a, b) = (rng.gen_range(0.0..2.0), rng.gen_range(0.0..2.0));
        (lo[i], hi[i]) = match rng.gen_range(0..10) {
            0 => (-INF, INF),
            1 => (-INF, b),
            2 => (-a, INF),
            3 if degenerate => (a - 1.0, a - 1.0),
            _ => (-a, b),
        };
    }
    // A point of the box, so rows built through it with nonnegative slack are feasible.
    let x0: Vec<f64> = (0..n)
        .map(|i| match (lo[i].is_finite(), hi[i].is_finite()) {
            (true, true) => rng.gen_range(lo[i]..=hi[i]),
            (true, false) => lo[i] + rng.gen_range(0.0..1.0),
            (false, true) => hi[i] - rng.gen_range(0.0..1.0),
            (false, false) => rng.gen_range(-1.0..1.0),
        })
        .collect();
    let mut p = Owned::new(&d, &g, &lo, &hi);
    let random_row = |rng: &mut ChaCha8Rng| -> Vec<f64> {
        (0..n)
            .map(|_| {
                if rng.gen_bool(0.3) {
                    0.0
                } else {
                    rng.gen_range(-2.0..2.0)
                }
            })
            .collect()
    };
    let dot = |a: &[f64], x: &[f64]| a.iter().zip(x).map(|(a, b)| a * b).sum::<f64>();
    if matches!(shape, Shape::General) {
        for _ in 0..rng.gen_range(0..=2) {
            let row = random_row(&mut rng);
            let off = if rng.gen_bool(0.1) { 0.5 } else { 0.0 };
            let rhs = dot(&row, &x0) + off;
            p = p.eq(&row, rhs);
        }
    }
    for _ in 0..rng.gen_range(0..=8) {
        let m = p.ineq_rhs.len();
        let (row, rhs) = if degenerate && m > 0 && rng.gen_bool(0.4) {
            let k = rng.gen_range(0..m);
            let old = p.ineq[k * n..(k + 1) * n].to_vec();
            let b = p.ineq_rhs[k];
            match rng.gen_range(0..4) {
                0 => (old, b),
                1 => {
                    let s = 10f64.powf(rng.gen_range(-6.0..6.0));
                    (old.iter().map(|v| v * s).collect(), b * s)
                }
                // −row ≤ −b + gap: a slab of width gap (empty if gap < 0).
                2 => {
                    let gap = rng.gen_range(-0.2..0.5);
                    (old.iter().map(|v| -v).collect(), -b + gap)
                }
                _ => (vec![0.0; n], rng.gen_range(-0.1..1.0)),
            }
        } else {
            let row = random_row(&mut rng);
            let rhs = dot(&row, &x0) + rng.gen_range(-0.5..1.0);
            (row, rhs)
        };
        p = p.ineq(&row, rhs);
    }
    p
}

/// Clarabel's answer: status, x.
fn clarabel(p: &Owned) -> (SolverStatus, Vec<f64>) {
    let n = p.n();
    let pe = p.eq_rhs.len();
    let m = p.ineq_rhs.len();
    let pmat = CscMatrix::new(n, n, (0..=n).collect(), (0..n).collect(), p.d.clone());
    // Rows: E, A, then each finite bound as ±xᵢ ≤ ±bound.
    let mut triplets: Vec<(usize, usize, f64)> = Vec::new();
    let mut b = Vec::new();
    for j in 0..pe + m {
        let (row, c) = p.row(j);
        for (i, v) in row.iter().enumerate() {
            if *v != 0.0 {
                triplets.push((j, i, *v));
            }
        }
        b.push(c);
    }
    for i in 0..n {
        if p.hi[i].is_finite() {
            triplets.push((b.len(), i, 1.0));
            b.push(p.hi[i]);
        }
        if p.lo[i].is_finite() {
            triplets.push((b.len(), i, -1.0));
            b.push(-p.lo[i]);
        }
    }
    let rows = b.len();
    triplets.sort_by_key(|t| (t.1, t.0));
    let mut colptr = vec![0usize; n + 1];
    for t in &triplets {
        colptr[t.1 + 1] += 1;
    }
    for i in 0..n {
        colptr[i + 1] += colptr[i];
    }
    let a = CscMatrix::new(
        rows,
        n,
        colptr,
        triplets.iter().map(|t| t.0).collect(),
        triplets.iter().map(|t| t.2).collect(),
    );
    let mut cones = Vec::new();
    if pe > 0 {
        cones.push(ZeroConeT(pe));
    }
    if rows > pe {
        cones.push(NonnegativeConeT(rows - pe));
    }
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .unwrap();
    match DefaultSolver::new(&pmat, &p.g, &a, &b, &cones, settings) {
        Ok(mut s) => {
            s.solve();
            (s.solution.status, s.solution.x.clone())
        }
        Err(_) => (SolverStatus::NumericalError, vec![]),
    }
}

/// Solves with this solver (checked) and clarabel; the optimum or verdict must agree.
fn agree_with_clarabel(p: &Owned) -> Result<(), TestCaseError> {
    let mut qp = DiagQp::new(p.n(), p.rows());
    let ours = solve_checked(&mut qp, p, DiagQpStart::Cold);
    let (status, xc) = clarabel(p);
    match ours {
        Ok((x, _)) => {
            prop_assert!(
                !matches!(status, SolverStatus::PrimalInfeasible),
                "clarabel says infeasible, KKT-checked x = {x:?}"
            );
            if status == SolverStatus::Solved {
                let (f, fc) = (p.objective(&x), p.objective(&xc));
                let lam: f64 = qp
                    .dual_eq()
                    .iter()
                    .chain(qp.dual_ineq())
                    .map(|v| v.abs())
                    .sum();
                let tol = 1e-6 * (1.0 + f.abs() + lam);
                // Ours is KKT-checked, so optimal; clarabel's x is feasible only to its
                // tolerance (its objective may be lower by about λ·that) and may stop short
                // (higher). Ours may not be worse than clarabel's.
                prop_assert!(f <= fc + tol, "objective {f} vs clarabel {fc}");
            }
        }
        // Ours comes with a checked certificate: clarabel's "solution" must be infeasible
        // (it accepts points far out whose violation is within its absolute tolerance).
        Err(DiagQpError::Infeasible) => {
            let solved = status == SolverStatus::Solved && feasible(p, &xc, 1e-7);
            prop_assert!(!solved, "clarabel solved it: {xc:?}");
        }
        Err(e) => prop_assert!(tolerable(p, &e), "{e}"),
    }
    Ok(())
}

/// Whether an error other than infeasibility is one the docs allow: on a problem with an
/// unbounded variable, a dual running far off (an infeasible problem whose Farkas ray
/// needs an exact cancellation on that variable, or huge multipliers that cancel) may end
/// in `Inaccurate` or `MaxIterations` instead of a verdict. With every variable bounded
/// there is no excuse.
fn tolerable(p: &Owned, e: &DiagQpError) -> bool {
    let unbounded = p.lo.iter().chain(&p.hi).any(|v| !v.is_finite());
    unbounded
        && matches!(
            e,
            DiagQpError::Inaccurate(_) | DiagQpError::MaxIterations(_)
        )
}

/// Whether x is a feasible point of a reasonable size: within the bounds, every |xᵢ| at
/// most 1e8 of its natural size νᵢ = 1 + |gᵢ|/dᵢ, and every row satisfied to `tol` of
/// |cⱼ| + Σᵢ|Cⱼᵢ|·νᵢ. (A reference solver accepting a point 1e14 out, where its absolute
/// tolerances swallow any violation, has not solved the problem.)
fn feasible(p: &Owned, x: &[f64], tol: f64) -> bool {
    let nu: Vec<f64> = (0..p.n()).map(|i| 1.0 + p.g[i].abs() / p.d[i]).collect();
    let in_box = (0..p.n()).all(|i| {
        x[i] >= p.lo[i] - tol * nu[i] && x[i] <= p.hi[i] + tol * nu[i] && x[i].abs() <= 1e8 * nu[i]
    });
    in_box
        && (0..p.rows()).all(|j| {
            let (row, c) = p.row(j);
            let ax: f64 = row.iter().zip(x).map(|(a, v)| a * v).sum();
            let scale = c.abs() + row.iter().zip(&nu).map(|(a, v)| a.abs() * v).sum::<f64>();
            let r = ax - c;
            if j < p.eq_rhs.len() {
                r.abs() <= tol * scale
            } else {
                r <= tol * scale
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn filter_shape_matches_clarabel(seed in any::<u64>(), degenerate in any::<bool>()) {
        agree_with_clarabel(&random_problem(seed, Shape::Filter, degenerate))?;
    }

    #[test]
    fn general_shape_matches_clarabel(seed in any::<u64>(), degenerate in any::<bool>()) {
        agree_with_clarabel(&random_problem(seed, Shape::General, degenerate))?;
    }

    /// The dense solver takes the same problem (H = diag(d), equality rows included);
    /// where both answer, the optimum (unique: D ≻ 0) is the same.
    #[test]
    fn matches_the_dense_solver(seed in any::<u64>(), degenerate in any::<bool>()) {
        let p = random_problem(seed, Shape::General, degenerate);
        let n = p.n();
        let m = p.ineq_rhs.len();
        let mut h = vec![0.0; n * n];
        for i in 0..n {
            h[i * n + i] = p.d[i];
        }
        let mut dense = DenseQp::new(n, m);
        let mut xd = vec![0.0; n];
        let rd = dense.solve_eq(
            &h, &p.g, &p.lo, &p.hi, &p.eq, &p.eq_rhs, &p.ineq, &p.ineq_rhs, &mut xd,
        );
        let mut qp = DiagQp::new(n, p.rows());
        let ours = solve_checked(&mut qp, &p, DiagQpStart::Cold);
        match (ours, rd) {
            (Ok((x, _)), Ok(())) => {
                for (a, b) in x.iter().zip(&xd) {
                    prop_assert!((a - b).abs() <= 1e-7 * (1.0 + b.abs()), "{x:?} vs dense {xd:?}");
                }
            }
            // The dense solver may accept a point far out on rounding (its tolerance is
            // absolute); a contradiction only counts if that point is really feasible.
            (Err(DiagQpError::Infeasible), Ok(())) => {
                prop_assert!(!feasible(&p, &xd, 1e-9), "dense solved {xd:?}")
            }
            (Ok((x, _)), Err(DenseQpError::Infeasible)) => {
                prop_assert!(false, "dense: infeasible, ours {x:?}")
            }
            (Err(e), _) if e != DiagQpError::Infeasible => prop_assert!(tolerable(&p, &e), "{e}"),
            _ => {}
        }
    }

    /// The `qp` controller's problem two ways: with the task slack as variables here, with
    /// it eliminated (H = I + w·J1ᵀJ1) in the dense solver.
    #[test]
    fn qp_controller_shape_matches_the_dense_solver(
        j1 in prop::collection::vec(-2.0f64..2.0, 16),
        xdot in (-3.0f64..3.0, -3.0f64..3.0),
        lo in prop::collection::vec(prop_oneof![Just(-INF), -1.0f64..0.0], 8),
        hi in prop::collection::vec(prop_oneof![Just(INF), 0.0f64..1.0], 8),
        rows in prop::collection::vec((prop::collection::vec(-3.0f64..3.0, 8), -1.0f64..1.0), 0..7),
        weight in prop::sample::select(vec![1.0, 100.0, 1000.0]),
    ) {
        let n = 8;
        let mut d = vec![1.0; n];
        d.extend([weight, weight]);
        let (mut l, mut u) = (lo.clone(), hi.clone());
        l.extend([-INF, -INF]);
        u.extend([INF, INF]);
        let mut p = Owned::new(&d, &[0.0; 10], &l, &u);
        for r in 0..2 {
            let mut row = j1[r * n..(r + 1) * n].to_vec();
            row.extend(if r == 0 { [1.0, 0.0] } else { [0.0, 1.0] });
            p = p.eq(&row, if r == 0 { xdot.0 } else { xdot.1 });
        }
        for (a, b) in &rows {
            let mut row = a.clone();
            row.extend([0.0, 0.0]);
            p = p.ineq(&row, *b);
        }
        let mut h = vec![0.0; n * n];
        let mut g = vec![0.0; n];
        for r in 0..n {
            for c in 0..n {
                h[r * n + c] = weight * (j1[r] * j1[c] + j1[n + r] * j1[n + c])
                    + if r == c { 1.0 } else { 0.0 };
            }
            g[r] = -weight * (j1[r] * xdot.0 + j1[n + r] * xdot.1);
        }
        let a: Vec<f64> = rows.iter().flat_map(|(a, _)| a.clone()).collect();
        let b: Vec<f64> = rows.iter().map(|(_, b)| *b).collect();
        let mut dense = DenseQp::new(n, b.len());
        let mut xd = vec![0.0; n];
        let rd = dense.solve(&h, &g, &lo, &hi, &a, &b, &mut xd);
        let mut qp = DiagQp::new(n + 2, 2 + b.len());
        let ours = solve_checked(&mut qp, &p, DiagQpStart::Cold);
        // With every damper's right-hand side ≥ 0, q̇ = 0 (δ = ẋ) is feasible.
        if b.iter().all(|v| *v >= 0.0) {
            prop_assert!(ours.is_ok(), "{ours:?}");
        }
        match (ours, rd) {
            (Ok((x, _)), Ok(())) => {
                for (a, b) in x.iter().zip(&xd) {
                    prop_assert!((a - b).abs() <= 1e-7 * (1.0 + b.abs()), "{x:?} vs dense {xd:?}");
                }
            }
            (Err(DiagQpError::Infeasible), Ok(())) => prop_assert!(false, "dense solved {xd:?}"),
            (Ok((x, _)), Err(DenseQpError::Infeasible)) => {
                prop_assert!(false, "dense: infeasible, ours {x:?}")
            }
            (Err(e), _) if e != DiagQpError::Infeasible => prop_assert!(tolerable(&p, &e), "{e}"),
            _ => {}
        }
    }

    /// Substituting xᵢ = sᵢ·x′ᵢ (scales over 12 decades) and scaling the rows and the cost
    /// changes neither the verdict nor the optimum.
    #[test]
    fn scale_invariant(
        seed in any::<u64>(),
        exps in prop::collection::vec(-6.0f64..6.0, 12),
        row_exp in -8.0f64..8.0,
        cost_exp in -8.0f64..8.0,
    ) {
        let p = random_problem(seed, Shape::General, true);
        let n = p.n();
        let s: Vec<f64> = (0..n).map(|i| 10f64.powf(exps[i])).collect();
        let (rs, cs) = (10f64.powf(row_exp), 10f64.powf(cost_exp));
        let mut q = p.clone();
        for (i, si) in s.iter().enumerate() {
            q.d[i] = p.d[i] * si * si * cs;
            q.g[i] = p.g[i] * si * cs;
            q.lo[i] = p.lo[i] / si;
            q.hi[i] = p.hi[i] / si;
        }
        for (rows, rhs) in [(&mut q.eq, &mut q.eq_rhs), (&mut q.ineq, &mut q.ineq_rhs)] {
            for (k, v) in rows.iter_mut().enumerate() {
                *v *= s[k % n] * rs;
            }
            rhs.iter_mut().for_each(|v| *v *= rs);
        }
        let mut qp = DiagQp::new(n, p.rows());
        let a = solve_checked(&mut qp, &p, DiagQpStart::Cold);
        let b = solve_checked(&mut qp, &q, DiagQpStart::Cold);
        match (a, b) {
            (Ok((x, _)), Ok((xq, _))) => {
                for i in 0..n {
                    let back = xq[i] * s[i];
                    let close = (back - x[i]).abs() <= 1e-6 * (1.0 + x[i].abs());
                    prop_assert!(close, "{x:?} vs {xq:?}·s");
                }
            }
            (Err(e), _) | (_, Err(e)) if tolerable(&p, &e) => {}
            (a, b) => prop_assert_eq!(a.map(|_| ()), b.map(|_| ())),
        }
    }

    /// A warm start from the last step's multipliers gives the cold start's answer on the
    /// next, slightly moved, problem.
    #[test]
    fn warm_start_gives_the_cold_answer(seed in any::<u64>(), moved in 1e-6f64..1e-1) {
        let p = random_problem(seed, Shape::General, true);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
        let mut q = p.clone();
        q.g.iter_mut().for_each(|v| *v += moved * rng.gen_range(-1.0..1.0));
        q.ineq.iter_mut().for_each(|v| *v += moved * rng.gen_range(-1.0..1.0));
        q.ineq_rhs.iter_mut().for_each(|v| *v += moved * rng.gen_range(-1.0..1.0));
        let mut qp = DiagQp::new(p.n(), p.rows());
        let _ = solve_checked(&mut qp, &p, DiagQpStart::Cold);
        let warm = solve_checked(&mut qp, &q, DiagQpStart::Warm);
        let cold = solve_checked(&mut qp, &q, DiagQpStart::Cold);
        match (warm, cold) {
            (Ok((xw, _)), Ok((xc, _))) => {
                for (a, b) in xw.iter().zip(&xc) {
                    prop_assert!((a - b).abs() <= 1e-7 * (1.0 + b.abs()), "{xw:?} vs {xc:?}");
                }
            }
            (Err(e), _) | (_, Err(e)) if tolerable(&q, &e) => {}
            (w, c) => prop_assert_eq!(w.map(|_| ()), c.map(|_| ())),
        }
    }
}
