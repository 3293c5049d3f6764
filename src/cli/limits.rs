//! Ranges of the numeric options, checked before any work or allocation
//! (README, "Ranges"). A refusal names the option as written, its range, and
//! how to get further where there is a way.

use super::BadInput;

/// `option value` must lie in `[min, max]` (finite); `unit` follows the
/// bounds in the message, `further` says how to go past them (or is empty).
pub fn within(
    option: &str,
    value: f64,
    (min, max): (f64, f64),
    unit: &str,
    further: &str,
) -> anyhow::Result<()> {
    if value.is_finite() && value >= min && value <= max {
        return Ok(());
    }
    Err(BadInput(format!(
        "{option} {}: out of range; allowed {} to {}{unit}{}",
        as_written(value),
        as_written(min),
        as_written(max),
        advice(further)
    ))
    .into())
}

/// A number as a user would write it: plain, but 1e-300 rather than 300
/// zeros (and 1e20 rather than 21 digits).
fn as_written(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e15).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A count option `option n` must lie in `[min, max]`.
pub fn count(option: &str, n: u64, (min, max): (u64, u64), further: &str) -> anyhow::Result<()> {
    if (min..=max).contains(&n) {
        return Ok(());
    }
    Err(BadInput(format!(
        "{option} {n}: out of range; allowed {min} to {max}{}",
        advice(further)
    ))
    .into())
}

fn advice(further: &str) -> String {
    if further.is_empty() {
        String::new()
    } else {
        format!(" ({further})")
    }
}

/// The default wall-clock budget of a command's long loops [s]: a command
/// answers within half a minute unless asked for more (`--time-budget`).
pub const DEFAULT_TIME_BUDGET_S: f64 = 30.0;

/// Default `--time-budget` of `investigate` [s]: ten times what the shipped
/// datasets take, so only data far beyond them are refused.
pub const INVESTIGATE_TIME_BUDGET_S: f64 = 300.0;

/// The range of `--time-budget` [s] (one second to a day).
pub const TIME_BUDGET_S: (f64, f64) = (1.0, 86_400.0);

/// `--time-budget s`, checked, as a budget counted from the command's start.
pub fn time_budget(seconds: f64) -> anyhow::Result<springid::budget::Budget> {
    within("--time-budget", seconds, TIME_BUDGET_S, " s", "")?;
    Ok(springid::budget::Budget::since(super::started(), seconds))
}

/// A loop refused or stopped by its budget: bad input (exit 2), saying how
/// long it would take and the option that lets it run.
pub fn over_budget(o: &springid::budget::OverBudget) -> anyhow::Error {
    let when = if o.total == 0 {
        format!("stopped when it was spent, after {} steps", o.done)
    } else if o.done == 0 {
        "refused before it started".to_string()
    } else {
        format!("stopped after {} of {}", o.done, o.total)
    };
    BadInput(format!(
        "{} would take about {:.0} s from the start of the command, over its time budget of {:.0} s ({when}; nothing written): \
         give --time-budget {:.0} to let it run, or ask for fewer",
        o.what,
        o.projected_s,
        o.budget_s,
        o.suggested_budget_s()
    ))
    .into()
}
