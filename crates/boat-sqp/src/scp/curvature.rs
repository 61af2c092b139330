//! The curvature the linear model of the dynamics lacks: per knot, the
//! Hessian of the Lagrangian of the Euler defects, weighted by Clarabel's
//! duals of the dynamics rows, in scaled variables and clipped to be
//! positive semidefinite (so the subproblem stays convex).
//!
//! Owns: [`knot_hessian`] and its finite differences of the analytic
//! Jacobians. Touches no subproblem data: the assembly places the blocks.

use boat_dynamics::{model::dynamics_and_jacobians, Control, State, NX};
use nalgebra::{SMatrix, SymmetricEigen};

use super::context::Ctx;
use crate::scenario::Problem;

/// One knot's `(x, u)` block of the Hessian.
pub(super) type Block = SMatrix<f64, 8, 8>;

/// The clipped Hessian block of step `k` from the dynamics duals `z` (the
/// duals of the subproblem's equality rows: the start, then the defects).
///
/// `H_k = sum_i z_ki d2 c_ki` with `c = x[k+1]/s - (x[k] + dt f)/s`, in
/// scaled variables.
pub(super) fn knot_hessian(ctx: &Ctx, xs: &[State], us: &[Control], k: usize, z: &[f64]) -> Block {
    let p = ctx.p;
    let (sx, dt) = (ctx.sc.sx, p.dt());
    let scale8 = ctx.sc.knot();
    let mut w = [0.0; NX];
    for i in 0..NX {
        w[i] = -z[NX + k * NX + i] * dt / sx[i];
    }
    let raw = weighted_hessian(p, &xs[k], &us[k], k as f64 * dt, &w);
    let mut scaled = raw;
    for r in 0..8 {
        for c in 0..8 {
            scaled[(r, c)] *= scale8[r] * scale8[c];
        }
    }
    clip_psd(scaled)
}

/// Second derivatives of `f_i` over `(x, u)` by central differences of the
/// analytic Jacobians, combined with weights `w_i`: `sum_i w_i d2 f_i`.
fn weighted_hessian(p: &Problem, x: &State, u: &Control, t: f64, w: &[f64; NX]) -> Block {
    let sc = &p.scenario;
    let mut h = Block::zeros();
    for j in 0..8 {
        let step = if j < NX {
            1e-6 * x[j].abs().max(1.0)
        } else if j == NX {
            1e-6 * u[0].abs().max(1e3)
        } else {
            1e-6
        };
        let (mut xp, mut xm, mut up, mut um) = (*x, *x, *u, *u);
        if j < NX {
            xp[j] += step;
            xm[j] -= step;
        } else {
            up[j - NX] += step;
            um[j - NX] -= step;
        }
        let (_, ap, bp) = dynamics_and_jacobians(&sc.boat, &sc.current, &xp, &up, t);
        let (_, am, bm) = dynamics_and_jacobians(&sc.boat, &sc.current, &xm, &um, t);
        for i in 0..NX {
            if w[i] == 0.0 {
                continue;
            }
            for c in 0..8 {
                let d = if c < NX {
                    ap[(i, c)] - am[(i, c)]
                } else {
                    bp[(i, c - NX)] - bm[(i, c - NX)]
                };
                h[(c, j)] += w[i] * d / (2.0 * step);
            }
        }
    }
    (h + h.transpose()) * 0.5
}

/// The nearest positive semidefinite matrix: negative eigenvalues set to 0.
fn clip_psd(h: Block) -> Block {
    let eig = SymmetricEigen::new(h);
    let mut d = eig.eigenvalues;
    for v in d.iter_mut() {
        *v = v.max(0.0);
    }
    eig.eigenvectors * Block::from_diagonal(&d) * eig.eigenvectors.transpose()
}
