//! Sparse LU of the lesion Jacobian with a chosen fill-reducing column ordering.
//!
//! faer's `factorize_symbolic_lu` always orders the columns by COLAMD. This wrapper runs the
//! same supernodal symbolic and numeric factorisation (partial row pivoting inside the
//! structure of the column elimination tree, so any row pivot fits the predicted fill) with
//! the column ordering given by [`Ordering`]. The numeric factorisation and the solves
//! allocate nothing; the pattern is fixed at construction.
//!
//! The fill of each ordering on the lesion meshes is measured by `cargo bench --bench
//! lu_ordering` (see `docs/grid-convergence.md`).

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::lu::partial_pivoting::factor::PartialPivLuParams;
use faer::perm::PermRef;
use faer::sparse::linalg::lu::supernodal::{
    factorize_supernodal_numeric_lu, factorize_supernodal_numeric_lu_scratch,
    factorize_supernodal_symbolic_lu, factorize_supernodal_symbolic_lu_scratch,
    solve_in_place_scratch, SupernodalLu, SymbolicSupernodalLu,
};
use faer::sparse::linalg::{amd, colamd, qr, SymbolicSupernodalParams};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Spec};

/// The fill-reducing column ordering of a [`SparseLu`].
#[derive(Debug, Clone, PartialEq)]
pub enum Ordering {
    /// COLAMD (faer's own choice): minimum degree on the structure of AᵀA.
    Colamd,
    /// Approximate minimum degree on the structure of A + Aᵀ.
    Amd,
    /// A given permutation: `perm[k]` is the column eliminated k-th.
    Given(Vec<usize>),
}

/// Error of the sparse LU: what failed, in words.
#[derive(Debug, Clone, PartialEq)]
pub struct LuError(pub String);

impl std::fmt::Display for LuError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for LuError {}

/// Symbolic and numeric supernodal LU of one fixed square pattern.
pub struct SparseLu {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// Transposed pattern and, for each of its entries, the slot in the original values.
    t_col_ptr: Vec<usize>,
    t_row_idx: Vec<usize>,
    t_src: Vec<usize>,
    t_val: Vec<f64>,
    perm_fwd: Vec<usize>,
    perm_inv: Vec<usize>,
    row_fwd: Vec<usize>,
    row_inv: Vec<usize>,
    symbolic: SymbolicSupernodalLu<usize>,
    numeric: SupernodalLu<usize, f64>,
    /// Single precision: the factors in f32 (half the memory traffic of a solve).
    single: bool,
    numeric32: SupernodalLu<usize, f32>,
    val32: Vec<f32>,
    t_val32: Vec<f32>,
    rhs32: Vec<f32>,
    buf: MemBuffer,
    par: Par,
    fill_bound: usize,
    factored: bool,
}

impl std::fmt::Debug for SparseLu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseLu")
            .field("n", &self.n)
            .field("nnz", &self.row_idx.len())
            .field("fill_bound", &self.fill_bound)
            .finish_non_exhaustive()
    }
}

fn oom<T>(_: T) -> LuError {
    LuError("out of memory".into())
}

impl SparseLu {
    /// The symbolic factorisation of the CSC pattern (`col_ptr`, sorted `row_idx`) under
    /// `ordering`, using `par` threads for the numeric factorisation.
    pub fn new(
        col_ptr: &[usize],
        row_idx: &[usize],
        ordering: &Ordering,
        par: Par,
    ) -> Result<SparseLu, LuError> {
        let n = col_ptr.len() - 1;
        let nnz = row_idx.len();
        let a = SymbolicSparseColMatRef::new_checked(n, n, col_ptr, None, row_idx);
        // the transpose, with the source slot of every entry
        let mut t_col_ptr = vec![0usize; n + 1];
        for &r in row_idx {
            t_col_ptr[r + 1] += 1;
        }
        for c in 0..n {
            t_col_ptr[c + 1] += t_col_ptr[c];
        }
        let mut next = t_col_ptr.clone();
        let mut t_row_idx = vec![0usize; nnz];
        let mut t_src = vec![0usize; nnz];
        for c in 0..n {
            for k in col_ptr[c]..col_ptr[c + 1] {
                let r = row_idx[k];
                t_row_idx[next[r]] = c;
                t_src[next[r]] = k;
                next[r] += 1;
            }
        }
        let at = SymbolicSparseColMatRef::new_checked(n, n, &t_col_ptr, None, &t_row_idx);

        let mut perm_fwd = vec![0usize; n];
        let mut perm_inv = vec![0usize; n];
        match ordering {
            Ordering::Colamd => {
                let mut mem =
                    MemBuffer::try_new(colamd::order_scratch::<usize>(n, n, nnz)).map_err(oom)?;
                colamd::order(
                    &mut perm_fwd,
                    &mut perm_inv,
                    a,
                    Default::default(),
                    MemStack::new(&mut mem),
                )
                .map_err(|e| LuError(format!("COLAMD: {e:?}")))?;
            }
            Ordering::Amd => {
                let mut mem =
                    MemBuffer::try_new(amd::order_scratch::<usize>(n, nnz)).map_err(oom)?;
                amd::order(
                    &mut perm_fwd,
                    &mut perm_inv,
                    a,
                    Default::default(),
                    MemStack::new(&mut mem),
                )
                .map_err(|e| LuError(format!("AMD: {e:?}")))?;
            }
            Ordering::Given(p) => {
                if p.len() != n {
                    return Err(LuError(format!(
                        "ordering has {} entries for {n} columns",
                        p.len()
                    )));
                }
                let mut seen = vec![false; n];
                for (k, &c) in p.iter().enumerate() {
                    if c >= n || seen[c] {
                        return Err(LuError(format!("ordering is not a permutation (at {k})")));
                    }
                    seen[c] = true;
                    perm_fwd[k] = c;
                    perm_inv[c] = k;
                }
            }
        }
        let col_perm = PermRef::new_checked(&perm_fwd, &perm_inv, n);

        let req = StackReq::any_of(&[
            qr::col_etree_scratch::<usize>(n, n),
            qr::postorder_scratch::<usize>(n),
            qr::column_counts_aat_scratch::<usize>(n, n),
            factorize_supernodal_symbolic_lu_scratch::<usize>(n, n),
        ]);
        let mut mem = MemBuffer::try_new(req).map_err(oom)?;
        let mut etree = vec![0usize; n];
        let mut post = vec![0usize; n];
        let mut col_counts = vec![0usize; n];
        let mut min_col = vec![0usize; n];
        let symbolic = {
            let etree = qr::col_etree(a, Some(col_perm), &mut etree, MemStack::new(&mut mem));
            qr::postorder(&mut post, etree, MemStack::new(&mut mem));
            qr::column_counts_ata(
                &mut col_counts,
                &mut min_col,
                at,
                Some(col_perm),
                etree,
                &post,
                MemStack::new(&mut mem),
            );
            factorize_supernodal_symbolic_lu(
                a,
                Some(col_perm),
                &min_col,
                etree,
                &col_counts,
                MemStack::new(&mut mem),
                SymbolicSupernodalParams::default(),
            )
            .map_err(|e| LuError(format!("symbolic LU: {e:?}")))?
        };
        let fill_bound = col_counts.iter().sum();
        let req = StackReq::any_of(&[
            factorize_supernodal_numeric_lu_scratch::<usize, f64>(&symbolic, Default::default()),
            solve_in_place_scratch::<usize, f64>(n, 1, par),
            factorize_supernodal_numeric_lu_scratch::<usize, f32>(&symbolic, Default::default()),
            solve_in_place_scratch::<usize, f32>(n, 1, par),
        ]);
        let buf = MemBuffer::try_new(req).map_err(oom)?;
        Ok(SparseLu {
            n,
            col_ptr: col_ptr.to_vec(),
            row_idx: row_idx.to_vec(),
            t_col_ptr,
            t_row_idx,
            t_src,
            t_val: vec![0.0; nnz],
            perm_fwd,
            perm_inv,
            row_fwd: vec![0; n],
            row_inv: vec![0; n],
            symbolic,
            numeric: SupernodalLu::new(),
            single: false,
            numeric32: SupernodalLu::new(),
            val32: Vec::new(),
            t_val32: Vec::new(),
            rhs32: Vec::new(),
            buf,
            par,
            fill_bound,
            factored: false,
        })
    }

    /// Number of unknowns.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Entries of the Cholesky factor of AᵀA under the column ordering: the storage of L (and
    /// of U) that the symbolic factorisation reserves, whatever the row pivots.
    pub fn fill_bound(&self) -> usize {
        self.fill_bound
    }

    /// Factorises from the next [`SparseLu::factor`] on in single (`true`: f32 factors, the
    /// right-hand side rounded to f32 for the solve) or double precision; drops the held
    /// factorisation.
    pub fn set_single_precision(&mut self, single: bool) {
        if single != self.single {
            // the factors of the other precision are not needed any more
            if single {
                self.numeric = SupernodalLu::new();
            } else {
                self.numeric32 = SupernodalLu::new();
            }
        }
        self.single = single;
        self.factored = false;
    }

    /// Whether the factorisations are in single precision.
    pub fn is_single_precision(&self) -> bool {
        self.single
    }

    /// Whether a numeric factorisation is held.
    pub fn is_factored(&self) -> bool {
        self.factored
    }

    /// The numeric factorisation of the matrix with this pattern and `values`.
    pub fn factor(&mut self, values: &[f64]) -> Result<(), LuError> {
        if values.len() != self.row_idx.len() {
            return Err(LuError(format!(
                "{} values for {} pattern entries",
                values.len(),
                self.row_idx.len()
            )));
        }
        self.factored = false;
        let shape = shape!(self);
        let rows = (&mut self.row_fwd[..], &mut self.row_inv[..]);
        let stack = MemStack::new(&mut self.buf);
        if self.single {
            self.val32.clear();
            self.val32.extend(values.iter().map(|&v| v as f32));
            self.t_val32.clear();
            self.t_val32
                .extend(self.t_src.iter().map(|&s| values[s] as f32));
            shape.factor(&self.val32, &self.t_val32, rows, &mut self.numeric32, stack)?;
        } else {
            for (v, &s) in self.t_val.iter_mut().zip(&self.t_src) {
                *v = values[s];
            }
            shape.factor(values, &self.t_val, rows, &mut self.numeric, stack)?;
        }
        self.factored = true;
        Ok(())
    }

    /// Solves A x = `rhs` in place with the held factorisation (in single precision, `rhs`
    /// is rounded to f32 for the solve).
    ///
    /// # Panics
    /// If no factorisation is held or `rhs` has the wrong length.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        assert!(self.factored, "solve before a numeric factorisation");
        let shape = shape!(self);
        let rows = (&self.row_fwd[..], &self.row_inv[..]);
        let stack = MemStack::new(&mut self.buf);
        if self.single {
            self.rhs32.clear();
            self.rhs32.extend(rhs.iter().map(|&v| v as f32));
            shape.solve(&mut self.rhs32, rows, &self.numeric32, stack);
            for (r, &v) in rhs.iter_mut().zip(&self.rhs32) {
                *r = f64::from(v);
            }
        } else {
            shape.solve(rhs, rows, &self.numeric, stack);
        }
    }
}

/// What a numeric factorisation and a solve of either precision read: the pattern and its
/// transpose, the column ordering and the symbolic factorisation.
struct Shape<'a> {
    n: usize,
    col_ptr: &'a [usize],
    row_idx: &'a [usize],
    t_col_ptr: &'a [usize],
    t_row_idx: &'a [usize],
    perm: (&'a [usize], &'a [usize]),
    symbolic: &'a SymbolicSupernodalLu<usize>,
    par: Par,
}

/// The [`Shape`] of a [`SparseLu`], borrowing only its fields that the numeric stages read.
macro_rules! shape {
    ($lu:expr) => {
        Shape {
            n: $lu.n,
            col_ptr: &$lu.col_ptr,
            row_idx: &$lu.row_idx,
            t_col_ptr: &$lu.t_col_ptr,
            t_row_idx: &$lu.t_row_idx,
            perm: (&$lu.perm_fwd, &$lu.perm_inv),
            symbolic: &$lu.symbolic,
            par: $lu.par,
        }
    };
}
use shape;

impl Shape<'_> {
    /// The numeric LU of the matrix with `values` (and its transpose's `t_values`) into
    /// `numeric`, its row pivots into `rows`.
    fn factor<T: faer::traits::ComplexField>(
        &self,
        values: &[T],
        t_values: &[T],
        rows: (&mut [usize], &mut [usize]),
        numeric: &mut SupernodalLu<usize, T>,
        stack: &mut MemStack,
    ) -> Result<(), LuError> {
        let n = self.n;
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(n, n, self.col_ptr, None, self.row_idx),
            values,
        );
        let at = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(n, n, self.t_col_ptr, None, self.t_row_idx),
            t_values,
        );
        let params: Spec<PartialPivLuParams, T> = Default::default();
        factorize_supernodal_numeric_lu(
            rows.0,
            rows.1,
            numeric,
            a,
            at,
            PermRef::new_checked(self.perm.0, self.perm.1, n),
            self.symbolic,
            self.par,
            stack,
            params,
        )
        .map_err(|e| LuError(format!("numeric LU: {e:?}")))
    }

    /// Solves with `numeric` and its row pivots `rows` in place.
    fn solve<T: faer::traits::ComplexField>(
        &self,
        rhs: &mut [T],
        rows: (&[usize], &[usize]),
        numeric: &SupernodalLu<usize, T>,
        stack: &mut MemStack,
    ) {
        let n = self.n;
        numeric.solve_in_place_with_conj(
            PermRef::new_checked(rows.0, rows.1, n),
            PermRef::new_checked(self.perm.0, self.perm.1, n),
            Conj::No,
            MatMut::from_column_major_slice_mut(rhs, n, 1),
            self.par,
            stack,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small unsymmetric saddle-point-like system with a zero diagonal block (needs row
    /// pivoting), solved under each ordering, in double and in single precision; checked
    /// against the known solution.
    #[test]
    fn every_ordering_solves_a_system_that_needs_pivoting() {
        // 1D convection-diffusion for u (n1 unknowns) coupled to a multiplier block with a
        // zero diagonal: [K B; Bᵀ 0]
        let n1 = 30;
        let n2 = 10;
        let n = n1 + n2;
        let mut dense = vec![vec![0.0; n]; n];
        for i in 0..n1 {
            dense[i][i] = 2.5;
            if i > 0 {
                dense[i][i - 1] = -1.3;
            }
            if i + 1 < n1 {
                dense[i][i + 1] = -0.7;
            }
        }
        for k in 0..n2 {
            for &i in &[3 * k, 3 * k + 1] {
                dense[i][n1 + k] = 1.0;
                dense[n1 + k][i] = 1.0;
            }
        }
        let mut col_ptr = vec![0];
        let mut row_idx = Vec::new();
        let mut vals = Vec::new();
        for c in 0..n {
            for r in 0..n {
                if dense[r][c] != 0.0 {
                    row_idx.push(r);
                    vals.push(dense[r][c]);
                }
            }
            col_ptr.push(row_idx.len());
        }
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() + 0.1).collect();
        let b: Vec<f64> = (0..n)
            .map(|r| (0..n).map(|c| dense[r][c] * x[c]).sum())
            .collect();
        let reversed: Vec<usize> = (0..n).rev().collect();
        // the largest error of a factorisation and solve of b
        let error = |lu: &mut SparseLu| {
            lu.factor(&vals).unwrap();
            let mut y = b.clone();
            lu.solve_in_place(&mut y);
            y.iter()
                .zip(&x)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
        };
        for ord in [Ordering::Colamd, Ordering::Amd, Ordering::Given(reversed)] {
            let mut lu = SparseLu::new(&col_ptr, &row_idx, &ord, Par::Seq).unwrap();
            let err = error(&mut lu);
            assert!(err < 1e-12, "{ord:?}: error {err}");
            assert!(lu.fill_bound() >= n);
            // single precision: the f32 factors solve it to f32 accuracy, and switching
            // back gives the double-precision solve again
            lu.set_single_precision(true);
            assert!(!lu.is_factored());
            let err32 = error(&mut lu);
            assert!(
                err32 < 1e-5 && err32 > 1e-12,
                "{ord:?}: single-precision error {err32}"
            );
            lu.set_single_precision(false);
            assert!(error(&mut lu) < 1e-12);
        }
    }

    /// A permutation that repeats a column is refused.
    #[test]
    fn a_given_ordering_must_be_a_permutation() {
        let col_ptr = [0, 1, 2];
        let row_idx = [0, 1];
        let e =
            SparseLu::new(&col_ptr, &row_idx, &Ordering::Given(vec![0, 0]), Par::Seq).unwrap_err();
        assert!(e.0.contains("not a permutation"), "{e}");
    }
}
