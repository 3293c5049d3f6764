//! Validation of command-line values when they are parsed: names of channels
//! and parameters, signs and ranges, with the allowed values in the message.

use super::BadInput;
use springid::api::CHANNELS;
use springid::data::Channel;
use springid::fit::identify::MARKER;
use springid::model::params::{check_value, parse_assignments};
use springid::model::Model;
use std::collections::BTreeMap;

/// Most bootstrap replicates a fit takes (the library's bound).
use springid::api::MAX_BOOTSTRAP;

fn check_channel(option: &str, name: &str) -> anyhow::Result<Channel> {
    match name.parse::<Channel>() {
        Ok(c) if CHANNELS.contains(&c) => Ok(c),
        _ => Err(BadInput(format!(
            "{option} '{name}': not a channel (allowed: {})",
            CHANNELS.map(Channel::as_str).join(", ")
        ))
        .into()),
    }
}

/// The range of a `--noise` standard deviation in its channel's SI unit
/// (m, rad, rad/s).
pub const NOISE_RANGE: (f64, f64) = (1e-9, 10.0);

/// `--noise stretch_m=3e-4,angle_rad=2e-3`: known channels, values in [`NOISE_RANGE`].
pub fn parse_noise(text: &str) -> anyhow::Result<BTreeMap<Channel, f64>> {
    let mut out = BTreeMap::new();
    for (name, sigma) in parse_assignments(text).map_err(|e| BadInput(format!("--noise: {e}")))? {
        let channel = check_channel("--noise", &name)?;
        if !(sigma > 0.0 && sigma.is_finite()) {
            return Err(BadInput(format!(
                "--noise {name}={sigma}: a noise standard deviation must be positive and finite (in the channel's SI unit)"
            ))
            .into());
        }
        // Far below any sensor's noise the weights overflow the fitter's
        // arithmetic (a chi-square beyond 1e300) instead of meaning anything.
        super::limits::within(
            &format!("--noise {name}"),
            sigma,
            NOISE_RANGE,
            &format!(" {}", channel.unit()),
            "a noise below a nanometre or nanoradian is no sensor's; leave --noise out to estimate it",
        )?;
        out.insert(channel, sigma);
    }
    Ok(out)
}

/// `--latency stretch_m`: known channels, each once.
pub fn parse_latency(items: &[String]) -> anyhow::Result<Vec<Channel>> {
    let mut out: Vec<Channel> = vec![];
    for item in items.iter().map(|s| s.trim()).filter(|s| !s.is_empty()) {
        let channel = check_channel("--latency", item)?;
        if out.contains(&channel) {
            return Err(BadInput(format!("--latency {item}: given twice")).into());
        }
        out.push(channel);
    }
    Ok(out)
}

/// `name=value` pairs of an option (`--fix`, `--start`, `--set`): names the
/// model has, values inside each parameter's physical range.
pub fn parse_parameter_values(
    option: &str,
    model: &dyn Model,
    text: &str,
) -> anyhow::Result<Vec<(String, f64)>> {
    let pairs = parse_assignments(text).map_err(|e| BadInput(format!("{option}: {e}")))?;
    let specs = model.parameters();
    for (name, value) in &pairs {
        if name == MARKER {
            // The camera's marker offset belongs to the measurement model.
            continue;
        }
        let Some(spec) = specs.iter().find(|s| s.name == name) else {
            return Err(BadInput(format!(
                "{option} {name}={value}: model '{}' has no parameter '{name}' (allowed: {}, and {MARKER} with a camera track)",
                model.name(),
                specs.iter().map(|s| s.name).collect::<Vec<_>>().join(", ")
            ))
            .into());
        };
        check_value(spec, *value).map_err(|e| BadInput(format!("{option}: {e}")))?;
    }
    Ok(pairs)
}

/// Parameter names of an option (`--free`, `--prior`): names the model has.
pub fn check_parameter_names<'a>(
    option: &str,
    model: &dyn Model,
    names: impl IntoIterator<Item = &'a str>,
) -> anyhow::Result<()> {
    let specs = model.parameters();
    for name in names {
        if name != MARKER && !specs.iter().any(|s| s.name == name) {
            return Err(BadInput(format!(
                "{option} '{name}': model '{}' has no parameter '{name}' (allowed: {})",
                model.name(),
                specs.iter().map(|s| s.name).collect::<Vec<_>>().join(", ")
            ))
            .into());
        }
    }
    Ok(())
}

/// `--bootstrap N`: at most [`MAX_BOOTSTRAP`].
pub fn check_bootstrap(n: usize) -> anyhow::Result<()> {
    if n > MAX_BOOTSTRAP {
        return Err(BadInput(format!(
            "--bootstrap {n}: out of range; allowed 0 to {MAX_BOOTSTRAP} replicates (each is a whole fit)"
        ))
        .into());
    }
    Ok(())
}

/// `--runs a,b`: each run once (a run named twice would be counted twice,
/// and every standard error shrink by sqrt 2).
pub fn check_runs(runs: &[String]) -> anyhow::Result<()> {
    for (i, r) in runs.iter().enumerate() {
        if runs[..i].contains(r) {
            return Err(
                BadInput(format!("--runs {}: run '{r}' given twice", runs.join(","))).into(),
            );
        }
    }
    Ok(())
}

/// `--free` and `--fix` name different parameters: a parameter is either
/// fitted or held.
pub fn check_free_fix(free: Option<&[String]>, fixed: &[(String, f64)]) -> anyhow::Result<()> {
    for (name, value) in fixed {
        if free.is_some_and(|f| f.contains(name)) {
            return Err(BadInput(format!(
                "--free {name} and --fix {name}={value}: a parameter is either fitted or held (to fit it from a value, give --start {name}={value})"
            ))
            .into());
        }
        if fixed.iter().filter(|(n, _)| n == name).count() > 1 {
            return Err(BadInput(format!("--fix {name}: given twice")).into());
        }
    }
    Ok(())
}
