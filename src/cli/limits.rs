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
        "{option} {value}: out of range; allowed {min} to {max}{unit}{}",
        advice(further)
    ))
    .into())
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
