//! Dense kernels of the Levenberg–Marquardt step, after MINPACK (Moré, Garbow &
//! Hillstrom 1980; Moré 1978, "The Levenberg–Marquardt algorithm: implementation
//! and theory"): Householder QR with column pivoting, the Givens solve of the
//! damped system `[R; sqrt(par) D]` and the Newton iteration for the damping
//! parameter that makes the step fill the trust region.
//!
//! The Jacobian is factored once per outer iteration; every trial damping value
//! then works on the n×n factor only, never on normal equations, so the step is as
//! accurate as the conditioning of `J` (not `J^T J`) allows.

// Index loops mirror the published MINPACK algorithms line by line, which is
// what makes them checkable against the reference.
#![allow(clippy::needless_range_loop)]

use super::Jacobian;
use nalgebra::{DMatrix, DVector};

/// Smallest positive normal double (MINPACK's `dwarf`).
const DWARF: f64 = f64::MIN_POSITIVE;

/// Result of [`qr_pivot`]: `A P = Q R`.
pub(crate) struct PivotedQr {
    /// n×n upper-triangular factor (strict lower triangle is scratch for `qrsolv`).
    pub r: DMatrix<f64>,
    /// `perm[j]` is the original column index of pivoted column `j`.
    pub perm: Vec<usize>,
    /// Euclidean norms of the original columns of `A`, in original order.
    pub col_norms: Vec<f64>,
}

/// Householder QR with column pivoting of the m×n matrix `a` (m ≥ n), applied in
/// place; `b` (length m) is overwritten with `Q^T b`. Pivoting picks the remaining
/// column of largest norm, recomputed exactly at every stage (costs the same order
/// as the factorisation itself and avoids MINPACK's norm down-dating).
pub(crate) fn qr_pivot(mut a: DMatrix<f64>, b: &mut DVector<f64>) -> PivotedQr {
    let (m, n) = a.shape();
    debug_assert!(m >= n);
    let col_norms: Vec<f64> = (0..n).map(|j| a.column(j).norm()).collect();
    let mut perm: Vec<usize> = (0..n).collect();
    let mut rdiag = vec![0.0; n];
    for j in 0..n {
        // Pivot: the remaining column with the largest norm below row j.
        let mut kmax = j;
        let mut best = -1.0;
        for k in j..n {
            let nk = a.view((j, k), (m - j, 1)).norm_squared();
            if nk > best {
                best = nk;
                kmax = k;
            }
        }
        if kmax != j {
            a.swap_columns(j, kmax);
            perm.swap(j, kmax);
        }
        let data = a.as_mut_slice();
        let (left, right) = data.split_at_mut((j + 1) * m);
        let vj = &mut left[j * m + j..(j + 1) * m];
        let mut ajnorm = vj.iter().map(|v| v * v).sum::<f64>().sqrt();
        if ajnorm != 0.0 {
            if vj[0] < 0.0 {
                ajnorm = -ajnorm;
            }
            for v in vj.iter_mut() {
                *v /= ajnorm;
            }
            vj[0] += 1.0;
            // Apply the reflector to the remaining columns.
            for k in 0..(n - j - 1) {
                let col = &mut right[k * m + j..(k + 1) * m];
                let s: f64 = vj.iter().zip(col.iter()).map(|(v, c)| v * c).sum();
                let t = s / vj[0];
                for (c, v) in col.iter_mut().zip(vj.iter()) {
                    *c -= t * v;
                }
            }
            // Apply it to b.
            let bj = &mut b.as_mut_slice()[j..];
            let s: f64 = vj.iter().zip(bj.iter()).map(|(v, c)| v * c).sum();
            let t = s / vj[0];
            for (c, v) in bj.iter_mut().zip(vj.iter()) {
                *c -= t * v;
            }
        }
        rdiag[j] = -ajnorm;
    }
    let mut r = DMatrix::zeros(n, n);
    for j in 0..n {
        for i in 0..j {
            r[(i, j)] = a[(i, j)];
        }
        r[(j, j)] = rdiag[j];
    }
    PivotedQr { r, perm, col_norms }
}

/// Rows per block of [`compress_rows`].
const COMPRESS_BLOCK_ROWS: usize = 2048;

/// Reduce a tall least-squares system `[A | b]` (m×n, m ≫ n) to an equivalent
/// short one with the same `A^T A`, `A^T b` and column norms: each block of
/// rows is replaced by the triangular factor of its own Householder QR (of the
/// augmented block), computed in parallel, and the factors are stacked. This is
/// the tall-skinny QR of Demmel, Grigori, Hoemmen & Langou (2012, "Communication-
/// optimal parallel and sequential QR and LU factorizations"): backward stable
/// like one QR of the whole, so [`qr_pivot`] of the stacked system gives the
/// same `R` (up to signs) and the same first n entries of `Q^T b`. Blocks are
/// fixed by row count, so the result does not depend on the thread count.
/// With `row_weights` the system reduced is `[W A | b]`, `W` their diagonal (the
/// robust loss's IRLS weights, applied while the blocks are copied anyway).
pub(crate) fn compress_rows(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    row_weights: Option<&[f64]>,
) -> (DMatrix<f64>, DVector<f64>) {
    let (m, n) = a.shape();
    let chunks: Vec<Chunk> = (0..m)
        .step_by(COMPRESS_BLOCK_ROWS)
        .map(|row0| {
            let rows = COMPRESS_BLOCK_ROWS.min(m - row0);
            // Zero columns add nothing to a chunk's R, so they are left out of its
            // QR (block-sparse Jacobians stored densely have many).
            let columns: Vec<usize> = (0..n)
                .filter(|&j| {
                    a.as_slice()[j * m + row0..j * m + row0 + rows]
                        .iter()
                        .any(|&v| v != 0.0)
                })
                .collect();
            Chunk {
                row0,
                values: a.view((row0, 0), (rows, n)),
                source: columns.clone(),
                columns,
            }
        })
        .collect();
    compress_chunks(n, &chunks, b, row_weights)
}

/// [`compress_rows`] of a [`Jacobian`]: a block-sparse one is compressed block by
/// block, each in its own columns only (no zeros are read or factored).
pub(crate) fn compress_jacobian(
    jac: &Jacobian,
    b: &DVector<f64>,
    row_weights: Option<&[f64]>,
) -> (DMatrix<f64>, DVector<f64>) {
    let (n_cols, blocks) = match jac {
        Jacobian::Dense(a) => return compress_rows(a, b, row_weights),
        Jacobian::RowBlocks { n_cols, blocks } => (*n_cols, blocks),
    };
    let mut chunks = vec![];
    let mut block_row0 = 0;
    for block in blocks {
        let m = block.values.nrows();
        for r in (0..m).step_by(COMPRESS_BLOCK_ROWS) {
            let rows = COMPRESS_BLOCK_ROWS.min(m - r);
            chunks.push(Chunk {
                row0: block_row0 + r,
                values: block.values.view((r, 0), (rows, block.values.ncols())),
                source: (0..block.columns.len()).collect(),
                columns: block.columns.clone(),
            });
        }
        block_row0 += m;
    }
    compress_chunks(n_cols, &chunks, b, row_weights)
}

/// Rows `row0..row0 + values.nrows()` of a system to compress, nonzero only in
/// `columns` (of the whole system), whose entries are the columns `source` of
/// `values` (in the same order).
struct Chunk<'a> {
    row0: usize,
    values: nalgebra::DMatrixView<'a, f64>,
    source: Vec<usize>,
    columns: Vec<usize>,
}

/// The compression of [`compress_rows`], chunk by chunk in parallel.
fn compress_chunks(
    n: usize,
    chunks: &[Chunk],
    b: &DVector<f64>,
    row_weights: Option<&[f64]>,
) -> (DMatrix<f64>, DVector<f64>) {
    use rayon::prelude::*;
    // Each factor: (R of the chunk's nonzero columns and b, those columns).
    let factors: Vec<(DMatrix<f64>, &[usize])> = chunks
        .par_iter()
        .map(|chunk| {
            let (r0, rows) = (chunk.row0, chunk.values.nrows());
            let k = chunk.columns.len();
            let mut block = DMatrix::zeros(rows, k + 1);
            for (c, &source) in chunk.source.iter().enumerate() {
                let mut col = block.column_mut(c);
                col.copy_from(&chunk.values.column(source));
                if let Some(w) = row_weights {
                    for (v, wi) in col.iter_mut().zip(&w[r0..r0 + rows]) {
                        *v *= wi;
                    }
                }
            }
            block.column_mut(k).copy_from(&b.rows(r0, rows));
            let factor = if rows > k + 1 { block.qr().r() } else { block };
            (factor, chunk.columns.as_slice())
        })
        .collect();
    let total: usize = factors.iter().map(|(f, _)| f.nrows()).sum();
    let mut sa = DMatrix::zeros(total, n);
    let mut sb = DVector::zeros(total);
    let mut row = 0;
    for (f, cols) in &factors {
        let k = f.nrows();
        for (c, &j) in cols.iter().enumerate() {
            sa.view_mut((row, j), (k, 1)).copy_from(&f.column(c));
        }
        sb.rows_mut(row, k).copy_from(&f.column(cols.len()));
        row += k;
    }
    (sa, sb)
}

/// MINPACK `qrsolv`: given `A P = Q R` (upper triangle of `r`), the diagonal `d`
/// (original column order) and `qtb` = first n entries of `Q^T b`, solve the least
/// squares problem `min || [A; D] x - [b; 0] ||`. The strict lower triangle of
/// `r` and `sdiag` receive the factor `S` of `P^T (A^T A + D D) P = S^T S`.
fn qrsolv(
    r: &mut DMatrix<f64>,
    perm: &[usize],
    d: &DVector<f64>,
    qtb: &[f64],
    x: &mut DVector<f64>,
    sdiag: &mut [f64],
) {
    let n = r.ncols();
    let mut wa = qtb.to_vec();
    // Copy R^T into the lower triangle, keep R's diagonal in x.
    for j in 0..n {
        for i in j..n {
            r[(i, j)] = r[(j, i)];
        }
        x[j] = r[(j, j)];
    }
    for j in 0..n {
        let l = perm[j];
        if d[l] != 0.0 {
            for s in sdiag[j..].iter_mut() {
                *s = 0.0;
            }
            sdiag[j] = d[l];
            // Eliminate row j of D with Givens rotations against S.
            let mut qtbpj = 0.0;
            for k in j..n {
                if sdiag[k] == 0.0 {
                    continue;
                }
                let (sin, cos) = if r[(k, k)].abs() < sdiag[k].abs() {
                    let cotan = r[(k, k)] / sdiag[k];
                    let sin = 0.5 / (0.25 + 0.25 * cotan * cotan).sqrt();
                    (sin, sin * cotan)
                } else {
                    let tan = sdiag[k] / r[(k, k)];
                    let cos = 0.5 / (0.25 + 0.25 * tan * tan).sqrt();
                    (cos * tan, cos)
                };
                r[(k, k)] = cos * r[(k, k)] + sin * sdiag[k];
                let temp = cos * wa[k] + sin * qtbpj;
                qtbpj = -sin * wa[k] + cos * qtbpj;
                wa[k] = temp;
                for i in (k + 1)..n {
                    let temp = cos * r[(i, k)] + sin * sdiag[i];
                    sdiag[i] = -sin * r[(i, k)] + cos * sdiag[i];
                    r[(i, k)] = temp;
                }
            }
        }
        sdiag[j] = r[(j, j)];
        r[(j, j)] = x[j];
    }
    // Solve S z = wa; a singular S gives the minimum-norm-like truncated solution.
    let mut nsing = n;
    for j in 0..n {
        if sdiag[j] == 0.0 && nsing == n {
            nsing = j;
        }
        if nsing < n {
            wa[j] = 0.0;
        }
    }
    for j in (0..nsing).rev() {
        let mut sum = 0.0;
        for i in (j + 1)..nsing {
            sum += r[(i, j)] * wa[i];
        }
        wa[j] = (wa[j] - sum) / sdiag[j];
    }
    for j in 0..n {
        x[perm[j]] = wa[j];
    }
}

/// MINPACK `lmpar`: find the damping `par ≥ 0` such that the solution `x` of
/// `min || [A; sqrt(par) D] x - [b; 0] ||` has `|| D x ||` within 10 % of `delta`
/// (or `par = 0` if the Gauss–Newton step is already inside). `par` on entry is the
/// previous value (a warm start). Returns the new `par`; `x` receives the step.
pub(crate) fn lmpar(
    r: &mut DMatrix<f64>,
    perm: &[usize],
    diag: &DVector<f64>,
    qtb: &[f64],
    delta: f64,
    par_in: f64,
    x: &mut DVector<f64>,
) -> f64 {
    let n = r.ncols();
    let mut wa1 = qtb.to_vec();
    let mut sdiag = vec![0.0; n];
    // Gauss–Newton direction (truncated if R is singular).
    let mut nsing = n;
    for j in 0..n {
        if r[(j, j)] == 0.0 && nsing == n {
            nsing = j;
        }
        if nsing < n {
            wa1[j] = 0.0;
        }
    }
    for k in (0..nsing).rev() {
        wa1[k] /= r[(k, k)];
        let temp = wa1[k];
        for i in 0..k {
            wa1[i] -= r[(i, k)] * temp;
        }
    }
    for j in 0..n {
        x[perm[j]] = wa1[j];
    }
    let dx_norm = |x: &DVector<f64>| -> f64 {
        x.iter()
            .zip(diag.iter())
            .map(|(a, b)| (a * b) * (a * b))
            .sum::<f64>()
            .sqrt()
    };
    let mut dxnorm = dx_norm(x);
    let mut fp = dxnorm - delta;
    if fp <= 0.1 * delta {
        return 0.0;
    }
    // Lower bound parl from the Newton step at par = 0 (only if R is non-singular).
    let mut parl = 0.0;
    if nsing >= n {
        for j in 0..n {
            let l = perm[j];
            wa1[j] = diag[l] * (diag[l] * x[l] / dxnorm);
        }
        for j in 0..n {
            let mut sum = 0.0;
            for i in 0..j {
                sum += r[(i, j)] * wa1[i];
            }
            wa1[j] = (wa1[j] - sum) / r[(j, j)];
        }
        let temp = wa1.iter().map(|v| v * v).sum::<f64>().sqrt();
        parl = ((fp / delta) / temp) / temp;
    }
    // Upper bound paru from the scaled gradient.
    for j in 0..n {
        let mut sum = 0.0;
        for i in 0..=j {
            sum += r[(i, j)] * qtb[i];
        }
        wa1[j] = sum / diag[perm[j]];
    }
    let gnorm = wa1.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut paru = gnorm / delta;
    if paru == 0.0 {
        paru = DWARF / delta.min(0.1);
    }
    let mut par = par_in.max(parl).min(paru);
    if par == 0.0 {
        par = gnorm / dxnorm;
    }
    let mut d = DVector::zeros(n);
    for iter in 1..=10 {
        if par == 0.0 {
            par = DWARF.max(0.001 * paru);
        }
        let sp = par.sqrt();
        for j in 0..n {
            d[j] = sp * diag[j];
        }
        qrsolv(r, perm, &d, qtb, x, &mut sdiag);
        dxnorm = dx_norm(x);
        let temp = fp;
        fp = dxnorm - delta;
        if fp.abs() <= 0.1 * delta || (parl == 0.0 && fp <= temp && temp < 0.0) || iter == 10 {
            break;
        }
        // Newton correction of par.
        for j in 0..n {
            let l = perm[j];
            wa1[j] = diag[l] * (diag[l] * x[l] / dxnorm);
        }
        for j in 0..n {
            wa1[j] /= sdiag[j];
            let temp = wa1[j];
            for i in (j + 1)..n {
                wa1[i] -= r[(i, j)] * temp;
            }
        }
        let temp = wa1.iter().map(|v| v * v).sum::<f64>().sqrt();
        let parc = ((fp / delta) / temp) / temp;
        if fp > 0.0 {
            parl = parl.max(par);
        }
        if fp < 0.0 {
            paru = paru.min(par);
        }
        par = parl.max(par + parc);
    }
    par
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::RowBlock;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
    }

    /// Compression must give the same pivoted R, column norms and Q^T b (up to
    /// the sign of each row) as the QR of the whole system.
    fn assert_compression_exact(a: &DMatrix<f64>, b: &DVector<f64>) {
        let (m, n) = a.shape();
        let mut qb_full = b.clone();
        let full = qr_pivot(a.clone(), &mut qb_full);
        let (ca, cb) = compress_rows(a, b, None);
        assert!(ca.nrows() < m / 10);
        let mut qb_c = cb;
        let comp = qr_pivot(ca, &mut qb_c);
        assert_eq!(full.perm, comp.perm);
        for j in 0..n {
            assert!((full.col_norms[j] - comp.col_norms[j]).abs() <= 1e-12 * full.col_norms[j]);
            if full.r[(j, j)] == 0.0 {
                // A zero column pivots last; Q^T b there depends on reflector
                // choices, not on A, and R's row is zero in both.
                assert_eq!(comp.r[(j, j)], 0.0);
                continue;
            }
            let sign = (full.r[(j, j)] * comp.r[(j, j)]).signum();
            for k in j..n {
                assert!((full.r[(j, k)] - sign * comp.r[(j, k)]).abs() < 1e-10);
            }
            assert!((qb_full[j] - sign * qb_c[j]).abs() < 1e-10);
        }
    }

    #[test]
    fn compressed_rows_give_the_same_factor_and_projection() {
        let mut seed = 11u64;
        let (m, n) = (5000, 7);
        let a = DMatrix::from_fn(m, n, |_, _| lcg(&mut seed) - 0.5);
        let b = DVector::from_fn(m, |_, _| lcg(&mut seed) - 0.5);
        assert_compression_exact(&a, &b);
    }

    #[test]
    fn row_weights_are_applied_to_the_matrix_only() {
        let mut seed = 3u64;
        let (m, n) = (6000, 4);
        let a = DMatrix::from_fn(m, n, |_, _| lcg(&mut seed));
        let b = DVector::from_fn(m, |_, _| lcg(&mut seed));
        let w: Vec<f64> = (0..m).map(|_| 1.0 + lcg(&mut seed)).collect();
        let mut wa = a.clone();
        for (i, wi) in w.iter().enumerate() {
            wa.row_mut(i).scale_mut(*wi);
        }
        let (ca, cb) = compress_rows(&a, &b, Some(&w));
        let (da, db) = compress_rows(&wa, &b, None);
        assert!((ca - da).abs().max() < 1e-12);
        assert!((cb - db).abs().max() < 1e-12);
        assert_compression_exact(&wa, &b);
    }

    #[test]
    fn block_sparse_rows_compress_exactly() {
        // A joint fit's layout: 3 shared columns, then 2 columns per run, runs
        // of 3001 rows (blocks straddle runs), plus a column that is zero everywhere.
        let mut seed = 5u64;
        let (runs, rows_per_run, shared, own) = (4, 3001, 3, 2);
        let n = shared + runs * own + 1;
        let m = runs * rows_per_run;
        let a = DMatrix::from_fn(m, n, |i, j| {
            let run = i / rows_per_run;
            let mine = j >= shared + run * own && j < shared + (run + 1) * own;
            if j < shared || mine {
                lcg(&mut seed)
            } else {
                0.0
            }
        });
        let b = DVector::from_fn(m, |_, _| lcg(&mut seed));
        assert_compression_exact(&a, &b);
    }

    #[test]
    fn row_blocks_compress_like_the_dense_matrix_they_stand_for() {
        // Runs of 5000 rows (chunks end at run boundaries), weighted rows, and a
        // last short block (a fit's priors).
        let mut seed = 9u64;
        let (shared, own) = (3, 2);
        let sizes = [5000, 5000, 4000, 2];
        let n = shared + sizes.len() * own;
        let blocks: Vec<RowBlock> = sizes
            .iter()
            .enumerate()
            .map(|(run, &rows)| {
                let mut columns: Vec<usize> = (0..shared).collect();
                columns.extend((0..own).map(|k| shared + run * own + k));
                let values = DMatrix::from_fn(rows, columns.len(), |_, _| lcg(&mut seed));
                RowBlock { columns, values }
            })
            .collect();
        let jac = Jacobian::RowBlocks { n_cols: n, blocks };
        let m = jac.nrows();
        let dense = jac.to_dense();
        let b = DVector::from_fn(m, |_, _| lcg(&mut seed));
        let w: Vec<f64> = (0..m).map(|_| 1.0 + lcg(&mut seed)).collect();
        let (ca, cb) = compress_jacobian(&jac, &b, Some(&w));
        let (da, db) = compress_rows(&dense, &b, Some(&w));
        // The same Gram matrix and A^T b (the chunks differ, so R differs by
        // orthogonal row operations only).
        let gram = |a: &DMatrix<f64>| a.transpose() * a;
        let scale = gram(&da).amax();
        assert!((gram(&ca) - gram(&da)).amax() < 1e-12 * scale);
        assert!((ca.transpose() * &cb - da.transpose() * &db).amax() < 1e-12 * scale);
        assert!((cb.norm() - db.norm()).abs() < 1e-12 * db.norm());
    }

    #[test]
    fn qr_reproduces_matrix_and_qtb_norm() {
        let mut s = 7;
        let a = DMatrix::from_fn(9, 4, |_, _| lcg(&mut s));
        let b = DVector::from_fn(9, |_, _| lcg(&mut s));
        let mut qtb = b.clone();
        let f = qr_pivot(a.clone(), &mut qtb);
        // ||Q^T b|| = ||b|| (orthogonal transform).
        assert!((qtb.norm() - b.norm()).abs() < 1e-14);
        // R^T R = P^T A^T A P.
        let rtr = f.r.upper_triangle().transpose() * f.r.upper_triangle();
        let ata = a.transpose() * &a;
        for i in 0..4 {
            for j in 0..4 {
                assert!((rtr[(i, j)] - ata[(f.perm[i], f.perm[j])]).abs() < 1e-13);
            }
        }
        // Pivoting makes |R_jj| non-increasing.
        for j in 1..4 {
            assert!(f.r[(j, j)].abs() <= f.r[(j - 1, j - 1)].abs() + 1e-15);
        }
    }

    #[test]
    fn damped_solve_matches_augmented_least_squares() {
        let mut s = 11;
        let (m, n) = (12, 5);
        let a = DMatrix::from_fn(m, n, |_, _| lcg(&mut s));
        let b = DVector::from_fn(m, |_, _| lcg(&mut s));
        let d = DVector::from_fn(n, |i, _| 0.3 + i as f64 * 0.2);
        let mut qtb = b.clone();
        let mut f = qr_pivot(a.clone(), &mut qtb);
        let mut x = DVector::zeros(n);
        let mut sdiag = vec![0.0; n];
        qrsolv(
            &mut f.r,
            &f.perm,
            &d,
            &qtb.as_slice()[..n],
            &mut x,
            &mut sdiag,
        );
        // Reference: normal equations of the (well-conditioned) augmented system.
        let lhs = a.transpose() * &a + DMatrix::from_diagonal(&d.component_mul(&d));
        let rhs = a.transpose() * &b;
        let xr = lhs.cholesky().unwrap().solve(&rhs);
        assert!((&x - &xr).norm() < 1e-12 * xr.norm());
    }

    #[test]
    fn lmpar_step_fills_trust_region() {
        let mut s = 3;
        let (m, n) = (20, 4);
        let a = DMatrix::from_fn(m, n, |_, _| lcg(&mut s));
        let b = DVector::from_fn(m, |_, _| lcg(&mut s));
        let diag = DVector::from_element(n, 1.0);
        let mut qtb = b.clone();
        let mut f = qr_pivot(a, &mut qtb);
        let mut x = DVector::zeros(n);
        let gn_norm = {
            lmpar(
                &mut f.r,
                &f.perm,
                &diag,
                &qtb.as_slice()[..n],
                1e9,
                0.0,
                &mut x,
            );
            x.norm()
        };
        let delta = 0.3 * gn_norm;
        let par = lmpar(
            &mut f.r,
            &f.perm,
            &diag,
            &qtb.as_slice()[..n],
            delta,
            0.0,
            &mut x,
        );
        assert!(par > 0.0);
        assert!((x.norm() - delta).abs() <= 0.1 * delta);
    }
}
