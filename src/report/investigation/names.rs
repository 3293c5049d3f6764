//! Model names in words. A name such as `truth+spring-cubic+stretch-latency`
//! is a base model and the switches turned on over it; the report meets a
//! reader's first model name with a table saying what each part means, in the
//! words the model's own switches carry ([`Relaxation::adds`] and
//! [`Relaxation::assumption`]), so the two never disagree.

use super::*;
use crate::investigate::Relaxation;
use crate::model::Feature;

/// What one part of a model name means, or `None` for a part the toolkit
/// does not name (never from a label it made).
pub(super) fn part_words(part: &str) -> Option<String> {
    let relaxation = Relaxation::ALL
        .into_iter()
        .chain(Feature::ALL.map(Relaxation::Switch))
        .find(|r| r.name() == part);
    if let Some(r) = relaxation {
        return Some(format!(
            "adds {} (the source documents assume: {})",
            r.adds(),
            r.assumption()
        ));
    }
    match part {
        "design" => Some(
            "the source documents' model: a point bob on a massless linear spring with pre-tension, no damping, a frictionless pivot".into(),
        ),
        "truth" => Some(format!(
            "the design model with the four switches of MODEL.md on: {}",
            Feature::MODEL_MD.map(Feature::as_str).join(", ")
        )),
        held => held.strip_suffix("-held").map(|p| {
            format!("{p} held at the bound its fit ran onto: the data do not resolve it, the rest of the switch is what they need")
        }),
    }
}

/// The parts of the model names in `labels`, in the order a reader meets
/// them, each with its words; `None` when there is no name to explain.
pub(super) fn model_names_table<'a>(labels: impl IntoIterator<Item = &'a str>) -> Option<Table> {
    let mut parts: Vec<&str> = vec![];
    for label in labels {
        for part in label.split('+') {
            if !parts.contains(&part) {
                parts.push(part);
            }
        }
    }
    if parts.is_empty() {
        return None;
    }
    let mut t = Table::new(["name part", "what it means"]);
    for part in parts {
        t.push_row([
            part.to_string(),
            part_words(part).unwrap_or_else(|| "-".into()),
        ]);
    }
    Some(t)
}

/// The sentence that introduces the table.
pub(super) const INTRO: &str = "A model's name is a base model and the switches turned on over it, joined by +: truth+spring-cubic is the truth model with a cubic spring. The parts of the names in this report:";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_switch_and_base_has_words() {
        for f in Feature::ALL {
            assert!(part_words(f.as_str()).is_some(), "{}", f.as_str());
        }
        for part in ["design", "truth", "stretch-latency", "I_cm-held"] {
            assert!(part_words(part).is_some(), "{part}");
        }
        assert!(part_words("no-such-switch").is_none());
    }

    #[test]
    fn parts_are_listed_once_in_the_order_met() {
        let t =
            model_names_table(["design", "design+radial-damping", "truth+spring-cubic"]).unwrap();
        let md = crate::report::markdown::table_markdown(&t);
        let at = |s: &str| {
            md.find(&format!("| {s} |"))
                .unwrap_or_else(|| panic!("{s} in {md}"))
        };
        assert!(at("design") < at("radial-damping"));
        assert!(at("radial-damping") < at("truth"));
        assert!(at("truth") < at("spring-cubic"));
        assert_eq!(md.matches("| design |").count(), 1);
    }
}
