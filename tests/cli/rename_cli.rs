//! `angioscope rename`: branch names replaced and every other byte of the file kept; a
//! refused rename leaves the file as it was.

use crate::common::{angioscope, scratch, stderr};

#[test]
fn renaming_changes_the_names_and_nothing_else() {
    let dir = scratch("rename", "names");
    let scene = dir.join("aorta.ron");
    let original = std::fs::read_to_string("scenes/vmtk-aorta.ron").unwrap();
    // A comment and a hand-made layout must survive too.
    let original = original.replacen("Scene(", "// vmtk's aorta\nScene(", 1);
    std::fs::write(&scene, &original).unwrap();
    let path = scene.to_str().unwrap();
    let o = angioscope(&["rename", path, "0=aorta", "branch 2=right \"iliac\""]);
    assert!(o.status.success(), "{}", stderr(&o));
    let renamed = std::fs::read_to_string(&scene).unwrap();
    let changed: Vec<(&str, &str)> = original
        .lines()
        .zip(renamed.lines())
        .filter(|(a, b)| a != b)
        .collect();
    assert_eq!(
        changed,
        [
            (
                "            name: \"branch 0\",",
                "            name: \"aorta\","
            ),
            (
                "            name: \"branch 2\",",
                "            name: \"right \\\"iliac\\\"\","
            ),
        ]
    );
    assert_eq!(original.lines().count(), renamed.lines().count());
    let loaded = angioscope::scene::load_scene(&scene).unwrap().scene;
    assert_eq!(loaded.branches[2].name, "right \"iliac\"");
    // By its new name, to a new file: the input untouched.
    let out = dir.join("renamed.ron");
    let o = angioscope(&[
        "rename",
        path,
        "aorta=abdominal aorta",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&scene).unwrap(), renamed);
    let loaded = angioscope::scene::load_scene(&out).unwrap().scene;
    assert_eq!(loaded.branches[0].name, "abdominal aorta");
}

#[test]
fn a_refused_rename_leaves_the_file_as_it_was() {
    let dir = scratch("rename", "refused");
    let scene = dir.join("aorta.ron");
    std::fs::copy("scenes/vmtk-aorta.ron", &scene).unwrap();
    let before = std::fs::read(&scene).unwrap();
    let path = scene.to_str().unwrap();
    for (args, message) in [
        (
            &["1=branch 0"][..],
            "branches 0 and 1 would both be called \"branch 0\"",
        ),
        (
            &["5=x"][..],
            "there is no branch 5 (the scene has 3: 0 \"branch 0\"",
        ),
        (&["left=x"][..], "there is no branch left"),
        (&["0="][..], "the new name of branch 0 is empty"),
        (&["0"][..], "'0' is not KEY=NAME"),
    ] {
        let mut all = vec!["rename", path];
        all.extend(args);
        let o = angioscope(&all);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
        assert_eq!(std::fs::read(&scene).unwrap(), before, "{args:?}");
    }
}
