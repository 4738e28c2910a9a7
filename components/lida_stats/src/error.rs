//! [`StatsError`], the crate's one error type: what was wrong with the input of a statistic.
//! Every public function checks its input and returns one of these instead of panicking or
//! returning NaN.

use thiserror::Error;

/// Why a statistic could not be computed.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum StatsError {
    /// A [`Sample`](crate::Sample) was given no tasks at all.
    #[error("the sample has no tasks: give at least one task with at least one run")]
    NoTasks,
    /// A task of a [`Sample`](crate::Sample) has no runs.
    #[error("task {task} has no runs")]
    EmptyTask {
        /// Index of the task.
        task: usize,
    },
    /// A score of a [`Sample`](crate::Sample) is NaN or infinite.
    #[error("task {task}, run {run}: the score {value} is not a finite number")]
    NonFiniteScore {
        /// Index of the task.
        task: usize,
        /// Index of the run within the task.
        run: usize,
        /// The score.
        value: f64,
    },
    /// A value of a plain list (a test's sample, a ranking, a threshold) is NaN or infinite.
    #[error("{what}: value {index} is {value}, not a finite number")]
    NonFiniteValue {
        /// What the list is.
        what: &'static str,
        /// Index of the value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A list that must not be empty is.
    #[error("{what}: no values")]
    Empty {
        /// What the list is.
        what: &'static str,
    },
    /// A list is shorter than the statistic needs.
    #[error("{what}: needs at least {needed} values, got {found}")]
    TooFew {
        /// What the list is.
        what: &'static str,
        /// The least number the statistic needs.
        needed: usize,
        /// The number given.
        found: usize,
    },
    /// Two inputs that must match in length (or in number of tasks) do not.
    #[error("{what}: the lengths differ ({left} and {right})")]
    LengthMismatch {
        /// What the two inputs are.
        what: &'static str,
        /// Length of the first.
        left: usize,
        /// Length of the second.
        right: usize,
    },
    /// A confidence level is not strictly between 0 and 1.
    #[error("the confidence level {0} is not strictly between 0 and 1")]
    InvalidConfidence(f64),
    /// A bootstrap was asked for zero resamples.
    #[error("the bootstrap needs at least one resample")]
    NoResamples,
    /// A parameter of a statistic (e.g. the optimality gap's threshold) is NaN or infinite.
    #[error("{name} = {value} is not a finite number")]
    NonFiniteParameter {
        /// The parameter's name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A p value is NaN or outside [0, 1].
    #[error("p value {index} is {value}, not in [0, 1]")]
    InvalidPValue {
        /// Index of the p value in the family.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The statistic is undefined for this input (e.g. a t statistic of two constant samples).
    #[error("{what} is undefined: {reason}")]
    Undefined {
        /// The statistic.
        what: &'static str,
        /// Why.
        reason: &'static str,
    },
    /// The scores are finite but so large that the statistic overflows `f64`.
    #[error("{what} overflowed f64: the scores are too large")]
    Overflow {
        /// The statistic.
        what: &'static str,
    },
}

/// The value, or [`StatsError::Overflow`] when it is not finite.
pub(crate) fn finite(value: f64, what: &'static str) -> Result<f64, StatsError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(StatsError::Overflow { what })
    }
}

/// [`StatsError::NonFiniteValue`] for the first NaN or infinite value of `values`.
pub(crate) fn check_finite(values: &[f64], what: &'static str) -> Result<(), StatsError> {
    match values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        Some((index, &value)) => Err(StatsError::NonFiniteValue { what, index, value }),
        None => Ok(()),
    }
}
