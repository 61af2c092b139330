//! Clarabel behind one call: solve a [`Qp`], reusing the factorization
//! structure of the previous subproblem when the sparsity pattern is the
//! same, with iterative refinement only where it is needed; re-solve one
//! whose linear terms alone moved by a Newton step from the last solution
//! where that step is optimal ([`newton`]).
//!
//! Owns: [`QpSolver`] (the cached Clarabel solver, the patterns it was
//! built for and the Newton step's structure) and [`QpSolution`]. Knows
//! nothing of SCP: it neither builds nor judges subproblems.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

mod newton;

use newton::{Cones, Data, Newton, Solution};

use super::subproblem::Qp;
use crate::sparse::Pattern;

/// The Clarabel solver with the structure it was built for.
struct Cached {
    p_pat: Pattern,
    a_pat: Pattern,
    solver: DefaultSolver<f64>,
    /// The Newton re-solve's structure, built on its first use.
    newton: Option<Newton>,
}

/// Clarabel's answer to one subproblem.
pub(super) struct QpSolution {
    pub status: SolverStatus,
    /// Primal solution (scaled variables).
    pub x: Vec<f64>,
    /// Duals of the rows.
    pub z: Vec<f64>,
    /// Slacks of the rows.
    pub s: Vec<f64>,
    /// Seconds spent.
    pub time: f64,
}

impl QpSolution {
    /// Whether the solution can be used as a step.
    pub fn usable(&self) -> bool {
        matches!(
            self.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        )
    }
}

/// The subproblem solver of one run; it keeps Clarabel between iterations.
#[derive(Default)]
pub(super) struct QpSolver {
    cache: Option<Cached>,
    /// Re-solves ([`QpSolver::resolve`]) taken by the Newton step.
    pub stepped: usize,
}

impl QpSolver {
    /// Forget the cached structure: the next solve sets Clarabel up anew.
    pub fn reset(&mut self) {
        self.cache = None;
    }

    /// Solve `qp` within `time_left` seconds.
    pub fn solve(&mut self, qp: &Qp, time_left: f64) -> Result<QpSolution, String> {
        let t0 = Instant::now();
        // Far from the origin the scaled positions reach 1e5 and the solution
        // needs every digit (shifted by 1e6 m, the defects stall at 1e-4 m
        // without refinement).
        let refine = qp.b.iter().fold(0.0f64, |m, v| m.max(v.abs())) > 1e4;
        if self.reusable(qp) {
            self.update(qp, time_left, refine)?;
        } else {
            self.setup(qp, time_left, refine)?;
        }
        let c = self.cache.as_mut().ok_or("cache vanished")?;
        c.solver.solve();
        // without refinement a badly conditioned KKT system (coordinates far
        // from the origin, say) can stall the interior-point method short of
        // full accuracy: solve once more with it
        if !c.solver.settings().iterative_refinement_enable
            && !matches!(
                c.solver.solution.status,
                SolverStatus::Solved | SolverStatus::MaxTime | SolverStatus::CallbackTerminated
            )
        {
            let mut s = c.solver.settings().clone();
            s.iterative_refinement_enable = true;
            s.time_limit = (time_left - t0.elapsed().as_secs_f64()).max(1e-3);
            c.solver
                .update_settings(s)
                .map_err(|e| format!("clarabel settings: {e:?}"))?;
            c.solver.solve();
        }
        let sol = &c.solver.solution;
        Ok(QpSolution {
            status: sol.status,
            x: sol.x.clone(),
            z: sol.z.clone(),
            s: sol.s.clone(),
            time: t0.elapsed().as_secs_f64(),
        })
    }

    /// Solve `qp`, which differs from the subproblem last solved (whose
    /// solution is `from`) only in `q` and `b`: by a Newton step from
    /// `from` where its result meets the optimality conditions
    /// ([`newton`]), by Clarabel otherwise.
    pub fn resolve(
        &mut self,
        qp: &Qp,
        from: &QpSolution,
        time_left: f64,
    ) -> Result<QpSolution, String> {
        let t0 = Instant::now();
        if from.usable() && self.reusable(qp) {
            if let Some(sol) = self.newton_step(qp, from)? {
                self.stepped += 1;
                return Ok(QpSolution {
                    status: SolverStatus::Solved,
                    x: sol.x,
                    z: sol.z,
                    s: sol.s,
                    time: t0.elapsed().as_secs_f64(),
                });
            }
        }
        let mut sol = self.solve(qp, time_left)?;
        sol.time = t0.elapsed().as_secs_f64();
        Ok(sol)
    }

    /// The Newton step of [`QpSolver::resolve`], if its result is optimal
    /// (none where the step's system cannot be set up).
    fn newton_step(&mut self, qp: &Qp, from: &QpSolution) -> Result<Option<Solution>, String> {
        let c = self.cache.as_mut().ok_or("cache vanished")?;
        let cones = Cones {
            nzero: qp.nzero,
            nsoc: qp.nsoc,
            m: qp.nrows,
        };
        if !c.newton.as_ref().is_some_and(|n| n.serves(cones)) {
            // a structure QDLDL refuses only costs the step: Clarabel solves
            let (p, a) = (c.p_pat.matrix(&qp.p), c.a_pat.matrix(&qp.a));
            c.newton = Newton::new(p, a, cones).ok();
        }
        let Some(newton) = c.newton.as_mut() else {
            return Ok(None);
        };
        let (pv, av) = (c.p_pat.values(&qp.p), c.a_pat.values(&qp.a));
        let data = Data {
            pv: &pv,
            av: &av,
            q: &qp.q,
            b: &qp.b,
        };
        Ok(newton.step(data, (&from.x, &from.z, &from.s)))
    }

    /// Whether the cached solver was built for `qp`'s structure.
    fn reusable(&self, qp: &Qp) -> bool {
        let nvar = qp.layout.nvar;
        self.cache.as_ref().is_some_and(|c| {
            c.p_pat.matches(nvar, nvar, &qp.p) && c.a_pat.matches(qp.nrows, nvar, &qp.a)
        })
    }

    /// New data and limits for the cached solver.
    fn update(&mut self, qp: &Qp, time_left: f64, refine: bool) -> Result<(), String> {
        let c = self.cache.as_mut().ok_or("cache vanished")?;
        let pv = c.p_pat.values(&qp.p);
        let av = c.a_pat.values(&qp.a);
        c.solver
            .update_data(&pv, &qp.q, &av, &qp.b)
            .map_err(|e| format!("clarabel update: {e:?}"))?;
        let mut s = c.solver.settings().clone();
        s.time_limit = time_left.max(1e-3);
        s.iterative_refinement_enable = refine;
        c.solver
            .update_settings(s)
            .map_err(|e| format!("clarabel settings: {e:?}"))
    }

    /// A new Clarabel solver for `qp`'s structure.
    fn setup(&mut self, qp: &Qp, time_left: f64, refine: bool) -> Result<(), String> {
        let (nvar, m) = (qp.layout.nvar, qp.nrows);
        let p_pat = Pattern::new(nvar, nvar, &qp.p);
        let a_pat = Pattern::new(m, nvar, &qp.a);
        let pm: CscMatrix<f64> = p_pat.matrix(&qp.p);
        let am: CscMatrix<f64> = a_pat.matrix(&qp.a);
        let mut cones = vec![
            SupportedConeT::ZeroConeT(qp.nzero),
            SupportedConeT::NonnegativeConeT(m - qp.nzero - 3 * qp.nsoc),
        ];
        cones.extend((0..qp.nsoc).map(|_| SupportedConeT::SecondOrderConeT(3)));
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .time_limit(time_left.max(1e-3))
            .max_iter(200)
            // Iterative refinement of every KKT solve (one extra triangular
            // solve and one KKT product per solve) cost a third of the solve
            // time; the interior-point iterations correct an inexact Newton
            // step themselves, so it stays off unless a solve fails or the
            // data are large (see `solve`).
            .iterative_refinement_enable(refine)
            .build()
            .map_err(|e| format!("clarabel settings: {e:?}"))?;
        let solver = DefaultSolver::new(&pm, &qp.q, &am, &qp.b, &cones, settings)
            .map_err(|e| format!("clarabel setup: {e:?}"))?;
        self.cache = Some(Cached {
            p_pat,
            a_pat,
            solver,
            newton: None,
        });
        Ok(())
    }
}
