//! Kalibr's IMU noise figures of a fitted channel (docs/theory.md §6.5), as `so analyze`
//! writes them to imu.yaml and summary.json: the model's white and random-walk parts, and
//! where the model has none, the IEEE Std 952 read-out's N or the largest random walk the
//! wavelet variance allows.

use so_wavelet::allan::{IeeeCoefficients, IeeeTerm};

use crate::equivalence::white_equivalent;
use crate::fit::GmwmFit;

/// A channel's Kalibr figures, in its input units (`None`, with its note, when neither the
/// model nor the record gives one).
#[derive(Debug, Clone, PartialEq)]
pub struct KalibrFigures {
    /// N (u/√Hz).
    pub noise_density: Option<f64>,
    /// Where N comes from, when not only from WN.
    pub density_note: Option<String>,
    /// K (u/s/√Hz), or its upper bound.
    pub random_walk: Option<f64>,
    /// Where K comes from, when not only from RW.
    pub walk_note: Option<String>,
    /// `random_walk` is an upper bound: the model has no random walk.
    pub walk_is_bound: bool,
}

/// The AR(p) terms of a fit and the noise density N = sqrt(S(0)·Δt) of their summed
/// low-frequency PSD ([`white_equivalent`]): for a model without a white part whose AR(2) rings
/// too long to be folded into one, the white noise it acts as over longer scales, to set beside
/// the read-out's N.
fn ar_low_frequency_density(
    best: &GmwmFit,
    names: &impl Fn(&[usize]) -> String,
) -> Option<(String, f64)> {
    let terms: Vec<usize> = (0..best.components.len())
        .filter(|&i| matches!(best.model.components()[i], so_core::Process::Ar(_)))
        .collect();
    let s0: f64 = terms
        .iter()
        .filter_map(|&i| white_equivalent(&best.model.components()[i], best.dt))
        .sum();
    (!terms.is_empty() && s0 > 0.0).then(|| (names(&terms), (s0 * best.dt).sqrt()))
}

/// The Kalibr figures of a fit: its white and random-walk parts
/// ([`GmwmFit::kalibr_white_within`] the shortest τ of the IEEE read-out's N, so that a term
/// white wherever N was measured counts as white); without a white part the read-out's N,
/// without a random walk the largest one the WV allows ([`GmwmFit::random_walk_bound`]). `number` writes the τ of a bound's note (the caller's
/// format: the CLI's tables print six significant digits).
pub fn kalibr_figures(
    best: &GmwmFit,
    ieee: &IeeeCoefficients,
    number: impl Fn(f64) -> String,
) -> KalibrFigures {
    // Terms white wherever the read-out measured N are part of what it measured.
    let k = best.kalibr_white_within(
        ieee.get(IeeeTerm::RandomWalkAngle)
            .map_or(best.dt, |n| n.tau_range.0),
    );
    let names = |idx: &[usize]| -> String {
        idx.iter()
            .map(|&i| format!("{}[{i}]", best.components[i].name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (noise_density, density_note) = match k.noise_density {
        Some(d) if k.white_equivalents.is_empty() => (Some(d), None),
        Some(d) => (
            Some(d),
            Some(format!(
                "includes the white-noise equivalent (same low-frequency density) of the short-memory {} (correlation time within one sample or below the shortest τ of the read-out's N)",
                names(&k.white_equivalents)
            )),
        ),
        None => match ieee.get(IeeeTerm::RandomWalkAngle) {
            Some(n) => (
                Some(n.value),
                Some(format!(
                    "the model has no white part: the IEEE Std 952 read-out's N{}",
                    ar_low_frequency_density(best, &names)
                        .map(|(who, d)| format!(
                            " (the low-frequency density of its {who} is that of a white noise of {:.3} × that N)",
                            d / n.value
                        ))
                        .unwrap_or_default()
                )),
            ),
            None => (
                None,
                Some("no noise density: the model has no white part and the IEEE read-out does not see N".into()),
            ),
        },
    };
    let walk_is_bound = k.random_walk.is_none();
    let (random_walk, walk_note) = match k.random_walk {
        Some(w) if k.walk_equivalents.is_empty() => (Some(w), None),
        Some(w) => (
            Some(w),
            Some(format!(
                "includes the random-walk equivalent of the {} longer than the record",
                names(&k.walk_equivalents)
            )),
        ),
        None => match best.random_walk_bound() {
            Some(bound) => (
                Some(bound.random_walk),
                Some(format!(
                    "no random walk in the model: upper bound ({:.1} % one-sided) from the WV at τ = {} s",
                    100.0 * (1.0 - best.alpha / 2.0),
                    number(bound.tau)
                )),
            ),
            None => (
                None,
                Some("no random walk: the model has none and the WV gives no finite bound".into()),
            ),
        },
    };
    KalibrFigures {
        noise_density,
        density_note,
        random_walk,
        walk_note,
        walk_is_bound,
    }
}
