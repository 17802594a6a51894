//! The one place that calls the matmul crate (`gemm`): a safe,
//! bounds-checked wrapper over its strided raw-pointer API.
//!
//! Strides make every transpose the MLP needs free (no copies): a matrix is
//! a slice plus a row stride and a column stride, in elements.

/// A read-only strided view of an `rows x cols` f32 matrix.
#[derive(Clone, Copy, Debug)]
pub(crate) struct View<'a> {
    pub data: &'a [f32],
    pub rows: usize,
    pub cols: usize,
    /// Elements between `(r, c)` and `(r + 1, c)`.
    pub rs: usize,
    /// Elements between `(r, c)` and `(r, c + 1)`.
    pub cs: usize,
}

impl<'a> View<'a> {
    /// A row-major `rows x cols` matrix.
    pub fn rows(data: &'a [f32], rows: usize, cols: usize) -> Self {
        Self { data, rows, cols, rs: cols, cs: 1 }
    }

    /// The transpose of this view (swaps the strides; no copy).
    pub fn t(self) -> Self {
        Self { data: self.data, rows: self.cols, cols: self.rows, rs: self.cs, cs: self.rs }
    }

    /// Panics unless every element the view addresses lies inside `data`:
    /// the crate call below is `unsafe` and trusts these bounds.
    fn check(&self) {
        if self.rows == 0 || self.cols == 0 {
            return;
        }
        let last = (self.rows - 1) * self.rs + (self.cols - 1) * self.cs;
        assert!(last < self.data.len(), "matrix view out of bounds: {} elements, needs {}", self.data.len(), last + 1);
    }
}

/// `c = a * b` (`accumulate` false) or `c += a * b` (true), `c` row-major
/// `a.rows x b.cols` and contiguous, on up to `threads` rayon threads.
///
/// Reproducible: `gemm` walks the inner dimension in the same blocks and
/// order whatever the thread count (threads split the output tiles only),
/// so the bits depend on the shapes and the CPU's kernel, not on scheduling.
pub(crate) fn gemm(a: View<'_>, b: View<'_>, accumulate: bool, c: &mut [f32], threads: usize) {
    assert_eq!(a.cols, b.rows, "inner dimensions differ");
    let (m, k, n) = (a.rows, a.cols, b.cols);
    assert!(c.len() >= m * n, "output has {} elements, needs {}", c.len(), m * n);
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        // Empty product.
        if !accumulate {
            c[..m * n].fill(0.0);
        }
        return;
    }
    a.check();
    b.check();
    let par = if threads > 1 { gemm::Parallelism::Rayon(threads) } else { gemm::Parallelism::None };
    // SAFETY: `check` proved every (row, col) address of `a` and `b` lies in
    // their slices; `c` holds m * n contiguous elements (asserted above) and
    // is exclusively borrowed, so it aliases neither input. With
    // `read_dst` false gemm never reads `c`.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            a.data.as_ptr(),
            a.cs as isize,
            a.rs as isize,
            b.data.as_ptr(),
            b.cs as isize,
            b.rs as isize,
            1.0f32,
            1.0f32,
            false,
            false,
            false,
            par,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_naive_with_transposes_and_threads() {
        let (m, k, n) = (37, 29, 13);
        let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        // b stored as its transpose [n][k].
        let bt: Vec<f32> = (0..n * k).map(|i| (i as f32 * 0.11).cos()).collect();
        for threads in [1, 2] {
            let mut c = vec![0.5f32; m * n];
            gemm(View::rows(&a, m, k), View::rows(&bt, n, k).t(), true, &mut c, threads);
            for i in 0..m {
                for j in 0..n {
                    let want: f32 = (0..k).map(|p| a[i * k + p] * bt[j * k + p]).sum::<f32>() + 0.5;
                    assert!((c[i * n + j] - want).abs() < 1e-4, "{} vs {want}", c[i * n + j]);
                }
            }
        }
    }

    #[test]
    #[should_panic(expected = "out of bounds")]
    fn refuses_a_short_slice() {
        let a = vec![0.0f32; 5];
        let mut c = vec![0.0f32; 4];
        gemm(View { data: &a, rows: 2, cols: 3, rs: 3, cs: 1 }, View::rows(&[0.0; 6], 3, 2), false, &mut c, 1);
    }
}
