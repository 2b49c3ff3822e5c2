//! Trajectories: where motion between and beyond the key poses comes from.
//!
//! A time-series model, the paper's Bayesian ARMA (BARMA), is fitted offline to a series (a
//! pendulum angle, a character's phase along its key-motions) and forecast frame by frame at
//! run time. Data and state are split: an [`ArmaModel`] is the immutable fitted form, a
//! [`Forecaster`] the few hundred bytes of playback state that step it without allocating.
//!
//! - `pendulum`: the damped, wind-driven simple pendulum (RK4), the physical source of sway.
//! - `fit`: Hannan-Rissanen (long AR, then regression on lags and lagged innovations).
//! - `barma`: the same plus ERBF kernels over the lag vector's principal plane, fitted by
//!   the RJMCMC sampler of [`crate::regress`].
//! - `model` / `forecast`: the compact fitted form and the step-wise forecaster with its
//!   run-time guard.
//! - `blocks` / `sources`: motion sources whose frame n is a function of (parameters, seed,
//!   n): the pendulum sway and forecast series, by blocks with cross-fades.
//! - `phase`: a character layer's phase along its key-motions, one model in cycle time for
//!   every period, fitted on eased base-timing cycles (a seasonal fallback when BARMA cannot
//!   keep the period), forecast with innovations held `variation` of the way from the base
//!   cycle, and the bounded offset between joined layers.
//! - `step_timing`: where along a key-pose sequence a character is at each frame (a
//!   [`Cycle`]: a ping-pong or a loop through its poses), its steps' timing varied by a
//!   phase model.
//! - `stability` / `settle`: the fit-time million-step check, and the fit-validate-adjust
//!   loop that picks a model a kiosk can play for weeks.
//! - `plot`: the spatio-temporal and spatial diagrams (paper A, Figure 8) as a PNG.
//! - `retarget`: what a retarget says (which source sways which prop about which pivot, or
//!   drives a character's layers or path); `retarget.toml` and a scene's `path` tables are
//!   parsed into it by [`crate::scene::retarget_file`];
//!   `csv_series`: a column of a CSV file as a series, for CSV-driven retargets.
//! - `stored`: fitted series kept by name in the scene's model file (`barma:NAME`).
//! - `experiment`: the pendulum benchmark (fit one release, forecast fresh ones).

mod barma;
mod blocks;
mod csv_series;
mod experiment;
mod fit;
mod forecast;
mod model;
mod pendulum;
mod phase;
mod plot;
mod retarget;
mod settle;
mod sources;
mod stability;
mod step_timing;
mod stored;

pub use barma::{BarmaError, BarmaFit, BarmaSettings, LINEAR_RANK_TOLERANCE, fit_barma};
pub use blocks::{BlockGenerator, Blocked};
pub use csv_series::read_csv_column;
pub use experiment::{PendulumExperiment, ReleaseForecast};
pub use fit::{ArmaOrders, FitError, LagDesign, fit_linear, ridge_solve};
pub use forecast::{Forecaster, GUARD_MARGIN, Guard};
pub use model::{ArmaModel, KernelPlane, MAX_KERNELS, MAX_ORDER, PlaneKernel, series_amplitude};
pub use pendulum::{GRAVITY, Pendulum, PendulumState, SUBSTEPS_PER_FRAME, Wind};
pub use phase::{
    FittedPhase, LayerPhase, PERIOD_TOLERANCE, PHASE_BLOCK_CYCLES, PHASE_CYCLE_FRAMES, PhasePlay,
    PhaseSettings, base_timing_series, fit_phase, free_cycle, join_phase, seasonal_fallback,
};
pub use plot::{Curve, PlotError, write_trajectory_plot};
pub use retarget::{PathSpec, Retarget, RetargetDrive, RetargetSource};
pub use settle::{
    SettleSettings, SettledModel, free_run_rms, make_stationary, settle_barma, settle_linear,
    spectral_radius,
};
pub use sources::{
    BEND_EXPONENT, BLOCK_FRAMES, FADE_FRAMES, ForecastSource, LoopedSeries, PendulumSway,
    SwayError, SwaySettings, block_seed,
};
pub use stability::{
    ALIVE_FRACTION, ALIVE_WINDOW, CHECK_STEPS, RANGE_MARGIN, StabilityReport, Verdict, check,
};
pub use step_timing::{Cycle, StepCycle, StepTiming};
pub use stored::{StoredSeries, load_series, store_series};
