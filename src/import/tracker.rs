//! Open Source Physics Tracker data exports: tab (or comma) separated, an
//! optional first line naming the track ("mass A"), a header `t x y` (maybe
//! more columns; DataTool copies write `t_{1} x_{1} y_{1}`), multi-track
//! exports with a `#multi:` line and a row of track names. Positions are in
//! the video calibration's units (usually m) in Tracker's frame: x right, y
//! up, origin where the user put it. springid wants the pivot as origin, so
//! `--pivot` is subtracted; rounded frame times are rebuilt.

use super::columns::list_columns;
use super::extract::{conversion_words, extract, BadLines, ColumnPlan};
use super::table::{parse_table, Layout, Table};
use super::timebase::{rebuild, resolution, Timebase};
use super::units::{parse_unit, split_header, Dimension, Target, Unit};
use super::{finish, read_text, Imported, Options};
use crate::data::DataError;
use std::collections::HashSet;
use std::path::Path;

/// A Tracker header without DataTool's subscript: "x_{1}" -> "x".
fn base_name(h: &str) -> String {
    let (name, _) = split_header(h);
    match name.find("_{") {
        Some(i) => name[..i].trim().to_string(),
        None => name.trim().to_string(),
    }
}

/// Read a Tracker data export (or hand a project file to the .trk reader).
pub fn read(path: &Path, opts: &Options) -> Result<Imported, Vec<DataError>> {
    let (text, _, latin1) = read_text(path)?;
    // Tracker's project file is XML; its data export is a table.
    let project = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("trk"))
        || text.trim_start().starts_with("<?xml");
    if project {
        return super::trk::read(path, opts);
    }
    let table = parse_table(
        path,
        &text,
        Layout {
            separator: opts.separator,
            decimal: opts.decimal,
        },
    )
    .map_err(|e| vec![e])?;
    let headers = table.headers();
    if headers.is_empty() {
        return Err(vec![DataError::file(
            path,
            "no header line (t, x, y): is this a Tracker data export?",
        )]);
    }
    let header_line = table.header.as_ref().map_or(1, |h| h.number);
    let mut notes = vec![];
    notes.extend(latin1);
    let group = track_groups(&table, headers.len(), &mut notes);
    let chosen = choose_track(path, header_line, opts, &group, &mut notes)?;
    let in_track = |i: usize| -> bool {
        match &chosen {
            Some(c) => group[i] == *c || group[i].is_empty(),
            None => true,
        }
    };
    let find = |want: &str| -> Result<usize, DataError> {
        let found: Vec<usize> = (0..headers.len())
            .filter(|&i| in_track(i) && base_name(&headers[i]).eq_ignore_ascii_case(want))
            .collect();
        match found[..] {
            [i] => Ok(i),
            [] => Err(DataError::at(
                path,
                header_line,
                None,
                format!(
                    "no '{want}' column (a Tracker export has t, x, y); the columns are {}",
                    list_columns(&headers)
                ),
            )),
            _ => Err(DataError::at(
                path,
                header_line,
                None,
                format!(
                    "'{want}' appears {} times: choose a track with --track",
                    found.len()
                ),
            )),
        }
    };
    let (it, ix, iy) = match (find("t"), find("x"), find("y")) {
        (Ok(a), Ok(b), Ok(c)) => (a, b, c),
        (a, b, c) => {
            return Err([a.err(), b.err(), c.err()].into_iter().flatten().collect());
        }
    };
    let length = length_unit(path, opts, &headers[ix], &mut notes)?;
    let plans = column_plans(&headers, (it, ix, iy), &length, opts, &mut notes);
    let ignored: Vec<String> = (0..headers.len())
        .filter(|&i| i != it && i != ix && i != iy && in_track(i))
        .map(|i| format!("'{}'", headers[i]))
        .collect();
    if !ignored.is_empty() {
        notes.push(format!("columns not used: {}", ignored.join(", ")));
    }
    let mut imp = extract(path, &table, &plans, BadLines::Error)?;
    // Rows where the track has no point marked: Tracker leaves x, y empty.
    for s in imp.skipped.iter_mut() {
        if s.contains("empty") {
            s.push_str(" (no point marked in this frame)");
        }
    }
    rebuild_times(path, &table, (it, &headers[it]), opts, &mut imp, &mut notes)?;
    // A hanging pendulum's marker is below its pivot.
    if let Some(y) = imp.channels.get(&Target::Y) {
        let median = crate::signal::median(y);
        if median >= 0.0 {
            return Err(vec![DataError {
                file: path.to_path_buf(),
                line: None,
                column: Some(headers[iy].clone()),
                message: format!(
                    "the marker is at or above the pivot in most frames (median y = {median:.4} m \
                     with the origin at the pivot): give --pivot x,y (the pivot in the export's \
                     frame), or --flip-y if the export's y axis points down"
                ),
            }]);
        }
    }
    Ok(finish(imp, opts, notes))
}

/// The track each of the `width` columns belongs to ("" for none): from a
/// row above the header of the same width (multi-track export, names over
/// the first column of their group); a single name line is only noted.
fn track_groups(table: &Table, width: usize, notes: &mut Vec<String>) -> Vec<String> {
    let names_row = table
        .preamble
        .iter()
        .rev()
        .find(|l| l.fields.len() == table.width && l.fields.iter().any(|f| !f.is_empty()));
    let mut group: Vec<String> = vec![String::new(); width];
    if let Some(row) = names_row {
        let mut current = String::new();
        for (i, f) in row.fields.iter().enumerate() {
            if !f.is_empty() {
                current = f.clone();
            }
            group[i] = current.clone();
        }
    } else if let Some(line) = table
        .preamble
        .iter()
        .rev()
        .find(|l| !l.raw.trim_start().starts_with('#'))
    {
        notes.push(format!(
            "track: '{}' (line {})",
            line.raw.trim(),
            line.number
        ));
    }
    group
}

/// The track to read: the one `--track` names, else the only one; an
/// error for an unknown name or several tracks and no choice.
fn choose_track(
    path: &Path,
    header_line: usize,
    opts: &Options,
    group: &[String],
    notes: &mut Vec<String>,
) -> Result<Option<String>, Vec<DataError>> {
    let mut tracks: Vec<String> = vec![];
    for g in group.iter().filter(|g| !g.is_empty()) {
        if !tracks.contains(g) {
            tracks.push(g.clone());
        }
    }
    let chosen: Option<String> = match (&opts.track, tracks.len()) {
        (Some(t), 1..) => {
            let found = tracks.iter().find(|x| x.eq_ignore_ascii_case(t.trim()));
            match found {
                Some(f) => Some(f.clone()),
                None => {
                    return Err(vec![DataError::at(
                        path,
                        header_line,
                        None,
                        format!("no track '{t}'; the tracks are {}", tracks.join(", ")),
                    )])
                }
            }
        }
        (Some(_), 0) | (None, 0..=1) => tracks.first().cloned(),
        (None, _) => {
            return Err(vec![DataError::at(
                path,
                header_line,
                None,
                format!(
                    "{} tracks in this export ({}): choose one with --track",
                    tracks.len(),
                    tracks.join(", ")
                ),
            )])
        }
    };
    if let Some(c) = &chosen {
        if tracks.len() > 1 {
            notes.push(format!("track: '{c}' of {}", tracks.join(", ")));
        }
    }
    Ok(chosen)
}

/// The positions' unit: `--units`, else the x header's, else metres.
/// Tracker writes the calibration's units, and no unit in the header.
fn length_unit(
    path: &Path,
    opts: &Options,
    x_header: &str,
    notes: &mut Vec<String>,
) -> Result<Unit, Vec<DataError>> {
    let header_length = split_header(x_header).1.and_then(|u| parse_unit(&u));
    let length = match (&opts.length_unit, header_length) {
        (Some(u), _) => {
            notes.push(format!("positions in {} (--units)", u.name));
            u.clone()
        }
        (None, Some(u)) if u.dimension == Dimension::Length => u,
        _ => {
            notes.push(
                "positions taken as metres: Tracker exports in the video calibration's units \
                 and names none; give --units cm (or mm) if the calibration was not in metres"
                    .into(),
            );
            parse_unit("m").expect("m is a unit")
        }
    };
    if length.dimension != Dimension::Length {
        return Err(vec![DataError::file(
            path,
            format!("--units {} is not a length unit", length.name),
        )]);
    }
    Ok(length)
}

/// The plans of the time, x and y columns (`columns`): times in seconds,
/// positions in `length` with the pivot subtracted and y flipped on request.
fn column_plans(
    headers: &[String],
    (it, ix, iy): (usize, usize, usize),
    length: &Unit,
    opts: &Options,
    notes: &mut Vec<String>,
) -> Vec<ColumnPlan> {
    let seconds = parse_unit("s").expect("s is a unit");
    let (px, py) = opts.pivot.unwrap_or((0.0, 0.0));
    let ysign = if opts.flip_y { -1.0 } else { 1.0 };
    let plans = vec![
        ColumnPlan {
            target: Target::Time,
            index: it,
            header: headers[it].clone(),
            conversion: conversion_words(&headers[it], &seconds, Target::Time, 1.0, 0.0),
            unit: seconds,
            gain: 1.0,
            offset: 0.0,
        },
        ColumnPlan {
            target: Target::X,
            index: ix,
            header: headers[ix].clone(),
            conversion: conversion_words(&headers[ix], length, Target::X, 1.0, -px * length.to_si),
            unit: length.clone(),
            gain: 1.0,
            offset: -px * length.to_si,
        },
        ColumnPlan {
            target: Target::Y,
            index: iy,
            header: headers[iy].clone(),
            conversion: conversion_words(
                &headers[iy],
                length,
                Target::Y,
                ysign,
                -ysign * py * length.to_si,
            ),
            unit: length.clone(),
            gain: ysign,
            offset: -ysign * py * length.to_si,
        },
    ];
    if opts.pivot.is_some() {
        notes.push(format!(
            "pivot at ({px}, {py}) {} in the export's frame: subtracted, so x_m, y_m have their origin at the pivot",
            length.name
        ));
    }
    if opts.flip_y {
        notes.push("y axis flipped (--flip-y): springid's y points up".into());
    }
    plans
}

/// Rebuild the rounded frame times of `imp` on the video's frame grid from
/// the time column (`time`: its index and header), when they are a rounded
/// uniform grid; noted either way.
fn rebuild_times(
    path: &Path,
    table: &Table,
    (it, t_header): (usize, &str),
    opts: &Options,
    imp: &mut Imported,
    notes: &mut Vec<String>,
) -> Result<(), Vec<DataError>> {
    let used: HashSet<usize> = imp.lines.iter().copied().collect();
    let res: Vec<f64> = table
        .body
        .iter()
        .filter(|l| used.contains(&l.number))
        .map(|l| resolution(&l.fields[it], table.decimal))
        .collect();
    match rebuild(&imp.time_s, &res, opts.frame_rate) {
        Ok(Timebase::Rebuilt(r)) => {
            notes.push(format!(
                "times rebuilt on the video's frame grid: dt = {:.9} s ({:.4} frames/s{}); the \
                 exported times were rounded (largest change {:.2e} s){}",
                r.dt,
                1.0 / r.dt,
                if r.from_frame_rate {
                    ", from --frame-rate"
                } else {
                    ", fitted to the exported times"
                },
                r.largest_change,
                if r.missing_frames > 0 {
                    format!("; {} frames have no point", r.missing_frames)
                } else {
                    String::new()
                }
            ));
            imp.time_s = r.times;
        }
        Ok(Timebase::Uniform) => notes.push("times on a uniform frame grid as exported".into()),
        Ok(Timebase::Irregular { largest_deviation }) => notes.push(format!(
            "times kept as exported: they are not a rounded uniform frame grid (largest deviation \
             {largest_deviation:.2e} s; a variable-frame-rate video?)"
        )),
        Err(m) => {
            return Err(vec![DataError {
                file: path.to_path_buf(),
                line: None,
                column: Some(t_header.to_string()),
                message: m,
            }])
        }
    }
    Ok(())
}
