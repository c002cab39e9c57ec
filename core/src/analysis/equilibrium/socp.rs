//! The equilibrium's cone programs by a primal-dual interior-point method on the normal
//! equations, whose matrix has one 6 x 6 block per pair of touching free blocks, so each
//! iteration costs a sweep over the contact points and a sparse `LDLᵀ` of size 6 x (free
//! blocks), not of size 3 x (contact points) as a general KKT solver's.
//!
//! The problem: `min -σ + ½ Σ u_jᵀ P u_j` over the contact forces `u_j` (one second-order
//! cone `u0 >= |(u1, u2)|` each: the force in friction-scaled coordinates) and the scalar
//! `σ` (the load factor, or the fraction of the load carried), subject to the equilibrium
//! rows `E u + σ a = r` and `0 <= σ <= cap` (both bounds barriers of `σ`, no extra row). Always feasible and
//! bounded as the caller sets it up (`σ = 0` stands, or is checked to), so no infeasibility
//! detection is needed. Nesterov–Todd scaling, Mehrotra predictor-corrector (Vandenberghe,
//! "The CVXOPT linear and quadratic cone program solvers", 2010). The single rank-one column
//! of `σ` enters by Sherman–Morrison, keeping the factorised matrix block-sparse.

use rayon::prelude::*;

use crate::analysis::block_ldl::BlockLdl;
use crate::analysis::pattern::BlockPattern;

/// One contact point, compactly (the sweeps over the points are memory-bound): up to two
/// free blocks (their free index) with the sign of the force on each, its position over
/// `ℓ`, and its contact's frame. Its 6 x 3 coefficients per block are [`coefficients`]
/// (which clarabel's path uses; the sweeps here use their structure instead).
#[derive(Clone, Debug)]
pub(super) struct PointColumns {
    pub(super) blocks: [u32; 2],
    pub(super) signs: [f32; 2],
    pub(super) count: u32,
    pub(super) frame: u32,
    pub(super) position: [f64; 3],
}

/// A problem for [`solve`].
pub(super) struct Problem<'a> {
    pub(super) points: &'a [PointColumns],
    /// Per contact, the force directions of the three friction-scaled components (`n / μ`,
    /// `t1`, `t2`), row-major.
    pub(super) frames: &'a [[f64; 9]],
    /// Per free block, its centroid over `ℓ`.
    pub(super) centroids: &'a [[f64; 3]],
    /// Free blocks (6 equilibrium rows each).
    pub(super) free: usize,
    /// The column of `σ` in the equilibrium rows.
    pub(super) sigma: Vec<f64>,
    /// The right-hand side of the equilibrium rows.
    pub(super) rhs: Vec<f64>,
    /// Upper bound of `σ`.
    pub(super) cap: f64,
    /// Diagonal of `P` per point (friction-scaled coordinates).
    pub(super) p: [f64; 3],
}

/// The 6 x 3 coefficients of point `p` in the rows of its `k`-th block (row-major:
/// equilibrium row `r`, force component `d` at `3 r + d`): the force `s e_d` and its moment
/// `(p - c) / ℓ x s e_d` about the block's centroid (`frames` per contact, `centroids` per free
/// block over `ℓ`).
#[inline]
pub(super) fn coefficients(
    frames: &[[f64; 9]],
    centroids: &[[f64; 3]],
    p: &PointColumns,
    k: usize,
) -> [f64; 18] {
    let f = &frames[p.frame as usize];
    let c = &centroids[p.blocks[k] as usize];
    let s = f64::from(p.signs[k]);
    let arm = [p.position[0] - c[0], p.position[1] - c[1], p.position[2] - c[2]];
    let mut out = [0.0; 18];
    for d in 0..3 {
        let e = [s * f[3 * d], s * f[3 * d + 1], s * f[3 * d + 2]];
        let m = [arm[1] * e[2] - arm[2] * e[1], arm[2] * e[0] - arm[0] * e[2], arm[0] * e[1] - arm[1] * e[0]];
        for r in 0..3 {
            out[3 * r + d] = e[r];
            out[3 * (r + 3) + d] = m[r];
        }
    }
    out
}

/// What [`solve`] found.
pub(super) struct Solution {
    /// Forces, three per point (friction-scaled coordinates).
    pub(super) u: Vec<f64>,
    pub(super) sigma: f64,
    /// Multipliers of the equilibrium rows (a virtual twist per free block).
    pub(super) y: Vec<f64>,
    pub(super) iterations: u32,
    /// Accepted on a stall (the gap stopped falling) rather than at the gap tolerance.
    pub(super) stalled: bool,
    /// The duality gap, absolute (bounds the error of σ).
    pub(super) gap: f64,
}

/// Iterations before giving up (the caller then uses the general solver).
pub(super) const ITERATIONS: u32 = 80;
/// Residuals (relative to the right-hand side) at which it stops.
const TOLERANCE: f64 = 1e-9;
/// Relative duality gap at which it stops.
const GAP_TOLERANCE: f64 = 1e-8;
/// Iterations without halving the gap that count as a stall...
const STALL: u32 = 5;
/// ... accepted when the gap is below this (σ, a fraction of the load or a load factor, to
/// about this accuracy).
const STALL_GAP: f64 = 1e-6;

/// `None` when it does not converge.
pub(super) fn solve(problem: &Problem) -> Option<Solution> {
    let m = problem.points.len();
    let rows = 6 * problem.free;
    let n = 3 * m + 1;
    let is = 3 * m;
    let cap = problem.cap;
    let pattern = Pattern::new(problem.points, problem.free);
    // Start: the cones' identity; σ inside its interval.
    let mut x = vec![0.0; n];
    let mut z = vec![0.0; 3 * m];
    for j in 0..m {
        x[3 * j] = 1.0;
        z[3 * j] = 1.0;
    }
    x[is] = (0.5 * cap).min(1.0);
    // σ's bound multipliers start centred (σ z_low = t z_high = 1).
    let (mut z_low, mut z_high) = (1.0 / x[is], 1.0 / (cap - x[is]));
    let mut y = vec![0.0; rows];
    let b_norm = problem.rhs.iter().fold(1.0_f64, |a, v| a.max(v.abs()));
    let mut factor = BlockLdl::new(&pattern.blocks);
    // Buffers of the normal matrix, reused across iterations.
    let (mut parts, mut exact, mut nz) = (Vec::new(), Vec::new(), Vec::new());
    let degree = (m + 2) as f64;
    // The smallest relative gap so far (halving counts as progress) and when it was reached.
    let mut best_gap: Option<(f64, u32)> = None;
    for iteration in 0..ITERATIONS {
        let sigma = x[is];
        let t = cap - sigma;
        // Residuals: r_p = r - E u - a σ; r_d = c + P x - Aᵀ y - z (σ: -1 - a·y - z_low + z_high).
        let ax = times(problem, &x);
        let r_p: Vec<f64> = problem.rhs.iter().zip(&ax).map(|(b, a)| b - a).collect();
        let aty = transpose_times(problem, &y);
        let mut r_d: Vec<f64> = (0..3 * m).map(|k| -aty[k] - z[k]).collect();
        for j in 0..m {
            for d in 0..3 {
                r_d[3 * j + d] += problem.p[d] * x[3 * j + d];
            }
        }
        r_d.push(-1.0 - aty[is] - z_low + z_high);
        let gap: f64 =
            x[..3 * m].iter().zip(&z).map(|(a, b)| a * b).sum::<f64>() + sigma * z_low + t * z_high;
        let rp = r_p.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let rd = r_d.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let feasible = rp <= TOLERANCE * b_norm && rd <= TOLERANCE;
        let relative_gap = gap.abs() / (1.0 + sigma.abs());
        // Converged; or stalled (the gap no longer falls) at a gap the verdicts do not feel.
        let stalled =
            best_gap.is_some_and(|(g, since)| relative_gap >= 0.5 * g && iteration >= since + STALL);
        if feasible && (relative_gap <= GAP_TOLERANCE || (stalled && relative_gap <= STALL_GAP)) {
            return Some(Solution {
                u: x[..3 * m].to_vec(),
                sigma,
                y,
                iterations: iteration,
                stalled: relative_gap > GAP_TOLERANCE,
                gap: gap.abs(),
            });
        }
        if best_gap.is_none_or(|(g, _)| relative_gap < 0.5 * g) {
            best_gap = Some((relative_gap, iteration));
        }
        let mu = gap / degree;
        // Scaling: λ = W x = W⁻¹ z per cone; σ's two bounds as half-lines.
        // (Checked first, then collected by index: a fallible parallel collect goes through
        // lists of pieces and copies them.)
        if x[..3 * m].par_chunks(3).zip(z.par_chunks(3)).any(|(x, z)| !Scaling::interior(x, z)) {
            return None;
        }
        let scaling: Vec<Scaling> =
            x[..3 * m].par_chunks(3).zip(z.par_chunks(3)).map(|(x, z)| Scaling::at(x, z)).collect();
        if !(sigma > 0.0 && t > 0.0 && z_low > 0.0 && z_high > 0.0) {
            return None;
        }
        let (w_low, w_high) = ((z_low / sigma).sqrt(), (z_high / t).sqrt());
        let g_sigma_inv = 1.0 / (w_low * w_low + w_high * w_high);
        // G = P + W², inverted per cone; M0 = E G⁻¹ Eᵀ; M = M0 + G_σ⁻¹ a aᵀ.
        let g_inverse: Vec<[f64; 9]> = scaling
            .par_iter()
            .map(|s| {
                let mut g = s.w2;
                for d in 0..3 {
                    g[4 * d] += problem.p[d];
                }
                inverse3(&g).unwrap_or([f64::NAN; 9])
            })
            .collect();
        if g_inverse.par_iter().any(|g| g[0].is_nan()) {
            return None;
        }
        let shift = pattern.values(problem, &g_inverse, &mut parts, &mut exact);
        nz.clone_from(&exact);
        for k in 0..pattern.blocks.n {
            nz[pattern.blocks.colptr[k + 1] - 1] += shift;
        }
        factor.factor(&pattern.blocks, &nz).ok()?;
        let mut m0a = problem.sigma.clone();
        factor.solve(&mut m0a);
        let am0a: f64 = problem.sigma.iter().zip(&m0a).map(|(a, b)| a * b).sum();
        let denominator = 1.0 + g_sigma_inv * am0a;
        let lambda_low = (sigma * z_low).sqrt();
        let lambda_high = (t * z_high).sqrt();
        // One Newton direction for the scaled complementarity targets `v` (cones) and
        // `(v_low, v_high)` (σ's bounds): returns (dx, dy, dz, dz_low, dz_high).
        let direction = |v: &[f64], v_low: f64, v_high: f64| {
            // h = G⁻¹ (W v - r_d).
            let mut h = vec![0.0; n];
            h[..3 * m].par_chunks_mut(3).enumerate().for_each(|(j, h)| {
                let wv = scaling[j].w_times(&v[3 * j..3 * j + 3]);
                let rhs = [wv[0] - r_d[3 * j], wv[1] - r_d[3 * j + 1], wv[2] - r_d[3 * j + 2]];
                h.copy_from_slice(&mat3(&g_inverse[j], &rhs));
            });
            h[is] = g_sigma_inv * (w_low * v_low - w_high * v_high - r_d[is]);
            let ah = times(problem, &h);
            let r: Vec<f64> = r_p.iter().zip(&ah).map(|(a, b)| a - b).collect();
            // M dy = r by the factorised M0 and Sherman–Morrison, refined against the exact
            // product (the factorisation carries a diagonal shift, and M grows
            // ill-conditioned as the iterates approach the cones' boundaries).
            let solve_m = |r: &[f64]| -> Vec<f64> {
                let mut m0r = r.to_vec();
                factor.solve(&mut m0r);
                let am0r: f64 = problem.sigma.iter().zip(&m0r).map(|(a, b)| a * b).sum();
                let scale = g_sigma_inv * am0r / denominator;
                m0r.iter().zip(&m0a).map(|(a, b)| a - scale * b).collect::<Vec<f64>>()
            };
            let mut dy = solve_m(&r);
            let r_norm = r.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            for _ in 0..REFINEMENT {
                // M dy exactly: the assembled (unshifted) M0 and σ's rank-one term.
                let ady: f64 = problem.sigma.iter().zip(&dy).map(|(a, b)| a * b).sum();
                let mut mdy = pattern.times(&exact, &dy);
                for (o, a) in mdy.iter_mut().zip(&problem.sigma) {
                    *o += g_sigma_inv * ady * a;
                }
                let residual: Vec<f64> = r.iter().zip(&mdy).map(|(a, b)| a - b).collect();
                if residual.iter().fold(0.0_f64, |a, v| a.max(v.abs())) <= 1e-14 * r_norm.max(1e-300) {
                    break;
                }
                let correction = solve_m(&residual);
                for (d, c) in dy.iter_mut().zip(&correction) {
                    *d += c;
                }
            }
            // dx = G⁻¹ Aᵀ dy + h; dz from the dual equation Aᵀ dy + dz - P dx = r_d (equal
            // to W v - W² dx in exact arithmetic; this way keeps the dual residual exact when
            // G is ill-conditioned near the cones' boundaries).
            let atdy = transpose_times(problem, &dy);
            let mut dx = vec![0.0; n];
            let mut dz = vec![0.0; 3 * m];
            dx[..3 * m].par_chunks_mut(3).zip(dz.par_chunks_mut(3)).enumerate().for_each(|(j, (dx, dz))| {
                let g = mat3(&g_inverse[j], &[atdy[3 * j], atdy[3 * j + 1], atdy[3 * j + 2]]);
                let d = [g[0] + h[3 * j], g[1] + h[3 * j + 1], g[2] + h[3 * j + 2]];
                dx.copy_from_slice(&d);
                for e in 0..3 {
                    dz[e] = r_d[3 * j + e] + problem.p[e] * d[e] - atdy[3 * j + e];
                }
            });
            dx[is] = g_sigma_inv * atdy[is] + h[is];
            let dz_low = w_low * v_low - w_low * w_low * dx[is];
            let dz_high = w_high * v_high + w_high * w_high * dx[is];
            (dx, dy, dz, dz_low, dz_high)
        };
        let step_all = |dx: &[f64], dz: &[f64], dz_low: f64, dz_high: f64| -> f64 {
            let mut a = step(&x[..3 * m], &dx[..3 * m], m).min(step(&z, dz, m));
            for (value, change) in [(sigma, dx[is]), (t, -dx[is]), (z_low, dz_low), (z_high, dz_high)] {
                if change < 0.0 {
                    a = a.min(-value / change);
                }
            }
            a
        };
        // Predictor: v = -λ.
        let mut v: Vec<f64> = Vec::with_capacity(3 * m);
        for s in &scaling {
            v.extend(s.lambda.iter().map(|l| -l));
        }
        let (dxa, _, dza, dza_low, dza_high) = direction(&v, -lambda_low, -lambda_high);
        let alpha_a = step_all(&dxa, &dza, dza_low, dza_high).min(1.0);
        let mut gap_a: f64 = (0..3 * m).map(|k| (x[k] + alpha_a * dxa[k]) * (z[k] + alpha_a * dza[k])).sum();
        gap_a += (sigma + alpha_a * dxa[is]) * (z_low + alpha_a * dza_low)
            + (t - alpha_a * dxa[is]) * (z_high + alpha_a * dza_high);
        let centring = (gap_a / gap).clamp(0.0, 1.0).powi(3);
        // Corrector: λ ∘ v = σ μ e - λ ∘ λ - (W dx_a) ∘ (W⁻¹ dz_a).
        let mut v = vec![0.0; 3 * m];
        v.par_chunks_mut(3).enumerate().for_each(|(j, v)| {
            let s = &scaling[j];
            let a = s.w_times(&dxa[3 * j..3 * j + 3]);
            let b = s.w_inverse_times(&dza[3 * j..3 * j + 3]);
            let l = s.lambda;
            let ll = jordan(&l, &l);
            let ab = jordan(&a, &b);
            let target = [centring * mu - ll[0] - ab[0], -ll[1] - ab[1], -ll[2] - ab[2]];
            v.copy_from_slice(&jordan_divide(&l, &target));
        });
        let v_low = (centring * mu - lambda_low * lambda_low - dxa[is] * dza_low) / lambda_low;
        let v_high = (centring * mu - lambda_high * lambda_high + dxa[is] * dza_high) / lambda_high;
        let (dx, dy, dz, dz_low, dz_high) = direction(&v, v_low, v_high);
        let alpha = (0.99 * step_all(&dx, &dz, dz_low, dz_high)).min(1.0);
        for k in 0..n {
            x[k] += alpha * dx[k];
        }
        for k in 0..3 * m {
            z[k] += alpha * dz[k];
        }
        z_low += alpha * dz_low;
        z_high += alpha * dz_high;
        for (a, d) in y.iter_mut().zip(&dy) {
            *a += alpha * d;
        }
    }
    None
}

/// Steps of iterative refinement of each normal-equations solve.
const REFINEMENT: usize = 3;

/// Points per work item of the parallel sums: fixed, so that sums are taken in the same
/// order whatever the thread count (determinism).
const CHUNK: usize = 4096;

/// A point's force in world directions (over the reference force): `Σ_d u_d e_d`, the
/// `e_d` being its contact's three directions (`frames`).
#[inline]
fn world_force(frame: &[f64; 9], u: &[f64]) -> [f64; 3] {
    [
        u[0] * frame[0] + u[1] * frame[3] + u[2] * frame[6],
        u[0] * frame[1] + u[1] * frame[4] + u[2] * frame[7],
        u[0] * frame[2] + u[1] * frame[5] + u[2] * frame[8],
    ]
}

#[inline]
fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

impl Problem<'_> {
    /// The lever arm of point `p` about its `k`-th block's centroid (over `ℓ`).
    #[inline]
    fn arm(&self, p: &PointColumns, k: usize) -> [f64; 3] {
        let c = &self.centroids[p.blocks[k] as usize];
        [p.position[0] - c[0], p.position[1] - c[1], p.position[2] - c[2]]
    }
}

/// `A x = E u + a σ` over the equilibrium rows (partial sums per fixed chunk of points).
/// Point `j`'s columns in block `k` are its force `s f` (`f` = [`world_force`]) and that
/// force's moment `s (arm × f)`: the product of [`coefficients`] with `u`, without them.
fn times(problem: &Problem, x: &[f64]) -> Vec<f64> {
    let rows = 6 * problem.free;
    let m = problem.points.len();
    let partial = |(chunk, points): (usize, &[PointColumns])| {
        let mut out = vec![0.0; rows];
        for (i, p) in points.iter().enumerate() {
            let j = chunk * CHUNK + i;
            let f = world_force(&problem.frames[p.frame as usize], &x[3 * j..3 * j + 3]);
            for k in 0..p.count as usize {
                let base = 6 * p.blocks[k] as usize;
                let s = f64::from(p.signs[k]);
                let moment = cross(&problem.arm(p, k), &f);
                for r in 0..3 {
                    out[base + r] += s * f[r];
                    out[base + 3 + r] += s * moment[r];
                }
            }
        }
        out
    };
    let parts: Vec<Vec<f64>> = problem.points.par_chunks(CHUNK).enumerate().map(partial).collect();
    let mut out = vec![0.0; rows];
    for part in parts {
        for (o, v) in out.iter_mut().zip(part) {
            *o += v;
        }
    }
    let sigma = x[3 * m];
    for (o, a) in out.iter_mut().zip(&problem.sigma) {
        *o += a * sigma;
    }
    out
}

/// `Aᵀ y` (each entry on its own: no order to fix). Point `j`'s entry `d` is
/// `e_d · Σ_k s_k (y_force + y_moment × arm_k)` over its blocks `k` (the rows' twist at the
/// point).
pub(super) fn transpose_times(problem: &Problem, y: &[f64]) -> Vec<f64> {
    let m = problem.points.len();
    let mut out = vec![0.0; 3 * m + 1];
    out[..3 * m].par_chunks_mut(3).zip(problem.points.par_iter()).for_each(|(v, p)| {
        let mut w = [0.0; 3];
        for k in 0..p.count as usize {
            let base = 6 * p.blocks[k] as usize;
            let s = f64::from(p.signs[k]);
            let yf = [y[base], y[base + 1], y[base + 2]];
            let ym = [y[base + 3], y[base + 4], y[base + 5]];
            let turn = cross(&ym, &problem.arm(p, k));
            for r in 0..3 {
                w[r] += s * (yf[r] + turn[r]);
            }
        }
        let e = &problem.frames[p.frame as usize];
        for (d, slot) in v.iter_mut().enumerate() {
            *slot = e[3 * d] * w[0] + e[3 * d + 1] * w[1] + e[3 * d + 2] * w[2];
        }
    });
    out[3 * m] = problem.sigma.iter().zip(y).map(|(a, b)| a * b).sum::<f64>();
    out
}

/// Largest `α` (up to a large bound) keeping `v + α dv` in the cones: second-order cones of
/// dimension 3 for the first `3 m` entries, half-lines for the rest.
fn step(v: &[f64], dv: &[f64], m: usize) -> f64 {
    // The minimum of the cones' steps (exact whatever the order: deterministic in parallel).
    let cones = v[..3 * m]
        .par_chunks(3)
        .zip(dv[..3 * m].par_chunks(3))
        .map(|(u, d)| cone_step(u, d))
        .reduce(|| f64::MAX, f64::min);
    let mut alpha = cones;
    for k in 3 * m..v.len() {
        if dv[k] < 0.0 {
            alpha = alpha.min(-v[k] / dv[k]);
        }
    }
    alpha
}

/// [`step`] of one cone.
fn cone_step(u: &[f64], d: &[f64]) -> f64 {
    // q(α) = (u0 + α d0)² - |u1 + α d1|² >= 0 and u0 + α d0 >= 0.
    let a = d[0] * d[0] - d[1] * d[1] - d[2] * d[2];
    let b = 2.0 * (u[0] * d[0] - u[1] * d[1] - u[2] * d[2]);
    let c = u[0] * u[0] - u[1] * u[1] - u[2] * u[2];
    let mut alpha = first_root(a, b, c);
    if d[0] < 0.0 {
        alpha = alpha.min(-u[0] / d[0]);
    }
    alpha
}

/// The smallest positive root of `a α² + b α + c` (`c > 0`), or `f64::MAX`.
fn first_root(a: f64, b: f64, c: f64) -> f64 {
    let scale = a.abs().max(b.abs()).max(c.abs());
    if a.abs() <= 1e-15 * scale {
        return if b < 0.0 { -c / b } else { f64::MAX };
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return f64::MAX;
    }
    let root = disc.sqrt();
    // Stable: q = -(b + sign(b) √disc) / 2; roots q / a and c / q.
    let q = -0.5 * (b + b.signum() * root);
    let mut best = f64::MAX;
    for r in [q / a, if q != 0.0 { c / q } else { f64::MAX }] {
        if r > 0.0 {
            best = best.min(r);
        }
    }
    best
}

/// Nesterov–Todd scaling of one 3-dimensional second-order cone: `W` symmetric positive
/// definite with `W x = W⁻¹ z = λ`.
struct Scaling {
    /// `W` as `η (2 w wᵀ - J)` with `J = diag(1, -1, -1)` (`w` the square root of the NT
    /// point).
    eta: f64,
    w: [f64; 3],
    /// `W²`, row-major.
    w2: [f64; 9],
    lambda: [f64; 3],
}

impl Scaling {
    /// `x` and `z` lie inside the cone (the scaling exists).
    fn interior(x: &[f64], z: &[f64]) -> bool {
        let (nx, nz) = (jordan_norm(x), jordan_norm(z));
        nx > 0.0 && nz > 0.0 && x[0] > 0.0 && z[0] > 0.0
    }

    #[cfg(test)]
    fn new(x: &[f64], z: &[f64]) -> Option<Scaling> {
        Scaling::interior(x, z).then(|| Scaling::at(x, z))
    }

    /// The scaling of `x` and `z` inside the cone ([`Scaling::interior`]).
    fn at(x: &[f64], z: &[f64]) -> Scaling {
        let (nx, nz) = (jordan_norm(x), jordan_norm(z));
        let (sx, sz) = (nx.sqrt(), nz.sqrt());
        let xb = [x[0] / sx, x[1] / sx, x[2] / sx];
        let zb = [z[0] / sz, z[1] / sz, z[2] / sz];
        let gamma = (0.5 * (1.0 + xb[0] * zb[0] + xb[1] * zb[1] + xb[2] * zb[2])).sqrt();
        // The normalised NT point w̄ = (z̄ + J x̄) / (2 γ) has Q_w̄ x̄ = z̄ for the quadratic
        // representation Q_w̄ = 2 w̄ w̄ᵀ - J; so W² = η² Q_w̄ with η = (zᵀJz / xᵀJx)^¼, and
        // W = η Q_v with v = w̄^½ = (w̄ + e) / √(2 (w̄₀ + 1)) (Jordan square root).
        let wb = [
            (zb[0] + xb[0]) / (2.0 * gamma),
            (zb[1] - xb[1]) / (2.0 * gamma),
            (zb[2] - xb[2]) / (2.0 * gamma),
        ];
        let root = (2.0 * (wb[0] + 1.0)).sqrt();
        let w = [(wb[0] + 1.0) / root, wb[1] / root, wb[2] / root];
        let eta = (nz / nx).sqrt().sqrt();
        let mut s = Scaling { eta, w, w2: [0.0; 9], lambda: [0.0; 3] };
        for r in 0..3 {
            for c in 0..3 {
                let j = if r == c {
                    if r == 0 {
                        1.0
                    } else {
                        -1.0
                    }
                } else {
                    0.0
                };
                s.w2[3 * r + c] = eta * eta * (2.0 * wb[r] * wb[c] - j);
            }
        }
        let l = s.w_times(x);
        s.lambda = [l[0], l[1], l[2]];
        s
    }

    fn w_times(&self, v: &[f64]) -> [f64; 3] {
        let w = &self.w;
        let d = w[0] * v[0] + w[1] * v[1] + w[2] * v[2];
        [
            self.eta * (2.0 * w[0] * d - v[0]),
            self.eta * (2.0 * w[1] * d + v[1]),
            self.eta * (2.0 * w[2] * d + v[2]),
        ]
    }

    /// `W⁻¹ v = (2 J w̄ w̄ᵀ J - J) v / η`.
    fn w_inverse_times(&self, v: &[f64]) -> [f64; 3] {
        let w = &self.w;
        let jw = [w[0], -w[1], -w[2]];
        let d = jw[0] * v[0] + jw[1] * v[1] + jw[2] * v[2];
        [
            (2.0 * jw[0] * d - v[0]) / self.eta,
            (2.0 * jw[1] * d + v[1]) / self.eta,
            (2.0 * jw[2] * d + v[2]) / self.eta,
        ]
    }
}

/// `v0² - |(v1, v2)|²`.
fn jordan_norm(v: &[f64]) -> f64 {
    v[0] * v[0] - v[1] * v[1] - v[2] * v[2]
}

/// The Jordan product of the second-order cone.
fn jordan(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] * b[0] + a[1] * b[1] + a[2] * b[2], a[0] * b[1] + b[0] * a[1], a[0] * b[2] + b[0] * a[2]]
}

/// `y` with `λ ∘ y = w`.
fn jordan_divide(l: &[f64; 3], w: &[f64; 3]) -> [f64; 3] {
    let det = l[0] * l[0] - l[1] * l[1] - l[2] * l[2];
    let y0 = (l[0] * w[0] - l[1] * w[1] - l[2] * w[2]) / det;
    [y0, (w[1] - l[1] * y0) / l[0], (w[2] - l[2] * y0) / l[0]]
}

fn mat3(m: &[f64; 9], v: &[f64; 3]) -> [f64; 3] {
    [
        m[0] * v[0] + m[1] * v[1] + m[2] * v[2],
        m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
        m[6] * v[0] + m[7] * v[1] + m[8] * v[2],
    ]
}

fn inverse3(m: &[f64; 9]) -> Option<[f64; 9]> {
    let det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6])
        + m[2] * (m[3] * m[7] - m[4] * m[6]);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = [
        (m[4] * m[8] - m[5] * m[7]) / det,
        (m[2] * m[7] - m[1] * m[8]) / det,
        (m[1] * m[5] - m[2] * m[4]) / det,
        (m[5] * m[6] - m[3] * m[8]) / det,
        (m[0] * m[8] - m[2] * m[6]) / det,
        (m[2] * m[3] - m[0] * m[5]) / det,
        (m[3] * m[7] - m[4] * m[6]) / det,
        (m[1] * m[6] - m[0] * m[7]) / det,
        (m[0] * m[4] - m[1] * m[3]) / det,
    ];
    Some(inv)
}

/// The pattern of `E G⁻¹ Eᵀ`: a [`BlockPattern`] over the pairs of free blocks that share a
/// contact point.
struct Pattern {
    blocks: BlockPattern,
    /// Per point, the slots ([`BlockPattern::slot`]) of its blocks' pairs `(a, b)`, indexed
    /// by `a + b` (`(0, 0)`, the off-diagonal pair, `(1, 1)`).
    slots: Vec<[u32; 3]>,
}

impl Pattern {
    fn new(points: &[PointColumns], free: usize) -> Pattern {
        let pairs =
            points.iter().filter(|p| p.count == 2).map(|p| (p.blocks[0] as usize, p.blocks[1] as usize));
        let blocks = BlockPattern::new(free, pairs);
        let slots = points
            .par_iter()
            .map(|p| {
                let (a, b) = (p.blocks[0] as usize, p.blocks[1] as usize);
                let mut s = [0; 3];
                s[0] = blocks.slot(a, a) as u32;
                if p.count == 2 {
                    s[1] = blocks.slot(a.min(b), a.max(b)) as u32;
                    s[2] = blocks.slot(b, b) as u32;
                }
                s
            })
            .collect();
        Pattern { blocks, slots }
    }

    /// The values of `Σ_j C_j G_j⁻¹ C_jᵀ` into `nz` (partial sums per fixed chunk of points
    /// in `parts`, reused across iterations, added in chunk order: the same bits whatever the
    /// thread count), and the tiny diagonal shift the factorised copy gets.
    fn values(
        &self,
        problem: &Problem,
        g_inverse: &[[f64; 9]],
        parts: &mut Vec<Vec<f64>>,
        nz: &mut Vec<f64>,
    ) -> f64 {
        let points = problem.points;
        let len = self.blocks.rowval.len();
        parts.resize_with(points.len().div_ceil(CHUNK), || vec![0.0; len]);
        parts
            .par_iter_mut()
            .zip(points.par_chunks(CHUNK).zip(g_inverse.par_chunks(CHUNK)))
            .enumerate()
            .for_each(|(chunk, (part, (points, g_inverse)))| {
                part.fill(0.0);
                for (i, (p, k)) in points.iter().zip(g_inverse).enumerate() {
                    self.add_point(problem, part, chunk * CHUNK + i, p, k);
                }
            });
        nz.clear();
        nz.resize(len, 0.0);
        for part in parts.iter() {
            for (o, v) in nz.iter_mut().zip(part) {
                *o += v;
            }
        }
        // A shift of the order of the rounding keeps blocks that only a line of contact points
        // holds (a rotation about it meets no row) factorisable.
        let top = (0..self.blocks.n).map(|k| nz[self.blocks.colptr[k + 1] - 1]).fold(0.0, f64::max);
        1e-12 * top.max(1e-300)
    }

    /// One point's `C G⁻¹ Cᵀ` into `nz`. With `E` the 3 x 3 matrix of its directions
    /// (columns `e_d`) and `A_k` the cross product with block `k`'s arm, `C_k = s_k [E;
    /// A_k E]`, so `C_a K C_bᵀ = s_a s_b [Q, Q A_bᵀ; A_a Q, A_a Q A_bᵀ]` with `Q = E K Eᵀ`,
    /// the point's compliance in world directions.
    #[allow(clippy::needless_range_loop)] // small dense index arithmetic
    fn add_point(&self, problem: &Problem, nz: &mut [f64], point: usize, p: &PointColumns, k: &[f64; 9]) {
        let count = p.count as usize;
        let e = &problem.frames[p.frame as usize];
        // Q = E K Eᵀ: Q[r][c] = Σ_de e_d[r] K[d][e] e_e[c].
        let mut ke = [[0.0; 3]; 3]; // (K Eᵀ)[d][c] = Σ_e K[d][e] e_e[c]
        for d in 0..3 {
            for c in 0..3 {
                ke[d][c] = (0..3).map(|x| k[3 * d + x] * e[3 * x + c]).sum();
            }
        }
        let mut q = [[0.0; 3]; 3];
        for r in 0..3 {
            for c in 0..3 {
                q[r][c] = (0..3).map(|d| e[3 * d + r] * ke[d][c]).sum();
            }
        }
        // The rows of C_k K = s_k [E K; A_k E K] against the columns of Eᵀ are Q and A_k Q.
        let arms = [problem.arm(p, 0), if count == 2 { problem.arm(p, 1) } else { [0.0; 3] }];
        // A_k Q: row r is arm × (column of Q)... computed as (A Q)[r][c] = (arm × Q[:, c])[r].
        let mut aq = [[[0.0; 3]; 3]; 2];
        for b in 0..count {
            for c in 0..3 {
                let col = [q[0][c], q[1][c], q[2][c]];
                let v = cross(&arms[b], &col);
                for r in 0..3 {
                    aq[b][r][c] = v[r];
                }
            }
        }
        for a in 0..count {
            for b in 0..count {
                let (i, j) = (p.blocks[a] as usize, p.blocks[b] as usize);
                if i > j {
                    continue;
                }
                let sign = f64::from(p.signs[a]) * f64::from(p.signs[b]);
                // The 6 x 6 block [Q, Q A_bᵀ; A_a Q, A_a Q A_bᵀ]: its column dj < 3 is
                // [Q; A_a Q][:, dj]; for dj >= 3, (X A_bᵀ)[:, c] = -(X A_b)[:, c] and
                // (X A_bᵀ)[r][c] = (arm_b × X[r, :])[c] for the rows of X = [Q; A_a Q].
                let mut block = [[0.0; 6]; 6]; // block[di][dj]
                for r in 0..3 {
                    let rows = [q[r], aq[a][r]];
                    for (half, row) in rows.iter().enumerate() {
                        let turned = cross(&arms[b], row);
                        block[3 * half + r][..3].copy_from_slice(row);
                        block[3 * half + r][3..].copy_from_slice(&turned);
                    }
                }
                let slot = self.slots[point][a + b] as usize;
                for dj in 0..6 {
                    let base = self.blocks.index(0, 0, j, dj, slot);
                    let top = if i == j { dj + 1 } else { 6 };
                    for di in 0..top {
                        nz[base + di] += sign * block[di][dj];
                    }
                }
            }
        }
    }

    /// `M0 y` for the symmetric matrix whose upper triangle `nz` holds.
    #[allow(clippy::needless_range_loop)] // CSC: the entry index runs over a column's range
    fn times(&self, nz: &[f64], y: &[f64]) -> Vec<f64> {
        let (colptr, rowval) = (&self.blocks.colptr, &self.blocks.rowval);
        let mut out = vec![0.0; self.blocks.n];
        for col in 0..self.blocks.n {
            for k in colptr[col]..colptr[col + 1] {
                let row = rowval[k];
                out[row] += nz[k] * y[col];
                if row != col {
                    out[col] += nz[k] * y[row];
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nesterov_todd_scaling_maps_both_points_to_lambda() {
        let x = [2.0, 0.5, -0.7];
        let z = [1.5, -0.3, 0.9];
        let s = Scaling::new(&x, &z).expect("interior");
        let wx = s.w_times(&x);
        let wz = s.w_inverse_times(&z);
        for d in 0..3 {
            assert!((wx[d] - wz[d]).abs() < 1e-12, "{wx:?} vs {wz:?}");
        }
        // W² x = z.
        let w2x = mat3(&s.w2, &x);
        for d in 0..3 {
            assert!((w2x[d] - z[d]).abs() < 1e-12, "{w2x:?}");
        }
        let l = [1.2, 0.3, -0.4];
        let w = [0.7, 0.2, 0.1];
        let y = jordan_divide(&l, &w);
        let back = jordan(&l, &y);
        for d in 0..3 {
            assert!((back[d] - w[d]).abs() < 1e-12);
        }
    }

    /// A random problem of `free` blocks and `m` points (one or two blocks each).
    fn random_problem(free: usize, m: usize, seed: u64) -> (Vec<PointColumns>, Vec<[f64; 9]>, Vec<[f64; 3]>) {
        let mut state = seed;
        let mut next = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
        };
        let frames: Vec<[f64; 9]> = (0..m.div_ceil(3)).map(|_| std::array::from_fn(|_| next())).collect();
        let centroids: Vec<[f64; 3]> = (0..free).map(|_| std::array::from_fn(|_| next())).collect();
        let points = (0..m)
            .map(|j| {
                let a = ((next() + 1.0) * 0.5 * free as f64) as usize % free;
                let b = (a + 1 + j % (free - 1).max(1)) % free;
                let two = j % 4 != 0 && a != b;
                PointColumns {
                    blocks: [a as u32, if two { b as u32 } else { 0 }],
                    signs: [-1.0, if two { 1.0 } else { 0.0 }],
                    count: if two { 2 } else { 1 },
                    frame: (j / 3) as u32,
                    position: std::array::from_fn(|_| next()),
                }
            })
            .collect();
        (points, frames, centroids)
    }

    #[test]
    fn the_structured_sweeps_equal_the_coefficient_products() {
        // Oracle: the dense 6 x 3 coefficients of every point (the ones clarabel is given),
        // multiplied out plainly, against the sweeps that use force = E u, moment = arm x
        // force and Q = E K Eᵀ instead.
        let (free, m) = (7, 5000);
        let (points, frames, centroids) = random_problem(free, m, 3);
        let problem = Problem {
            points: &points,
            frames: &frames,
            centroids: &centroids,
            free,
            sigma: (0..6 * free).map(|r| 0.1 * r as f64).collect(),
            rhs: vec![0.0; 6 * free],
            cap: 1.0,
            p: [0.0; 3],
        };
        let x: Vec<f64> = (0..3 * m + 1).map(|k| ((k * 7919) % 1000) as f64 / 500.0 - 1.0).collect();
        let y: Vec<f64> = (0..6 * free).map(|k| ((k * 104729) % 997) as f64 / 498.0 - 1.0).collect();
        let mut want_ax = vec![0.0; 6 * free];
        let mut want_aty = vec![0.0; 3 * m + 1];
        let n = 6 * free;
        let mut want_m = vec![0.0; n * n];
        let k: Vec<[f64; 9]> =
            (0..m).map(|j| std::array::from_fn(|e| ((j + 3 * e) % 11) as f64 * 0.1 - 0.3)).collect();
        for (j, p) in points.iter().enumerate() {
            let c: Vec<[f64; 18]> =
                (0..p.count as usize).map(|b| coefficients(&frames, &centroids, p, b)).collect();
            for (b, cb) in c.iter().enumerate() {
                let base = 6 * p.blocks[b] as usize;
                for r in 0..6 {
                    for d in 0..3 {
                        want_ax[base + r] += cb[3 * r + d] * x[3 * j + d];
                        want_aty[3 * j + d] += cb[3 * r + d] * y[base + r];
                    }
                }
            }
            for (a, ca) in c.iter().enumerate() {
                for (b, cb) in c.iter().enumerate() {
                    let (bi, bj) = (6 * p.blocks[a] as usize, 6 * p.blocks[b] as usize);
                    for r in 0..6 {
                        for q in 0..6 {
                            let v: f64 = (0..3)
                                .flat_map(|d| (0..3).map(move |e| (d, e)))
                                .map(|(d, e)| ca[3 * r + d] * k[j][3 * d + e] * cb[3 * q + e])
                                .sum();
                            want_m[(bi + r) * n + bj + q] += v;
                        }
                    }
                }
            }
        }
        for (r, a) in want_ax.iter_mut().zip(&problem.sigma) {
            *r += a * x[3 * m];
        }
        want_aty[3 * m] = problem.sigma.iter().zip(&y).map(|(a, b)| a * b).sum();
        let close = |a: &[f64], b: &[f64], what: &str| {
            let scale = b.iter().fold(1.0_f64, |s, v| s.max(v.abs()));
            for (i, (u, v)) in a.iter().zip(b).enumerate() {
                assert!((u - v).abs() <= 1e-12 * scale, "{what}[{i}]: {u} vs {v}");
            }
        };
        close(&times(&problem, &x), &want_ax, "A x");
        close(&transpose_times(&problem, &y), &want_aty, "Aᵀ y");
        // K need not be symmetric for the identity; the matrix's upper triangle holds.
        let pattern = Pattern::new(&points, free);
        let (mut parts, mut nz) = (Vec::new(), Vec::new());
        pattern.values(&problem, &k, &mut parts, &mut nz);
        let mut got = Vec::new();
        let mut want = Vec::new();
        for col in 0..n {
            for e in pattern.blocks.colptr[col]..pattern.blocks.colptr[col + 1] {
                got.push(nz[e]);
                want.push(want_m[pattern.blocks.rowval[e] * n + col]);
            }
        }
        close(&got, &want, "E K Eᵀ");
    }

    #[test]
    fn the_first_root_is_where_the_cone_is_left() {
        // u = (1, 0, 0), du = (0, 1, 0): leaves at α = 1.
        let a = step(&[1.0, 0.0, 0.0], &[0.0, 1.0, 0.0], 1);
        assert!((a - 1.0).abs() < 1e-12, "{a}");
        // Moving deeper inside: no bound.
        assert_eq!(step(&[1.0, 0.0, 0.0], &[1.0, 0.0, 0.0], 1), f64::MAX);
    }
}
