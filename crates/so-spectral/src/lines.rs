//! Spectral lines: narrow bands where the PSD stands far above its neighbourhood — a vibration,
//! a mechanical resonance, an aliased supply frequency, building sway. No stochastic component
//! of the noise models (WN, QN, RW, GM, …) has one, so a fit of those models to a record with a
//! strong line compromises over every scale the line touches; [`spectral_lines`] finds them so
//! that the user is told.
//!
//! Test, per bin k of a Welch estimate Ŝ with ν equivalent degrees of freedom (Hann, 50 %
//! overlap, [`crate::confidence`]): the reference is the running median M_k of Ŝ over the
//! 2h + 1 bins centred on k (h = max(16, k/4): ±25 % in frequency, so that a resonance a few
//! hertz wide does not hide in its own median; narrower near the ends of the tested range so
//! that the window stays centred). For a smooth spectrum Ŝ_k ≈ S_k·χ²_ν/ν, and the median of a
//! monotone stretch of S is its centre value, so M_k ≈ S_k·m_ν with m_ν = median(χ²_ν)/ν
//! even on a steep 1/f² slope. Bin k is in a line when
//!
//! ```text
//! Ŝ_k / M_k  >  χ²_ν(1 − α/K) / (ν·m_ν)
//! ```
//!
//! (Bonferroni over the K bins tested, family-wise level α = 1 %); adjacent flagged bins form
//! one line. Its power is the excess Σ (Ŝ_k − M_k)·Δf over its bins (a one-sided density
//! integrates to the variance), stated as a fraction of the record's variance.

use statrs::distribution::{ChiSquared, ContinuousCDF};

use crate::error::{Result, SpectralError};
use crate::welch::{WelchParams, welch};

/// Smallest half-width h of the running median, in bins; above bin 64 it is k/4 (±25 % in
/// frequency), so that a resonance a few hertz wide is measured against the spectrum around
/// it rather than against itself.
const MEDIAN_HALF_WIDTH: usize = 16;
/// Family-wise false-alarm probability of the test over all bins of a record.
pub const FAMILY_ALPHA: f64 = 0.01;
/// Lines carrying less of the variance than this are not significant for a noise model: they
/// move no wavelet-variance level by more than its sampling error on records people model.
pub const SIGNIFICANT_FRACTION: f64 = 1e-3;
/// Longest segment used: 4096 samples (0.024 Hz at 100 Hz).
const MAX_SEGMENT: usize = 4096;
/// Shortest segment worth testing (its bins are 2h + 1 wide at least four times over).
const MIN_SEGMENT: usize = 256;
/// Fewest segments averaged, so that ν stays large and the chi-square test is sharp.
const MIN_SEGMENTS: usize = 16;
/// Lowest bins skipped: the per-segment mean removal lowers bins 0 and 1 (see
/// [`crate::confidence`]), which would make bin 2 look high.
const FIRST_BIN: usize = 3;

/// One spectral line.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectralLine {
    /// Lowest and highest frequency of its flagged bins (Hz).
    pub band: (f64, f64),
    /// Frequency of its largest ratio (Hz).
    pub peak: f64,
    /// Largest Ŝ_k/M_k over its bins.
    pub ratio: f64,
    /// Excess variance Σ (Ŝ_k − M_k)·Δf (u²).
    pub power: f64,
    /// `power` over the record's variance.
    pub fraction: f64,
}

/// The spectral lines of `x` sampled at `fs` Hz (module doc), strongest power first. A record
/// shorter than `MIN_SEGMENTS` (16) segments of 256 samples cannot resolve a line against its
/// neighbourhood: the result is empty.
///
/// # Errors
/// [`SpectralError::NonFinite`] for a NaN/∞ sample, and the Welch estimator's errors.
pub fn spectral_lines(x: &[f64], fs: f64) -> Result<Vec<SpectralLine>> {
    // Segments overlap by half: K segments of L span (K + 1)·L/2 samples.
    let fitting = x.len() * 2 / (MIN_SEGMENTS + 1);
    let nperseg = (fitting.max(1).ilog2() as usize).min(MAX_SEGMENT.ilog2() as usize);
    let nperseg = 1usize << nperseg;
    if nperseg < MIN_SEGMENT {
        return Ok(Vec::new());
    }
    let spectrum = welch(
        x,
        &WelchParams {
            nperseg: Some(nperseg),
            fs,
            ..WelchParams::default()
        },
    )?;
    let nu = spectrum.edf;
    let chi = ChiSquared::new(nu)
        .map_err(|_| SpectralError::Unsupported("degrees of freedom must be positive"))?;
    let psd = &spectrum.psd;
    // The Nyquist bin has half the degrees of freedom: left out with the lowest bins.
    let tested = FIRST_BIN..psd.len().saturating_sub(1);
    if tested.len() < 2 * MEDIAN_HALF_WIDTH + 1 {
        return Ok(Vec::new());
    }
    let median_factor = chi.inverse_cdf(0.5) / nu;
    let threshold =
        chi.inverse_cdf(1.0 - FAMILY_ALPHA / tested.len() as f64) / (nu * median_factor);
    let df = spectrum.freq[1] - spectrum.freq[0];
    let variance: f64 = psd.iter().sum::<f64>() * df;
    let mut lines: Vec<SpectralLine> = Vec::new();
    let mut window = Vec::with_capacity(2 * MEDIAN_HALF_WIDTH + 1);
    let mut open = false;
    for k in tested.clone() {
        // Symmetric about k also at the ends of the range (narrower there): a one-sided
        // window on a steep slope would put its median far from S_k.
        let h = MEDIAN_HALF_WIDTH
            .max(k / 4)
            .min(k - tested.start)
            .min(tested.end - 1 - k);
        window.clear();
        window.extend_from_slice(&psd[k - h..=k + h]);
        let mid = window.len() / 2;
        let (_, &mut median, _) = window.select_nth_unstable_by(mid, f64::total_cmp);
        let ratio = psd[k] / median;
        if ratio.is_nan() || ratio <= threshold {
            open = false;
            continue;
        }
        let f = spectrum.freq[k];
        let excess = (psd[k] - median) * df;
        match lines.last_mut().filter(|_| open) {
            Some(line) => {
                line.band.1 = f;
                line.power += excess;
                if ratio > line.ratio {
                    line.ratio = ratio;
                    line.peak = f;
                }
            }
            None => lines.push(SpectralLine {
                band: (f, f),
                peak: f,
                ratio,
                power: excess,
                fraction: 0.0,
            }),
        }
        open = true;
    }
    for line in &mut lines {
        line.fraction = line.power / variance;
    }
    lines.sort_by(|a, b| b.power.total_cmp(&a.power));
    Ok(lines)
}

/// The lines of [`spectral_lines`] carrying at least [`SIGNIFICANT_FRACTION`] of the variance,
/// strongest first: the ones a noise model has to answer for (a warning, or an AR(2)
/// resonator among the candidates).
///
/// # Errors
/// As [`spectral_lines`].
pub fn significant_lines(x: &[f64], fs: f64) -> Result<Vec<SpectralLine>> {
    Ok(spectral_lines(x, fs)?
        .into_iter()
        .filter(|line| line.fraction >= SIGNIFICANT_FRACTION)
        .collect())
}
