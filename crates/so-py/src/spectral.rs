//! PSD (Welch, periodogram) and the sample autocorrelation, equal to scipy.signal's and
//! MATLAB's xcorr for the same arguments (docs/theory.md §4.2–4.3).

use numpy::PyReadonlyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use so_spectral::{
    CorrelationParams, PeriodogramParams, Sides, WelchParams, WelchPlan, WindowKind, WindowSpec,
    autocorrelation, periodogram,
};

use crate::convert::{samples, set_array};
use crate::errors::{bad_argument, py};

/// `so psd`: one-sided (or two-sided) PSD in u²/Hz (`scaling="density"`) with the χ² band at
/// `ci` when given.
#[pyfunction]
#[pyo3(signature = (data, fs, method, window, nperseg, noverlap, nfft, detrend, scaling, two_sided, ci))]
#[allow(clippy::too_many_arguments)]
pub fn psd<'py>(
    py_: Python<'py>,
    data: PyReadonlyArray1<'py, f64>,
    fs: f64,
    method: &str,
    window: Option<&str>,
    nperseg: Option<usize>,
    noverlap: Option<usize>,
    nfft: Option<usize>,
    detrend: &str,
    scaling: &str,
    two_sided: bool,
    ci: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let detrend = py(detrend.parse())?;
    let scaling = py(scaling.parse())?;
    let sides = if two_sided {
        Sides::TwoSided
    } else {
        Sides::OneSided
    };
    // scipy's defaults: Hann for Welch, boxcar for the periodogram.
    let (welch, default_window) = match method {
        "welch" => (true, WindowKind::Hann),
        "periodogram" => (false, WindowKind::Boxcar),
        other => {
            return Err(bad_argument(format!(
                "method must be \"welch\" or \"periodogram\", got {other:?}"
            )));
        }
    };
    let kind = match window {
        Some(name) => py(name.parse::<WindowKind>())?,
        None => default_window,
    };
    let window = WindowSpec::periodic(kind);
    if !welch && (nperseg.is_some() || noverlap.is_some()) {
        return Err(bad_argument(
            "nperseg and noverlap apply to method=\"welch\" only",
        ));
    }
    let x = samples(&data)?;
    let spectrum = py(py_.detach(|| {
        if welch {
            let params = WelchParams {
                window,
                nperseg,
                noverlap,
                nfft,
                detrend,
                scaling,
                sides,
                fs,
                ..WelchParams::default()
            };
            WelchPlan::new(&params)?.process(&x)
        } else {
            let params = PeriodogramParams {
                window,
                nfft,
                detrend,
                scaling,
                sides,
                fs,
            };
            periodogram(&x, &params)
        }
    }))?;
    let d = PyDict::new(py_);
    if let Some(level) = ci {
        let (lo, hi) = py(spectrum.confidence_interval(level))?;
        set_array(&d, "ci_low", lo)?;
        set_array(&d, "ci_high", hi)?;
    }
    d.set_item("n_segments", spectrum.n_segments)?;
    d.set_item("edf", spectrum.edf)?;
    d.set_item("nfft", spectrum.nfft)?;
    d.set_item("window", spectrum.window.clone())?;
    set_array(&d, "freq", spectrum.freq)?;
    set_array(&d, "psd", spectrum.psd)?;
    Ok(d)
}

/// `so ac`: the autocorrelation at lags 0..max_lag with a MATLAB xcorr scaling.
#[pyfunction]
pub fn acf<'py>(
    py_: Python<'py>,
    data: PyReadonlyArray1<'py, f64>,
    fs: f64,
    max_lag: Option<usize>,
    scale: &str,
    demean: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let params = CorrelationParams {
        max_lag,
        scale: py(scale.parse())?,
        demean,
    };
    let x = samples(&data)?;
    let ac = py(py_.detach(|| autocorrelation(&x, &params)))?;
    let d = PyDict::new(py_);
    set_array(&d, "lag", ac.lags.iter().map(|&k| k as f64).collect())?;
    set_array(&d, "tau", ac.tau(fs))?;
    set_array(&d, "ac", ac.values)?;
    d.set_item("scale", params.scale.to_string())?;
    d.set_item("demean", demean)?;
    Ok(d)
}

/// The largest model `so analyze` uses without `--max-model`: `largest` with an AR(2)
/// resonator ([`so_gmwm::with_resonator`]) when `data` (sampled at `fs` Hz) has a significant
/// spectral line ([`so_spectral::significant_lines`]), with that line's (peak [Hz], fraction
/// of the variance); else `largest` and `None`.
#[pyfunction]
pub fn analysis_largest<'py>(
    py_: Python<'py>,
    data: PyReadonlyArray1<'py, f64>,
    fs: f64,
    largest: &str,
) -> PyResult<(String, Option<(f64, f64)>)> {
    let spec: so_core::ModelSpec = py(largest.parse())?;
    let x = samples(&data)?;
    let lines = py(py_.detach(|| so_spectral::significant_lines(&x, fs)))?;
    let resonance = lines
        .first()
        .and_then(|line| Some((so_gmwm::with_resonator(&spec)?, line)));
    Ok(match resonance {
        Some((with, line)) => (with.to_string(), Some((line.peak, line.fraction))),
        None => (spec.to_string(), None),
    })
}
