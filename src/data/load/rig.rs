//! The rig file: rig constants, nominal values, sensors and limits, each
//! checked with the line of the key at fault.

use super::*;

/// The contents of a rig.toml on its own (for `simulate --rig`).
#[derive(Debug, Clone, PartialEq)]
pub struct RigInfo {
    /// `name`.
    pub name: String,
    /// `description`.
    pub description: String,
    /// `[rig]`.
    pub rig: RigConstants,
    /// `[nominal]`.
    pub nominal: Nominal,
    /// `[sensors]`.
    pub sensors: Sensors,
    /// `[limits]`.
    pub limits: Limits,
    /// `[camera]`.
    pub camera: Camera,
    /// `[bob]`.
    pub bob: BobGeometry,
}

/// Load and validate one rig.toml.
pub fn load_rig(path: &Path) -> Result<RigInfo, DatasetErrors> {
    let mut ld = Loader {
        root: path.parent().unwrap_or(Path::new("")).to_path_buf(),
        errors: vec![],
        warnings: vec![],
        hashes: BTreeMap::new(),
        texts: TomlTexts::default(),
    };
    let info = ld
        .parse_toml::<RigFile>(path)
        .map(|(f, text)| rig_info(path, f, &text, &mut ld.errors));
    match info {
        Some(info) if ld.errors.is_empty() => Ok(info),
        _ => Err(DatasetErrors(ld.errors)),
    }
}

pub(super) fn rig_info(
    path: &Path,
    f: RigFile,
    text: &str,
    errors: &mut Vec<DataError>,
) -> RigInfo {
    let rig = check_rig(path, f.rig, text, errors);
    let sensors = check_sensors(path, f.sensors, text, errors);
    let limits = check_limits(path, f.limits, errors);
    if let Some(n) = &f.nominal {
        for (key, v) in [
            ("k_N_per_m", n.k_N_per_m),
            ("pretension_N", n.pretension_N),
            ("c_r_N_s_per_m", n.c_r_N_s_per_m),
            ("c_theta_N_m_s_per_rad", n.c_theta_N_m_s_per_rad),
            ("tau_c_N_m", n.tau_c_N_m),
        ] {
            let Some(x) = v else { continue };
            // Pre-tension may be zero; a spring constant must be positive.
            let bad = !x.is_finite() || x < 0.0 || (x == 0.0 && key == "k_N_per_m");
            if bad {
                errors.push(DataError {
                    file: path.to_path_buf(),
                    line: key_line(text, "nominal", key),
                    column: Some(format!("nominal.{key}")),
                    message: format!(
                        "must be {} (got {x})",
                        if key == "k_N_per_m" {
                            "positive"
                        } else {
                            "zero or positive"
                        }
                    ),
                });
            }
        }
    }
    let nominal = f.nominal.map(|n| Nominal {
        k_n_per_m: n.k_N_per_m,
        pretension_n: n.pretension_N,
        c_r_n_s_per_m: n.c_r_N_s_per_m,
        c_theta_n_m_s_per_rad: n.c_theta_N_m_s_per_rad,
        tau_c_n_m: n.tau_c_N_m,
    });
    let camera = f.camera.map_or_else(Camera::default, |c| Camera {
        marker_m: c.marker_m,
        pivot_x_m: c.pivot_x_m,
        pivot_y_m: c.pivot_y_m,
        scale_sd: c.scale_sd,
    });
    if camera
        .scale_sd
        .is_some_and(|v| !(v.is_finite() && v > 0.0 && v <= 0.2))
    {
        errors.push(DataError {
            file: path.to_path_buf(),
            line: None,
            column: Some("camera.scale_sd".into()),
            message: "must be a relative standard deviation in (0, 0.2] (e.g. 0.01: a 1 m \
                      calibration stick read to 1 cm)"
                .into(),
        });
    }
    for (key, v) in [
        ("camera.marker_m", camera.marker_m),
        ("camera.pivot_x_m", camera.pivot_x_m),
        ("camera.pivot_y_m", camera.pivot_y_m),
    ] {
        if v.is_some_and(|v| !v.is_finite()) {
            errors.push(DataError {
                file: path.to_path_buf(),
                line: None,
                column: Some(key.into()),
                message: "must be a finite number of metres".into(),
            });
        }
    }
    let bob = BobGeometry {
        size_m: f.bob.as_ref().and_then(|b| b.size_m),
        mount: f.bob.as_ref().and_then(|b| b.mount),
    };
    if bob.size_m.is_some_and(|v| !(v.is_finite() && v > 0.0)) {
        errors.push(DataError {
            file: path.to_path_buf(),
            line: None,
            column: Some("bob.size_m".into()),
            message: "must be positive [m]".into(),
        });
    }
    if let (Some(a), Some(size)) = (camera.marker_m, bob.size_m) {
        if a.abs() > size {
            errors.push(DataError {
                file: path.to_path_buf(),
                line: None,
                column: Some("camera.marker_m".into()),
                message: format!(
                    "{a} m from the spring's end is beyond the bob (bob.size_m = {size} m)"
                ),
            });
        }
    }
    RigInfo {
        name: f.name,
        description: f.description.unwrap_or_default(),
        rig,
        nominal: nominal.unwrap_or_default(),
        sensors,
        limits,
        camera,
        bob,
    }
}

pub(super) fn check_rig(
    path: &Path,
    rig: Option<RigTable>,
    text: &str,
    errors: &mut Vec<DataError>,
) -> RigConstants {
    let Some(r) = rig else {
        return RigConstants::default();
    };
    let mut positive = |key: &str, v: Option<f64>, allow_zero: bool| {
        if let Some(x) = v {
            if !x.is_finite() || x < 0.0 || (x == 0.0 && !allow_zero) {
                errors.push(DataError {
                    file: path.to_path_buf(),
                    line: key_line(text, "rig", key),
                    column: Some(format!("rig.{key}")),
                    message: format!(
                        "must be {} (got {x})",
                        if allow_zero {
                            "zero or positive"
                        } else {
                            "positive"
                        }
                    ),
                });
            }
        }
    };
    positive("mass_kg", r.mass_kg, false);
    positive("spring_mass_kg", r.spring_mass_kg, true);
    positive("unstretched_length_m", r.unstretched_length_m, false);
    positive("gravity_m_s2", r.gravity_m_s2, false);
    RigConstants {
        mass_kg: r.mass_kg,
        spring_mass_kg: r.spring_mass_kg,
        unstretched_length_m: r.unstretched_length_m,
        gravity_m_s2: r.gravity_m_s2,
    }
}

pub(super) fn check_sensors(
    path: &Path,
    s: Option<SensorsTable>,
    text: &str,
    errors: &mut Vec<DataError>,
) -> Sensors {
    let Some(s) = s else {
        return Sensors::default();
    };
    let mut one = |key: &str, t: Option<SensorTable>, units: [&str; 2]| -> Option<LinearSensor> {
        let t = t?;
        let unit = parse_unit(&t.unit).filter(|u| units.contains(&u.as_str()));
        let Some(unit) = unit else {
            errors.push(DataError {
                file: path.to_path_buf(),
                line: key_line(text, &format!("sensors.{key}"), "unit"),
                column: Some(format!("sensors.{key}.unit")),
                message: format!("unit '{}' is not one of {}", t.unit, units.join(", ")),
            });
            return None;
        };
        if !t.gain.is_finite() || t.gain == 0.0 || !t.offset.is_finite() {
            let table = format!("sensors.{key}");
            let line = if !t.gain.is_finite() || t.gain == 0.0 {
                key_line(text, &table, "gain")
            } else {
                key_line(text, &table, "offset")
            };
            errors.push(DataError {
                file: path.to_path_buf(),
                line,
                column: Some(table),
                message: format!(
                    "gain must be finite and non-zero, offset finite (got gain {}, offset {})",
                    t.gain, t.offset
                ),
            });
            return None;
        }
        Some(LinearSensor {
            gain: t.gain,
            offset: t.offset,
            unit,
        })
    };
    Sensors {
        angle: one("angle", s.angle, ["deg", "rad"]),
        stretch: one("stretch", s.stretch, ["mm", "m"]),
    }
}

pub(super) fn check_limits(
    path: &Path,
    l: Option<LimitsTable>,
    errors: &mut Vec<DataError>,
) -> Limits {
    let Some(l) = l else {
        return Limits::default();
    };
    let mut one = |key: &str, t: Option<RangeTable>, units: [&str; 2]| -> Option<SensorRange> {
        let t = t?;
        let unit = parse_unit(&t.unit).filter(|u| units.contains(&u.as_str()));
        let Some(unit) = unit else {
            errors.push(DataError {
                file: path.to_path_buf(),
                line: None,
                column: Some(format!("limits.{key}.unit")),
                message: format!("unit '{}' is not one of {}", t.unit, units.join(", ")),
            });
            return None;
        };
        if !(t.min.is_finite() && t.max.is_finite() && t.min < t.max) {
            errors.push(DataError {
                file: path.to_path_buf(),
                line: None,
                column: Some(format!("limits.{key}")),
                message: format!(
                    "min and max must be finite with min < max (got {} and {})",
                    t.min, t.max
                ),
            });
            return None;
        }
        Some(SensorRange {
            min: t.min * unit.to_si(),
            max: t.max * unit.to_si(),
        })
    };
    let limits = Limits {
        angle: one("angle", l.angle, ["deg", "rad"]),
        stretch: one("stretch", l.stretch, ["mm", "m"]),
    };
    // The stretch r is positive whenever the spring is taut: a range wholly at
    // or below zero leaves no run to record.
    if let Some(s) = limits.stretch {
        if s.max <= 0.0 {
            errors.push(DataError {
                file: path.to_path_buf(),
                line: None,
                column: Some("limits.stretch.max".into()),
                message: "must be above zero: the stretch of a taut spring is positive".into(),
            });
        }
    }
    limits
}
