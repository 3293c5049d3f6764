//! The verdict rule's size and power on a few noise realisations of the
//! craig-2017 recipe, through the same command that measures them at scale
//! (`springid verdict-check`). With a size of 95 % the true model fails at
//! least 2 of 3 realisations with probability 0.7 %; a power of 95 % misses
//! 2 of 3 with the same probability. The full figures (more realisations)
//! are in the README.

use springid::investigate::InvestigateOptions;
use springid::study::verdict_check::verdict_check;
use springid::synth::parse_recipe;

#[test]
fn the_true_model_passes_and_each_missing_effect_is_caught() {
    let path = std::path::Path::new("datasets/craig-2017/recipe.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let recipe = parse_recipe(&text, path).unwrap();
    let check = verdict_check(
        &recipe,
        &text,
        3,
        101,
        &InvestigateOptions::default(),
        None,
        None,
    )
    .unwrap();
    assert_eq!(check.rows.len(), 7, "{check:?}");
    for row in &check.rows {
        assert!(row.expected >= 2, "{}", check.render_markdown());
    }
}
