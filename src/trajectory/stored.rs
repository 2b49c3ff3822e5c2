//! Fitted series kept in the scene's model file, so a retarget can name one as `barma:NAME`.
//!
//! The model file ([`crate::keymotion::file`]) has a `series` section of named values in each
//! owner's own form; a trajectory stores a [`StoredSeries`] there: the compact fitted model
//! and the series it was fitted on (each forecast block starts from p of its values). Values
//! are sway angles in radians.

use std::path::Path;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::error::InputError;
use crate::keymotion::file::KeyMotionModel;

use super::model::{ArmaModel, MAX_KERNELS, MAX_ORDER};

/// A fitted series as stored under its name in the model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StoredSeries {
    /// The compact fitted (B)ARMA model.
    pub model: ArmaModel,
    /// The series it was fitted on (radians, one value per frame).
    pub history: Vec<f64>,
}

impl StoredSeries {
    /// What is wrong with a stored series a forecaster could not play, if anything.
    pub fn problem(&self) -> Option<String> {
        let m = &self.model;
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if m.p() == 0 || m.p() > MAX_ORDER || m.q() > MAX_ORDER {
            return Some(format!(
                "orders p = {}, q = {} are outside 1..={MAX_ORDER}",
                m.p(),
                m.q()
            ));
        }
        if m.kernels.len() > MAX_KERNELS {
            return Some(format!(
                "{} kernels, at most {MAX_KERNELS}",
                m.kernels.len()
            ));
        }
        if let Some(plane) = &m.plane
            && (plane.mean.len() != m.p() || plane.rows.iter().any(|r| r.len() != m.p()))
        {
            return Some("the kernel plane does not match the order p".into());
        }
        let numbers_ok = finite(&m.phi)
            && finite(&m.kappa)
            && finite(&[m.intercept, m.innovation_scale, m.range[0], m.range[1]])
            && m.kernels
                .iter()
                .all(|k| finite(&k.centre) && finite(&k.precision) && k.weight.is_finite());
        if !numbers_ok {
            return Some("the model holds a value that is not a finite number".into());
        }
        if self.history.len() < m.p() || !finite(&self.history) {
            return Some(format!(
                "the history needs at least p = {} finite values, has {}",
                m.p(),
                self.history.len()
            ));
        }
        None
    }
}

/// Stores `series` under `name` in the model file at `path`, keeping everything else in it
/// (a file that does not exist yet starts with no key-motions; `inbetween fit` adds them).
pub fn store_series(path: &Path, name: &str, series: &StoredSeries) -> Result<(), InputError> {
    let mut file = if path.exists() {
        KeyMotionModel::load(path)?
    } else {
        KeyMotionModel {
            inputs_hash: String::new(),
            components: Vec::new(),
            series: Default::default(),
        }
    };
    let value = serde_json::to_value(series)
        .map_err(|e| InputError::file(path, format!("cannot encode series `{name}`: {e}")))?;
    file.series.insert(name.to_string(), value);
    file.save(path)
}

/// The series stored under `name` in the model file at `path`, checked playable.
pub fn load_series(path: &Path, name: &str) -> Result<Arc<StoredSeries>, InputError> {
    if !path.is_file() {
        return Err(InputError::file(
            path,
            format!(
                "no model file for barma:{name}; fit a series into it with `inbetween trajectory pendulum ... --store {} --name {name}`",
                path.display()
            ),
        ));
    }
    let file = KeyMotionModel::load(path)?;
    let value = file.series.get(name).ok_or_else(|| {
        let names: Vec<&str> = file.series.keys().map(String::as_str).collect();
        InputError::file(
            path,
            format!(
                "no series `{name}` (stored: {})",
                if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                }
            ),
        )
    })?;
    let series: StoredSeries = serde_json::from_value(value.clone()).map_err(|e| {
        InputError::file(
            path,
            format!("series `{name}` is not a fitted trajectory: {e}"),
        )
    })?;
    if let Some(problem) = series.problem() {
        return Err(InputError::file(
            path,
            format!("series `{name}`: {problem}"),
        ));
    }
    Ok(Arc::new(series))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `d_t = 2 cos(w) d_{t-1} - d_{t-2}`: a sinusoid, stored and read back.
    pub(crate) fn oscillator() -> StoredSeries {
        let w: f64 = 0.2;
        let history: Vec<f64> = (0..60).map(|n| 0.1 * (w * n as f64).sin()).collect();
        StoredSeries {
            model: ArmaModel {
                intercept: 0.0,
                phi: vec![2.0 * w.cos(), -1.0],
                kappa: vec![],
                plane: None,
                kernels: vec![],
                innovation_scale: 0.001,
                range: [-0.1, 0.1],
                amplitude: 0.1,
            },
            history,
        }
    }

    #[test]
    fn a_series_survives_the_model_file_and_bad_ones_are_named() {
        let dir = testkit::TempDir::new("stored-series").unwrap();
        let path = dir.path().join("scene.model");
        let err = load_series(&path, "sway").unwrap_err().to_string();
        assert!(err.contains("no model file for barma:sway"), "{err}");
        store_series(&path, "sway", &oscillator()).unwrap();
        assert_eq!(*load_series(&path, "sway").unwrap(), oscillator());
        let err = load_series(&path, "bush").unwrap_err().to_string();
        assert!(err.contains("no series `bush` (stored: sway)"), "{err}");
        let mut bad = oscillator();
        bad.history.truncate(1);
        store_series(&path, "short", &bad).unwrap();
        let err = load_series(&path, "short").unwrap_err().to_string();
        assert!(err.contains("series `short`: the history needs"), "{err}");
        assert_eq!(*load_series(&path, "sway").unwrap(), oscillator(), "kept");
    }
}
