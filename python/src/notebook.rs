//! What a fit result shows in a notebook: `fit_report()` (the text the
//! command line prints, in lmfit's vocabulary, ending with the fit's verdict)
//! and `_repr_html_()` (the parameter table and the verdict). Both are
//! formatted from the result's own fields; nothing is recomputed.

use springid::entry::{adequacy_text, Adequacy, FitAdequacy};
use springid::fit::identify::FitSummary;
use springid::report::format::{fmt_ci, fmt_sig, fmt_value_unc};
use springid::report::html::escape_html;

/// `fit_report()`: the parameter table, then the verdict block.
pub fn report_text(summary: &FitSummary, adequacy: Option<&FitAdequacy>) -> String {
    let mut text = springid::report::fit_text::fit_table(summary);
    if let Some(a) = adequacy {
        text.push_str(&adequacy_text(a));
    }
    text
}

/// One row of the parameter table: name, value ± standard error, 95 %
/// interval, whether it was fitted.
fn parameter_row(name: &str, p: &springid::estimate::Estimate) -> [String; 4] {
    let (value, interval) = match (p.std_err, p.ci95) {
        (Some(se), Some([lo, hi])) => {
            (fmt_value_unc(p.value, se, &p.unit), fmt_ci(lo, hi, &p.unit))
        }
        _ => (format!("{} {}", fmt_sig(p.value, 6), p.unit), "-".into()),
    };
    let role = if !p.is_free() {
        "held"
    } else if p.ci95.is_some() {
        "fitted"
    } else {
        "fitted, no interval"
    };
    [name.to_string(), value, interval, role.to_string()]
}

/// `_repr_html_()`: a heading, the parameter table, the verdict (with its
/// reasons) and the warnings.
pub fn report_html(summary: &FitSummary, adequacy: Option<&FitAdequacy>) -> String {
    let mut h = format!(
        "<div class=\"springid-fit\"><p><b>springid fit</b> of model <code>{}</code> to {} ({}): {}</p>\n",
        escape_html(&summary.model),
        escape_html(&summary.runs.join(", ")),
        escape_html(&summary.dataset),
        if summary.converged {
            "converged".to_string()
        } else {
            format!(
                "<b>did not converge</b> ({})",
                escape_html(summary.termination.text())
            )
        }
    );
    h.push_str(
        "<table><thead><tr><th>parameter</th><th>value</th><th>95 % interval</th><th></th></tr></thead><tbody>\n",
    );
    let rows = summary
        .parameter_order
        .iter()
        .filter_map(|n| summary.parameters.get(n).map(|p| parameter_row(n, p)))
        .chain(
            summary
                .latency
                .iter()
                .map(|(c, p)| parameter_row(&format!("latency of {c}"), p)),
        );
    for row in rows {
        h.push_str("<tr>");
        for cell in row {
            h.push_str(&format!("<td>{}</td>", escape_html(&cell)));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table>\n");
    h.push_str(&format!(
        "<p>reduced chi-square {} over {} samples</p>\n",
        fmt_sig(summary.reduced_chi_square, 3),
        summary.n_inliers
    ));
    if let Some(a) = adequacy {
        let (word, colour) = match a.verdict {
            Adequacy::Adequate => ("Adequate", "#009E73"),
            Adequacy::NotAdequate => ("Not adequate", "#D55E00"),
            Adequacy::NotJudged => ("Not judged", "#777777"),
        };
        h.push_str(&format!(
            "<p style=\"border-left: 4px solid {colour}; padding-left: 0.5em\"><b>{word}.</b> {}</p>\n",
            escape_html(&a.sentence)
        ));
        if !a.reasons.is_empty() {
            h.push_str("<ul>\n");
            for r in &a.reasons {
                h.push_str(&format!("<li>{}</li>\n", escape_html(r)));
            }
            h.push_str("</ul>\n");
        }
    }
    if !summary.warnings.is_empty() {
        h.push_str(&format!(
            "<details><summary>{} warnings</summary><ul>\n",
            summary.warnings.len()
        ));
        for w in &summary.warnings {
            h.push_str(&format!("<li>{}</li>\n", escape_html(w)));
        }
        h.push_str("</ul></details>\n");
    }
    h.push_str("</div>");
    h
}
