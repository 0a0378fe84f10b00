//! Small dense complex linear algebra for the per-line work (2x2 .. 16x16): matrix-vector
//! products and Gauss-Jordan inversion on caller-provided storage, no allocation.

use num_complex::Complex64;

/// `y = A x` for row-major `A` (rows x cols).
#[inline]
pub fn mat_vec(a: &[Complex64], rows: usize, cols: usize, x: &[Complex64], y: &mut [Complex64]) {
    for (r, yr) in y.iter_mut().enumerate().take(rows) {
        let row = &a[r * cols..(r + 1) * cols];
        *yr = row.iter().zip(x).map(|(a, b)| a * b).sum();
    }
}

/// Inverts the row-major `n x n` matrix `a` in place (partial pivoting); `work` needs `n*n`
/// entries. Returns false when the matrix is numerically singular.
pub fn invert(a: &mut [Complex64], n: usize, work: &mut [Complex64]) -> bool {
    let inv = &mut work[..n * n];
    inv.iter_mut().for_each(|x| *x = Complex64::new(0.0, 0.0));
    for i in 0..n {
        inv[i * n + i] = Complex64::new(1.0, 0.0);
    }
    let scale = a.iter().map(|x| x.norm()).fold(0.0, f64::max);
    if scale == 0.0 || !scale.is_finite() {
        return false;
    }
    for col in 0..n {
        let (p, pv) =
            (col..n)
                .map(|r| (r, a[r * n + col].norm()))
                .fold((col, -1.0), |best, x| if x.1 > best.1 { x } else { best });
        if pv <= 1e-14 * scale {
            return false;
        }
        if p != col {
            for c in 0..n {
                a.swap(p * n + c, col * n + c);
                inv.swap(p * n + c, col * n + c);
            }
        }
        let d = Complex64::new(1.0, 0.0) / a[col * n + col];
        for c in 0..n {
            a[col * n + c] *= d;
            inv[col * n + c] *= d;
        }
        for r in 0..n {
            if r != col {
                let f = a[r * n + col];
                if f != Complex64::new(0.0, 0.0) {
                    for c in 0..n {
                        let ac = a[col * n + c];
                        let ic = inv[col * n + c];
                        a[r * n + c] -= f * ac;
                        inv[r * n + c] -= f * ic;
                    }
                }
            }
        }
    }
    a[..n * n].copy_from_slice(inv);
    true
}
