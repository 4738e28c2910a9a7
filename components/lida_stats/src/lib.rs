//! Statistics for the experiment reports of lida (`lida report`), after Google's rliable
//! (Agarwal, Schwarzer, Castro, Courville & Bellemare 2021, "Deep Reinforcement Learning at
//! the Edge of the Statistical Precipice", NeurIPS). Pure: numbers in, numbers out; no files,
//! no clock, no global RNG.
//!
//! A cell (condition) of an experiment is a [`Sample`]: run scores grouped by task (stratum);
//! with one task it is a plain list of runs. Point estimates: [`statistic`]; stratified
//! bootstrap confidence intervals, percentile method: [`bootstrap`]; probability of
//! improvement: [`improvement`]; performance profiles: [`profile`].

pub mod bootstrap;
mod error;
pub mod improvement;
pub mod profile;
mod resample;
mod sample;
pub mod statistic;

pub use bootstrap::{Bootstrap, Estimate, Interval, interval_estimate};
pub use error::StatsError;
pub use improvement::{probability_of_improvement, probability_of_improvement_ci};
pub use profile::{ProfilePoint, performance_profile, thresholds};
pub use sample::Sample;
pub use statistic::{Statistic, iqm, mean, median, median_of_task_means, optimality_gap};
