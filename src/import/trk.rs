//! Tracker's project file (`.trk`): the XML that Open Source Physics'
//! XMLControl writes for a `TrackerPanel`. What springid takes from it:
//!
//! - the point-mass track (`PointMass`), its `framedata` array: per frame
//!   index `[n]` the marked point `x`, `y` in image pixels (y down);
//! - the calibration, `coords` (`ImageCoordSystem`) `framedata`: per frame
//!   the origin `xorigin`, `yorigin` (pixels), the axes' `angle` (rad) and
//!   the scales `xscale`, `yscale` (pixels per world unit); a frame without
//!   its own entry uses the last one before it (a fixed calibration has one);
//! - the world unit `length_unit` (when Tracker wrote one);
//! - the clip's timing: `videoclip` `startframe`, `starttime` (ms) and
//!   `clipcontrol` `delta_t` (ms per frame), so times come exact from frame
//!   numbers (no rounding to undo).
//!
//! World coordinates: the image point less the origin, y flipped to point
//! up, turned by the axes' angle (counter-clockwise on screen) and divided
//! by the scale. The pivot is the axes' origin (the usual way to set up a
//! pendulum video), or the mean point of a point-mass track named `pivot`
//! when there is one; `--pivot` (in world units) overrides both.

use super::units::{parse_unit, Target, Unit};
use super::{Imported, Options};
use crate::data::DataError;
use std::collections::BTreeMap;
use std::path::Path;

/// One XML element: name, attributes, children, text, line.
#[derive(Debug, Clone)]
struct Element {
    name: String,
    attrs: Vec<(String, String)>,
    children: Vec<Element>,
    text: String,
    line: usize,
}

impl Element {
    fn attr(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
    /// The `<property name=...>` child of this element (or of its `<object>`).
    fn property(&self, name: &str) -> Option<&Element> {
        self.children
            .iter()
            .find(|c| c.name == "property" && c.attr("name") == Some(name))
    }
    /// The object a property holds.
    fn object(&self) -> Option<&Element> {
        self.children.iter().find(|c| c.name == "object")
    }
    fn number(&self, name: &str) -> Option<f64> {
        self.property(name)?.text.trim().parse().ok()
    }
    fn string(&self, name: &str) -> Option<String> {
        self.property(name).map(|p| p.text.trim().to_string())
    }
    fn class(&self) -> &str {
        self.attr("class").unwrap_or("")
    }
}

fn decode(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// A small XML reader for what XMLControl writes (elements, attributes,
/// text, CDATA, comments, the declaration): errors name the line.
fn parse_xml(text: &str) -> Result<Element, (usize, String)> {
    let bytes = text.as_bytes();
    let mut i = 0;
    let line_at = |i: usize| text[..i].bytes().filter(|&b| b == b'\n').count() + 1;
    let mut stack: Vec<Element> = vec![Element {
        name: String::new(),
        attrs: vec![],
        children: vec![],
        text: String::new(),
        line: 1,
    }];
    while i < bytes.len() {
        if bytes[i] != b'<' {
            let end = text[i..].find('<').map_or(bytes.len(), |j| i + j);
            if let Some(top) = stack.last_mut() {
                top.text.push_str(&decode(&text[i..end]));
            }
            i = end;
            continue;
        }
        let rest = &text[i..];
        let skip_to = |pat: &str| rest.find(pat).map(|j| i + j + pat.len());
        if rest.starts_with("<?") {
            i = skip_to("?>").ok_or((line_at(i), "unclosed <?".into()))?;
        } else if rest.starts_with("<!--") {
            i = skip_to("-->").ok_or((line_at(i), "unclosed comment".into()))?;
        } else if rest.starts_with("<![CDATA[") {
            let end = skip_to("]]>").ok_or((line_at(i), "unclosed CDATA".into()))?;
            if let Some(top) = stack.last_mut() {
                top.text.push_str(&text[i + 9..end - 3]);
            }
            i = end;
        } else if rest.starts_with("<!") {
            i = skip_to(">").ok_or((line_at(i), "unclosed <!".into()))?;
        } else if rest.starts_with("</") {
            let end = skip_to(">").ok_or((line_at(i), "unclosed end tag".into()))?;
            let name = text[i + 2..end - 1].trim();
            let done = stack
                .pop()
                .filter(|e| e.name == name && !stack.is_empty())
                .ok_or((
                    line_at(i),
                    format!("</{name}> does not close the open element"),
                ))?;
            stack.last_mut().expect("root stays").children.push(done);
            i = end;
        } else {
            let end = skip_to(">").ok_or((line_at(i), "unclosed tag".into()))?;
            let inner = &text[i + 1..end - 1];
            let empty = inner.ends_with('/');
            let inner = inner.trim_end_matches('/');
            let name_end = inner
                .find(|c: char| c.is_whitespace())
                .unwrap_or(inner.len());
            let mut el = Element {
                name: inner[..name_end].to_string(),
                attrs: vec![],
                children: vec![],
                text: String::new(),
                line: line_at(i),
            };
            let mut a = inner[name_end..].trim();
            while !a.is_empty() {
                let eq = a
                    .find('=')
                    .ok_or((el.line, format!("bad attribute in <{}>", el.name)))?;
                let key = a[..eq].trim().to_string();
                let v = a[eq + 1..].trim_start();
                let quote = v
                    .chars()
                    .next()
                    .filter(|c| *c == '"' || *c == '\'')
                    .ok_or((
                        el.line,
                        format!("attribute {key} of <{}> is not quoted", el.name),
                    ))?;
                let close = v[1..]
                    .find(quote)
                    .ok_or((el.line, format!("attribute {key} is not closed")))?;
                el.attrs.push((key, decode(&v[1..1 + close])));
                a = v[close + 2..].trim_start();
            }
            if empty {
                stack.last_mut().expect("root stays").children.push(el);
            } else {
                stack.push(el);
            }
            i = end;
        }
    }
    if stack.len() != 1 {
        let open = stack.last().expect("non-empty");
        return Err((open.line, format!("<{}> is never closed", open.name)));
    }
    let root = stack.pop().expect("root");
    root.children
        .into_iter()
        .find(|c| c.name == "object")
        .ok_or((1, "no <object> element".into()))
}

/// Per frame index, the object of a `framedata` array property.
fn frame_objects(owner: &Element) -> BTreeMap<usize, &Element> {
    let mut out = BTreeMap::new();
    if let Some(fd) = owner.property("framedata") {
        for item in &fd.children {
            let Some(n) = item
                .attr("name")
                .and_then(|n| n.strip_prefix('['))
                .and_then(|n| n.strip_suffix(']'))
                .and_then(|n| n.parse::<usize>().ok())
            else {
                continue;
            };
            if let Some(obj) = item.object() {
                out.insert(n, obj);
            }
        }
    }
    out
}

/// The calibration in force at a frame.
#[derive(Debug, Clone, Copy)]
struct Calibration {
    x0: f64,
    y0: f64,
    angle: f64,
    sx: f64,
    sy: f64,
}

impl Calibration {
    fn world(&self, u: f64, v: f64) -> (f64, f64) {
        let (dx, dy) = (u - self.x0, -(v - self.y0));
        let (s, c) = self.angle.sin_cos();
        ((dx * c + dy * s) / self.sx, (-dx * s + dy * c) / self.sy)
    }
}

fn tracks(panel: &Element) -> Vec<&Element> {
    panel
        .property("tracks")
        .map(|t| {
            t.children
                .iter()
                .filter_map(|i| i.object())
                .filter(|o| o.class().ends_with(".PointMass"))
                .collect()
        })
        .unwrap_or_default()
}

pub fn read(path: &Path, opts: &Options) -> Result<Imported, Vec<DataError>> {
    let (text, _, _) = super::read_text(path)?;
    let err = |line: usize, m: String| vec![DataError::at(path, line, None, m)];
    let panel = parse_xml(&text).map_err(|(l, m)| err(l, format!("not readable as XML: {m}")))?;
    if !panel.class().ends_with("TrackerPanel") {
        return Err(err(
            panel.line,
            format!(
                "the XML holds a {} and no TrackerPanel: is this a Tracker project (.trk)?",
                panel.class()
            ),
        ));
    }
    let mut notes = vec![];
    let all = tracks(&panel);
    let names: Vec<String> = all
        .iter()
        .map(|t| t.string("name").unwrap_or_default())
        .collect();
    let pivot_track = all
        .iter()
        .zip(&names)
        .find(|(_, n)| n.eq_ignore_ascii_case("pivot"))
        .map(|(t, _)| *t);
    let candidates: Vec<(&Element, &String)> = all
        .iter()
        .copied()
        .zip(&names)
        .filter(|(_, n)| !n.eq_ignore_ascii_case("pivot"))
        .collect();
    let (track, name) = match (&opts.track, candidates.len()) {
        (Some(want), _) => candidates
            .iter()
            .find(|(_, n)| n.eq_ignore_ascii_case(want.trim()))
            .copied()
            .ok_or_else(|| {
                err(
                    panel.line,
                    format!(
                        "no point-mass track '{want}'; the tracks are {}",
                        names.join(", ")
                    ),
                )
            })?,
        (None, 1) => candidates[0],
        (None, 0) => {
            return Err(err(
                panel.line,
                "the project has no point-mass track".into(),
            ))
        }
        (None, _) => {
            return Err(err(
                panel.line,
                format!(
                    "{} point-mass tracks in this project ({}): choose one with --track",
                    candidates.len(),
                    candidates
                        .iter()
                        .map(|(_, n)| n.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ))
        }
    };
    notes.push(format!(
        "track: '{name}' (point mass) of the Tracker project"
    ));
    // Calibration per frame.
    let coords = panel.property("coords").and_then(Element::object);
    let calib: BTreeMap<usize, Calibration> = coords
        .map(frame_objects)
        .unwrap_or_default()
        .into_iter()
        .filter_map(|(n, o)| {
            Some((
                n,
                Calibration {
                    x0: o.number("xorigin")?,
                    y0: o.number("yorigin")?,
                    angle: o.number("angle").unwrap_or(0.0),
                    sx: o.number("xscale")?,
                    sy: o.number("yscale")?,
                },
            ))
        })
        .collect();
    let Some(first_calib) = calib.values().next().copied() else {
        return Err(err(
            coords.map_or(panel.line, |c| c.line),
            "the project has no calibration (coords framedata with xorigin, yorigin, xscale, yscale)".into(),
        ));
    };
    if calib.values().any(|c| !(c.sx > 0.0 && c.sy > 0.0)) {
        return Err(err(
            coords.map_or(panel.line, |c| c.line),
            "a calibration scale is not positive".into(),
        ));
    }
    let at = |f: usize| {
        calib
            .range(..=f)
            .next_back()
            .map_or(first_calib, |(_, c)| *c)
    };
    if calib.values().any(|c| c.angle != 0.0) {
        notes.push(format!(
            "the axes are turned by {:.4} rad in the project: positions taken along them",
            first_calib.angle
        ));
    }
    let unit = length_unit(path, &panel, opts, &mut notes)?;
    let (start_frame, start_ms, dt_ms) = timing(path, &panel, opts, &mut notes)?;
    // Pivot.
    let pivot = match (opts.pivot, pivot_track) {
        (Some(p), _) => {
            notes.push(format!(
                "pivot at ({}, {}) {} (--pivot)",
                p.0, p.1, unit.name
            ));
            p
        }
        (None, Some(pt)) => {
            let pts: Vec<(f64, f64)> = frame_objects(pt)
                .into_iter()
                .filter_map(|(n, o)| Some(at(n).world(o.number("x")?, o.number("y")?)))
                .collect();
            if pts.is_empty() {
                return Err(err(pt.line, "the track 'pivot' has no marked point".into()));
            }
            let m = pts.len() as f64;
            let p = (
                pts.iter().map(|p| p.0).sum::<f64>() / m,
                pts.iter().map(|p| p.1).sum::<f64>() / m,
            );
            notes.push(format!(
                "pivot from the track 'pivot': ({:.4}, {:.4}) {}",
                p.0, p.1, unit.name
            ));
            p
        }
        (None, None) => {
            notes.push("pivot at the origin of the project's axes (set the axes' origin on the pivot in Tracker, or give --pivot)".into());
            (0.0, 0.0)
        }
    };
    let ysign = if opts.flip_y { -1.0 } else { 1.0 };
    let mut time_s = vec![];
    let mut xs = vec![];
    let mut ys = vec![];
    let mut lines = vec![];
    let mut skipped = vec![];
    for (n, o) in frame_objects(track) {
        match (o.number("x"), o.number("y")) {
            (Some(u), Some(v)) if u.is_finite() && v.is_finite() => {
                let (x, y) = at(n).world(u, v);
                time_s.push((start_ms + (n as f64 - start_frame as f64) * dt_ms) / 1000.0);
                xs.push((x - pivot.0) * unit.to_si);
                ys.push(ysign * (y - pivot.1) * unit.to_si);
                lines.push(o.line);
            }
            _ => skipped.push(format!("line {}: frame {n} has no x, y", o.line)),
        }
    }
    if time_s.len() < 2 {
        return Err(err(
            track.line,
            format!("the track '{name}' has fewer than two marked frames"),
        ));
    }
    if ys.iter().filter(|y| **y >= 0.0).count() * 2 >= ys.len() {
        return Err(err(
            track.line,
            "the marker is at or above the pivot in most frames: set the axes' origin on the pivot in Tracker, mark a track named 'pivot', or give --pivot x,y (world units); --flip-y if the axes' y points down".into(),
        ));
    }
    let mut channels = BTreeMap::new();
    channels.insert(Target::X, xs);
    channels.insert(Target::Y, ys);
    let columns = column_sources(name, &unit);
    let imp = Imported {
        time_s,
        channels,
        lines,
        columns,
        skipped,
        notes: vec![],
    };
    Ok(super::finish(imp, opts, notes))
}

/// The positions' length unit: `--units`, else the project's `length_unit`,
/// else metres (said in a note).
fn length_unit(
    path: &Path,
    panel: &Element,
    opts: &Options,
    notes: &mut Vec<String>,
) -> Result<Unit, Vec<DataError>> {
    let err = |line: usize, m: String| vec![DataError::at(path, line, None, m)];
    match (&opts.length_unit, panel.string("length_unit")) {
        (Some(u), _) => {
            notes.push(format!("positions in {} (--units)", u.name));
            Ok(u.clone())
        }
        (None, Some(name)) => {
            let u = parse_unit(&name).ok_or_else(|| {
                err(
                    panel.property("length_unit").map_or(panel.line, |p| p.line),
                    format!("length_unit '{name}' is not a length unit springid knows"),
                )
            })?;
            notes.push(format!(
                "positions in {} (the project's length_unit)",
                u.name
            ));
            Ok(u)
        }
        (None, None) => {
            notes.push("positions taken as metres: the project names no length_unit; give --units if the calibration was not in metres".into());
            Ok(parse_unit("m").expect("m is a unit"))
        }
    }
}

/// The frames' timing: the first frame's number and time [ms] and the frame
/// duration [ms] (`--frame-rate`, else the project's clipcontrol delta_t).
fn timing(
    path: &Path,
    panel: &Element,
    opts: &Options,
    notes: &mut Vec<String>,
) -> Result<(usize, f64, f64), Vec<DataError>> {
    let err = |line: usize, m: String| vec![DataError::at(path, line, None, m)];
    let clip = panel.property("videoclip").and_then(Element::object);
    let control = panel.property("clipcontrol").and_then(Element::object);
    let start_frame = clip.and_then(|c| c.number("startframe")).unwrap_or(0.0) as usize;
    let start_ms = clip.and_then(|c| c.number("starttime")).unwrap_or(0.0);
    let dt_ms = match (opts.frame_rate, control.and_then(|c| c.number("delta_t"))) {
        (Some(rate), _) => 1000.0 / rate,
        (None, Some(d)) if d > 0.0 => d,
        _ => {
            return Err(err(
                control.map_or(panel.line, |c| c.line),
                "the project gives no frame duration (clipcontrol delta_t): give --frame-rate"
                    .into(),
            ))
        }
    };
    notes.push(format!(
        "times from frame numbers: dt = {:.6} s ({:.4} frames/s), first frame {start_frame} at {:.3} s",
        dt_ms / 1000.0,
        1000.0 / dt_ms,
        start_ms / 1000.0
    ));
    Ok((start_frame, start_ms, dt_ms))
}

/// Where each written column comes from, for the import's report.
fn column_sources(name: &str, unit: &Unit) -> BTreeMap<String, String> {
    let mut columns = BTreeMap::new();
    columns.insert(
        "time_s".to_string(),
        "frame number x clipcontrol delta_t + videoclip starttime".to_string(),
    );
    for (col, axis) in [("x_m", "x"), ("y_m", "y")] {
        columns.insert(
            col.to_string(),
            format!("track '{name}' {axis} (image pixels) through the project's calibration, in {}, less the pivot", unit.name),
        );
    }
    columns
}
