//! Statistics for the experiment reports of lida (`lida report`), after Google's rliable
//! (Agarwal, Schwarzer, Castro, Courville & Bellemare 2021, "Deep Reinforcement Learning at
//! the Edge of the Statistical Precipice", NeurIPS). Pure: numbers in, numbers out; no files,
//! no clock, no global RNG.
//!
//! A cell (condition) of an experiment is a [`Sample`]: run scores grouped by task (stratum);
//! with one task it is a plain list of runs. On it:
//!
//! - point estimates ([`statistic`]): [`mean`], [`median`], [`iqm`], [`optimality_gap`],
//!   [`median_of_task_means`], named by [`Statistic`];
//! - stratified bootstrap confidence intervals, percentile method ([`bootstrap`]):
//!   [`interval_estimate`], configured by [`Bootstrap`] (10,000 resamples, 95 %, a seed);
//! - probability of improvement P(X > Y) with its interval ([`improvement`]);
//! - performance profiles with confidence bands ([`profile`]);
//! - Welch's t-test and the Holm–Bonferroni correction ([`hypothesis`]);
//! - Kendall's τ-b and the bootstrap probability of a claimed ordering ([`ordering`]).
//!
//! Every bootstrap draws from ChaCha8 streams of the configured seed, so the same input and
//! settings give bit-identical intervals. Bad input (no tasks, a task without runs, NaN
//! scores, mismatched lengths) is a [`StatsError`], never a panic.

pub mod bootstrap;
mod error;
pub mod hypothesis;
pub mod improvement;
pub mod ordering;
pub mod profile;
mod resample;
mod sample;
pub mod statistic;

pub use bootstrap::{Bootstrap, Estimate, Interval, interval_estimate, interval_estimates};
pub use error::StatsError;
pub use hypothesis::{WelchTest, holm_bonferroni, welch_t_test};
pub use improvement::{probability_of_improvement, probability_of_improvement_ci};
pub use ordering::{OrderingProbability, kendall_tau_b, ordering_probability};
pub use profile::{ProfilePoint, performance_profile, thresholds};
pub use sample::Sample;
pub use statistic::{Statistic, iqm, mean, median, median_of_task_means, optimality_gap};
