//! The committed phantom scenes are what the generator makes, and pass every check.

use angioscope::phantom::{PHANTOMS, Sampling, build, design};
use angioscope::scene::{parse_scene, write_scene};

#[test]
fn committed_scenes_are_regenerated_exactly() {
    for name in PHANTOMS {
        let phantom = build(&design(name).unwrap(), &Sampling::default()).unwrap();
        let path = format!("{}/scenes/{name}.ron", env!("CARGO_MANIFEST_DIR"));
        let committed = std::fs::read_to_string(&path).unwrap();
        let loaded = parse_scene(&committed, &path).unwrap_or_else(|e| panic!("{e}"));
        assert!(loaded.warnings.is_empty(), "{name}: {:?}", loaded.warnings);
        assert!(
            write_scene(&phantom.scene) == committed,
            "{path} differs from `angioscope generate {name}`: regenerate it"
        );
        let sections = phantom.scene.section_count();
        assert!(sections >= 20, "{name}: {sections} sections");
    }
}

#[test]
fn tree_and_carotid_have_their_structure() {
    let tree = build(&design("tree").unwrap(), &Sampling::default())
        .unwrap()
        .scene;
    assert!(tree.branches.len() >= 7);
    let depth = |mut b: usize| {
        let mut d = 1;
        while let Some(p) = tree.branches[b].parent {
            b = p;
            d += 1;
        }
        d
    };
    assert_eq!((0..tree.branches.len()).map(depth).max(), Some(3));
    let radius = |b: &angioscope::scene::Branch, i: usize| {
        let p = &b.sections[i].polygon;
        p.iter()
            .map(|v| (v[0] * v[0] + v[1] * v[1]).sqrt())
            .sum::<f64>()
            / p.len() as f64
    };
    let root = &tree.branches[0];
    let leaf = &tree.branches[tree.branches.len() - 1];
    assert!(
        (radius(root, 0) - 5.0).abs() < 0.3,
        "root starts at r {}",
        radius(root, 0)
    );
    let last = leaf.sections.len() - 1;
    assert!(
        (radius(leaf, last) - 1.0).abs() < 0.2,
        "leaf ends at r {}",
        radius(leaf, last)
    );
    let carotid = build(&design("carotid").unwrap(), &Sampling::default())
        .unwrap()
        .scene;
    let names: Vec<&str> = carotid.branches.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["CCA", "ICA", "ECA"]);
    assert_eq!(carotid.branches[1].parent, Some(0));
}

/// A tiled phantom is its copies side by side: branches, sections and truth rows times the
/// copies, parents within each copy, a scene that loads, and the same field in every copy
/// (F at a copy's shifted points is the original's, apart from rounding of the shift).
#[test]
fn tiled_phantoms_repeat_the_field() {
    use angioscope::field::VesselField;
    use glam::DVec3;
    let phantom = build(&design("carotid").unwrap(), &Sampling::default()).unwrap();
    let tiled = phantom.tiled(3);
    let (nb, ns) = (phantom.scene.branches.len(), phantom.scene.section_count());
    assert_eq!(tiled.scene.branches.len(), 3 * nb);
    assert_eq!(tiled.scene.section_count(), 3 * ns);
    assert_eq!(tiled.truth.len(), 3 * phantom.truth.len());
    for (i, b) in tiled.scene.branches.iter().enumerate() {
        if let Some(p) = b.parent {
            assert_eq!(p / nb, i / nb, "{}: parent in another copy", b.name);
        }
    }
    let text = write_scene(&tiled.scene);
    let scene = parse_scene(&text, "tiled").unwrap().scene;
    let one = VesselField::new(&phantom.scene).unwrap();
    let three = VesselField::new(&scene).unwrap();
    let offset = DVec3::from(scene.branches[2 * nb].centerline[0])
        - DVec3::from(phantom.scene.branches[0].centerline[0]);
    assert!(offset.x > one.bounds().size().x, "copies overlap: {offset}");
    for b in &phantom.scene.branches {
        for s in &b.sections {
            let p = DVec3::from(s.center);
            let (f1, f3) = (one.value(p), three.value(p + offset));
            assert!((f1 - f3).abs() < 1e-9, "F {f1} against {f3} at {p}");
        }
    }
}
