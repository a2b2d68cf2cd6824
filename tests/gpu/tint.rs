//! The wall's colouring by lumen area: it costs no evaluation of F and changes no hit, the
//! stenosis is tinted and the healthy wall is not, on the stenosis phantom (a straight tube
//! along z whose area drops 70% around s = 30 mm).

use crate::common;

use angioscope::analysis::BranchProfile;
use angioscope::field::VesselField;
use angioscope::render::{Camera, Gpu, Marching, Renderer, Shot, ViewKind, WallColour, area_tint};
use glam::DVec3;

#[test]
fn area_colour_tints_the_stenosis_only_and_costs_no_evaluation() {
    let scene = common::scene("stenosis");
    let field = VesselField::new(&scene).unwrap();
    let profile = BranchProfile::new(&field, &scene, 0).unwrap();
    let gpu = Gpu::headless().unwrap();
    let mut renderer = Renderer::new(&gpu, &field, &scene).unwrap();
    renderer.set_tint(
        &gpu,
        &area_tint(&scene, &field, std::slice::from_ref(&Some(profile.clone()))),
    );
    let camera = Camera::new(DVec3::new(0.0, 0.0, 21.0), DVec3::new(0.6, 0.0, 30.0));
    let (w, h) = (96, 64);
    let shot = |wall_colour| Shot {
        kind: ViewKind::Inside,
        camera,
        orbit: camera,
        width: w,
        height: h,
        marching: Marching {
            wall_colour,
            ..Marching::default()
        },
    };
    let plain = renderer.render(&gpu, &shot(WallColour::Plain)).unwrap();
    let area = renderer.render(&gpu, &shot(WallColour::Area)).unwrap();
    assert_eq!(plain.depth, area.depth, "the colouring moved a hit");
    assert_eq!(
        plain.evaluations, area.evaluations,
        "the colouring cost evaluations of F"
    );

    let basis = camera.basis().unwrap();
    let (mut healthy, mut narrow) = (0, 0);
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let t = f64::from(plain.depth[i]);
            if t < 0.0 {
                continue;
            }
            let hit = camera.position + basis.ray(x, y, w, h, camera.fov_y) * t;
            let Some(stenosis) = profile.local_stenosis(hit.z) else {
                continue;
            };
            let (p, a) = (&plain.rgba[4 * i..4 * i + 3], &area.rgba[4 * i..4 * i + 3]);
            if stenosis.abs() < 0.1 {
                healthy += 1;
                assert_eq!(
                    p, a,
                    "pixel ({x}, {y}) at s = {:.2}: healthy wall tinted",
                    hit.z
                );
            } else if stenosis > 0.45 {
                narrow += 1;
                assert!(
                    u16::from(a[1]) > u16::from(p[1]) + 5,
                    "pixel ({x}, {y}) at s = {:.2}, {:.0}% stenosis: not tinted ({p:?} -> {a:?})",
                    hit.z,
                    100.0 * stenosis
                );
            }
        }
    }
    eprintln!("{healthy} healthy and {narrow} narrowed wall pixels checked");
    assert!(healthy > 200 && narrow > 100, "too few pixels checked");
}
