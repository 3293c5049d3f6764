//! Parameter vectors from a rig file, its nominal values and user overrides.

use super::Model;
use crate::data::{Nominal, RigConstants};

/// Why a parameter vector could not be assembled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// `name=value` list is malformed.
    #[error(
        "cannot read '{0}': expected name=value pairs separated by commas, e.g. k=172.8,Ft=5.71"
    )]
    Syntax(String),
    /// The model has no such parameter.
    #[error("model '{model}' has no parameter '{name}' (it has {known})")]
    Unknown {
        /// Model name.
        model: String,
        /// The offending name.
        name: String,
        /// The parameters it has.
        known: String,
    },
    /// No value anywhere for a parameter.
    #[error("no value for '{name}' [{unit}]: {hint}")]
    Missing {
        /// Parameter name.
        name: String,
        /// Its unit.
        unit: String,
        /// Where a value could come from.
        hint: String,
    },
    /// Outside the physical range.
    #[error("{name} = {value} is outside its physical range {}{lower}, {upper}{}", if *open_lower { "(" } else { "[" }, if upper.is_infinite() { ")" } else { "]" })]
    OutOfRange {
        /// Parameter name.
        name: String,
        /// Given value.
        value: f64,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
        /// Whether the lower bound itself is excluded.
        open_lower: bool,
    },
}

/// Parse `k=172.8,Ft=5.71` into pairs (empty input gives none).
pub fn parse_assignments(text: &str) -> Result<Vec<(String, f64)>, ParamError> {
    let mut out = vec![];
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (name, value) = part
            .split_once('=')
            .ok_or_else(|| ParamError::Syntax(part.to_string()))?;
        let value: f64 = value
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| ParamError::Syntax(part.to_string()))?;
        out.push((name.trim().to_string(), value));
    }
    Ok(out)
}

/// Value of a parameter from the rig file: rig constants from `[rig]`, physical
/// parameters from `[nominal]`.
pub fn rig_value(name: &str, rig: &RigConstants, nominal: &Nominal) -> Option<f64> {
    match name {
        "k" => nominal.k_n_per_m,
        "Ft" => nominal.pretension_n,
        "c_r" => nominal.c_r_n_s_per_m,
        "c_theta" => nominal.c_theta_n_m_s_per_rad,
        "tau_c" => nominal.tau_c_n_m,
        "m" => rig.mass_kg,
        "m_s" => rig.spring_mass_kg,
        "l" => rig.unstretched_length_m,
        "g" => rig.gravity_m_s2,
        _ => None,
    }
}

fn rig_key(name: &str) -> &'static str {
    match name {
        "k" => "[nominal] k_N_per_m",
        "Ft" => "[nominal] pretension_N",
        "c_r" => "[nominal] c_r_N_s_per_m",
        "c_theta" => "[nominal] c_theta_N_m_s_per_rad",
        "tau_c" => "[nominal] tau_c_N_m",
        "m" => "[rig] mass_kg",
        "m_s" => "[rig] spring_mass_kg",
        "l" => "[rig] unstretched_length_m",
        "g" => "[rig] gravity_m_s2",
        _ => "",
    }
}

/// Parameters that set a scale of the motion and must be strictly positive
/// (a zero spring constant, mass, length or gravity has no motion to fit or
/// simulate: the frequencies come out 0, infinite or NaN).
pub const STRICTLY_POSITIVE: [&str; 4] = ["k", "m", "l", "g"];

/// A value within a parameter's physical range (and non-zero for the
/// [`STRICTLY_POSITIVE`] ones).
pub fn check_value(spec: &super::ParamSpec, value: f64) -> Result<(), ParamError> {
    let zero_refused = STRICTLY_POSITIVE.contains(&spec.name) && value == 0.0;
    if !value.is_finite() || value < spec.lower || value > spec.upper || zero_refused {
        return Err(ParamError::OutOfRange {
            name: spec.name.to_string(),
            value,
            lower: spec.lower,
            upper: spec.upper,
            open_lower: STRICTLY_POSITIVE.contains(&spec.name),
        });
    }
    Ok(())
}

/// Check override names against the model.
pub fn check_names(model: &dyn Model, names: &[&str]) -> Result<(), ParamError> {
    let specs = model.parameters();
    for n in names {
        if !specs.iter().any(|s| s.name == *n) {
            return Err(ParamError::Unknown {
                model: model.name(),
                name: n.to_string(),
                known: specs.iter().map(|s| s.name).collect::<Vec<_>>().join(", "),
            });
        }
    }
    Ok(())
}

/// The model's parameter vector: overrides first, then the rig file.
pub fn parameter_vector(
    model: &dyn Model,
    rig: &RigConstants,
    nominal: &Nominal,
    overrides: &[(String, f64)],
) -> Result<Vec<f64>, ParamError> {
    check_names(
        model,
        &overrides
            .iter()
            .map(|(n, _)| n.as_str())
            .collect::<Vec<_>>(),
    )?;
    model
        .parameters()
        .iter()
        .map(|spec| {
            let given = overrides
                .iter()
                .rev()
                .find(|(n, _)| n == spec.name)
                .map(|(_, v)| *v);
            let value = given
                .or_else(|| rig_value(spec.name, rig, nominal))
                .ok_or_else(|| ParamError::Missing {
                    name: spec.name.to_string(),
                    unit: spec.unit.to_string(),
                    hint: format!(
                        "give --set {}=... or {} in rig.toml",
                        spec.name,
                        rig_key(spec.name)
                    ),
                })?;
            check_value(spec, value)?;
            Ok(value)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::SpringPendulum;

    #[test]
    fn overrides_win_and_missing_values_are_named() {
        let rig = RigConstants {
            mass_kg: Some(1.815),
            spring_mass_kg: Some(0.1445),
            unstretched_length_m: Some(0.333),
            gravity_m_s2: Some(9.81),
        };
        let nominal = Nominal {
            k_n_per_m: Some(170.0),
            ..Nominal::default()
        };
        let model = SpringPendulum::design();
        let set = parse_assignments("k=172.8, Ft=5.71").unwrap();
        let p = parameter_vector(&model, &rig, &nominal, &set).unwrap();
        assert_eq!(p, vec![172.8, 5.71, 1.815, 0.333, 9.81]);
        let err = parameter_vector(&SpringPendulum::truth(), &rig, &nominal, &set).unwrap_err();
        assert!(err.to_string().contains("c_r"), "{err}");
        let bad = parse_assignments("kk=1").unwrap();
        assert!(matches!(
            parameter_vector(&model, &rig, &nominal, &bad),
            Err(ParamError::Unknown { .. })
        ));
        assert!(parse_assignments("k=abc").is_err());
        assert!(parse_assignments("k=NaN").is_err());
    }
}
