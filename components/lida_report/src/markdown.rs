//! `report.md`: the tables of an [`Analysis`] and the figures, in Markdown.

use crate::analysis::{Analysis, Options};
use crate::db::METRICS;
use crate::figures::Written;
use lida_stats::Estimate;
use std::fmt::Write;
use std::path::Path;

fn est(e: &Estimate) -> String {
    format!("{:.4} [{:.4}, {:.4}]", e.point, e.ci.low, e.ci.high)
}

/// The report's text; figure paths are written relative to `dir`.
pub fn render(
    provenance: &crate::provenance::Provenance,
    analysis: &Analysis,
    figures: &[Written],
    options: &Options,
    dir: &Path,
) -> String {
    let mut md = String::from("# Sweep report\n\n");
    md.push_str(&crate::provenance::render(provenance));
    let _ = writeln!(
        md,
        "Made by `lida report` from `results.sqlite`: every interval is a 95% stratified \
         bootstrap interval (percentile method, {} resamples, seed {}); IQM is the mean of the \
         middle 50% of runs (rliable). Rerun any time: the numbers come from the database.\n",
        options.resamples, options.seed
    );
    let fewest = analysis.cells.iter().map(|c| c.runs).min().unwrap_or(0);
    crate::glossary::few_seeds(&mut md, fewest);
    for metric in METRICS {
        let _ = writeln!(
            md,
            "## {metric}\n\n| cell | runs | mean | median | IQM |\n|---|---|---|---|---|"
        );
        for cell in &analysis.cells {
            let s = &cell.metrics[metric];
            let (mean, median, iqm) = (est(&s.mean), est(&s.median), est(&s.iqm));
            let _ = writeln!(
                md,
                "| {} | {} | {mean} | {median} | {iqm} |",
                cell.label, cell.runs
            );
        }
        md.push('\n');
    }
    beta_table(&mut md, analysis);
    codelet_table(&mut md, analysis);
    missed_table(&mut md, analysis);
    pairs_table(&mut md, analysis);
    if let Some(paper) = &analysis.paper {
        md.push_str("## The paper's ordering (box distance)\n\n| condition (paper's order) | ours: mean (m) | paper (m) |\n|---|---|---|\n");
        for (name, ours, theirs) in &paper.conditions {
            let _ = writeln!(md, "| {name} | {ours:.4} | {theirs:.4} |");
        }
        let _ = writeln!(
            md,
            "\nBootstrap probability that the means come out in exactly the paper's order: \
             **{:.4}** (in our runs' own means: {}). Kendall's τ-b between our means and the \
             paper's: **{:.3}**.\n",
            paper.ordering.probability,
            if paper.ordering.holds_at_point {
                "it holds"
            } else {
                "it does not hold"
            },
            paper.kendall_tau
        );
    }
    let codelets = analysis.cells.iter().any(|c| !c.codelets.is_empty());
    let (pairs, paper) = (!analysis.pairs.is_empty(), analysis.paper.is_some());
    crate::glossary::sweep_statistics(&mut md, pairs, paper, codelets);
    md.push_str("## Figures\n\n");
    for f in figures {
        let rel = f.png.strip_prefix(dir).unwrap_or(&f.png);
        let _ = writeln!(md, "{}\n\n![{}]({})\n", f.caption, f.caption, rel.display());
    }
    md
}

/// The comparisons of pairs of cells, if any.
fn pairs_table(md: &mut String, analysis: &Analysis) {
    if analysis.pairs.is_empty() {
        return;
    }
    md.push_str("## Comparisons (box distance)\n\n| X | Y | P(X > Y) | Welch t | p | Holm p |\n|---|---|---|---|---|---|\n");
    for p in &analysis.pairs {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.3} | {:.3e} | {:.3e} |",
            p.x,
            p.y,
            est(&p.improvement),
            p.welch.t,
            p.welch.p_value,
            p.holm_p
        );
    }
    md.push('\n');
}

/// The mean β per FSM of every cell, if any cell learned.
fn beta_table(md: &mut String, analysis: &Analysis) {
    let fsms: std::collections::BTreeSet<&String> =
        analysis.cells.iter().flat_map(|c| c.beta.keys()).collect();
    if !fsms.is_empty() {
        md.push_str(
            "## Mean β per FSM (each run's mean over its trials; mean over runs)\n\n| cell |",
        );
        for fsm in &fsms {
            let _ = write!(md, " {fsm} |");
        }
        md.push_str(&format!("\n|---|{}\n", "---|".repeat(fsms.len())));
        for cell in &analysis.cells {
            let _ = write!(md, "| {} |", cell.label);
            for fsm in &fsms {
                let value = cell.beta.get(*fsm).map_or_else(|| "–".to_owned(), est);
                let _ = write!(md, " {value} |");
            }
            md.push('\n');
        }
        md.push('\n');
    }
}

/// Per cell of a graph of several attention codelets: each codelet's share of the
/// broadcasts that cued reward updates.
fn codelet_table(md: &mut String, analysis: &Analysis) {
    if analysis.cells.iter().all(|c| c.codelets.is_empty()) {
        return;
    }
    md.push_str(
        "## Codelets: whose broadcasts cued the updates\n\n\
         | cell | codelet | updates cued | share (mean over runs) |\n|---|---|---|---|\n",
    );
    for cell in &analysis.cells {
        for (codelet, share) in &cell.codelets {
            let _ = writeln!(
                md,
                "| {} | {codelet} | {} | {} |",
                cell.label,
                share.updates,
                est(&share.share)
            );
        }
    }
    md.push('\n');
}

/// The steps missed per component of every free-run cell, if any.
fn missed_table(md: &mut String, analysis: &Analysis) {
    let components: std::collections::BTreeSet<&String> = analysis
        .cells
        .iter()
        .flat_map(|c| c.missed.keys())
        .collect();
    if components.is_empty() {
        return;
    }
    md.push_str("## Steps missed per component (free-run launches; mean over runs)\n\n| cell |");
    for c in &components {
        let _ = write!(md, " {c} |");
    }
    md.push_str(&format!("\n|---|{}\n", "---|".repeat(components.len())));
    for cell in &analysis.cells {
        let _ = write!(md, "| {} |", cell.label);
        for c in &components {
            let value = cell.missed.get(*c).map_or_else(|| "–".to_owned(), est);
            let _ = write!(md, " {value} |");
        }
        md.push('\n');
    }
    md.push('\n');
}
