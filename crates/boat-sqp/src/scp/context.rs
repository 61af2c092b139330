//! What one SCP run knows before its first iteration: the resolved problem,
//! the settings, the scaling of every variable and where each variable lives
//! in the subproblem's vector.
//!
//! Owns: [`Ctx`], [`Scaling`], [`Layout`] and the evaluation of a trajectory
//! with the run's settings ([`Ctx::eval`]). It computes nothing per
//! iteration and touches no solver state.

use boat_dynamics::{Control, State, NU, NX};

use crate::scenario::Problem;
use crate::settings::SolverSettings;
use crate::verify::{evaluate, Evaluation};

/// Scale of each state and input component: the subproblem's variables are
/// `x / sx` and `u / su`, so that the trust weight and the penalties mean
/// the same on every scenario.
#[derive(Debug, Clone, Copy)]
pub(super) struct Scaling {
    pub sx: [f64; NX],
    pub su: [f64; NU],
    /// Scale of the step length (free time): the starting `dt`.
    pub sdt: f64,
}

impl Scaling {
    /// Positions by a tenth of the trip (at least 1 m), velocities by the
    /// trip's mean speed (at least 0.5 m/s), thrust by its limit, the step
    /// length by the starting one.
    pub fn new(p: &Problem) -> Scaling {
        let s = p.start;
        let gx = p.scenario.goal[0].unwrap_or(s[0]);
        let gy = p.scenario.goal[1].unwrap_or(s[1]);
        let dist = ((gx - s[0]).powi(2) + (gy - s[1]).powi(2)).sqrt();
        let t = p.steps() as f64 * p.dt();
        let len = (dist / 10.0).max(1.0);
        let vel = (dist / t).max(0.5);
        Scaling {
            sx: [len, len, 1.0, vel, vel, 0.1],
            su: [p.scenario.limits.thrust, 1.0],
            sdt: p.dt(),
        }
    }

    /// The scales of one knot's `(x, u)` block, states first.
    pub fn knot(&self) -> [f64; 8] {
        let (sx, su) = (self.sx, self.su);
        [sx[0], sx[1], sx[2], sx[3], sx[4], sx[5], su[0], su[1]]
    }
}

/// Where each variable lives in the subproblem's vector: states, inputs,
/// positive and negative virtual controls, goal slacks (upper then lower),
/// clearance slacks, fuel epigraph variables and, with free time, the step
/// length.
#[derive(Debug, Clone, Copy)]
pub(super) struct Layout {
    pub u0: usize,
    pub vp0: usize,
    pub vn0: usize,
    pub g0: usize,
    pub s0: usize,
    pub t0: usize,
    /// The step length `dt / sdt`, when the solver chooses it.
    pub dt: Option<usize>,
    pub nvar: usize,
}

impl Layout {
    /// Whether the dynamics rows have virtual controls.
    pub fn elastic(&self) -> bool {
        self.vn0 > self.vp0
    }
}

impl Layout {
    /// The layout for `n` steps, `nobs` clearance rows, if `fuel` one
    /// epigraph variable per step and, if `free`, the step length; without
    /// `elastic` the virtual controls are left out (empty ranges).
    pub fn new(n: usize, nobs: usize, fuel: bool, free: bool, elastic: bool) -> Layout {
        let u0 = NX * (n + 1);
        let nv = if elastic { NX * n } else { 0 };
        let vp0 = u0 + NU * n;
        let vn0 = vp0 + nv;
        let g0 = vn0 + nv;
        let s0 = g0 + 2 * NX;
        let t0 = s0 + nobs;
        let end = t0 + if fuel { n } else { 0 };
        let dt = free.then_some(end);
        Layout {
            u0,
            vp0,
            vn0,
            g0,
            s0,
            t0,
            dt,
            nvar: end + usize::from(free),
        }
    }

    /// State component `i` of knot `k`.
    pub fn x(&self, k: usize, i: usize) -> usize {
        k * NX + i
    }

    /// Input component `i` of step `k`.
    pub fn u(&self, k: usize, i: usize) -> usize {
        self.u0 + k * NU + i
    }

    /// Component `j` of step `k`'s `(x, u)` block.
    pub fn knot(&self, k: usize, j: usize) -> usize {
        if j < NX {
            self.x(k, j)
        } else {
            self.u(k, j - NX)
        }
    }
}

/// Settings of one run with everything derived from the scenario.
pub(super) struct Ctx<'a> {
    pub p: &'a Problem,
    pub set: &'a SolverSettings,
    pub sc: Scaling,
    /// The clearance the linearized rows aim at: the scenario's plus twice
    /// the feasibility tolerance.
    pub target: f64,
    /// Broad phase on top of the bounding circles: a few metres beyond the clearance.
    pub margin: f64,
    /// Whether the scenario has a cost.
    pub costed: bool,
    /// Whether the subproblems' inputs are the thrust vector in the hull's
    /// frame ([`super::thrust`]), both its components scaled by the
    /// thrust limit; set by [`Ctx::use_thrust_coordinates`].
    pub thrust: bool,
    /// Whether the convexification holds the inputs on their bounds out of
    /// its recursion (`curvature::hold`); set by the optimality phase once
    /// its KKT residual is at most `curvature::HOLD_FROM` or a step crawls
    /// (`curvature::starts_hold`).
    pub hold_inputs: bool,
    /// Whether the clearance rows include the vertex clearances that tie
    /// with a polygon pair's signed distance (`rows::clearance_rows`);
    /// set when the optimality phase starts and cleared when it falls back
    /// to the feasibility phase. The rows follow from the phase's first
    /// accepted step: from its first subproblem instead,
    /// fig7_slip_docking_hull took 152 iterations instead of 117
    /// (docs/benchmarks.md, session 17).
    pub vertex_rows: bool,
}

impl<'a> Ctx<'a> {
    /// The context of a run of `p` with `set`.
    pub fn new(p: &'a Problem, set: &'a SolverSettings) -> Ctx<'a> {
        let sc = &p.scenario;
        Ctx {
            p,
            set,
            sc: Scaling::new(p),
            target: sc.clearance + 2.0 * set.feasibility_tolerance,
            margin: sc.clearance + 3.0,
            costed: sc.costs.any(),
            thrust: false,
            hold_inputs: false,
            vertex_rows: false,
        }
    }

    /// From now on the subproblems' inputs are the thrust vector.
    pub fn use_thrust_coordinates(&mut self) {
        self.thrust = true;
        self.sc.su[1] = self.sc.su[0];
    }

    /// Every residual of a trajectory with step length `dt`, recomputed
    /// with this run's settings.
    pub fn eval(&self, states: &[State], inputs: &[Control], dt: f64) -> Evaluation {
        evaluate(
            self.p,
            states,
            inputs,
            dt,
            self.set.transcription,
            self.margin,
            self.set.check_between_knots && !self.p.obstacles.is_empty(),
        )
    }
}
