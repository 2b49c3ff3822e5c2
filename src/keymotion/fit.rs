//! Fitting every component of a character: regression then key-motions, components in
//! parallel on the available cores, progress reported through a callback (the command line
//! draws the bar; this module never prints).

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use glam::Vec2;
use nalgebra::Point2;

use super::file::{FitSummary, FittedComponent};
use super::{AttachedBone, Interpolation, key_motions};
use crate::regress::{FieldSettings, RegressError, fit_displacement_field};

/// One component's data for the fit.
#[derive(Debug, Clone)]
pub struct ComponentInput {
    /// Name shown in the summary and stored in the model file.
    pub name: String,
    /// Anchor positions in pose A.
    pub anchors: Vec<Point2<f64>>,
    /// Their correspondences in pose B.
    pub targets: Vec<Point2<f64>>,
    /// Pose A's contour points per piece, to be moved into the key-motions.
    pub pieces: Vec<Vec<Vec2>>,
    /// The skeleton bone the component hangs on, if any (rigid mode follows it).
    pub bone: Option<AttachedBone>,
}

/// A finished component with its wall time (kept out of the model file).
#[derive(Debug, Clone)]
pub struct ComponentResult {
    /// What goes into the model file.
    pub fitted: FittedComponent,
    /// Time of the regression and key-motions.
    pub elapsed: Duration,
}

/// A component that could not be fitted, by name.
#[derive(Debug, thiserror::Error)]
#[error("component `{name}`: {source}")]
pub struct ComponentError {
    /// The component's name.
    pub name: String,
    /// Why.
    #[source]
    pub source: RegressError,
}

/// Fit every component on up to `threads` threads (each its own chain, seeded by the
/// settings' seed plus the component index, so results do not depend on the scheduling).
/// `on_done(finished_count, name)` is called as each component finishes. Results come back
/// in input order; the first failing component (in input order) is the error.
pub fn fit_components(
    inputs: &[ComponentInput],
    settings: &FieldSettings,
    mode: Interpolation,
    threads: usize,
    on_done: &(dyn Fn(usize, &str) + Sync),
) -> Result<Vec<ComponentResult>, ComponentError> {
    let all: Vec<usize> = (0..inputs.len()).collect();
    fit_selected(inputs, &all, settings, mode, threads, on_done)
}

/// [`fit_components`] on the components `selected` (indices into `inputs`) only, each
/// seeded by its index in `inputs`, so each result is the one the whole fit gives it (a
/// reload refits only the components whose inputs changed). Results come back in
/// `selected`'s order.
pub fn fit_selected(
    inputs: &[ComponentInput],
    selected: &[usize],
    settings: &FieldSettings,
    mode: Interpolation,
    threads: usize,
    on_done: &(dyn Fn(usize, &str) + Sync),
) -> Result<Vec<ComponentResult>, ComponentError> {
    let next = AtomicUsize::new(0);
    let finished = AtomicUsize::new(0);
    let slots: Mutex<Vec<Option<Result<ComponentResult, ComponentError>>>> =
        Mutex::new(selected.iter().map(|_| None).collect());
    let worker = || {
        loop {
            let slot = next.fetch_add(1, Ordering::Relaxed);
            let Some((&index, input)) = selected.get(slot).and_then(|i| Some((i, inputs.get(*i)?)))
            else {
                break;
            };
            let result = fit_one(input, index, settings, mode);
            let done = finished.fetch_add(1, Ordering::Relaxed) + 1;
            on_done(done, &input.name);
            if let Ok(mut slots) = slots.lock() {
                slots[slot] = Some(result);
            }
        }
    };
    std::thread::scope(|scope| {
        for _ in 1..threads.clamp(1, selected.len().max(1)) {
            scope.spawn(worker);
        }
        worker();
    });
    let slots = slots
        .into_inner()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    slots
        .into_iter()
        .zip(selected.iter().map(|&i| &inputs[i]))
        .map(|(slot, input)| {
            slot.unwrap_or_else(|| {
                Err(ComponentError {
                    name: input.name.clone(),
                    source: RegressError::Shape("the component's fit did not finish".into()),
                })
            })
        })
        .collect()
}

fn fit_one(
    input: &ComponentInput,
    index: usize,
    settings: &FieldSettings,
    mode: Interpolation,
) -> Result<ComponentResult, ComponentError> {
    let started = std::time::Instant::now();
    let wrap = |source| ComponentError {
        name: input.name.clone(),
        source,
    };
    let mut settings = settings.clone();
    settings.sampler.seed = settings.sampler.seed.wrapping_add(index as u64);
    let field = fit_displacement_field(&input.anchors, &input.targets, &settings).map_err(wrap)?;
    let key_motions =
        key_motions(&input.pieces, &field, mode, input.bone.as_ref()).map_err(wrap)?;
    Ok(ComponentResult {
        fitted: FittedComponent {
            name: input.name.clone(),
            key_motions,
            summary: FitSummary::from(field.diagnostics()),
        },
        elapsed: started.elapsed(),
    })
}
