//! A stack of prioritised 2-D tasks (the recursive form of Maciejewski & Klein's scheme),
//! factored once and solved for as many sets of task targets as the caller needs.
//!
//! Saturation in the null space solves the same hierarchy (same Jacobians, same saturated
//! joints) for two sets of targets per candidate set of saturated joints, the tasks' own
//! and zero; the projections, SVDs and null-space basis depend only on the Jacobians and
//! the saturated joints, so [`TaskStack::factor`] computes them once and
//! [`TaskStack::solve`] applies them to a set of targets. Each floating-point operation is
//! the one the former single-pass `push` made, in the same order, so every q̇ is the same
//! to the bit.

use nalgebra::{Matrix2xX, Vector2};

use crate::geometry::MAX_OBSTACLES;
use crate::linalg::{columns, columns_mut, Damping, RowSvd};

/// One factored task: the SVD of its Jacobian projected into the null space of the tasks
/// above, the damping its σ_min calls for, and how many basis rows were above it.
#[derive(Debug, Clone)]
struct Level {
    svd: RowSvd,
    lambda: f64,
    rank_before: usize,
    /// False when the tasks above left no freedom: nothing is inverted and the level
    /// leaves q̇ as it is.
    free: bool,
}

/// A stack of prioritised 2-D tasks: each is solved in the null space of all the tasks
/// factored before it.
#[derive(Debug, Clone)]
pub(super) struct TaskStack {
    /// Orthonormal basis of the row spaces of the tasks so far (row-major, `rank` rows of
    /// N): projecting against it is the product of the null-space projectors above, with
    /// no N×N matrix formed.
    basis: Vec<f64>,
    pub(super) rank: usize,
    /// The last task's Jacobian as factored (projected into the null space above).
    pub(super) projected: Matrix2xX<f64>,
    levels: Vec<Level>,
    /// Levels factored since the last reset.
    count: usize,
    /// The rank of the last SVD this stack computed (see [`TaskStack::factor`]).
    last_rank: usize,
    delta: Vec<f64>,
}

impl TaskStack {
    /// A stack for `n` joints with room for the goal and [`MAX_OBSTACLES`] avoidance tasks
    /// (more levels are added, allocating, only past that).
    pub(super) fn new(n: usize) -> Self {
        let level = Level {
            svd: RowSvd::new(n),
            lambda: 0.0,
            rank_before: 0,
            free: false,
        };
        Self {
            basis: vec![0.0; n * n],
            rank: 0,
            projected: Matrix2xX::zeros(n),
            levels: vec![level; 1 + MAX_OBSTACLES],
            count: 0,
            last_rank: 0,
            delta: vec![0.0; n],
        }
    }

    /// Empties the stack, then puts each saturated joint's unit vector at its top: every
    /// task factored after is solved in their null space, so it leaves those joints' q̇ as
    /// they are (at their bound) and counts their motion in its residual ẋ − J·q̇.
    pub(super) fn reset(&mut self, saturated: &[bool]) {
        let n = saturated.len();
        self.rank = 0;
        self.count = 0;
        for (i, _) in saturated.iter().enumerate().filter(|(_, s)| **s) {
            let row = &mut self.basis[self.rank * n..(self.rank + 1) * n];
            row.iter_mut().for_each(|x| *x = 0.0);
            row[i] = 1.0;
            self.rank += 1;
        }
    }

    /// Factors the next task, Jacobian `j`: [J·P] with P the null-space projector of the
    /// tasks above, whose row space then joins the stack. `known` is `j`'s own SVD if the
    /// caller has it; it is used (instead of factoring again) only where nothing is above,
    /// where J·P = J. Returns σ_min of J·P, or +∞ when the tasks above leave no freedom
    /// (nothing is inverted, so nothing can be near singular), and the rank of J·P; with
    /// no freedom that is the rank of the last SVD this stack computed, as the single-pass
    /// solver reported it.
    pub(super) fn factor(
        &mut self,
        j: &Matrix2xX<f64>,
        known: Option<&RowSvd>,
        damping: Damping,
    ) -> (f64, usize) {
        let n = j.ncols();
        if self.count == self.levels.len() {
            // Only past MAX_OBSTACLES tasks.
            self.levels.push(self.levels[0].clone());
        }
        let level = &mut self.levels[self.count];
        self.count += 1;
        if self.rank >= n {
            level.free = false;
            return (f64::INFINITY, self.last_rank);
        }
        level.free = true;
        level.rank_before = self.rank;
        self.projected.copy_from(j);
        match known {
            Some(svd) if self.rank == 0 => level.svd.copy_from(svd),
            _ => {
                for b in self.basis[..self.rank * n].chunks_exact(n) {
                    // Both rows in one pass each way: a row's coefficient does not depend
                    // on the other row, and each sum runs over the columns in order from
                    // −0.0, where `Sum` starts, so these are the per-row `.sum()`s to the bit.
                    let (mut d0, mut d1) = (-0.0, -0.0);
                    for (p, bc) in columns(&self.projected).zip(b) {
                        d0 += p[0] * bc;
                        d1 += p[1] * bc;
                    }
                    for (p, bc) in columns_mut(&mut self.projected).zip(b) {
                        p[0] -= d0 * bc;
                        p[1] -= d1 * bc;
                    }
                }
                level.svd.factor(&self.projected);
            }
        }
        let sigma = level.svd.sigma_min();
        level.lambda = damping.lambda(sigma);
        let svd = &level.svd;
        self.last_rank = svd.rank();
        for k in 0..svd.rank() {
            if self.rank >= n {
                break;
            }
            let (done, rest) = self.basis.split_at_mut(self.rank * n);
            let row = &mut rest[..n];
            svd.right_singular_vector(k, row);
            for b in done.chunks_exact(n) {
                let d: f64 = row.iter().zip(b).map(|(x, y)| x * y).sum();
                row.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
            }
            let norm = row.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm > 1e-9 {
                row.iter_mut().for_each(|x| *x /= norm);
                self.rank += 1;
            }
        }
        (sigma, self.last_rank)
    }

    /// For factored level `k`, Jacobian `j` (the one factored): `q̇ += gain · [J·P]^# (ẋ −
    /// J·q̇)`. Solving every level in order from the top is the task hierarchy's q̇.
    pub(super) fn solve(
        &mut self,
        k: usize,
        j: &Matrix2xX<f64>,
        xdot: &Vector2<f64>,
        gain: f64,
        qdot: &mut [f64],
    ) {
        debug_assert!(k < self.count);
        let level = &self.levels[k];
        if !level.free {
            return;
        }
        let n = qdot.len();
        // J·q̇, both rows in one pass (each sum from −0.0, as `Sum` starts).
        let mut jq = Vector2::new(-0.0, -0.0);
        for (jc, v) in columns(j).zip(&*qdot) {
            jq.x += jc[0] * v;
            jq.y += jc[1] * v;
        }
        level.svd.solve(&(xdot - jq), level.lambda, &mut self.delta);
        // In exact arithmetic the increment is already in the null space above; projecting
        // it once more keeps it there when a nearly singular J·P amplifies rounding.
        for b in self.basis[..level.rank_before * n].chunks_exact(n) {
            let d: f64 = self.delta.iter().zip(b).map(|(x, y)| x * y).sum();
            self.delta.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
        }
        qdot.iter_mut()
            .zip(&self.delta)
            .for_each(|(q, d)| *q += gain * d);
    }

    /// The orthonormal basis of every factored task's row space (and the saturated
    /// joints'), one row of N per direction.
    pub(super) fn basis_rows(&self, n: usize) -> std::slice::ChunksExact<'_, f64> {
        self.basis[..self.rank * n].chunks_exact(n)
    }

    /// The SVD level `k` factored.
    #[cfg(test)]
    pub(super) fn svd(&self, k: usize) -> &RowSvd {
        &self.levels[k].svd
    }

    /// Factors the next task and solves it at once (the tests' single pass).
    #[cfg(test)]
    pub(super) fn push(
        &mut self,
        j: &Matrix2xX<f64>,
        xdot: &Vector2<f64>,
        gain: f64,
        damping: Damping,
        qdot: &mut [f64],
    ) -> f64 {
        let (sigma, _) = self.factor(j, None, damping);
        self.solve(self.count - 1, j, xdot, gain, qdot);
        sigma
    }
}
