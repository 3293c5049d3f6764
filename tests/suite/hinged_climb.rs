//! The hinged bob in the climb (issue 27): the relaxation is offered only to a
//! rig whose rig.toml says the bob hangs on a hook (`[bob] mount = "hook"`),
//! never to one declared rigid or not declared.

use springid::data::load_dataset;
use springid::investigate::relaxation::Relaxation;
use springid::model::Feature;

fn offers_hinge(folder: &std::path::Path) -> bool {
    let ds = load_dataset(folder).expect("the dataset loads");
    Relaxation::for_dataset(&ds).contains(&Relaxation::Switch(Feature::HingedBob))
}

#[test]
fn the_hinge_is_offered_only_to_a_bob_on_a_hook() {
    let root = crate::common::root();
    assert!(offers_hinge(&root.join("datasets/hook-rig")));
    assert!(offers_hinge(
        &root.join("tests/data/independent/hinged-rig")
    ));
    // Undeclared mounts: the bob is fixed to the spring.
    assert!(!offers_hinge(&root.join("datasets/video-rig")));
    assert!(!offers_hinge(
        &root.join("tests/data/independent/camera-rig")
    ));
    // The hook rig declared rigid is not given a hinge.
    let tmp = tempfile::tempdir().unwrap();
    let src = root.join("datasets/hook-rig");
    std::fs::create_dir_all(tmp.path().join("runs")).unwrap();
    for entry in std::fs::read_dir(src.join("runs")).unwrap() {
        let e = entry.unwrap();
        std::fs::copy(e.path(), tmp.path().join("runs").join(e.file_name())).unwrap();
    }
    let rig = std::fs::read_to_string(src.join("rig.toml"))
        .unwrap()
        .replace("mount = \"hook\"", "mount = \"rigid\"");
    assert!(rig.contains("mount = \"rigid\""));
    std::fs::write(tmp.path().join("rig.toml"), rig).unwrap();
    assert!(!offers_hinge(tmp.path()));
}
