//! Deterministic, data-driven starting values (docs/theory.md §5.4).
//!
//! ν(θ) = Σ_c a_c·g_c(s_c) is linear in each component's amplitude a_c (σ², q2, γ², and ω² for
//! DR) given its shape s_c (φ, β, θ, PACF). The §5.4 rules read each amplitude at the scale
//! where its term dominates; here all amplitudes are read at once, optimally: for every shape
//! on a grid, the amplitudes are the non-negative least-squares solution (Lawson–Hanson) of
//!
//! ```text
//! min_{a ≥ 0} ‖W·(ν̂ − Σ_c a_c·g_c(s_c))‖²
//! ```
//!
//! so a term gets weight only from the scales where the data need it (a dominance read-out
//! that accounts for the overlap of terms). Shape grids: AR1 / GM correlation times
//! T = 2^(k·step) samples spanning 0.5 .. 2^(J+1) (the hump of a GM peaks at τ ≈ 1.89·T_c,
//! §2.7), ordered as the parametrisation requires; MA1 θ ∈ {−0.9, −0.5, 0, 0.5}; ARMA11 and AR(p)
//! a coarse φ (first PACF) grid, and for AR(p ≥ 2) resonators (complex roots) besides. The best
//! few grid points seed the local solver ([`crate::fit`]), followed by seeded random
//! perturbations (the multi-start).

use nalgebra::{DMatrix, DVector};
use so_core::{Process, ProcessKind};
use so_wavelet::theory::wv_theoretical;

use crate::error::Result;
use crate::inference::bounded_svd;
use crate::objective::Weight;
use crate::param::Parametrization;

/// Upper bound on the number of shape combinations evaluated.
const MAX_COMBINATIONS: usize = 6000;

/// One shape candidate of a component: its shape parameters (natural) and W·g at amplitude 1.
struct Shape {
    params: Vec<f64>,
    weighted: DVector<f64>,
    /// Position on the correlation-time grid (ordered kinds only).
    rank: usize,
}

fn correlation_times(levels: usize, step: f64) -> Vec<f64> {
    let top = (levels + 1) as f64;
    let mut out = Vec::new();
    let mut e = -1.0;
    while e <= top + 1e-9 {
        out.push(2f64.powf(e));
        e += step;
    }
    out
}

fn shape_params(kind: ProcessKind, times: &[f64], dt: f64) -> Vec<(Vec<f64>, usize)> {
    let phis = || times.iter().enumerate().map(|(i, t)| ((-1.0 / t).exp(), i));
    match kind {
        ProcessKind::Ar1 => phis().map(|(phi, i)| (vec![phi], i)).collect(),
        ProcessKind::Gm => times
            .iter()
            .enumerate()
            .map(|(i, t)| (vec![1.0 / (t * dt)], i))
            .collect(),
        ProcessKind::Ma1 => [-0.9, -0.5, 0.0, 0.5]
            .iter()
            .map(|&t| (vec![t], 0))
            .collect(),
        ProcessKind::Arma11 => phis()
            .step_by(2)
            .flat_map(|(phi, _)| [(vec![phi, -0.5], 0), (vec![phi, 0.3], 0)])
            .collect(),
        ProcessKind::Ar { p } => {
            let mut shapes: Vec<(Vec<f64>, usize)> = phis()
                .step_by(2)
                .map(|(phi, _)| {
                    let mut pacf = vec![0.0; p];
                    pacf[0] = phi;
                    (so_core::arma::pacf_to_ar(&pacf), 0)
                })
                .collect();
            if p >= 2 {
                shapes.extend(resonators().map(|(pacf1, pacf2)| {
                    let mut pacf = vec![0.0; p];
                    pacf[..2].copy_from_slice(&[pacf1, pacf2]);
                    (so_core::arma::pacf_to_ar(&pacf), 0)
                }));
            }
            shapes
        }
        _ => vec![(Vec::new(), 0)],
    }
}

/// First two PACFs of AR(2) resonators: complex inverse roots r·e^(±iω) (φ₁ = 2r·cos ω,
/// φ₂ = −r², so π₂ = −r² and π₁ = φ₁/(1 − φ₂)) at centre frequencies 0.05..0.45 of the
/// sampling rate and radii from a broad hump to a narrow line. The first-PACF grid alone
/// never starts at a resonance (π₂ = 0), and from a real-root start the solver stays in that
/// basin: a spectral line's AR(2) then came back with σ²_w → 0.
fn resonators() -> impl Iterator<Item = (f64, f64)> {
    const CENTRES: [f64; 9] = [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45];
    const RADII: [f64; 3] = [0.6, 0.85, 0.97];
    CENTRES.into_iter().flat_map(|f| {
        RADII.into_iter().map(move |r| {
            let phi1 = 2.0 * r * (std::f64::consts::TAU * f).cos();
            (phi1 / (1.0 + r * r), -r * r)
        })
    })
}

/// Natural parameters of one component from shape and amplitude.
fn component_params(kind: ProcessKind, shape: &[f64], amplitude: f64) -> Vec<f64> {
    if kind == ProcessKind::Dr {
        return vec![amplitude.sqrt()];
    }
    shape.iter().copied().chain([amplitude]).collect()
}

fn binomial_product(kinds: &[ProcessKind], grid: usize, sizes: &[usize]) -> f64 {
    // Ordered groups choose distinct grid points: C(grid, k) each; others multiply their sizes.
    let ordered = |k: ProcessKind| matches!(k, ProcessKind::Ar1 | ProcessKind::Gm);
    let mut total = 1.0;
    for group in [ProcessKind::Ar1, ProcessKind::Gm] {
        let k = kinds.iter().filter(|&&x| x == group).count();
        for i in 0..k {
            total *= (grid.saturating_sub(i)) as f64 / (i + 1) as f64;
        }
    }
    for (kind, size) in kinds.iter().zip(sizes) {
        if !ordered(*kind) {
            total *= *size as f64;
        }
    }
    total
}

/// Non-negative least squares min ‖y − X·a‖, a ≥ 0 (Lawson–Hanson active set), on unit-norm
/// columns. Returns (a, residual sum of squares).
pub fn nnls(x: &DMatrix<f64>, y: &DVector<f64>) -> (DVector<f64>, f64) {
    let n = x.ncols();
    let norms: Vec<f64> = (0..n)
        .map(|c| x.column(c).norm().max(f64::MIN_POSITIVE))
        .collect();
    let xs = DMatrix::from_fn(x.nrows(), n, |r, c| x[(r, c)] / norms[c]);
    let mut a = DVector::zeros(n);
    let mut passive = vec![false; n];
    let tol = 1e-12 * y.norm().max(f64::MIN_POSITIVE);
    let solve_passive = |passive: &[bool]| -> DVector<f64> {
        let idx: Vec<usize> = (0..n).filter(|&i| passive[i]).collect();
        let sub = DMatrix::from_fn(xs.nrows(), idx.len(), |r, c| xs[(r, idx[c])]);
        let sol = bounded_svd(sub, true, true)
            .and_then(|svd| svd.solve(y, 1e-13).ok())
            .unwrap_or_else(|| DVector::zeros(idx.len()));
        let mut full = DVector::zeros(n);
        for (k, &i) in idx.iter().enumerate() {
            full[i] = sol[k];
        }
        full
    };
    for _ in 0..3 * n + 3 {
        let w = xs.tr_mul(&(y - &xs * &a));
        let candidate = (0..n)
            .filter(|&i| !passive[i] && w[i] > tol)
            .max_by(|&i, &k| w[i].total_cmp(&w[k]));
        let Some(j) = candidate else { break };
        passive[j] = true;
        for _ in 0..3 * n + 3 {
            let s = solve_passive(&passive);
            if (0..n).filter(|&i| passive[i]).all(|i| s[i] > 0.0) {
                a = s;
                break;
            }
            let mut alpha = 1.0f64;
            for i in (0..n).filter(|&i| passive[i] && s[i] <= 0.0) {
                alpha = alpha.min(a[i] / (a[i] - s[i]));
            }
            a = &a + (s - &a) * alpha;
            for i in 0..n {
                if passive[i] && a[i] <= 1e-15 {
                    passive[i] = false;
                    a[i] = 0.0;
                }
            }
        }
    }
    let rss = (y - &xs * &a).norm_squared();
    for c in 0..n {
        a[c] /= norms[c];
    }
    (a, rss)
}

/// The `count` best grid starting points (natural θ, in `Model::params()` order), best first,
/// and the lower floor of every parameter (for the log transform of zero amplitudes).
///
/// # Errors
/// [`crate::GmwmError::Wavelet`] / `Core` if a grid model cannot be evaluated (not expected).
pub fn grid_starts(
    par: &Parametrization,
    nu_hat: &[f64],
    weight: &Weight,
    dt: f64,
    count: usize,
) -> Result<(Vec<Vec<f64>>, Vec<f64>)> {
    let levels = nu_hat.len();
    let kinds = par.kinds().to_vec();
    let w = weight.whitening();
    let y = w * DVector::from_column_slice(nu_hat);
    let mut step = 0.75;
    let mut times = correlation_times(levels, step);
    loop {
        let sizes: Vec<usize> = kinds
            .iter()
            .map(|&k| shape_params(k, &times, dt).len())
            .collect();
        if binomial_product(&kinds, times.len(), &sizes) <= MAX_COMBINATIONS as f64 {
            break;
        }
        step *= 1.5;
        times = correlation_times(levels, step);
    }
    // Candidate shapes per component, with W·g and the amplitude scale a_max = min_j ν̂_j/g_j.
    let mut shapes: Vec<Vec<Shape>> = Vec::with_capacity(kinds.len());
    let mut amplitude_scale = vec![f64::INFINITY; kinds.len()];
    for (c, &kind) in kinds.iter().enumerate() {
        let mut list = Vec::new();
        for (params, rank) in shape_params(kind, &times, dt) {
            let process = Process::from_params(kind, &component_params(kind, &params, 1.0))?;
            let g = wv_theoretical(&process, levels, dt)?;
            for (v, gj) in nu_hat.iter().zip(&g) {
                if *gj > 0.0 {
                    amplitude_scale[c] = amplitude_scale[c].min(v / gj);
                }
            }
            list.push(Shape {
                params,
                weighted: w * DVector::from_vec(g),
                rank,
            });
        }
        shapes.push(list);
    }
    // Enumerate ordered combinations (strictly decreasing T within the AR1 group and the GM group).
    let mut best: Vec<(f64, Vec<usize>, DVector<f64>)> = Vec::new();
    let mut choice = vec![0usize; kinds.len()];
    let mut design = DMatrix::zeros(levels, kinds.len());
    enumerate(
        &kinds,
        &shapes,
        0,
        &mut choice,
        &mut |choice: &[usize]| {
            for (c, &s) in choice.iter().enumerate() {
                design.set_column(c, &shapes[c][s].weighted);
            }
            let (a, rss) = nnls(&design, &y);
            if best.len() < count || rss < best[best.len() - 1].0 {
                let at = best.partition_point(|b| b.0 <= rss);
                best.insert(at, (rss, choice.to_vec(), a));
                best.truncate(count);
            }
        },
    );
    let mut floor = vec![f64::MIN_POSITIVE; par.len()];
    for (c, &kind) in kinds.iter().enumerate() {
        let scale = if amplitude_scale[c].is_finite() {
            amplitude_scale[c]
        } else {
            1.0
        };
        let scale = scale.max(f64::MIN_POSITIVE);
        // 1e-8 of the largest amplitude that nowhere exceeds the data (min_j ν̂_j/g_j): zero in
        // every practical sense, yet a finite log for the transform, from which LM can still
        // grow the term.
        let f = if kind == ProcessKind::Dr {
            (1e-8 * scale).sqrt()
        } else {
            1e-8 * scale
        };
        floor[par.amplitudes()[c]] = f;
    }
    let starts = best
        .into_iter()
        .map(|(_, choice, a)| {
            choice
                .iter()
                .enumerate()
                .flat_map(|(c, &s)| component_params(kinds[c], &shapes[c][s].params, a[c]))
                .collect()
        })
        .collect();
    Ok((starts, floor))
}

/// θ with every component's amplitude replaced by the exact non-negative weighted
/// least-squares solution at θ's shapes (φ, β, θ_MA, PACF kept):
///
/// ```text
/// a = argmin_{a ≥ 0} ‖W·(ν̂ − Σ_c a_c·g_c(s_c))‖²,   a_c = σ², q2, γ² or ω² (DR: ω = sqrt(a))
/// ```
///
/// ν(θ) is linear in the amplitudes, so for fixed shapes this is the global minimum of the
/// GMWM objective over them; a local solver in u = ln(amplitude) cannot reach it when an
/// amplitude belongs at (or near) zero: there ∂Q/∂u = a·∂Q/∂a vanishes with a, and the solver
/// stops on the flat slope (the weakly identified drift of docs/theory.md §5.7).
///
/// # Errors
/// [`crate::GmwmError::Core`] / `Wavelet` if a component of θ cannot be evaluated.
pub fn exact_amplitudes(
    par: &Parametrization,
    theta: &[f64],
    nu_hat: &[f64],
    weight: &Weight,
    dt: f64,
) -> Result<Vec<f64>> {
    let levels = nu_hat.len();
    let w = weight.whitening();
    let y = w * DVector::from_column_slice(nu_hat);
    let mut design = DMatrix::zeros(levels, par.kinds().len());
    for (c, (&kind, &start)) in par.kinds().iter().zip(par.offsets()).enumerate() {
        let amplitude = par.amplitudes()[c];
        let process =
            Process::from_params(kind, &component_params(kind, &theta[start..amplitude], 1.0))?;
        let g = wv_theoretical(&process, levels, dt)?;
        design.set_column(c, &(w * DVector::from_vec(g)));
    }
    let (a, _) = nnls(&design, &y);
    let mut out = theta.to_vec();
    for (c, (&kind, &i)) in par.kinds().iter().zip(par.amplitudes()).enumerate() {
        out[i] = if kind == ProcessKind::Dr {
            a[c].sqrt()
        } else {
            a[c]
        };
    }
    Ok(out)
}

fn enumerate(
    kinds: &[ProcessKind],
    shapes: &[Vec<Shape>],
    c: usize,
    choice: &mut Vec<usize>,
    visit: &mut impl FnMut(&[usize]),
) {
    if c == kinds.len() {
        visit(choice);
        return;
    }
    let ordered = matches!(kinds[c], ProcessKind::Ar1 | ProcessKind::Gm);
    let previous_rank = (0..c)
        .rev()
        .find(|&k| kinds[k] == kinds[c])
        .map(|k| shapes[k][choice[k]].rank);
    for s in 0..shapes[c].len() {
        if ordered && previous_rank.is_some_and(|r| shapes[c][s].rank >= r) {
            continue;
        }
        choice[c] = s;
        enumerate(kinds, shapes, c + 1, choice, visit);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nnls_matches_the_constrained_optimum() {
        // y = 2·x0 − 1·x1 exactly: unconstrained LS gives a1 < 0, NNLS must set a1 = 0 and
        // fit a0 alone by least squares.
        let x = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 1.0, 1.0, 0.0, 1.0]);
        let y = DVector::from_vec(vec![2.0, 1.0, -1.0]);
        let (a, rss) = nnls(&x, &y);
        assert_eq!(a[1], 0.0);
        assert!((a[0] - 1.5).abs() < 1e-12, "{a}");
        assert!((rss - (0.25 + 0.25 + 1.0)).abs() < 1e-12);
    }
}
