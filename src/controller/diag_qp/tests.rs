//! Tests of the diagonal QP solver: independent KKT and certificate checks, hand-made
//! cases (degenerate, infeasible, scaled), errors, warm starts. Random comparisons with
//! clarabel and the dense solver are in `proptests.rs`.

use super::*;

mod proptests;

/// A problem that owns its data.
#[derive(Debug, Clone, Default)]
pub(super) struct Owned {
    pub d: Vec<f64>,
    pub g: Vec<f64>,
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub eq: Vec<f64>,
    pub eq_rhs: Vec<f64>,
    pub ineq: Vec<f64>,
    pub ineq_rhs: Vec<f64>,
}

impl Owned {
    pub fn new(d: &[f64], g: &[f64], lo: &[f64], hi: &[f64]) -> Self {
        Self {
            d: d.to_vec(),
            g: g.to_vec(),
            lo: lo.to_vec(),
            hi: hi.to_vec(),
            ..Self::default()
        }
    }
    pub fn eq(mut self, row: &[f64], rhs: f64) -> Self {
        self.eq.extend_from_slice(row);
        self.eq_rhs.push(rhs);
        self
    }
    pub fn ineq(mut self, row: &[f64], rhs: f64) -> Self {
        self.ineq.extend_from_slice(row);
        self.ineq_rhs.push(rhs);
        self
    }
    pub fn view(&self) -> DiagQpProblem<'_> {
        DiagQpProblem::new(&self.d, &self.g, &self.lo, &self.hi)
            .with_eq(&self.eq, &self.eq_rhs)
            .with_ineq(&self.ineq, &self.ineq_rhs)
    }
    pub fn n(&self) -> usize {
        self.d.len()
    }
    pub fn rows(&self) -> usize {
        self.eq_rhs.len() + self.ineq_rhs.len()
    }
    /// Row j of [E; A] and its right-hand side (the solver's own indexing).
    pub fn row(&self, j: usize) -> (&[f64], f64) {
        self.view().row(j)
    }
    pub fn objective(&self, x: &[f64]) -> f64 {
        (0..self.n())
            .map(|i| 0.5 * self.d[i] * x[i] * x[i] + self.g[i] * x[i])
            .sum()
    }
}

/// Relative tolerance of the independent KKT check.
pub(super) const KKT_TOL: f64 = 1e-11;

/// Checks the KKT conditions of (x, μ, λ) from scratch, rows to `rel_tol` of their
/// natural scale; the first violation, if any.
pub(super) fn kkt_violation(
    p: &Owned,
    x: &[f64],
    mu: &[f64],
    lam: &[f64],
    rel_tol: f64,
) -> Option<String> {
    let n = p.n();
    let pe = p.eq_rhs.len();
    let y: Vec<f64> = mu.iter().chain(lam).copied().collect();
    if y.len() != p.rows() {
        return Some(format!("{} multipliers for {} rows", y.len(), p.rows()));
    }
    if let Some(v) = x.iter().chain(&y).find(|v| !v.is_finite()) {
        return Some(format!("non-finite value {v}"));
    }
    // Stationarity: r = Dx + g + Cᵀy, and the size of its terms.
    let mut r: Vec<f64> = (0..n).map(|i| p.d[i] * x[i] + p.g[i]).collect();
    let mut size: Vec<f64> = (0..n)
        .map(|i| (p.d[i] * x[i]).abs() + p.g[i].abs())
        .collect();
    for (j, yj) in y.iter().enumerate() {
        let (row, _) = p.row(j);
        for i in 0..n {
            r[i] += row[i] * yj;
            size[i] += (row[i] * yj).abs();
        }
    }
    for i in 0..n {
        if !(x[i] >= p.lo[i] && x[i] <= p.hi[i]) {
            return Some(format!(
                "x[{i}] = {} outside [{}, {}]",
                x[i], p.lo[i], p.hi[i]
            ));
        }
        let tol = KKT_TOL * size[i];
        // At the upper bound r ≤ 0 (ν_hi = −r ≥ 0), at the lower r ≥ 0, else r = 0.
        let bad = if x[i] == p.hi[i] && x[i] == p.lo[i] {
            false
        } else if x[i] == p.hi[i] {
            r[i] > tol
        } else if x[i] == p.lo[i] {
            r[i] < -tol
        } else {
            r[i].abs() > tol
        };
        if bad {
            return Some(format!(
                "stationarity of x[{i}]: {} (size {})",
                r[i], size[i]
            ));
        }
    }
    // Rows: feasibility, λ ≥ 0, complementarity, relative to the row's natural scale
    // (|c| + Σ|Cⱼᵢ|·(|xᵢ| + |gᵢ|/dᵢ)), plus an allowance for the rounding of each xᵢ
    // (relative to the terms it cancels); then the complementarity gap Σ|λⱼ·residualⱼ|
    // relative to the Lagrangian's terms, which huge multipliers cannot hide in.
    let mut gap = 0.0;
    let mut lagrangian: f64 = (0..n)
        .map(|i| 0.5 * p.d[i] * x[i] * x[i] + (p.g[i] * x[i]).abs())
        .sum();
    for (j, yj) in y.iter().enumerate() {
        let (row, c) = p.row(j);
        let ax: f64 = row.iter().zip(x).map(|(a, v)| a * v).sum();
        let natural = |i: usize| x[i].abs() + p.g[i].abs() / p.d[i];
        let scale: f64 = c.abs() + (0..n).map(|i| row[i].abs() * natural(i)).sum::<f64>();
        let round: f64 = (0..n).map(|i| row[i].abs() * size[i] / p.d[i]).sum();
        let res = ax - c;
        let tol = rel_tol * scale + 1e-13 * round;
        gap += (yj * res).abs();
        lagrangian +=
            yj.abs() * (c.abs() + row.iter().zip(x).map(|(a, v)| (a * v).abs()).sum::<f64>());
        if j < pe {
            if res.abs() > tol {
                return Some(format!("equality row {j}: residual {res} (scale {scale})"));
            }
        } else {
            if res > tol {
                return Some(format!("row {j} violated by {res} (scale {scale})"));
            }
            if *yj < 0.0 {
                return Some(format!("row {j}: multiplier {yj} < 0"));
            }
            if *yj > 0.0 && res.abs() > tol {
                return Some(format!("row {j}: multiplier {yj} but slack {res}"));
            }
        }
    }
    if gap > 1e-8 * lagrangian {
        return Some(format!(
            "complementarity gap {gap} (Lagrangian terms {lagrangian})"
        ));
    }
    None
}

/// Whether r = (r_E, r_A) proves infeasibility: r_A ≥ 0 and min over the box of
/// rᵀ(Cx − c) > 0 (entries of Cᵀr that are rounding relative to their terms count as 0).
pub(super) fn certificate_holds(p: &Owned, r_eq: &[f64], r_in: &[f64]) -> bool {
    let n = p.n();
    let r: Vec<f64> = r_eq.iter().chain(r_in).copied().collect();
    if r_in.iter().any(|v| *v < 0.0) || r.iter().all(|v| *v == 0.0) {
        return false;
    }
    let mut w = vec![0.0; n];
    let mut w_abs = vec![0.0; n];
    let mut value = 0.0;
    let mut scale = 0.0;
    for (j, rj) in r.iter().enumerate() {
        let (row, c) = p.row(j);
        for i in 0..n {
            w[i] += row[i] * rj;
            w_abs[i] += (row[i] * rj).abs();
        }
        value -= rj * c;
        scale += (rj * c).abs();
    }
    for i in 0..n {
        if w[i].abs() <= 1e-10 * w_abs[i] {
            continue;
        }
        let b = if w[i] > 0.0 { p.lo[i] } else { p.hi[i] };
        if !b.is_finite() {
            return false;
        }
        value += w[i] * b;
        scale += (w[i] * b).abs();
    }
    value > 1e-12 * scale
}

/// Solves and checks the answer (KKT) or the refusal (certificate).
pub(super) fn solve_checked(
    qp: &mut DiagQp,
    p: &Owned,
    start: DiagQpStart,
) -> Result<(Vec<f64>, DiagQpInfo), DiagQpError> {
    let mut x = vec![f64::NAN; p.n()];
    match qp.solve(&p.view(), start, &mut x) {
        Ok(info) => {
            assert!(info.residual <= LOOSE_TOL / TOL, "{info:?}");
            let tol = KKT_TOL.max(10.0 * TOL * info.residual);
            let v = kkt_violation(p, &x, qp.dual_eq(), qp.dual_ineq(), tol);
            assert!(v.is_none(), "{}: {p:?}\nx = {x:?}", v.unwrap());
            Ok((x, info))
        }
        Err(DiagQpError::Infeasible) => {
            let (re, ri) = qp.certificate().expect("a certificate");
            assert!(
                certificate_holds(p, re, ri),
                "bad certificate {re:?} {ri:?}: {p:?}"
            );
            assert!(x.iter().all(|v| v.is_nan()), "x written on failure");
            Err(DiagQpError::Infeasible)
        }
        Err(e) => Err(e),
    }
}

const INF: f64 = f64::INFINITY;

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| (x - y).abs() <= tol * (1.0 + y.abs()))
}

#[test]
fn bounds_only_is_a_clamp() {
    let p = Owned::new(
        &[2.0, 1.0, 4.0],
        &[-4.0, 3.0, -1.0],
        &[-1.0, -1.0, -INF],
        &[1.0, 1.0, INF],
    );
    let mut qp = DiagQp::new(3, 0);
    let (x, info) = solve_checked(&mut qp, &p, DiagQpStart::Cold).unwrap();
    assert_eq!(x, vec![1.0, -1.0, 0.25]);
    assert_eq!(info.iterations, 0);
}

#[test]
fn one_equality_row_is_the_quadratic_knapsack() {
    // min ½Σdᵢ(xᵢ − aᵢ)² s.t. Σxᵢ = 1, 0 ≤ x ≤ 1: xᵢ = clamp(aᵢ − τ/dᵢ), τ by bisection.
    let d = [1.0, 2.0, 0.5, 4.0, 1.0];
    let a = [0.9, 0.7, -0.3, 0.5, 0.2];
    let g: Vec<f64> = d.iter().zip(&a).map(|(d, a)| -d * a).collect();
    let p = Owned::new(&d, &g, &[0.0; 5], &[1.0; 5]).eq(&[1.0; 5], 1.0);
    let sum = |tau: f64| -> f64 {
        (0..5)
            .map(|i| (a[i] - tau / d[i]).clamp(0.0, 1.0))
            .sum::<f64>()
    };
    let (mut lo, mut hi) = (-10.0, 10.0);
    for _ in 0..200 {
        let m = 0.5 * (lo + hi);
        if sum(m) > 1.0 {
            lo = m
        } else {
            hi = m
        }
    }
    let want: Vec<f64> = (0..5).map(|i| (a[i] - lo / d[i]).clamp(0.0, 1.0)).collect();
    let mut qp = DiagQp::new(5, 1);
    let (x, _) = solve_checked(&mut qp, &p, DiagQpStart::Cold).unwrap();
    assert!(close(&x, &want, 1e-12), "{x:?} vs {want:?}");
    assert!((qp.dual_eq()[0] - lo).abs() < 1e-9);
}

#[test]
fn equality_the_bounds_cannot_meet_is_infeasible() {
    let p = Owned::new(&[1.0; 2], &[0.0; 2], &[-1.0; 2], &[1.0; 2]).eq(&[1.0, 1.0], 10.0);
    let mut qp = DiagQp::new(2, 1);
    assert_eq!(
        solve_checked(&mut qp, &p, DiagQpStart::Cold),
        Err(DiagQpError::Infeasible)
    );
    // The certificate is the equality row itself, with a negative multiplier.
    let (re, ri) = qp.certificate().unwrap();
    assert!(re[0] < 0.0 && ri.is_empty());
}

#[test]
fn contradicting_rows_are_infeasible() {
    // x₀ + x₁ ≤ −1 and x₀ + x₁ ≥ 1, nothing bounded: only the rows conflict.
    let p = Owned::new(&[1.0; 2], &[0.3, -0.2], &[-INF; 2], &[INF; 2])
        .ineq(&[1.0, 1.0], -1.0)
        .ineq(&[-1.0, -1.0], -1.0);
    let mut qp = DiagQp::new(2, 2);
    assert_eq!(
        solve_checked(&mut qp, &p, DiagQpStart::Cold),
        Err(DiagQpError::Infeasible)
    );
    assert!(qp.dual_ineq().is_empty());
}

#[test]
fn zero_rows_are_ignored_or_infeasible() {
    let base = Owned::new(&[1.0; 3], &[-1.0, 2.0, 0.5], &[-1.0; 3], &[1.0; 3]);
    let mut qp = DiagQp::new(3, 2);
    let ok = base.clone().ineq(&[0.0; 3], 0.0).ineq(&[0.0; 3], 1.0);
    let (x, _) = solve_checked(&mut qp, &ok, DiagQpStart::Cold).unwrap();
    assert_eq!(x, vec![1.0, -1.0, -0.5]);
    let bad = base.ineq(&[0.0; 3], -1e-300);
    assert_eq!(
        solve_checked(&mut qp, &bad, DiagQpStart::Cold),
        Err(DiagQpError::Infeasible)
    );
}

#[test]
fn duplicate_and_scaled_rows_share_the_multiplier() {
    let row = [1.0, -2.0, 0.5, 1.0];
    let p = Owned::new(&[1.0; 4], &[-1.0, 1.0, -2.0, -1.0], &[-INF; 4], &[INF; 4])
        .ineq(&row, 0.1)
        .ineq(&row, 0.1)
        .ineq(&row.map(|v| v * 1e6), 0.1e6);
    let single = Owned::new(&p.d, &p.g, &p.lo, &p.hi).ineq(&row, 0.1);
    let mut qp = DiagQp::new(4, 3);
    let (x, _) = solve_checked(&mut qp, &p, DiagQpStart::Cold).unwrap();
    let lam = qp.dual_ineq().to_vec();
    let (x1, _) = solve_checked(&mut qp, &single, DiagQpStart::Cold).unwrap();
    assert!(close(&x, &x1, 1e-12), "{x:?} vs {x1:?}");
    let total = lam[0] + lam[1] + lam[2] * 1e6;
    assert!((total - qp.dual_ineq()[0]).abs() <= 1e-9 * total, "{lam:?}");
}

#[test]
fn rows_on_variables_at_their_bounds() {
    // x₀ and x₁ pinned (lo = hi); a row on them alone is satisfied or not, whatever the
    // multiplier, and a row coupling them to x₂ moves only x₂.
    let p = Owned::new(
        &[1.0; 3],
        &[0.0, 0.0, -5.0],
        &[0.5, -0.5, -INF],
        &[0.5, -0.5, INF],
    )
    .ineq(&[1.0, 1.0, 0.0], 0.0)
    .ineq(&[1.0, 0.0, 1.0], 2.0);
    let mut qp = DiagQp::new(3, 3);
    let (x, _) = solve_checked(&mut qp, &p, DiagQpStart::Cold).unwrap();
    assert!(close(&x, &[0.5, -0.5, 1.5], 1e-14), "{x:?}");
    let bad = p.clone().ineq(&[1.0, -1.0, 0.0], 0.5);
    assert_eq!(
        solve_checked(&mut qp, &bad, DiagQpStart::Cold),
        Err(DiagQpError::Infeasible)
    );
}

#[test]
fn every_variable_at_a_bound_still_moves_to_the_optimum() {
    // The unconstrained minimiser is clamped everywhere (S = 0 at the start): the rows'
    // multipliers must first release variables before anything moves.
    let n = 6;
    let g = vec![-10.0; n];
    let p = Owned::new(&vec![1.0; n], &g, &vec![-1.0; n], &vec![1.0; n])
        .ineq(&[1.0, 1.0, 1.0, 0.0, 0.0, 0.0], -0.5)
        .ineq(&[0.0, 0.0, 1.0, 1.0, 1.0, 1.0], 0.0);
    let mut qp = DiagQp::new(n, 2);
    let (x, _) = solve_checked(&mut qp, &p, DiagQpStart::Cold).unwrap();
    assert!(x[0] + x[1] + x[2] <= -0.5 + 1e-12);
}

#[test]
fn unbounded_slack_with_the_task_equality() {
    // The qp controller's shape: x = (q̇, δ), D = (1, 1, 1, w, w), E = [J1 I].
    let w = 1000.0;
    let j1 = [[0.5, -1.0, 0.3], [1.0, 0.2, -0.7]];
    let xdot = [0.4, -0.3];
    let mut p = Owned::new(
        &[1.0, 1.0, 1.0, w, w],
        &[0.0; 5],
        &[-0.2, -0.2, -0.2, -INF, -INF],
        &[0.2, 0.2, 0.2, INF, INF],
    );
    p = p.eq(&[j1[0][0], j1[0][1], j1[0][2], 1.0, 0.0], xdot[0]);
    p = p.eq(&[j1[1][0], j1[1][1], j1[1][2], 0.0, 1.0], xdot[1]);
    p = p.ineq(&[-1.0, 0.5, 0.0, 0.0, 0.0], 0.05);
    let mut qp = DiagQp::new(5, 3);
    let (x, _) = solve_checked(&mut qp, &p, DiagQpStart::Cold).unwrap();
    for r in 0..2 {
        let task: f64 = (0..3).map(|c| j1[r][c] * x[c]).sum::<f64>() + x[3 + r];
        assert!((task - xdot[r]).abs() < 1e-12);
    }
}

#[test]
fn scaling_a_row_or_the_problem_changes_nothing() {
    let base = Owned::new(&[1.0, 3.0, 0.5], &[-2.0, 1.0, -1.0], &[-1.0; 3], &[1.0; 3])
        .ineq(&[1.0, 1.0, 1.0], 0.2)
        .ineq(&[1.0, -1.0, 0.0], 0.1);
    let mut qp = DiagQp::new(3, 2);
    let (x0, _) = solve_checked(&mut qp, &base, DiagQpStart::Cold).unwrap();
    for s in [1e-150, 1e-8, 1e8, 1e150] {
        // Rows scaled by s; the cost scaled by s (x unchanged, multipliers unchanged).
        let mut p = base.clone();
        p.ineq.iter_mut().for_each(|v| *v *= s);
        p.ineq_rhs.iter_mut().for_each(|v| *v *= s);
        let (x, _) = solve_checked(&mut qp, &p, DiagQpStart::Cold).unwrap();
        assert!(close(&x, &x0, 1e-12), "rows ×{s}: {x:?} vs {x0:?}");
        let mut p = base.clone();
        p.d.iter_mut().for_each(|v| *v *= s);
        p.g.iter_mut().for_each(|v| *v *= s);
        let (x, _) = solve_checked(&mut qp, &p, DiagQpStart::Cold).unwrap();
        assert!(close(&x, &x0, 1e-12), "cost ×{s}: {x:?} vs {x0:?}");
    }
}

#[test]
fn warm_start_reuses_the_active_rows() {
    let n = 8;
    let g: Vec<f64> = (0..n).map(|i| -(i as f64) * 0.3).collect();
    let mut p = Owned::new(&vec![1.0; n], &g, &vec![-1.0; n], &vec![1.0; n]);
    for k in 0..4 {
        let row: Vec<f64> = (0..n).map(|i| ((i * 7 + k * 3) % 5) as f64 - 1.5).collect();
        p = p.ineq(&row, 0.1 * k as f64 - 0.2);
    }
    let mut qp = DiagQp::new(n, 4);
    let (x, cold) = solve_checked(&mut qp, &p, DiagQpStart::Cold).unwrap();
    assert!(cold.active_rows > 0 && cold.iterations > 1, "{cold:?}");
    // The next step's problem: the same rows, slightly moved.
    p.g.iter_mut().for_each(|v| *v += 1e-3);
    let (xw, warm) = solve_checked(&mut qp, &p, DiagQpStart::Warm).unwrap();
    let (xc, cold2) = solve_checked(&mut qp, &p, DiagQpStart::Cold).unwrap();
    assert!(close(&xw, &xc, 1e-12) && !close(&xw, &x, 1e-6));
    assert!(warm.iterations < cold2.iterations, "{warm:?} vs {cold2:?}");
    // set_dual: the same start from the caller's own bookkeeping.
    let lam = qp.dual_ineq().to_vec();
    qp.set_dual(&[], &lam).unwrap();
    let (_, again) = solve_checked(&mut qp, &p, DiagQpStart::Warm).unwrap();
    assert_eq!(again.iterations, 0);
}

#[test]
fn warm_start_survives_a_change_of_shape() {
    let p1 = Owned::new(&[1.0; 2], &[-1.0, -1.0], &[-INF; 2], &[INF; 2]).ineq(&[1.0, 1.0], 1.0);
    let p2 = Owned::new(&[1.0; 2], &[-1.0, -1.0], &[-INF; 2], &[INF; 2])
        .eq(&[1.0, -1.0], 0.2)
        .ineq(&[1.0, 1.0], 1.0)
        .ineq(&[1.0, 0.0], 0.5);
    let mut qp = DiagQp::new(2, 3);
    solve_checked(&mut qp, &p1, DiagQpStart::Cold).unwrap();
    let (xw, _) = solve_checked(&mut qp, &p2, DiagQpStart::Warm).unwrap();
    let (xc, _) = solve_checked(&mut qp, &p2, DiagQpStart::Cold).unwrap();
    assert!(close(&xw, &xc, 1e-12));
    let (xw, _) = solve_checked(&mut qp, &p1, DiagQpStart::Warm).unwrap();
    assert!(close(&xw, &[0.5, 0.5], 1e-12));
}

#[test]
fn bad_input_names_the_field() {
    let ok = Owned::new(&[1.0; 2], &[0.0; 2], &[-1.0; 2], &[1.0; 2]).ineq(&[1.0, 1.0], 1.0);
    let mut qp = DiagQp::new(2, 1);
    let mut x = [0.0; 2];
    let mut run = |p: &Owned, x: &mut [f64]| qp.solve(&p.view(), DiagQpStart::Cold, x);
    type Spoil = Box<dyn Fn(&mut Owned)>;
    let cases: [(&str, Spoil); 7] = [
        ("d", Box::new(|p| p.d[1] = 0.0)),
        ("d", Box::new(|p| p.d[0] = f64::NAN)),
        ("g", Box::new(|p| p.g[1] = INF)),
        ("lo", Box::new(|p| p.lo[0] = INF)),
        ("hi", Box::new(|p| p.hi[0] = f64::NAN)),
        ("ineq", Box::new(|p| p.ineq[1] = f64::NAN)),
        ("ineq_rhs", Box::new(|p| p.ineq_rhs[0] = -INF)),
    ];
    for (field, spoil) in cases {
        let mut p = ok.clone();
        spoil(&mut p);
        match run(&p, &mut x) {
            Err(e @ DiagQpError::Value { field: f, .. }) => {
                assert_eq!(f, field);
                assert!(e.to_string().contains(field), "{e}");
            }
            other => panic!("{field}: {other:?}"),
        }
    }
    let mut p = ok.clone();
    p.lo[1] = 2.0;
    assert_eq!(
        run(&p, &mut x),
        Err(DiagQpError::EmptyBox {
            index: 1,
            lo: 2.0,
            hi: 1.0
        })
    );
    let mut p = ok.clone();
    p.g.push(0.0);
    assert!(matches!(
        run(&p, &mut x),
        Err(DiagQpError::Length { field: "g", .. })
    ));
    assert!(matches!(
        run(&ok, &mut [0.0; 3]),
        Err(DiagQpError::Length { field: "x", .. })
    ));
    let big = ok.clone().ineq(&[1.0, 0.0], 1.0);
    assert!(matches!(
        run(&big, &mut x),
        Err(DiagQpError::Capacity { what: "rows", .. })
    ));
    let wide = Owned::new(&[1.0; 3], &[0.0; 3], &[-1.0; 3], &[1.0; 3]);
    assert!(matches!(
        run(&wide, &mut [0.0; 3]),
        Err(DiagQpError::Capacity {
            what: "variables",
            ..
        })
    ));
}

#[test]
fn overflow_is_an_error_not_nan() {
    let p =
        Owned::new(&[1e-300; 2], &[1e300, 1e300], &[-INF; 2], &[INF; 2]).ineq(&[1e300, 1e300], 1.0);
    let mut qp = DiagQp::new(2, 1);
    let mut x = [0.0; 2];
    assert_eq!(
        qp.solve(&p.view(), DiagQpStart::Cold, &mut x),
        Err(DiagQpError::NotFinite)
    );
    assert_eq!(x, [0.0; 2]);
}
