//! phyphox exports: one CSV per export set, in one of six layouts (comma,
//! tab or semicolon separated; decimal point, or decimal comma with tab or
//! semicolon), quoted headers such as "Time (s)","Gyroscope x (rad/s)",
//! numbers as 1.234567890E-1 and short columns padded with NaN; or the zip
//! of the whole experiment: the export sets plus meta/device.csv and
//! meta/time.csv. A gyroscope's rate about the swing axis becomes
//! `theta_dot_rad_s`; an angle column becomes `angle_rad`.

use super::columns::{header_unit, list_columns, plan_column, plans_from_map};
use super::extract::{extract, BadLines};
use super::table::{parse_cell, parse_table, Cell, Layout, Table};
use super::units::{split_header, Dimension, Target};
use super::{finish, Axis, Imported, Options};
use crate::data::DataError;
use std::io::Read;
use std::path::{Path, PathBuf};

/// Largest member of a zip read: 32 MB, an export set of about an hour at
/// 100 Hz with every sensor column (~75 bytes a row), read and checked in
/// seconds; a larger one is refused before it is read (parsing runs at a few
/// MB/s with its separator and decimal variants).
const MAX_MEMBER_BYTES: u64 = 32 << 20;

pub fn read(path: &Path, opts: &Options) -> Result<Imported, Vec<DataError>> {
    let bytes = crate::io::read_regular(path)
        .map_err(|e| vec![DataError::file(path, format!("cannot read: {e}"))])?;
    if bytes.starts_with(b"PK\x03\x04") {
        return read_zip(path, &bytes, opts);
    }
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xls") || e.eq_ignore_ascii_case("xlsx"))
    {
        return Err(vec![DataError::file(
            path,
            "an Excel export: export the experiment from phyphox as CSV (any separator) or as \
             the CSV zip",
        )]);
    }
    let text = String::from_utf8(bytes).map_err(|_| {
        vec![DataError::file(
            path,
            "not UTF-8 text: is this a phyphox CSV export?",
        )]
    })?;
    read_csv_text(path, &text, opts, vec![])
}

fn read_csv_text(
    path: &Path,
    text: &str,
    opts: &Options,
    mut notes: Vec<String>,
) -> Result<Imported, Vec<DataError>> {
    let table = parse_table(
        path,
        text,
        Layout {
            separator: opts.separator,
            decimal: opts.decimal,
        },
    )
    .map_err(|e| vec![e])?;
    let headers = table.headers();
    let plans = if !opts.map.is_empty() {
        plans_from_map(&headers, &opts.map).map_err(|ms| to_errors(path, &table, ms))?
    } else {
        let (plans, more) = auto_plans(path, &table, opts)?;
        notes.extend(more);
        plans
    };
    let imp = extract(path, &table, &plans, BadLines::Error)?;
    Ok(finish(imp, opts, notes))
}

fn to_errors(path: &Path, table: &Table, messages: Vec<String>) -> Vec<DataError> {
    let line = table.header.as_ref().map_or(1, |h| h.number);
    messages
        .into_iter()
        .map(|m| DataError::at(path, line, None, m))
        .collect()
}

/// The axis letter a gyroscope header ends in ("Gyroscope x" -> x).
fn axis_of(name: &str) -> Option<Axis> {
    let n = name.trim().to_lowercase();
    let last = n.rsplit([' ', '_']).next()?;
    match last {
        "x" => Some(Axis::X),
        "y" => Some(Axis::Y),
        "z" => Some(Axis::Z),
        _ => None,
    }
}

fn rms_about_mean(table: &Table, index: usize) -> f64 {
    let v: Vec<f64> = table
        .body
        .iter()
        .filter_map(|l| match parse_cell(l.fields.get(index)?, table.decimal) {
            Cell::Number(x) => Some(x),
            _ => None,
        })
        .collect();
    if v.is_empty() {
        return 0.0;
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
}

/// The time column, the swing axis's rate (and an angle column, if any).
fn auto_plans(
    path: &Path,
    table: &Table,
    opts: &Options,
) -> Result<(Vec<super::extract::ColumnPlan>, Vec<String>), Vec<DataError>> {
    let headers = table.headers();
    let line = table.header.as_ref().map_or(1, |h| h.number);
    let err = |m: String| vec![DataError::at(path, line, None, m)];
    let mut notes = vec![];
    let dim = |i: usize| header_unit(&headers[i]).map(|u| u.dimension);
    let rates: Vec<(usize, Axis)> = (0..headers.len())
        .filter(|&i| dim(i) == Some(Dimension::AngularRate))
        .filter_map(|i| axis_of(&split_header(&headers[i]).0).map(|a| (i, a)))
        .collect();
    let angles: Vec<usize> = (0..headers.len())
        .filter(|&i| {
            dim(i) == Some(Dimension::Angle)
                && split_header(&headers[i]).0.to_lowercase().contains("angle")
        })
        .collect();
    let mut plans = vec![];
    let mut used = vec![];
    let rate = if let Some(axis) = opts.axis {
        match rates.iter().find(|(_, a)| *a == axis) {
            Some(&(i, _)) => Some(i),
            None => {
                return Err(err(format!(
                    "no gyroscope {} column; the columns are {}",
                    axis.as_str(),
                    list_columns(&headers)
                )))
            }
        }
    } else if rates.is_empty() {
        None
    } else {
        let spread: Vec<(usize, Axis, f64)> = rates
            .iter()
            .map(|&(i, a)| (i, a, rms_about_mean(table, i)))
            .collect();
        let best = spread
            .iter()
            .copied()
            .max_by(|a, b| a.2.total_cmp(&b.2))
            .expect("non-empty");
        if spread.len() > 1 {
            notes.push(format!(
                "swing axis: {} (it moves most: rms {}); give --axis to take another",
                best.1.as_str(),
                spread
                    .iter()
                    .map(|(_, a, r)| format!("{} {:.4} rad/s", a.as_str(), r))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        Some(best.0)
    };
    if let Some(i) = rate {
        plans.push(plan_column(&headers[i], i, Target::ThetaDot, None).map_err(err)?);
        used.push(i);
    }
    if let Some(&i) = angles.first() {
        plans.push(plan_column(&headers[i], i, Target::Angle, None).map_err(err)?);
        used.push(i);
    }
    if plans.is_empty() {
        return Err(err(format!(
            "no gyroscope (rad/s) or angle column: springid needs the swing's angular rate or \
             angle (export the gyroscope, or map columns with --map); the columns are {}",
            list_columns(&headers)
        )));
    }
    // The time column of the export set: the nearest "Time" to the left of
    // the first column used (an export set with several sensors has several).
    let first = *used.iter().min().expect("non-empty");
    let time = (0..first)
        .rev()
        .chain(first..headers.len())
        .find(|&i| {
            dim(i) == Some(Dimension::Time)
                || split_header(&headers[i]).0.eq_ignore_ascii_case("time")
        })
        .ok_or_else(|| {
            err(format!(
                "no time column; the columns are {}",
                list_columns(&headers)
            ))
        })?;
    plans.insert(
        0,
        plan_column(&headers[time], time, Target::Time, None).map_err(err)?,
    );
    used.push(time);
    let ignored: Vec<String> = (0..headers.len())
        .filter(|i| !used.contains(i))
        .map(|i| format!("'{}'", headers[i]))
        .collect();
    if !ignored.is_empty() {
        notes.push(format!("columns not used: {}", ignored.join(", ")));
    }
    Ok((plans, notes))
}

fn read_zip(path: &Path, bytes: &[u8], opts: &Options) -> Result<Imported, Vec<DataError>> {
    let mut archive = zip::ZipArchive::new(std::io::Cursor::new(bytes))
        .map_err(|e| vec![DataError::file(path, format!("not a readable zip: {e}"))])?;
    let mut members: Vec<(String, String)> = vec![];
    let mut meta: Vec<(String, String)> = vec![];
    for i in 0..archive.len() {
        let mut f = archive
            .by_index(i)
            .map_err(|e| vec![DataError::file(path, format!("zip member {i}: {e}"))])?;
        if f.is_dir() {
            continue;
        }
        let name = f
            .name()
            .map_err(|e| vec![DataError::file(path, format!("zip member {i}: {e}"))])?
            .replace('\\', "/");
        if !name.to_lowercase().ends_with(".csv") {
            continue;
        }
        let too_large = |size: u64| {
            vec![DataError::file(
                path,
                format!(
                    "member '{name}' is {size} bytes, over the {} MB springid imports from a zip: export a shorter stretch of the experiment or a lower rate",
                    MAX_MEMBER_BYTES >> 20
                ),
            )]
        };
        if f.size() > MAX_MEMBER_BYTES {
            return Err(too_large(f.size()));
        }
        let mut text = String::new();
        // The declared size can lie: never read past the limit.
        let declared = f.size();
        let read = (&mut f)
            .take(MAX_MEMBER_BYTES + 1)
            .read_to_string(&mut text);
        if text.len() as u64 > MAX_MEMBER_BYTES {
            return Err(too_large(declared.max(text.len() as u64)));
        }
        read.map_err(|e| {
            vec![DataError::file(
                path,
                format!("member '{name}': cannot read as UTF-8 text: {e}"),
            )]
        })?;
        if name.starts_with("meta/") || name.contains("/meta/") {
            meta.push((name, text));
        } else {
            members.push((name, text));
        }
    }
    let member_path =
        |name: &str| -> PathBuf { PathBuf::from(format!("{}!/{name}", path.display())) };
    let mut notes = meta_notes(&meta);
    let chosen = match &opts.table {
        Some(want) => {
            let w = want.trim().to_lowercase();
            members
                .iter()
                .find(|(n, _)| {
                    let n = n.to_lowercase();
                    n == w
                        || n == format!("{w}.csv")
                        || n.rsplit('/').next() == Some(&w)
                        || n.rsplit('/').next().map(|s| s.trim_end_matches(".csv"))
                            == Some(w.as_str())
                })
                .ok_or_else(|| {
                    vec![DataError::file(
                        path,
                        format!(
                            "no export set '{want}' in the zip; it has {}",
                            members
                                .iter()
                                .map(|(n, _)| format!("'{n}'"))
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    )]
                })?
        }
        None => {
            // The export sets that carry a rate or an angle.
            let usable: Vec<&(String, String)> = members
                .iter()
                .filter(|(name, text)| {
                    parse_table(&member_path(name), text, Layout::default()).is_ok_and(|t| {
                        t.headers().iter().any(|h| {
                            matches!(
                                header_unit(h).map(|u| u.dimension),
                                Some(Dimension::AngularRate) | Some(Dimension::Angle)
                            )
                        })
                    })
                })
                .collect();
            match usable[..] {
                [one] => one,
                [] => {
                    return Err(vec![DataError::file(
                        path,
                        format!(
                            "no export set with a gyroscope (rad/s) or angle column; the zip has {}",
                            members.iter().map(|(n, _)| format!("'{n}'")).collect::<Vec<_>>().join(", ")
                        ),
                    )])
                }
                _ => {
                    return Err(vec![DataError::file(
                        path,
                        format!(
                            "{} export sets carry an angular rate or angle ({}): choose one with --table",
                            usable.len(),
                            usable.iter().map(|(n, _)| format!("'{n}'")).collect::<Vec<_>>().join(", ")
                        ),
                    )])
                }
            }
        }
    };
    notes.insert(0, format!("export set '{}' of the zip", chosen.0));
    read_csv_text(&member_path(&chosen.0), &chosen.1, opts, notes)
}

/// What meta/device.csv and meta/time.csv say (device, start, pauses).
fn meta_notes(meta: &[(String, String)]) -> Vec<String> {
    let mut notes = vec![];
    for (name, text) in meta {
        // Text tables of quoted "key","value" rows: no numbers to detect a layout from.
        let sep = if text.lines().next().is_some_and(|l| l.contains(';')) {
            super::table::Separator::Semicolon
        } else if text.lines().next().is_some_and(|l| l.contains('\t')) {
            super::table::Separator::Tab
        } else {
            super::table::Separator::Comma
        };
        let split: Vec<Vec<String>> = text
            .lines()
            .skip(1)
            .map(|l| super::table::split_fields(l, sep))
            .collect();
        let rows: Vec<&Vec<String>> = split.iter().collect();
        if name.ends_with("device.csv") {
            let pick = |key: &str| {
                rows.iter()
                    .find(|r| r.first().is_some_and(|k| k == key))
                    .and_then(|r| r.get(1).cloned())
            };
            let device: Vec<String> = ["deviceBrand", "deviceModel", "deviceRelease"]
                .iter()
                .filter_map(|k| pick(k))
                .collect();
            if !device.is_empty() {
                notes.push(format!(
                    "recorded on {} (meta/device.csv)",
                    device.join(" ")
                ));
            }
        } else if name.ends_with("time.csv") {
            let starts = rows
                .iter()
                .filter(|r| r.first().is_some_and(|e| e == "START"))
                .count();
            let pauses = rows
                .iter()
                .filter(|r| r.first().is_some_and(|e| e == "PAUSE"))
                .count();
            if let Some(first) = rows
                .iter()
                .find(|r| r.first().is_some_and(|e| e == "START"))
            {
                if let Some(when) = first.get(3) {
                    notes.push(format!("started {when} (meta/time.csv)"));
                }
            }
            if starts > 1 || pauses > 1 {
                notes.push(format!(
                    "the recording was paused and resumed ({starts} starts, {pauses} pauses in \
                     meta/time.csv): the time column runs on through the pauses, which show as gaps"
                ));
            }
        }
    }
    notes
}
