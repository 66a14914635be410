//! Pseudo-inverses of 2×N task Jacobians without forming N×N matrices.
//!
//! A 2×N matrix J is factored as J = L·Q (Gram–Schmidt on its two rows, L lower-triangular
//! 2×2, Q with orthonormal rows), then L = U·Σ·Vᵀ in closed form. So J = U·Σ·W with
//! W = Vᵀ·Q, and what a controller needs (J⁺x, and the rows of W spanning J's row space for
//! its null-space projections) costs O(N). Orthogonalising the rows directly, rather than eigen-decomposing J·Jᵀ, keeps the
//! small singular value accurate to about ε·σ_max instead of √ε·σ_max.

use nalgebra::{Matrix2, Matrix2xX, Vector2};

/// How a task inverse is regularised.
///
/// # Examples
/// ```
/// use arm8r::Damping;
/// let adaptive = Damping::Adaptive { threshold: 0.1, lambda_max: 0.05 };
/// assert_eq!(adaptive.lambda(0.5), 0.0); // well conditioned: no damping
/// assert_eq!(adaptive.lambda(0.0), 0.05); // singular: full damping
/// assert_eq!(Damping::None.lambda(0.0), 0.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Damping {
    /// The Moore–Penrose pseudo-inverse: singular values below MATLAB's `pinv` tolerance
    /// count as zero, all others are inverted exactly (the study's behaviour).
    None,
    /// Damping that rises as the smallest singular value falls below `threshold`
    /// (Nakamura & Hanafusa; Chiaverini 1997): λ² = (1 − (σ_min/threshold)²)·λ_max².
    Adaptive {
        /// σ below which damping starts.
        threshold: f64,
        /// Damping factor reached at σ_min = 0.
        lambda_max: f64,
    },
}

impl Damping {
    /// The damping factor λ to use when the smallest singular value is `sigma_min`.
    ///
    /// # Examples
    /// ```
    /// let d = arm8r::Damping::Adaptive { threshold: 0.1, lambda_max: 0.05 };
    /// assert!(d.lambda(0.05) > 0.0 && d.lambda(0.05) < d.lambda(0.01));
    /// ```
    pub fn lambda(&self, sigma_min: f64) -> f64 {
        match *self {
            Damping::None => 0.0,
            Damping::Adaptive {
                threshold,
                lambda_max,
            } => {
                if sigma_min >= threshold || threshold <= 0.0 {
                    0.0
                } else {
                    let r = sigma_min / threshold;
                    lambda_max * (1.0 - r * r).sqrt()
                }
            }
        }
    }
}

/// Closed-form SVD of a 2×2 matrix: `m = u · diag(s) · vᵀ`, `s[0] ≥ s[1] ≥ 0`.
///
/// # Examples
/// ```
/// let m = nalgebra::Matrix2::new(3.0, 1.0, -2.0, 0.5);
/// let (u, s, v) = arm8r::svd2(&m);
/// let back = u * nalgebra::Matrix2::from_diagonal(&s) * v.transpose();
/// assert!((back - m).amax() < 1e-12);
/// assert!(s[0] >= s[1] && s[1] >= 0.0);
/// ```
pub fn svd2(m: &Matrix2<f64>) -> (Matrix2<f64>, Vector2<f64>, Matrix2<f64>) {
    let e = 0.5 * (m[(0, 0)] + m[(1, 1)]);
    let f = 0.5 * (m[(0, 0)] - m[(1, 1)]);
    let g = 0.5 * (m[(1, 0)] + m[(0, 1)]);
    let h = 0.5 * (m[(1, 0)] - m[(0, 1)]);
    let q = e.hypot(h);
    let r = f.hypot(g);
    let sx = q + r;
    let sy = q - r;
    let a1 = g.atan2(f);
    let a2 = h.atan2(e);
    let theta = 0.5 * (a2 - a1);
    let phi = 0.5 * (a2 + a1);
    let rot = |x: f64| Matrix2::new(x.cos(), -x.sin(), x.sin(), x.cos());
    let mut u = rot(phi);
    // m = R(φ)·diag(sx, sy)·R(θ), so V = R(θ)ᵀ.
    let v = rot(theta).transpose();
    if sy < 0.0 {
        u[(0, 1)] = -u[(0, 1)];
        u[(1, 1)] = -u[(1, 1)];
    }
    (u, Vector2::new(sx, sy.abs()), v)
}

/// MATLAB's (and Octave's) default `pinv` tolerance for an m×n matrix whose largest
/// singular value is `sigma_max`: `max(m, n)·eps(sigma_max)`, where eps(x) is the spacing
/// of doubles at x (between ε·x/2 and ε·x). Singular values at or below it count as zero.
///
/// # Examples
/// ```
/// // eps(1) = 2⁻⁵², eps(1.5) too, eps(2) = 2⁻⁵¹.
/// assert_eq!(arm8r::pinv_tolerance(2, 8, 1.0), 8.0 * f64::EPSILON);
/// assert_eq!(arm8r::pinv_tolerance(2, 8, 1.5), 8.0 * f64::EPSILON);
/// assert_eq!(arm8r::pinv_tolerance(2, 8, 2.0), 16.0 * f64::EPSILON);
/// assert_eq!(arm8r::pinv_tolerance(2, 3, 0.0), 0.0);
/// ```
pub fn pinv_tolerance(m: usize, n: usize, sigma_max: f64) -> f64 {
    let x = sigma_max.abs();
    if !(x.is_finite() && x > 0.0) {
        return 0.0;
    }
    // The gap to the next larger double is eps(x), exactly, for every positive finite x.
    let spacing = f64::from_bits(x.to_bits() + 1) - x;
    (m.max(n) as f64) * spacing
}

/// The singular value decomposition of a 2×N matrix, held in reusable buffers.
///
/// # Examples
/// ```
/// use arm8r::RowSvd;
/// // Rows (3, 0, 0) and (0, 0, 2): singular values 3 and 2.
/// let j = nalgebra::Matrix2xX::from_row_slice(&[3.0, 0.0, 0.0, 0.0, 0.0, 2.0]);
/// let mut svd = RowSvd::new(3);
/// svd.factor(&j);
/// let mut x = [0.0; 3];
/// svd.solve(&nalgebra::Vector2::new(3.0, 2.0), 0.0, &mut x); // J⁺·(3, 2)
/// assert!((x[0] - 1.0).abs() < 1e-12 && x[1].abs() < 1e-12 && (x[2] - 1.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct RowSvd {
    u: Matrix2<f64>,
    s: Vector2<f64>,
    /// Right singular vectors as rows (2×N).
    w: Matrix2xX<f64>,
    tol: f64,
}

impl RowSvd {
    /// Buffers for 2×`n` matrices.
    ///
    /// # Examples
    /// ```
    /// let svd = arm8r::RowSvd::new(8);
    /// assert_eq!(svd.rank(), 0); // nothing factored yet
    /// ```
    pub fn new(n: usize) -> Self {
        Self {
            u: Matrix2::identity(),
            s: Vector2::zeros(),
            w: Matrix2xX::zeros(n),
            tol: 0.0,
        }
    }

    /// Decomposes `j` (2×N, N as given to [`RowSvd::new`]). Allocates nothing.
    ///
    /// # Examples
    /// ```
    /// use arm8r::RowSvd;
    /// // Rows (3, 0, 0) and (0, 0, 2): singular values 3 and 2.
    /// let j = nalgebra::Matrix2xX::from_row_slice(&[3.0, 0.0, 0.0, 0.0, 0.0, 2.0]);
    /// let mut svd = RowSvd::new(3);
    /// svd.factor(&j);
    /// assert_eq!(svd.rank(), 2);
    /// ```
    pub fn factor(&mut self, j: &Matrix2xX<f64>) {
        let n = j.ncols();
        debug_assert_eq!(n, self.w.ncols());
        // Gram–Schmidt on the rows, with one re-orthogonalisation pass for accuracy.
        // Both rows' squared norms in one pass (each sum from −0.0, as `Sum` starts).
        let (mut a2, mut b2) = (-0.0f64, -0.0f64);
        for c in columns(j) {
            a2 += c[0] * c[0];
            b2 += c[1] * c[1];
        }
        let mut l = Matrix2::zeros();
        // q rows live in self.w until V is known.
        if a2 == 0.0 && b2 == 0.0 {
            self.u = Matrix2::identity();
            self.s = Vector2::zeros();
            self.w.fill(0.0);
            self.tol = 0.0;
            return;
        }
        // Put the longer row first so the first normalisation is well conditioned.
        let (first, second) = if a2 >= b2 { (0, 1) } else { (1, 0) };
        let r11 = a2.max(b2).sqrt();
        for (w, c) in columns_mut(&mut self.w).zip(columns(j)) {
            w[0] = c[first] / r11;
            w[1] = c[second];
        }
        let mut r21 = 0.0;
        for _ in 0..2 {
            let d: f64 = columns(&self.w).map(|w| w[0] * w[1]).sum();
            r21 += d;
            for w in columns_mut(&mut self.w) {
                w[1] -= d * w[0];
            }
        }
        let r22 = columns(&self.w).map(|w| w[1].powi(2)).sum::<f64>().sqrt();
        // Whether the residual is a direction or rounding is the rank decision below, made
        // on σ₂ as MATLAB's pinv makes it; only an exactly parallel pair has no q2 at all.
        if r22 > 0.0 {
            for w in columns_mut(&mut self.w) {
                w[1] /= r22;
            }
        }
        // Rows of J in the original order: row `first` = r11·q1, row `second` = r21·q1 + r22·q2.
        l[(first, 0)] = r11;
        l[(second, 0)] = r21;
        l[(second, 1)] = r22;
        let (u, s, v) = svd2(&l);
        // W = Vᵀ·Q.
        let vt = v.transpose();
        for w in columns_mut(&mut self.w) {
            let (q0, q1) = (w[0], w[1]);
            w[0] = vt[(0, 0)] * q0 + vt[(0, 1)] * q1;
            w[1] = vt[(1, 0)] * q0 + vt[(1, 1)] * q1;
        }
        self.u = u;
        // σ₂ from det L = σ₁σ₂ (L is triangular, so det L = r11·r22 to one rounding): the
        // closed form's q − r cancels and is only good to about ε·σ₁, while the rank
        // decision needs σ₂ itself near that size.
        let s1 = if s[0] > 0.0 { r11 * r22 / s[0] } else { 0.0 };
        self.s = Vector2::new(s[0], s1.min(s[0]));
        self.tol = pinv_tolerance(2, n, s[0]);
    }

    /// Makes this the decomposition `other` holds (same N), allocating nothing: what
    /// [`RowSvd::factor`] of the same matrix would compute, without computing it.
    pub fn copy_from(&mut self, other: &RowSvd) {
        self.u = other.u;
        self.s = other.s;
        self.w.copy_from(&other.w);
        self.tol = other.tol;
    }

    /// The singular values, largest first.
    ///
    /// # Examples
    /// ```
    /// use arm8r::RowSvd;
    /// // Rows (3, 0, 0) and (0, 0, 2): singular values 3 and 2.
    /// let j = nalgebra::Matrix2xX::from_row_slice(&[3.0, 0.0, 0.0, 0.0, 0.0, 2.0]);
    /// let mut svd = RowSvd::new(3);
    /// svd.factor(&j);
    /// let s = svd.singular_values();
    /// assert!((s[0] - 3.0).abs() < 1e-12 && (s[1] - 2.0).abs() < 1e-12);
    /// ```
    pub fn singular_values(&self) -> Vector2<f64> {
        self.s
    }

    /// The smallest singular value.
    ///
    /// # Examples
    /// ```
    /// use arm8r::RowSvd;
    /// // Rows (3, 0, 0) and (0, 0, 2): singular values 3 and 2.
    /// let j = nalgebra::Matrix2xX::from_row_slice(&[3.0, 0.0, 0.0, 0.0, 0.0, 2.0]);
    /// let mut svd = RowSvd::new(3);
    /// svd.factor(&j);
    /// assert!((svd.sigma_min() - 2.0).abs() < 1e-12);
    /// ```
    pub fn sigma_min(&self) -> f64 {
        self.s[1]
    }

    /// Gain applied to singular direction k: 1/σ (pseudo-inverse) or σ/(σ²+λ²) (damped).
    fn gain(&self, k: usize, lambda: f64) -> f64 {
        let s = self.s[k];
        if s <= self.tol {
            0.0
        } else if lambda == 0.0 {
            1.0 / s
        } else {
            s / (s * s + lambda * lambda)
        }
    }

    /// Whether singular direction k counts as non-zero (part of the row space).
    fn in_rank(&self, k: usize) -> bool {
        self.s[k] > self.tol
    }

    /// `out = J⁺·x` (or the damped inverse with factor `lambda`).
    ///
    /// # Examples
    /// ```
    /// use arm8r::RowSvd;
    /// // Rows (3, 0, 0) and (0, 0, 2): singular values 3 and 2.
    /// let j = nalgebra::Matrix2xX::from_row_slice(&[3.0, 0.0, 0.0, 0.0, 0.0, 2.0]);
    /// let mut svd = RowSvd::new(3);
    /// svd.factor(&j);
    /// let mut x = [0.0; 3];
    /// svd.solve(&nalgebra::Vector2::new(3.0, 0.0), 0.0, &mut x);
    /// assert!((x[0] - 1.0).abs() < 1e-12);
    /// svd.solve(&nalgebra::Vector2::new(3.0, 0.0), 3.0, &mut x); // damped: σ/(σ² + λ²)
    /// assert!((x[0] - 0.5).abs() < 1e-12);
    /// ```
    pub fn solve(&self, x: &Vector2<f64>, lambda: f64, out: &mut [f64]) {
        let c0 = self.gain(0, lambda) * self.u.column(0).dot(x);
        let c1 = self.gain(1, lambda) * self.u.column(1).dot(x);
        for (o, w) in out.iter_mut().zip(columns(&self.w)) {
            *o = c0 * w[0] + c1 * w[1];
        }
    }

    /// Number of singular values above the pseudo-inverse tolerance (0, 1 or 2).
    ///
    /// # Examples
    /// ```
    /// use arm8r::RowSvd;
    /// let parallel = nalgebra::Matrix2xX::from_row_slice(&[1.0, 2.0, 2.0, 4.0]);
    /// let mut svd = RowSvd::new(2);
    /// svd.factor(&parallel);
    /// assert_eq!(svd.rank(), 1);
    /// ```
    pub fn rank(&self) -> usize {
        (0..2).filter(|&k| self.in_rank(k)).count()
    }

    /// Writes the k-th right singular vector (a unit row-space direction of J) into `out`.
    ///
    /// # Examples
    /// ```
    /// use arm8r::RowSvd;
    /// // Rows (3, 0, 0) and (0, 0, 2): singular values 3 and 2.
    /// let j = nalgebra::Matrix2xX::from_row_slice(&[3.0, 0.0, 0.0, 0.0, 0.0, 2.0]);
    /// let mut svd = RowSvd::new(3);
    /// svd.factor(&j);
    /// let mut w = [0.0; 3];
    /// svd.right_singular_vector(0, &mut w); // the direction of the larger singular value
    /// assert!((w[0].abs() - 1.0).abs() < 1e-12 && w[2].abs() < 1e-12);
    /// ```
    pub fn right_singular_vector(&self, k: usize, out: &mut [f64]) {
        for (o, w) in out.iter_mut().zip(columns(&self.w)) {
            *o = w[k];
        }
    }
}

/// The columns of a 2×N matrix, each `[row 0, row 1]`: nalgebra stores it column by
/// column, so this walks its storage once without an index check per entry (the loops
/// here and in the task stack run over N for every factorisation).
pub(crate) fn columns(m: &Matrix2xX<f64>) -> std::slice::ChunksExact<'_, f64> {
    m.as_slice().chunks_exact(2)
}

/// [`columns`], writable.
pub(crate) fn columns_mut(m: &mut Matrix2xX<f64>) -> std::slice::ChunksExactMut<'_, f64> {
    m.as_mut_slice().chunks_exact_mut(2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};
    use proptest::prelude::*;

    fn mat(n: usize, vals: &[f64]) -> Matrix2xX<f64> {
        Matrix2xX::from_fn(n, |r, c| vals[r * n + c])
    }

    fn dense_pinv(j: &Matrix2xX<f64>) -> DMatrix<f64> {
        let d = DMatrix::from_fn(2, j.ncols(), |r, c| j[(r, c)]);
        d.pseudo_inverse(1e-12).unwrap()
    }

    #[test]
    fn float_sums_start_at_negative_zero() {
        // The one-pass loops here and in the task stack start each sum at −0.0 so that
        // they are the `.sum()`s they replaced to the bit (the sign of a zero sum shows).
        let empty: f64 = std::iter::empty::<f64>().sum();
        assert!(empty == 0.0 && empty.is_sign_negative());
    }

    proptest! {
        #[test]
        fn svd2_reconstructs(a in -5.0f64..5.0, b in -5.0f64..5.0, c in -5.0f64..5.0, d in -5.0f64..5.0) {
            let m = Matrix2::new(a, b, c, d);
            let (u, s, v) = svd2(&m);
            prop_assert!((u * Matrix2::from_diagonal(&s) * v.transpose() - m).amax() < 1e-10);
            prop_assert!((u.transpose() * u - Matrix2::identity()).amax() < 1e-12);
            prop_assert!((v.transpose() * v - Matrix2::identity()).amax() < 1e-12);
            prop_assert!(s[0] >= s[1] && s[1] >= 0.0);
        }

        #[test]
        fn pseudo_inverse_matches_dense_svd(n in 2usize..12, vals in prop::collection::vec(-3.0f64..3.0, 24), x in -2.0f64..2.0, y in -2.0f64..2.0) {
            let j = mat(n, &vals);
            let mut svd = RowSvd::new(n);
            svd.factor(&j);
            let s = svd.singular_values();
            // Both sides are accurate to about ε·κ relative; near rank deficiency the two
            // rank decisions may differ, which the rank-one test covers exactly.
            let kappa = s[0] / s[1];
            prop_assume!(kappa < 1e8);
            let mut out = vec![0.0; n];
            let rhs = Vector2::new(x, y);
            svd.solve(&rhs, 0.0, &mut out);
            let want = dense_pinv(&j) * DVector::from_column_slice(&[x, y]);
            let err = (DVector::from_column_slice(&out) - &want).norm();
            prop_assert!(err <= 1e-12 * kappa * (1.0 + want.norm()), "err {err}, κ {kappa}");
        }

        #[test]
        fn null_space_projection_is_invisible_to_the_task(n in 2usize..12, vals in prop::collection::vec(-3.0f64..3.0, 24), z in prop::collection::vec(-3.0f64..3.0, 12)) {
            // J·(I − Σ w_k w_kᵀ)·z ≈ 0 over the in-rank right singular vectors w_k.
            let j = mat(n, &vals);
            let mut svd = RowSvd::new(n);
            svd.factor(&j);
            let mut zz = DVector::from_column_slice(&z[..n]);
            let mut w = vec![0.0; n];
            for k in 0..svd.rank() {
                svd.right_singular_vector(k, &mut w);
                let w = DVector::from_column_slice(&w);
                zz -= &w * w.dot(&zz);
            }
            let jz = &j * zz;
            prop_assert!(jz.amax() < 1e-9);
        }

        #[test]
        fn rank_one_rows_are_handled(n in 2usize..10, row in prop::collection::vec(-3.0f64..3.0, 10), k in -2.0f64..2.0) {
            // Second row a multiple of the first: rank 1, whose pseudo-inverse is exactly
            // Jᵀ/‖J‖²_F (a dense SVD of a wide matrix is not a reliable reference here).
            let mut vals = row[..n].to_vec();
            vals.extend(row[..n].iter().map(|v| k * v));
            let j = mat(n, &vals);
            let mut svd = RowSvd::new(n);
            svd.factor(&j);
            prop_assert_eq!(svd.rank(), 1);
            let mut out = vec![0.0; n];
            let x = Vector2::new(1.0, -0.5);
            svd.solve(&x, 0.0, &mut out);
            let want = j.transpose() * x / j.norm_squared();
            for i in 0..n { prop_assert!((out[i] - want[i]).abs() < 1e-12 * (1.0 + want.amax()), "{i}: {} vs {}", out[i], want[i]); }
        }

        #[test]
        fn damped_inverse_is_bounded(n in 2usize..10, vals in prop::collection::vec(-3.0f64..3.0, 20), lambda in 0.01f64..1.0) {
            // ‖J#λ x‖ ≤ ‖x‖ / (2λ), since σ/(σ²+λ²) ≤ 1/(2λ).
            let j = mat(n, &vals);
            let mut svd = RowSvd::new(n);
            svd.factor(&j);
            let mut out = vec![0.0; n];
            let x = Vector2::new(0.3, -0.7);
            svd.solve(&x, lambda, &mut out);
            let norm = out.iter().map(|v| v * v).sum::<f64>().sqrt();
            prop_assert!(norm <= x.norm() / (2.0 * lambda) + 1e-12);
        }
    }

    #[test]
    fn right_singular_vectors_give_the_dense_null_space_projector() {
        // I − Σ w_k w_kᵀ over the in-rank directions is I − J⁺J.
        let j1 = mat(4, &[1.0, 2.0, 0.5, -1.0, 0.0, 1.0, 3.0, 2.0]);
        let mut svd = RowSvd::new(4);
        svd.factor(&j1);
        assert_eq!(svd.rank(), 2);
        let d1 = DMatrix::from_fn(2, 4, |r, c| j1[(r, c)]);
        let want = DMatrix::identity(4, 4) - dense_pinv(&j1) * &d1;
        let mut p = DMatrix::identity(4, 4);
        let mut w = vec![0.0; 4];
        for k in 0..svd.rank() {
            svd.right_singular_vector(k, &mut w);
            let w = DVector::from_column_slice(&w);
            p -= &w * w.transpose();
        }
        assert!((p - want).amax() < 1e-10);
    }

    #[test]
    fn zero_matrix_has_zero_inverse() {
        let mut svd = RowSvd::new(3);
        svd.factor(&Matrix2xX::zeros(3));
        let mut out = vec![1.0; 3];
        svd.solve(&Vector2::new(1.0, 1.0), 0.0, &mut out);
        assert_eq!(out, vec![0.0; 3]);
        assert_eq!(svd.sigma_min(), 0.0);
    }

    #[test]
    fn adaptive_damping_rises_as_sigma_falls() {
        let d = Damping::Adaptive {
            threshold: 0.1,
            lambda_max: 0.05,
        };
        assert_eq!(d.lambda(0.2), 0.0);
        assert!(d.lambda(0.05) > 0.0 && d.lambda(0.05) < d.lambda(0.01));
        assert!((d.lambda(0.0) - 0.05).abs() < 1e-15);
    }
}
