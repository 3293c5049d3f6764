//! One run: its CSV, its metadata, and the reach check of a tracked marker.

use super::*;
use crate::data::plausibility::MAX_STRETCH_PER_LENGTH;

/// Load one run CSV (with its TOML beside it, if any) outside a dataset; raw
/// volt channels need `sensors`.
pub fn load_run(path: &Path, sensors: &Sensors) -> Result<(Run, Vec<String>), DatasetErrors> {
    let root = path.parent().unwrap_or(Path::new("")).to_path_buf();
    let mut ld = Loader {
        root,
        errors: vec![],
        warnings: vec![],
        hashes: BTreeMap::new(),
        texts: TomlTexts::default(),
    };
    match load_run_into(&mut ld, path, sensors, true, None) {
        Some(run) if ld.errors.is_empty() => {
            let found = crate::data::plausibility::check_run(
                &run,
                &crate::data::plausibility::RigContext::default(),
                &ld.texts,
            );
            if !found.errors.is_empty() {
                return Err(DatasetErrors(found.errors));
            }
            ld.warnings.extend(found.warnings);
            Ok((run, ld.warnings))
        }
        _ => Err(DatasetErrors(ld.errors)),
    }
}

pub(super) fn load_run_into(
    ld: &mut Loader,
    path: &Path,
    sensors: &Sensors,
    rig_ok: bool,
    reach: Option<MarkerReach>,
) -> Option<Run> {
    let name = path.file_stem()?.to_string_lossy().into_owned();
    let meta = match sibling_with_extension(path, "toml") {
        Some(meta_path) => load_run_meta(ld, &meta_path),
        None => RunMeta::default(),
    };
    let text = ld.read(path)?;
    let csv = parse_csv(path, &text, &mut ld.errors)?;
    // The raw-volt columns stand for the stretch and angle channels before
    // their `[sensors]` calibration.
    let (stretch, angle) = (Channel::Stretch.as_str(), Channel::Angle.as_str());
    let (theta_dot, x, y) = (
        Channel::ThetaDot.as_str(),
        Channel::X.as_str(),
        Channel::Y.as_str(),
    );
    let measured = [stretch, angle, "stretch_V", "angle_V", x, y, theta_dot];
    let mut allowed = vec!["time_s"];
    allowed.extend(measured);
    if !csv.check_columns(path, &["time_s"], &allowed, &mut ld.errors) {
        return None;
    }
    let has = |c: &str| csv.index(c).is_some();
    let mut ok = true;
    // A camera track is one measurement of the marker's position: both
    // coordinates, and not beside the spring's own sensors (which would say
    // the same motion twice with different models of the measurement).
    let camera = has(x) || has(y);
    if camera {
        for (one, other) in [(x, y), (y, x)] {
            if has(one) && !has(other) {
                ld.errors.push(DataError::at(
                    path,
                    csv.header_line,
                    Some(one),
                    format!("'{one}' without '{other}': a camera track needs both coordinates"),
                ));
                ok = false;
            }
        }
        for c in [stretch, angle, "stretch_V", "angle_V", theta_dot] {
            if has(c) {
                ld.errors.push(DataError::at(
                    path,
                    csv.header_line,
                    Some(c),
                    format!(
                        "'{c}' beside the camera track x_m,y_m: a run carries either the marker \
                         position or stretch/angle, not both"
                    ),
                ));
                ok = false;
            }
        }
    }
    for (si, volts) in [(stretch, "stretch_V"), (angle, "angle_V")] {
        if has(si) && has(volts) {
            ld.errors.push(DataError::at(
                path,
                csv.header_line,
                Some(volts),
                format!("both '{si}' and '{volts}' given: keep one form per channel"),
            ));
            ok = false;
        }
    }
    if !measured.iter().any(|c| has(c)) {
        ld.errors.push(DataError::at(
            path,
            csv.header_line,
            None,
            "no measurement column: expected stretch_m and/or angle_rad (or stretch_V/angle_V, theta_dot_rad_s, or a camera track x_m,y_m)",
        ));
        ok = false;
    }
    let time = csv.numbers(path, "time_s", &mut ld.errors);
    let channel = |si: &str, volts: &str, sensor: Option<LinearSensor>, ld: &mut Loader| {
        if has(si) {
            return (csv.numbers(path, si, &mut ld.errors), false);
        }
        if !has(volts) {
            return (None, false);
        }
        let raw = csv.numbers(path, volts, &mut ld.errors);
        let Some(sensor) = sensor else {
            if !rig_ok {
                // rig.toml's own error is the cause; it is already reported.
                return (None, false);
            }
            ld.errors.push(DataError::at(
                path,
                csv.header_line,
                Some(volts),
                format!(
                    "raw volts need a calibration: add [sensors.{}] to rig.toml",
                    si.split('_').next().unwrap_or(si)
                ),
            ));
            return (None, false);
        };
        (
            raw.map(|v| v.iter().map(|&x| sensor.volts_to_si(x)).collect()),
            true,
        )
    };
    let (stretch, stretch_v) = channel(stretch, "stretch_V", sensors.stretch, ld);
    let (angle, angle_v) = channel(angle, "angle_V", sensors.angle, ld);
    let theta_dot = has(theta_dot).then(|| csv.numbers(path, theta_dot, &mut ld.errors));
    let x_m = has(x).then(|| csv.numbers(path, x, &mut ld.errors));
    let y_m = has(y).then(|| csv.numbers(path, y, &mut ld.errors));
    let time = time?;
    let theta_dot_rad_s = match theta_dot {
        None => None,
        Some(Some(v)) => Some(v),
        Some(None) => return None,
    };
    let (x_m, y_m) = match (x_m, y_m) {
        (None, None) => (None, None),
        (Some(Some(x)), Some(Some(y))) => (Some(x), Some(y)),
        _ => return None,
    };
    if !ok {
        return None;
    }
    let lines = csv.lines();
    let mut order = vec![];
    for k in 1..time.len() {
        let errors = &mut order;
        if time[k] == time[k - 1] {
            errors.push(DataError::at(
                path,
                lines[k],
                Some("time_s"),
                format!(
                    "duplicate time stamp {} s (also on line {})",
                    time[k],
                    lines[k - 1]
                ),
            ));
        } else if time[k] < time[k - 1] {
            errors.push(DataError::at(
                path,
                lines[k],
                Some("time_s"),
                format!(
                    "time goes backwards: {} s after {} s on line {}",
                    time[k],
                    time[k - 1],
                    lines[k - 1]
                ),
            ));
        }
    }
    push_capped(&mut ld.errors, order, path, "time_s");
    if time.len() < MIN_RUN_SAMPLES {
        ld.errors.push(DataError::file(
            path,
            format!(
                "only {} samples; a run needs at least {MIN_RUN_SAMPLES}",
                time.len()
            ),
        ));
    }
    // A run's own bob sets where its marker can be.
    let reach = reach.map(|r| r.for_bob(meta.bob.as_ref()));
    if let (Some(x), Some(y), Some(reach)) = (&x_m, &y_m, reach) {
        if let Some(e) = reach.check(path, &lines, x, y) {
            ld.errors.push(e);
        }
    }
    Some(Run {
        name,
        path: path.to_path_buf(),
        lines,
        time_s: time,
        stretch_m: stretch,
        angle_rad: angle,
        theta_dot_rad_s,
        x_m,
        y_m,
        from_volts: stretch_v || angle_v,
        meta,
    })
}

/// Margin below `l + marker_m` a tracked marker may come to the pivot before
/// the track counts as impossible [m]: many times the tracking noise (about
/// 1 mm), so only a track that is wrong (wrong origin, wrong units, a marker
/// not on the bob) trips it.
pub const MARKER_REACH_TOLERANCE_M: f64 = 0.02;

/// How near to and far from the pivot a camera track's marker may be: the
/// spring is at least its unstretched length l long and at most
/// [`MAX_STRETCH_PER_LENGTH`] times stretched, and the marker sits
/// `marker_m` beyond its end (without a measured offset, no higher than the
/// bob's top, its size above the spring's end). Without either, a marker
/// nearer than l/10 is not on the bob; a track whose typical distance is
/// beyond the spring's reach is in another unit (cm or mm read as m).
#[derive(Debug, Clone, Copy)]
pub(super) struct MarkerReach {
    /// Least possible distance of the marker from the pivot, tolerance off [m].
    pub(super) shortest_m: f64,
    /// Largest possible distance [m].
    pub(super) longest_m: f64,
    pub(super) l: f64,
    pub(super) marker_m: Option<f64>,
    pub(super) pivot: (f64, f64),
}

impl MarkerReach {
    /// The reach of a run that declares its own bob: its marker offset or
    /// size in place of the rig's (the bob's own mass does not enter).
    pub(super) fn for_bob(self, bob: Option<&RunBob>) -> Self {
        let Some(bob) = bob.filter(|b| b.size_m.is_some() || b.marker_m.is_some()) else {
            return self;
        };
        let rig = RigConstants {
            unstretched_length_m: Some(self.l),
            ..RigConstants::default()
        };
        let camera = Camera {
            marker_m: bob.marker_m,
            pivot_x_m: Some(self.pivot.0),
            pivot_y_m: Some(self.pivot.1),
            scale_sd: None,
        };
        let geometry = BobGeometry {
            size_m: bob.size_m,
            mount: None,
        };
        marker_reach(&rig, &camera, &geometry).unwrap_or(self)
    }

    /// The first impossible distance of a track, as an error.
    fn check(&self, path: &Path, lines: &[usize], x: &[f64], y: &[f64]) -> Option<DataError> {
        let (px, py) = self.pivot;
        let dist: Vec<f64> = x
            .iter()
            .zip(y)
            .map(|(x, y)| (x - px).hypot(y - py))
            .collect();
        let mut sorted: Vec<f64> = dist.iter().copied().filter(|d| d.is_finite()).collect();
        sorted.sort_by(f64::total_cmp);
        let typical = *sorted.get(sorted.len() / 2)?;
        let units = |typical: f64| {
            let scale = typical / (self.l + self.marker_m.unwrap_or(0.0)).max(1e-3);
            match scale {
                s if s > 30.0 && s < 300.0 => " (positions in cm? import with --units cm)",
                s if s > 300.0 => " (positions in mm? import with --units mm)",
                s if s < 0.03 && s > 0.003 => " (positions in m imported with --units cm?)",
                s if s < 0.003 => " (positions in m imported with --units mm?)",
                _ => "",
            }
        };
        if typical > self.longest_m {
            return Some(DataError::file(
                path,
                format!(
                    "the marker is typically {typical:.4} m from the pivot, farther than the spring can reach \
                     (l = {} m stretched at most {MAX_STRETCH_PER_LENGTH} times its length, plus the marker: {:.4} m): \
                     the track's scale disagrees with the rig's lengths{}",
                    self.l,
                    self.longest_m,
                    units(typical)
                ),
            ));
        }
        let k = (0..dist.len()).find(|&k| dist[k] < self.shortest_m)?;
        let beyond = match self.marker_m {
            Some(m) => format!(
                "it is at least l = {} m long and the marker sits {m} m beyond its end (tolerance {} m)",
                self.l, MARKER_REACH_TOLERANCE_M
            ),
            None => format!(
                "it is at least l = {} m long, and a marker on the bob is not within l/10 of the pivot",
                self.l
            ),
        };
        Some(DataError::at(
            path,
            lines[k],
            Some(Channel::X.as_str()),
            format!(
                "the marker is {:.4} m from the pivot, closer than the spring can be: {beyond}; \
                 wrong origin, units or [camera] values?{}",
                dist[k],
                units(typical)
            ),
        ))
    }
}

pub(super) fn marker_reach(
    rig: &RigConstants,
    camera: &Camera,
    bob: &BobGeometry,
) -> Option<MarkerReach> {
    let l = rig.unstretched_length_m.filter(|l| *l > 0.0)?;
    let marker_m = camera.marker_m.or(bob.size_m.map(|s| -s));
    let offset = marker_m.map_or(bob.size_m.unwrap_or(l), f64::abs);
    Some(MarkerReach {
        shortest_m: marker_m.map_or(0.1 * l, |m| l + m - MARKER_REACH_TOLERANCE_M),
        longest_m: l * (1.0 + MAX_STRETCH_PER_LENGTH) + offset + MARKER_REACH_TOLERANCE_M,
        l,
        marker_m,
        pivot: (
            camera.pivot_x_m.unwrap_or(0.0),
            camera.pivot_y_m.unwrap_or(0.0),
        ),
    })
}

pub(super) fn load_run_meta(ld: &mut Loader, path: &Path) -> RunMeta {
    let Some((f, text)) = ld.parse_toml::<RunFile>(path) else {
        return RunMeta::default();
    };
    let kind = match f.kind.as_deref().map(|w| (w, RunKind::parse(w))) {
        None => None,
        Some((_, Some(kind))) => Some(kind),
        Some((other, None)) => {
            ld.errors.push(DataError {
                file: path.to_path_buf(),
                line: key_line(&text, "", "kind"),
                column: Some("kind".into()),
                message: format!("'{other}' is not one of free, bounce-decay, swing-decay"),
            });
            None
        }
    };
    let role = match f.role.as_deref() {
        None => None,
        Some(word) => {
            let role = Role::parse(word);
            if role.is_none() {
                ld.errors.push(DataError {
                    file: path.to_path_buf(),
                    line: key_line(&text, "", "role"),
                    column: Some("role".into()),
                    message: format!("'{word}' is not 'estimate' or 'validate'"),
                });
            }
            role
        }
    };
    if let Some(i) = &f.initial {
        for (key, v) in [
            ("r", i.r),
            ("theta", i.theta),
            ("r_dot", i.r_dot),
            ("theta_dot", i.theta_dot),
            ("phi", i.phi),
            ("phi_dot", i.phi_dot),
        ] {
            if v.is_some_and(|x| !x.is_finite()) {
                ld.errors.push(DataError {
                    file: path.to_path_buf(),
                    line: key_line(&text, "initial", key),
                    column: Some(format!("initial.{key}")),
                    message: format!("must be a finite number (got {})", v.unwrap_or(0.0)),
                });
            }
        }
    }
    let initial = f.initial.map(|i| InitialState {
        r: i.r,
        theta: i.theta,
        r_dot: i.r_dot,
        theta_dot: i.theta_dot,
        phi: i.phi,
        phi_dot: i.phi_dot,
    });
    let bob = run_bob(ld, path, &text, f.mass_kg, f.bob);
    RunMeta {
        kind,
        description: f.description,
        role,
        initial: initial.unwrap_or_default(),
        bob,
    }
}

/// The bob a run TOML declares: a `[bob]` table (mass, optional name, size
/// and marker offset) or a top-level `mass_kg` (a bob known by its mass).
fn run_bob(
    ld: &mut Loader,
    path: &Path,
    text: &str,
    mass_kg: Option<f64>,
    table: Option<RunBobTable>,
) -> Option<RunBob> {
    let mut error = |table: &str, key: &str, message: String| {
        ld.errors.push(DataError {
            file: path.to_path_buf(),
            line: key_line(text, table, key),
            column: Some(if table.is_empty() {
                key.to_string()
            } else {
                format!("{table}.{key}")
            }),
            message,
        });
    };
    let (bob, where_mass) = match (mass_kg, table) {
        (Some(_), Some(_)) => {
            error(
                "",
                "mass_kg",
                "give the bob's mass once: either mass_kg or [bob] mass_kg".into(),
            );
            return None;
        }
        (None, None) => return None,
        (Some(m), None) => (
            RunBob {
                name: RunBob::default_name(m),
                mass_kg: m,
                size_m: None,
                marker_m: None,
            },
            "",
        ),
        (None, Some(t)) => (
            RunBob {
                name: t.name.unwrap_or_else(|| RunBob::default_name(t.mass_kg)),
                mass_kg: t.mass_kg,
                size_m: t.size_m,
                marker_m: t.marker_m,
            },
            "bob",
        ),
    };
    let mut ok = true;
    if !(bob.mass_kg.is_finite() && bob.mass_kg > 0.0) {
        error(where_mass, "mass_kg", "must be a positive mass [kg]".into());
        ok = false;
    }
    if bob.size_m.is_some_and(|v| !(v.is_finite() && v > 0.0)) {
        error("bob", "size_m", "must be positive [m]".into());
        ok = false;
    }
    if bob.marker_m.is_some_and(|v| !v.is_finite()) {
        error(
            "bob",
            "marker_m",
            "must be a finite number of metres".into(),
        );
        ok = false;
    }
    if let (Some(a), Some(size)) = (bob.marker_m, bob.size_m) {
        if a.abs() > size {
            error(
                "bob",
                "marker_m",
                format!("{a} m from the spring's end is beyond the bob (size_m = {size} m)"),
            );
            ok = false;
        }
    }
    let name_ok = !bob.name.is_empty()
        && bob
            .name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'));
    if !name_ok {
        error(
            "bob",
            "name",
            format!(
                "'{}' is not a bob label: use letters, digits, '-', '_' or '.' (it names the bob's \
                 parameters, e.g. d_cm@{{name}})",
                bob.name
            ),
        );
        ok = false;
    }
    ok.then_some(bob)
}
