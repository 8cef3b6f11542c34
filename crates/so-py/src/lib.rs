//! Python bindings of the sensor-orientation crates: the native module
//! `sensor_orientation._native` behind the Python package of `python/sensor_orientation`
//! (docs/python.md).
//!
//! Every function takes numpy float64 arrays (copied in while the GIL is held), computes with
//! the GIL released, and returns arrays and plain dicts that the Python layer wraps in result
//! objects. Library errors become the exceptions of [`errors`] with the CLI's message.
//! Built by maturin (`pip install ./crates/so-py`); abi3, one wheel for CPython ≥ 3.9.

mod allan;
mod convert;
mod core;
pub mod errors;
mod gmwm;
mod spectral;
mod wavelet;

use pyo3::prelude::*;

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_function(wrap_pyfunction!(allan::allan_analysis, m)?)?;
    m.add_function(wrap_pyfunction!(allan::allan_dev, m)?)?;
    m.add_function(wrap_pyfunction!(allan::gradev_dev, m)?)?;
    m.add_function(wrap_pyfunction!(wavelet::wvar, m)?)?;
    m.add_function(wrap_pyfunction!(wavelet::identify, m)?)?;
    m.add_function(wrap_pyfunction!(wavelet::theory_wv, m)?)?;
    m.add_function(wrap_pyfunction!(wavelet::theory_av, m)?)?;
    m.add_function(wrap_pyfunction!(wavelet::components, m)?)?;
    m.add_function(wrap_pyfunction!(gmwm::gmwm_fit, m)?)?;
    m.add_function(wrap_pyfunction!(gmwm::gmwm_select, m)?)?;
    m.add_function(wrap_pyfunction!(core::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(core::discretize, m)?)?;
    m.add_function(wrap_pyfunction!(spectral::psd, m)?)?;
    m.add_function(wrap_pyfunction!(spectral::acf, m)?)?;
    m.add_function(wrap_pyfunction!(spectral::analysis_largest, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
