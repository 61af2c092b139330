//! Triplet assembly of the subproblem's sparse matrices with a reusable pattern.
//!
//! The SCP rebuilds the same matrices every iteration with new values. A
//! [`Pattern`] remembers where each triplet lands in the compressed-column
//! arrays, so that an unchanged structure costs one scatter, and Clarabel's
//! data-update API can take the new values without a new factorization setup.

use clarabel::algebra::CscMatrix;

/// Triplets in generation order.
#[derive(Debug, Default, Clone)]
pub struct Triplets {
    /// Row indices.
    pub rows: Vec<usize>,
    /// Column indices.
    pub cols: Vec<usize>,
    /// Values (explicit zeros are kept as structural entries).
    pub vals: Vec<f64>,
}

impl Triplets {
    /// Empty, with room for `n` entries.
    pub fn with_capacity(n: usize) -> Self {
        Triplets {
            rows: Vec::with_capacity(n),
            cols: Vec::with_capacity(n),
            vals: Vec::with_capacity(n),
        }
    }

    /// Add one entry (duplicates are summed).
    #[inline]
    pub fn push(&mut self, r: usize, c: usize, v: f64) {
        self.rows.push(r);
        self.cols.push(c);
        self.vals.push(v);
    }

    /// Forget all entries, keep the allocation.
    pub fn clear(&mut self) {
        self.rows.clear();
        self.cols.clear();
        self.vals.clear();
    }
}

/// The compressed-column structure of a triplet sequence.
#[derive(Debug, Clone)]
pub struct Pattern {
    m: usize,
    n: usize,
    rows: Vec<usize>,
    cols: Vec<usize>,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    /// `slot[t]`: position in `nzval` of triplet `t`.
    slot: Vec<usize>,
}

impl Pattern {
    /// Compile the structure of `t` for an `m x n` matrix.
    pub fn new(m: usize, n: usize, t: &Triplets) -> Pattern {
        let mut order: Vec<usize> = (0..t.rows.len()).collect();
        order.sort_by_key(|&i| (t.cols[i], t.rows[i]));
        let mut colptr = vec![0usize; n + 1];
        let mut rowval = Vec::with_capacity(order.len());
        let mut slot = vec![0usize; order.len()];
        let mut last: Option<(usize, usize)> = None;
        for &i in &order {
            let key = (t.cols[i], t.rows[i]);
            if last != Some(key) {
                rowval.push(key.1);
                colptr[key.0 + 1] += 1;
                last = Some(key);
            }
            slot[i] = rowval.len() - 1;
        }
        for c in 0..n {
            colptr[c + 1] += colptr[c];
        }
        Pattern {
            m,
            n,
            rows: t.rows.clone(),
            cols: t.cols.clone(),
            colptr,
            rowval,
            slot,
        }
    }

    /// Whether `t` (for an `m x n` matrix) has exactly this structure.
    pub fn matches(&self, m: usize, n: usize, t: &Triplets) -> bool {
        self.m == m && self.n == n && self.rows == t.rows && self.cols == t.cols
    }

    /// The nonzero values of `t` in compressed-column order.
    pub fn values(&self, t: &Triplets) -> Vec<f64> {
        let mut nz = vec![0.0; self.rowval.len()];
        for (i, v) in t.vals.iter().enumerate() {
            nz[self.slot[i]] += v;
        }
        nz
    }

    /// A Clarabel matrix with this structure and the values of `t`.
    pub fn matrix(&self, t: &Triplets) -> CscMatrix<f64> {
        CscMatrix::new(
            self.m,
            self.n,
            self.colptr.clone(),
            self.rowval.clone(),
            self.values(t),
        )
    }
}
