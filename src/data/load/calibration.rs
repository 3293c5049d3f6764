//! Static calibration files: the pull test and the calibration table.

use super::*;

pub(super) fn load_pull_test_into(ld: &mut Loader, path: &Path) -> Option<Vec<PullPoint>> {
    let text = ld.read(path)?;
    let csv = parse_csv(path, &text, &mut ld.errors)?;
    if !csv.check_columns(
        path,
        &["force_N", "extension_m"],
        &["force_N", "extension_m", "direction"],
        &mut ld.errors,
    ) {
        return None;
    }
    let force = csv.numbers(path, "force_N", &mut ld.errors);
    let ext = csv.numbers(path, "extension_m", &mut ld.errors);
    let mut directions = vec![None; csv.rows.len()];
    if let Some(idx) = csv.index("direction") {
        for (k, (line, cells)) in csv.rows.iter().enumerate() {
            match cells[idx].as_str() {
                "load" => directions[k] = Some(Direction::Load),
                "unload" => directions[k] = Some(Direction::Unload),
                other => ld.errors.push(DataError::at(
                    path,
                    *line,
                    Some("direction"),
                    format!("'{other}' is not 'load' or 'unload'"),
                )),
            }
        }
    }
    let (force, ext) = (force?, ext?);
    let lines = csv.lines();
    let mut points = vec![];
    for k in 0..force.len() {
        if force[k] < 0.0 {
            ld.errors.push(DataError::at(
                path,
                lines[k],
                Some("force_N"),
                format!(
                    "negative force {} N (a spring under test pulls, it does not push)",
                    force[k]
                ),
            ));
        }
        if ext[k] < 0.0 {
            ld.errors.push(DataError::at(
                path,
                lines[k],
                Some("extension_m"),
                format!(
                    "negative extension {} m (a coil spring cannot be shorter than unstretched)",
                    ext[k]
                ),
            ));
        }
        points.push(PullPoint {
            force_n: force[k],
            extension_m: ext[k],
            direction: directions[k],
            line: lines[k],
        });
    }
    if points.len() < 2 {
        ld.errors
            .push(DataError::file(path, "a pull test needs at least 2 points"));
    }
    Some(points)
}

/// Load a sensor calibration table: columns `volts` and one of `angle_deg`,
/// `angle_rad`, `stretch_mm`, `stretch_m`.
pub fn load_calibration_table(path: &Path) -> Result<CalibrationTable, DatasetErrors> {
    let root = path.parent().unwrap_or(Path::new("")).to_path_buf();
    let mut ld = Loader {
        root,
        errors: vec![],
        warnings: vec![],
        hashes: BTreeMap::new(),
        texts: TomlTexts::default(),
    };
    match load_calibration_table_into(&mut ld, path) {
        Some(t) if ld.errors.is_empty() => Ok(t),
        _ => Err(DatasetErrors(ld.errors)),
    }
}

pub(super) fn load_calibration_table_into(
    ld: &mut Loader,
    path: &Path,
) -> Option<CalibrationTable> {
    let text = ld.read(path)?;
    let csv = parse_csv(path, &text, &mut ld.errors)?;
    // The SI value columns are named as the channels they calibrate.
    let value_cols = [
        "angle_deg",
        Channel::Angle.as_str(),
        "stretch_mm",
        Channel::Stretch.as_str(),
    ];
    let mut allowed = vec!["volts"];
    allowed.extend(value_cols);
    if !csv.check_columns(path, &["volts"], &allowed, &mut ld.errors) {
        return None;
    }
    let present: Vec<&str> = value_cols
        .iter()
        .copied()
        .filter(|c| csv.index(c).is_some())
        .collect();
    if present.len() != 1 {
        ld.errors.push(DataError::at(
            path,
            csv.header_line,
            None,
            format!(
                "needs exactly one value column of {} beside 'volts'",
                value_cols.join(", ")
            ),
        ));
        return None;
    }
    let col = present[0];
    let (quantity, unit) = col
        .split_once('_')
        .expect("value columns are quantity_unit");
    let volts = csv.numbers(path, "volts", &mut ld.errors);
    let values = csv.numbers(path, col, &mut ld.errors);
    let (volts, values) = (volts?, values?);
    if volts.len() < 2 {
        ld.errors.push(DataError::file(
            path,
            "a calibration table needs at least 2 rows",
        ));
        return None;
    }
    Some(CalibrationTable {
        path: path.to_path_buf(),
        quantity: Coordinate::parse(quantity).expect("value columns name a coordinate"),
        unit: parse_unit(unit).expect("known unit"),
        volts,
        values,
        lines: csv.lines(),
    })
}
