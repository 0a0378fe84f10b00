//! Small dense real solves: the normal equations of the laws' least-squares fits (a handful of
//! unknowns), solved in place on fixed-size rows without allocation.

/// Solves the `n x n` system `a x = b` in place by Gaussian elimination with partial pivoting:
/// `a` holds at least `n` rows of width `W >= n`, `b` at least `n` entries, and on success `b[..n]`
/// is `x`. False, with `a` and `b` left part-reduced, when a pivot is not finite or its magnitude
/// is at most `min_pivot` (the caller's singularity floor, on its own scaling).
#[allow(clippy::needless_range_loop)]
pub fn solve_in_place<const W: usize>(a: &mut [[f64; W]], b: &mut [f64], n: usize, min_pivot: f64) -> bool {
    for col in 0..n {
        let piv = (col..n).max_by(|x, y| a[*x][col].abs().total_cmp(&a[*y][col].abs())).unwrap_or(col);
        let p = a[piv][col].abs();
        if p <= min_pivot || !p.is_finite() {
            return false;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for row in col + 1..n {
            let f = a[row][col] / a[col][col];
            for k in col..n {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    for col in (0..n).rev() {
        let mut s = b[col];
        for k in col + 1..n {
            s -= a[col][k] * b[k];
        }
        b[col] = s / a[col][col];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_system_that_needs_a_row_swap() {
        // The first pivot is zero: without the swap the elimination divides by it.
        let mut a = [[0.0, 2.0, 1.0], [1.0, 1.0, 0.0], [2.0, 0.0, 3.0]];
        let x = [1.0, -2.0, 0.5];
        let mut b: Vec<f64> = a.iter().map(|r| r.iter().zip(&x).map(|(a, x)| a * x).sum()).collect();
        assert!(solve_in_place(&mut a, &mut b, 3, 0.0));
        for (got, want) in b.iter().zip(&x) {
            assert!((got - want).abs() < 1e-12, "{b:?}");
        }
    }

    #[test]
    fn refuses_a_singular_or_non_finite_system_and_solves_only_the_leading_block() {
        let mut a = [[1.0, 2.0], [2.0, 4.0]];
        assert!(!solve_in_place(&mut a, &mut [1.0, 2.0], 2, 0.0));
        let mut a = [[1.0, 0.0], [0.0, f64::NAN]];
        assert!(!solve_in_place(&mut a, &mut [1.0, 2.0], 2, 0.0));
        // A pivot at the floor is refused.
        let mut a = [[1e-15, 0.0], [0.0, 1.0]];
        assert!(!solve_in_place(&mut a, &mut [1.0, 2.0], 2, 1e-14));
        // Rows wider than n and entries past n are left out of the solve.
        let mut a = [[4.0, 9.0, 9.0], [9.0, 9.0, 9.0]];
        let mut b = [2.0, 7.0];
        assert!(solve_in_place(&mut a[..1], &mut b, 1, 0.0));
        assert_eq!(b, [0.5, 7.0]);
    }
}
