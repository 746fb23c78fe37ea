//! The continuous algebraic Riccati equation, solved here because no solid crate does:
//! `A^T P + P A - P B R^-1 B^T P + Q = 0`, for the stabilising symmetric P.
//!
//! Method: the matrix sign function of the Hamiltonian `H = [A, -G; -Q, -A^T]`, `G = B R^-1 B^T`,
//! by Newton's iteration `Z <- (Z / c + c Z^-1) / 2` with determinant scaling `c = |det Z|^(1/2n)`
//! (Byers, "Solving the algebraic Riccati equation with the matrix sign function", Linear Algebra
//! Appl. 85, 1987). With `W = sign(H)` partitioned in n x n blocks, P solves the overdetermined
//! `[W12; W22 + I] P = -[W11 + I; W21]` (least squares). Then one Newton-Kleinman step polishes
//! it: with `K = R^-1 B^T P` and `A_c = A - B K`, P is replaced by the solution of the Lyapunov
//! equation `A_c^T P + P A_c + Q + K^T R K = 0` (Kleinman, IEEE TAC 13, 1968).

use nalgebra::DMatrix;

/// Why the Riccati equation has no usable solution here.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CareError {
    /// Matrix sizes do not fit together.
    #[error("matrix sizes do not fit: {0}")]
    Dimensions(String),
    /// R is not symmetric positive definite.
    #[error("R must be symmetric positive definite")]
    RNotPositiveDefinite,
    /// The Hamiltonian has eigenvalues on the imaginary axis, or the sign iteration met a
    /// singular matrix: (A, B) not stabilisable or (Q, A) not detectable.
    #[error("no stabilising solution: (A, B) is not stabilisable or (Q, A) not detectable ({0})")]
    NotStabilisable(String),
    /// The sign iteration did not converge.
    #[error("the matrix sign iteration did not converge in {iterations} iterations")]
    NoConvergence {
        /// Iterations done.
        iterations: usize,
    },
    /// The result fails its own checks (residual too large, or the closed loop not stable).
    #[error("the solution fails its check: {0}")]
    CheckFailed(String),
}

/// The stabilising solution and what it gives.
#[derive(Debug, Clone)]
pub struct CareSolution {
    /// P, symmetric positive semi-definite.
    pub p: DMatrix<f64>,
    /// The optimal gain K = R^-1 B^T P (u = -K x).
    pub k: DMatrix<f64>,
    /// Frobenius norm of the Riccati residual at P.
    pub residual: f64,
    /// Largest real part of the closed-loop eigenvalues (negative: stable).
    pub max_closed_loop_real: f64,
}

/// Iteration cap for the sign function (it converges quadratically, typically in < 20).
const MAX_ITERATIONS: usize = 100;

fn residual(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, p: &DMatrix<f64>) -> f64 {
    (a.transpose() * p + p * a - p * g * p + q).norm()
}

/// Solves `X M + M^T X = -C` for X... written as the Lyapunov equation `M^T X + X M + C = 0` by
/// vectorisation: `(I ⊗ M^T + M^T ⊗ I) vec(X) = -vec(C)`, an n^2 linear system. Fine for the
/// small systems of a controller design (n = 15 gives 225 unknowns).
pub fn solve_lyapunov(m: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = m.nrows();
    let mt = m.transpose();
    let mut big = DMatrix::<f64>::zeros(n * n, n * n);
    // vec is column-major: X[(i, j)] is entry j * n + i.
    for j in 0..n {
        for i in 0..n {
            let row = j * n + i;
            // (M^T X)[(i, j)] = sum_k M^T[(i, k)] X[(k, j)]
            for k in 0..n {
                big[(row, j * n + k)] += mt[(i, k)];
            }
            // (X M)[(i, j)] = sum_k X[(i, k)] M[(k, j)]
            for k in 0..n {
                big[(row, k * n + i)] += m[(k, j)];
            }
        }
    }
    let rhs = DMatrix::from_iterator(n * n, 1, c.iter().map(|v| -v));
    let solution = big.lu().solve(&rhs)?;
    let x = DMatrix::from_iterator(n, n, solution.iter().copied());
    Some((&x + x.transpose()) * 0.5)
}

/// Solves the CARE for `a` (n x n), `b` (n x m), `q` (n x n, symmetric), `r` (m x m, symmetric
/// positive definite).
pub fn solve_care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<CareSolution, CareError> {
    let n = a.nrows();
    let dims = |what: &str| Err(CareError::Dimensions(what.to_owned()));
    if a.ncols() != n || q.shape() != (n, n) {
        return dims("A and Q must be n x n");
    }
    if b.nrows() != n || r.shape() != (b.ncols(), b.ncols()) {
        return dims("B must be n x m and R m x m");
    }
    let r_chol = r
        .clone()
        .cholesky()
        .ok_or(CareError::RNotPositiveDefinite)?;
    let r_inv_bt = r_chol.solve(&b.transpose());
    let g = b * &r_inv_bt;

    // The Hamiltonian.
    let mut z = DMatrix::<f64>::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-&g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));

    let singular = || CareError::NotStabilisable("a singular matrix in the sign iteration".into());
    let mut converged = false;
    for _ in 0..MAX_ITERATIONS {
        let lu = z.clone().lu();
        // |det Z|^(1/2n) from the LU factors' logarithms, which cannot overflow.
        let log_det: f64 = lu.u().diagonal().iter().map(|d| d.abs().ln()).sum();
        if !log_det.is_finite() {
            return Err(singular());
        }
        let c = (log_det / (2 * n) as f64).exp();
        let inverse = lu.try_inverse().ok_or_else(singular)?;
        let next = (&z / c + inverse * c) * 0.5;
        let change = (&next - &z).norm();
        let size = next.norm();
        z = next;
        if !size.is_finite() {
            return Err(singular());
        }
        if change <= 1e-13 * size {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(CareError::NoConvergence {
            iterations: MAX_ITERATIONS,
        });
    }

    let identity = DMatrix::<f64>::identity(n, n);
    let w11 = z.view((0, 0), (n, n));
    let w12 = z.view((0, n), (n, n));
    let w21 = z.view((n, 0), (n, n));
    let w22 = z.view((n, n), (n, n));
    let mut lhs = DMatrix::<f64>::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&w12);
    lhs.view_mut((n, 0), (n, n)).copy_from(&(w22 + &identity));
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(w11 + &identity)));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-w21));
    let p = lhs
        .svd(true, true)
        .solve(&rhs, 1e-14)
        .map_err(|e| CareError::NotStabilisable(e.to_owned()))?;
    let mut p = (&p + p.transpose()) * 0.5;

    // One Newton-Kleinman step.
    let k = &r_inv_bt * &p;
    let closed = a - b * &k;
    let c = q + k.transpose() * r * &k;
    if let Some(polished) = solve_lyapunov(&closed, &c)
        && residual(a, &g, q, &polished) <= residual(a, &g, q, &p)
    {
        p = polished;
    }

    let k = &r_inv_bt * &p;
    let closed = a - b * &k;
    let max_closed_loop_real = closed
        .complex_eigenvalues()
        .iter()
        .map(|e| e.re)
        .fold(f64::NEG_INFINITY, f64::max);
    let residual = residual(a, &g, q, &p);
    let scale = q.norm() + (a.transpose() * &p).norm();
    // Written so that a NaN residual fails too.
    if residual.is_nan() || residual > 1e-8 * scale.max(1.0) {
        return Err(CareError::CheckFailed(format!("residual {residual:e}")));
    }
    if max_closed_loop_real.is_nan() || max_closed_loop_real >= 0.0 {
        return Err(CareError::CheckFailed(format!(
            "closed loop not stable (eigenvalue real part {max_closed_loop_real})"
        )));
    }
    Ok(CareSolution {
        p,
        k,
        residual,
        max_closed_loop_real,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_riccati_has_its_closed_form() {
        // a p + p a - p^2 b^2 / r + q = 0  =>  p = r (a + sqrt(a^2 + b^2 q / r)) / b^2.
        let (a, b, q, r) = (1.5, 2.0, 3.0, 0.5);
        let s = solve_care(
            &DMatrix::from_element(1, 1, a),
            &DMatrix::from_element(1, 1, b),
            &DMatrix::from_element(1, 1, q),
            &DMatrix::from_element(1, 1, r),
        )
        .unwrap();
        let expected = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
        assert!((s.p[(0, 0)] - expected).abs() < 1e-12 * expected);
        assert!((s.k[(0, 0)] - b * expected / r).abs() < 1e-10);
    }

    #[test]
    fn lyapunov_solution_satisfies_its_equation() {
        let m = DMatrix::from_row_slice(3, 3, &[-1.0, 2.0, 0.0, 0.0, -3.0, 1.0, 0.5, 0.0, -2.0]);
        let c = DMatrix::from_row_slice(3, 3, &[2.0, 0.5, 0.0, 0.5, 1.0, 0.2, 0.0, 0.2, 3.0]);
        let x = solve_lyapunov(&m, &c).unwrap();
        let residual = m.transpose() * &x + &x * &m + &c;
        assert!(residual.norm() < 1e-12, "{residual}");
    }

    #[test]
    fn an_uncontrollable_unstable_mode_is_an_error() {
        // x1' = x1 (unstable, no input), x2' = u.
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = DMatrix::identity(1, 1);
        assert!(solve_care(&a, &b, &q, &r).is_err());
    }

    #[test]
    fn bad_r_and_bad_sizes_are_errors() {
        let a = DMatrix::identity(2, 2);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = DMatrix::from_element(1, 1, -1.0);
        assert_eq!(
            solve_care(&a, &b, &q, &r).unwrap_err(),
            CareError::RNotPositiveDefinite
        );
        let r = DMatrix::identity(2, 2);
        assert!(matches!(
            solve_care(&a, &b, &q, &r).unwrap_err(),
            CareError::Dimensions(_)
        ));
    }
}
