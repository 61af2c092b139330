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
use super::thrust::COASTING;
use crate::scenario::Problem;

/// One knot's `(x, u)` block of the Hessian.
pub(super) type Block = SMatrix<f64, 8, 8>;

/// The clipped Hessian block of step `k` from the dynamics duals `z` (the
/// duals of the subproblem's equality rows: the start, then the defects).
///
/// `H_k = sum_i z_ki d2 c_ki` with `c = x[k+1]/s - (x[k] + dt f)/s`, in
/// scaled variables.
pub(super) fn knot_hessian(
    ctx: &Ctx,
    xs: &[State],
    us: &[Control],
    dt: f64,
    k: usize,
    z: &[f64],
) -> Block {
    clip_psd(scaled_hessian(ctx, xs, us, dt, k, z))
}

/// The Lagrangian's Hessian block of step `k` in scaled variables, as it is
/// (indefinite in general).
fn scaled_hessian(ctx: &Ctx, xs: &[State], us: &[Control], dt: f64, k: usize, z: &[f64]) -> Block {
    let p = ctx.p;
    let sx = ctx.sc.sx;
    let scale8 = ctx.sc.knot();
    let mut w = [0.0; NX];
    for i in 0..NX {
        w[i] = -z[NX + k * NX + i] * dt / sx[i];
    }
    let t = k as f64 * dt;
    let raw = if ctx.thrust {
        super::thrust::weighted_hessian(p, &xs[k], &us[k], t, &w)
    } else {
        weighted_hessian(p, &xs[k], &us[k], t, &w)
    };
    let mut scaled = raw;
    for r in 0..8 {
        for c in 0..8 {
            scaled[(r, c)] *= scale8[r] * scale8[c];
        }
    }
    scaled
}

/// Sparsity-preserving convexification (Verschueren, Zanon, Quirynen and
/// Diehl 2017): stage blocks that are each positive semidefinite and give
/// the same quadratic form as the exact Hessian on the linearized dynamics
/// wherever its reduced Hessian is positive definite.
///
/// With `P_N = 0` and, backwards, `M_k = H_k + D_k + G_k' P_{k+1} G_k`
/// (`G_k = [A_k B_k]` the scaled forward-Euler Jacobians, `D_k` the
/// diagonal of the trust and cost terms, `diag[k]`), the input block
/// `M_uu` is made positive definite, `P_k` is its Schur complement
/// `M_xx - M_xu M_uu^-1 M_ux` and the new block is `M_k - diag(P_k, 0)`,
/// which is PSD. The telescoping sum of the `P` terms vanishes along the
/// dynamics (the start is fixed), so only the modified `M_uu` changes the
/// problem. `jac[k]` is `G_k` (the subproblem's own step Jacobians).
/// Returns the blocks less `D_k` (the part added to the trust and cost
/// terms the subproblem already has).
pub(super) fn convexified(
    ctx: &Ctx,
    xs: &[State],
    us: &[Control],
    dt: f64,
    z: &[f64],
    diag: &[[f64; 8]],
    jac: &[SMatrix<f64, 6, 8>],
) -> Vec<Block> {
    let n = ctx.p.steps();
    let mut out = vec![Block::zeros(); n];
    let mut p_next = SMatrix::<f64, 6, 6>::zeros();
    for k in (0..n).rev() {
        let g = jac[k];
        let d = Block::from_diagonal(&nalgebra::SVector::<f64, 8>::from(diag[k]));
        let mut m = scaled_hessian(ctx, xs, us, dt, k, z) + d + g.transpose() * p_next * g;
        m = (m + m.transpose()) * 0.5;
        if ctx.hold_inputs {
            hold(&mut m, held_inputs(ctx, &us[k]));
        }
        let muu = project_pd(m.fixed_view::<2, 2>(6, 6).into_owned());
        let muu_inv = muu
            .try_inverse()
            .unwrap_or_else(SMatrix::<f64, 2, 2>::zeros);
        let mxu = m.fixed_view::<6, 2>(0, 6).into_owned();
        let reduced = mxu * muu_inv * mxu.transpose();
        let p_k = m.fixed_view::<6, 6>(0, 0).into_owned() - reduced;
        let mut h = m;
        h.fixed_view_mut::<2, 2>(6, 6).copy_from(&muu);
        h.fixed_view_mut::<6, 6>(0, 0).copy_from(&reduced);
        out[k] = h - d;
        // a cost-to-go that is concave in some state direction (far from a
        // solution, where the reduced Hessian is indefinite) would grow
        // without bound backwards: curvature is added there instead, the
        // block keeping `M_xu M_uu^-1 M_ux` as its state part
        p_next = project_psd((p_k + p_k.transpose()) * 0.5);
    }
    out
}

/// The KKT residual from which the optimality phase holds the inputs at
/// their bounds out of the convexification ([`hold`]). Far from a
/// solution the inputs at a bound change from one step to the next, and
/// holding them there moved plans into other local minima (session 11,
/// from the phase's start: 5 of 41 plans up to 1.3 % costlier). Chosen on
/// the costed problems of `examples/costed.rs`, seeds 20261212 and 7: at
/// 1e-2 no plan costlier by more than 0.1 %, one 0.25 % cheaper, the
/// median residual at return 1.1e-3 -> 6.1e-4 (3e-2 and 1e-1 each left
/// one plan 0.11 % and 0.18 % costlier); checked on seeds 99 and 2027, 13
/// and 2031, 11 and 2029, 5 and 2030, where it was not chosen: none
/// costlier, three cheaper; docs/benchmarks.md, session 14.
pub(super) const HOLD_FROM: f64 = 1e-2;

/// The step ratio above which an accepted optimality step taken with a
/// small trust weight ([`CRAWL_TRUST`]) starts the hold ([`starts_hold`]).
/// A ratio near 2 is what a quadratic model gives where the merit has
/// almost no curvature along the step: the step stops where the model's
/// own curvature balances the gradient. With the trust weight near its
/// floor that curvature is the convexification's, which session 11 traced
/// to the inputs on their bounds; such a tail crawls, a step of the same
/// size each iteration, often with a residual above [`HOLD_FROM`] (on
/// seed20261212/random_0 of `examples/costed.rs` for 80 iterations).
pub(super) const CRAWL_RATIO: f64 = 1.5;

/// The trust weight, as a fraction of the settings', at or below which a
/// step's ratio above [`CRAWL_RATIO`] starts the hold: the region no
/// longer limits the step. [`CRAWL_RATIO`] and this were chosen on the
/// costed problems of `examples/costed.rs`, seeds 20261212 and 7 (1e-3
/// and 1e-5 gave the same plans; two or three such steps in a row saved
/// less), and checked on seeds 99 and 2027, 13 and 2031, 11 and 2029, 5
/// and 2030: iterations 10674 -> 10523 over the 210 problems, none
/// costlier, one 0.16 % cheaper; docs/benchmarks.md, session 16.
pub(super) const CRAWL_TRUST: f64 = 1e-3;

/// Whether an accepted optimality step starts holding the inputs on their
/// bounds out of the convexification: its relative KKT residual `kkt` is
/// at most [`HOLD_FROM`], or it crawls (its `ratio` above [`CRAWL_RATIO`]
/// with the next trust weight at most [`CRAWL_TRUST`] of the settings',
/// `trust_fraction`).
pub(super) fn starts_hold(kkt: Option<f64>, ratio: f64, trust_fraction: f64) -> bool {
    kkt.is_some_and(|r| r <= HOLD_FROM) || (ratio > CRAWL_RATIO && trust_fraction <= CRAWL_TRUST)
}

/// The fraction of a limit from which an input counts as on it.
const ON_BOUND: f64 = 1.0 - 1e-4;

/// Which of the polar inputs `(F, delta)` sit on a bound: the thrust at
/// its limit ahead or astern or, with a fuel cost, at the fuel term's kink
/// (0), and the angle at its limit. None in thrust coordinates, whose
/// limit is a cone.
fn held_inputs(ctx: &Ctx, u: &Control) -> [bool; 2] {
    if ctx.thrust {
        return [false, false];
    }
    let sc = &ctx.p.scenario;
    let lim = &sc.limits;
    let f = u[0];
    let on = |v: f64, limit: f64| v >= limit * ON_BOUND;
    let at_limit = on(f, lim.thrust) || on(-f, lim.astern());
    let kink = sc.costs.fuel > 0.0 && f.abs() <= COASTING * lim.thrust;
    let angle = on(u[1].abs(), lim.thrust_angle);
    [at_limit || kink, angle]
}

/// Take the held inputs out of one stage's recursion: their coupling to
/// the state and to the other input is dropped from `m` (their own
/// curvature stays), so the Schur complement `M_xu M_uu^-1 M_ux` covers
/// only the free inputs. Where an input stays on its bound the
/// convexification is then exact on the dynamics' null space restricted
/// to the free inputs, which is the reduced Hessian that matters there:
/// held in, an input whose curvature is only the trust weight (the thrust
/// enters the dynamics linearly and the fuel term is linear) turns its
/// coupling into a large negative cost-to-go that the projection clips,
/// pinning the state (docs/benchmarks.md, session 11's diagnosis).
fn hold(m: &mut Block, held: [bool; 2]) {
    for (j, _) in held.iter().enumerate().filter(|(_, h)| **h) {
        let c = NX + j;
        for r in (0..8).filter(|&r| r != c) {
            m[(r, c)] = 0.0;
            m[(c, r)] = 0.0;
        }
    }
}

/// The symmetric matrix with its negative eigenvalues set to zero.
fn project_psd(m: SMatrix<f64, 6, 6>) -> SMatrix<f64, 6, 6> {
    let eig = SymmetricEigen::new(m);
    let d = eig.eigenvalues.map(|v| v.max(0.0));
    eig.eigenvectors * SMatrix::<f64, 6, 6>::from_diagonal(&d) * eig.eigenvectors.transpose()
}

/// The symmetric 2x2 matrix with its eigenvalues raised to a small positive floor.
fn project_pd(m: SMatrix<f64, 2, 2>) -> SMatrix<f64, 2, 2> {
    let eig = SymmetricEigen::new((m + m.transpose()) * 0.5);
    let top = eig.eigenvalues.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let floor = 1e-3 * top;
    let d = eig.eigenvalues.map(|v| v.abs().max(floor));
    eig.eigenvectors * SMatrix::<f64, 2, 2>::from_diagonal(&d) * eig.eigenvectors.transpose()
}

/// Second derivatives of `f_i` over `(x, u)` by central differences of the
/// analytic Jacobians, combined with weights `w_i`: `sum_i w_i d2 f_i`.
fn weighted_hessian(p: &Problem, x: &State, u: &Control, t: f64, w: &[f64; NX]) -> Block {
    let sc = &p.scenario;
    let steps = [1e-6 * u[0].abs().max(1e3), 1e-6];
    weighted_second_differences(x, [u[0], u[1]], steps, w, |x, u| {
        let (_, a, b) =
            dynamics_and_jacobians(&sc.boat, &sc.current, x, &Control::new(u[0], u[1]), t);
        let mut j = SMatrix::<f64, 6, 8>::zeros();
        j.fixed_view_mut::<6, 6>(0, 0).copy_from(&a);
        j.fixed_view_mut::<6, 2>(0, 6).copy_from(&b);
        j
    })
}

/// `sum_i w_i d2 f_i` over `(x, u)` by central differences of the Jacobian
/// `jac(x, u) = [df/dx df/du]` (any input coordinates), the states stepped
/// by 1e-6 of their size (at least 1e-6) and the inputs by `steps`.
pub(super) fn weighted_second_differences(
    x: &State,
    u: [f64; 2],
    steps: [f64; 2],
    w: &[f64; NX],
    jac: impl Fn(&State, [f64; 2]) -> SMatrix<f64, 6, 8>,
) -> Block {
    let mut h = Block::zeros();
    for c in 0..8 {
        let step = if c < NX {
            1e-6 * x[c].abs().max(1.0)
        } else {
            steps[c - NX]
        };
        let (mut xp, mut xm, mut up, mut um) = (*x, *x, u, u);
        if c < NX {
            xp[c] += step;
            xm[c] -= step;
        } else {
            up[c - NX] += step;
            um[c - NX] -= step;
        }
        let d = jac(&xp, up) - jac(&xm, um);
        for i in 0..NX {
            if w[i] == 0.0 {
                continue;
            }
            for r in 0..8 {
                h[(r, c)] += w[i] * d[(i, r)] / (2.0 * step);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guess;
    use crate::scenario::Scenario;
    use crate::settings::SolverSettings;
    use boat_dynamics::discrete::euler_step_jacobians;

    /// xorshift64*, uniform in [-1, 1).
    fn uniform(state: &mut u64) -> f64 {
        *state ^= *state >> 12;
        *state ^= *state << 25;
        *state ^= *state >> 27;
        let u = (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        2.0 * u - 1.0
    }

    /// `[A_k B_k]` of the forward-Euler step `k`, in scaled variables, from
    /// the model's Jacobians (not from the subproblem's step models).
    fn scaled_jacobian(ctx: &Ctx, xs: &[State], us: &[Control], k: usize) -> SMatrix<f64, 6, 8> {
        let sc = &ctx.p.scenario;
        let dt = ctx.p.dt();
        let (_, ad, bd) =
            euler_step_jacobians(&sc.boat, &sc.current, &xs[k], &us[k], k as f64 * dt, dt);
        let s8 = ctx.sc.knot();
        let mut g = SMatrix::<f64, 6, 8>::zeros();
        for i in 0..NX {
            for j in 0..NX {
                g[(i, j)] = ad[(i, j)] * s8[j] / s8[i];
            }
            for m in 0..2 {
                g[(i, NX + m)] = bd[(i, m)] * s8[NX + m] / s8[i];
            }
        }
        g
    }

    /// Every step's scaled `[A_k B_k]`.
    fn jacobians(ctx: &Ctx, xs: &[State], us: &[Control]) -> Vec<SMatrix<f64, 6, 8>> {
        (0..ctx.p.steps())
            .map(|k| scaled_jacobian(ctx, xs, us, k))
            .collect()
    }

    /// A shipped scenario resolved, default settings and its obstacle-aware guess.
    fn fixture(name: &str) -> (crate::scenario::Problem, SolverSettings, guess::Guess) {
        let path = format!("{}/../../scenarios/{name}.json", env!("CARGO_MANIFEST_DIR"));
        let p = Scenario::from_file(path)
            .expect("scenario loads")
            .resolve()
            .expect("resolves");
        let g = guess::obstacle_aware(&p);
        (p, SolverSettings::default(), g)
    }

    fn quad(b: &Block, v: &nalgebra::SVector<f64, 8>) -> f64 {
        (v.transpose() * b * v)[(0, 0)]
    }

    /// Duals small enough (1e-2) that the reduced Hessian stays positive
    /// definite, a diagonal of 2 and the convexified blocks at `g`.
    fn small_dual_blocks(
        ctx: &Ctx,
        g: &guess::Guess,
        seed: &mut u64,
    ) -> (Vec<f64>, Block, Vec<Block>) {
        let n = ctx.p.steps();
        let z: Vec<f64> = (0..NX * (n + 1)).map(|_| 1e-2 * uniform(seed)).collect();
        let diag = vec![[2.0; 8]; n];
        let d = Block::from_diagonal(&nalgebra::SVector::<f64, 8>::from([2.0; 8]));
        let jac = jacobians(ctx, &g.states, &g.inputs);
        let blocks = convexified(ctx, &g.states, &g.inputs, ctx.p.dt(), &z, &diag, &jac);
        (z, d, blocks)
    }

    /// Every block plus `d` is finite and positive semidefinite.
    fn assert_psd(blocks: &[Block], d: &Block) {
        for (k, b) in blocks.iter().enumerate() {
            let e = SymmetricEigen::new(b + d).eigenvalues;
            let top = e.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            assert!(top.is_finite(), "block {k} is not finite");
            assert!(
                e.min() >= -1e-9 * (1.0 + top),
                "block {k}: eigenvalue {}",
                e.min()
            );
        }
    }

    /// Along the linearized dynamics from a fixed start, with random input
    /// steps (none where `held`), the blocks' quadratic form (plus `d`)
    /// equals the exact Hessian's, five times over.
    fn assert_exact_along_the_dynamics(
        (ctx, g, z): (&Ctx, &guess::Guess, &[f64]),
        blocks: &[Block],
        d: &Block,
        held: &[[bool; 2]],
        seed: &mut u64,
    ) {
        let dt = ctx.p.dt();
        for _ in 0..5 {
            let mut dx = nalgebra::SVector::<f64, 6>::zeros();
            let (mut new, mut exact) = (0.0, 0.0);
            for (k, b) in blocks.iter().enumerate() {
                let mut v = nalgebra::SVector::<f64, 8>::zeros();
                v.fixed_rows_mut::<6>(0).copy_from(&dx);
                for j in 0..2 {
                    v[NX + j] = if held[k][j] { 0.0 } else { uniform(seed) };
                }
                new += quad(&(b + d), &v);
                exact += quad(
                    &(scaled_hessian(ctx, &g.states, &g.inputs, dt, k, z) + d),
                    &v,
                );
                dx = scaled_jacobian(ctx, &g.states, &g.inputs, k) * v;
            }
            assert!(
                (new - exact).abs() <= 1e-8 * (1.0 + exact.abs()),
                "blocks {new} against exact {exact}"
            );
        }
    }

    /// With duals small enough that the reduced Hessian stays positive
    /// definite, every convexified block is PSD and the sum of the blocks'
    /// quadratic forms along the linearized dynamics (from a fixed start)
    /// equals that of the exact Hessian: nothing is lost.
    #[test]
    fn convexified_blocks_are_psd_and_exact_along_the_dynamics() {
        let (p, set, g) = fixture("distance_obstacles");
        let ctx = Ctx::new(&p, &set);
        let n = p.steps();
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let (z, d, blocks) = small_dual_blocks(&ctx, &g, &mut seed);
        assert_eq!(blocks.len(), n);
        assert_psd(&blocks, &d);
        let free = vec![[false; 2]; n];
        assert_exact_along_the_dynamics((&ctx, &g, &z), &blocks, &d, &free, &mut seed);
    }

    /// With the inputs on their bounds held out, every block stays PSD, a
    /// held input keeps no coupling to the state or to the other input
    /// (so its Schur complement puts no curvature on the state), and along
    /// the linearized dynamics with the held inputs on their bounds the
    /// blocks' form still equals the exact Hessian's.
    #[test]
    fn inputs_on_their_bounds_are_held_out_of_the_recursion() {
        let (p, set, mut g) = fixture("harbor_polygons");
        assert!(p.scenario.costs.fuel > 0.0);
        let mut ctx = Ctx::new(&p, &set);
        ctx.hold_inputs = true;
        let n = p.steps();
        let lim = p.scenario.limits;
        // thrust at its limit ahead, astern, on the fuel kink or free; the
        // angle at its limit at every fifth knot
        for (k, u) in g.inputs.iter_mut().enumerate() {
            u[0] = match k % 4 {
                0 => lim.thrust,
                1 => -lim.astern(),
                2 => 0.0,
                _ => u[0].clamp(-0.5 * lim.thrust, 0.5 * lim.thrust),
            };
            if k % 5 == 0 {
                u[1] = lim.thrust_angle;
            }
        }
        let held: Vec<[bool; 2]> = g.inputs.iter().map(|u| held_inputs(&ctx, u)).collect();
        assert!(held.iter().filter(|h| h[0]).count() >= 3 * n / 4);
        assert!(held.iter().filter(|h| h[1]).count() >= n / 5);
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let (z, d, blocks) = small_dual_blocks(&ctx, &g, &mut seed);
        assert_psd(&blocks, &d);
        for (k, b) in blocks.iter().enumerate() {
            for j in (0..2).filter(|&j| held[k][j]) {
                for r in (0..8).filter(|&r| r != NX + j) {
                    let c = b[(r, NX + j)];
                    assert!(
                        c.abs() < f64::MIN_POSITIVE,
                        "block {k}: held input {j}, row {r}: {c}"
                    );
                }
            }
        }
        assert_exact_along_the_dynamics((&ctx, &g, &z), &blocks, &d, &held, &mut seed);
    }

    /// Per-block clipping, for contrast, changes the form along the
    /// dynamics when the blocks are indefinite: large duals make them so,
    /// and the convexified blocks stay PSD there too.
    #[test]
    fn convexified_blocks_stay_psd_with_large_duals() {
        let (p, set, g) = fixture("harbor_polygons");
        let ctx = Ctx::new(&p, &set);
        let n = p.steps();
        let mut seed = 7u64;
        let z: Vec<f64> = (0..NX * (n + 1))
            .map(|_| 1e3 * uniform(&mut seed))
            .collect();
        let diag = vec![[2e-3; 8]; n];
        let d = Block::from_diagonal(&nalgebra::SVector::<f64, 8>::from([2e-3; 8]));
        let jac = jacobians(&ctx, &g.states, &g.inputs);
        let blocks = convexified(&ctx, &g.states, &g.inputs, ctx.p.dt(), &z, &diag, &jac);
        assert_psd(&blocks, &d);
    }

    /// The Lagrangian's Hessian blocks equal the second differences of
    /// `sum z_i c_i` (the dynamics rows' duals times the scaled defects)
    /// along random directions in scaled variables: the sign and the
    /// scaling of the curvature the subproblem gets are those of the rows.
    #[test]
    fn lagrangian_blocks_match_second_differences_of_the_weighted_defects() {
        let (p, set, g) = fixture("distance_obstacles");
        let ctx = Ctx::new(&p, &set);
        let n = p.steps();
        let dt = ctx.p.dt();
        let mut seed = 42u64;
        let z: Vec<f64> = (0..NX * (n + 1)).map(|_| uniform(&mut seed)).collect();
        let s8 = ctx.sc.knot();
        let weighted = |xs: &[State], us: &[Control]| -> f64 {
            let e = ctx.eval(xs, us, dt);
            let mut sum = 0.0;
            for k in 0..n {
                for i in 0..NX {
                    sum += z[NX + k * NX + i] * e.defects[k][i] / ctx.sc.sx[i];
                }
            }
            sum
        };
        for _ in 0..4 {
            let v: Vec<[f64; 8]> = (0..n)
                .map(|_| std::array::from_fn(|_| uniform(&mut seed)))
                .collect();
            let eps = 1e-3;
            let shifted = |t: f64| {
                let mut xs = g.states.clone();
                let mut us = g.inputs.clone();
                for k in 0..n {
                    for j in 0..NX {
                        xs[k][j] += t * v[k][j] * s8[j];
                    }
                    for m in 0..2 {
                        us[k][m] += t * v[k][NX + m] * s8[NX + m];
                    }
                }
                weighted(&xs, &us)
            };
            let fd = (shifted(eps) + shifted(-eps) - 2.0 * shifted(0.0)) / (eps * eps);
            let model: f64 = (0..n)
                .map(|k| {
                    let vk = nalgebra::SVector::<f64, 8>::from(v[k]);
                    quad(&scaled_hessian(&ctx, &g.states, &g.inputs, dt, k, &z), &vk)
                })
                .sum();
            assert!(
                (fd - model).abs() <= 1e-4 * (1.0 + model.abs()),
                "second differences {fd} against the blocks {model}"
            );
        }
    }
}
