//! What the reports' words and numbers mean, written into the reports themselves: the
//! statistics of a sweep's and a lab's `report.md`, the warning under few seeds, and settings
//! rounded for people (4 significant digits).

use std::fmt::Write;

/// Below this many runs per cell a report warns that its intervals and tests are fragile.
pub const FEW_SEEDS: usize = 10;

/// The warning for a report whose smallest cell has `runs` runs (none from [`FEW_SEEDS`] on).
pub fn few_seeds(md: &mut String, runs: usize) {
    if runs >= FEW_SEEDS {
        return;
    }
    let _ = writeln!(
        md,
        "> **Few seeds: {runs} run{} in the smallest cell.** Below {FEW_SEEDS} runs per cell, \
         percentile-bootstrap intervals come out too narrow (they cover the truth less often \
         than 95%), and P(X > Y) and Welch's p move a lot from one set of seeds to the next. \
         Read the numbers below as a hint; add seeds before concluding.\n",
        if runs == 1 { "" } else { "s" }
    );
}

/// The columns and statistics of a sweep's report, as a section of it.
pub fn sweep_statistics(md: &mut String, pairs: bool, paper: bool, codelets: bool) {
    md.push_str(
        "## What the numbers are\n\n\
         - **box_distance_m**: per run, the sum over its trials of the distance the boxes were \
         pushed: every step, how far each box's centre moved, summed over steps and boxes \
         (metres; the paper's Table 1 quantity).\n\
         - **box_displacement_m**: per run, the sum over its trials of each box's straight-line \
         distance from where it stood at the trial's start to where it ended (metres). A box \
         pushed back and forth has a large distance and a small displacement.\n\
         - **pusher_avg_reward**: the pusher FSM's rewards summed over the run, divided by all \
         the run's steps (not by the pusher's own updates): the paper's Figure 5 quantity.\n\
         - **runs**: the cell's seeds in the database. **mean**, **median**: over its runs. \
         **IQM**: the interquartile mean, the mean of the middle 50% of runs (the lowest and \
         highest quarters dropped; rliable), robust to a few outlying seeds.\n\
         - **[low, high]**: a 95% stratified bootstrap interval (percentile method): the \
         statistic recomputed on resamples of the cell's runs drawn with replacement, and the \
         2.5% and 97.5% quantiles of those values.\n\
         - **Mean β per FSM**: each run's mean over its trials of the trial's mean learning \
         rate of that FSM's updates; their mean over runs.\n",
    );
    if pairs {
        md.push_str(
            "- **P(X > Y)**: the probability of improvement (rliable): the share of (run of X, \
             run of Y) pairs in which X's box distance is higher, a tie counting ½. 0.5: \
             neither tends to be higher; 1: every run of X beats every run of Y. Its interval \
             resamples X's and Y's runs independently.\n\
             - **Welch t**, **p**: Welch's two-sample t-test of the two means (unequal \
             variances), two-sided. **Holm p**: p corrected by Holm–Bonferroni over the family \
             of every pair in the table (the pairs asked for with `--pair`, else `dynamic` \
             against every other cell).\n",
        );
    }
    if paper {
        md.push_str(
            "- **The paper's ordering**: the share of bootstrap resamples in which the six \
             conditions' mean box distances come out in exactly the paper's order; **Kendall's \
             τ-b**: the rank correlation of our means with the paper's (1: same order, −1: \
             reversed).\n",
        );
    }
    if codelets {
        md.push_str(
            "- **Codelets' shares**: in a graph of several attention codelets, a broadcast \
             that cues a reward update (the update of the command before it) was won by one \
             codelet; *updates cued* counts them over the cell's runs, *share* is each run's \
             fraction of its cued updates, mean over runs with its interval.\n",
        );
    }
    md.push('\n');
}

/// The statistics and the measures of a lab's report, as a section of it.
pub fn lab_statistics(md: &mut String, measures: &[&String]) {
    md.push_str(
        "## What the numbers are\n\n\
         - **mean**, **IQM**: over the held-out seeds; IQM is the mean of the middle 50% of \
         runs (rliable). **[low, high]**: a 95% stratified bootstrap interval (percentile \
         method) over those seeds.\n\
         - **Chosen settings**: the grid point with the best mean score on the tuning seeds, \
         rounded to 4 significant digits (the database keeps the exact values; \
         `lida lab` ran them).\n",
    );
    for name in measures {
        if let Some(meaning) = measure_meaning(name) {
            let _ = writeln!(md, "- **{name}**: {meaning}");
        }
    }
    md.push('\n');
}

/// What a lab measure means (see docs/findings.md for the sign measures' use).
fn measure_meaning(name: &str) -> Option<&'static str> {
    Some(match name {
        "mse" => {
            "the mean squared error: Herzfeld's task, of the estimate over the run; tracking, \
             of δ over the `measure` examples after `burn_in`."
        }
        "avg_reward" => "the bandit's reward per step over the second half of the steps.",
        "optimal" => "the share of the second half's steps that pulled the best arm.",
        "beta_relevant" | "beta_irrelevant" => {
            "tracking: the mean β of the weights of the relevant (first 5) and the irrelevant \
             inputs."
        }
        "mean_beta" => "the mean learning rate β over the run's updates.",
        "final_beta" => "β at the run's last update.",
        "p_same" => {
            "P(same): of consecutive non-zero errors, the share with the same sign as the one \
             before (0.5 for signs that do not persist, near 1 for a drifting target)."
        }
        "sign_lag1" => {
            "the lag-1 correlation r₁: Pearson's r between each error's sign (±1) and the \
             previous one's (0 without persistence; undefined when the signs never change)."
        }
        "t_drift" => {
            "the drift per update of the paper's stability t = n − 2s: each error adds 1 to \
             n, each sign switch 2 to 2s; (t at the end) / updates. Positive: the signs \
             persist more than they switch."
        }
        _ => return None,
    })
}

/// A value to 4 significant digits, as short as it can be written (`0.4642`, `0.8`, `1000`).
pub fn significant(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return x.to_string();
    }
    let rounded: f64 = format!("{x:.3e}").parse().unwrap_or(x);
    rounded.to_string()
}

/// A setting's label (`theta=0.46415888336127775 decay=0.9`) with each number rounded to 4
/// significant digits (`theta=0.4642 decay=0.9`).
pub fn round_setting(label: &str) -> String {
    label
        .split(' ')
        .map(|word| match word.split_once('=') {
            Some((key, value)) => match value.parse::<f64>() {
                Ok(x) => format!("{key}={}", significant(x)),
                Err(_) => word.to_owned(),
            },
            None => word.to_owned(),
        })
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_are_rounded_to_four_significant_digits() {
        assert_eq!(
            round_setting("theta=0.46415888336127775 lambda=0.7999999999999999"),
            "theta=0.4642 lambda=0.8"
        );
        assert_eq!(round_setting("beta=1000 x=abc"), "beta=1000 x=abc");
        assert_eq!(significant(123_456.0), "123500");
        assert_eq!(significant(0.000_012_345_6), "0.00001235");
        assert_eq!(round_setting(""), "");
    }

    #[test]
    fn few_seeds_warn_and_ten_do_not() {
        let mut md = String::new();
        few_seeds(&mut md, 5);
        assert!(md.contains("Few seeds: 5 runs"), "{md}");
        let mut md = String::new();
        few_seeds(&mut md, 10);
        assert!(md.is_empty());
    }
}
