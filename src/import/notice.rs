//! What the import says of a run at once (what `check` will say later).

use super::ImportReport;

/// What `check` will say of the imported run, said at once: its tracker
/// jumps and a start in the experimenter's hand.
pub(super) fn notice_run(ds: &crate::data::Dataset, mut report: ImportReport) -> ImportReport {
    let Some(run) = ds.runs.iter().find(|r| r.name == report.run) else {
        return report;
    };
    if let (Some(x), Some(y)) = (&run.x_m, &run.y_m) {
        let jumps = crate::data::tracker_jumps(&run.time_s, x, y);
        if !jumps.is_empty() {
            report.notes.push(format!(
                "{} tracker jump{} (data rows {}: the marker far from where its neighbours put it); \
                 fit with --robust huber to down-weight {}",
                jumps.len(),
                if jumps.len() == 1 { "" } else { "s" },
                jumps.iter().map(|k| k.to_string()).collect::<Vec<_>>().join(", "),
                if jumps.len() == 1 { "it" } else { "them" }
            ));
        }
    }
    if let Some(h) = ds
        .detect_hand_starts()
        .into_iter()
        .find(|h| h.run == report.run)
    {
        report
            .notes
            .push(format!("hand release: {}", h.check_sentence()));
    }
    report
}
