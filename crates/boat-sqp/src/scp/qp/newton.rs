//! A subproblem re-solved after only its linear terms moved (`q` and `b`:
//! the second-order correction's re-solve) by a Newton step on the
//! previous solution's optimality conditions, in place of a whole
//! interior-point solve.
//!
//! At an interior-point solution every cone row has its slack `s` and dual
//! `z` complementary, and the linearized complementarity `z ds + s dz = 0`
//! (for a second-order cone, `ds = -W^2 dz` with its Nesterov-Todd
//! scaling `W`) turns the change of the data into one quasidefinite
//! system,
//!
//! ```text
//! [ P    A'  ] [dx]   [ -(P x + q + A' z) ]
//! [ A   -W^2 ] [dz] = [  b - A x - s      ]
//! ```
//!
//! whose solution is the new subproblem's where no row enters or leaves
//! the active set (a quadratic program's solution is affine in its data
//! between such changes). Where rows do, the step takes them to the side
//! the first solve showed (a primal-dual active-set repair) and solves
//! again, a few times at most. Nothing is returned unless it meets the
//! optimality conditions to Clarabel's own tolerances; otherwise the
//! caller solves in full. One factorization of the same size as one
//! interior-point iteration's, against the 10-15 iterations of a solve.
//!
//! Owns: [`Newton`] (the system's structure, its LDL factors, the step
//! and its certificate). Knows nothing of SCP.

use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettingsBuilder};

/// Static regularization of the factored system; the refinement solves
/// against the unregularized one.
const REGULARIZE: f64 = 1e-9;

/// Refinement sweeps at most.
const REFINE: usize = 4;

/// How far outside its cone (in the subproblem's scaled units) a slack or
/// dual may land and still count as in it.
const CONE_TOL: f64 = 1e-8;

/// How far inside its cone a slack or dual is taken to be at least
/// where the scalings are computed.
const INTERIOR: f64 = 1e-12;

/// Repairs of the active set at most (each one more factorization).
const REPAIRS: usize = 2;

/// The largest product of a row's slack and dual that leaves it where
/// it is in a repair (the interior-point solutions end near 1e-7).
const COMP_TOL: f64 = 1e-6;

/// Stationarity and the equalities, relative to `1 + |q|` and `1 + |b|`
/// (Clarabel's default feasibility tolerance).
const FEAS_TOL: f64 = 1e-8;

/// The duality gap `s'z` relative to `1 + |objective|` (Clarabel's
/// default relative gap tolerance).
const GAP_TOL: f64 = 1e-8;

/// A subproblem's data as [`Newton::step`] reads it: `P`'s and `A`'s values
/// in their patterns' order and the linear terms.
#[derive(Clone, Copy)]
pub(super) struct Data<'a> {
    pub pv: &'a [f64],
    pub av: &'a [f64],
    pub q: &'a [f64],
    pub b: &'a [f64],
}

/// A subproblem's solution: primal `x`, duals `z` and slacks `s`.
pub(super) struct Solution {
    pub x: Vec<f64>,
    pub z: Vec<f64>,
    pub s: Vec<f64>,
}

/// Which side of its cone a nonnegative row is kept on in the step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Row {
    /// As the linearized complementarity has it.
    Free,
    /// Its slack set to zero.
    Active,
    /// Its dual set to zero.
    Held,
}

/// The cone rows of a subproblem: the first `nzero` in the zero cone, the
/// last `3 nsoc` in second-order cones of three, the rest nonnegative.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Cones {
    pub nzero: usize,
    pub nsoc: usize,
    pub m: usize,
}

impl Cones {
    /// The first second-order cone row.
    fn soc0(&self) -> usize {
        self.m - 3 * self.nsoc
    }

    /// The first row of row `r`'s cone block (`r` itself but in a
    /// second-order cone).
    fn block_start(&self, r: usize) -> usize {
        if r >= self.soc0() {
            r - (r - self.soc0()) % 3
        } else {
            r
        }
    }
}

/// The system's upper triangle under construction, column by column.
#[derive(Default)]
struct Upper {
    colptr: Vec<usize>,
    rowval: Vec<usize>,
}

impl Upper {
    /// The first `n` columns: `P`'s, each with its diagonal. Returns where
    /// each of `P`'s entries lands and where each diagonal entry is.
    fn p_columns(&mut self, p: &CscMatrix<f64>) -> (Vec<usize>, Vec<usize>) {
        self.colptr.push(0);
        let mut from_p = vec![0usize; p.nnz()];
        let mut x_diag = vec![0usize; p.n];
        for c in 0..p.n {
            x_diag[c] = usize::MAX;
            for i in p.colptr[c]..p.colptr[c + 1] {
                if p.rowval[i] == c {
                    x_diag[c] = self.rowval.len();
                }
                from_p[i] = self.rowval.len();
                self.rowval.push(p.rowval[i]);
            }
            if x_diag[c] == usize::MAX {
                x_diag[c] = self.rowval.len();
                self.rowval.push(c);
            }
            self.colptr.push(self.rowval.len());
        }
        (from_p, x_diag)
    }

    /// The last `m` columns, one per row of `A`: the row's entries, then
    /// its block of `-W^2` down to the diagonal. Returns where each of
    /// `A`'s entries lands and each row's block entries.
    fn cone_columns(&mut self, a: &CscMatrix<f64>, cones: Cones) -> (Vec<usize>, Vec<Vec<usize>>) {
        let n = a.n;
        let mut by_row: Vec<Vec<(usize, usize)>> = vec![Vec::new(); a.m];
        for c in 0..n {
            for i in a.colptr[c]..a.colptr[c + 1] {
                by_row[a.rowval[i]].push((c, i));
            }
        }
        let mut from_a = vec![0usize; a.nnz()];
        let mut z_block = vec![Vec::new(); a.m];
        for (r, entries) in by_row.iter().enumerate() {
            for &(c, i) in entries {
                from_a[i] = self.rowval.len();
                self.rowval.push(c);
            }
            for rr in cones.block_start(r)..=r {
                z_block[r].push(self.rowval.len());
                self.rowval.push(n + rr);
            }
            self.colptr.push(self.rowval.len());
        }
        (from_a, z_block)
    }
}

/// The Newton system's structure for one pair of patterns of `P` and `A`.
pub(super) struct Newton {
    n: usize,
    cones: Cones,
    /// `P`'s upper triangle and `A`, structure only.
    p: CscMatrix<f64>,
    a: CscMatrix<f64>,
    /// Where each of `P`'s and `A`'s entries lands in the system's values.
    from_p: Vec<usize>,
    from_a: Vec<usize>,
    /// The system's diagonal entries of the first `n` columns.
    x_diag: Vec<usize>,
    /// The cone block entries: per row `r`, the entries of rows `r0..=r`
    /// of its block in column `n + r` (one for a zero or nonnegative row).
    z_block: Vec<Vec<usize>>,
    fact: QDLDLFactorisation<f64>,
    /// The system's values, rewritten for each factorization, and their
    /// positions (all of them, as QDLDL's update takes them).
    vals: Vec<f64>,
    every: Vec<usize>,
}

impl Newton {
    /// The structure for `P` (upper triangle) and `A`, values ignored.
    pub fn new(p: CscMatrix<f64>, a: CscMatrix<f64>, cones: Cones) -> Result<Newton, String> {
        let (n, m) = (p.n, a.m);
        let mut k = Upper::default();
        let (from_p, x_diag) = k.p_columns(&p);
        let (from_a, z_block) = k.cone_columns(&a, cones);
        let nnz = k.rowval.len();
        let k = CscMatrix::new(n + m, n + m, k.colptr, k.rowval, vec![1.0; nnz]);
        let signs: Vec<i8> = (0..n + m).map(|i| if i < n { 1 } else { -1 }).collect();
        let settings = QDLDLSettingsBuilder::default()
            .Dsigns(signs)
            .logical(true)
            .build()
            .map_err(|e| format!("qdldl settings: {e:?}"))?;
        let fact =
            QDLDLFactorisation::new(&k, Some(settings)).map_err(|e| format!("qdldl: {e:?}"))?;
        Ok(Newton {
            n,
            cones,
            p,
            a,
            from_p,
            from_a,
            x_diag,
            z_block,
            fact,
            vals: vec![0.0; nnz],
            every: (0..nnz).collect(),
        })
    }

    /// Whether this structure serves `cones`.
    pub fn serves(&self, cones: Cones) -> bool {
        self.cones == cones
    }

    /// The solution `(x, z, s)` of the subproblem with values `pv`, `av`
    /// (in the patterns' order) and linear terms `q`, `b`, from the
    /// previous one's `(x, z, s)`. A nonnegative row whose slack the step
    /// would take below zero is made active (its slack set to zero), one
    /// whose dual it would take below zero inactive (its dual set to zero), and
    /// the step taken again, [`REPAIRS`] times at most. Returned only
    /// where the result meets the optimality conditions ([`Newton::optimal`]);
    /// `None` otherwise, or where the system could not be factored.
    pub fn step(&mut self, data: Data, (x, z, s): (&[f64], &[f64], &[f64])) -> Option<Solution> {
        let natural = self.scalings(z, s)?;
        let (n, m) = (self.n, self.cones.m);
        // the optimality conditions' residuals at the previous solution
        let (px, atz, ax) = (
            self.sym_p(data.pv, x),
            self.a_t(data.av, z),
            self.a_x(data.av, x),
        );
        let mut residual: Vec<f64> = (0..n).map(|i| -(px[i] + data.q[i] + atz[i])).collect();
        residual.extend((0..m).map(|r| data.b[r] - ax[r] - s[r]));
        let mut rows = vec![Row::Free; m];
        for _ in 0..=REPAIRS {
            let (w, av_held) = self.with_rows(&natural, data.av, &rows);
            let rhs = self.with_rows_rhs(data.av, &residual, (z, s), &rows);
            self.factor(data.pv, &av_held, &w)?;
            let d = self.refined(data.pv, &av_held, &w, &rhs);
            let xn: Vec<f64> = (0..n).map(|i| x[i] + d[i]).collect();
            let zn: Vec<f64> = (0..m).map(|r| z[r] + d[n + r]).collect();
            let axn = self.a_x(data.av, &xn);
            let sn: Vec<f64> = (0..m).map(|r| data.b[r] - axn[r]).collect();
            if !self.repair(&mut rows, &sn, &zn) {
                let mut sn = sn;
                sn[..self.cones.nzero].fill(0.0);
                let sol = Solution {
                    x: xn,
                    z: zn,
                    s: sn,
                };
                return self.optimal(data, &sol, &axn).then_some(sol);
            }
        }
        None
    }

    /// Whether `sol` meets the subproblem's optimality conditions to the
    /// interior-point solver's own tolerances: stationarity, the
    /// equalities, slacks and duals in their cones, and the duality gap.
    /// `ax` is `A x`.
    fn optimal(&self, data: Data, sol: &Solution, ax: &[f64]) -> bool {
        let (px, atz) = (self.sym_p(data.pv, &sol.x), self.a_t(data.av, &sol.z));
        let (qn, bn) = (inf_norm(data.q), inf_norm(data.b));
        let dual = (0..self.n).fold(0.0f64, |m, i| m.max((px[i] + data.q[i] + atz[i]).abs()));
        let equal = (0..self.cones.nzero).fold(0.0f64, |m, r| m.max((data.b[r] - ax[r]).abs()));
        let xpx: f64 = sol.x.iter().zip(&px).map(|(a, b)| a * b).sum();
        let qx: f64 = sol.x.iter().zip(data.q).map(|(a, b)| a * b).sum();
        let primal_obj = 0.5 * xpx + qx;
        let gap: f64 = sol
            .s
            .iter()
            .zip(&sol.z)
            .skip(self.cones.nzero)
            .map(|(a, b)| a * b)
            .sum();
        dual <= FEAS_TOL * (1.0 + qn)
            && equal <= FEAS_TOL * (1.0 + bn)
            && self.in_cones(&sol.z)
            && self.in_cones(&sol.s)
            && gap.abs() <= GAP_TOL * (1.0 + primal_obj.abs())
    }

    /// The right-hand side `residual` with the rows' sides imposed: an
    /// active row's slack step is `-s` (it is met with equality), a held
    /// row's dual step `-z`, its column of `A'` moved to the right.
    fn with_rows_rhs(
        &self,
        av: &[f64],
        residual: &[f64],
        (z, s): (&[f64], &[f64]),
        rows: &[Row],
    ) -> Vec<f64> {
        let n = self.n;
        let mut rhs = residual.to_vec();
        let z_held: Vec<f64> = (0..self.cones.m)
            .map(|r| if rows[r] == Row::Held { z[r] } else { 0.0 })
            .collect();
        for (ri, zh) in rhs[..n].iter_mut().zip(self.a_t(av, &z_held)) {
            *ri += zh;
        }
        for (r, row) in rows.iter().enumerate() {
            match row {
                Row::Free => {}
                Row::Active => rhs[n + r] += s[r],
                Row::Held => rhs[n + r] = z[r],
            }
        }
        rhs
    }

    /// Move the nonnegative rows whose slack (dual) the step took below
    /// zero to the active (inactive) side, and those it left with both
    /// away from zero to the side of the larger dual (slack); whether any
    /// moved.
    fn repair(&self, rows: &mut [Row], sn: &[f64], zn: &[f64]) -> bool {
        let mut moved = false;
        for r in self.cones.nzero..self.cones.soc0() {
            let to = if sn[r] < -CONE_TOL {
                Row::Active
            } else if zn[r] < -CONE_TOL {
                Row::Held
            } else if (sn[r] * zn[r]).abs() > COMP_TOL {
                // both left zero behind: the larger decides the side
                if zn[r] >= sn[r] {
                    Row::Active
                } else {
                    Row::Held
                }
            } else {
                continue;
            };
            if rows[r] != to {
                rows[r] = to;
                moved = true;
            }
        }
        moved
    }

    /// The scalings and `A`'s values with the rows' sides imposed: an
    /// active row's slack step is fixed (`W^2 = 0`), so is a held row's
    /// dual step (its entries of `A` removed, `W^2 = 1`).
    fn with_rows(
        &self,
        natural: &[[f64; 3]],
        av: &[f64],
        rows: &[Row],
    ) -> (Vec<[f64; 3]>, Vec<f64>) {
        let mut w = natural.to_vec();
        let mut av_held = av.to_vec();
        for (r, row) in rows.iter().enumerate() {
            match row {
                Row::Free => {}
                Row::Active => w[r] = [0.0; 3],
                Row::Held => w[r] = [1.0, 0.0, 0.0],
            }
        }
        if rows.contains(&Row::Held) {
            for (i, v) in av_held.iter_mut().enumerate() {
                if rows[self.a.rowval[i]] == Row::Held {
                    *v = 0.0;
                }
            }
        }
        (w, av_held)
    }

    /// Per row, its block of `W^2` (`ds = -W^2 dz`): zero on the zero
    /// cone, `s / z` on nonnegative rows (each at least [`INTERIOR`]: a
    /// Newton step's solution has rows on their cones' boundary), the 3x3
    /// Nesterov-Todd block on a second-order cone (stored per row as that
    /// row's line of it).
    fn scalings(&self, z: &[f64], s: &[f64]) -> Option<Vec<[f64; 3]>> {
        let c = self.cones;
        let mut w = vec![[0.0; 3]; c.m];
        for r in c.nzero..c.soc0() {
            w[r][0] = s[r].max(INTERIOR) / z[r].max(INTERIOR);
        }
        for k in 0..c.nsoc {
            let r0 = c.soc0() + 3 * k;
            let push = |v: &[f64]| [v[0] + INTERIOR, v[1], v[2]];
            let sq = nt_square(&push(&s[r0..r0 + 3]), &push(&z[r0..r0 + 3]))?;
            w[r0..r0 + 3].copy_from_slice(&sq);
        }
        Some(w)
    }

    /// Factor the regularized system for `P`, `A` and the scalings `w`.
    fn factor(&mut self, pv: &[f64], av: &[f64], w: &[[f64; 3]]) -> Option<()> {
        let vals = &mut self.vals;
        vals.fill(0.0);
        for (i, &k) in self.from_p.iter().enumerate() {
            vals[k] += pv[i];
        }
        for &k in &self.x_diag {
            vals[k] += REGULARIZE;
        }
        for (i, &k) in self.from_a.iter().enumerate() {
            vals[k] = av[i];
        }
        let soc0 = self.cones.soc0();
        for (r, entries) in self.z_block.iter().enumerate() {
            let r0 = self.cones.block_start(r);
            for (j, &k) in entries.iter().enumerate() {
                // entry (r0 + j, r) of -W^2
                let v = if r >= soc0 {
                    w[r0 + j][r - r0]
                } else {
                    w[r][0]
                };
                vals[k] = -v - if r0 + j == r { REGULARIZE } else { 0.0 };
            }
        }
        self.fact.update_values(&self.every, &self.vals);
        self.fact.refactor().ok()
    }

    /// The system's solution for `rhs`, refined against the unregularized
    /// system.
    fn refined(&mut self, pv: &[f64], av: &[f64], w: &[[f64; 3]], rhs: &[f64]) -> Vec<f64> {
        let mut d = rhs.to_vec();
        self.fact.solve(&mut d);
        let scale = inf_norm(rhs).max(1e-300);
        for _ in 0..REFINE {
            let kd = self.apply(pv, av, w, &d);
            let mut r: Vec<f64> = rhs.iter().zip(&kd).map(|(a, b)| a - b).collect();
            if inf_norm(&r) <= 1e-14 * scale {
                break;
            }
            self.fact.solve(&mut r);
            for (di, ri) in d.iter_mut().zip(&r) {
                *di += ri;
            }
        }
        d
    }

    /// The unregularized system times `d`.
    fn apply(&self, pv: &[f64], av: &[f64], w: &[[f64; 3]], d: &[f64]) -> Vec<f64> {
        let (dx, dz) = d.split_at(self.n);
        let px = self.sym_p(pv, dx);
        let atz = self.a_t(av, dz);
        let ax = self.a_x(av, dx);
        let wz = self.w_times(w, dz);
        let mut out: Vec<f64> = (0..self.n).map(|i| px[i] + atz[i]).collect();
        out.extend((0..self.cones.m).map(|r| ax[r] - wz[r]));
        out
    }

    /// `W^2 dz`.
    fn w_times(&self, w: &[[f64; 3]], dz: &[f64]) -> Vec<f64> {
        let soc0 = self.cones.soc0();
        (0..self.cones.m)
            .map(|r| {
                if r < soc0 {
                    w[r][0] * dz[r]
                } else {
                    let r0 = self.cones.block_start(r);
                    (0..3).map(|j| w[r][j] * dz[r0 + j]).sum()
                }
            })
            .collect()
    }

    /// `P x` from `P`'s upper triangle.
    fn sym_p(&self, pv: &[f64], x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.n];
        for c in 0..self.n {
            for i in self.p.colptr[c]..self.p.colptr[c + 1] {
                let r = self.p.rowval[i];
                y[r] += pv[i] * x[c];
                if r != c {
                    y[c] += pv[i] * x[r];
                }
            }
        }
        y
    }

    /// `A x`.
    fn a_x(&self, av: &[f64], x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.cones.m];
        for c in 0..self.a.n {
            for i in self.a.colptr[c]..self.a.colptr[c + 1] {
                y[self.a.rowval[i]] += av[i] * x[c];
            }
        }
        y
    }

    /// `A' z`.
    fn a_t(&self, av: &[f64], z: &[f64]) -> Vec<f64> {
        (0..self.a.n)
            .map(|c| {
                (self.a.colptr[c]..self.a.colptr[c + 1])
                    .map(|i| av[i] * z[self.a.rowval[i]])
                    .sum()
            })
            .collect()
    }

    /// Whether `v`'s cone rows (all but the zero cone's) lie in their cones.
    fn in_cones(&self, v: &[f64]) -> bool {
        let c = self.cones;
        let nonneg = v[c.nzero..c.soc0()].iter().all(|&x| x >= -CONE_TOL);
        let soc = (0..c.nsoc).all(|k| {
            let r0 = c.soc0() + 3 * k;
            v[r0] >= v[r0 + 1].hypot(v[r0 + 2]) - CONE_TOL
        });
        nonneg && soc
    }
}

/// The largest magnitude in `v` (0 if empty).
fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// The Nesterov-Todd scaling's square `W^2` (with `W^2 z = s`) of a
/// three-row second-order cone at the interior pair `(s, z)`, as its three
/// lines; `None` where either is on or outside the cone's boundary.
fn nt_square(s: &[f64], z: &[f64]) -> Option<[[f64; 3]; 3]> {
    let jdot = |a: &[f64], b: &[f64]| a[0] * b[0] - a[1] * b[1] - a[2] * b[2];
    let (ss, zz) = (jdot(s, s), jdot(z, z));
    if !(ss > 0.0 && zz > 0.0 && s[0] > 0.0 && z[0] > 0.0) {
        return None;
    }
    let sb: Vec<f64> = s.iter().map(|v| v / ss.sqrt()).collect();
    let zb: Vec<f64> = z.iter().map(|v| v / zz.sqrt()).collect();
    let dot: f64 = sb.iter().zip(&zb).map(|(a, b)| a * b).sum();
    let gamma = ((1.0 + dot) / 2.0).sqrt();
    let jz = [zb[0], -zb[1], -zb[2]];
    let wb: Vec<f64> = (0..3).map(|i| (sb[i] + jz[i]) / (2.0 * gamma)).collect();
    // W^2 = eta^2 (2 wb wb' - J): the hyperbolic rotation taking the
    // normalized z to the normalized s, scaled
    let eta2 = (ss / zz).sqrt();
    let j = [1.0, -1.0, -1.0];
    let mut out = [[0.0; 3]; 3];
    for (i, line) in out.iter_mut().enumerate() {
        for (k, v) in line.iter_mut().enumerate() {
            *v = eta2 * (2.0 * wb[i] * wb[k] - if i == k { j[i] } else { 0.0 });
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SupportedConeT};
    use proptest::prelude::*;

    /// A small subproblem: `P` (upper triangle), `A`, and its cones.
    struct Small {
        p: CscMatrix<f64>,
        a: CscMatrix<f64>,
        cones: Cones,
    }

    impl Small {
        /// min 1/2 x'Px + q'x over x in R^3 with x0 + x1 + x2 = b0 and
        /// the box lo <= x <= hi (b1..b3 = -lo, b4..b6 = hi); with `cone`
        /// also |(x0, x1)| <= b7 (a second-order cone of three rows).
        fn new(cone: bool) -> Small {
            let p = CscMatrix::new(
                3,
                3,
                vec![0, 1, 3, 4],
                vec![0, 0, 1, 2],
                vec![1.0, 0.5, 1.0, 1.0],
            );
            let (mut colptr, mut rowval, mut nzval) = (vec![0], vec![], vec![]);
            for c in 0..3 {
                rowval.extend([0, 1 + c, 4 + c]);
                nzval.extend([1.0, -1.0, 1.0]);
                if cone && c < 2 {
                    rowval.push(8 + c);
                    nzval.push(-1.0);
                }
                colptr.push(rowval.len());
            }
            let m = if cone { 10 } else { 7 };
            let a = CscMatrix::new(m, 3, colptr, rowval, nzval);
            let cones = Cones {
                nzero: 1,
                nsoc: usize::from(cone),
                m,
            };
            Small { p, a, cones }
        }

        /// Clarabel's solution for `q` and `b`, if it reaches full
        /// accuracy (some random moves it solves only to `AlmostSolved`).
        fn clarabel(&self, q: &[f64], b: &[f64]) -> Option<Solution> {
            let mut cones = vec![
                SupportedConeT::ZeroConeT(1),
                SupportedConeT::NonnegativeConeT(6),
            ];
            if self.cones.nsoc == 1 {
                cones.push(SupportedConeT::SecondOrderConeT(3));
            }
            let set = DefaultSettingsBuilder::default()
                .verbose(false)
                .build()
                .unwrap();
            let mut sv = DefaultSolver::new(&self.p, q, &self.a, b, &cones, set).unwrap();
            sv.solve();
            let sol = &sv.solution;
            (sol.status == clarabel::solver::SolverStatus::Solved).then(|| Solution {
                x: sol.x.clone(),
                z: sol.z.clone(),
                s: sol.s.clone(),
            })
        }

        /// The Newton step to `q`, `b` from `from`.
        fn newton(&self, q: &[f64], b: &[f64], from: &Solution) -> Option<Solution> {
            let mut nt = Newton::new(self.p.clone(), self.a.clone(), self.cones).unwrap();
            let data = Data {
                pv: &self.p.nzval,
                av: &self.a.nzval,
                q,
                b,
            };
            nt.step(data, (&from.x, &from.z, &from.s))
        }
    }

    fn assert_same(got: &Solution, want: &Solution, tol: f64) {
        for (i, (g, w)) in got.x.iter().zip(&want.x).enumerate() {
            assert!((g - w).abs() < tol, "x{i}: {g} against {w}");
        }
        for (r, (g, w)) in got.z.iter().zip(&want.z).enumerate() {
            assert!((g - w).abs() < tol, "z{r}: {g} against {w}");
        }
    }

    const Q: [f64; 3] = [-2.0, 1.0, -0.3];

    /// The equality's right side, `-lo` and `hi` of [`Small`]'s box.
    const B0: [f64; 7] = [1.0, 0.5, 0.5, 0.5, 1.2, 1.5, 1.5];

    #[test]
    fn a_moved_right_hand_side_is_solved_in_one_step_where_the_active_set_holds() {
        let small = Small::new(false);
        // x1 at its lower bound -0.5 and x0 at its upper bound 1.2
        let b0 = B0;
        let b1 = [1.05, 0.52, 0.5, 0.5, 1.19, 1.5, 1.5];
        let from = small.clarabel(&Q, &b0).expect("solved");
        let got = small.newton(&Q, &b1, &from).expect("the active set holds");
        assert_same(&got, &small.clarabel(&Q, &b1).expect("solved"), 1e-6);
    }

    #[test]
    fn a_bound_that_leaves_the_active_set_is_repaired() {
        let small = Small::new(false);
        let b0 = B0;
        // x0's upper bound moves beyond the unconstrained optimum's reach
        let b1 = [1.0, 0.5, 0.5, 0.5, 3.0, 1.5, 1.5];
        let from = small.clarabel(&Q, &b0).expect("solved");
        let want = small.clarabel(&Q, &b1).expect("solved");
        assert!(from.z[4] > 1e-3 && want.z[4] < 1e-6, "the bound leaves");
        let got = small.newton(&Q, &b1, &from).expect("one repair");
        assert_same(&got, &want, 1e-6);
    }

    /// Small random moves of `b` and `q`, from seed `seed`.
    fn moves(seed: u64, count: usize) -> Vec<(Vec<f64>, Vec<f64>)> {
        let mut state = seed;
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        (0..count)
            .map(|_| {
                let db = (0..7).map(|_| 0.1 * next()).collect();
                let dq = (0..3).map(|_| 0.2 * next()).collect();
                (db, dq)
            })
            .collect()
    }

    #[test]
    fn most_small_moves_are_solved_in_a_step_and_all_exactly() {
        let small = Small::new(false);
        let b0 = B0;
        let from = small.clarabel(&Q, &b0).expect("solved");
        let mut taken = 0;
        for (db, dq) in moves(7, 50) {
            let b1: Vec<f64> = b0.iter().zip(&db).map(|(a, d)| a + d).collect();
            let q1: Vec<f64> = Q.iter().zip(&dq).map(|(a, d)| a + d).collect();
            if let Some(got) = small.newton(&q1, &b1, &from) {
                assert_same(&got, &small.clarabel(&q1, &b1).expect("solved"), 1e-6);
                taken += 1;
            }
        }
        assert!(taken >= 40, "{taken} of 50 taken");
    }

    proptest! {
        /// Whatever the step returns is the subproblem's solution: the
        /// same optimal value as Clarabel's (the solution itself need not
        /// be unique), and it declines rather than return anything else.
        #[test]
        fn whatever_the_step_returns_is_optimal(
            db in proptest::collection::vec(-0.6f64..0.6, 7),
            dq in proptest::collection::vec(-1.5f64..1.5, 3),
            cone in any::<bool>(),
        ) {
            let small = Small::new(cone);
            let mut b0 = B0.to_vec();
            if cone {
                b0.extend([1.0, 0.0, 0.0]);
            }
            let from = small.clarabel(&Q, &b0).expect("solved");
            let mut b1 = b0.clone();
            for (i, d) in db.iter().enumerate() {
                // keep the box nonempty: lo = -b[1..4] <= hi = b[4..7]
                b1[i] += if (1..7).contains(&i) { d.abs() } else { *d };
            }
            let q1: Vec<f64> = Q.iter().zip(&dq).map(|(a, b)| a + b).collect();
            // the reference only where Clarabel reaches full accuracy
            let Some(want) = small.clarabel(&q1, &b1) else {
                return Ok(());
            };
            if let Some(got) = small.newton(&q1, &b1, &from) {
                let value = |x: &[f64]| {
                    let px = [x[0] + 0.5 * x[1], 0.5 * x[0] + x[1], x[2]];
                    (0..3).map(|i| 0.5 * x[i] * px[i] + q1[i] * x[i]).sum::<f64>()
                };
                let (g, w) = (value(&got.x), value(&want.x));
                prop_assert!((g - w).abs() <= 1e-6 * (1.0 + w.abs()), "{g} against {w}");
                let ax: Vec<f64> = (0..small.cones.m).map(|r| {
                    (0..3).map(|c| {
                        (small.a.colptr[c]..small.a.colptr[c + 1])
                            .filter(|&i| small.a.rowval[i] == r)
                            .map(|i| small.a.nzval[i] * got.x[c])
                            .sum::<f64>()
                    }).sum()
                }).collect();
                prop_assert!((ax[0] - b1[0]).abs() < 1e-7, "the equality");
                for r in 1..7 {
                    prop_assert!(ax[r] <= b1[r] + 1e-7, "row {r}: {} > {}", ax[r], b1[r]);
                }
            }
        }
    }

    #[test]
    fn the_nt_square_maps_the_dual_to_the_slack() {
        let (s, z) = ([2.0, 0.5, -1.0], [1.5, -0.3, 0.4]);
        let w = nt_square(&s, &z).expect("interior");
        for i in 0..3 {
            let wz: f64 = (0..3).map(|k| w[i][k] * z[k]).sum();
            assert!((wz - s[i]).abs() < 1e-12, "{i}: {wz} against {}", s[i]);
            for k in 0..3 {
                assert!((w[i][k] - w[k][i]).abs() < 1e-12);
            }
        }
    }
}
