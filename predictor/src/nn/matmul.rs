//! Single-threaded matrix products on host buffers, through the `gemm` crate (the kernel
//! candle's CPU matmul uses), for the fused operations ([`super::layers`], [`super::lstm`]).
//!
//! Why not candle's `matmul`: on every call it asks the OS how many CPUs there are (reading
//! `/proc`) and, finding two, splits the product over rayon, which for these [96, 32] x
//! [32, 960] products costs more than the product itself; and each call allocates its result.
//! Here the product runs on the calling thread into a buffer the caller owns.

use candle_core::Result;

use crate::nn::host::vectorized;

/// A row-major matrix buffer of `rows` x `cols`, read as itself or as its transpose.
#[derive(Debug, Clone, Copy)]
pub struct Mat<'a> {
    /// The elements, row-major as stored.
    pub data: &'a [f32],
    /// Rows as stored.
    pub rows: usize,
    /// Columns as stored.
    pub cols: usize,
    /// Read as the transpose (a `cols` x `rows` matrix).
    pub transposed: bool,
}

impl<'a> Mat<'a> {
    /// `data` as a `rows` x `cols` matrix.
    pub fn new(data: &'a [f32], rows: usize, cols: usize) -> Self {
        Self {
            data,
            rows,
            cols,
            transposed: false,
        }
    }

    /// The same buffer read as its transpose.
    pub fn t(self) -> Self {
        Self {
            transposed: !self.transposed,
            ..self
        }
    }

    /// (rows, cols) as read.
    fn shape(&self) -> (usize, usize) {
        if self.transposed {
            (self.cols, self.rows)
        } else {
            (self.rows, self.cols)
        }
    }

    /// (column stride, row stride) as read, in elements.
    fn strides(&self) -> (isize, isize) {
        let cols = self.cols as isize;
        if self.transposed {
            (cols, 1)
        } else {
            (1, cols)
        }
    }
}

/// `out[r, o] += sum_i x[r, i] w[o, i]` for `x` [rows, k] and `w` [n, k], both row-major: the
/// product by a transposed weight for few rows (one case's decoder at inference, its few
/// agents), which `gemm` pads to 16-row register blocks. Rows of dot products over eight lanes,
/// up to four rows per pass over `w`. Errors when the buffer lengths disagree.
pub fn matmul_few_rows(
    out: &mut [f32],
    x: &[f32],
    rows: usize,
    w: &[f32],
    n: usize,
    k: usize,
) -> Result<()> {
    if x.len() != rows * k || w.len() != n * k || out.len() != rows * n {
        candle_core::bail!(
            "few-row matmul: x {} for [{rows}, {k}], w {} for [{n}, {k}], out {}",
            x.len(),
            w.len(),
            out.len()
        );
    }
    vectorized(FewRows {
        out,
        x,
        rows,
        w,
        n,
        k,
    });
    Ok(())
}

/// The work of [`matmul_few_rows`], run by [`vectorized`].
struct FewRows<'a> {
    out: &'a mut [f32],
    x: &'a [f32],
    rows: usize,
    w: &'a [f32],
    n: usize,
    k: usize,
}

impl pulp::WithSimd for FewRows<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let Self {
            out,
            x,
            rows,
            w,
            n,
            k,
        } = self;
        let mut r = 0;
        while r < rows {
            let take = (rows - r).min(4);
            let (xs, os) = (&x[r * k..(r + take) * k], &mut out[r * n..(r + take) * n]);
            match take {
                4 => dots::<4>(os, xs, w, n, k),
                3 => dots::<3>(os, xs, w, n, k),
                2 => dots::<2>(os, xs, w, n, k),
                _ => dots::<1>(os, xs, w, n, k),
            }
            r += take;
        }
    }
}

/// [`matmul_few_rows`] for exactly `R` rows: each row's dot product with each weight row in
/// eight lanes (fused multiply-adds), the lanes then summed in order. Four weight rows at a
/// time, so that 4 R independent accumulators hide the multiply-adds' latency.
#[inline(always)]
fn dots<const R: usize>(out: &mut [f32], x: &[f32], w: &[f32], n: usize, k: usize) {
    let body = k - k % 8;
    let mut o = 0;
    while o < n {
        let take = (n - o).min(4);
        let mut acc = [[[0f32; 8]; 4]; R];
        for i in (0..body).step_by(8) {
            let mut wl = [[0f32; 8]; 4];
            for (j, wl) in wl.iter_mut().enumerate().take(take) {
                wl.copy_from_slice(&w[(o + j) * k + i..(o + j) * k + i + 8]);
            }
            for (r, a) in acc.iter_mut().enumerate() {
                let xl: &[f32] = &x[r * k + i..r * k + i + 8];
                for (a, wl) in a.iter_mut().zip(&wl) {
                    for l in 0..8 {
                        a[l] = xl[l].mul_add(wl[l], a[l]);
                    }
                }
            }
        }
        for (r, a) in acc.iter().enumerate() {
            for (j, a) in a.iter().enumerate().take(take) {
                let mut sum: f32 = a.iter().sum();
                let wrow = &w[(o + j) * k..(o + j + 1) * k];
                for i in body..k {
                    sum = x[r * k + i].mul_add(wrow[i], sum);
                }
                out[r * n + o + j] += sum;
            }
        }
        o += take;
    }
}

/// A weight `w` [n, k] (row-major, as a linear layer stores it) laid out once for
/// [`matmul_few_rows_packed`]: transposed, [k, n rounded up to 8], zero-padded, so that eight
/// outputs are one contiguous vector (inference, where the weights do not change between calls).
#[derive(Debug, Clone)]
pub struct PackedWeight {
    wt: Vec<f32>,
    n: usize,
    k: usize,
    n_pad: usize,
}

impl PackedWeight {
    /// `w` [n, k] laid out transposed. Errors when `w` does not hold n k elements.
    pub fn new(w: &[f32], n: usize, k: usize) -> Result<Self> {
        if w.len() != n * k {
            candle_core::bail!("packed weight: {} elements for [{n}, {k}]", w.len());
        }
        let n_pad = n.div_ceil(8) * 8;
        let mut wt = vec![0f32; k * n_pad];
        for (o, row) in w.chunks_exact(k.max(1)).enumerate().take(n) {
            for (i, &v) in row.iter().enumerate() {
                wt[i * n_pad + o] = v;
            }
        }
        Ok(Self { wt, n, k, n_pad })
    }

    /// Outputs n.
    pub fn outputs(&self) -> usize {
        self.n
    }

    /// Inputs k.
    pub fn inputs(&self) -> usize {
        self.k
    }
}

/// [`matmul_few_rows`] with the weight laid out by [`PackedWeight`]: the same sums in the same
/// order, bit for bit (each output's eight lane accumulators over the chunks of eight inputs,
/// summed in lane order, then the remaining inputs), but computed for eight outputs at once,
/// so that the lane sums are vector additions instead of a horizontal sum per output.
/// `out[r, o] += sum_i x[r, i] w[o, i]` for `x` [rows, k]. Errors when the lengths disagree.
pub fn matmul_few_rows_packed(
    out: &mut [f32],
    x: &[f32],
    rows: usize,
    w: &PackedWeight,
) -> Result<()> {
    if x.len() != rows * w.k || out.len() != rows * w.n {
        candle_core::bail!(
            "packed few-row matmul: x {} for [{rows}, {}], out {} for [{rows}, {}]",
            x.len(),
            w.k,
            out.len(),
            w.n
        );
    }
    vectorized(FewRowsPacked { out, x, rows, w });
    Ok(())
}

/// The work of [`matmul_few_rows_packed`], run by [`vectorized`].
struct FewRowsPacked<'a> {
    out: &'a mut [f32],
    x: &'a [f32],
    rows: usize,
    w: &'a PackedWeight,
}

impl pulp::WithSimd for FewRowsPacked<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let Self { out, x, rows, w } = self;
        let (n, k, n_pad) = (w.n, w.k, w.n_pad);
        let wt = w.wt.as_slice();
        let body = k - k % 8;
        // The value [`dots`]' lane sums start from (`Iterator::sum` of f32 folds from it).
        let zero: f32 = [0f32; 0].iter().sum();
        // Blocks of eight outputs outside, rows inside: a block's k x 8 weights stay in the
        // L1 cache for every row.
        for ob in (0..n_pad).step_by(8) {
            for r in 0..rows {
                let xr = &x[r * k..(r + 1) * k];
                // acc[l][o]: lane l of output ob + o, as `dots` keeps it.
                let mut acc = [[0f32; 8]; 8];
                for (xc, wc) in xr[..body].chunks_exact(8).zip(wt.chunks_exact(8 * n_pad)) {
                    for (l, a) in acc.iter_mut().enumerate() {
                        let (xv, wv) = (xc[l], lanes(&wc[l * n_pad + ob..]));
                        for o in 0..8 {
                            a[o] = xv.mul_add(wv[o], a[o]);
                        }
                    }
                }
                let mut s = [zero; 8];
                for a in &acc {
                    for o in 0..8 {
                        s[o] += a[o];
                    }
                }
                for (i, &xv) in xr.iter().enumerate().skip(body) {
                    let wv = lanes(&wt[i * n_pad + ob..]);
                    for o in 0..8 {
                        s[o] = xv.mul_add(wv[o], s[o]);
                    }
                }
                let row = &mut out[r * n..(r + 1) * n];
                if ob + 8 <= n {
                    let mut o = lanes(&row[ob..]);
                    for j in 0..8 {
                        o[j] += s[j];
                    }
                    row[ob..ob + 8].copy_from_slice(&o);
                } else {
                    for (o, s) in row[ob..].iter_mut().zip(s) {
                        *o += s;
                    }
                }
            }
        }
    }
}

/// The first eight values of `v` as one vector (one bounds check).
#[inline(always)]
fn lanes(v: &[f32]) -> [f32; 8] {
    let mut a = [0f32; 8];
    a.copy_from_slice(&v[..8]);
    a
}

/// `out = a b` (or `out += a b` with `accumulate`), `out` row-major [M, N] for `a` read as
/// [M, K] and `b` as [K, N]. Errors when the shapes or buffer lengths disagree.
#[allow(
    unsafe_code,
    reason = "the one call of `gemm_unchecked`, after checking its contract"
)]
pub fn matmul(out: &mut [f32], a: Mat, b: Mat, accumulate: bool) -> Result<()> {
    let ((m, k), (kb, n)) = (a.shape(), b.shape());
    if k != kb
        || a.data.len() != a.rows * a.cols
        || b.data.len() != b.rows * b.cols
        || out.len() != m * n
    {
        candle_core::bail!(
            "matmul: [{m}, {k}] ({} elements) x [{kb}, {n}] ({} elements) into {} elements",
            a.data.len(),
            b.data.len(),
            out.len()
        );
    }
    if m == 0 || n == 0 {
        return Ok(());
    }
    if k == 0 {
        if !accumulate {
            out.fill(0.0);
        }
        return Ok(());
    }
    // SAFETY: checked above: each buffer holds exactly the elements of its shape, the inner
    // sizes agree, `out` holds M N elements, and M, N and K are at least 1.
    unsafe { gemm_unchecked(out, a, b, accumulate) };
    Ok(())
}

/// `out = a b` (or `out += a b` with `accumulate`) through `gemm` on the calling thread: the
/// one call into it. `gemm` takes raw pointers and strides and reads or writes element (i, j)
/// of each matrix at `i * row_stride + j * col_stride` without bounds checks.
///
/// # Safety
///
/// With `a` read as [M, K] and `b` as [K, N] ([`Mat`]'s shape as read), the caller guarantees:
/// - `a.data.len() == a.rows * a.cols` and `b.data.len() == b.rows * b.cols`, so every
///   element the strides of [`Mat`] address lies inside its buffer;
/// - the inner sizes agree (`a` has K columns as read, `b` K rows);
/// - `out.len() == M * N`: `out` is written (and with `accumulate` read) row-major at row
///   stride N;
/// - M, N and K are all at least 1 (`gemm` documents nothing for an empty product).
///
/// `out` is a unique borrow, so it aliases neither input.
#[allow(
    unsafe_code,
    reason = "the raw `gemm` call, bounds guaranteed by the caller (see # Safety)"
)]
unsafe fn gemm_unchecked(out: &mut [f32], a: Mat, b: Mat, accumulate: bool) {
    let ((m, k), (_, n)) = (a.shape(), b.shape());
    let ((a_cs, a_rs), (b_cs, b_rs)) = (a.strides(), b.strides());
    // SAFETY: by this function's contract, every index `i * rs + j * cs` that `gemm` forms for
    // i < rows and j < cols (as read) lies inside `a.data`, `b.data` and `out`, all live slices;
    // `out` is written through its unique borrow.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            out.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            a.data.as_ptr(),
            a_cs,
            a_rs,
            b.data.as_ptr(),
            b_cs,
            b_rs,
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_and_transposes_by_hand() {
        // a = [[1, 2, 3], [4, 5, 6]] (2 x 3), b = [[1, 0], [0, 1], [1, 1]] (3 x 2):
        // a b = [[1 + 3, 2 + 3], [4 + 6, 5 + 6]] = [[4, 5], [10, 11]].
        let a = [1f32, 2.0, 3.0, 4.0, 5.0, 6.0];
        let b = [1f32, 0.0, 0.0, 1.0, 1.0, 1.0];
        let mut out = [0f32; 4];
        matmul(&mut out, Mat::new(&a, 2, 3), Mat::new(&b, 3, 2), false).unwrap();
        assert_eq!(out, [4.0, 5.0, 10.0, 11.0]);
        // Accumulating adds the same product again.
        matmul(&mut out, Mat::new(&a, 2, 3), Mat::new(&b, 3, 2), true).unwrap();
        assert_eq!(out, [8.0, 10.0, 20.0, 22.0]);
        // a^T a (3 x 3): row i, column j = sum over the two rows of a_i a_j;
        // (0, 0) = 1 + 16 = 17, (0, 2) = 3 + 24 = 27, (2, 2) = 9 + 36 = 45.
        let mut ata = [0f32; 9];
        matmul(&mut ata, Mat::new(&a, 2, 3).t(), Mat::new(&a, 2, 3), false).unwrap();
        assert_eq!([ata[0], ata[2], ata[8]], [17.0, 27.0, 45.0]);
        // b^T read through the transpose flag: (2 x 3) x (3 x 2) = b^T b.
        let mut btb = [0f32; 4];
        matmul(&mut btb, Mat::new(&b, 3, 2).t(), Mat::new(&b, 3, 2), false).unwrap();
        assert_eq!(btb, [2.0, 1.0, 1.0, 2.0]);
        // Mismatched inner sizes are an error, not a panic.
        assert!(matmul(&mut out, Mat::new(&a, 2, 3), Mat::new(&a, 2, 3), false).is_err());
    }

    #[test]
    fn few_rows_multiply_as_gemm_does() {
        // 1 to 7 rows (a pass of four plus the rest) of k = 21 (two lanes of eight and five
        // more) against 13 outputs: the same sums as gemm's, to rounding.
        let k = 21;
        let w: Vec<f32> = (0..13 * k)
            .map(|i| ((i * 7 % 11) as f32 - 5.0) / 3.0)
            .collect();
        for rows in 1..8 {
            let x: Vec<f32> = (0..rows * k)
                .map(|i| ((i * 5 % 9) as f32 - 4.0) / 2.0)
                .collect();
            let mut fast = vec![1f32; rows * 13];
            matmul_few_rows(&mut fast, &x, rows, &w, 13, k).unwrap();
            let mut slow = vec![1f32; rows * 13];
            matmul(
                &mut slow,
                Mat::new(&x, rows, k),
                Mat::new(&w, 13, k).t(),
                true,
            )
            .unwrap();
            for (a, b) in fast.iter().zip(&slow) {
                assert!((a - b).abs() < 1e-4, "{rows} rows: {a} vs {b}");
            }
        }
        assert!(matmul_few_rows(&mut [0.0; 3], &[0.0; 4], 2, &[0.0; 6], 3, 2).is_err());
    }

    #[test]
    fn packed_few_rows_give_the_same_bits_as_few_rows() {
        // k = 21 and 37 (chunks of eight and a remainder), 13 outputs (a padded block of
        // eight), 1 to 5 rows: the packed layout computes the same sums in the same order.
        for k in [8, 21, 37] {
            let w: Vec<f32> = (0..13 * k)
                .map(|i| ((i * 7 % 11) as f32 - 5.0) / 3.0 + (i as f32).sin() * 1e-3)
                .collect();
            let packed = PackedWeight::new(&w, 13, k).unwrap();
            for rows in 1..6 {
                let x: Vec<f32> = (0..rows * k)
                    .map(|i| ((i * 5 % 9) as f32 - 4.0) / 2.0 + (i as f32).cos() * 1e-3)
                    .collect();
                let mut plain = vec![0.5f32; rows * 13];
                matmul_few_rows(&mut plain, &x, rows, &w, 13, k).unwrap();
                let mut fast = vec![0.5f32; rows * 13];
                matmul_few_rows_packed(&mut fast, &x, rows, &packed).unwrap();
                let bits = |v: &[f32]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&fast), bits(&plain), "k {k}, {rows} rows");
            }
        }
        let packed = PackedWeight::new(&[0.0; 6], 3, 2).unwrap();
        assert!(matmul_few_rows_packed(&mut [0.0; 3], &[0.0; 4], 1, &packed).is_err());
        assert!(PackedWeight::new(&[0.0; 5], 3, 2).is_err());
    }

    #[test]
    fn buffers_that_do_not_hold_their_shape_never_reach_gemm() {
        // `gemm_unchecked`'s contract, checked by `matmul`: each buffer holds exactly its
        // shape's elements, so no stride can address past its end.
        let a = [1f32, 2.0, 3.0, 4.0, 5.0, 6.0];
        let b = [1f32, 0.0, 0.0, 1.0, 1.0, 1.0];
        let mut out = [0f32; 4];
        let short_a = Mat::new(&a[..5], 2, 3);
        assert!(matmul(&mut out, short_a, Mat::new(&b, 3, 2), false).is_err());
        assert!(matmul(&mut out, Mat::new(&a, 2, 3), Mat::new(&b[..4], 3, 2), false).is_err());
        assert!(matmul(&mut out[..3], Mat::new(&a, 2, 3), Mat::new(&b, 3, 2), false).is_err());
        let mut long_out = [0f32; 5];
        assert!(matmul(&mut long_out, Mat::new(&a, 2, 3), Mat::new(&b, 3, 2), false).is_err());
        // Nothing was written by the refused calls.
        assert_eq!(out, [0.0; 4]);
        assert_eq!(long_out, [0.0; 5]);
    }
}
