//! [`Sample`]: the scores of one cell (condition) of an experiment, one list of run scores per
//! task (stratum), checked once on construction so that every statistic can take it as it is.
//!
//! rliable arranges a cell's scores as a `num_runs × num_tasks` matrix; here every task keeps
//! its own list, so tasks may have different numbers of runs (a failed run leaves a hole
//! without invalidating the cell). With equal run counts the two layouts are the same data.

use crate::StatsError;

/// The scores of one cell: `tasks()[t][r]` is the score of run `r` on task `t`.
///
/// Invariants, checked by [`Sample::new`]: at least one task, every task has at least one
/// run, every score is finite. A single task reduces to a plain list of runs
/// ([`Sample::from_runs`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    tasks: Vec<Vec<f64>>,
}

impl Sample {
    /// A sample of `tasks`, each a list of run scores.
    ///
    /// Errors: [`StatsError::NoTasks`] for no tasks, [`StatsError::EmptyTask`] for a task
    /// without runs, [`StatsError::NonFiniteScore`] for a NaN or infinite score (the first
    /// one, by task then run).
    pub fn new(tasks: Vec<Vec<f64>>) -> Result<Self, StatsError> {
        if tasks.is_empty() {
            return Err(StatsError::NoTasks);
        }
        for (task, runs) in tasks.iter().enumerate() {
            if runs.is_empty() {
                return Err(StatsError::EmptyTask { task });
            }
            if let Some((run, &value)) = runs.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(StatsError::NonFiniteScore { task, run, value });
            }
        }
        Ok(Self { tasks })
    }

    /// A sample of a single task: one score per run. Errors as [`Sample::new`].
    pub fn from_runs(runs: Vec<f64>) -> Result<Self, StatsError> {
        Self::new(vec![runs])
    }

    /// The run scores, one list per task.
    pub fn tasks(&self) -> &[Vec<f64>] {
        &self.tasks
    }

    /// The number of tasks (at least 1).
    pub fn num_tasks(&self) -> usize {
        self.tasks.len()
    }

    /// The number of scores over all tasks (runs × tasks when every task has as many runs).
    pub fn num_scores(&self) -> usize {
        self.tasks.iter().map(Vec::len).sum()
    }

    /// Every score, task by task: the pooled (flattened) sample.
    pub fn scores(&self) -> impl Iterator<Item = f64> + '_ {
        self.tasks.iter().flatten().copied()
    }

    /// The run scores, one list per task, giving the sample up.
    pub fn into_tasks(self) -> Vec<Vec<f64>> {
        self.tasks
    }
}

impl TryFrom<Vec<Vec<f64>>> for Sample {
    type Error = StatsError;

    fn try_from(tasks: Vec<Vec<f64>>) -> Result<Self, StatsError> {
        Self::new(tasks)
    }
}

impl TryFrom<Vec<f64>> for Sample {
    type Error = StatsError;

    fn try_from(runs: Vec<f64>) -> Result<Self, StatsError> {
        Self::from_runs(runs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_tasks_and_scores() {
        let s = Sample::new(vec![vec![1.0, 2.0], vec![3.0]]).expect("valid");
        assert_eq!(s.num_tasks(), 2);
        assert_eq!(s.num_scores(), 3);
        assert_eq!(s.scores().collect::<Vec<_>>(), vec![1.0, 2.0, 3.0]);
        let single = Sample::try_from(vec![4.0, 5.0]).expect("valid");
        assert_eq!(single.tasks(), &[vec![4.0, 5.0]]);
    }

    #[test]
    fn no_tasks_is_an_error() {
        assert_eq!(Sample::new(vec![]), Err(StatsError::NoTasks));
        let message = StatsError::NoTasks.to_string();
        assert!(message.contains("no tasks"), "{message}");
    }

    #[test]
    fn a_task_without_runs_is_an_error_naming_it() {
        let err = Sample::new(vec![vec![1.0], vec![]]).expect_err("task 1 is empty");
        assert_eq!(err, StatsError::EmptyTask { task: 1 });
        assert_eq!(err.to_string(), "task 1 has no runs");
        assert_eq!(
            Sample::from_runs(vec![]),
            Err(StatsError::EmptyTask { task: 0 })
        );
    }

    #[test]
    fn non_finite_scores_are_errors_naming_task_and_run() {
        let err = Sample::new(vec![vec![1.0], vec![2.0, f64::NAN]]).expect_err("NaN");
        assert!(matches!(
            err,
            StatsError::NonFiniteScore { task: 1, run: 1, value } if value.is_nan()
        ));
        assert_eq!(
            err.to_string(),
            "task 1, run 1: the score NaN is not a finite number"
        );
        assert!(matches!(
            Sample::from_runs(vec![f64::NEG_INFINITY]),
            Err(StatsError::NonFiniteScore {
                task: 0,
                run: 0,
                ..
            })
        ));
    }
}
