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

use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettingsBuilder};
use rayon::prelude::*;

use crate::analysis::pattern::BlockPattern;

/// One contact point, compactly (the sweeps over the points are memory-bound): up to two
/// free blocks (their free index) with the sign of the force on each, its position over
/// `ℓ`, and its contact's frame. Its 6 x 3 coefficients per block are
/// [`Problem::coefficients`].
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

impl Problem<'_> {
    /// [`coefficients`] of this problem's point `p` in its `k`-th block.
    #[inline]
    pub(super) fn coefficients(&self, p: &PointColumns, k: usize) -> [f64; 18] {
        coefficients(self.frames, self.centroids, p, k)
    }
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
    let coefficients = Coefficients::new(problem);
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
    let mut ldl: Option<Box<QDLDLFactorisation<f64>>> = None;
    // Buffers of the normal matrix, reused across iterations.
    let (mut parts, mut exact, mut nz) = (Vec::new(), Vec::new(), Vec::new());
    let all: Vec<usize> = (0..pattern.blocks.rowval.len()).collect();
    let degree = (m + 2) as f64;
    // The smallest relative gap so far (halving counts as progress) and when it was reached.
    let mut best_gap: Option<(f64, u32)> = None;
    for iteration in 0..ITERATIONS {
        let sigma = x[is];
        let t = cap - sigma;
        // Residuals: r_p = r - E u - a σ; r_d = c + P x - Aᵀ y - z (σ: -1 - a·y - z_low + z_high).
        let ax = times(&coefficients, &x);
        let r_p: Vec<f64> = problem.rhs.iter().zip(&ax).map(|(b, a)| b - a).collect();
        let aty = transpose_times_with(&coefficients, &y);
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
        let scaling: Vec<Scaling> = x[..3 * m]
            .par_chunks(3)
            .zip(z.par_chunks(3))
            .map(|(x, z)| Scaling::new(x, z))
            .collect::<Option<_>>()?;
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
                inverse3(&g)
            })
            .collect::<Option<_>>()?;
        let shift = pattern.values(&coefficients, &g_inverse, &mut parts, &mut exact);
        nz.clone_from(&exact);
        for k in 0..pattern.blocks.n {
            nz[pattern.blocks.colptr[k + 1] - 1] += shift;
        }
        match &mut ldl {
            Some(f) => {
                f.update_values(&all, &nz);
                f.refactor().ok()?;
            }
            None => {
                let settings = QDLDLSettingsBuilder::default().regularize_enable(false).build().ok()?;
                let factor =
                    QDLDLFactorisation::new(&pattern.blocks.matrix(nz.clone()), Some(settings)).ok()?;
                ldl = Some(Box::new(factor));
            }
        }
        let factor = ldl.as_mut()?;
        let mut m0a = problem.sigma.clone();
        factor.solve(&mut m0a);
        let am0a: f64 = problem.sigma.iter().zip(&m0a).map(|(a, b)| a * b).sum();
        let denominator = 1.0 + g_sigma_inv * am0a;
        let lambda_low = (sigma * z_low).sqrt();
        let lambda_high = (t * z_high).sqrt();
        // One Newton direction for the scaled complementarity targets `v` (cones) and
        // `(v_low, v_high)` (σ's bounds): returns (dx, dy, dz, dz_low, dz_high).
        let mut direction = |v: &[f64], v_low: f64, v_high: f64| {
            // h = G⁻¹ (W v - r_d).
            let mut h = vec![0.0; n];
            h[..3 * m].par_chunks_mut(3).enumerate().for_each(|(j, h)| {
                let wv = scaling[j].w_times(&v[3 * j..3 * j + 3]);
                let rhs = [wv[0] - r_d[3 * j], wv[1] - r_d[3 * j + 1], wv[2] - r_d[3 * j + 2]];
                h.copy_from_slice(&mat3(&g_inverse[j], &rhs));
            });
            h[is] = g_sigma_inv * (w_low * v_low - w_high * v_high - r_d[is]);
            let ah = times(&coefficients, &h);
            let r: Vec<f64> = r_p.iter().zip(&ah).map(|(a, b)| a - b).collect();
            // M dy = r by the factorised M0 and Sherman–Morrison, refined against the exact
            // product (the factorisation carries a diagonal shift, and M grows
            // ill-conditioned as the iterates approach the cones' boundaries).
            let mut solve_m = |r: &[f64]| -> Vec<f64> {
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
            let atdy = transpose_times_with(&coefficients, &dy);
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

/// Per point, the 6 x 3 coefficients of its (up to) two blocks ([`Problem::coefficients`]),
/// computed once per solve when they fit in [`CACHE_POINTS`] points, else on the fly.
struct Coefficients<'a> {
    problem: &'a Problem<'a>,
    cache: Vec<[[f64; 18]; 2]>,
}

/// Largest number of points whose coefficients a solve keeps (288 bytes each).
const CACHE_POINTS: usize = 1 << 20;

impl<'a> Coefficients<'a> {
    fn new(problem: &'a Problem<'a>) -> Coefficients<'a> {
        let cache = if problem.points.len() <= CACHE_POINTS {
            problem
                .points
                .par_iter()
                .map(|p| {
                    let second = if p.count == 2 { problem.coefficients(p, 1) } else { [0.0; 18] };
                    [problem.coefficients(p, 0), second]
                })
                .collect()
        } else {
            Vec::new()
        };
        Coefficients { problem, cache }
    }

    /// Without a cache (a one-off product).
    fn uncached(problem: &'a Problem<'a>) -> Coefficients<'a> {
        Coefficients { problem, cache: Vec::new() }
    }

    #[inline]
    fn get(&self, j: usize, p: &PointColumns, k: usize) -> [f64; 18] {
        match self.cache.get(j) {
            Some(c) => c[k],
            None => self.problem.coefficients(p, k),
        }
    }
}

/// `A x = E u + a σ` over the equilibrium rows (partial sums per fixed chunk of points).
fn times(coefficients: &Coefficients, x: &[f64]) -> Vec<f64> {
    let problem = coefficients.problem;
    let rows = 6 * problem.free;
    let m = problem.points.len();
    let partial = |(chunk, points): (usize, &[PointColumns])| {
        let mut out = vec![0.0; rows];
        for (i, p) in points.iter().enumerate() {
            let j = chunk * CHUNK + i;
            let u = &x[3 * j..3 * j + 3];
            for k in 0..p.count as usize {
                let base = 6 * p.blocks[k] as usize;
                let c = coefficients.get(j, p, k);
                for r in 0..6 {
                    out[base + r] += c[3 * r] * u[0] + c[3 * r + 1] * u[1] + c[3 * r + 2] * u[2];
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

/// `Aᵀ y` (each entry on its own: no order to fix).
pub(super) fn transpose_times(problem: &Problem, y: &[f64]) -> Vec<f64> {
    transpose_times_with(&Coefficients::uncached(problem), y)
}

fn transpose_times_with(coefficients: &Coefficients, y: &[f64]) -> Vec<f64> {
    let problem = coefficients.problem;
    let m = problem.points.len();
    let mut out = vec![0.0; 3 * m + 1];
    out[..3 * m].par_chunks_mut(3).zip(problem.points.par_iter()).enumerate().for_each(|(j, (v, p))| {
        for k in 0..p.count as usize {
            let base = 6 * p.blocks[k] as usize;
            let c = coefficients.get(j, p, k);
            let y = &y[base..base + 6];
            let mut sum = [0.0; 3];
            for r in 0..6 {
                sum[0] += c[3 * r] * y[r];
                sum[1] += c[3 * r + 1] * y[r];
                sum[2] += c[3 * r + 2] * y[r];
            }
            for (slot, s) in v.iter_mut().zip(sum) {
                *slot += s;
            }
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
    fn new(x: &[f64], z: &[f64]) -> Option<Scaling> {
        let jn = |v: &[f64]| v[0] * v[0] - v[1] * v[1] - v[2] * v[2];
        let (nx, nz) = (jn(x), jn(z));
        if !(nx > 0.0 && nz > 0.0 && x[0] > 0.0 && z[0] > 0.0) {
            return None;
        }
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
        Some(s)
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
}

impl Pattern {
    fn new(points: &[PointColumns], free: usize) -> Pattern {
        let pairs =
            points.iter().filter(|p| p.count == 2).map(|p| (p.blocks[0] as usize, p.blocks[1] as usize));
        Pattern { blocks: BlockPattern::new(free, pairs) }
    }

    /// The values of `Σ_j C_j G_j⁻¹ C_jᵀ` into `nz` (partial sums per fixed chunk of points
    /// in `parts`, reused across iterations, added in chunk order: the same bits whatever the
    /// thread count), and the tiny diagonal shift the factorised copy gets.
    fn values(
        &self,
        coefficients: &Coefficients,
        g_inverse: &[[f64; 9]],
        parts: &mut Vec<Vec<f64>>,
        nz: &mut Vec<f64>,
    ) -> f64 {
        let points = coefficients.problem.points;
        let len = self.blocks.rowval.len();
        parts.resize_with(points.len().div_ceil(CHUNK), || vec![0.0; len]);
        parts
            .par_iter_mut()
            .zip(points.par_chunks(CHUNK).zip(g_inverse.par_chunks(CHUNK)))
            .enumerate()
            .for_each(|(chunk, (part, (points, g_inverse)))| {
                part.fill(0.0);
                for (i, (p, k)) in points.iter().zip(g_inverse).enumerate() {
                    self.add_point(coefficients, part, chunk * CHUNK + i, p, k);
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

    /// One point's `C G⁻¹ Cᵀ` into `nz`.
    #[allow(clippy::needless_range_loop)] // small dense index arithmetic
    fn add_point(
        &self,
        coefficients: &Coefficients,
        nz: &mut [f64],
        j: usize,
        p: &PointColumns,
        k: &[f64; 9],
    ) {
        let count = p.count as usize;
        let coef =
            [coefficients.get(j, p, 0), if count == 2 { coefficients.get(j, p, 1) } else { [0.0; 18] }];
        // T = C K (6 x 3) per block.
        let mut t = [[0.0; 18]; 2];
        for b in 0..count {
            for r in 0..6 {
                for d in 0..3 {
                    t[b][3 * r + d] = (0..3).map(|e| coef[b][3 * r + e] * k[3 * e + d]).sum();
                }
            }
        }
        for a in 0..count {
            for b in 0..count {
                let (i, j) = (p.blocks[a] as usize, p.blocks[b] as usize);
                if i > j {
                    continue;
                }
                let slot = self.blocks.slot(i, j);
                for dj in 0..6 {
                    let base = self.blocks.index(0, 0, j, dj, slot);
                    let top = if i == j { dj + 1 } else { 6 };
                    for di in 0..top {
                        let v: f64 = (0..3).map(|d| t[a][3 * di + d] * coef[b][3 * dj + d]).sum();
                        nz[base + di] += v;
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

    #[test]
    fn the_first_root_is_where_the_cone_is_left() {
        // u = (1, 0, 0), du = (0, 1, 0): leaves at α = 1.
        let a = step(&[1.0, 0.0, 0.0], &[0.0, 1.0, 0.0], 1);
        assert!((a - 1.0).abs() < 1e-12, "{a}");
        // Moving deeper inside: no bound.
        assert_eq!(step(&[1.0, 0.0, 0.0], &[1.0, 0.0, 0.0], 1), f64::MAX);
    }
}
