//! Model selection by the wavelet information criterion (docs/theory.md §5.6), over distinct
//! models only (docs/theory.md §5.7, [`crate::equivalence`]).
//!
//! ```text
//! WIC(M) = Q_M(θ̂_M) + 2·tr(Ω·A_M·(A_M'ΩA_M)⁻¹·A_M'·Ω·V),   Ω = diag(V)⁻¹ for every M
//! ```
//!
//! The WIC estimates the prediction error E[(ν̂° − ν(θ̂_M))'Ω(ν̂° − ν(θ̂_M))] against an
//! independent copy ν̂°; candidates are comparable only under one Ω and one V. Both come from
//! the *reference*: the union of the candidates (for [`sub_models`], the largest model), fitted
//! as [`crate::fit()`] does by default, whose model-implied V(θ̂) is consistent whenever some
//! candidate is (the union nests every candidate). Every candidate is then fitted with that V
//! as given ([`CovarianceSource::Given`]), in parallel (rayon; deterministic: each fit is
//! seeded, the ranking order does not depend on the threads).
//!
//! Why not the data-based V̂: at the coarse levels it has 1–4 equivalent degrees of freedom and
//! is low exactly where ν̂ is low, and re-levelling it at each candidate's own first step gave
//! each candidate its own Ω, so the objectives were not comparable.
//!
//! A candidate whose fit has a component the record cannot tell from one of its limits (an
//! AR1 of correlation time 0.4 samples beside, or instead of, a white noise; a random walk of
//! γ² ≈ 0) is replaced by its reduced equivalent ([`reduced_structure`]), refitted, and so on
//! until none is left; the ranking lists each distinct model once, with the candidates that
//! reduced to it. The first row is the best converged model with a finite WIC.

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use so_core::{ModelSpec, Process, ProcessKind, TermSpec};

use crate::equivalence::{Equivalence, reduced_structure};
use crate::error::{GmwmError, Result};
use crate::fit::{CovarianceSource, FitWarning, GmwmConfig, GmwmFit, fit};
use crate::moments::WvMoments;
use crate::objective::Weighting;

/// A candidate that was replaced by a smaller equivalent model.
#[derive(Debug, Clone, PartialEq)]
pub struct Reduction {
    /// The candidate as listed.
    pub from: ModelSpec,
    /// The equivalences applied, in order (each on the previous step's fit).
    pub steps: Vec<Equivalence>,
}

/// One ranked distinct model.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// Its structure.
    pub spec: ModelSpec,
    /// The fit under the common Ω, or why it failed (e.g. more parameters than scales).
    pub fit: std::result::Result<GmwmFit, GmwmError>,
    /// The listed candidates that reduce to this model (not itself).
    pub equivalent: Vec<Reduction>,
}

impl Candidate {
    /// WIC (∞ for a failed fit).
    pub fn wic(&self) -> f64 {
        self.fit.as_ref().map_or(f64::INFINITY, |f| f.wic)
    }

    /// Ranked first among the usable: converged with a finite WIC.
    fn usable(&self) -> bool {
        self.fit
            .as_ref()
            .is_ok_and(|f| f.converged && f.wic.is_finite())
    }
}

/// Where the common V of the ranking comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum ReferenceCovariance {
    /// V(θ̂) of this structure's default fit.
    Model(ModelSpec),
    /// The moments' own V̂ (the reference structure could not be fitted: the reason).
    Data(String),
}

/// Distinct models ranked by WIC, best first.
#[derive(Debug, Clone)]
pub struct Selection {
    /// Converged fits with finite WIC by WIC (ties to fewer parameters), then the others by
    /// WIC, then failed fits.
    pub ranking: Vec<Candidate>,
    /// The source of the common Ω and V.
    pub reference: ReferenceCovariance,
}

impl Selection {
    /// The first row's fit: the selected model. It converged unless no candidate did (then it
    /// is the best non-converged point, `converged` false); `None` when no candidate could be
    /// fitted at all.
    pub fn best(&self) -> Option<&GmwmFit> {
        self.ranking.first().and_then(|c| c.fit.as_ref().ok())
    }

    /// The selected model as `so select` and `so analyze` report it: the first row, refitted
    /// as [`fit()`] does with `config` (its own model-implied V(θ̂) instead of the ranking's
    /// common Ω, which suits the comparison but not the intervals and the J-test; validated in
    /// docs/gmwm_monte_carlo.md). When the refit fails or does not converge, the row's own
    /// fit is kept with a warning. `None` when no candidate could be fitted.
    pub fn refit_best(&self, moments: &WvMoments, config: &GmwmConfig) -> Option<Chosen<'_>> {
        let row = self.best()?;
        let structure = row.model.spec().structure();
        let mut notes = Vec::new();
        if !row.converged {
            notes.push(format!(
                "no candidate's fit converged: {structure} is the best point found, not an optimum"
            ));
        }
        if let ReferenceCovariance::Data(why) = &self.reference {
            notes.push(format!(
                "the ranking's common Ω comes from the data's V̂: the reference model could not be used ({why})"
            ));
        }
        let fit = match fit(&structure, moments, config) {
            Ok(f) if f.converged => f,
            other => {
                let why = match other {
                    Ok(_) => "it did not converge".to_string(),
                    Err(e) => e.to_string(),
                };
                notes.push(format!(
                    "{structure}: the fit with its own model-implied V̂ is not usable ({why}); the ranking's fit (common Ω) is shown"
                ));
                row.clone()
            }
        };
        let mut warnings: Vec<String> = fit.warnings.iter().map(|w| w.to_string()).collect();
        warnings.extend(notes);
        Some(Chosen { row, fit, warnings })
    }
}

/// The selected model of a [`Selection`] ([`Selection::refit_best`]).
#[derive(Debug, Clone)]
pub struct Chosen<'a> {
    /// The first row of the ranking: its WIC and objective are the selection's.
    pub row: &'a GmwmFit,
    /// The same structure fitted as [`fit()`] does: the intervals, the J-test and the
    /// exports come from it.
    pub fit: GmwmFit,
    /// The fit's warnings, then the selection's notes.
    pub warnings: Vec<String>,
}

/// Most components of a largest model whose sub-models [`sub_models`] enumerates
/// (2^20 − 1 ≈ 10⁶ masks).
pub const MAX_SUB_MODEL_COMPONENTS: usize = 20;

/// The distinct non-empty sub-structures of `largest` (each component in or out; repeated
/// kinds such as `3*GM` give one candidate per count, so `3*GM+WN+RW+QN+DR`'s 127 masks are
/// 63 distinct structures, each fitted once), in mask order.
///
/// # Errors
/// [`GmwmError::TooManyComponents`] above [`MAX_SUB_MODEL_COMPONENTS`] components (rather than
/// silently dropping the components beyond it).
pub fn sub_models(largest: &ModelSpec) -> Result<Vec<ModelSpec>> {
    let terms = largest.structure().terms().to_vec();
    let k = terms.len();
    if k > MAX_SUB_MODEL_COMPONENTS {
        return Err(GmwmError::TooManyComponents {
            terms: k,
            max: MAX_SUB_MODEL_COMPONENTS,
        });
    }
    let mut seen = std::collections::HashSet::new();
    Ok((1u32..(1 << k))
        .map(|mask| {
            ModelSpec::new(
                terms
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| mask & (1 << i) != 0)
                    .map(|(_, t)| TermSpec {
                        kind: t.kind,
                        values: None,
                    })
                    .collect(),
            )
        })
        .filter(|spec| seen.insert(spec.to_string()))
        .collect())
}

/// Fits every candidate under the common Ω of the reference (module doc), replaces each by
/// its irreducible equivalent and ranks the distinct models by WIC.
///
/// # Errors
/// [`GmwmError::NoCandidates`]; a fit error is kept in its [`Candidate`], not raised, unless
/// every candidate failed (then the first error).
pub fn select(
    candidates: &[ModelSpec],
    moments: &WvMoments,
    config: &GmwmConfig,
) -> Result<Selection> {
    select_with(candidates, moments, config, |_| {})
}

/// [`select`], calling `on_fit(k)` after each candidate's fit, `k` the number fitted so far
/// (from the fitting threads, in completion order: for a progress display; the refits of
/// reduced models are not counted).
///
/// # Errors
/// As [`select`].
pub fn select_with(
    candidates: &[ModelSpec],
    moments: &WvMoments,
    config: &GmwmConfig,
    on_fit: impl Fn(usize) + Sync,
) -> Result<Selection> {
    if candidates.is_empty() {
        return Err(GmwmError::NoCandidates);
    }
    let (common, reference) = common_moments(candidates, moments, config);
    let given = GmwmConfig {
        weighting: Weighting::Diagonal,
        covariance: CovarianceSource::Given,
        ..*config
    };
    let fitted = AtomicUsize::new(0);
    let listed: Vec<ModelSpec> = candidates.iter().map(ModelSpec::structure).collect();
    let mut fits: HashMap<String, (ModelSpec, std::result::Result<GmwmFit, GmwmError>)> =
        HashMap::new();
    let first: Vec<_> = listed
        .par_iter()
        .map(|spec| {
            let result = fit(spec, &common, &given);
            on_fit(fitted.fetch_add(1, Ordering::Relaxed) + 1);
            result
        })
        .collect();
    for (spec, result) in listed.iter().zip(first) {
        fits.entry(key(spec)).or_insert((spec.clone(), result));
    }
    // Reduce in rounds: the reduced structures not fitted yet are fitted together.
    loop {
        let pending: Vec<ModelSpec> = {
            let mut seen = std::collections::HashSet::new();
            fits.values()
                .filter_map(|(spec, result)| next_step(spec, result.as_ref().ok()?))
                .map(|(reduced, _)| reduced)
                .filter(|r| !fits.contains_key(&key(r)) && seen.insert(key(r)))
                .collect()
        };
        if pending.is_empty() {
            break;
        }
        let refits: Vec<_> = pending
            .par_iter()
            .map(|spec| fit(spec, &common, &given))
            .collect();
        for (spec, result) in pending.into_iter().zip(refits) {
            fits.insert(key(&spec), (spec, result));
        }
    }
    let mut rows: Vec<Candidate> = Vec::new();
    let mut row_of: HashMap<String, usize> = HashMap::new();
    for spec in &listed {
        let (end, steps) = follow(spec, &fits);
        let end_key = key(&end);
        let row = *row_of.entry(end_key.clone()).or_insert_with(|| {
            let (spec, result) = &fits[&end_key];
            rows.push(Candidate {
                spec: spec.clone(),
                fit: result.clone(),
                equivalent: Vec::new(),
            });
            rows.len() - 1
        });
        if !steps.is_empty() && !rows[row].equivalent.iter().any(|r| r.from == *spec) {
            rows[row].equivalent.push(Reduction {
                from: spec.clone(),
                steps,
            });
        }
    }
    rows.sort_by(|a, b| {
        let rank = |c: &Candidate| match &c.fit {
            Ok(_) if c.usable() => 0,
            Ok(_) => 1,
            Err(_) => 2,
        };
        rank(a).cmp(&rank(b)).then_with(|| {
            let (wa, wb) = (a.wic(), b.wic());
            let tie = (wa - wb).abs() <= 1e-9 * wa.abs().max(wb.abs());
            if tie {
                a.spec.n_params().cmp(&b.spec.n_params())
            } else {
                wa.total_cmp(&wb)
            }
        })
    });
    if rows.iter().all(|c| c.fit.is_err()) {
        return Err(rows.swap_remove(0).fit.unwrap_err());
    }
    Ok(Selection {
        ranking: rows,
        reference,
    })
}

/// The moments with the common V (module doc) as a given full covariance.
fn common_moments(
    candidates: &[ModelSpec],
    moments: &WvMoments,
    config: &GmwmConfig,
) -> (WvMoments, ReferenceCovariance) {
    let union = union_structure(candidates);
    let reference = GmwmConfig {
        weighting: Weighting::Diagonal,
        covariance: CovarianceSource::Model,
        ..*config
    };
    match fit(&union, moments, &reference) {
        Ok(f) if let Some(ring) = longest_ring_down(&f).filter(|&t| t > f.n as f64) => (
            moments.clone(),
            ReferenceCovariance::Data(format!(
                "{union}: its fit has an AR(p) whose oscillation rings down over {ring:.3e} samples, longer than the record's {}: its V(θ̂) treats the record as one realisation of that oscillation and cannot weight the candidates",
                f.n
            )),
        ),
        Ok(f) if f.wv_covariance.iter().all(|v| v.is_finite()) => (
            WvMoments {
                covariance: f.wv_covariance,
                full_covariance: true,
                ..moments.clone()
            },
            ReferenceCovariance::Model(union),
        ),
        Ok(_) => (
            moments.clone(),
            ReferenceCovariance::Data(format!(
                "{union}: its model-implied covariance is not finite"
            )),
        ),
        Err(e) => (
            moments.clone(),
            ReferenceCovariance::Data(format!("{union}: {e}")),
        ),
    }
}

/// `largest` with an AR(2) resonator added (`None` when it has an AR(p) term already): the
/// largest model for a record with a significant spectral line. A narrow band of the PSD is an AR(2)
/// with complex inverse roots r·e^(±iω) (centre ω/(2πΔt), half-power width ≈ (1 − r)/(πΔt));
/// no broadband term (WN, QN, RW, DR, GM) has one, and without it the white noise absorbs the
/// line's variance at the fine scales (docs/model_selection.md).
pub fn with_resonator(largest: &ModelSpec) -> Option<ModelSpec> {
    let terms = largest.terms();
    if terms
        .iter()
        .any(|t| matches!(t.kind, ProcessKind::Ar { .. }))
    {
        return None;
    }
    let resonator = TermSpec {
        kind: ProcessKind::Ar { p: 2 },
        values: None,
    };
    Some(ModelSpec::new(
        terms.iter().cloned().chain([resonator]).collect(),
    ))
}

/// The longest e-folding time, in samples, of the fit's AR(p) terms
/// ([`so_core::arma::ring_down_samples`]; `None` without one). A fit can reach an AR(2)'s
/// undamped limit (φ₂ → −1 with σ²_w → 0: a sinusoid of random phase), where the
/// model-implied covariance of ν̂ has about one degree of freedom per level.
fn longest_ring_down(fit: &GmwmFit) -> Option<f64> {
    fit.model
        .components()
        .iter()
        .filter_map(|c| match c {
            Process::Ar(ar) => Some(so_core::arma::ring_down_samples(ar.phi())),
            _ => None,
        })
        .reduce(f64::max)
}

/// The smallest structure that nests every candidate: each kind as often as the candidate
/// that has it most, in order of first appearance.
fn union_structure(candidates: &[ModelSpec]) -> ModelSpec {
    let mut counts: Vec<(ProcessKind, usize)> = Vec::new();
    for spec in candidates {
        let mut here: Vec<(ProcessKind, usize)> = Vec::new();
        for kind in spec.kinds() {
            match here.iter_mut().find(|(k, _)| *k == kind) {
                Some((_, n)) => *n += 1,
                None => here.push((kind, 1)),
            }
        }
        for (kind, n) in here {
            match counts.iter_mut().find(|(k, _)| *k == kind) {
                Some((_, m)) => *m = (*m).max(n),
                None => counts.push((kind, n)),
            }
        }
    }
    ModelSpec::new(
        counts
            .into_iter()
            .flat_map(|(kind, n)| std::iter::repeat_n(TermSpec { kind, values: None }, n))
            .collect(),
    )
}

/// A structure's identity whatever the order of its terms.
fn key(spec: &ModelSpec) -> String {
    let mut names: Vec<String> = spec
        .kinds()
        .iter()
        .map(|k| {
            ModelSpec::new(vec![TermSpec {
                kind: *k,
                values: None,
            }])
            .to_string()
        })
        .collect();
    names.sort();
    names.join("+")
}

/// The reduction a fit calls for: its not-identified component of smallest ratio (the most
/// clearly equivalent; the others are re-judged on the refit).
fn next_step(spec: &ModelSpec, fit: &GmwmFit) -> Option<(ModelSpec, Equivalence)> {
    if !fit.converged {
        return None;
    }
    let step = fit
        .warnings
        .iter()
        .filter_map(|w| match w {
            FitWarning::NotIdentified(e) => Some(*e),
            _ => None,
        })
        .min_by(|a, b| a.ratio.total_cmp(&b.ratio))?;
    Some((reduced_structure(spec, &step)?, step))
}

/// Follows a candidate's reductions through the fitted structures to its irreducible end.
fn follow(
    spec: &ModelSpec,
    fits: &HashMap<String, (ModelSpec, std::result::Result<GmwmFit, GmwmError>)>,
) -> (ModelSpec, Vec<Equivalence>) {
    let mut current = spec.clone();
    let mut steps = Vec::new();
    // Each step removes a parameter, so the chain is shorter than the parameter count.
    for _ in 0..=spec.n_params() {
        let Some((_, Ok(f))) = fits.get(&key(&current)) else {
            break;
        };
        let Some((reduced, step)) = next_step(&current, f) else {
            break;
        };
        if !matches!(fits.get(&key(&reduced)), Some((_, Ok(_)))) {
            break;
        }
        steps.push(step);
        current = reduced;
    }
    (current, steps)
}
